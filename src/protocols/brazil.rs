//! The Brazilian test protocol: platen loading, curve sampling, peak detection, the stopping
//! rule, and the `Measurements` a run returns.
//!
//! The top platen moves down at `loading.velocity_m_s`, ramped up linearly over the first
//! `loading.ramp_mm` of travel; the bottom platen is fixed. Each curve sample holds the
//! platen reactions averaged over the steps since the last sample; the force is the mean of
//! the two; σ = 2P / (π D t) (ISRM 1978). The peak is the maximum of a 5-sample moving
//! average, taken before a crack has cut through the disc (`failure`; the splitting load:
//! once split, the halves carry load only by crushing at the platens, which is no tensile
//! strength). With `until_split` the run stops once the platen has gone `post_split_mm` past
//! the through-crack, so that secondary cracks and branches can form; without it, once that
//! average has stayed below `stop_fraction` of the peak for 5 samples. Either way it stops at
//! `max_displacement_mm`.

use crate::engine::packing::PackingStats;
use crate::engine::world::World;
use crate::error::Result;
use crate::io::config::Config;
use crate::math::{Real, KN, MM, MPA};
use crate::model::Model;
use crate::protocols::failure::{self, FailureReport, Thresholds};
use serde::Serialize;
use std::f64::consts::PI;
use std::time::Instant;

/// One point of the load curve.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Sample {
    /// Top-platen travel [m].
    pub displacement: Real,
    /// Reaction on the top platen [N].
    pub force_top: Real,
    /// Reaction on the bottom platen [N].
    pub force_bottom: Real,
    /// Bonds broken so far.
    pub broken: usize,
}

impl Sample {
    /// Mean platen force [N].
    pub fn force(&self) -> Real {
        0.5 * (self.force_top + self.force_bottom)
    }
}

/// Why the run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum StopReason {
    /// Without `until_split`: the force dropped below the stop fraction of the peak.
    PostPeakDrop,
    /// A crack cut through the disc and the platen went on by `post_split_mm`.
    Split,
    /// The platen reached `max_displacement_mm`.
    MaxDisplacement,
}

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
    /// Bonds at the start.
    pub bonds: usize,
    /// Bonds broken by the peak.
    pub bonds_broken_at_peak: usize,
    /// Platen travel at the first bond break [m] (`None` if none broke).
    pub first_break: Option<Real>,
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
    /// Packing quality.
    pub packing: PackingStats,
    /// Steps taken.
    pub steps: u64,
    /// Time step [s].
    pub dt: Real,
    /// Why the run ended.
    pub stop: StopReason,
    /// The force dropped below the stop fraction after the peak, or a crack ran through.
    pub post_peak: bool,
    /// Wall-clock time [s].
    pub wall_s: Real,
    /// Disc diameter [m] and thickness [m].
    pub geometry: (Real, Real),
}

/// Progress of a run at one curve sample, for a progress bar or a probe.
#[derive(Clone, Copy, Debug)]
pub struct Progress<'a> {
    /// Platen travel [m].
    pub displacement: Real,
    /// Travel limit [m].
    pub max_displacement: Real,
    /// Current mean force [N].
    pub force: Real,
    /// Peak so far [N].
    pub peak: Real,
    /// The specimen now.
    pub world: &'a World,
}

const SMOOTH: usize = 5;
const HOLD: usize = 5;
const SPLIT_CHECK: usize = 10;
/// A load drop is a fall of the smoothed force below this fraction of its running maximum.
const FIRST_DROP: Real = 0.95;

/// Platen reactions summed over the steps since the last sample.
#[derive(Clone, Copy, Debug, Default)]
struct Window {
    top: Real,
    bottom: Real,
    steps: u32,
}

impl Window {
    fn add(&mut self, top: Real, bottom: Real) {
        self.top += top;
        self.bottom += bottom;
        self.steps += 1;
    }

    /// The mean top and bottom reactions since the last call.
    fn take(&mut self) -> (Real, Real) {
        let n = self.steps.max(1) as Real;
        let means = (self.top / n, self.bottom / n);
        *self = Window::default();
        means
    }
}

/// Runs the Brazilian test of `model`, reporting progress at every sample.
pub fn run(model: &Model, progress: impl FnMut(Progress)) -> Result<(Measurements, World)> {
    let start = Instant::now();
    let (w, packing) = World::brazilian(model)?;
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

/// Runs the Brazilian test on a specimen `w` already built from `model` (`World::brazilian`);
/// `wall_s` counts from `start`.
pub fn run_on(
    model: &Model,
    mut w: World,
    packing: PackingStats,
    start: Instant,
    mut progress: impl FnMut(Progress),
) -> Result<(Measurements, World)> {
    let l = &model.loading;
    let per_sample = ((l.sample / (l.velocity * w.dt)).round() as u64).max(1);
    let t_ramp = if l.ramp > 0.0 {
        2.0 * l.ramp / l.velocity
    } else {
        0.0
    };
    let th = Thresholds {
        link: 1.5 * (model.r_min + model.r_max),
        layer_angle: model.layers.as_ref().map(|x| x.angle),
        radius: model.disc_radius,
        centre_y: 0.5 * (w.platens[0].y + w.platens[1].y) + 0.5 * w.travel,
    };
    let mut curve: Vec<Sample> = Vec::new();
    let (mut peak, mut peak_index) = (0.0, 0usize);
    let (mut peak_ke, mut peak_contacts, mut peak_width) = (0.0, [0, 0], [0.0, 0.0]);
    let mut below = 0usize;
    let mut post_peak = false;
    let mut split_at: Option<Real> = None;
    let mut window = Window::default();
    let mut first_drop = None;
    let stop = loop {
        let t = w.step as Real * w.dt;
        let v = if t < t_ramp {
            l.velocity * t / t_ramp
        } else {
            l.velocity
        };
        w.platens[1].velocity = -v;
        w.step(model)?;
        window.add(w.platens[1].force, w.platens[0].force);
        if !w.step.is_multiple_of(per_sample) {
            continue;
        }
        let (force_top, force_bottom) = window.take();
        let s = Sample {
            displacement: w.travel,
            force_top,
            force_bottom,
            broken: w.cracks.len(),
        };
        curve.push(s);
        let k0 = curve.len().saturating_sub(SMOOTH);
        let f = curve[k0..].iter().map(Sample::force).sum::<Real>() / (curve.len() - k0) as Real;
        if f > peak && split_at.is_none() {
            peak = f;
            peak_index = curve.len() - 1;
            let strain = w.strain_energy();
            peak_ke = if strain > 0.0 {
                w.particles.kinetic_energy() / strain
            } else {
                0.0
            };
            peak_contacts = [w.platens[1].touching, w.platens[0].touching];
            peak_width = [
                w.platens[1].span.1 - w.platens[1].span.0,
                w.platens[0].span.1 - w.platens[0].span.0,
            ];
            below = 0;
        } else if f < l.stop_fraction * peak {
            below += 1;
        } else {
            below = 0;
        }
        if first_drop.is_none() && f < FIRST_DROP * peak {
            let at = curve[peak_index.saturating_sub(SMOOTH / 2)].displacement;
            first_drop = Some((peak, at));
        }
        progress(Progress {
            displacement: w.travel,
            max_displacement: l.max_displacement,
            force: s.force(),
            peak,
            world: &w,
        });
        // The classifier is cheap next to the run, but not free: look every 10th sample.
        if l.until_split
            && split_at.is_none()
            && !w.cracks.is_empty()
            && curve.len().is_multiple_of(SPLIT_CHECK)
            && classify(&w, th).split
        {
            split_at = Some(w.travel);
        }
        if below >= HOLD {
            post_peak = true;
            if !l.until_split {
                break StopReason::PostPeakDrop;
            }
        }
        if split_at.is_some_and(|t| w.travel >= t + l.post_split) {
            post_peak = true;
            break StopReason::Split;
        }
        if w.travel >= l.max_displacement {
            break StopReason::MaxDisplacement;
        }
    };
    // The peak sample sits mid-window of the moving average.
    let centre = peak_index.saturating_sub(SMOOTH / 2);
    let window = &curve[peak_index + 1 - (peak_index + 1).min(SMOOTH)..=peak_index];
    let (top, bottom) = window.iter().fold((0.0, 0.0), |(a, b), s| {
        (a + s.force_top, b + s.force_bottom)
    });
    let imbalance = if top + bottom > 0.0 {
        2.0 * (top - bottom).abs() / (top + bottom)
    } else {
        0.0
    };
    let (d, t) = (model.diameter(), model.thickness);
    let failure = classify(&w, th);
    let n = w.particles.len();
    let m = Measurements {
        peak_index: centre,
        peak_force: peak,
        tensile_strength: 2.0 * peak / (PI * d * t),
        peak_displacement: curve.get(centre).map_or(0.0, |s| s.displacement),
        force_imbalance_at_peak: imbalance,
        kinetic_ratio_at_peak: peak_ke,
        platen_contacts_at_peak: peak_contacts,
        contact_width_at_peak: peak_width,
        bonds: w.bonds_created,
        bonds_broken_at_peak: curve.get(peak_index).map_or(0, |s| s.broken),
        first_break: w.cracks.first().map(|c| c.displacement),
        first_drop,
        bonds_broken: w.cracks.len(),
        bonds_broken_tension: w
            .cracks
            .iter()
            .filter(|c| c.mode == crate::engine::laws::bond::Mode::Tension)
            .count(),
        coordination: 2.0 * w.bonds_created as Real / n as Real,
        failure,
        packing,
        steps: w.step,
        dt: w.dt,
        stop,
        post_peak,
        wall_s: start.elapsed().as_secs_f64(),
        geometry: (d, t),
        curve,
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
        2.0 * f / (PI * self.geometry.0 * self.geometry.1) / MPA
    }
}

#[cfg(test)]
mod tests {
    use super::Window;

    #[test]
    fn a_sample_holds_the_mean_reactions_of_its_interval() {
        let mut w = Window::default();
        for (top, bottom) in [(1.0, 10.0), (2.0, 20.0), (6.0, 30.0)] {
            w.add(top, bottom);
        }
        assert_eq!(w.take(), (3.0, 20.0));
        w.add(5.0, 7.0);
        assert_eq!(w.take(), (5.0, 7.0), "the next interval starts afresh");
    }
}
