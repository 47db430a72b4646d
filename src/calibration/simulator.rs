//! The simulator a calibration and a diagnosis call: a config and the tests its targets need
//! in, one `RunSummary` of named measures out. Tests swap in a stand-in.

use crate::engine::world::PARALLEL_PARTICLES;
use crate::error::Error;
use crate::io::config::Config;
use crate::math::{GPA, MM};
use crate::measure::{Measure, Test};
use crate::model::Model;
use crate::protocols::failure::FailureMode;
use crate::protocols::{brazil, ucs};
use crate::record;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

/// What the calibration keeps of one simulation (one config and seed, every test it needed).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    /// Measured values by name, in the lab's units.
    pub values: BTreeMap<Measure, f64>,
    /// Brazilian failure mode.
    pub failure_mode: FailureMode,
    /// Brazilian disc crushed at a platen.
    pub crushing: bool,
    /// Every test's force dropped after its peak (otherwise its strength is a lower bound).
    pub post_peak: bool,
    /// Why the run failed (unstable, ...), if it did; then there are no values.
    pub error: Option<String>,
    /// Wall time [s].
    pub wall_s: f64,
    /// What `diagnose` reads beside the measures, not kept in the ledger.
    #[serde(skip)]
    pub detail: Detail,
}

/// The parts of a run that `diagnose` reads beside the measures.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Detail {
    /// The Brazilian rising curve up to its peak: platen travel [mm], force [kN].
    pub curve: Vec<(f64, f64)>,
    /// The platen contacts' indentation at the Brazilian peak [mm].
    pub indentation_mm: f64,
    /// The compression test's modulus read from the platen travel [GPa].
    pub platen_modulus_gpa: Option<f64>,
}

impl RunSummary {
    /// A failed run and its reason.
    pub fn failed(reason: String, wall_s: f64) -> RunSummary {
        RunSummary {
            values: BTreeMap::new(),
            failure_mode: FailureMode::None,
            crushing: false,
            post_peak: false,
            error: Some(reason),
            wall_s,
            detail: Detail::default(),
        }
    }

    /// The value of `m`, if measured.
    pub fn get(&self, m: Measure) -> Option<f64> {
        self.values.get(&m).copied()
    }

    /// Brazilian tensile strength [MPa] (0 when not measured).
    pub fn strength(&self) -> f64 {
        self.get(Measure::TensileStrength).unwrap_or(0.0)
    }

    /// Displacement at the Brazilian peak [mm] (0 when not measured).
    pub fn displacement(&self) -> f64 {
        self.get(Measure::PeakDisplacement).unwrap_or(0.0)
    }
}

/// The simulator the objective calls.
pub type Simulator = Arc<dyn Fn(&Config, &[Test]) -> RunSummary + Send + Sync>;

/// Travel of the simulations in flight, for a progress display: `watch(id, Some(mm))` as a
/// run advances, `watch(id, None)` when it ends; ids are distinct per run.
pub type Watch = Arc<dyn Fn(u64, Option<f64>) + Send + Sync>;

/// Whether a run of `config` on `tests` steps on every thread of the pool: one of its
/// specimens has [`PARALLEL_PARTICLES`] or more (a config that makes no model: no).
pub fn steps_in_parallel(config: &Config, tests: &[Test]) -> bool {
    Model::from_config(config).is_ok_and(|m| {
        tests.iter().any(|t| {
            let n = match t {
                Test::Brazil => brazil::particles(&m),
                Test::Ucs => ucs::particles(&m),
            };
            n >= PARALLEL_PARTICLES
        })
    })
}

/// The real simulator; an error becomes a summary with its reason.
pub fn simulator() -> Simulator {
    watched(Arc::new(|_, _| {}))
}

/// [`simulator`], reporting the platen travel of each run to `watch`.
pub fn watched(watch: Watch) -> Simulator {
    let next = Arc::new(AtomicU64::new(0));
    Arc::new(move |c: &Config, tests: &[Test]| {
        let id = next.fetch_add(1, Ordering::Relaxed);
        let t = std::time::Instant::now();
        let result = Model::from_config(c).and_then(|m| {
            let mut s = RunSummary {
                values: BTreeMap::new(),
                failure_mode: FailureMode::None,
                crushing: false,
                post_peak: true,
                error: None,
                wall_s: 0.0,
                detail: Detail::default(),
            };
            for test in tests {
                let seen = |d: f64| watch(id, Some(d / MM));
                match test {
                    Test::Brazil => {
                        let (r, _) = brazil::run(&m, |p| seen(p.displacement))?;
                        s.values
                            .insert(Measure::TensileStrength, r.tensile_strength_mpa());
                        s.values
                            .insert(Measure::PeakDisplacement, r.peak_displacement_mm());
                        s.failure_mode = r.failure.mode;
                        s.crushing = r.failure.crushing;
                        s.post_peak &= r.run.post_peak;
                        s.detail.curve = r.curve
                            [..=r.peak_index.min(r.curve.len().saturating_sub(1))]
                            .iter()
                            .map(|p| (p.displacement / MM, p.force() / 1e3))
                            .collect();
                        s.detail.indentation_mm = r.platen_indentation_at_peak / MM;
                        // Its ramp read as a record's is (`io::lab`).
                        if let Some((k, u)) = record::ramp_reading(&s.detail.curve) {
                            s.values
                                .insert(Measure::RampModulus, k / (m.thickness / MM));
                            s.values.insert(Measure::RampPeakDisplacement, u);
                        }
                    }
                    Test::Ucs => {
                        let (r, _) = ucs::run(&m, |p| seen(p.displacement))?;
                        s.values.insert(Measure::Ucs, r.ucs_mpa());
                        s.values
                            .insert(Measure::YoungsModulus, r.youngs_modulus_gpa());
                        s.values.insert(Measure::PoissonRatio, r.poisson_ratio);
                        s.post_peak &= r.run.post_peak;
                        s.detail.platen_modulus_gpa = Some(r.youngs_modulus_platen / GPA);
                    }
                }
            }
            Ok::<_, Error>(s)
        });
        watch(id, None);
        match result {
            Ok(mut s) => {
                s.wall_s = t.elapsed().as_secs_f64();
                s
            }
            Err(e) => RunSummary::failed(e.to_string(), t.elapsed().as_secs_f64()),
        }
    })
}
