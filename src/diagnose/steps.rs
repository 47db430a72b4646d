//! The stages of [`diagnose`](super::diagnose), in its order: E sets PBN, the strength scale
//! set on the specimens, the compression test, the causes named with their extensions, and
//! what is left unexplained.

use super::{Compression, Gain, Modulus, Options, Row, MAX_NAMED, STRENGTH_SCALE};
use crate::calibration::Simulator;
use crate::diagnose::cause::{Cause, Finding, Gauge, Status};
use crate::diagnose::evidence::{self, compress, simulate, Context, Disc, Evidence, Sims};
use crate::diagnose::fit::SUPPORT;
use crate::error::Result;
use crate::io::config::Config;
use crate::io::lab::Dataset;
use crate::math::mean_sd;
use crate::measure::Measure;
use crate::model::Model;

/// The simulator, the discs and their noise seeds: what every rerun needs.
pub(super) type Runner<'a> = (&'a Simulator, &'a [Disc<'a>], &'a [u64]);

/// Reruns at most of a model-side extension: its first, then the law's further steps (and one
/// more where a stiffness extension's last run leaves the strength scale off).
const STEPS: usize = 3;

/// A cause whose extension is applied, on the discs by index.
pub(super) struct Named {
    pub cause: Cause,
    pub params: Vec<(String, f64)>,
    pub per_disc: Vec<(usize, Vec<(String, f64)>)>,
    pub carriers: Vec<usize>,
    pub gain: Option<Gain>,
}

/// The specimens' common log strength offset, lab over model, where it exceeds twice what the
/// model's seed noise gives its mean; `None` within it or with fewer than 2 specimens.
fn strength_offset(discs: &[Disc], sims: &[Sims]) -> Option<f64> {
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
    (simulator, discs, seeds): Runner,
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
    let resolution = after.as_deref().and_then(|latest| {
        law.resolution((&next, &Evidence::new(ev.ctx, latest, next.platen.sfp)))
    });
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
                resolution,
            }),
        },
        after,
    })
}

/// Step 1: PBN scaled by the lab's E over the model's on the compression seeds, once, where
/// they differ by more than half the material's tolerance (`template` changed in place).
pub(super) fn modulus_from_e(
    ds: &Dataset,
    template: &mut Config,
    simulator: &Simulator,
    opts: &Options,
) -> Result<Option<Modulus>> {
    let Some(lab) = ds.material.youngs_modulus_gpa else {
        return Ok(None);
    };
    let mean = |v: &[f64]| mean_sd(v).0;
    let mut runs = compress(simulator, template, &opts.ucs_seeds)?;
    let e0 = mean(&runs.youngs_modulus_gpa);
    let pbn0 = template.bond.pbn;
    let mut e1 = e0;
    if e0 > 0.0 && (e0 / lab - 1.0).abs() > 0.5 * ds.material.tolerance() {
        template.bond.pbn = pbn0 * lab / e0;
        runs = compress(simulator, template, &opts.ucs_seeds)?;
        e1 = mean(&runs.youngs_modulus_gpa);
    }
    Ok(Some(Modulus {
        lab_gpa: lab,
        model_gpa: (e0, e1),
        pbn_gpa: (pbn0, template.bond.pbn),
        poisson: (mean(&runs.poisson_ratio), ds.material.poisson_ratio),
        platen_gpa: mean(&runs.platen_modulus_gpa),
        matched: (e1 / lab - 1.0).abs() <= ds.material.tolerance(),
    }))
}

/// Step 3: every disc on the noise seeds, and the strength scale set on the specimens
/// themselves. The base calibration ran the template's disc on its own few seeds; a common log
/// offset of the specimens' strengths beyond twice what the model's seed noise gives their
/// mean is that calibration's error, not a cause, and in a model whose strength is not quite
/// proportional to the bond strengths it leaves trends of its own. Where the strengths are
/// free they are scaled by it (in `base`) and the specimens rerun; the factor is returned.
pub(super) fn runs_at_the_specimens_strength(
    base: &mut Config,
    (simulator, discs, seeds): Runner,
    strengths_free: bool,
) -> Result<(Vec<Sims>, Option<f64>)> {
    let sims = simulate(simulator, base, discs, seeds)?;
    match strengths_free
        .then(|| strength_offset(discs, &sims))
        .flatten()
    {
        Some(m) => {
            base.bond.pbn_s *= m.exp();
            base.bond.pbs_s *= m.exp();
            Ok((simulate(simulator, base, discs, seeds)?, Some(m.exp())))
        }
        None => Ok((sims, None)),
    }
}

/// The compression test of the calibrated set `base` where the dataset gives E or UCS, with
/// the variance of ln UCS over its seeds (and of their mean); `(None, 0)` otherwise.
pub(super) fn compression(
    ds: &Dataset,
    simulator: &Simulator,
    base: &Config,
    opts: &Options,
    sims: &[Sims],
) -> Result<(Option<Compression>, f64)> {
    if ds.material.ucs_mpa.is_none() && ds.material.youngs_modulus_gpa.is_none() {
        return Ok((None, 0.0));
    }
    let bts = mean_sd(
        &sims
            .iter()
            .flat_map(|s| s.strength.clone())
            .collect::<Vec<_>>(),
    )
    .0;
    let u = compress(simulator, base, &opts.ucs_seeds)?.ucs_mpa;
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
    Ok((
        Some(Compression {
            ucs_mpa: mean_sd(&u),
            lab_ucs_mpa: ds.material.ucs_mpa,
            model_ratio: mean_sd(&u).0 / bts,
            lab_ratio: ds.material.ucs_mpa.zip(lab_bts).map(|(u, b)| u / b),
        }),
        spread,
    ))
}

/// Step 5's outcome: the causes named with their extensions, the notes on those that were
/// fitted and not named, and the last runs with every cause tested on them.
pub(super) struct Naming {
    pub named: Vec<Named>,
    pub unexplained: Vec<String>,
    pub config: Config,
    pub last: (Vec<Sims>, Vec<Finding>),
    pub extended: Option<Vec<Sims>>,
}

/// Step 5: the winner's extension, rerun or read through; then, while another cause stays
/// supported on those runs (a lab-side seating beside a model-side coupling, say), its
/// extension on top, up to `MAX_NAMED` causes.
pub(super) fn name_causes(
    ctx: Context,
    base: &Config,
    (sims, causes): (&[Sims], &[Finding]),
    runner: Runner,
    strengths_free: bool,
) -> Result<Naming> {
    let mut n = Naming {
        named: Vec::new(),
        unexplained: Vec::new(),
        config: base.clone(),
        last: (sims.to_vec(), causes.to_vec()),
        extended: None,
    };
    let mut failed: Vec<Cause> = Vec::new();
    while n.named.len() < MAX_NAMED {
        let runs_ev = Evidence::new(ctx, &n.last.0, n.config.platen.sfp);
        // A tie goes to the cause first in `Cause::ALL`: a softer lab fits a lab-side
        // compliance and a softer model coupling alike, and is read as the lab's.
        let Some(w) = n
            .last
            .1
            .iter()
            .filter(|c| c.status == Status::Supported)
            .filter(|c| n.named.iter().all(|k| k.cause != c.cause) && !failed.contains(&c.cause))
            .min_by(|a, b| a.score.unwrap_or(0.0).total_cmp(&b.score.unwrap_or(0.0)))
            .cloned()
        else {
            break;
        };
        let step = apply(&w, &runs_ev, &n.config, &n.last.0, runner, strengths_free)?;
        let Some(after) = step.after else {
            // No rerun to measure on (the fit's gain): it is named, and nothing more is.
            n.named.push(step.named);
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
            n.unexplained.push(format!(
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
            n.unexplained.push(format!("{}: still supported after its extension (ΔAIC {d:.1}); the extension explains part of it", w.cause.name()));
        }
        n.config = step.config;
        n.named.push(step.named);
        n.extended = Some(after.0.clone());
        n.last = after;
    }
    Ok(n)
}

/// What the named causes leave: each other cause before the extensions and on the extended
/// model's runs (one the extensions explain, one that stays, not fitted, and one the base model
/// hid: a soft coupling's toe can hide a lab's seating), records that scatter from specimen to
/// specimen with no common level an extension could take up, and the untestable causes.
pub(super) fn left_unexplained(
    causes: &[Finding],
    causes_after: &[Finding],
    named: &[Named],
    ev: &Evidence,
) -> Vec<String> {
    let mut notes = Vec::new();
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
            (true, Some(a)) if a.status == Status::Supported => notes.push(format!(
                "{} is supported too (ΔAIC {:.1}) and still on the runs with the {with} extension (ΔAIC {:.1}): not fitted",
                c.cause.name(), score(c), score(a)
            )),
            (true, Some(a)) => notes.push(format!(
                "{} was supported too (ΔAIC {:.1}); the {with} extension explains it (ΔAIC {:.1} on its runs)",
                c.cause.name(), score(c), score(a)
            )),
            (true, None) => notes.push(format!(
                "{} is supported too (ΔAIC {:.1}), not fitted",
                c.cause.name(),
                score(c)
            )),
            (false, Some(a)) if a.status == Status::Supported => notes.push(format!(
                "{} is supported on the runs with the {with} extension (ΔAIC {:.1}; {:.1} before): the base model hid it, not fitted",
                c.cause.name(), score(a), score(c)
            )),
            _ => {}
        }
    }
    for c in causes.iter().filter(|c| c.status != Status::Supported) {
        let Some(f) = c.fit.as_ref() else { continue };
        // τ of 0.9 of the RMS residual: the scatter is at least twice the noise.
        let scattered = f.rms_before > 0.0 && f.scatter.0 >= 0.9 * f.rms_before;
        if matches!(c.cause, Cause::Seating | Cause::Compliance) && scattered {
            notes.push(format!(
                "{}: the records scatter from specimen to specimen by τ = {:.4} {} (RMS {:.4}), beyond the model's seed noise, with no common level an extension could take up",
                c.cause.name(),
                f.scatter.0,
                c.cause.law().units(ev),
                f.rms_before
            ));
        }
    }
    for c in causes.iter().filter(|c| c.status == Status::Untestable) {
        notes.push(format!("{}: untestable, {}", c.cause.name(), c.note));
    }
    notes
}

/// Each specimen's row: the lab's and the model's values and readings, and their curves.
pub(super) fn rows(
    discs: &[Disc],
    sims: &[Sims],
    ev: &Evidence,
    extended: Option<&Vec<Sims>>,
) -> Vec<Row> {
    discs
        .iter()
        .zip(sims)
        .enumerate()
        .map(|(i, (d, s))| {
            let read = ev.curves.readings[i].as_ref();
            Row {
                id: d.id.clone(),
                size_mm: (d.d, d.t),
                rate_kn_s: d.rate,
                lab_strength_mpa: d.lab.and_then(|l| l.tensile_strength_mpa),
                model_strength_mpa: mean_sd(&s.strength),
                lab_displacement_mm: d.lab.and_then(|l| l.peak_displacement_mm),
                model_displacement_mm: mean_sd(&evidence::from_zero(d, s)),
                model_indentation_mm: mean_sd(&s.indentation).0,
                lab_reading: read.map(|r| r.lab.clone()),
                model_reading: read.and_then(|r| r.model.first().cloned()),
                lab_curve: d.lab.and_then(|l| l.curve.clone()),
                model_curve: s.curves.first().cloned().unwrap_or_default(),
                extended_curve: extended
                    .and_then(|e| e.get(i))
                    .and_then(|e| e.curves.first().cloned()),
            }
        })
        .collect()
}
