//! Disc specimen generation: radius growth with geometric overlap relaxation (reference notes ../shared/reference/model.md 4.4).
//!
//! Radii are drawn uniformly in [r_min, r_max] until the solid volume reaches the target
//! fraction of the disc. Centres start at random inside the disc with radii shrunk by `s`;
//! `s` then grows to 1 while Gauss-Seidel sweeps push overlapping pairs apart (each moved by
//! the other's share of the pair volume) and project centres back inside the cylinder. No
//! inertia, no forces: a force-biased (Jodrey-Tory type) scheme, PFC's radius expansion
//! without dynamics. Loading is along y, the centre the origin: the Brazilian disc has its
//! axis along z (thickness), the compression cylinder along y.

use crate::engine::grid::Grid;
use crate::engine::particles::Particles;
use crate::error::{Error, Result};
use crate::math::{Real, Vec3};
use crate::model::Model;
use crate::rng::Rng;
use serde::Serialize;
use std::f64::consts::PI;
use std::sync::{Arc, Mutex};

/// Quality figures of a packing.
#[derive(Clone, Debug, Serialize)]
pub struct PackingStats {
    /// Number of particles.
    pub particles: usize,
    /// Solid volume over disc volume.
    pub solid_fraction: Real,
    /// Solid fraction of the core, the disc shrunk by 2 r_max on every face (wall layering excluded),
    /// by point sampling.
    pub core_solid_fraction: Real,
    /// Mean number of neighbours whose surface gap is below 2 % of r_min.
    pub contact_coordination: Real,
    /// Largest pair overlap over r_min.
    pub max_overlap: Real,
    /// Mean pair overlap over r_min, over overlapping pairs.
    pub mean_overlap: Real,
    /// Relaxation sweeps used.
    pub sweeps: usize,
    /// Wall time of the packing [s].
    pub seconds: Real,
}

const START_FRACTION: Real = 0.35;
const GROWTH: Real = 4e-3;
const SWEEPS_PER_GROWTH: usize = 4;
const MAX_FINAL_SWEEPS: usize = 3000;
const OVERLAP_TOL: Real = 1e-3;
const STALL_SWEEPS: usize = 100;

/// Builds the disc packing of `model` from `model.seed`: axis z, loaded across it along y.
pub fn pack(model: &Model) -> Result<(Particles, PackingStats)> {
    cylinder(model, model.disc_radius, model.thickness)
}

/// Builds a cylinder of `radius` and `length` [m] from `model.seed`, its axis along y (the
/// loading axis), for a compression test.
pub fn column(model: &Model, radius: Real, length: Real) -> Result<(Particles, PackingStats)> {
    let (p, stats) = cylinder(model, radius, length)?;
    // A quarter turn about x takes the axis z to y.
    let pos = p.pos.iter().map(|q| Vec3::new(q.x, -q.z, q.y)).collect();
    let (pos, radius) = in_space_order(pos, p.radius, 2.0 * model.r_max);
    Ok((Particles::new(pos, radius, model.density), stats))
}

/// The number of particles in a cylinder of radius `rd` and length `t` [m] packed from
/// `model.seed` (its radii alone are drawn).
pub fn count(model: &Model, rd: Real, t: Real) -> usize {
    radii(model, rd, t).0.len()
}

/// The radii of a cylinder of radius `rd` and length `t` [m] from `model.seed`, drawn until
/// their volume is the nearest to the packing density's, and the generator after them.
fn radii(model: &Model, rd: Real, t: Real) -> (Vec<Real>, Rng) {
    let target = model.packing_density * PI * rd * rd * t;
    let mut rng = Rng::new(model.seed);
    let mut radius = Vec::new();
    let mut vol = 0.0;
    while vol < target {
        let r = rng.range(model.r_min, model.r_max);
        let v = 4.0 / 3.0 * PI * r * r * r;
        // Stop at the count whose volume is nearest the target.
        if vol + v - target > target - vol {
            break;
        }
        radius.push(r);
        vol += v;
    }
    (radius, rng)
}

/// What a packing depends on: the seed, the radii's range, the packing density and the
/// cylinder's radius and length, as bits (the density sets only the masses).
type Key = [u64; 6];

/// A packing: centres, radii and its figures.
type Packed = (Vec<Vec3>, Vec<Real>, PackingStats);

/// The packings made in this process, the latest ones up to [`KEPT`] and [`KEPT_PARTICLES`]:
/// a calibration packs the same few seeds for every candidate, and a packing costs about 4 %
/// of a disc's test and 1.8 s of a compression cylinder's.
static MADE: Mutex<Vec<(Key, Arc<Packed>)>> = Mutex::new(Vec::new());

/// Packings kept in [`MADE`] at most.
const KEPT: usize = 64;

/// Particles kept in [`MADE`] at most (32 bytes each: 32 MiB).
const KEPT_PARTICLES: usize = 1 << 20;

/// Packs a cylinder of radius `rd` and length `t` [m] with its axis along z, or takes the
/// same packing made before in this process (the same bits: packing draws on nothing else).
fn cylinder(model: &Model, rd: Real, t: Real) -> Result<(Particles, PackingStats)> {
    let start = std::time::Instant::now();
    let key: Key = [
        model.seed,
        model.r_min.to_bits(),
        model.r_max.to_bits(),
        model.packing_density.to_bits(),
        rd.to_bits(),
        t.to_bits(),
    ];
    let made = |m: &Vec<(Key, Arc<Packed>)>| m.iter().find(|e| e.0 == key).map(|e| e.1.clone());
    let kept = made(&MADE.lock().unwrap_or_else(|e| e.into_inner()));
    let packed = match kept {
        Some(p) => p,
        None => {
            let p = Arc::new(fresh(model, rd, t)?);
            let mut m = MADE.lock().unwrap_or_else(|e| e.into_inner());
            if made(&m).is_none() && p.0.len() <= KEPT_PARTICLES {
                m.push((key, p.clone()));
                let size =
                    |m: &Vec<(Key, Arc<Packed>)>| m.iter().map(|e| e.1 .0.len()).sum::<usize>();
                while m.len() > KEPT || size(&m) > KEPT_PARTICLES {
                    m.remove(0);
                }
            }
            p
        }
    };
    let (pos, radius, stats) = &*packed;
    let stats = PackingStats {
        seconds: start.elapsed().as_secs_f64(),
        ..stats.clone()
    };
    Ok((
        Particles::new(pos.clone(), radius.clone(), model.density),
        stats,
    ))
}

/// Packs a cylinder of radius `rd` and length `t` [m] with its axis along z, from nothing.
pub fn fresh(model: &Model, rd: Real, t: Real) -> Result<Packed> {
    let (radius, mut rng) = radii(model, rd, t);
    if radius.len() < 2 {
        return Err(Error::invalid("specimen.diameter_mm", "holds fewer than two particles at this packing density; enlarge the disc or shrink the particles"));
    }
    let mut s = (START_FRACTION / model.packing_density).cbrt().min(1.0);
    let mut pos: Vec<Vec3> = radius
        .iter()
        .map(|&r| {
            let reach = (rd - s * r).max(0.0);
            loop {
                let (x, y) = (rng.range(-reach, reach), rng.range(-reach, reach));
                if x * x + y * y <= reach * reach {
                    let h = (0.5 * t - s * r).max(0.0);
                    return Vec3::new(x, y, rng.range(-h, h));
                }
            }
        })
        .collect();
    let weights: Vec<Real> = radius.iter().map(|r| r * r * r).collect();
    let mut grid = Grid::default();
    let mut sweeps = 0;
    let mut max_ov = Real::INFINITY;
    while s < 1.0 {
        s = (s * (1.0 + GROWTH)).min(1.0);
        for _ in 0..SWEEPS_PER_GROWTH {
            max_ov = sweep(
                &mut pos,
                &radius,
                &weights,
                s,
                rd,
                t,
                2.0 * model.r_max,
                &mut grid,
            );
            sweeps += 1;
        }
    }
    // Relax at full size until overlaps are negligible or stop shrinking (jammed).
    let (mut final_sweeps, mut best, mut best_at) = (0, max_ov, 0);
    while max_ov > OVERLAP_TOL * model.r_min
        && final_sweeps < MAX_FINAL_SWEEPS
        && final_sweeps - best_at < STALL_SWEEPS
    {
        max_ov = sweep(
            &mut pos,
            &radius,
            &weights,
            1.0,
            rd,
            t,
            2.0 * model.r_max,
            &mut grid,
        );
        final_sweeps += 1;
        if max_ov < 0.99 * best {
            best = max_ov;
            best_at = final_sweeps;
        }
    }
    sweeps += final_sweeps;
    let (pos, radius) = in_space_order(pos, radius, 2.0 * model.r_max);
    let stats = measure(&pos, &radius, model, (rd, t), sweeps);
    Ok((pos, radius, stats))
}

/// The particles renumbered along a Morton (Z-order) curve over cells of edge `cell`, so that
/// neighbours sit close in memory (the step reads them at random otherwise).
fn in_space_order(pos: Vec<Vec3>, radius: Vec<Real>, cell: Real) -> (Vec<Vec3>, Vec<Real>) {
    let lo = pos
        .iter()
        .fold(Vec3::repeat(Real::INFINITY), |a, p| a.inf(p));
    // Spreads the low 21 bits of x so that two zero bits separate each.
    fn spread(mut x: u64) -> u64 {
        x &= 0x1f_ffff;
        x = (x | x << 32) & 0x1f00000000ffff;
        x = (x | x << 16) & 0x1f0000ff0000ff;
        x = (x | x << 8) & 0x100f00f00f00f00f;
        x = (x | x << 4) & 0x10c30c30c30c30c3;
        (x | x << 2) & 0x1249249249249249
    }
    let key = |p: &Vec3| {
        let c = (p - lo) / cell;
        spread(c.x as u64) | spread(c.y as u64) << 1 | spread(c.z as u64) << 2
    };
    let mut order: Vec<usize> = (0..pos.len()).collect();
    order.sort_by_key(|&i| (key(&pos[i]), i));
    (
        order.iter().map(|&i| pos[i]).collect(),
        order.iter().map(|&i| radius[i]).collect(),
    )
}

/// One Gauss-Seidel relaxation sweep at radius scale `s`; returns the largest overlap found.
#[allow(clippy::too_many_arguments)]
fn sweep(
    pos: &mut [Vec3],
    radius: &[Real],
    w: &[Real],
    s: Real,
    rd: Real,
    t: Real,
    cell: Real,
    grid: &mut Grid,
) -> Real {
    grid.rebuild(pos, cell);
    let mut max_ov: Real = 0.0;
    grid.for_each_candidate(|i, j| {
        let d = pos[j] - pos[i];
        let dist = d.norm();
        let contact = s * (radius[i] + radius[j]);
        if dist < contact && dist > 0.0 {
            let ov = contact - dist;
            max_ov = max_ov.max(ov);
            let n = d / dist;
            let (wi, wj) = (w[j] / (w[i] + w[j]), w[i] / (w[i] + w[j]));
            // Slight over-relaxation speeds up the growth near jamming.
            pos[i] -= n * (1.05 * ov * wi);
            pos[j] += n * (1.05 * ov * wj);
        }
    });
    for (p, &r) in pos.iter_mut().zip(radius) {
        let reach = rd - s * r;
        let rho = (p.x * p.x + p.y * p.y).sqrt();
        if rho > reach {
            max_ov = max_ov.max(rho - reach);
            p.x *= reach / rho;
            p.y *= reach / rho;
        }
        let h = 0.5 * t - s * r;
        if p.z.abs() > h {
            max_ov = max_ov.max(p.z.abs() - h);
            p.z = p.z.clamp(-h, h);
        }
    }
    max_ov
}

fn measure(
    pos: &[Vec3],
    radius: &[Real],
    model: &Model,
    (rd, t): (Real, Real),
    sweeps: usize,
) -> PackingStats {
    let rmax = model.r_max;
    let solid: Real = radius.iter().map(|r| 4.0 / 3.0 * PI * r.powi(3)).sum();
    let grid = Grid::build(pos, 2.0 * rmax + 0.02 * model.r_min);
    let (mut touching, mut n_ov, mut sum_ov, mut max_ov) = (0usize, 0usize, 0.0, 0.0 as Real);
    grid.for_each_candidate(|i, j| {
        let gap = (pos[j] - pos[i]).norm() - radius[i] - radius[j];
        if gap < 0.02 * model.r_min {
            touching += 1;
        }
        if gap < 0.0 {
            n_ov += 1;
            sum_ov += -gap;
            max_ov = max_ov.max(-gap);
        }
    });
    // Core: the fraction of a regular lattice of points (0.4 r_min apart) in the shrunk
    // cylinder that lies inside some sphere; overlaps count once, no edge bias.
    let (rc, hc) = (rd - 2.0 * rmax, 0.5 * t - 2.0 * rmax);
    let h = 0.4 * model.r_min;
    let (mut inside, mut total) = (0usize, 0usize);
    let (nr, nz) = ((rc / h) as i64, (hc / h) as i64);
    for iz in -nz..=nz {
        for iy in -nr..=nr {
            for ix in -nr..=nr {
                let q = Vec3::new(ix as Real * h, iy as Real * h, iz as Real * h);
                if q.x * q.x + q.y * q.y > rc * rc {
                    continue;
                }
                total += 1;
                let mut hit = false;
                grid.for_each_near(&q, |i| {
                    hit |= (pos[i] - q).norm_squared() < radius[i] * radius[i]
                });
                inside += hit as usize;
            }
        }
    }
    PackingStats {
        particles: pos.len(),
        solid_fraction: solid / (PI * rd * rd * t),
        core_solid_fraction: if total > 0 {
            inside as Real / total as Real
        } else {
            0.0
        },
        contact_coordination: 2.0 * touching as Real / pos.len() as Real,
        max_overlap: max_ov / model.r_min,
        mean_overlap: if n_ov > 0 {
            sum_ov / n_ov as Real / model.r_min
        } else {
            0.0
        },
        sweeps,
        seconds: 0.0,
    }
}
