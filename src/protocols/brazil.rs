//! The Brazilian test: a disc loaded across its diameter by the shared platen driver
//! (`loading`), σ = 2P / (π D t) (ISRM 1978), and the `Measurements` a run returns.
//!
//! By default the run ends as a lab machine ends it, once the force has fallen below
//! `loading.stop_fraction` of the peak, and the failure mode is read off that end state, as
//! the lab reads it off the broken specimen. With `until_split` the disc is watched for the
//! cut instead (`failure`): the peak is the splitting load, taken before the cut (once split,
//! the halves carry load only by crushing at the platens, which is no tensile strength), and
//! the run goes on `post_split_mm` past the cut.
//!
//! Displacements in the curve and at the peak are what the lab would read: the platen
//! travel plus the `test_system` terms (seating, machine compliance; zero by default).

use crate::engine::packing::{self, PackingStats};
use crate::engine::world::World;
use crate::error::{Error, Result};
use crate::io::config::Config;
use crate::io::keyword;
use crate::math::{Real, KN, MM, MPA};
use crate::model::Model;
use crate::protocols::failure::{self, FailureReport, Thresholds};
use crate::protocols::loading::{self, Protocol, Record};
pub use crate::protocols::loading::{Progress, Sample, StopReason};
use serde::Serialize;
use std::f64::consts::PI;
use std::time::Instant;

/// Everything measured in one Brazilian test.
#[derive(Clone, Debug, Serialize)]
pub struct Measurements {
    /// The load curve.
    pub curve: Vec<Sample>,
    /// Index of the peak sample.
    pub peak_index: usize,
    /// Peak force P [N] (smoothed).
    pub peak_force: Real,
    /// 2P / (π D t) [Pa].
    pub tensile_strength: Real,
    /// Platen travel at the peak [m].
    pub peak_displacement: Real,
    /// |F_top - F_bottom| / mean at the peak.
    pub force_imbalance_at_peak: Real,
    /// Kinetic over bond strain energy at the peak.
    pub kinetic_ratio_at_peak: Real,
    /// Particles touching the top and bottom platens at the peak.
    pub platen_contacts_at_peak: [usize; 2],
    /// Width (x-extent of touching particle centres) of the top and bottom contact zones at the peak [m].
    pub contact_width_at_peak: [Real; 2],
    /// Platen travel taken up by the platen contact springs at the peak [m]; the rest of the
    /// travel is the disc's own shortening.
    pub platen_indentation_at_peak: Real,
    /// Bonds at the start.
    pub bonds: usize,
    /// Bonds broken by the peak.
    pub bonds_broken_at_peak: usize,
    /// Platen travel at the first bond break [m] (`None` if none broke).
    pub first_break: Option<Real>,
    /// Platen travel at which the platen began to slow from the elastic branch's speed [m] (0
    /// with one speed).
    pub slowed_at: Real,
    /// Smoothed force [N] and travel [m] at the maximum before the first load drop of more
    /// than 5 % (`None` if the force never dropped so far). A brittle disc that splits at
    /// once has it at its peak; a saw-tooth climb has it below.
    pub first_drop: Option<(Real, Real)>,
    /// Bonds broken by the end.
    pub bonds_broken: usize,
    /// Of those, broken in tension.
    pub bonds_broken_tension: usize,
    /// Bonds per particle at the start.
    pub coordination: Real,
    /// Failure classification at the end.
    pub failure: FailureReport,
    /// How the run went; its geometry is the disc's diameter and thickness [m].
    #[serde(flatten)]
    pub run: Record,
}

/// The disc's part of the protocol: no gauges, cut through by a through-crack.
struct Disc {
    th: Thresholds,
    until_split: bool,
    /// The classification when the disc was first found cut through.
    at_cut: Option<FailureReport>,
}

impl Protocol for Disc {
    type Probe = ();
    fn probe(&mut self, _: &World) {}
    fn cut(&mut self, w: &World) -> bool {
        let r = classify(w, self.th);
        let split = r.split;
        if split && self.at_cut.is_none() {
            self.at_cut = Some(r);
        }
        split
    }
    fn can_cut(&self) -> bool {
        self.until_split
    }
}

/// The number of particles of the disc of `model` (drawn, not packed).
pub fn particles(model: &Model) -> usize {
    packing::count(model, model.disc_radius, model.thickness)
}

/// Packs and bonds the disc of `model` between two platens touching it.
pub fn specimen(model: &Model) -> Result<(World, PackingStats)> {
    let (particles, stats) = packing::pack(model)?;
    Ok((World::loaded(model, particles), stats))
}

/// The LS-DYNA deck of the Brazilian test of `c` on its packing (seed `c.seed`): the specimen
/// this run would build, in deck units (`keyword::deck`).
pub fn deck(c: &Config) -> Result<String> {
    let (w, _) = specimen(&Model::from_config(c)?)?;
    let p = &w.particles;
    let spheres = (0..p.len())
        .map(|i| keyword::Sphere {
            pos: [p.pos[i].x / MM, p.pos[i].y / MM, p.pos[i].z / MM],
            radius: p.radius[i] / MM,
            mass: p.mass[i],
            inertia: 1.0 / p.inv_inertia[i] / (MM * MM),
        })
        .collect();
    let (bottom, top) = w
        .platen_pair()
        .ok_or_else(|| Error::invalid("specimen", "a Brazilian disc between two platens"))?;
    let faces = (bottom.y / MM, top.y / MM);
    Ok(keyword::deck(c, &keyword::Specimen { spheres, faces }))
}

/// Runs the Brazilian test of `model`, reporting progress at every sample.
pub fn run(model: &Model, progress: impl FnMut(Progress)) -> Result<(Measurements, World)> {
    let start = Instant::now();
    let (w, packing) = specimen(model)?;
    run_on(model, w, packing, start, progress)
}

/// Runs the Brazilian test of every config, in parallel; `done` is called after each run.
pub fn run_configs(configs: &[&Config], done: &(dyn Fn() + Sync)) -> Vec<Result<Measurements>> {
    use rayon::prelude::*;
    configs
        .par_iter()
        .map(|c| {
            let r = run(&Model::from_config(c)?, |_| {}).map(|r| r.0);
            done();
            r
        })
        .collect()
}

/// Runs the Brazilian test on a specimen `w` already built from `model` (`specimen`);
/// `wall_s` counts from `start`.
pub fn run_on(
    model: &Model,
    mut w: World,
    packing: PackingStats,
    start: Instant,
    progress: impl FnMut(Progress),
) -> Result<(Measurements, World)> {
    let sink = model.loading.moving.sink();
    let th = Thresholds {
        link: 1.5 * (model.r_min + model.r_max),
        layer_angle: model.layers.as_ref().map(|x| x.angle),
        radius: model.disc_radius,
        centre_y: w.mid_plane() + sink * w.travel,
        sink,
    };
    let mut disc = Disc {
        th,
        until_split: model.loading.until_split,
        at_cut: None,
    };
    let mut run = loading::drive(model, &mut w, &mut disc, progress)?;
    // The lab reads the displacement through its test system: seating and compliance.
    let ts = model.test_system;
    for s in &mut run.curve {
        s.displacement = ts.reading(s.displacement, s.force());
    }
    run.first_drop = run.first_drop.map(|(f, u)| (f, ts.reading(u, f)));
    let (d, t) = (model.diameter(), model.thickness);
    let failure = failure::settle(classify(&w, th), disc.at_cut.as_ref());
    let n = w.particles.len();
    let m = Measurements {
        peak_index: run.peak_index,
        peak_force: run.peak_force,
        tensile_strength: 2.0 * run.peak_force / (PI * d * t),
        peak_displacement: run.peak_displacement(),
        force_imbalance_at_peak: run.force_imbalance_at_peak,
        kinetic_ratio_at_peak: run.at_peak.kinetic_ratio,
        platen_contacts_at_peak: run.at_peak.platen_contacts,
        contact_width_at_peak: run.at_peak.contact_width,
        platen_indentation_at_peak: run.at_peak.indentation,
        bonds: w.bonds_created,
        bonds_broken_at_peak: run.bonds_broken_at_peak,
        first_break: w.cracks.first().map(|c| c.displacement),
        slowed_at: run.slowed_at,
        first_drop: run.first_drop,
        bonds_broken: w.cracks.len(),
        bonds_broken_tension: w
            .cracks
            .iter()
            .filter(|c| c.mode == crate::engine::laws::bond::Mode::Tension)
            .count(),
        coordination: 2.0 * w.bonds_created as Real / n as Real,
        failure,
        run: Record::of(&run, &w, packing, start, (d, t)),
        curve: run.curve,
    };
    Ok((m, w))
}

/// Classifies the damage of `w`.
fn classify(w: &World, th: Thresholds) -> FailureReport {
    let intact: Vec<(u32, u32)> = w.bonds.pairs().collect();
    let d = failure::Damage {
        cracks: &w.cracks,
        pos: &w.particles.pos,
        intact: &intact,
        travel: w.travel,
    };
    failure::classify(&d, th)
}

impl Measurements {
    /// Peak force [kN].
    pub fn peak_force_kn(&self) -> Real {
        self.peak_force / KN
    }
    /// Tensile strength [MPa].
    pub fn tensile_strength_mpa(&self) -> Real {
        self.tensile_strength / MPA
    }
    /// Displacement at peak [mm].
    pub fn peak_displacement_mm(&self) -> Real {
        self.peak_displacement / MM
    }
    /// Nominal stress 2F / (π D t) of a force `f` [N], in MPa.
    pub fn stress_mpa(&self, f: Real) -> Real {
        2.0 * f / (PI * self.run.geometry.0 * self.run.geometry.1) / MPA
    }
}
