//! What the causes are tested on: every specimen's disc simulated on the noise seeds beside
//! its lab values, and the residuals read from them (curve lines, toes, peaks, strengths),
//! each with its noise.

use super::fit::Residual;
use super::{Compression, Modulus};
use crate::calibration::{RunSummary, Simulator};
use crate::error::{Error, Result};
use crate::io::config::Config;
use crate::io::lab::{Dataset, Specimen};
use crate::math::{mean_sd, MM};
use crate::measure::{Measure, Test};
use crate::record::{self, Reading};
use rayon::prelude::*;
use std::f64::consts::PI;

/// Relative measurement noise floor of a lab strength (load cell).
pub(crate) const STRENGTH_FLOOR: f64 = 0.01;
/// Measurement noise floor of a lab displacement [mm] (LVDT).
pub(crate) const DISPLACEMENT_FLOOR_MM: f64 = 0.002;

/// What one specimen's seeds gave.
#[derive(Clone)]
pub(crate) struct Sims {
    /// Strengths [MPa].
    pub strength: Vec<f64>,
    /// Displacements at peak [mm].
    pub displacement: Vec<f64>,
    /// Of them, the platen contacts' indentation [mm].
    pub indentation: Vec<f64>,
    /// Rising curves (displacement mm, force kN) up to the peak.
    pub curves: Vec<Vec<(f64, f64)>>,
}

impl Sims {
    /// The same runs read through test system `ts`: it changes what is read, not the
    /// dynamics, so these are the runs a rerun with it would give.
    pub fn read_through(&self, ts: &crate::model::TestSystem) -> Sims {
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
            curves: self.curves.iter().map(|c| ts.read_curve(c)).collect(),
        }
    }
}

/// The disc a specimen is: its geometry and rate, its lab values.
pub(crate) struct Disc<'a> {
    /// Specimen id.
    pub id: String,
    /// Diameter [mm].
    pub d: f64,
    /// Thickness [mm].
    pub t: f64,
    /// Loading rate [kN/s].
    pub rate: Option<f64>,
    /// Its lab values.
    pub lab: Option<&'a Specimen>,
}

/// The discs of `ds`: its specimens, or its mean disc.
pub(crate) fn discs<'a>(ds: &'a Dataset, template: &Config) -> Vec<Disc<'a>> {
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

/// Seeds of disc i are the noise seeds plus i times this: every disc its own packings, so
/// discs of one size and rate are as many independent runs as the seed noise pools.
const DISC_SEED_STRIDE: u64 = 10_000;

/// Runs every disc on every seed through `sim`, in parallel.
pub(crate) fn simulate(
    sim: &Simulator,
    c: &Config,
    discs: &[Disc],
    seeds: &[u64],
) -> Result<Vec<Sims>> {
    let configs: Vec<Config> = discs
        .iter()
        .enumerate()
        .flat_map(|(i, d)| {
            let offset = DISC_SEED_STRIDE * i as u64;
            seeds.iter().map(move |&s| with_disc(c, d, s + offset))
        })
        .collect();
    let runs: Vec<RunSummary> = configs
        .par_iter()
        .map(|c| sim(c, &[Test::Brazil]))
        .collect();
    let mut it = runs.into_iter();
    discs
        .iter()
        .map(|disc| {
            let mut s = Sims {
                strength: vec![],
                displacement: vec![],
                indentation: vec![],
                curves: vec![],
            };
            for r in it.by_ref().take(seeds.len()) {
                if let Some(e) = r.error {
                    return Err(Error::invalid(format!("diagnose: disc {}", disc.id), e));
                }
                s.strength.push(r.strength());
                s.displacement.push(r.displacement());
                s.indentation.push(r.detail.indentation_mm);
                s.curves.push(r.detail.curve);
            }
            Ok(s)
        })
        .collect()
}

/// What the compression tests of one config gave, per seed.
pub(crate) struct Compressions {
    /// Gauge (tangent) E [GPa].
    pub youngs_modulus_gpa: Vec<f64>,
    /// E read from the platen travel [GPa].
    pub platen_modulus_gpa: Vec<f64>,
    /// Poisson's ratio.
    pub poisson_ratio: Vec<f64>,
    /// UCS [MPa].
    pub ucs_mpa: Vec<f64>,
}

/// Compression tests of `c` on `seeds` through `sim`, in parallel.
pub(crate) fn compress(sim: &Simulator, c: &Config, seeds: &[u64]) -> Result<Compressions> {
    let runs: Vec<RunSummary> = seeds
        .par_iter()
        .map(|&s| {
            let mut c = c.clone();
            c.seed = s;
            sim(&c, &[Test::Ucs])
        })
        .collect();
    let mut out = Compressions {
        youngs_modulus_gpa: vec![],
        platen_modulus_gpa: vec![],
        poisson_ratio: vec![],
        ucs_mpa: vec![],
    };
    for r in runs {
        if let Some(e) = r.error {
            return Err(Error::invalid("diagnose: compression test", e));
        }
        let get = |m: Measure| r.get(m).unwrap_or(0.0);
        out.youngs_modulus_gpa.push(get(Measure::YoungsModulus));
        out.poisson_ratio.push(get(Measure::PoissonRatio));
        out.ucs_mpa.push(get(Measure::Ucs));
        out.platen_modulus_gpa
            .push(r.detail.platen_modulus_gpa.unwrap_or(0.0));
    }
    Ok(out)
}

/// The displacement where a rising curve first reaches force `f` [kN], interpolated.
pub fn displacement_at(curve: &[(f64, f64)], f: f64) -> Option<f64> {
    curve.windows(2).find_map(|w| {
        let ((u0, f0), (u1, f1)) = (w[0], w[1]);
        (f0 < f && f1 >= f).then(|| u0 + (f - f0) / (f1 - f0) * (u1 - u0))
    })
}

/// The largest force of a curve [kN].
pub(crate) fn peak_force(curve: &[(f64, f64)]) -> f64 {
    curve.iter().map(|p| p.1).fold(0.0, f64::max)
}

/// The force at which a lab record starts [kN]: its pre-load, where its displacement was
/// zeroed (0 for a record from first contact).
fn preload(disc: &Disc) -> f64 {
    disc.lab
        .and_then(|l| l.curve.as_ref()?.first())
        .map_or(0.0, |p| p.1.max(0.0))
}

/// A specimen's record read beside the model's curves, each read as the record was.
#[derive(Clone, Debug)]
pub(crate) struct Readings {
    /// The lab record's reading.
    pub lab: Reading,
    /// Each noise seed's model curve, read at the record's pre-load and ramp forces.
    pub model: Vec<Reading>,
}

/// What the records show against the model, per specimen whose record can be read: the
/// seating travel [mm] and the ramp compliance 1/k [mm/kN], lab minus model, each with the
/// model's seed variance pooled over the specimens as c / (D² t), the lab reading's own and
/// a floor. The lab's specimen scatter is fitted beside them (`fit`).
pub(crate) struct CurveFeatures {
    /// Seating travel residuals [mm], x the lab's pre-load [kN].
    pub seating: Vec<Residual>,
    /// The disc of each seating residual.
    pub seating_discs: Vec<usize>,
    /// Ramp compliance residuals [mm/kN], x the ramp's middle force [kN].
    pub slopes: Vec<Residual>,
    /// The same as log ratios ln(C_lab / C_model), x the share of the model's ramp
    /// compliance that its platen contacts take (indentation over force at the peak, over
    /// the ramp's compliance).
    pub ratios: Vec<Residual>,
    /// Every disc's readings (`None`: no record, or none that can be read).
    pub readings: Vec<Option<Readings>>,
    /// The records, or the parts of them, left out, and why: (disc, what is left out, why).
    pub left_out: Vec<LeftOut>,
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

/// A disc's size measure D² t [mm³], to which its particle count is proportional.
fn size(d: &Disc) -> f64 {
    d.d * d.d * d.t
}

/// A part of disc `.0`'s record (`.1`) left out, and why (`.2`).
pub(crate) type LeftOut = (usize, &'static str, String);

/// Every disc's lab record and model curves read, or why not.
fn read_all(discs: &[Disc], sims: &[Sims]) -> (Vec<Option<Readings>>, Vec<LeftOut>) {
    let mut left_out = Vec::new();
    let readings = discs
        .iter()
        .zip(sims)
        .enumerate()
        .map(|(i, (disc, s))| {
            let curve = disc.lab.and_then(|l| l.curve.as_ref())?;
            let lab = match record::read(curve) {
                Ok(r) => r,
                Err(why) => {
                    left_out.push((i, "the record", why));
                    return None;
                }
            };
            let model: std::result::Result<Vec<Reading>, String> =
                s.curves.iter().map(|c| record::read_as(c, &lab)).collect();
            match model {
                Ok(model) => Some(Readings { lab, model }),
                Err(why) => {
                    left_out.push((i, "the record", format!("the model's curve: {why}")));
                    None
                }
            }
        })
        .collect();
    (readings, left_out)
}

pub(crate) fn curve_features(discs: &[Disc], sims: &[Sims]) -> CurveFeatures {
    let (readings, mut left_out) = read_all(discs, sims);
    let k = sims.first().map_or(1, |s| s.curves.len()) as f64;
    // Per disc: (lab − model mean, the model's seed variance, the lab reading's variance, D² t).
    type Row = (usize, f64, f64, f64, f64, f64);
    let (mut seat, mut slope, mut ratio): (Vec<Row>, Vec<Row>, Vec<Row>) = (vec![], vec![], vec![]);
    for (i, r) in readings.iter().enumerate() {
        let Some(r) = r else { continue };
        let lab = &r.lab;
        let (c, c_se) = lab.ramp.compliance();
        let (cm, cs) = mean_sd(
            &r.model
                .iter()
                .map(|m| m.ramp.compliance().0)
                .collect::<Vec<_>>(),
        );
        let mid = 0.5 * (lab.ramp.force_kn[0] + lab.ramp.force_kn[1]);
        slope.push((i, c - cm, cs * cs, c_se * c_se, mid, size(&discs[i])));
        let logs: Vec<f64> = r.model.iter().map(|m| m.ramp.compliance().0.ln()).collect();
        let (lm, ls) = mean_sd(&logs);
        let s = &sims[i];
        let share = mean_sd(
            &s.indentation
                .iter()
                .zip(&s.curves)
                .zip(&r.model)
                .map(|((u, c), m)| u / peak_force(c).max(1e-9) / m.ramp.compliance().0)
                .collect::<Vec<_>>(),
        )
        .0;
        let floor = (DISPLACEMENT_FLOOR_MM / (0.8 * mid) / c).powi(2);
        ratio.push((
            i,
            c.ln() - lm,
            ls * ls,
            (c_se / c).powi(2) + floor,
            share,
            size(&discs[i]),
        ));
        match &lab.start_note {
            Some(why) => left_out.push((i, "its seating", why.clone())),
            None => {
                let (sm, ss) = mean_sd(&r.model.iter().map(|m| m.seating_mm).collect::<Vec<_>>());
                // The ramp's foot at the pre-load: the line's scatter there.
                let k = lab.ramp.stiffness_kn_mm;
                let lever = (lab.ramp.centre.1 - lab.preload_kn) * lab.ramp.se_kn_mm / (k * k);
                let own = (lab.ramp.noise_kn / k).powi(2) / lab.ramp.points as f64 + lever * lever;
                seat.push((
                    i,
                    lab.seating_mm - sm,
                    ss * ss,
                    own,
                    lab.preload_kn,
                    size(&discs[i]),
                ));
            }
        }
        if let Some(why) = &lab.zero_note {
            left_out.push((i, "its displacement at peak", why.clone()));
        }
    }
    // The seed variances pooled over the specimens as c / (D² t), with the mean's own.
    let residuals = |rows: &[Row], floor: &dyn Fn(&Row) -> f64| -> Vec<Residual> {
        let c = pooled(rows.iter().map(|r| (r.2, r.5))) * (1.0 + 1.0 / k);
        let df = rows.len() as f64 * (k - 1.0);
        rows.iter()
            .map(|r| Residual {
                x: r.4,
                r: r.1,
                var: c / r.5 + r.3 + floor(r),
                df,
            })
            .collect()
    };
    CurveFeatures {
        seating: residuals(&seat, &|_| DISPLACEMENT_FLOOR_MM.powi(2)),
        seating_discs: seat.iter().map(|r| r.0).collect(),
        // The LVDT floor on a compliance read over 0.4 of the rise.
        slopes: residuals(&slope, &|r| (DISPLACEMENT_FLOOR_MM / (0.8 * r.4)).powi(2)),
        ratios: residuals(&ratio, &|_| 0.0),
        readings,
        left_out,
    }
}

/// Seed variance of a measure at each disc: c / (D² t), inverse to its particle count at
/// fixed radii, with c pooled over the discs. A disc's own two or three seeds give too rough
/// a variance to weigh its residual by, and one pooled value across diameters misjudges the
/// small discs, whose seed scatter is about twice that of discs 1.4 times larger.
fn seed_variances(discs: &[Disc], sims: &[Sims], values: impl Fn(&Sims) -> Vec<f64>) -> Vec<f64> {
    let c = pooled(
        discs
            .iter()
            .zip(sims)
            .map(|(d, s)| (mean_sd(&values(s)).1.powi(2), size(d))),
    );
    discs.iter().map(|d| c / size(d)).collect()
}

/// The degrees of freedom of a seed variance pooled over every disc of `sims`.
fn seed_df(sims: &[Sims]) -> f64 {
    sims.iter()
        .map(|s| s.strength.len().saturating_sub(1) as f64)
        .sum()
}

/// The c of a variance c / (D² t) pooled over (variance, D² t) pairs: the mean of their
/// products.
fn pooled(pairs: impl ExactSizeIterator<Item = (f64, f64)>) -> f64 {
    let n = pairs.len().max(1) as f64;
    pairs.map(|(v, size)| v * size).sum::<f64>() / n
}

/// The model's displacements at peak of `disc` read from the lab record's zero, at its
/// pre-load [mm].
pub(crate) fn from_zero(disc: &Disc, s: &Sims) -> Vec<f64> {
    let f0 = preload(disc);
    s.displacement
        .iter()
        .zip(&s.curves)
        .map(|(u, c)| u - displacement_at(c, f0).unwrap_or(0.0))
        .collect()
}

/// Displacement residuals at the peaks (x = lab peak force [kN], r [mm]), but for the discs
/// in `skip` (a record whose zero cannot be read).
pub(crate) fn peak_residuals(discs: &[Disc], sims: &[Sims], skip: &[usize]) -> Vec<Residual> {
    let vars = seed_variances(discs, sims, |s| s.displacement.clone());
    let df = seed_df(sims);
    discs
        .iter()
        .zip(sims)
        .zip(vars)
        .enumerate()
        .filter(|(i, _)| !skip.contains(i))
        .filter_map(|(_, ((disc, s), var))| {
            let lab = disc.lab?;
            let (u, st) = (lab.peak_displacement_mm?, lab.tensile_strength_mpa?);
            let k = s.displacement.len() as f64;
            let model = from_zero(disc, s);
            Some(Residual {
                x: st * PI * disc.d * disc.t / 2.0 / 1e3,
                r: u - mean_sd(&model).0,
                var: var * (1.0 + 1.0 / k) + DISPLACEMENT_FLOOR_MM.powi(2),
                df,
            })
        })
        .collect()
}

/// Strength log-residuals ln(lab / model) with a covariate, and the seed variance by size.
pub(crate) fn strength_residuals(
    discs: &[Disc],
    sims: &[Sims],
    covariate: impl Fn(&Disc) -> Option<f64>,
) -> Vec<Residual> {
    let logs = |s: &Sims| s.strength.iter().map(|y| y.ln()).collect::<Vec<_>>();
    let vars = seed_variances(discs, sims, logs);
    let df = seed_df(sims);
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
                df,
            })
        })
        .collect()
}

/// Geometric mean of positive values.
fn geomean(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x.ln(), n + 1));
    (s / n.max(1) as f64).exp()
}

/// At least 3 values, the largest `ratio` times the smallest or more.
pub(crate) fn distinct(v: &[f64], ratio: f64) -> bool {
    let (lo, hi) = v
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &x| (a.min(x), b.max(x)));
    v.len() >= 3 && hi >= ratio * lo
}

/// References of the size and rate covariates: geometric means over the specimens.
pub(crate) struct Covariates {
    /// Reference diameter [mm].
    pub d_ref: f64,
    /// Reference loading rate [kN/s].
    pub rate_ref: Option<f64>,
}

impl Covariates {
    /// The references of `discs`.
    pub fn of(discs: &[Disc]) -> Covariates {
        let rates: Vec<f64> = discs.iter().filter_map(|d| d.rate).collect();
        Covariates {
            d_ref: geomean(discs.iter().map(|d| d.d)),
            rate_ref: (!rates.is_empty()).then(|| geomean(rates.iter().copied())),
        }
    }
}

/// What every cause is read from: the dataset, its discs and the model's runs of them.
#[derive(Clone, Copy)]
pub(crate) struct Context<'a> {
    /// The dataset.
    pub ds: &'a Dataset,
    /// Its discs.
    pub discs: &'a [Disc<'a>],
    /// Step 1, when the dataset gives E.
    pub modulus: Option<&'a Modulus>,
    /// The compression test of the calibrated set.
    pub compression: Option<&'a Compression>,
    /// Variance of ln UCS over the compression seeds (with that of their mean).
    pub ucs_spread: f64,
    /// What runs the probes of a cause's extension.
    pub sim: &'a Simulator,
}

/// The residuals of one set of runs, `sims`, of the model at platen coupling `sfp`.
pub(crate) struct Evidence<'a> {
    /// The dataset and its discs.
    pub ctx: Context<'a>,
    /// The runs, disc by disc.
    pub sims: &'a [Sims],
    /// The model's SFP.
    pub sfp: f64,
    /// The curves' residuals.
    pub curves: CurveFeatures,
    /// Displacement residuals at the peaks.
    pub peaks: Vec<Residual>,
    /// Size and rate references.
    pub cov: Covariates,
}

impl<'a> Evidence<'a> {
    /// The residuals of `sims` in `ctx`.
    pub fn new(ctx: Context<'a>, sims: &'a [Sims], sfp: f64) -> Evidence<'a> {
        let curves = curve_features(ctx.discs, sims);
        let late: Vec<usize> = curves
            .readings
            .iter()
            .enumerate()
            .filter(|(_, r)| r.as_ref().is_some_and(|r| r.lab.zero_note.is_some()))
            .map(|(i, _)| i)
            .collect();
        Evidence {
            peaks: peak_residuals(ctx.discs, sims, &late),
            curves,
            cov: Covariates::of(ctx.discs),
            ctx,
            sims,
            sfp,
        }
    }
}
