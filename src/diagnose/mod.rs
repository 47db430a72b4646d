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
pub mod synthetic;

use crate::calibration::{self, ledger::Ledger, Campaign, Key, Simulator};
use crate::error::{Error, Result};
use crate::io::config::Config;
use crate::io::lab::Dataset;
use crate::math::mean_sd;
use crate::measure::{Measure, Test};
use crate::model::Model;
use crate::record::Reading;
pub use cause::{Cause, Finding, Gauge, Status};
pub use evidence::displacement_at;
use evidence::{compress, discs, simulate, Context, Evidence, Sims};
use fit::SUPPORT;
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

/// Reruns at most of a model-side extension: its first, then the law's further steps (and one
/// more where a stiffness extension's last run leaves the strength scale off).
const STEPS: usize = 3;

/// A cause whose extension is applied, on the discs by index.
struct Named {
    cause: Cause,
    params: Vec<(String, f64)>,
    per_disc: Vec<(usize, Vec<(String, f64)>)>,
    carriers: Vec<usize>,
    gain: Option<Gain>,
}

/// The extension parameter that records the factor on PBN_S and PBS_S re-set with a
/// stiffness extension.
pub const STRENGTH_SCALE: &str = "PBN_S, PBS_S factor";

/// The specimens' common log strength offset, lab over model, where it exceeds twice what the
/// model's seed noise gives its mean; `None` within it or with fewer than 2 specimens.
fn strength_offset(discs: &[evidence::Disc], sims: &[Sims]) -> Option<f64> {
    let offset = evidence::strength_residuals(discs, sims, |_| Some(0.0));
    if offset.len() < 2 {
        return None;
    }
    let m = mean_sd(&offset.iter().map(|p| p.r).collect::<Vec<_>>()).0;
    let se = (offset.iter().map(|p| p.var).sum::<f64>()).sqrt() / offset.len() as f64;
    (m.abs() > 2.0 * se).then_some(m)
}

/// One cause's extension applied to `config`: the config with it, what it names, and (where
/// the runs can show it) the runs with it and every cause tested again on them.
struct Step {
    config: Config,
    named: Named,
    after: Option<(Vec<Sims>, Vec<Finding>)>,
}

/// Applies supported finding `w`, fitted on `ev` (the runs `sims` of `config`): read through
/// for a lab-side term (each carrier by its own where they differ), rerun for a model-side
/// one (with the law's second step), or the fit's own gain where the model has no extension.
fn apply(
    w: &Finding,
    ev: &Evidence,
    config: &Config,
    sims: &[Sims],
    (simulator, discs, seeds): (&Simulator, &[evidence::Disc], &[u64]),
    strengths_free: bool,
) -> Result<Step> {
    let law = w.cause.law();
    let fit = w.fit.clone().expect("a supported cause was fitted");
    let mut params = law.extension(&fit, ev, config, seeds)?;
    let mut next = config.clone();
    law.extend(&mut next, &params);
    let gauge = law.gauge();
    let mut per_disc = Vec::new();
    let mut after = match gauge {
        Gauge::Fit => None,
        // The runs already read through the config's test system: only the fitted terms
        // are added, and only to the discs that carry them.
        Gauge::ReadThrough => {
            per_disc = law.per_disc(&fit, ev);
            let ts_of = |p: &[(String, f64)]| -> Result<crate::model::TestSystem> {
                let mut delta = config.clone();
                delta.test_system = Default::default();
                law.extend(&mut delta, p);
                Ok(Model::from_config(&delta)?.test_system)
            };
            let common = ts_of(&params)?;
            let carries = |i: usize| fit.carriers.as_ref().is_none_or(|k| k.contains(&i));
            let mut read = Vec::with_capacity(sims.len());
            for (i, s) in sims.iter().enumerate() {
                read.push(match per_disc.iter().find(|(d, _)| *d == i) {
                    Some((_, p)) => s.read_through(&ts_of(p)?),
                    None if per_disc.is_empty() && carries(i) => s.read_through(&common),
                    None => s.clone(),
                });
            }
            Some(read)
        }
        Gauge::Rerun => Some(simulate(simulator, &next, discs, seeds)?),
    };
    // Further steps where the law takes them (a secant through the last two reruns), up to
    // `STEPS` reruns in all. An extension that moves the model's stiffness moves its strength
    // too: the base calibration's strength scale is re-set with each step, and once more
    // after the last where that run's strengths are off.
    let mut last = (config.clone(), None::<Vec<Sims>>);
    let mut scale = 1.0;
    for step in 1..=STEPS {
        let Some(latest) = &after else { break };
        let previous = last.1.as_deref().unwrap_or(sims);
        let before = Evidence::new(ev.ctx, previous, last.0.platen.sfp);
        let now = Evidence::new(ev.ctx, latest, next.platen.sfp);
        let p = (step < STEPS)
            .then(|| law.second((&last.0, &before), (&next, &now)))
            .flatten();
        drop((before, now));
        let offset = (strengths_free && law.moves_strength())
            .then(|| strength_offset(discs, latest))
            .flatten();
        if p.is_none() && offset.is_none() {
            break;
        }
        last = (next.clone(), after.take());
        params = p.unwrap_or(params);
        scale *= offset.map_or(1.0, f64::exp);
        next = config.clone();
        law.extend(&mut next, &params);
        next.bond.pbn_s *= scale;
        next.bond.pbs_s *= scale;
        after = Some(simulate(simulator, &next, discs, seeds)?);
    }
    if scale != 1.0 {
        params.push((STRENGTH_SCALE.to_string(), scale));
    }
    let (after, error_after, units) = match after {
        None => (None, Some(fit.rms_after), law.units(ev)),
        Some(runs) => {
            // The runs' residuals against the model alone, as before: what is left.
            let again = Evidence::new(ev.ctx, &runs, next.platen.sfp);
            let found: Vec<Finding> = Cause::ALL.iter().map(|c| c.test(&again)).collect();
            let left = found
                .iter()
                .find(|c| c.cause == w.cause)
                .and_then(|c| c.fit.as_ref())
                .map(|r| r.rms_before);
            let units = law.units(&again);
            drop(again);
            (Some((runs, found)), left, units)
        }
    };
    Ok(Step {
        config: next,
        named: Named {
            cause: w.cause,
            params,
            per_disc,
            carriers: fit.carriers.clone().unwrap_or_default(),
            gain: error_after.map(|error_after| Gain {
                error_before: fit.rms_before,
                error_after,
                criterion_delta: fit.delta_aic,
                measured_by: gauge.label(),
                held_out: fit.held_out,
                units,
            }),
        },
        after,
    })
}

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
    let (mut c, template) = calibration::job::campaign(None)?;
    if curves_show_test_system(ds) {
        c.free = vec![calibration::FreeParam::log(Key::Strengths, 1.0, 60.0)];
        c.max_seeds = c.seeds.len();
        c.validation_seeds = vec![101, 102, 103, 104];
        c.design_points = 0;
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
    // Step 1 sets PBN from E on its own compression seeds: the calibration must not again.
    campaign.pbn_from_e = false;
    // 1. E sets PBN.
    let modulus = match ds.material.youngs_modulus_gpa {
        Some(lab) => {
            let mean = |v: &[f64]| mean_sd(v).0;
            let mut runs = compress(&simulator, &template, &opts.ucs_seeds)?;
            let e0 = mean(&runs.youngs_modulus_gpa);
            let pbn0 = template.bond.pbn;
            let mut e1 = e0;
            if e0 > 0.0 && (e0 / lab - 1.0).abs() > 0.5 * ds.material.tolerance() {
                template.bond.pbn = pbn0 * lab / e0;
                runs = compress(&simulator, &template, &opts.ucs_seeds)?;
                e1 = mean(&runs.youngs_modulus_gpa);
            }
            campaign.free.retain(|f| f.key != Key::Pbn);
            Some(Modulus {
                lab_gpa: lab,
                model_gpa: (e0, e1),
                pbn_gpa: (pbn0, template.bond.pbn),
                poisson: (mean(&runs.poisson_ratio), ds.material.poisson_ratio),
                platen_gpa: mean(&runs.platen_modulus_gpa),
                matched: (e1 / lab - 1.0).abs() <= ds.material.tolerance(),
            })
        }
        None => None,
    };
    let curves = curves_show_test_system(ds);
    if curves {
        campaign.free.retain(|f| !f.key.test_system());
    }
    if campaign.free.is_empty() {
        return Err(Error::invalid(
            "campaign.free",
            "has no parameter left to calibrate once E sets PBN and the curves the test system",
        ));
    }
    // 2. The base calibration, on the Brazilian strength and displacement: E has set PBN in
    // step 1, and the compression values and the records' ramps are the residuals step 5
    // tests, not ranges to fit away.
    let mut brazilian = ds.clone();
    brazilian
        .targets
        .ranges
        .retain(|t| t.measure.test() == Test::Brazil && t.measure != Measure::RampModulus);
    let outcome = calibration::calibrate(
        &brazilian,
        &campaign,
        &template,
        simulator.clone(),
        ledger,
        on_eval,
    )?;
    let mut base = outcome.best_config.clone();
    // 3. Every disc on the noise seeds.
    let discs = discs(ds, &base);
    let seeds = noise_seeds(discs.len(), &opts.noise_seeds);
    let mut sims = simulate(&simulator, &base, &discs, seeds)?;
    // The strength scale on the specimens themselves. The base calibration ran the template's
    // disc on its own few seeds; a common log offset of the specimens' strengths beyond twice
    // what the model's seed noise gives their mean is that calibration's error, not a cause,
    // and in a model whose strength is not quite proportional to the bond strengths it leaves
    // trends of its own (a size trend of +0.37 from a scale 15 % off on clean data). The free
    // strengths are scaled by it and the specimens rerun.
    let strengths_free = campaign
        .free
        .iter()
        .any(|f| calibration::campaign::STRENGTHS.contains(&f.key));
    let mut strength_scale = None;
    if let Some(m) = strengths_free
        .then(|| strength_offset(&discs, &sims))
        .flatten()
    {
        base.bond.pbn_s *= m.exp();
        base.bond.pbs_s *= m.exp();
        sims = simulate(&simulator, &base, &discs, seeds)?;
        strength_scale = Some(m.exp());
    }
    let bts = mean_sd(
        &sims
            .iter()
            .flat_map(|s| s.strength.clone())
            .collect::<Vec<_>>(),
    )
    .0;
    let (compression, ucs_spread) = if ds.material.ucs_mpa.is_some() || modulus.is_some() {
        let u = compress(&simulator, &base, &opts.ucs_seeds)?.ucs_mpa;
        let logs: Vec<f64> = u.iter().map(|x| x.ln()).collect();
        let lab_bts = ds.targets.range(Measure::TensileStrength).map(|[a, b]| {
            let given: Vec<f64> = ds
                .specimens
                .iter()
                .filter_map(|s| s.tensile_strength_mpa)
                .collect();
            if given.is_empty() {
                0.5 * (a + b)
            } else {
                mean_sd(&given).0
            }
        });
        let spread = mean_sd(&logs).1.powi(2) * (1.0 + 1.0 / logs.len() as f64);
        (
            Some(Compression {
                ucs_mpa: mean_sd(&u),
                lab_ucs_mpa: ds.material.ucs_mpa,
                model_ratio: mean_sd(&u).0 / bts,
                lab_ratio: ds.material.ucs_mpa.zip(lab_bts).map(|(u, b)| u / b),
            }),
            spread,
        )
    } else {
        (None, 0.0)
    };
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
    // 5. The winner's extension, rerun or read through; then, while another cause stays
    // supported on those runs (a lab-side seating beside a model-side coupling, say), its
    // extension on top, up to `MAX_NAMED` causes.
    let mut config = base.clone();
    let mut named: Vec<Named> = Vec::new();
    let mut unexplained = Vec::new();
    let mut current: (Vec<Sims>, Vec<Finding>) = (sims.clone(), causes.clone());
    let mut extended: Option<Vec<Sims>> = None;
    let mut failed: Vec<Cause> = Vec::new();
    while named.len() < MAX_NAMED {
        let runs_ev = Evidence::new(ctx, &current.0, config.platen.sfp);
        // A tie goes to the cause first in `Cause::ALL`: a softer lab fits a lab-side
        // compliance and a softer model coupling alike, and is read as the lab's.
        let Some(w) = current
            .1
            .iter()
            .filter(|c| c.status == Status::Supported)
            .filter(|c| named.iter().all(|n| n.cause != c.cause) && !failed.contains(&c.cause))
            .min_by(|a, b| a.score.unwrap_or(0.0).total_cmp(&b.score.unwrap_or(0.0)))
            .cloned()
        else {
            break;
        };
        let step = apply(
            &w,
            &runs_ev,
            &config,
            &current.0,
            (&simulator, &discs, seeds),
            strengths_free,
        )?;
        let Some(after) = step.after else {
            // No rerun to measure on (the fit's gain): it is named, and nothing more is.
            named.push(step.named);
            break;
        };
        if let Some(g) = step
            .named
            .gain
            .as_ref()
            .filter(|g| g.error_after >= g.error_before)
        {
            // An extension that does not lower the error it was fitted to on its own runs
            // explains nothing it can show: the cause is not named.
            unexplained.push(format!(
                "{} fitted, but its extension took the error from {:.4} to {:.4} {} ({}): not named",
                w.cause.name(),
                g.error_before,
                g.error_after,
                g.units,
                g.measured_by
            ));
            // The next supported cause is tried on the same runs.
            failed.push(w.cause);
            continue;
        }
        if let Some(d) = after
            .1
            .iter()
            .find(|c| c.cause == w.cause)
            .and_then(|c| c.score)
            .filter(|&d| d < SUPPORT)
        {
            unexplained.push(format!("{}: still supported after its extension (ΔAIC {d:.1}); the extension explains part of it", w.cause.name()));
        }
        config = step.config;
        named.push(step.named);
        extended = Some(after.0.clone());
        current = after;
    }
    let causes_after = if named.is_empty() {
        Vec::new()
    } else {
        current.1.clone()
    };
    // The other causes, before the extensions and on the extended model's runs: one the
    // extensions explain, one that stays (not fitted), and one the base model hid (a soft
    // coupling's toe can hide a lab's seating).
    let names: Vec<&str> = named.iter().map(|n| n.cause.name()).collect();
    let with = names.join(" and ");
    for (c, a) in causes
        .iter()
        .zip(causes_after.iter().map(Some).chain(std::iter::repeat(None)))
    {
        if named.is_empty() || names.contains(&c.cause.name()) {
            continue;
        }
        let score = |f: &Finding| f.score.unwrap_or(0.0);
        let after = a.filter(|a| a.status != Status::Untestable);
        match (c.status == Status::Supported, after) {
            (true, Some(a)) if a.status == Status::Supported => unexplained.push(format!(
                "{} is supported too (ΔAIC {:.1}) and still on the runs with the {with} extension (ΔAIC {:.1}): not fitted",
                c.cause.name(), score(c), score(a)
            )),
            (true, Some(a)) => unexplained.push(format!(
                "{} was supported too (ΔAIC {:.1}); the {with} extension explains it (ΔAIC {:.1} on its runs)",
                c.cause.name(), score(c), score(a)
            )),
            (true, None) => unexplained.push(format!(
                "{} is supported too (ΔAIC {:.1}), not fitted",
                c.cause.name(),
                score(c)
            )),
            (false, Some(a)) if a.status == Status::Supported => unexplained.push(format!(
                "{} is supported on the runs with the {with} extension (ΔAIC {:.1}; {:.1} before): the base model hid it, not fitted",
                c.cause.name(), score(a), score(c)
            )),
            _ => {}
        }
    }
    // Records that scatter from specimen to specimen beyond the noise, with no common level
    // or trend that an extension could take up: said, since no cause names it.
    for c in causes.iter().filter(|c| c.status != Status::Supported) {
        let Some(f) = c.fit.as_ref() else { continue };
        // τ of 0.9 of the RMS residual: the scatter is at least twice the noise.
        let scattered = f.rms_before > 0.0 && f.scatter.0 >= 0.9 * f.rms_before;
        if matches!(c.cause, Cause::Seating | Cause::Compliance) && scattered {
            unexplained.push(format!(
                "{}: the records scatter from specimen to specimen by τ = {:.4} {} (RMS {:.4}), beyond the model's seed noise, with no common level an extension could take up",
                c.cause.name(),
                f.scatter.0,
                c.cause.law().units(&ev),
                f.rms_before
            ));
        }
    }
    for c in causes.iter().filter(|c| c.status == Status::Untestable) {
        unexplained.push(format!("{}: untestable, {}", c.cause.name(), c.note));
    }
    let reads: Vec<(Option<Reading>, Option<Reading>)> = ev
        .curves
        .readings
        .iter()
        .map(|r| match r {
            Some(r) => (Some(r.lab.clone()), r.model.first().cloned()),
            None => (None, None),
        })
        .collect();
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
        rows: discs
            .iter()
            .zip(&sims)
            .enumerate()
            .map(|(i, (d, s))| Row {
                id: d.id.clone(),
                size_mm: (d.d, d.t),
                rate_kn_s: d.rate,
                lab_strength_mpa: d.lab.and_then(|l| l.tensile_strength_mpa),
                model_strength_mpa: mean_sd(&s.strength),
                lab_displacement_mm: d.lab.and_then(|l| l.peak_displacement_mm),
                model_displacement_mm: mean_sd(&evidence::from_zero(d, s)),
                model_indentation_mm: mean_sd(&s.indentation).0,
                lab_reading: reads[i].0.clone(),
                model_reading: reads[i].1.clone(),
                lab_curve: d.lab.and_then(|l| l.curve.clone()),
                model_curve: s.curves.first().cloned().unwrap_or_default(),
                extended_curve: extended
                    .as_ref()
                    .and_then(|e| e.get(i))
                    .and_then(|e| e.curves.first().cloned()),
            })
            .collect(),
        cause: named.first().map(|n| n.cause),
        carriers: named.first().map(|n| ids(&n.carriers)).unwrap_or_default(),
        per_specimen: named
            .first()
            .map(|n| per_specimen(&n.per_disc))
            .unwrap_or_default(),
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
        extension_params: named.first().map(|n| n.params.clone()).unwrap_or_default(),
        gain: named.first().and_then(|n| n.gain.clone()),
        unexplained,
        config,
        wall_s: t0.elapsed().as_secs_f64(),
    })
}
