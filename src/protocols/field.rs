//! The elastic-field check: the stress in windows along and across the loaded diameter,
//! from the bond and contact forces, against Hondros's (1959) solution for a disc loaded
//! over an arc.
//!
//! A window is a box through the whole thickness; its stress is the Love-Weber average
//! σ = (1/V) Σ_c sym(f_A ⊗ (x_B - x_A)) over the intact bonds and touching contacts whose
//! midpoint lies in it (f_A the elastic force on A, tension positive; dashpots left out).
//! Stresses are given in units of the nominal σ0 = 2P / (π D t). Hondros's arc half-angle α
//! comes from the measured contact width: sin α = (width / 2) / R. Windows stop at 0.8 R
//! from the centre, so no platen contact falls in one.

use crate::engine::world::World;
use crate::error::Result;
use crate::math::{Real, Vec3};
use crate::model::Model;
use crate::protocols::brazil::{self, Progress};
use rayon::prelude::*;
use serde::Serialize;
use std::f64::consts::PI;

/// A diameter of the disc.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Line {
    /// The loaded diameter (x = 0), positions along y.
    Loaded,
    /// The diameter across it (y = 0), positions along x.
    Across,
}

impl Line {
    /// Its name in tables.
    pub fn label(self) -> &'static str {
        match self {
            Line::Loaded => "loaded",
            Line::Across => "across",
        }
    }
}

/// Window positions along each line, in R.
pub const POSITIONS: [Real; 9] = [-0.8, -0.6, -0.4, -0.2, 0.0, 0.2, 0.4, 0.6, 0.8];

/// Hondros's (σ_xx, σ_yy) / σ0 at ρ = r / R on `line`, for a load spread over an arc of
/// half-angle `alpha` [rad] (tension positive).
pub fn hondros(line: Line, rho: Real, alpha: Real) -> (Real, Real) {
    let a = alpha.max(1e-6);
    let r2 = rho * rho;
    let (first, ratio) = match line {
        Line::Loaded => (
            (1.0 - r2) * (2.0 * a).sin() / (1.0 - 2.0 * r2 * (2.0 * a).cos() + r2 * r2),
            (1.0 + r2) / (1.0 - r2),
        ),
        Line::Across => (
            (1.0 - r2) * (2.0 * a).sin() / (1.0 + 2.0 * r2 * (2.0 * a).cos() + r2 * r2),
            (1.0 - r2) / (1.0 + r2),
        ),
    };
    let second = (ratio * a.tan()).atan();
    ((first - second) / a, -(first + second) / a)
}

/// Mean in-plane stress (σ_xx, σ_yy, σ_xy) [Pa] in the box of half-sizes `half` (x, y) [m]
/// about `centre` (x, y) [m], through the thickness `thickness` [m].
pub fn window(w: &World, centre: (Real, Real), half: (Real, Real), thickness: Real) -> [Real; 3] {
    let p = &w.particles;
    let inside = |a: Vec3, b: Vec3| {
        let m = 0.5 * (a + b);
        (m.x - centre.0).abs() <= half.0 && (m.y - centre.1).abs() <= half.1
    };
    let mut s = [0.0; 3];
    let mut add = |f: Vec3, l: Vec3| {
        s[0] += f.x * l.x;
        s[1] += f.y * l.y;
        s[2] += 0.5 * (f.x * l.y + f.y * l.x);
    };
    let b = &w.bonds;
    for k in 0..b.len() {
        let (c, st) = (b.core(k), b.state(k));
        let (a, bb) = (p.pos[c.i as usize], p.pos[c.j as usize]);
        if inside(a, bb) {
            let l = bb - a;
            let len = l.norm();
            add(l / len * (c.k[0] * (len - c.l0)) + st.fs, l);
        }
    }
    for q in &w.contacts.pairs {
        let (i, j) = (q.i as usize, q.j as usize);
        let l = p.pos[j] - p.pos[i];
        let len = l.norm();
        let delta = p.radius[i] + p.radius[j] - len - q.state.offset;
        if delta > 0.0 && inside(p.pos[i], p.pos[j]) {
            add(-l / len * (q.params.kn * delta) + q.state.ft, l);
        }
    }
    let v = 4.0 * half.0 * half.1 * thickness;
    s.map(|x| x / v)
}

/// The stress profiles of one specimen at one load, in units of σ0.
#[derive(Clone, Debug, Serialize)]
pub struct Profiles {
    /// Mean platen force P [N].
    pub force: Real,
    /// Arc half-angle α from the contact width [rad].
    pub alpha: Real,
    /// (σ_xx, σ_yy) / σ0 at [`POSITIONS`] on the loaded line, then on the line across.
    pub stress: [[(Real, Real); POSITIONS.len()]; 2],
}

/// The windows' profiles of `w` under the mean platen force `force` [N].
pub fn profiles(model: &Model, w: &World, force: Real) -> Profiles {
    let (r, t) = (model.disc_radius, model.thickness);
    let sigma0 = 2.0 * force / (PI * 2.0 * r * t);
    let centre_y = w.mid_plane();
    let width = 0.5
        * w.platens
            .iter()
            .map(|pl| pl.span.1 - pl.span.0)
            .sum::<Real>();
    let mut stress = [[(0.0, 0.0); POSITIONS.len()]; 2];
    for (k, &rho) in POSITIONS.iter().enumerate() {
        let loaded = window(w, (0.0, centre_y + rho * r), (0.2 * r, 0.1 * r), t);
        let across = window(w, (rho * r, centre_y), (0.1 * r, 0.2 * r), t);
        stress[0][k] = (loaded[0] / sigma0, loaded[1] / sigma0);
        stress[1][k] = (across[0] / sigma0, across[1] / sigma0);
    }
    Profiles {
        force,
        alpha: (0.5 * width / r).min(1.0).asin(),
        stress,
    }
}

/// Profiles of one seed: at the last sample before the first bond broke, and where the peak
/// was last raised.
#[derive(Clone, Debug, Serialize)]
pub struct Seed {
    /// Packing seed.
    pub seed: u64,
    /// Before the first break.
    pub elastic: Profiles,
    /// At the peak.
    pub peak: Profiles,
}

/// Runs the Brazilian test of `model` for each seed and records both sets of profiles.
pub fn measure(model: &Model, seeds: &[u64]) -> Result<Vec<Seed>> {
    seeds
        .par_iter()
        .map(|&seed| {
            let m = Model {
                seed,
                ..model.clone()
            };
            let (mut elastic, mut peak, mut best) = (None, None, 0.0);
            brazil::run(&m, |p: Progress| {
                if p.world.cracks.is_empty() {
                    elastic = Some(profiles(&m, p.world, p.force));
                }
                if p.peak > best {
                    best = p.peak;
                    peak = Some(profiles(&m, p.world, p.force));
                }
            })?;
            let none = || crate::error::Error::invalid("loading", "the run took no curve sample");
            Ok(Seed {
                seed,
                elastic: elastic.ok_or_else(none)?,
                peak: peak.ok_or_else(none)?,
            })
        })
        .collect()
}

/// One row of the comparison: a window, the seeds' mean and standard error, Hondros.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    /// The line.
    pub line: Line,
    /// Hondros's arc half-angle, the seeds' mean [rad].
    pub alpha: Real,
    /// Position on it, in R.
    pub position: Real,
    /// Mean σ_xx / σ0 over seeds, its standard error, and Hondros's value.
    pub sxx: (Real, Real, Real),
    /// Mean σ_yy / σ0 over seeds, its standard error, and Hondros's value.
    pub syy: (Real, Real, Real),
}

/// The seeds' profiles of one load level (`pick` chooses it) beside Hondros at the seeds'
/// mean α.
pub fn rows(seeds: &[Seed], pick: impl Fn(&Seed) -> &Profiles) -> Vec<Row> {
    let n = seeds.len() as Real;
    let alpha = seeds.iter().map(|s| pick(s).alpha).sum::<Real>() / n;
    let stat = |v: Vec<Real>| crate::math::mean_se(&v);
    let mut out = Vec::new();
    for (l, line) in [Line::Loaded, Line::Across].into_iter().enumerate() {
        for (k, &rho) in POSITIONS.iter().enumerate() {
            let (xx, yy): (Vec<Real>, Vec<Real>) =
                seeds.iter().map(|s| pick(s).stress[l][k]).unzip();
            let (hx, hy) = hondros(line, rho.abs(), alpha);
            let ((mx, ex), (my, ey)) = (stat(xx), stat(yy));
            out.push(Row {
                line,
                alpha,
                position: rho,
                sxx: (mx, ex, hx),
                syy: (my, ey, hy),
            });
        }
    }
    out
}

/// The comparison as a markdown table, one row per window.
pub fn table(title: &str, rows: &[Row], seeds: usize) -> String {
    let mut s = format!(
        "{title} ({seeds} seeds; mean ± standard error, in units of 2P/(πDt); tension positive)\n\n\
         | line | position / R | σ_xx | Hondros | σ_yy | Hondros |\n|---|---|---|---|---|---|\n"
    );
    for r in rows {
        s.push_str(&format!(
            "| {} | {:+.1} | {:+.2} ± {:.2} | {:+.2} | {:+.2} ± {:.2} | {:+.2} |\n",
            r.line.label(),
            r.position,
            r.sxx.0,
            r.sxx.1,
            r.sxx.2,
            r.syy.0,
            r.syy.1,
            r.syy.2
        ));
    }
    s
}
