//! A calibration campaign: which parameters are free, within which bounds and scale, on which
//! seeds, with which budget and cost weights (`calibration/<rock>.toml`).

use super::free::{default_free, FreeParam, Key, Scale, BENDSF_FREE, PBS_FREE};
use crate::error::{Error, Result};
use crate::io::config::Config;
use crate::io::lab::Targets;
use crate::measure::Measure;
use crate::model::Model;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Weights of the cost terms, one per measure (by its name) plus the mode and centring.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Weights {
    /// Tensile strength range (default: 1).
    #[serde(default = "w_one", alias = "tensile_strength")]
    pub tensile_strength_mpa: f64,
    /// Displacement at peak range (default: 0.5; it depends on contact modelling, ../shared/reference/model.md 3.7).
    #[serde(default = "w_half", alias = "peak_displacement")]
    pub peak_displacement_mm: f64,
    /// Ramp stiffness / thickness range, when a target (default: 1).
    #[serde(default = "w_one")]
    pub ramp_modulus_gpa: f64,
    /// Displacement at peak along the ramp, when a target (default: 0.5, as the displacement
    /// at peak).
    #[serde(default = "w_half")]
    pub ramp_peak_displacement_mm: f64,
    /// Young's modulus range, when a target (default: 1).
    #[serde(default = "w_one")]
    pub youngs_modulus_gpa: f64,
    /// Poisson's ratio range, when a target (default: 1).
    #[serde(default = "w_one")]
    pub poisson_ratio: f64,
    /// UCS range, when a target (default: 1).
    #[serde(default = "w_one")]
    pub ucs_mpa: f64,
    /// Failure mode (default: 1).
    #[serde(default = "w_one")]
    pub failure_mode: f64,
    /// Centring term inside the bands (default: 0.05).
    #[serde(default = "w_centre")]
    pub centring: f64,
}

fn w_one() -> f64 {
    1.0
}
fn w_half() -> f64 {
    0.5
}
fn w_centre() -> f64 {
    0.05
}

impl Weights {
    /// The weight of a measure's range.
    pub fn of(&self, m: Measure) -> f64 {
        match m {
            Measure::TensileStrength => self.tensile_strength_mpa,
            Measure::PeakDisplacement => self.peak_displacement_mm,
            Measure::RampModulus => self.ramp_modulus_gpa,
            Measure::RampPeakDisplacement => self.ramp_peak_displacement_mm,
            Measure::YoungsModulus => self.youngs_modulus_gpa,
            Measure::PoissonRatio => self.poisson_ratio,
            Measure::Ucs => self.ucs_mpa,
        }
    }
}

impl Default for Weights {
    fn default() -> Self {
        Weights {
            tensile_strength_mpa: 1.0,
            peak_displacement_mm: 0.5,
            ramp_modulus_gpa: 1.0,
            ramp_peak_displacement_mm: 0.5,
            youngs_modulus_gpa: 1.0,
            poisson_ratio: 1.0,
            ucs_mpa: 1.0,
            failure_mode: 1.0,
            centring: 0.05,
        }
    }
}

/// How the search chooses its candidates.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Strategy {
    /// One sequential design: a Gaussian-process surrogate of every target, fitted on every
    /// run, places each next candidate where the met rule most probably holds.
    #[default]
    Surrogate,
    /// The design screened on one seed, steps of each target by the parameter that carries it,
    /// then Nelder-Mead on the simulator.
    Steps,
}

/// How the surrogate reads the seed scatter of a band's measure.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SeedScatter {
    /// One variance, pooled over the points run on more than one seed.
    Pooled,
    /// A variance that differs over the parameters: a process on its logarithm, where enough
    /// points were run on more than one seed (the pooled one until then).
    #[default]
    Local,
}

/// Where the surrogate's sequential design places its next candidate.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Acquisition {
    /// At the set where the met rule most probably holds.
    #[default]
    MetProbability,
    /// At the set where it most probably holds were each target's surrogate one standard
    /// deviation of its own uncertainty nearer the target than it predicts: a set the runs
    /// say little about can then outrank a known near miss.
    Optimistic,
}

impl Acquisition {
    /// How far, in the surrogate's standard deviations, each prediction is moved toward its
    /// target when ranking sets.
    pub fn lift(self) -> f64 {
        match self {
            Acquisition::MetProbability => 0.0,
            Acquisition::Optimistic => 1.0,
        }
    }
}

/// A calibration campaign: model template, free parameters, seeds, budget, weights.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Campaign {
    /// File format version; must be 1.
    #[serde(default = "one")]
    pub version: u32,
    /// Model template, relative to the campaign file (its free parameters are the start).
    pub template: PathBuf,
    /// Seeds every candidate runs on (default: [1, 2, 3]).
    #[serde(default = "d_seeds")]
    pub seeds: Vec<u64>,
    /// Most seeds a candidate runs on, on the search seeds and again on the held-out ones: one
    /// whose verdict is open (a range or the mode) gets the next seeds after the largest of
    /// `seeds` (or of `validation_seeds`), the others skipped, doubling its count up to this
    /// (default: 8, so the 8 held-out seeds get none).
    #[serde(default = "d_max_seeds")]
    pub max_seeds: usize,
    /// Held-out seeds for validating the best set (default: [101, ..., 108]).
    #[serde(default = "d_validation")]
    pub validation_seeds: Vec<u64>,
    /// Budget in simulations, every seed counted, the held-out validation included
    /// (default: 150).
    #[serde(default = "d_budget")]
    pub max_simulations: usize,
    /// How candidates are chosen (default: `surrogate`).
    #[serde(default)]
    pub strategy: Strategy,
    /// `surrogate` only: how its seed scatter is read (default: `local`); read it through
    /// [`Campaign::scatter`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scatter: Option<SeedScatter>,
    /// `surrogate` only: where its next candidate goes (default: `met-probability`); read it
    /// through [`Campaign::acquisition`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub acquisition: Option<Acquisition>,
    /// Points of the space-filling design (a Latin hypercube over the bounds, on the first
    /// seed): with `surrogate`, its first samples beside the template on every search seed
    /// (default: 2 (free + 1), two per coefficient of its linear trend); with `steps`, those
    /// the local search starts from, 0 = start at the template (default: 64). Read it through
    /// [`Campaign::design_points`].
    #[serde(default, rename = "design_points")]
    pub design: Option<usize>,
    /// Stop after this many candidates without an improvement beyond noise (default: 12).
    /// With `steps` as with `surrogate`.
    #[serde(default = "d_stall")]
    pub stall_evaluations: usize,
    /// `steps` only: ratio update of the strengths toward the target before the simplex
    /// (default: true).
    #[serde(default = "d_true")]
    pub warm_start: bool,
    /// Hold PBN to the lab's E when `[material]` gives one that is no target ([`ModulusTie`]);
    /// PBN then leaves the search (default: true).
    #[serde(default = "d_true")]
    pub pbn_from_e: bool,
    /// `steps` only: initial simplex step in normalised coordinates (default: 0.15).
    #[serde(default = "d_step")]
    pub simplex_step: f64,
    /// Cost weights.
    #[serde(default)]
    pub weights: Weights,
    /// Free parameters.
    pub free: Vec<FreeParam>,
}

fn one() -> u32 {
    1
}
fn d_seeds() -> Vec<u64> {
    vec![1, 2, 3]
}
fn d_max_seeds() -> usize {
    8
}
fn d_validation() -> Vec<u64> {
    (101..=108).collect()
}
fn d_budget() -> usize {
    150
}
fn d_stall() -> usize {
    12
}
fn d_true() -> bool {
    true
}
fn d_step() -> f64 {
    0.15
}

impl Campaign {
    /// Reads and checks a campaign file; the template path is resolved against its folder.
    pub fn load(path: &Path) -> Result<(Campaign, Config)> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let mut c: Campaign = toml::from_str(&text).map_err(|e| Error::Toml {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        c.template = path.parent().unwrap_or(Path::new(".")).join(&c.template);
        c.check().map_err(|e| e.in_file(path))?;
        let template = Config::load(&c.template)?;
        Model::from_config(&template).map_err(|e| e.in_file(&c.template))?;
        Ok((c, template))
    }

    /// The default campaign: trial 3 as template, the five study parameters free.
    pub fn default_for(template: PathBuf) -> Campaign {
        Campaign {
            version: 1,
            template,
            seeds: d_seeds(),
            max_seeds: d_max_seeds(),
            validation_seeds: d_validation(),
            max_simulations: d_budget(),
            strategy: Strategy::default(),
            scatter: None,
            acquisition: None,
            design: None,
            stall_evaluations: d_stall(),
            warm_start: true,
            pbn_from_e: true,
            simplex_step: d_step(),
            weights: Weights::default(),
            free: default_free(),
        }
    }

    /// The campaign for targets `t`: where Poisson's ratio is one, PBS joins the free
    /// parameters (`PBS_FREE`), since in a parallel-bond network ν follows the bonds' shear to
    /// normal stiffness ratio and a fixed PBS fixes it (`protocols::ucs::affine_poisson`);
    /// where the UCS is one, BENDSF does (`BENDSF_FREE`), since the bond strengths alone
    /// scale the UCS and the Brazilian strength together.
    pub fn for_targets(mut self, t: &Targets) -> Campaign {
        for (m, p) in [
            (Measure::PoissonRatio, PBS_FREE),
            (Measure::Ucs, BENDSF_FREE),
        ] {
            if t.get(m).is_some() && !self.free.iter().any(|f| f.key == p.key) {
                self.free.push(p);
            }
        }
        self
    }

    /// The seeds added in turn to an open candidate: those after the largest search seed that
    /// are not held out.
    pub fn more_seeds(&self) -> Vec<u64> {
        let last = self.seeds.iter().copied().max().unwrap_or(0);
        (last + 1..)
            .filter(|s| !self.validation_seeds.contains(s))
            .take(self.max_seeds.saturating_sub(self.seeds.len()))
            .collect()
    }

    /// The seeds added in turn to a held-out validation whose verdict is open: those after the
    /// largest held-out seed that no candidate runs on, up to `max_seeds` in all.
    pub fn more_validation_seeds(&self) -> Vec<u64> {
        let last = self.validation_seeds.iter().copied().max().unwrap_or(0);
        let searched = self.more_seeds();
        (last + 1..)
            .filter(|s| !self.seeds.contains(s) && !searched.contains(s))
            .take(self.max_seeds.saturating_sub(self.validation_seeds.len()))
            .collect()
    }

    /// The design's points: as set, else the strategy's default.
    pub fn design_points(&self) -> usize {
        self.design.unwrap_or(match self.strategy {
            Strategy::Surrogate => 2 * (self.free.len() + 1),
            Strategy::Steps => 64,
        })
    }

    /// How the surrogate reads the seed scatter: as set, else `local`.
    pub fn scatter(&self) -> SeedScatter {
        self.scatter.unwrap_or_default()
    }

    /// Where the surrogate's next candidate goes: as set, else `met-probability`.
    pub fn acquisition(&self) -> Acquisition {
        self.acquisition.unwrap_or_default()
    }

    /// The search's own budget: the whole budget less the held-out seeds' share.
    pub fn search_budget(&self) -> usize {
        self.max_simulations
            .saturating_sub(self.validation_seeds.len())
    }

    /// Range checks.
    pub fn check(&self) -> Result<()> {
        if self.version != 1 {
            return Err(Error::invalid(
                "version",
                format!("must be 1, got {}", self.version),
            ));
        }
        if self.seeds.is_empty() {
            return Err(Error::invalid("seeds", "must list at least one seed"));
        }
        if self.validation_seeds.len() < 2 {
            return Err(Error::invalid(
                "validation_seeds",
                "must list at least 2 seeds: the met rule needs the interval of their mean",
            ));
        }
        if self.validation_seeds.iter().any(|s| self.seeds.contains(s)) {
            return Err(Error::invalid(
                "validation_seeds",
                "must not repeat a search seed (they are held out)",
            ));
        }
        let w = &self.weights;
        for (v, k) in Measure::ALL
            .iter()
            .map(|m| (w.of(*m), m.name()))
            .chain([(w.failure_mode, "failure_mode"), (w.centring, "centring")])
        {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::invalid(
                    format!("weights.{k}"),
                    format!("must be a finite number >= 0, got {v}"),
                ));
            }
        }
        if self.free.is_empty() {
            return Err(Error::invalid(
                "free",
                "must list at least one free parameter",
            ));
        }
        if self.max_seeds < self.seeds.len() {
            return Err(Error::invalid(
                "max_seeds",
                format!(
                    "must be at least the {} search seeds, got {}",
                    self.seeds.len(),
                    self.max_seeds
                ),
            ));
        }
        let (least, what) = match self.strategy {
            Strategy::Steps => (
                self.design_points() + (self.free.len() + 3) * self.seeds.len(),
                "the design, the warm start, the initial simplex and the held-out seeds: at least design_points + (free + 3) x seeds + validation seeds",
            ),
            Strategy::Surrogate => (
                self.design_points() + 2 * self.seeds.len(),
                "the design, the template and one candidate on the search seeds, and the held-out seeds: at least design_points + 2 x seeds + validation seeds",
            ),
        };
        let least = least + self.validation_seeds.len();
        if self.max_simulations < least {
            return Err(Error::invalid(
                "max_simulations",
                format!("must allow {what} = {least}"),
            ));
        }
        if self.strategy == Strategy::Surrogate && self.design_points() < self.free.len() + 2 {
            return Err(Error::invalid(
                "design_points",
                format!(
                    "the surrogate's linear trend needs at least free + 2 = {} design points, got {}",
                    self.free.len() + 2,
                    self.design_points()
                ),
            ));
        }
        if self.strategy == Strategy::Steps && self.scatter == Some(SeedScatter::Local) {
            return Err(Error::invalid(
                "scatter",
                "\"local\" is the surrogate's reading; strategy = \"steps\" has none (use \"pooled\")",
            ));
        }
        if self.strategy == Strategy::Steps && self.acquisition.is_some() {
            return Err(Error::invalid(
                "acquisition",
                "is the surrogate's choice; strategy = \"steps\" has none (remove it)",
            ));
        }
        if !(self.simplex_step > 0.0 && self.simplex_step <= 0.5) {
            return Err(Error::invalid(
                "simplex_step",
                format!("must be in (0, 0.5], got {}", self.simplex_step),
            ));
        }
        for (k, f) in self.free.iter().enumerate() {
            let key = format!("free[{k}] ({})", f.key.name());
            if !(f.min.is_finite() && f.max.is_finite() && f.min < f.max) {
                return Err(Error::invalid(
                    key,
                    format!("needs min < max, got [{}, {}]", f.min, f.max),
                ));
            }
            if f.scale == Scale::Log && f.min * f.max <= 0.0 {
                return Err(Error::invalid(
                    key,
                    "log scale needs bounds of one sign, not zero",
                ));
            }
            if self.free[..k].iter().any(|g| g.key == f.key) {
                return Err(Error::invalid(key, "is listed twice"));
            }
            let strength = |k: Key| matches!(k, Key::PbnS | Key::PbsS);
            if self.free.iter().any(|g| g.key == Key::Strengths) && strength(f.key) {
                return Err(Error::invalid(
                    key,
                    "cannot be free beside bond.strengths, which moves PBN_S and PBS_S together",
                ));
            }
        }
        Ok(())
    }
}
