//! The numerical check (`bpmcal check`): is the answer independent of the loading speed and
//! the time step?
//!
//! The config's test (the Brazilian disc, or the compression cylinder) is rerun at half the
//! platen speed and at half the time step on the same seeds, and with each numerical device
//! it uses turned off (the fast elastic branch, rotational inertia scaling, both platens
//! moving). One brittle run is chaotic (the last bit of one force moves its peak by
//! percents), so each change is measured *paired*: per seed, the relative change of each
//! quantity the test gives ([`quantities`]) against the base case on that seed, then its
//! mean and standard error over the seeds. A change is bounded by |mean| + 2 SE either way,
//! and judged against the tolerance a numerical shortcut must meet ([`Verdict`]).

use crate::error::{Error, Result};
use crate::io::config::{Config, Moving};
use crate::math::{mean_sd, mean_se, KN};
use crate::measure::Test;
use crate::model::Model;
use crate::protocols::{brazil, ucs};
use std::fmt::Write;

/// One case of the check: a name and its config (before seeding).
#[derive(Clone, Debug)]
pub struct Case {
    /// What was changed.
    pub name: &'static str,
    /// The config.
    pub config: Config,
}

/// The base config, the two halvings, and each numerical device the config uses turned off:
/// the fast elastic branch (one platen speed), rotational inertia scaling, and both platens
/// moving (the top one only).
pub fn cases(base: &Config) -> Vec<Case> {
    let case = |name, change: &dyn Fn(&mut Config)| {
        let mut config = base.clone();
        change(&mut config);
        Case { name, config }
    };
    let l = &base.loading;
    let mut out = vec![
        case("as configured", &|_| {}),
        case("half platen speed", &|c| {
            c.loading.velocity_m_s *= 0.5;
            c.loading.elastic_velocity_m_s = c.loading.elastic_velocity_m_s.map(|v| 0.5 * v);
        }),
        case("half time step", &|c| c.numerics.dt_safety *= 0.5),
    ];
    if l.elastic_velocity_m_s.is_some_and(|v| v > l.velocity_m_s) {
        out.push(case("one platen speed", &|c| {
            c.loading.elastic_velocity_m_s = None
        }));
    }
    if base.numerics.inertia_scale != 1.0 {
        out.push(case("no inertia scaling", &|c| {
            c.numerics.inertia_scale = 1.0
        }));
    }
    if l.moving == Moving::Both {
        out.push(case("top platen only", &|c| c.loading.moving = Moving::Top));
    }
    out
}

/// Every (case, seed) job, case-major.
pub fn jobs(cases: &[Case], seeds: &[u64]) -> Vec<(usize, Config)> {
    let mut out = Vec::new();
    for (k, c) in cases.iter().enumerate() {
        for &s in seeds {
            let mut cfg = c.config.clone();
            cfg.seed = s;
            out.push((k, cfg));
        }
    }
    out
}

/// A quantity of a test that `check` reads, and the tolerance of a numerical shortcut on it.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct Quantity {
    /// Name, with its unit.
    pub name: &'static str,
    /// Largest paired change a numerical shortcut may make to its mean [%]; `None`: shown,
    /// not judged.
    pub tolerance_pct: Option<f64>,
}

/// What `check` reads of each test: its strength (1 %), the deformation at its peak (2 %:
/// the Brazilian displacement at peak; the cylinder's E and ν from its gauges) and, on the
/// disc, the load at its first drop (shown only).
pub fn quantities(test: Test) -> &'static [Quantity] {
    match test {
        Test::Brazil => &BRAZIL,
        Test::Ucs => &COMPRESSION,
    }
}

const fn quantity(name: &'static str, tolerance_pct: Option<f64>) -> Quantity {
    Quantity {
        name,
        tolerance_pct,
    }
}

const BRAZIL: [Quantity; 3] = [
    quantity("peak force (kN)", Some(1.0)),
    quantity("displacement at peak (mm)", Some(2.0)),
    quantity("first drop (kN)", None),
];

const COMPRESSION: [Quantity; 4] = [
    quantity("UCS (MPa)", Some(1.0)),
    quantity("E (GPa)", Some(2.0)),
    quantity("ν", Some(2.0)),
    quantity("displacement at peak (mm)", None),
];

/// What `check` reads of one run: the values of [`quantities`] and how the run went.
#[derive(Clone, Debug)]
pub struct Reading {
    /// The values, in the order of [`quantities`].
    pub values: Vec<f64>,
    /// Time step [s].
    pub dt: f64,
    /// Steps taken.
    pub steps: f64,
    /// Top/bottom platen force imbalance at the peak.
    pub imbalance: f64,
    /// Kinetic over strain energy at the peak.
    pub kinetic_ratio: f64,
    /// The Brazilian disc's failure mode.
    pub mode: Option<&'static str>,
}

/// Runs `test` of `config` and reads it ([`given`]).
pub fn read(test: Test, config: &Config) -> Result<Reading> {
    given(test, run(test, config)?, config.seed)
}

/// `r`, if it gives every quantity of `test`; a quantity the run on `seed` did not give (zero
/// or not finite: say, too few samples for E) is an error, as it has no relative change.
fn given(test: Test, r: Reading, seed: u64) -> Result<Reading> {
    match quantities(test)
        .iter()
        .zip(&r.values)
        .find(|(_, v)| !(v.is_finite() && **v != 0.0))
    {
        Some((q, v)) => Err(Error::invalid(
            q.name,
            format!("the run on seed {seed} gave {v}"),
        )),
        None => Ok(r),
    }
}

fn run(test: Test, config: &Config) -> Result<Reading> {
    let m = Model::from_config(config)?;
    Ok(match test {
        Test::Brazil => {
            let (r, _) = brazil::run(&m, |_| {})?;
            Reading {
                values: vec![
                    r.peak_force_kn(),
                    r.peak_displacement_mm(),
                    r.first_drop.map_or(r.peak_force, |d| d.0) / KN,
                ],
                dt: r.run.dt,
                steps: r.run.steps as f64,
                imbalance: r.force_imbalance_at_peak,
                kinetic_ratio: r.kinetic_ratio_at_peak,
                mode: Some(r.failure.mode.label()),
            }
        }
        Test::Ucs => {
            let (r, _) = ucs::run(&m, |_| {})?;
            Reading {
                values: vec![
                    r.ucs_mpa(),
                    r.youngs_modulus_gpa(),
                    r.poisson_ratio,
                    r.peak_displacement_mm(),
                ],
                dt: r.run.dt,
                steps: r.run.steps as f64,
                imbalance: r.force_imbalance_at_peak,
                kinetic_ratio: r.kinetic_ratio_at_peak,
                mode: None,
            }
        }
    })
}

/// What a paired change (mean, standard error) [%] says against a tolerance [%], at two
/// standard errors.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Verdict {
    /// |mean| + 2 SE ≤ tolerance: the change is shown to be inside it.
    Within,
    /// |mean| − 2 SE > tolerance: the change is shown to be beyond it.
    Beyond,
    /// Neither: more seeds are needed to tell.
    Unresolved,
}

impl Verdict {
    /// The verdict on `(mean, se)` against `tolerance`.
    pub fn of((mean, se): (f64, f64), tolerance: f64) -> Verdict {
        if mean.abs() + 2.0 * se <= tolerance {
            Verdict::Within
        } else if mean.abs() - 2.0 * se > tolerance {
            Verdict::Beyond
        } else {
            Verdict::Unresolved
        }
    }

    fn label(self) -> &'static str {
        match self {
            Verdict::Within => "within",
            Verdict::Beyond => "beyond",
            Verdict::Unresolved => "unresolved",
        }
    }
}

/// One quantity of one case over the seeds.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Change {
    /// The quantity.
    #[serde(flatten)]
    pub quantity: Quantity,
    /// Mean and sd over the seeds.
    pub value: (f64, f64),
    /// Per seed, in the order of the seeds.
    pub per_seed: Vec<f64>,
    /// Paired relative change against the base case, mean and standard error [%].
    pub change_pct: (f64, f64),
    /// The change against the quantity's tolerance (`None` for the base case, or unjudged).
    pub verdict: Option<Verdict>,
}

/// What one case gave over the seeds, and its paired changes against the base case.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Row {
    /// Case name.
    pub name: String,
    /// Platen speed [m/s].
    pub velocity_m_s: f64,
    /// Time step [s].
    pub dt_s: f64,
    /// Each quantity of the test.
    pub quantities: Vec<Change>,
    /// Top/bottom platen force imbalance at the peak, mean over seeds [%].
    pub imbalance_mean_pct: f64,
    /// Largest top/bottom platen force imbalance at the peak over seeds [%].
    pub imbalance_max_pct: f64,
    /// Mean kinetic / strain energy at the peak.
    pub kinetic_ratio: f64,
    /// Steps, mean over seeds.
    pub steps: f64,
    /// Failure modes of the seeds (Brazilian disc).
    pub modes: Vec<String>,
}

/// Tabulates `results` (in the order of [`jobs`]) of `test` for `cases` with `n` seeds each.
pub fn rows(test: Test, cases: &[Case], n: usize, results: &[Result<Reading>]) -> Result<Vec<Row>> {
    let mut per: Vec<Vec<&Reading>> = Vec::new();
    for (k, c) in cases.iter().enumerate() {
        let mut mine = Vec::new();
        for r in &results[k * n..(k + 1) * n] {
            mine.push(
                r.as_ref()
                    .map_err(|e| Error::invalid(c.name, e.to_string()))?,
            );
        }
        per.push(mine);
    }
    let stat = |rs: &[&Reading], f: &dyn Fn(&Reading) -> f64| {
        mean_sd(&rs.iter().map(|m| f(m)).collect::<Vec<_>>())
    };
    let paired = |rs: &[&Reading], q: usize| {
        let d: Vec<f64> = rs
            .iter()
            .zip(&per[0])
            .map(|(a, b)| 100.0 * (a.values[q] / b.values[q] - 1.0))
            .collect();
        mean_se(&d)
    };
    Ok(cases
        .iter()
        .zip(&per)
        .enumerate()
        .map(|(k, (c, rs))| Row {
            name: c.name.to_string(),
            velocity_m_s: c.config.loading.velocity_m_s,
            dt_s: rs[0].dt,
            quantities: quantities(test)
                .iter()
                .enumerate()
                .map(|(q, &quantity)| {
                    let change_pct = paired(rs, q);
                    Change {
                        quantity,
                        value: stat(rs, &|m| m.values[q]),
                        per_seed: rs.iter().map(|m| m.values[q]).collect(),
                        change_pct,
                        verdict: quantity
                            .tolerance_pct
                            .filter(|_| k > 0)
                            .map(|t| Verdict::of(change_pct, t)),
                    }
                })
                .collect(),
            imbalance_mean_pct: stat(rs, &|m| 100.0 * m.imbalance).0,
            imbalance_max_pct: rs.iter().map(|m| 100.0 * m.imbalance).fold(0.0, f64::max),
            kinetic_ratio: stat(rs, &|m| m.kinetic_ratio).0,
            steps: stat(rs, &|m| m.steps).0,
            modes: rs.iter().filter_map(|m| m.mode).map(String::from).collect(),
        })
        .collect())
}

/// The rows of `test` as a markdown table, then each change's verdict.
pub fn table(test: Test, rows: &[Row], seeds: &[u64]) -> String {
    let named = match seeds {
        [a, .., b] if seeds.windows(2).all(|w| w[1] == w[0] + 1) => format!("seeds {a}-{b}"),
        _ => format!("seeds {seeds:?}"),
    };
    let mut s = format!(
        "{} seeds per case ({named}); values mean ± sd over seeds; changes paired per seed \
         against the first case, mean ± standard error.\n\n",
        seeds.len()
    );
    let qs = quantities(test);
    let names: Vec<String> = qs.iter().map(|q| format!("{} | change", q.name)).collect();
    // Only the disc has a failure mode.
    let with_modes = test == Test::Brazil;
    let _ = writeln!(
        s,
        "| case | speed (m/s) | dt (s) | steps | {} | imbalance at peak, mean (max) | KE/strain at peak |{}",
        names.join(" | "),
        if with_modes { " modes |" } else { "" }
    );
    s.push_str(&"|---".repeat(6 + 2 * qs.len() + usize::from(with_modes)));
    s.push_str("|\n");
    for (k, r) in rows.iter().enumerate() {
        let values: Vec<String> = r
            .quantities
            .iter()
            .map(|c| match k {
                0 => format!("{:.4} ± {:.4} | –", c.value.0, c.value.1),
                _ => format!(
                    "{:.4} ± {:.4} | {:+.2} ± {:.2} %",
                    c.value.0, c.value.1, c.change_pct.0, c.change_pct.1
                ),
            })
            .collect();
        let _ = write!(
            s,
            "| {} | {} | {:.3e} | {:.0} | {} | {:.2} % ({:.2} %) | {:.2e} |",
            r.name,
            r.velocity_m_s,
            r.dt_s,
            r.steps,
            values.join(" | "),
            r.imbalance_mean_pct,
            r.imbalance_max_pct,
            r.kinetic_ratio,
        );
        if with_modes {
            let mut modes: Vec<(&str, usize)> = Vec::new();
            for m in &r.modes {
                match modes.iter_mut().find(|(k, _)| k == m) {
                    Some(e) => e.1 += 1,
                    None => modes.push((m, 1)),
                }
            }
            let modes: Vec<String> = modes.iter().map(|(k, n)| format!("{n} {k}")).collect();
            let _ = write!(s, " {} |", modes.join(", "));
        }
        s.push('\n');
    }
    let bounds: Vec<String> = qs
        .iter()
        .filter_map(|q| q.tolerance_pct.map(|t| format!("< {t} % ({})", q.name)))
        .collect();
    let _ = writeln!(
        s,
        "\nAgainst |change| {}, at two standard errors (within: |mean| + 2 SE inside; \
         beyond: |mean| - 2 SE outside; else unresolved):",
        bounds.join(", ")
    );
    for r in rows.iter().skip(1) {
        let said: Vec<String> = r
            .quantities
            .iter()
            .filter_map(|c| {
                c.verdict
                    .map(|v| format!("{} {}", c.quantity.name, v.label()))
            })
            .collect();
        let _ = writeln!(s, "- {}: {}", r.name, said.join(", "));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_verdict_reads_the_change_at_two_standard_errors() {
        // |0.16| + 2 x 0.43 = 1.02 > 1: not shown inside 1 %, nor outside.
        assert_eq!(Verdict::of((-0.16, 0.43), 1.0), Verdict::Unresolved);
        assert_eq!(Verdict::of((-0.16, 0.43), 2.0), Verdict::Within);
        assert_eq!(Verdict::of((0.4, 0.3), 1.0), Verdict::Within);
        // 3.5 - 2 x 1.0 = 1.5 > 1.
        assert_eq!(Verdict::of((3.5, 1.0), 1.0), Verdict::Beyond);
        assert_eq!(Verdict::of((-3.5, 1.0), 1.0), Verdict::Beyond);
        assert_eq!(Verdict::of((2.5, 1.0), 1.0), Verdict::Unresolved);
    }

    #[test]
    fn a_run_without_e_is_an_error_naming_e_not_a_nan_change() {
        let reading = |values: Vec<f64>| Reading {
            values,
            dt: 1e-7,
            steps: 1.0,
            imbalance: 0.0,
            kinetic_ratio: 0.0,
            mode: None,
        };
        assert!(given(Test::Ucs, reading(vec![70.0, 20.0, 0.18, 1.1]), 7).is_ok());
        let e = given(Test::Ucs, reading(vec![70.0, 0.0, 0.18, 1.1]), 7)
            .unwrap_err()
            .to_string();
        assert!(e.contains("E (GPa)") && e.contains("seed 7"), "{e}");
        let e = given(Test::Brazil, reading(vec![f64::NAN, 1.0, 1.0]), 3)
            .unwrap_err()
            .to_string();
        assert!(e.contains("peak force (kN)"), "{e}");
    }

    #[test]
    fn the_standard_error_is_the_sd_over_root_n() {
        let (m, se) = mean_se(&[1.0, 2.0, 3.0, 4.0]);
        assert_eq!(m, 2.5);
        // sd = sqrt(5/3), n = 4.
        assert!((se - (5.0f64 / 3.0).sqrt() / 2.0).abs() < 1e-12);
    }
}
