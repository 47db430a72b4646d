//! Explicit velocity Verlet for translations and rotations, Cundall's local damping, and the
//! check that the state is still finite and bounded (the critical step is in `stability`).

use crate::engine::particles::Particles;
use crate::error::{Error, Result};
use crate::math::{Real, Vec3};
use rayon::prelude::*;

/// Particles per work item of a pass: `chunk(n, false)` is one item, run on the calling
/// thread; the result is the same to the bit either way.
pub fn chunk(n: usize, parallel: bool) -> usize {
    if parallel {
        1024
    } else {
        n.max(1)
    }
}

/// Start of a step, one pass: v += dt/2 F/m and ω += dt/2 T/I (rotations only when
/// `rotation`), x += dt v, forces and torques zeroed. Returns the largest squared distance
/// of a particle from its position in `reference`. Runs in work items of `c` particles.
pub fn kick_drift(
    p: &mut Particles,
    dt: Real,
    rotation: bool,
    reference: &[Vec3],
    c: usize,
) -> Real {
    assert_eq!(reference.len(), p.len());
    let h = 0.5 * dt;
    let (im, ii) = (&p.inv_mass, &p.inv_inertia);
    p.pos
        .par_chunks_mut(c)
        .zip(p.vel.par_chunks_mut(c))
        .zip(p.ang_vel.par_chunks_mut(c))
        .zip(p.force.par_chunks_mut(c))
        .zip(p.torque.par_chunks_mut(c))
        .enumerate()
        .map(|(k, ((((x, v), w), f), t))| {
            let at = k * c..k * c + x.len();
            let consts = im[at.clone()]
                .iter()
                .zip(&ii[at.clone()])
                .zip(&reference[at]);
            let mut moved: Real = 0.0;
            for (((((x, v), w), f), t), ((im, ii), r)) in x
                .iter_mut()
                .zip(v.iter_mut())
                .zip(w.iter_mut())
                .zip(f.iter_mut())
                .zip(t.iter_mut())
                .zip(consts)
            {
                *v += *f * (h * im);
                if rotation {
                    *w += *t * (h * ii);
                }
                *x += *v * dt;
                *f = Vec3::zeros();
                *t = Vec3::zeros();
                moved = moved.max((*x - r).norm_squared());
            }
            moved
        })
        .reduce(|| 0.0, Real::max)
}

/// End of a step, one pass: Cundall local damping on every degree of freedom of bonded
/// particles, F_k -= α |F_k| sign(v_k) (Potyondy & Cundall 2004; LS-DYNA ALPHA, ../shared/reference/model.md
/// 1.3.6 a), then v += dt/2 F/m and ω += dt/2 T/I, then the stability check of [`check`].
/// Runs in work items of `c` particles.
pub fn damp_kick(
    p: &mut Particles,
    dt: Real,
    rotation: bool,
    alpha: Real,
    (step, r_min): (u64, Real),
    c: usize,
) -> Result<()> {
    let h = 0.5 * dt;
    let vmax = 0.1 * r_min / dt;
    let v2max = vmax * vmax;
    let (im, ii, radius, bonds, pos) = (&p.inv_mass, &p.inv_inertia, &p.radius, &p.bonds, &p.pos);
    let bad = p
        .vel
        .par_chunks_mut(c)
        .zip(p.ang_vel.par_chunks_mut(c))
        .zip(p.force.par_chunks_mut(c))
        .zip(p.torque.par_chunks_mut(c))
        .enumerate()
        .map(|(k, (((v, w), f), t))| {
            let mut bad = None;
            for q in 0..v.len() {
                let i = k * c + q;
                if alpha > 0.0 && bonds[i] > 0 {
                    for d in 0..3 {
                        f[q][d] -= alpha * f[q][d].abs() * sign(v[q][d]);
                        t[q][d] -= alpha * t[q][d].abs() * sign(w[q][d]);
                    }
                }
                v[q] += f[q] * (h * im[i]);
                if rotation {
                    w[q] += t[q] * (h * ii[i]);
                }
                let v2 = v[q].norm_squared();
                let w2 = w[q].norm_squared() * radius[i] * radius[i];
                // NaN fails every comparison, so this passes only for a finite, bounded state.
                if bad.is_none()
                    && !(v2 <= v2max && w2 <= v2max && pos[i].norm_squared().is_finite())
                {
                    bad = Some(i);
                }
            }
            bad
        })
        .reduce(|| None, |a, b| a.or(b));
    match bad {
        None => Ok(()),
        Some(_) => check(p, step, dt, r_min),
    }
}

/// +1, -1 or 0 (also for NaN), without a branch.
#[inline(always)]
fn sign(x: Real) -> Real {
    (x > 0.0) as u8 as Real - (x < 0.0) as u8 as Real
}

/// Fails with `Error::Unstable` on a non-finite state or a particle that moves more than a
/// tenth of `r_min` in one step (explicit integration past its stability limit).
pub fn check(p: &Particles, step: u64, dt: Real, r_min: Real) -> Result<()> {
    let vmax = 0.1 * r_min / dt;
    let v2max = vmax * vmax;
    for i in 0..p.len() {
        let (x, v, w) = (&p.pos[i], &p.vel[i], &p.ang_vel[i]);
        let (v2, w2) = (
            v.norm_squared(),
            w.norm_squared() * p.radius[i] * p.radius[i],
        );
        // NaN fails every comparison, so the finite test only runs when something is off.
        if v2 <= v2max && w2 <= v2max && x.norm_squared().is_finite() {
            continue;
        }
        let finite = x
            .iter()
            .chain(v.iter())
            .chain(w.iter())
            .all(|c| c.is_finite());
        if !finite {
            return Err(Error::Unstable {
                step,
                particle: i,
                reason: "non-finite position or velocity".into(),
            });
        }
        return Err(Error::Unstable {
            step,
            particle: i,
            reason: format!(
                "speed {:.3e} m/s beyond {:.3e} m/s (0.1 r_min per step)",
                v2.max(w2).sqrt(),
                vmax
            ),
        });
    }
    Ok(())
}
