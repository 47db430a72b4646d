//! Synthetic lab datasets built by the simulator itself, with one hidden effect and
//! measurement noise: the ground truth `diagnose` is tested against.
//!
//! Specimens span ±30 % in diameter (thickness D/2) and loading rates of 0.002-0.2 kN/s,
//! arranged so that diameter and rate are uncorrelated. Each is one packing seed of the base
//! config, changed by the effect; its curve, strength and displacement at peak get Gaussian
//! noise (force 0.5 %, strength 1 %, displacement 2 µm). `[material]` carries the gauge E,
//! ν and UCS of the base config's compression test (the UCS scaled by the `ucs_bts_ratio`
//! effect).

use super::Cause;
use crate::error::{Error, Result};
use crate::io::config::Config;
use crate::io::files::write_atomic;
use crate::io::lab::Dataset;
use crate::math::{GPA, MM, MPA};
use crate::model::Model;
use crate::protocols::{brazil, ucs};
use crate::rng::Rng;
use std::fmt::Write as _;
use std::path::Path;

/// A hidden effect and its magnitude.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Effect {
    /// Nothing hidden.
    None,
    /// A toe: closure [mm] over a force [kN].
    Seating(f64, f64),
    /// A series spring [mm/kN].
    Compliance(f64),
    /// The lab's platen coupling stiffer than the model's: the dataset is made at this
    /// factor times the base config's SFP.
    Coupling(f64),
    /// Specimen-to-specimen strength scatter (CoV of a per-specimen factor on the bond strengths).
    Heterogeneity(f64),
    /// Bond strengths scale as (D_ref / D)^n.
    Size(f64),
    /// Bond strengths scale as 1 + C ln(rate / 0.02 kN/s).
    Rate(f64),
    /// The lab UCS is this factor times the model's.
    UcsBts(f64),
}

impl Effect {
    /// The cause `diagnose` should name (`None` for none).
    pub fn cause(self) -> Option<Cause> {
        match self {
            Effect::None => None,
            Effect::Seating(..) => Some(Cause::Seating),
            Effect::Compliance(_) => Some(Cause::Compliance),
            Effect::Coupling(_) => Some(Cause::Coupling),
            Effect::Heterogeneity(_) => Some(Cause::Heterogeneity),
            Effect::Size(_) => Some(Cause::Size),
            Effect::Rate(_) => Some(Cause::Rate),
            Effect::UcsBts(_) => Some(Cause::UcsBtsRatio),
        }
    }

    /// The effect of `cause` (`None`: nothing hidden) at strength `u` in [0, 1], for discs of
    /// about `peak_kn` peak force and `peak_mm` displacement at peak. The ranges start near the
    /// detection limit of 6 specimens of the test disc (about 3 noise standard errors: seed sd
    /// 0.03 mm of a curve's intercept, 0.015 mm/kN of its slope, 7 % of the strength) and end
    /// well above.
    pub fn at(cause: Option<Cause>, u: f64, peak_kn: f64, peak_mm: f64) -> Effect {
        let lerp = |a: f64, b: f64| a + u * (b - a);
        match cause {
            None => Effect::None,
            Some(Cause::Seating) => Effect::Seating(lerp(0.1, 0.4) * peak_mm, 0.15 * peak_kn),
            Some(Cause::Compliance) => Effect::Compliance(lerp(0.15, 0.6) * peak_mm / peak_kn),
            Some(Cause::Coupling) => Effect::Coupling(lerp(2.0, 5.0)),
            Some(Cause::Heterogeneity) => Effect::Heterogeneity(lerp(0.18, 0.4)),
            Some(Cause::Size) => Effect::Size(lerp(0.8, 1.6)),
            Some(Cause::Rate) => Effect::Rate(lerp(0.06, 0.15)),
            Some(Cause::UcsBtsRatio) => Effect::UcsBts(lerp(1.4, 2.5)),
        }
    }
}

/// What a synthetic dataset can hide: `none`, then every cause `diagnose` tests.
pub fn hidden() -> impl Iterator<Item = Option<Cause>> {
    std::iter::once(None).chain(Cause::ALL.map(Some))
}

/// Parses what to hide: `none` or a cause's name.
pub fn parse_hidden(name: &str) -> Option<Option<Cause>> {
    hidden().find(|c| c.map_or("none", Cause::name) == name)
}

/// How the lab's machine records a curve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Machine {
    /// The record starts at this fraction of the peak force (a pre-load), its displacement
    /// zeroed there; 0: from the first contact. A record with a plateau starts at its held
    /// pre-load instead.
    pub preload: f64,
    /// Points per curve, drawn uniformly in this range and placed at random displacements
    /// of the stroke (the peak kept); `None`: every sample, thinned to about 60.
    pub points: Option<(usize, usize)>,
    /// Force noise sd as a fraction of the peak force, beside the 0.5 % of each reading.
    pub noise: f64,
    /// Small drops before the peak: this many dips of 2-5 % of the force, each on one or two
    /// points between 75 % and 98 % of the peak.
    pub drops: usize,
}

impl Machine {
    /// A clean record: from first contact, evenly sampled, 0.5 % force noise.
    pub const CLEAN: Machine = Machine {
        preload: 0.0,
        points: None,
        noise: 0.0,
        drops: 0,
    };
    /// A record like a load-stroke machine's: a pre-load of 15 % of the peak, 80-250 points
    /// at irregular displacements, force noise of 0.5 % of the peak (±0.2 kN at two sd on a
    /// 20 kN peak), and two small drops before the peak.
    pub const REAL_LIKE: Machine = Machine {
        preload: 0.15,
        points: Some((80, 250)),
        noise: 0.005,
        drops: 2,
    };
}

/// A plateau's held pre-load, as a fraction of the record's peak, and its travel [mm]: each
/// record that carries one draws both uniformly in these ranges.
pub const PLATEAU_PRELOAD: [f64; 2] = [0.10, 0.25];
/// The plateau's travel range [mm].
pub const PLATEAU_MM: [f64; 2] = [0.3, 1.2];

/// What a machine record hides besides the dataset's effect: per specimen (0-based), a
/// plateau, and a zero set late.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Records {
    /// The specimens whose records travel at a held pre-load before their ramp (a seating).
    pub plateaus: Vec<usize>,
    /// The specimen whose record is zeroed so late that its displacement at peak reads
    /// 0.02-0.05 mm.
    pub late_zero: Option<usize>,
    /// Stroke only, as a lab without gauges gives it: no `[material]` (no E, ν or UCS), one
    /// diameter and one loading rate.
    pub stroke_only: bool,
}

/// The record a machine makes of a model curve `curve` (displacement mm, force kN, to a
/// little past its peak at `peak`), with a plateau of `plateau` (travel mm, held force kN) in
/// front of its ramp and its zero set late where `late`.
pub fn record(
    curve: &[(f64, f64)],
    peak: usize,
    mc: &Machine,
    plateau: Option<(f64, f64)>,
    late: bool,
    rng: &mut Rng,
) -> Vec<(f64, f64)> {
    let peak_kn = curve[peak].1;
    let f0 = plateau.map_or(mc.preload * peak_kn, |p| p.1);
    // The record starts at its pre-load: its first sample at or above it, zeroed there, with
    // the plateau's travel at the held force before the ramp.
    let first = curve[..=peak].iter().position(|s| s.1 >= f0).unwrap_or(0);
    let zero = if f0 > 0.0 { curve[first].0 } else { 0.0 };
    let held = plateau.map_or(0.0, |p| p.0);
    let stroke: Vec<(f64, f64)> = plateau
        .map(|_| (0.0, f0))
        .into_iter()
        .chain(curve[first..].iter().map(|&(u, f)| (u - zero + held, f)))
        .collect();
    let top = stroke[peak - first + usize::from(plateau.is_some())];
    let at = |u: f64| -> f64 {
        let k = stroke
            .partition_point(|p| p.0 <= u)
            .clamp(1, stroke.len() - 1);
        let ((ua, fa), (ub, fb)) = (stroke[k - 1], stroke[k]);
        if ub > ua {
            fa + (u - ua) / (ub - ua) * (fb - fa)
        } else {
            fb
        }
    };
    let end = stroke[stroke.len() - 1].0;
    let mut pts: Vec<(f64, f64)> = match mc.points {
        None => {
            let step = (stroke.len() / 60).max(1);
            stroke.iter().copied().step_by(step).chain([top]).collect()
        }
        Some((lo, hi)) => {
            let k = lo + (rng.next_u64() % (hi - lo + 1) as u64) as usize;
            (0..k)
                .map(|_| rng.uniform() * end)
                .map(|u| (u, at(u)))
                .chain([stroke[0], top])
                .collect()
        }
    };
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    pts.dedup_by(|a, b| a.0 == b.0);
    let mut out: Vec<(f64, f64)> = pts
        .into_iter()
        .map(|(u, f)| {
            let mut f = f * (1.0 + 0.005 * rng.normal());
            // Drawn only when asked for, so a clean record keeps its noise stream.
            if mc.noise > 0.0 {
                f += mc.noise * peak_kn * rng.normal();
            }
            (u + 0.002 * rng.normal(), f)
        })
        .collect();
    let before: Vec<usize> = (0..out.len())
        .filter(|&k| out[k].0 < top.0 && (0.75..0.98).contains(&(out[k].1 / peak_kn)))
        .collect();
    for _ in 0..mc.drops.min(before.len()) {
        let k = before[(rng.next_u64() % before.len() as u64) as usize];
        let dip = 1.0 - (0.02 + 0.03 * rng.uniform());
        let wide = 1 + (rng.next_u64() % 2) as usize;
        for p in out.iter_mut().skip(k).take(wide) {
            p.1 *= dip;
        }
    }
    if late {
        let u_peak = out
            .iter()
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .map_or(0.0, |p| p.0);
        let shift = u_peak - (0.02 + 0.03 * rng.uniform());
        for p in &mut out {
            p.0 -= shift;
        }
    }
    out
}

/// How to build a dataset.
#[derive(Clone, Debug)]
pub struct Plan {
    /// The true model.
    pub base: Config,
    /// The hidden effect.
    pub effect: Effect,
    /// Number of specimens (at least 3).
    pub specimens: usize,
    /// Seed of the packings and the noise.
    pub seed: u64,
    /// How the curves are recorded.
    pub machine: Machine,
    /// The specimens (0-based) the effect is hidden in; `None`: every one.
    pub carriers: Option<Vec<usize>>,
    /// What the records hide besides.
    pub records: Records,
}

const RATES: [f64; 3] = [0.002, 0.02, 0.2];
/// Rate index of each specimen (cycled), uncorrelated with its diameter rank.
const RATE_ORDER: [usize; 6] = [1, 2, 0, 0, 2, 1];

/// A plan that names only its own specimens, at least 3.
fn check(plan: &Plan) -> Result<()> {
    if plan.specimens < 3 {
        return Err(Error::invalid(
            "specimens",
            "a synthetic dataset needs at least 3",
        ));
    }
    if let Some(&k) = plan
        .carriers
        .iter()
        .flatten()
        .chain(&plan.records.plateaus)
        .chain(&plan.records.late_zero)
        .find(|&&k| k >= plan.specimens)
    {
        return Err(Error::invalid(
            "carriers",
            format!(
                "specimen {} is past the {} specimens",
                k + 1,
                plan.specimens
            ),
        ));
    }
    Ok(())
}

/// Specimen `i`'s config: its size and rate (one of each for stroke-only records), its seed,
/// and the hidden effect where it carries it.
fn specimen(plan: &Plan, i: usize, rng: &mut Rng) -> Config {
    let n = plan.specimens;
    let d0 = plan.base.specimen.diameter_mm;
    let mut c = plan.base.clone();
    let one = plan.records.stroke_only;
    let d = if one {
        d0
    } else {
        d0 * (0.7 + 0.6 * i as f64 / (n - 1) as f64)
    };
    c.specimen.diameter_mm = d;
    c.specimen.thickness_mm = 0.5 * d;
    c.loading.lab_rate_kn_s = Some(RATES[if one { 1 } else { RATE_ORDER[i % 6] }]);
    c.seed = 1000 + 100 * plan.seed + i as u64;
    let effect = match &plan.carriers {
        Some(k) if !k.contains(&i) => Effect::None,
        _ => plan.effect,
    };
    match effect {
        Effect::Seating(mm, kn) => {
            c.test_system.closure_mm = mm;
            c.test_system.closure_kn = kn;
        }
        Effect::Compliance(k) => c.test_system.compliance_mm_per_kn = k,
        Effect::Coupling(k) => c.platen.sfp *= k,
        Effect::Heterogeneity(cov) => {
            let f = (1.0 + cov * rng.normal()).max(0.3);
            c.bond.pbn_s *= f;
            c.bond.pbs_s *= f;
        }
        Effect::Size(e) => {
            c.bond.size_exponent = e;
            c.bond.size_reference_mm = d0;
        }
        Effect::Rate(k) => {
            c.bond.rate_coefficient = k;
            c.bond.rate_reference_kn_s = RATES[1];
        }
        Effect::None | Effect::UcsBts(_) => {}
    }
    c
}

/// Writes the dataset of `plan` into `dir` (dataset.toml, specimens.csv, curves/) and loads it.
pub fn write(plan: &Plan, dir: &Path) -> Result<Dataset> {
    check(plan)?;
    let mut rng = Rng::new(plan.seed ^ 0x5eed_da7a);
    let n = plan.specimens;
    let configs: Vec<Config> = (0..n).map(|i| specimen(plan, i, &mut rng)).collect();
    let refs: Vec<&Config> = configs.iter().collect();
    let runs = brazil::run_configs(&refs, &|| {});
    let mut cylinder = plan.base.clone();
    cylinder.seed = 500 + plan.seed;
    // A stroke-only lab gives no compression values: no cylinder to run.
    let compression = if plan.records.stroke_only {
        None
    } else {
        Some(ucs::run(&Model::from_config(&cylinder)?, |_| {})?.0)
    };
    let ucs_factor = match plan.effect {
        Effect::UcsBts(f) => f,
        _ => 1.0,
    };
    std::fs::create_dir_all(dir.join("curves")).map_err(|e| Error::io(dir, e))?;
    let mut rows = String::from(
        "id,diameter_mm,thickness_mm,curve,loading_rate_kn_s,tensile_strength_mpa,peak_displacement_mm,failure_mode\n",
    );
    // The plateaus' draws, a stream of their own: the records without them stay as they were.
    let mut draws = Rng::new(plan.seed ^ 0x91a7_ea05);
    let mut hidden = String::from("id,plateau_mm,plateau_kn,late_zero\n");
    for (i, (c, r)) in configs.iter().zip(runs).enumerate() {
        let m = r?;
        let stop = (m.peak_index + m.peak_index / 10 + 1).min(m.curve.len());
        let curve: Vec<(f64, f64)> = m.curve[..stop]
            .iter()
            .map(|s| (s.displacement / MM, s.force() / 1e3))
            .collect();
        let peak_kn = curve[m.peak_index].1;
        let plateau = plan.records.plateaus.contains(&i).then(|| {
            let lerp = |r: [f64; 2], u: f64| r[0] + u * (r[1] - r[0]);
            let travel = lerp(PLATEAU_MM, draws.uniform());
            (travel, lerp(PLATEAU_PRELOAD, draws.uniform()) * peak_kn)
        });
        let late = plan.records.late_zero == Some(i);
        let rec = record(&curve, m.peak_index, &plan.machine, plateau, late, &mut rng);
        let mut text = String::from("displacement_mm,force_kn\n");
        for (u, f) in &rec {
            let _ = writeln!(text, "{u:.6},{f:.6}");
        }
        let name = format!("curves/s{}.csv", i + 1);
        write_atomic(&dir.join(&name), text.as_bytes())?;
        let u_peak = rec
            .iter()
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .map_or(0.0, |p| p.0);
        let _ = writeln!(
            rows,
            "s{},{:.3},{:.3},{},{},{:.4},{:.4},{}",
            i + 1,
            c.specimen.diameter_mm,
            c.specimen.thickness_mm,
            name,
            c.loading.lab_rate_kn_s.unwrap_or(RATES[1]),
            m.tensile_strength_mpa() * (1.0 + 0.01 * rng.normal()),
            u_peak.max(1e-4),
            m.failure.mode.label()
        );
        let (pu, pf) = plateau.map_or((0.0, 0.0), |p| p);
        let _ = writeln!(hidden, "s{},{pu:.6},{pf:.6},{late}", i + 1);
    }
    write_atomic(&dir.join("hidden.csv"), hidden.as_bytes())?;
    write_atomic(&dir.join("specimens.csv"), rows.as_bytes())?;
    let carried = plan.carriers.as_ref().map_or(String::new(), |k| {
        let ids: Vec<String> = k.iter().map(|i| format!("s{}", i + 1)).collect();
        format!(" in {} only", ids.join(", "))
    });
    let material = match compression {
        None => String::new(),
        Some(u) => format!(
            "\n[material]\nyoungs_modulus_gpa = {:.4}\npoisson_ratio = {:.4}\nucs_mpa = {:.4}\n",
            u.youngs_modulus_tangent / GPA,
            u.poisson_ratio,
            u.ucs / MPA * ucs_factor
        ),
    };
    let toml = format!(
        "# Synthetic: {} specimens of the simulator, hidden effect {:?}{carried}, records {:?} (seed {}); hidden.csv has each record's plateau and late zero.\nversion = 1\nname = \"synthetic-{}\"\n{material}",
        n,
        plan.effect,
        plan.records,
        plan.seed,
        plan.effect.cause().map_or("none", Cause::name),
    );
    write_atomic(&dir.join("dataset.toml"), toml.as_bytes())?;
    Dataset::load(dir)
}
