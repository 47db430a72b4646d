//! The platen-loading driver every protocol shares: the top platen moves down, the bottom one
//! is fixed (or, with `loading.moving = "both"`, each closes at half the speed), ramped up
//! linearly over the first `loading.ramp_mm` of travel; curve sampling, peak detection and
//! the stopping rule.
//!
//! The platens close at `loading.velocity_m_s`. With the opt-in
//! `loading.elastic_velocity_m_s` they close at that speed on the elastic branch, until the
//! most loaded bond has reached `loading.slow_at` of its strength (looked at every 16 steps)
//! or a bond has broken, then slow linearly over 0.05 mm of travel. It is not the default: at
//! 2 m/s the disc is out of balance on that branch (README, "Quasi-static loading").
//!
//! Each curve sample holds the platen reactions averaged over the steps since the last
//! sample, and the protocol's own gauges (`Protocol::probe`). The peak is the maximum of a
//! 5-sample moving average of the mean platen force, taken before the protocol reports the
//! specimen cut through (`Protocol::cut`; the Brazilian disc's split). With
//! `until_split`, a protocol that can be cut stops once the platen has gone `post_split_mm`
//! past the cut; otherwise the run stops once that average has stayed below `stop_fraction`
//! of the peak (or the protocol's higher share, `Protocol::stop_fraction`) for 5 samples.
//! Either way it stops at `max_displacement_mm`.

use crate::engine::packing::PackingStats;
use crate::engine::world::World;
use crate::error::{Error, Result};
use crate::math::Real;
use crate::model::Model;
use serde::Serialize;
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
    /// The force dropped below the stop fraction of the peak.
    PostPeakDrop,
    /// A crack cut through the specimen and the platen went on by `post_split_mm`.
    Split,
    /// The platen reached `max_displacement_mm`.
    MaxDisplacement,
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

/// What a test adds to the shared loading.
pub trait Protocol {
    /// The protocol's gauge readings at one sample.
    type Probe: Copy;
    /// Reads the gauges.
    fn probe(&mut self, w: &World) -> Self::Probe;
    /// True once the specimen is cut through; asked every 10th sample once a bond has broken,
    /// and only if [`Protocol::can_cut`].
    fn cut(&mut self, w: &World) -> bool;
    /// Whether the specimen can be cut through (else the run stops on the post-peak drop).
    fn can_cut(&self) -> bool;
    /// The share of the peak below which the post-peak force ends the run, from the model's
    /// `stop_fraction`.
    fn stop_fraction(&self, model_stop: Real) -> Real {
        model_stop
    }
}

/// The state at the peak.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct AtPeak {
    /// Kinetic over strain energy.
    pub kinetic_ratio: Real,
    /// Particles touching the top and bottom platens.
    pub platen_contacts: [usize; 2],
    /// x-extent of the touching particle centres at the top and bottom platens [m].
    pub contact_width: [Real; 2],
    /// Platen travel taken up by the contact springs of both platens [m].
    pub indentation: Real,
}

/// A loaded run: the curve, the protocol's gauges, and what the driver found in them.
#[derive(Clone, Debug)]
pub struct Loaded<P> {
    /// The load curve.
    pub curve: Vec<Sample>,
    /// The gauges, one per sample.
    pub probes: Vec<P>,
    /// Index of the peak sample (the middle of its averaging window).
    pub peak_index: usize,
    /// Peak force [N] (smoothed).
    pub peak_force: Real,
    /// |F_top - F_bottom| / mean over the peak's averaging window.
    pub force_imbalance_at_peak: Real,
    /// Bonds broken by the peak.
    pub bonds_broken_at_peak: usize,
    /// Smoothed force [N] and travel [m] at the maximum before the first load drop of more
    /// than 5 % (`None` if the force never dropped so far).
    pub first_drop: Option<(Real, Real)>,
    /// The state at the peak.
    pub at_peak: AtPeak,
    /// Why the run ended.
    pub stop: StopReason,
    /// The force dropped below the stop fraction after the peak, or a cut ran through.
    pub post_peak: bool,
    /// Platen travel at which the platen began to slow from the elastic branch's speed [m] (0
    /// with one speed).
    pub slowed_at: Real,
}

/// How a run of any test went: its specimen, the steps, why it ended and its time.
#[derive(Clone, Debug, Serialize)]
pub struct Record {
    /// Packing quality.
    pub packing: PackingStats,
    /// Steps taken.
    pub steps: u64,
    /// Time step [s].
    pub dt: Real,
    /// Why the run ended.
    pub stop: StopReason,
    /// The force fell below the stop fraction after the peak, or a cut ran through.
    pub post_peak: bool,
    /// Wall-clock time [s].
    pub wall_s: Real,
    /// Specimen diameter [m] and its thickness (disc) or height (cylinder) [m].
    pub geometry: (Real, Real),
}

impl Record {
    /// The record of `run` on `w`, packed as `packing`, timed from `start`.
    pub fn of<P>(
        run: &Loaded<P>,
        w: &World,
        packing: PackingStats,
        start: Instant,
        geometry: (Real, Real),
    ) -> Record {
        Record {
            packing,
            steps: w.step,
            dt: w.dt,
            stop: run.stop,
            post_peak: run.post_peak,
            wall_s: start.elapsed().as_secs_f64(),
            geometry,
        }
    }
}

impl<P> Loaded<P> {
    /// Platen travel at the peak [m].
    pub fn peak_displacement(&self) -> Real {
        self.curve
            .get(self.peak_index)
            .map_or(0.0, |s| s.displacement)
    }
}

/// Most steps a test may need to reach its travel limit: 100 times the slowest test here
/// (4 x 10^5 steps at 0.125 m/s); beyond it a setting is absurd, not a run to wait for.
const MAX_STEPS: Real = 5e7;

const SMOOTH: usize = 5;
const HOLD: usize = 5;
const CUT_CHECK: usize = 10;
/// Steps between two looks at the bonds' failure ratio on the elastic branch.
const SLOW_CHECK: u64 = 16;
/// Platen travel over which the speed falls linearly from the elastic branch's to the test's
/// [m]: a sudden stop of the platen's dashpot force would dip the curve.
const SLOW_DOWN: Real = 0.05e-3;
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

/// Whether `w` can be loaded as `model` says: two platens, and a step count within
/// [`MAX_STEPS`].
fn feasible(model: &Model, w: &World) -> Result<()> {
    let l = &model.loading;
    let steps = (l.max_displacement + l.ramp) / (l.velocity * w.dt);
    if steps.is_nan() || steps > MAX_STEPS {
        return Err(Error::invalid(
            "numerics",
            format!(
                "the stable time step {:.2e} s needs about {steps:.1e} steps for {:.2} mm of platen travel, more than {MAX_STEPS:.0e}: a stiffness (bond.pbn, contact.normk, the platen) is far too high for the particles' mass, or the platen far too slow",
                w.dt,
                (l.max_displacement + l.ramp) / crate::math::MM
            ),
        ));
    }
    if w.platen_pair().is_none() {
        return Err(Error::invalid(
            "specimen",
            "a loading test needs the specimen between two platens",
        ));
    }
    Ok(())
}

/// The time the platens take to reach their elastic speed: a linear ramp over `ramp` of
/// travel takes twice that travel over the speed.
fn ramp_time(l: &crate::model::LoadingParams) -> Real {
    if l.ramp > 0.0 {
        2.0 * l.ramp / l.elastic_velocity
    } else {
        0.0
    }
}

/// The platens' closing speed at time `t`: the elastic speed after a linear ramp over
/// `t_ramp`, eased to the test speed over [`SLOW_DOWN`] of travel from `slowed`.
fn platen_speed(
    l: &crate::model::LoadingParams,
    slowed: Option<Real>,
    travel: Real,
    t: Real,
    t_ramp: Real,
) -> Real {
    let speed = match slowed {
        Some(at) => {
            let left = (1.0 - (travel - at) / SLOW_DOWN).max(0.0);
            l.velocity + (l.elastic_velocity - l.velocity) * left
        }
        None => l.elastic_velocity,
    };
    if t < t_ramp {
        speed * t / t_ramp
    } else {
        speed
    }
}

impl AtPeak {
    /// The state of `w` now, at a new peak.
    fn of(w: &World) -> AtPeak {
        let (bottom, top) = w.platen_pair().expect("checked before loading");
        let strain = w.strain_energy();
        AtPeak {
            kinetic_ratio: if strain > 0.0 {
                w.particles.kinetic_energy() / strain
            } else {
                0.0
            },
            platen_contacts: [top.touching, bottom.touching],
            contact_width: [top.span.1 - top.span.0, bottom.span.1 - bottom.span.0],
            indentation: w
                .platens
                .iter()
                .map(|pl| pl.indentation(&w.particles))
                .sum(),
        }
    }
}

/// |top − bottom| over their mean, in the moving average that ends at the peak sample.
fn imbalance(curve: &[Sample], peak_index: usize) -> Real {
    let window = &curve[peak_index + 1 - (peak_index + 1).min(SMOOTH)..=peak_index];
    let (top, bottom) = window.iter().fold((0.0, 0.0), |(a, b), s| {
        (a + s.force_top, b + s.force_bottom)
    });
    if top + bottom > 0.0 {
        2.0 * (top - bottom).abs() / (top + bottom)
    } else {
        0.0
    }
}

/// Loads `w` (built by `World::loaded` from `model`) until the stopping rule holds.
pub fn drive<T: Protocol>(
    model: &Model,
    w: &mut World,
    protocol: &mut T,
    mut progress: impl FnMut(Progress),
) -> Result<Loaded<T::Probe>> {
    feasible(model, w)?;
    let l = &model.loading;
    let dt = w.dt;
    let per_sample = |v: Real| ((l.sample / (v * dt)).round() as u64).max(1);
    let fast = l.elastic_velocity > l.velocity;
    let mut slowed: Option<Real> = None;
    let mut every = per_sample(l.elastic_velocity);
    let mut since = 0u64;
    let t_ramp = ramp_time(l);
    let cuts = l.until_split && protocol.can_cut();
    let stop_fraction = protocol.stop_fraction(l.stop_fraction);
    let mut curve: Vec<Sample> = Vec::new();
    let mut probes = Vec::new();
    let (mut peak, mut peak_index) = (0.0, 0usize);
    let mut at_peak = AtPeak::default();
    let mut below = 0usize;
    let mut post_peak = false;
    let mut cut_at: Option<Real> = None;
    let mut window = Window::default();
    let mut first_drop = None;
    let stop = loop {
        let v = platen_speed(l, slowed, w.travel, w.step as Real * w.dt, t_ramp);
        w.close_platens(v, l.moving);
        w.step(model)?;
        let (bottom, top) = w.platen_pair().expect("checked before the loop");
        window.add(top.force, bottom.force);
        if fast
            && slowed.is_none()
            && (!w.cracks.is_empty()
                || (w.step.is_multiple_of(SLOW_CHECK)
                    && w.bonds.utilisation(&w.particles) >= l.slow_at))
        {
            slowed = Some(w.travel);
            every = per_sample(l.velocity);
        }
        since += 1;
        if since < every {
            continue;
        }
        since = 0;
        let (force_top, force_bottom) = window.take();
        let s = Sample {
            displacement: w.travel,
            force_top,
            force_bottom,
            broken: w.cracks.len(),
        };
        curve.push(s);
        probes.push(protocol.probe(w));
        let k0 = curve.len().saturating_sub(SMOOTH);
        let f = curve[k0..].iter().map(Sample::force).sum::<Real>() / (curve.len() - k0) as Real;
        if f > peak && cut_at.is_none() {
            peak = f;
            peak_index = curve.len() - 1;
            at_peak = AtPeak::of(w);
            below = 0;
        } else if f < stop_fraction * peak {
            below += 1;
        } else {
            below = 0;
        }
        // Without a broken bond a drop is a transient of the platen's speed, not a crack.
        if first_drop.is_none() && !w.cracks.is_empty() && f < FIRST_DROP * peak {
            let at = curve[peak_index.saturating_sub(SMOOTH / 2)].displacement;
            first_drop = Some((peak, at));
        }
        progress(Progress {
            displacement: w.travel,
            max_displacement: l.max_displacement,
            force: s.force(),
            peak,
            world: w,
        });
        // The cut test is cheap next to the run, but not free: look every 10th sample.
        if cuts
            && cut_at.is_none()
            && !w.cracks.is_empty()
            && curve.len().is_multiple_of(CUT_CHECK)
            && protocol.cut(w)
        {
            cut_at = Some(w.travel);
        }
        if below >= HOLD {
            post_peak = true;
            if !cuts {
                break StopReason::PostPeakDrop;
            }
        }
        if cut_at.is_some_and(|t| w.travel >= t + l.post_split) {
            post_peak = true;
            break StopReason::Split;
        }
        if w.travel >= l.max_displacement {
            break StopReason::MaxDisplacement;
        }
    };
    Ok(Loaded {
        force_imbalance_at_peak: imbalance(&curve, peak_index),
        bonds_broken_at_peak: curve.get(peak_index).map_or(0, |s| s.broken),
        // The peak sample sits mid-window of the moving average.
        peak_index: peak_index.saturating_sub(SMOOTH / 2),
        peak_force: peak,
        first_drop,
        at_peak,
        stop,
        post_peak,
        slowed_at: slowed.unwrap_or(0.0),
        curve,
        probes,
    })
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
