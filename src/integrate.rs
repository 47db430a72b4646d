//! Explicit velocity Verlet for translations and rotations, Cundall's local damping, and the
//! check that the state is still finite and bounded (the critical step is in `stability`).

use crate::error::{Error, Result};
use crate::math::{Real, Vec3};
use crate::particles::Particles;

/// Start of a step, one pass: v += dt/2 F/m and ω += dt/2 T/I (rotations only when
/// `rotation`), x += dt v, forces and torques zeroed. Returns the largest squared distance
/// of a particle from its position in `reference`.
pub fn kick_drift(p: &mut Particles, dt: Real, rotation: bool, reference: &[Vec3]) -> Real {
    let h = 0.5 * dt;
    let mut moved: Real = 0.0;
    debug_assert_eq!(reference.len(), p.len());
    for (i, r) in reference.iter().enumerate() {
        p.vel[i] += p.force[i] * (h * p.inv_mass[i]);
        if rotation {
            p.ang_vel[i] += p.torque[i] * (h * p.inv_inertia[i]);
        }
        p.pos[i] += p.vel[i] * dt;
        p.force[i] = Vec3::zeros();
        p.torque[i] = Vec3::zeros();
        moved = moved.max((p.pos[i] - r).norm_squared());
    }
    moved
}

/// End of a step, one pass: Cundall local damping on every degree of freedom of bonded
/// particles, F_k -= α |F_k| sign(v_k) (Potyondy & Cundall 2004; LS-DYNA ALPHA, model.md
/// 1.3.6 a), then v += dt/2 F/m and ω += dt/2 T/I, then the stability check of [`check`].
pub fn damp_kick(
    p: &mut Particles,
    dt: Real,
    rotation: bool,
    alpha: Real,
    step: u64,
    r_min: Real,
) -> Result<()> {
    let h = 0.5 * dt;
    let vmax = 0.1 * r_min / dt;
    let v2max = vmax * vmax;
    let mut bad = None;
    for i in 0..p.len() {
        if alpha > 0.0 && p.bonds[i] > 0 {
            for k in 0..3 {
                p.force[i][k] -= alpha * p.force[i][k].abs() * sign(p.vel[i][k]);
                p.torque[i][k] -= alpha * p.torque[i][k].abs() * sign(p.ang_vel[i][k]);
            }
        }
        p.vel[i] += p.force[i] * (h * p.inv_mass[i]);
        if rotation {
            p.ang_vel[i] += p.torque[i] * (h * p.inv_inertia[i]);
        }
        let v2 = p.vel[i].norm_squared();
        let w2 = p.ang_vel[i].norm_squared() * p.radius[i] * p.radius[i];
        // NaN fails every comparison, so this passes only for a finite, bounded state.
        if bad.is_none() && !(v2 <= v2max && w2 <= v2max && p.pos[i].norm_squared().is_finite()) {
            bad = Some(i);
        }
    }
    match bad {
        None => Ok(()),
        Some(_) => check(p, step, dt, r_min),
    }
}

fn sign(x: Real) -> Real {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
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
