//! Diagnosis: what a calibrated model gets wrong on a lab dataset, which named cause explains
//! it, and what its extension gains (reference notes ../shared/reference/calibration.md §3.3).
//!
//! 1. If the dataset gives E, the compression test of the template sets PBN so that the
//!    model's gauge modulus matches it (E is linear in the bond stiffness), and PBN leaves
//!    the free parameters.
//! 2. The base model is calibrated to the dataset (`calibration::calibrate`). Where 3 or more
//!    curves show the test system, its parameters (SFP, a compliance) leave the free ones: the
//!    causes measure the test system on the curves, and a base calibration that fitted it to
//!    the peak displacements would hide what they measure.
//! 3. Every specimen (or, without specimens, the dataset's mean disc) is simulated at its
//!    own diameter, thickness and loading rate on the noise seeds (as many as give about 20
//!    runs in all, 2 to 3 each): the model's seed scatter, pooled over the specimens, is the
//!    noise floor beside every residual. A common strength offset of the specimens beyond
//!    twice the seed noise of its mean scales the free bond strengths, and they are rerun.
//! 4. Every lab record is read as a lab engineer reads it, and the model's curves the same way
//!    at its pre-load and over its ramp's forces (`crate::record`); a record that cannot be
//!    read is left out of what it cannot show, and named.
//! 5. Each cause in `causes` is fitted to the residuals its signature lives in, with the lab's
//!    specimen scatter in the likelihood, and scored by ΔAIC and by its gain on held-out
//!    specimens (`fit`), or reported `untestable` when the data cannot show it.
//! 6. The winning cause's extension is written into the config (each carrier's own, where only
//!    some carry it), the specimens rerun with it or read through it, and the gain measured on
//!    those runs; a second cause still supported there is applied on top.

pub mod cause;
mod evidence;
pub mod fit;
pub mod report;
mod steps;
pub mod synthetic;

use crate::calibration::{self, ledger::Ledger, Campaign, Key, Simulator, Strategy};
use crate::error::{Error, Result};
use crate::io::config::Config;
use crate::io::lab::{self, Dataset, Source, Target};
use crate::measure::Measure;
use crate::record::Reading;
pub use cause::{Cause, Finding, Gauge, Status};
pub use evidence::displacement_at;
use evidence::{discs, Context, Evidence};
use serde::Serialize;
use std::sync::Arc;

/// What a diagnosis runs.
#[derive(Clone, Debug)]
pub struct Options {
    /// Seeds of the noise floor and of every rerun: the first 2 or more of them, by the
    /// number of discs.
    pub noise_seeds: Vec<u64>,
    /// Seeds of the compression tests.
    pub ucs_seeds: Vec<u64>,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            noise_seeds: vec![11, 12, 13],
            ucs_seeds: vec![11, 12],
        }
    }
}

/// The modulus check of step 1.
#[derive(Clone, Debug, Serialize)]
pub struct Modulus {
    /// The dataset's E [GPa].
    pub lab_gpa: f64,
    /// The template's gauge E [GPa], and after PBN was set.
    pub model_gpa: (f64, f64),
    /// PBN before and after [GPa].
    pub pbn_gpa: (f64, f64),
    /// The model's Poisson's ratio and the dataset's.
    pub poisson: (f64, Option<f64>),
    /// The secant modulus read from the platen travel [GPa] (platen contacts included).
    pub platen_gpa: f64,
    /// The model's E is within the tolerance of the dataset's.
    pub matched: bool,
}

/// The compression test of the calibrated set.
#[derive(Clone, Debug, Serialize)]
pub struct Compression {
    /// Model UCS, mean and sd over seeds [MPa].
    pub ucs_mpa: (f64, f64),
    /// The dataset's UCS [MPa].
    pub lab_ucs_mpa: Option<f64>,
    /// Model UCS / BTS.
    pub model_ratio: f64,
    /// Lab UCS / BTS.
    pub lab_ratio: Option<f64>,
}

/// One specimen, measured beside simulated.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    /// Specimen id (`mean disc` without specimens).
    pub id: String,
    /// Diameter and thickness [mm].
    pub size_mm: (f64, f64),
    /// Lab loading rate [kN/s].
    pub rate_kn_s: Option<f64>,
    /// Lab strength [MPa].
    pub lab_strength_mpa: Option<f64>,
    /// Model strength, mean and sd over the noise seeds [MPa].
    pub model_strength_mpa: (f64, f64),
    /// Lab displacement at peak [mm].
    pub lab_displacement_mm: Option<f64>,
    /// Model displacement at peak, read from the lab record's zero (its pre-load), mean and
    /// sd [mm].
    pub model_displacement_mm: (f64, f64),
    /// Of the model's displacement at peak, what the platen contacts take up, mean [mm].
    pub model_indentation_mm: f64,
    /// The lab record read as a lab engineer reads it (`None`: no record, or unreadable).
    pub lab_reading: Option<Reading>,
    /// The base model's curve (first noise seed) read as the record was.
    pub model_reading: Option<Reading>,
    /// The lab curve (displacement mm, force kN).
    #[serde(skip)]
    pub lab_curve: Option<Vec<(f64, f64)>>,
    /// The base model's rising curve, first noise seed.
    #[serde(skip)]
    pub model_curve: Vec<(f64, f64)>,
    /// The extended model's, first noise seed.
    #[serde(skip)]
    pub extended_curve: Option<Vec<(f64, f64)>>,
}

/// The gain of the winning extension, measured on reruns with it.
#[derive(Clone, Debug, Serialize)]
pub struct Gain {
    /// RMS residual of the cause's data before.
    pub error_before: f64,
    /// After, on the reruns (or from the fit where the model has no extension).
    pub error_after: f64,
    /// ΔAIC of the extension on the reruns.
    pub criterion_delta: f64,
    /// `rerun` or `fit`.
    pub measured_by: &'static str,
    /// The fit's gain on specimens held out from it (`None`: too few to hold any out).
    pub held_out: Option<fit::HeldOut>,
    /// Units of the errors.
    pub units: &'static str,
    /// How closely the reruns pin the extension's size, where the law can tell.
    pub resolution: Option<Resolution>,
}

/// How closely an extension's parameter is known from its last rerun: where the residual's
/// level would be zero, given how fast it moves with the parameter and its own error.
#[derive(Clone, Debug, Serialize)]
pub struct Resolution {
    /// The parameter.
    pub param: String,
    /// Its value on the last rerun.
    pub value: f64,
    /// Its 90 % interval; `None` where the residual does not move with the parameter.
    pub interval: Option<[f64; 2]>,
}

impl Resolution {
    /// The share of its value within which a parameter's interval must lie to be resolved.
    pub const WITHIN: f64 = 0.2;

    /// The interval lies within [`Self::WITHIN`] of the value.
    pub fn resolved(&self) -> bool {
        self.interval.is_some_and(|[lo, hi]| {
            lo >= self.value * (1.0 - Self::WITHIN) && hi <= self.value * (1.0 + Self::WITHIN)
        })
    }
}

/// A named cause and its extension (`Diagnosis::also`: those after the first, each fitted on
/// the runs with the extensions before it).
#[derive(Clone, Debug, Serialize)]
pub struct Also {
    /// The cause.
    pub cause: Cause,
    /// Its extension's parameters (they are in `config`).
    pub extension_params: Vec<(String, f64)>,
    /// The specimens that carry it, when only some do (empty: all).
    pub carriers: Vec<String>,
    /// Each specimen's own extension where they differ.
    pub per_specimen: Vec<(String, Vec<(String, f64)>)>,
    /// Its gain.
    pub gain: Option<Gain>,
}

/// At most this many causes are named, each on the runs with the ones before: one per side
/// of the test (a lab's seating, a model's coupling) is what the residuals can tell apart.
const MAX_NAMED: usize = 2;

/// The extension parameter that records the factor on PBN_S and PBS_S re-set with a
/// stiffness extension.
pub const STRENGTH_SCALE: &str = "PBN_S, PBS_S factor";

/// A diagnosis.
#[derive(Clone, Debug, Serialize)]
pub struct Diagnosis {
    /// Dataset.
    pub dataset: String,
    /// Step 1, when the dataset gives E.
    pub modulus: Option<Modulus>,
    /// The base calibration: free parameter values, and whether it met the targets.
    pub base_params: Vec<(String, f64)>,
    /// The base calibration met the targets beyond noise.
    pub base_meets: bool,
    /// Simulations of the base calibration.
    pub base_simulations: usize,
    /// The factor on PBN_S and PBS_S that set the base model's strength scale on the
    /// specimens, when their common offset exceeded twice the seed noise of its mean.
    pub strength_scale: Option<f64>,
    /// Compression test of the calibrated set (when the dataset gives E or UCS).
    pub compression: Option<Compression>,
    /// Specimens.
    pub rows: Vec<Row>,
    /// Every cause, tested.
    pub causes: Vec<Finding>,
    /// Every cause tested again on the extended model's runs (empty without a rerun).
    pub causes_after: Vec<Finding>,
    /// The winning cause (`None`: no cause beats the noise).
    pub cause: Option<Cause>,
    /// Its extension's parameters (they are in `config`).
    pub extension_params: Vec<(String, f64)>,
    /// The specimens that carry it, when only some do (empty: all).
    pub carriers: Vec<String>,
    /// Each specimen's own extension where they differ (a seating read per record).
    pub per_specimen: Vec<(String, Vec<(String, f64)>)>,
    /// Records, or parts of them, left out of the causes that need them, and why.
    pub left_out: Vec<String>,
    /// The causes named after the first, each on the runs with the ones before it.
    pub also: Vec<Also>,
    /// Its gain.
    pub gain: Option<Gain>,
    /// What remains unexplained.
    pub unexplained: Vec<String>,
    /// The calibrated config with the extension.
    #[serde(skip)]
    pub config: Config,
    /// Wall time [s].
    pub wall_s: f64,
}

impl Diagnosis {
    /// The winning cause's name, or `none`.
    pub fn cause_name(&self) -> &'static str {
        self.cause.map_or("none", Cause::name)
    }

    /// Every named cause, the first first.
    pub fn named(&self) -> Vec<Cause> {
        self.cause
            .into_iter()
            .chain(self.also.iter().map(|a| a.cause))
            .collect()
    }

    /// Named cause `cause` with its extension, first or after, if it is named.
    pub fn extension(&self, cause: Cause) -> Option<Also> {
        if self.cause == Some(cause) {
            return Some(Also {
                cause,
                extension_params: self.extension_params.clone(),
                carriers: self.carriers.clone(),
                per_specimen: self.per_specimen.clone(),
                gain: self.gain.clone(),
            });
        }
        self.also.iter().find(|a| a.cause == cause).cloned()
    }
}

/// Whether `ds` has curves enough (3) to measure the test system on.
fn curves_show_test_system(ds: &Dataset) -> bool {
    ds.specimens.iter().filter(|s| s.curve.is_some()).count() >= 3
}

/// The base calibration's campaign when none is given. With curves that show the test system:
/// trial 3 as template and one factor on both strengths free (PBN is set from E in step 1; the
/// test system is the causes'), three seeds, no design, 20 simulations of which 4 held out.
/// Step 3 sets the strength scale again on the specimens themselves, so the search need only
/// come near, and a search that freed SFA and MAXGAP too would absorb what the causes look for.
/// Without such curves nothing else measures the test system: `calibrate`'s campaign.
pub fn default_campaign(ds: &Dataset) -> Result<(Campaign, Config)> {
    let (mut c, template) = calibration::job::default_campaign()?;
    if curves_show_test_system(ds) {
        c.free = vec![calibration::FreeParam::log(Key::Strengths, 1.0, 60.0)];
        c.max_seeds = c.seeds.len();
        c.validation_seeds = vec![101, 102, 103, 104];
        c.strategy = Strategy::Steps;
        c.design = Some(0);
        c.max_simulations = 20;
        c.stall_evaluations = 4;
        c.check()?;
    }
    Ok((c, template))
}

/// The noise seeds each disc runs on: enough for about 20 runs over the discs, since the
/// noise floor is pooled over them (`evidence::seed_variances`), at least 2 and at most all
/// of `seeds`.
fn noise_seeds(discs: usize, seeds: &[u64]) -> &[u64] {
    let k = 20usize.div_ceil(discs.max(1)).clamp(2, seeds.len().max(2));
    &seeds[..k.min(seeds.len())]
}

/// The base calibration's free parameters: not PBN where E set it, not the test system where
/// the curves show it (the causes measure it); an error where none is left.
fn free_for_the_base(campaign: &mut Campaign, ds: &Dataset, pbn_set: bool) -> Result<()> {
    if pbn_set {
        campaign.free.retain(|f| f.key != Key::Pbn);
    }
    if curves_show_test_system(ds) {
        campaign.free.retain(|f| !f.key.test_system());
    }
    if campaign.free.is_empty() {
        return Err(Error::invalid(
            "campaign.free",
            "has no parameter left to calibrate once E sets PBN and the curves the test system",
        ));
    }
    Ok(())
}

/// `ds` with the base calibration's targets only: the strength and the displacement at peak,
/// from the specimens' rows where the dataset made the one along the ramp its target instead.
fn base_targets(ds: &Dataset) -> Dataset {
    let mut d = ds.clone();
    let kept = [Measure::TensileStrength, Measure::PeakDisplacement];
    d.targets.ranges.retain(|t| kept.contains(&t.measure));
    if d.targets.get(Measure::PeakDisplacement).is_none() {
        if let Some(range) = lab::span(&ds.specimens, |s| s.peak_displacement_mm) {
            d.targets.ranges.push(Target {
                measure: Measure::PeakDisplacement,
                range,
                source: Source::Specimens,
            });
        }
    }
    d
}

/// Diagnoses `ds`: see the module doc. `simulator` runs every simulation: the base
/// calibration's candidates, the noise floor, the compression tests and the reruns.
pub fn diagnose(
    ds: &Dataset,
    campaign: &Campaign,
    template: &Config,
    simulator: Simulator,
    ledger: Ledger,
    opts: &Options,
    on_eval: Arc<dyn Fn(&calibration::Evaluation) + Send + Sync>,
) -> Result<Diagnosis> {
    let t0 = std::time::Instant::now();
    let mut template = template.clone();
    let mut campaign = campaign.clone();
    // 1. E sets PBN, on its own compression seeds: the calibration must not again.
    campaign.pbn_from_e = false;
    let modulus = steps::modulus_from_e(ds, &mut template, &simulator, opts)?;
    free_for_the_base(&mut campaign, ds, modulus.is_some())?;
    // 2. The base calibration, on the Brazilian strength and the displacement at peak from
    // each record's zero: E has set PBN in step 1, and the compression values, the records'
    // ramps and their seating are the residuals step 5 tests, not ranges to fit away.
    let brazilian = base_targets(ds);
    let outcome = calibration::calibrate(
        &brazilian,
        &campaign,
        &template,
        simulator.clone(),
        ledger,
        on_eval,
    )?;
    let mut base = outcome.best_config.clone();
    // 3. Every disc on the noise seeds, at the specimens' strength scale.
    let discs = discs(ds, &base);
    let seeds = noise_seeds(discs.len(), &opts.noise_seeds);
    let runner = (&simulator, discs.as_slice(), seeds);
    let strengths_free = campaign
        .free
        .iter()
        .any(|f| calibration::free::STRENGTHS.contains(&f.key));
    let (sims, strength_scale) =
        steps::runs_at_the_specimens_strength(&mut base, runner, strengths_free)?;
    let (compression, ucs_spread) = steps::compression(ds, &simulator, &base, opts, &sims)?;
    // 4. The causes.
    let ctx = Context {
        ds,
        discs: &discs,
        modulus: modulus.as_ref(),
        compression: compression.as_ref(),
        ucs_spread,
        sim: &simulator,
    };
    let ev = Evidence::new(ctx, &sims, base.platen.sfp);
    let causes: Vec<Finding> = Cause::ALL.iter().map(|c| c.test(&ev)).collect();
    // 5. The named causes and their extensions, then what they leave.
    let naming = steps::name_causes(ctx, &base, (&sims, &causes), runner, strengths_free)?;
    let named = &naming.named;
    let causes_after = match named.is_empty() {
        true => Vec::new(),
        false => naming.last.1.clone(),
    };
    let mut unexplained = naming.unexplained.clone();
    unexplained.extend(steps::left_unexplained(&causes, &causes_after, named, &ev));
    let rows = steps::rows(&discs, &sims, &ev, naming.extended.as_ref());
    let left_out: Vec<String> = ev
        .curves
        .left_out
        .iter()
        .map(|(i, what, why)| format!("{}: {what} is left out: {why}", discs[*i].id))
        .collect();
    drop(ev);
    let ids = |k: &[usize]| k.iter().map(|&i| discs[i].id.clone()).collect::<Vec<_>>();
    let per_specimen = |p: &[(usize, Vec<(String, f64)>)]| {
        p.iter()
            .map(|(i, p)| (discs[*i].id.clone(), p.clone()))
            .collect::<Vec<_>>()
    };
    let first = named.first();
    Ok(Diagnosis {
        dataset: ds.name.clone(),
        modulus,
        base_params: campaign
            .free
            .iter()
            .zip(&outcome.best.params)
            .map(|(f, &v)| (f.key.name().to_string(), v))
            .collect(),
        base_meets: outcome.best.meets,
        base_simulations: outcome.simulations,
        strength_scale,
        compression,
        rows,
        cause: first.map(|n| n.cause),
        carriers: first.map(|n| ids(&n.carriers)).unwrap_or_default(),
        per_specimen: first.map(|n| per_specimen(&n.per_disc)).unwrap_or_default(),
        also: named
            .iter()
            .skip(1)
            .map(|n| Also {
                cause: n.cause,
                extension_params: n.params.clone(),
                carriers: ids(&n.carriers),
                per_specimen: per_specimen(&n.per_disc),
                gain: n.gain.clone(),
            })
            .collect(),
        left_out,
        causes,
        causes_after,
        extension_params: first.map(|n| n.params.clone()).unwrap_or_default(),
        gain: first.and_then(|n| n.gain.clone()),
        unexplained,
        config: naming.config,
        wall_s: t0.elapsed().as_secs_f64(),
    })
}
