//! The numerical check (`bpmcal check`): is the answer independent of the loading speed and
//! the time step?
//!
//! The config is rerun at half the platen speed and at half the time step on the same seeds,
//! and with each numerical device it uses turned off (the fast elastic branch, rotational
//! inertia scaling, both platens moving).
//! One brittle run is chaotic (the last bit of one force moves its peak by percents), so each
//! change is measured *paired*: per seed, the relative change of the peak force and of the
//! displacement at peak against the base case on that seed, then their mean and standard
//! error over the seeds. A change is shown when its mean is outside about two standard
//! errors; it is bounded by |mean| + 2 SE either way, and each is judged against the
//! tolerances a numerical shortcut must meet ([`TOLERANCE_PCT`], [`Verdict`]).

use crate::error::{Error, Result};
use crate::io::config::{Config, Moving};
use crate::math::{mean_sd, mean_se};
use crate::protocols::brazil::Measurements;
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

/// The tolerances a numerical shortcut must meet on a paired change: < 1 % for the mean peak
/// force, < 2 % for the mean displacement at peak.
pub const TOLERANCE_PCT: (f64, f64) = (1.0, 2.0);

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

/// What one case gave over the seeds, and its paired change against the base case.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Row {
    /// Case name.
    pub name: String,
    /// Platen speed [m/s].
    pub velocity_m_s: f64,
    /// Time step [s].
    pub dt_s: f64,
    /// Peak force, mean and sd over seeds [kN].
    pub peak_force_kn: (f64, f64),
    /// Displacement at peak, mean and sd [mm].
    pub peak_displacement_mm: (f64, f64),
    /// Paired relative change of the peak force, mean and standard error [%].
    pub force_change_pct: (f64, f64),
    /// Paired relative change of the displacement at peak, mean and standard error [%].
    pub displacement_change_pct: (f64, f64),
    /// Paired relative change of the load at the first drop of more than 5 % (the peak when
    /// there is none), mean and standard error [%].
    pub first_drop_change_pct: (f64, f64),
    /// The peak-force and displacement changes against [`TOLERANCE_PCT`] (`None` for the
    /// base case).
    pub verdicts: Option<(Verdict, Verdict)>,
    /// Top/bottom platen force imbalance at the peak, mean over seeds [%].
    pub imbalance_mean_pct: f64,
    /// Largest top/bottom platen force imbalance at the peak over seeds [%].
    pub imbalance_max_pct: f64,
    /// Mean kinetic / strain energy at the peak.
    pub kinetic_ratio: f64,
    /// Steps, mean over seeds.
    pub steps: f64,
    /// Failure modes of the seeds.
    pub modes: Vec<String>,
}

/// Tabulates `results` (in the order of [`jobs`]) for `cases` with `n` seeds each.
pub fn rows(cases: &[Case], n: usize, results: &[Result<Measurements>]) -> Result<Vec<Row>> {
    let mut per: Vec<Vec<&Measurements>> = Vec::new();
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
    let stat = |rs: &[&Measurements], f: &dyn Fn(&Measurements) -> f64| {
        mean_sd(&rs.iter().map(|m| f(m)).collect::<Vec<_>>())
    };
    let paired = |rs: &[&Measurements], f: &dyn Fn(&Measurements) -> f64| {
        let d: Vec<f64> = rs
            .iter()
            .zip(&per[0])
            .map(|(a, b)| 100.0 * (f(a) / f(b) - 1.0))
            .collect();
        mean_se(&d)
    };
    Ok(cases
        .iter()
        .zip(&per)
        .enumerate()
        .map(|(k, (c, rs))| {
            let force = paired(rs, &|m| m.peak_force_kn());
            let displacement = paired(rs, &|m| m.peak_displacement_mm());
            Row {
                name: c.name.to_string(),
                velocity_m_s: c.config.loading.velocity_m_s,
                dt_s: rs[0].run.dt,
                peak_force_kn: stat(rs, &|m| m.peak_force_kn()),
                peak_displacement_mm: stat(rs, &|m| m.peak_displacement_mm()),
                force_change_pct: force,
                displacement_change_pct: displacement,
                verdicts: (k > 0).then(|| {
                    (
                        Verdict::of(force, TOLERANCE_PCT.0),
                        Verdict::of(displacement, TOLERANCE_PCT.1),
                    )
                }),
                first_drop_change_pct: paired(rs, &|m| m.first_drop.map_or(m.peak_force, |d| d.0)),
                imbalance_mean_pct: stat(rs, &|m| 100.0 * m.force_imbalance_at_peak).0,
                imbalance_max_pct: rs
                    .iter()
                    .map(|m| 100.0 * m.force_imbalance_at_peak)
                    .fold(0.0, f64::max),
                kinetic_ratio: stat(rs, &|m| m.kinetic_ratio_at_peak).0,
                steps: stat(rs, &|m| m.run.steps as f64).0,
                modes: rs
                    .iter()
                    .map(|m| m.failure.mode.label().to_string())
                    .collect(),
            }
        })
        .collect())
}

/// The rows as a markdown table.
pub fn table(rows: &[Row], seeds: &[u64]) -> String {
    let named = match seeds {
        [a, .., b] if seeds.windows(2).all(|w| w[1] == w[0] + 1) => format!("seeds {a}-{b}"),
        _ => format!("seeds {seeds:?}"),
    };
    let mut s = format!(
        "{} seeds per case ({named}); values mean ± sd over seeds; changes paired per seed \
         against the first case, mean ± standard error.\n\n",
        seeds.len()
    );
    s.push_str("| case | speed (m/s) | dt (s) | steps | peak force (kN) | change | disp. at peak (mm) | change | first drop, change | imbalance at peak, mean (max) | KE/strain at peak | modes |\n");
    s.push_str("|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for r in rows {
        let mut modes: Vec<(String, usize)> = Vec::new();
        for m in &r.modes {
            match modes.iter_mut().find(|(k, _)| k == m) {
                Some(e) => e.1 += 1,
                None => modes.push((m.clone(), 1)),
            }
        }
        let modes: Vec<String> = modes.iter().map(|(k, n)| format!("{n} {k}")).collect();
        let _ = writeln!(
            s,
            "| {} | {} | {:.3e} | {:.0} | {:.3} ± {:.3} | {:+.2} ± {:.2} % | {:.3} ± {:.3} | {:+.2} ± {:.2} % | {:+.2} ± {:.2} % | {:.2} % ({:.2} %) | {:.2e} | {} |",
            r.name,
            r.velocity_m_s,
            r.dt_s,
            r.steps,
            r.peak_force_kn.0,
            r.peak_force_kn.1,
            r.force_change_pct.0,
            r.force_change_pct.1,
            r.peak_displacement_mm.0,
            r.peak_displacement_mm.1,
            r.displacement_change_pct.0,
            r.displacement_change_pct.1,
            r.first_drop_change_pct.0,
            r.first_drop_change_pct.1,
            r.imbalance_mean_pct,
            r.imbalance_max_pct,
            r.kinetic_ratio,
            modes.join(", ")
        );
    }
    let _ = writeln!(
        s,
        "\nAgainst |change| < {} % (peak force) and < {} % (displacement), at two standard \
         errors (within: |mean| + 2 SE inside; beyond: |mean| - 2 SE outside; else unresolved):",
        TOLERANCE_PCT.0, TOLERANCE_PCT.1
    );
    for r in rows {
        if let Some((f, d)) = r.verdicts {
            let _ = writeln!(
                s,
                "- {}: peak force {}, displacement at peak {}",
                r.name,
                f.label(),
                d.label()
            );
        }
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
    fn the_standard_error_is_the_sd_over_root_n() {
        let (m, se) = mean_se(&[1.0, 2.0, 3.0, 4.0]);
        assert_eq!(m, 2.5);
        // sd = sqrt(5/3), n = 4.
        assert!((se - (5.0f64 / 3.0).sqrt() / 2.0).abs() < 1e-12);
    }
}
