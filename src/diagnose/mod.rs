//! Diagnosis: what a calibrated model gets wrong on a lab dataset, which named cause explains
//! it, and what its extension gains (reference notes ../shared/reference/calibration.md §3.3).
//!
//! 1. If the dataset gives E, the compression test of the template sets PBN so that the
//!    model's gauge modulus matches it (E is linear in the bond stiffness), and PBN leaves
//!    the free parameters.
//! 2. The base model is calibrated to the dataset (`calibration::calibrate`).
//! 3. Every specimen (or, without specimens, the dataset's mean disc) is simulated at its
//!    own diameter, thickness and loading rate on the noise seeds: the model's seed scatter is
//!    the noise floor beside every residual.
//! 4. Each cause in `causes` is fitted to the residuals its signature lives in, or reported
//!    `untestable` when the data cannot show it.
//! 5. The winning cause's extension is written into the config, the specimens rerun with it,
//!    and the gain measured on those reruns.

pub mod causes;
pub mod report;
pub mod synthetic;

use crate::calibration::{self, ledger::Ledger, Campaign, Key, Simulator};
use crate::error::{Error, Result};
use crate::io::config::Config;
use crate::io::lab::Dataset;
use crate::math::{mean_sd, GPA, MM, MPA};
use crate::model::Model;
use crate::protocols::measure::{Measure, Test};
use crate::protocols::{brazil, ucs};
use causes::{Fit, Residual, SUPPORT};
use serde::Serialize;
use std::f64::consts::PI;
use std::sync::Arc;

/// Relative measurement noise floor of a lab strength (load cell).
const STRENGTH_FLOOR: f64 = 0.01;
/// Measurement noise floor of a lab displacement [mm] (LVDT).
const DISPLACEMENT_FLOOR_MM: f64 = 0.002;
/// Force levels, as fractions of the smaller peak, of the line fitted to each rising curve:
/// above the toe, below the damage that precedes the peak.
const LINE: [f64; 5] = [0.2, 0.3, 0.4, 0.5, 0.6];
/// Force levels of the toe's closure fit.
const TOE: [f64; 9] = [0.03, 0.06, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5, 0.6];

/// What a diagnosis runs.
#[derive(Clone, Debug)]
pub struct Options {
    /// Seeds of the noise floor and of every rerun.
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
    /// Model displacement at peak, mean and sd [mm].
    pub model_displacement_mm: (f64, f64),
    /// Of the model's displacement at peak, what the platen contacts take up, mean [mm].
    pub model_indentation_mm: f64,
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

/// Whether a cause is borne out.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Status {
    /// Its extension beats the noise floor and pays for its parameters (ΔAIC < `causes::SUPPORT`, −5).
    Supported,
    /// Tested; the extension does not pay.
    Rejected,
    /// The dataset cannot show it.
    Untestable,
}

/// One cause tested.
#[derive(Clone, Debug, Serialize)]
pub struct Cause {
    /// Name.
    pub name: &'static str,
    /// ΔAIC of its extension (`None` when untestable).
    pub score: Option<f64>,
    /// Supported, rejected or untestable.
    pub status: Status,
    /// The fit, when tested.
    pub fit: Option<Fit>,
    /// What the data showed, or why it cannot be tested.
    pub note: String,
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
    /// Units of the errors.
    pub units: &'static str,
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
    /// Compression test of the calibrated set (when the dataset gives E or UCS).
    pub compression: Option<Compression>,
    /// Specimens.
    pub rows: Vec<Row>,
    /// Every cause.
    pub causes: Vec<Cause>,
    /// The winning cause, or `none`.
    pub cause: String,
    /// Its extension's parameters (they are in `config`).
    pub extension_params: Vec<(String, f64)>,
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

/// What one specimen's seeds gave.
struct Sims {
    strength: Vec<f64>,
    displacement: Vec<f64>,
    indentation: Vec<f64>,
    /// Rising curves (displacement mm, force kN) up to the peak.
    curves: Vec<Vec<(f64, f64)>>,
}

impl Sims {
    /// The same runs read through test system `ts`: it changes what is read, not the
    /// dynamics, so these are the runs a rerun with it would give.
    fn read_through(&self, ts: &crate::model::TestSystem) -> Sims {
        let read = |u: f64, f: f64| ts.reading(u * MM, f * 1e3) / MM;
        Sims {
            strength: self.strength.clone(),
            displacement: self
                .curves
                .iter()
                .zip(&self.displacement)
                .map(|(c, &u)| read(u, c.last().map_or(0.0, |p| p.1)))
                .collect(),
            indentation: self.indentation.clone(),
            curves: self
                .curves
                .iter()
                .map(|c| c.iter().map(|&(u, f)| (read(u, f), f)).collect())
                .collect(),
        }
    }
}

/// The disc a specimen is: its geometry and rate, its lab values.
struct Disc<'a> {
    id: String,
    d: f64,
    t: f64,
    rate: Option<f64>,
    lab: Option<&'a crate::io::lab::Specimen>,
}

fn discs<'a>(ds: &'a Dataset, template: &Config) -> Vec<Disc<'a>> {
    if !ds.specimens.is_empty() {
        return ds
            .specimens
            .iter()
            .map(|s| Disc {
                id: s.id.clone(),
                d: s.diameter_mm,
                t: s.thickness_mm,
                rate: s.loading_rate_kn_s,
                lab: Some(s),
            })
            .collect();
    }
    let tests = ds.tests.clone().unwrap_or_default();
    let mid = |r: Option<[f64; 2]>, d: f64| r.map_or(d, |[a, b]| 0.5 * (a + b));
    vec![Disc {
        id: "mean disc".into(),
        d: mid(tests.diameter_mm, template.specimen.diameter_mm),
        t: mid(tests.thickness_mm, template.specimen.thickness_mm),
        rate: tests.loading_rate_kn_s,
        lab: None,
    }]
}

fn with_disc(c: &Config, disc: &Disc, seed: u64) -> Config {
    let mut c = c.clone();
    c.specimen.diameter_mm = disc.d;
    c.specimen.thickness_mm = disc.t;
    c.loading.lab_rate_kn_s = disc.rate.or(c.loading.lab_rate_kn_s);
    c.seed = seed;
    c
}

/// Runs every disc on every seed, in parallel.
fn simulate(c: &Config, discs: &[Disc], seeds: &[u64]) -> Result<Vec<Sims>> {
    let configs: Vec<Config> = discs
        .iter()
        .flat_map(|d| seeds.iter().map(move |&s| with_disc(c, d, s)))
        .collect();
    let refs: Vec<&Config> = configs.iter().collect();
    let runs = brazil::run_configs(&refs, &|| {});
    let mut out = Vec::new();
    let mut it = runs.into_iter();
    for disc in discs {
        let mut s = Sims {
            strength: vec![],
            displacement: vec![],
            indentation: vec![],
            curves: vec![],
        };
        for r in it.by_ref().take(seeds.len()) {
            let m = r.map_err(|e| {
                Error::invalid(format!("diagnose: disc {}", disc.id), e.to_string())
            })?;
            s.strength.push(m.tensile_strength_mpa());
            s.displacement.push(m.peak_displacement_mm());
            s.indentation.push(m.platen_indentation_at_peak / MM);
            s.curves.push(
                m.curve[..=m.peak_index.min(m.curve.len().saturating_sub(1))]
                    .iter()
                    .map(|p| (p.displacement / MM, p.force() / 1e3))
                    .collect(),
            );
        }
        out.push(s);
    }
    Ok(out)
}

/// Compression tests of `c` on `seeds`: (E gauge, E platen, ν, UCS) per seed, SI.
fn compress(c: &Config, seeds: &[u64]) -> Result<Vec<ucs::Compression>> {
    use rayon::prelude::*;
    seeds
        .par_iter()
        .map(|&s| {
            let mut c = c.clone();
            c.seed = s;
            ucs::run(&Model::from_config(&c)?, |_| {}).map(|r| r.0)
        })
        .collect()
}

/// The displacement where a rising curve first reaches force `f` [kN], interpolated.
pub fn displacement_at(curve: &[(f64, f64)], f: f64) -> Option<f64> {
    curve.windows(2).find_map(|w| {
        let ((u0, f0), (u1, f1)) = (w[0], w[1]);
        (f0 < f && f1 >= f).then(|| u0 + (f - f0) / (f1 - f0) * (u1 - u0))
    })
}

fn peak_force(curve: &[(f64, f64)]) -> f64 {
    curve.iter().map(|p| p.1).fold(0.0, f64::max)
}

/// What the curves show against the model: per specimen, the intercept [mm] and slope
/// [mm/kN] of the line through `LINE` (each with the seed variance pooled over the
/// specimens), and the displacement residuals at the `TOE` levels.
struct CurveFeatures {
    intercepts: Vec<Residual>,
    slopes: Vec<Residual>,
    toe: Vec<Residual>,
}

/// Least-squares intercept and slope of u(F) through the `LINE` levels of `f_ref`.
fn line(curve: &[(f64, f64)], f_ref: f64) -> Option<(f64, f64)> {
    let pts: Vec<(f64, f64)> = LINE
        .iter()
        .map(|l| Some((l * f_ref, displacement_at(curve, l * f_ref)?)))
        .collect::<Option<_>>()?;
    let n = pts.len() as f64;
    let (fm, um) = (
        pts.iter().map(|p| p.0).sum::<f64>() / n,
        pts.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let sff: f64 = pts.iter().map(|p| (p.0 - fm).powi(2)).sum();
    let b = pts.iter().map(|p| (p.0 - fm) * (p.1 - um)).sum::<f64>() / sff;
    Some((um - b * fm, b))
}

/// The rising part of a lab curve, up to its largest force.
pub(crate) fn rising(curve: &[(f64, f64)]) -> &[(f64, f64)] {
    let k = curve
        .iter()
        .enumerate()
        .max_by(|a, b| a.1 .1.total_cmp(&b.1 .1))
        .map_or(0, |(k, _)| k);
    &curve[..=k]
}

fn curve_features(discs: &[Disc], sims: &[Sims]) -> CurveFeatures {
    // (Δ intercept, var, Δ slope, var, f_ref) per specimen, and the toe residuals.
    let mut rows = Vec::new();
    let mut toe: Vec<(f64, f64, Vec<f64>)> = Vec::new();
    for (disc, s) in discs.iter().zip(sims) {
        let Some(lab) = disc.lab.and_then(|l| l.curve.as_ref()) else {
            continue;
        };
        let lab = rising(lab);
        let f_ref = s
            .curves
            .iter()
            .map(|c| peak_force(c))
            .fold(peak_force(lab), f64::min);
        let seeds: Option<Vec<(f64, f64)>> = s.curves.iter().map(|c| line(c, f_ref)).collect();
        let (Some(l), Some(seeds)) = (line(lab, f_ref), seeds) else {
            continue;
        };
        let (a, sa) = mean_sd(&seeds.iter().map(|p| p.0).collect::<Vec<_>>());
        let (b, sb) = mean_sd(&seeds.iter().map(|p| p.1).collect::<Vec<_>>());
        rows.push((l.0 - a, sa * sa, l.1 - b, sb * sb, f_ref));
        for level in TOE {
            let f = level * f_ref;
            let sim: Option<Vec<f64>> = s.curves.iter().map(|c| displacement_at(c, f)).collect();
            if let (Some(u), Some(sim)) = (displacement_at(lab, f), sim) {
                toe.push((f, u, sim));
            }
        }
    }
    let k = sims.first().map_or(1, |s| s.curves.len()) as f64;
    let pool = |v: &mut dyn Iterator<Item = f64>| {
        let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
        s / n.max(1) as f64 * (1.0 + 1.0 / k)
    };
    let var_a = pool(&mut rows.iter().map(|r| r.1)) + DISPLACEMENT_FLOOR_MM.powi(2);
    let var_b = pool(&mut rows.iter().map(|r| r.3));
    let toe_var =
        pool(&mut toe.iter().map(|t| mean_sd(&t.2).1.powi(2))) + DISPLACEMENT_FLOOR_MM.powi(2);
    CurveFeatures {
        intercepts: rows
            .iter()
            .map(|r| Residual {
                x: r.4,
                r: r.0,
                var: var_a,
            })
            .collect(),
        slopes: rows
            .iter()
            .map(|r| Residual {
                x: r.4,
                r: r.2,
                // The LVDT floor on a slope read over 0.4 of the peak force.
                var: var_b + (DISPLACEMENT_FLOOR_MM / (0.4 * r.4)).powi(2),
            })
            .collect(),
        toe: toe
            .iter()
            .map(|t| Residual {
                x: t.0,
                r: t.1 - mean_sd(&t.2).0,
                var: toe_var,
            })
            .collect(),
    }
}

/// Seed variance of a measure at each disc: c / (D² t), inverse to its particle count at
/// fixed radii, with c pooled over the discs. A disc's own two or three seeds give too rough
/// a variance to weigh its residual by, and one pooled value across diameters misjudges the
/// small discs, whose seed scatter is about twice that of discs 1.4 times larger.
fn seed_variances(discs: &[Disc], sims: &[Sims], values: impl Fn(&Sims) -> Vec<f64>) -> Vec<f64> {
    let size = |d: &Disc| d.d * d.d * d.t;
    let c = discs
        .iter()
        .zip(sims)
        .map(|(d, s)| mean_sd(&values(s)).1.powi(2) * size(d))
        .sum::<f64>()
        / discs.len().max(1) as f64;
    discs.iter().map(|d| c / size(d)).collect()
}

/// Displacement residuals at the peaks (x = lab peak force [kN], r [mm]).
fn peak_residuals(discs: &[Disc], sims: &[Sims]) -> Vec<Residual> {
    let vars = seed_variances(discs, sims, |s| s.displacement.clone());
    discs
        .iter()
        .zip(sims)
        .zip(vars)
        .filter_map(|((disc, s), var)| {
            let lab = disc.lab?;
            let (u, st) = (lab.peak_displacement_mm?, lab.tensile_strength_mpa?);
            let k = s.displacement.len() as f64;
            Some(Residual {
                x: st * PI * disc.d * disc.t / 2.0 / 1e3,
                r: u - mean_sd(&s.displacement).0,
                var: var * (1.0 + 1.0 / k) + DISPLACEMENT_FLOOR_MM.powi(2),
            })
        })
        .collect()
}

/// Strength log-residuals ln(lab / model) with a covariate, and the seed variance by size.
fn strength_residuals(
    discs: &[Disc],
    sims: &[Sims],
    covariate: impl Fn(&Disc) -> Option<f64>,
) -> Vec<Residual> {
    let logs = |s: &Sims| s.strength.iter().map(|y| y.ln()).collect::<Vec<_>>();
    let vars = seed_variances(discs, sims, logs);
    discs
        .iter()
        .zip(sims)
        .zip(vars)
        .filter_map(|((disc, s), var)| {
            let x = disc.lab?.tensile_strength_mpa?;
            let k = s.strength.len() as f64;
            Some(Residual {
                x: covariate(disc)?,
                r: x.ln() - mean_sd(&logs(s)).0,
                var: var * (1.0 + 1.0 / k) + STRENGTH_FLOOR.powi(2),
            })
        })
        .collect()
}

/// Geometric mean of positive values.
fn geomean(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x.ln(), n + 1));
    (s / n.max(1) as f64).exp()
}

fn distinct(v: &[f64], ratio: f64) -> bool {
    let (lo, hi) = v
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &x| (a.min(x), b.max(x)));
    v.len() >= 3 && hi >= ratio * lo
}

/// d2(n): expected range of n standard normal samples (n = 2..10).
fn d2(n: usize) -> Option<f64> {
    [
        1.128, 1.693, 2.059, 2.326, 2.534, 2.704, 2.847, 2.970, 3.078,
    ]
    .get(n.checked_sub(2)?)
    .copied()
}

fn untestable(name: &'static str, why: &str) -> Cause {
    Cause {
        name,
        score: None,
        status: Status::Untestable,
        fit: None,
        note: why.into(),
    }
}

fn tested(name: &'static str, fit: Fit, note: String) -> Cause {
    Cause {
        name,
        score: Some(fit.delta_aic),
        status: if fit.delta_aic < SUPPORT {
            Status::Supported
        } else {
            Status::Rejected
        },
        fit: Some(fit),
        note,
    }
}

/// References of the size and rate covariates: geometric means over the specimens.
struct Covariates {
    d_ref: f64,
    rate_ref: Option<f64>,
}

impl Covariates {
    fn of(discs: &[Disc]) -> Covariates {
        let rates: Vec<f64> = discs.iter().filter_map(|d| d.rate).collect();
        Covariates {
            d_ref: geomean(discs.iter().map(|d| d.d)),
            rate_ref: (!rates.is_empty()).then(|| geomean(rates.iter().copied())),
        }
    }
}

/// Tests every cause on the residuals of `sims`.
/// The model's platen coupling compliance [mm/kN]: its indentation at the peak over the peak
/// force, the mean over every disc and seed.
fn coupling_compliance(sims: &[Sims]) -> f64 {
    let v: Vec<f64> = sims
        .iter()
        .flat_map(|s| {
            s.curves
                .iter()
                .zip(&s.indentation)
                .map(|(c, i)| i / peak_force(c).max(1e-9))
        })
        .collect();
    mean_sd(&v).0
}

fn test_causes(
    ds: &Dataset,
    discs: &[Disc],
    sims: &[Sims],
    modulus: Option<&Modulus>,
    compression: Option<&Compression>,
    ucs_spread: f64,
    sfp: f64,
) -> Vec<Cause> {
    let cov = Covariates::of(discs);
    let curves = curve_features(discs, sims);
    let peaks = peak_residuals(discs, sims);
    let mut out = Vec::new();
    // seating: a common offset of the intercepts; closure and force from the toe.
    out.push(if curves.intercepts.is_empty() {
        untestable("seating", "no measured curves: a toe lives in the start of a curve")
    } else {
        let mut f = causes::level(&curves.intercepts, "test_system.closure_mm", 2);
        let toe = causes::seating(&curves.toe);
        f.params = toe.params;
        let note = format!(
            "intercept of the {:.0}-{:.0} % line on {} curves, RMS {:.4} mm beside a seed noise of {:.4} mm",
            100.0 * LINE[0],
            100.0 * LINE[LINE.len() - 1],
            curves.intercepts.len(),
            f.rms_before,
            curves.intercepts[0].var.sqrt()
        );
        tested("seating", f, note)
    });
    // compliance: a common excess of the slopes (or of the peak displacements, per force).
    let enough = curves.slopes.len() >= 3 || peaks.len() >= 3;
    out.push(match modulus {
        _ if !enough => untestable(
            "compliance",
            "needs 3 curves or 3 specimens with peak displacements",
        ),
        None => untestable(
            "compliance",
            "no E in [material]: a displacement residual proportional to force cannot be told from a wrong bond modulus",
        ),
        Some(m) if !m.matched => untestable(
            "compliance",
            &format!("the model's E ({:.2} GPa) could not be brought to the dataset's ({:.2} GPa)", m.model_gpa.1, m.lab_gpa),
        ),
        Some(_) if curves.slopes.len() >= 3 => {
            let f = causes::level(&curves.slopes, "test_system.compliance_mm_per_kn", 1);
            let note = format!(
                "slope of the line on {} curves, E matched: RMS excess {:.2e} mm/kN beside a seed noise of {:.2e}",
                curves.slopes.len(),
                f.rms_before,
                curves.slopes[0].var.sqrt()
            );
            tested("compliance", f, note)
        }
        Some(_) => {
            let f = causes::compliance(&peaks);
            let note = format!("peak displacement residual against peak force on {} specimens, E matched", peaks.len());
            tested("compliance", f, note)
        }
    });
    // coupling: the model's own platen coupling softer than the lab's (slopes or peak
    // displacements below the model's), taken up by a stiffer SFP.
    let c_p = coupling_compliance(sims);
    let e_note = match modulus {
        Some(m) if m.matched => "E matched",
        _ => "E not matched or not given: a bond modulus too soft would show the same",
    };
    out.push(match coupling_data(curves.slopes.clone(), peaks.clone()) {
        Some((d, false)) => {
            let f = causes::coupling(&d, c_p, sfp, false);
            let note = format!(
                "slope of the line on {} curves against the model's, whose coupling gives {:.2e} mm/kN of it; {e_note}",
                d.len(),
                c_p
            );
            tested("coupling", f, note)
        }
        Some((d, true)) => {
            let f = causes::coupling(&d, c_p, sfp, true);
            let note = format!(
                "peak displacement residual against peak force on {} specimens, coupling {:.2e} mm/kN; {e_note}",
                d.len(),
                c_p
            );
            tested("coupling", f, note)
        }
        None => untestable(
            "coupling",
            "needs 3 curves or 3 specimens with peak displacements",
        ),
    });
    // heterogeneity
    let plain = strength_residuals(discs, sims, |_| Some(0.0));
    out.push(if plain.len() >= 3 {
        let f = causes::scatter(&plain);
        let note = format!(
            "{} specimens: strength spread {:.2} times the model's seed noise",
            plain.len(),
            f.rms_before
        );
        tested("heterogeneity", f, note)
    } else {
        match (ds.targets.range(Measure::TensileStrength), ds.tests.as_ref().and_then(|t| t.count)) {
            (Some([lo, hi]), Some(n)) if d2(n as usize).is_some() && hi > lo => {
                let s = (hi - lo) / d2(n as usize).unwrap_or(1.0) / (0.5 * (lo + hi));
                let logs: Vec<f64> = sims[0].strength.iter().map(|x| x.ln()).collect();
                let v = mean_sd(&logs).1.powi(2) + STRENGTH_FLOOR.powi(2);
                let f = causes::scatter_summary(n as usize, s * s, v);
                let note = format!(
                    "lab CoV {:.1} % estimated from the range of {n} tests (d2), model seed CoV {:.1} %",
                    100.0 * s,
                    100.0 * v.sqrt()
                );
                tested("heterogeneity", f, note)
            }
            _ => untestable("heterogeneity", "needs 3 specimens with strengths, or a range and a test count"),
        }
    });
    // size
    let sizes: Vec<f64> = discs
        .iter()
        .filter(|d| d.lab.is_some_and(|l| l.tensile_strength_mpa.is_some()))
        .map(|d| d.d)
        .collect();
    out.push(if distinct(&sizes, 1.05) {
        let d = strength_residuals(discs, sims, |d| Some((d.d / cov.d_ref).ln()));
        let mut f = causes::trend(&d, "bond.size_exponent");
        f.params[0].1 = -f.params[0].1;
        f.params.push(("bond.size_reference_mm".into(), cov.d_ref));
        let note = format!(
            "strength log-residual against ln D over {} specimens",
            d.len()
        );
        tested("size", f, note)
    } else {
        untestable(
            "size",
            "needs 3 specimens with strengths over at least two diameters (5 % apart)",
        )
    });
    // rate
    let rates: Vec<f64> = discs
        .iter()
        .filter(|d| d.lab.is_some_and(|l| l.tensile_strength_mpa.is_some()))
        .filter_map(|d| d.rate)
        .collect();
    out.push(match cov.rate_ref {
        Some(r0) if distinct(&rates, 2.0) => {
            let d = strength_residuals(discs, sims, |d| d.rate.map(|r| (r / r0).ln()));
            let mut f = causes::trend(&d, "bond.rate_coefficient");
            f.params.push(("bond.rate_reference_kn_s".into(), r0));
            let note = format!(
                "strength log-residual against ln rate over {} specimens",
                d.len()
            );
            tested("rate", f, note)
        }
        _ => untestable(
            "rate",
            "needs 3 specimens with strengths and loading rates at least a factor 2 apart",
        ),
    });
    // ucs_bts_ratio
    out.push(match compression {
        Some(c) if c.lab_ratio.is_some() => {
            let lab = c.lab_ratio.unwrap_or(1.0);
            let bts_logs: Vec<f64> = sims.iter().flat_map(|s| s.strength.iter().map(|x| x.ln())).collect();
            let bts_var = mean_sd(&bts_logs).1.powi(2) / bts_logs.len() as f64;
            let d = Residual {
                x: 0.0,
                r: (lab / c.model_ratio).ln(),
                var: ucs_spread + bts_var + ds.material.tolerance().powi(2),
            };
            let f = causes::ratio(d);
            let note = format!(
                "UCS/BTS {:.2} in the lab, {:.2} in the model; no compact extension of the parallel-bond model is implemented (flat joints or clumps would be), so the gain is the fit's",
                lab, c.model_ratio
            );
            tested("ucs_bts_ratio", f, note)
        }
        _ => untestable("ucs_bts_ratio", "no UCS in [material]"),
    });
    out
}

/// The residuals the coupling is judged on: the curves' slopes when 3 or more, else the peak
/// displacements (`true`: per force) when 3 or more.
fn coupling_data(slopes: Vec<Residual>, peaks: Vec<Residual>) -> Option<(Vec<Residual>, bool)> {
    if slopes.len() >= 3 {
        Some((slopes, false))
    } else if peaks.len() >= 3 {
        Some((peaks, true))
    } else {
        None
    }
}

/// Applies a cause's fitted parameters to `c`.
fn extend(c: &mut Config, cause: &str, params: &[(String, f64)]) {
    let get = |k: &str| params.iter().find(|p| p.0 == k).map(|p| p.1);
    match cause {
        // The test-system terms are fitted to the residual on top of the base's own, so they
        // add to it (a closure on top of a closure keeps the fitted closing force).
        "seating" => {
            c.test_system.closure_mm += get("test_system.closure_mm").unwrap_or(0.0);
            c.test_system.closure_kn = get("test_system.closure_kn").unwrap_or(1.0);
        }
        "coupling" => c.platen.sfp = get("platen.sfp").unwrap_or(c.platen.sfp),
        "compliance" => {
            c.test_system.compliance_mm_per_kn +=
                get("test_system.compliance_mm_per_kn").unwrap_or(0.0)
        }
        "size" => {
            c.bond.size_exponent = get("bond.size_exponent").unwrap_or(0.0).clamp(-2.0, 2.0);
            c.bond.size_reference_mm = get("bond.size_reference_mm").unwrap_or(50.0);
        }
        "rate" => {
            c.bond.rate_coefficient = get("bond.rate_coefficient").unwrap_or(0.0).clamp(-1.0, 1.0);
            c.bond.rate_reference_kn_s = get("bond.rate_reference_kn_s").unwrap_or(0.0067);
        }
        "heterogeneity" => {
            if let Some(cov) = get("bond.strength_cov") {
                c.bond.idist = 1;
                c.bond.strength_cov = cov;
            }
        }
        _ => {}
    }
}

/// Diagnoses `ds`: see the module doc. `simulator` runs the base calibration's candidates.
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
            // Mean of a measure over the compression runs.
            let mean = |runs: &[ucs::Compression], g: &dyn Fn(&ucs::Compression) -> f64| {
                mean_sd(&runs.iter().map(g).collect::<Vec<_>>()).0
            };
            let e = |r: &ucs::Compression| r.youngs_modulus_tangent / GPA;
            let mut runs = compress(&template, &opts.ucs_seeds)?;
            let e0 = mean(&runs, &e);
            let pbn0 = template.bond.pbn;
            let mut e1 = e0;
            if e0 > 0.0 && (e0 / lab - 1.0).abs() > 0.5 * ds.material.tolerance() {
                template.bond.pbn = pbn0 * lab / e0;
                runs = compress(&template, &opts.ucs_seeds)?;
                e1 = mean(&runs, &e);
            }
            campaign.free.retain(|f| f.key != Key::Pbn);
            Some(Modulus {
                lab_gpa: lab,
                model_gpa: (e0, e1),
                pbn_gpa: (pbn0, template.bond.pbn),
                poisson: (mean(&runs, &|r| r.poisson_ratio), ds.material.poisson_ratio),
                platen_gpa: mean(&runs, &|r| r.youngs_modulus_platen / GPA),
                matched: (e1 / lab - 1.0).abs() <= ds.material.tolerance(),
            })
        }
        None => None,
    };
    if campaign.free.is_empty() {
        return Err(Error::invalid(
            "campaign.free",
            "has no parameter left to calibrate once E sets PBN",
        ));
    }
    // 2. The base calibration, on the Brazilian targets: E has set PBN in step 1, and the
    // compression values are the residuals step 4 tests, not ranges to fit away.
    let mut brazilian = ds.clone();
    brazilian
        .targets
        .ranges
        .retain(|t| t.measure.test() == Test::Brazil);
    let outcome =
        calibration::calibrate(&brazilian, &campaign, &template, simulator, ledger, on_eval)?;
    let base = outcome.best_config.clone();
    // 3. Every disc on the noise seeds.
    let discs = discs(ds, &base);
    let sims = simulate(&base, &discs, &opts.noise_seeds)?;
    let bts = mean_sd(
        &sims
            .iter()
            .flat_map(|s| s.strength.clone())
            .collect::<Vec<_>>(),
    )
    .0;
    let (compression, ucs_spread) = if ds.material.ucs_mpa.is_some() || modulus.is_some() {
        let runs = compress(&base, &opts.ucs_seeds)?;
        let u: Vec<f64> = runs.iter().map(|r| r.ucs / MPA).collect();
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
    let causes = test_causes(
        ds,
        &discs,
        &sims,
        modulus.as_ref(),
        compression.as_ref(),
        ucs_spread,
        base.platen.sfp,
    );
    let winner = causes
        .iter()
        .filter(|c| c.status == Status::Supported)
        .min_by(|a, b| a.score.unwrap_or(0.0).total_cmp(&b.score.unwrap_or(0.0)));
    // 5. The winner's extension, rerun.
    let mut config = base.clone();
    let (mut extension_params, mut gain) = (Vec::new(), None);
    let mut extended: Option<Vec<Sims>> = None;
    let mut unexplained = Vec::new();
    if let Some(w) = winner {
        let fit = w.fit.clone().expect("a supported cause was fitted");
        let mut params = fit.params.clone();
        if w.name == "heterogeneity" {
            params = heterogeneity_extension(&base, &discs, &sims, &fit, opts)?;
        }
        params.retain(|p| p.0.contains('.'));
        extend(&mut config, w.name, &params);
        extension_params = params;
        if w.name == "ucs_bts_ratio" {
            gain = Some(Gain {
                error_before: fit.rms_before,
                error_after: fit.rms_after,
                criterion_delta: fit.delta_aic,
                measured_by: "fit",
                units: "ln(UCS/BTS)",
            });
        } else {
            let mut after = if matches!(w.name, "seating" | "compliance") {
                // The base runs already read through the base's test system: only the fitted
                // terms are added.
                let mut delta = base.clone();
                delta.test_system = Default::default();
                extend(&mut delta, w.name, &extension_params);
                let ts = Model::from_config(&delta)?.test_system;
                sims.iter().map(|s| s.read_through(&ts)).collect()
            } else {
                simulate(&config, &discs, &opts.noise_seeds)?
            };
            let retest = |after: &[Sims], sfp: f64| {
                test_causes(
                    ds,
                    &discs,
                    after,
                    modulus.as_ref(),
                    compression.as_ref(),
                    ucs_spread,
                    sfp,
                )
            };
            let mut again = retest(&after, config.platen.sfp);
            // The coupling's first SFP rests on the compliance read at the peak, a secant where
            // the slope is a tangent. One secant step in ln SFP, through the level before and
            // after the first rerun, to a level of zero; then the gain is measured on its rerun.
            if w.name == "coupling" {
                let level = |s: &[Sims]| {
                    coupling_data(curve_features(&discs, s).slopes, peak_residuals(&discs, s))
                        .map_or(0.0, |(d, per_force)| causes::signed_level(&d, per_force))
                };
                let (s0, s1) = (base.platen.sfp, config.platen.sfp);
                let (a0, a1) = (level(&sims), level(&after));
                if s1 != s0 && a1 != a0 {
                    let t = a0 / (a0 - a1);
                    let s2 = (s0.ln() + t * (s1 / s0).ln()).exp().clamp(s0, 10.0 * s0);
                    extension_params = vec![("platen.sfp".into(), s2)];
                    extend(&mut config, w.name, &extension_params);
                    after = simulate(&config, &discs, &opts.noise_seeds)?;
                    again = retest(&after, config.platen.sfp);
                }
            }
            let refit = again
                .iter()
                .find(|c| c.name == w.name)
                .and_then(|c| c.fit.clone());
            if let Some(r) = refit {
                // The rerun's residuals against the model alone, as before: what is left.
                let units = match w.name {
                    "seating" | "compliance" => "mm",
                    "coupling" => match coupling_data(
                        curve_features(&discs, &after).slopes,
                        peak_residuals(&discs, &after),
                    ) {
                        Some((_, false)) => "mm/kN",
                        _ => "mm",
                    },
                    "heterogeneity" => "strength spread / model noise",
                    _ => "ln(strength)",
                };
                gain = Some(Gain {
                    error_before: fit.rms_before,
                    error_after: r.rms_before,
                    criterion_delta: fit.delta_aic,
                    measured_by: if matches!(w.name, "seating" | "compliance") {
                        "the same runs read through the fitted test system"
                    } else {
                        "rerun"
                    },
                    units,
                });
                if r.delta_aic < SUPPORT {
                    unexplained.push(format!("{}: still supported after the rerun (ΔAIC {:.1}); the extension explains part of it", w.name, r.delta_aic));
                }
            }
            extended = Some(after);
        }
    }
    for c in causes.iter().filter(|c| c.status == Status::Supported) {
        if winner.is_some_and(|w| w.name != c.name) {
            unexplained.push(format!(
                "{} is supported too (ΔAIC {:.1}), not fitted",
                c.name,
                c.score.unwrap_or(0.0)
            ));
        }
    }
    for c in causes.iter().filter(|c| c.status == Status::Untestable) {
        unexplained.push(format!("{}: untestable, {}", c.name, c.note));
    }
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
                model_displacement_mm: mean_sd(&s.displacement),
                model_indentation_mm: mean_sd(&s.indentation).0,
                lab_curve: d.lab.and_then(|l| l.curve.clone()),
                model_curve: s.curves.first().cloned().unwrap_or_default(),
                extended_curve: extended
                    .as_ref()
                    .and_then(|e| e.get(i))
                    .and_then(|e| e.curves.first().cloned()),
            })
            .collect(),
        cause: winner.map_or("none".into(), |w| w.name.to_string()),
        causes,
        extension_params,
        gain,
        unexplained,
        config,
        wall_s: t0.elapsed().as_secs_f64(),
    })
}

/// The IDIST spread that adds the specimen scatter τ: one probe at CoV 0.5 gives the seed
/// variance it adds (ln strength), taken as growing with CoV²; the CoV follows, in (0, 1].
fn heterogeneity_extension(
    base: &Config,
    discs: &[Disc],
    sims: &[Sims],
    fit: &Fit,
    opts: &Options,
) -> Result<Vec<(String, f64)>> {
    const PROBE: f64 = 0.5;
    let tau = fit.params[0].1;
    let mut probe = base.clone();
    probe.bond.idist = 1;
    probe.bond.strength_cov = PROBE;
    let first = std::slice::from_ref(&discs[0]);
    let p = simulate(&probe, first, &opts.noise_seeds)?;
    let var = |s: &Sims| {
        mean_sd(&s.strength.iter().map(|x| x.ln()).collect::<Vec<_>>())
            .1
            .powi(2)
    };
    let added = (var(&p[0]) - var(&sims[0])) / (PROBE * PROBE);
    let cov = if added > 0.0 {
        (tau * tau / added).sqrt().clamp(0.01, 1.0)
    } else {
        1.0
    };
    Ok(vec![
        ("bond.strength_cov".into(), cov),
        ("specimen_scatter".into(), tau),
    ])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fitted_test_system_adds_to_the_one_the_base_runs_already_read_through() {
        let mut c = crate::calibration::job::trial3().unwrap();
        c.test_system.compliance_mm_per_kn = 0.01;
        c.test_system.closure_mm = 0.1;
        c.test_system.closure_kn = 2.0;
        let fit = |k: &str, v: f64| vec![(k.to_string(), v)];
        extend(
            &mut c,
            "compliance",
            &fit("test_system.compliance_mm_per_kn", 0.02),
        );
        assert!((c.test_system.compliance_mm_per_kn - 0.03).abs() < 1e-12);
        assert_eq!(
            c.test_system.closure_mm, 0.1,
            "compliance leaves the closure alone"
        );
        let seat = [
            ("test_system.closure_mm".to_string(), 0.2),
            ("test_system.closure_kn".to_string(), 1.5),
        ];
        extend(&mut c, "seating", &seat);
        assert!((c.test_system.closure_mm - 0.3).abs() < 1e-12);
        assert_eq!(c.test_system.closure_kn, 1.5);
        extend(&mut c, "coupling", &fit("platen.sfp", 2.5));
        assert_eq!(c.platen.sfp, 2.5);
    }
}
