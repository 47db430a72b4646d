//! What a calibration can claim: the best set rerun on held-out seeds, and how strongly each
//! free parameter moves each targeted measure.

use super::free::FreeParam;
use super::met::Judged;
use super::objective::{judged, score, stats, Evaluation, Objective, Stats};
use super::simulator::RunSummary;
use crate::error::Result;
use crate::io::config::Config;
use crate::io::lab::Targets;
use crate::measure::Measure;
use serde::Serialize;
use std::collections::BTreeMap;

/// Held-out validation of a parameter set.
#[derive(Clone, Debug, Serialize)]
pub struct Validation {
    /// Seeds.
    pub seeds: Vec<u64>,
    /// Per-seed results.
    pub runs: Vec<RunSummary>,
    /// Mean and sd of each measure.
    pub stats: Stats,
    /// Every target met beyond spread on the held-out seeds.
    pub meets_targets: bool,
    /// Each target range judged on the held-out seeds, in the targets' order.
    pub judged: Vec<Judged>,
}

impl Validation {
    /// Mean and sd of `m` ((0, 0) when not measured).
    pub fn stat(&self, m: Measure) -> (f64, f64) {
        self.stats.get(&m).copied().unwrap_or((0.0, 0.0))
    }
}

/// Reruns `config` on the held-out `seeds`, and on the next of `more` while the verdict is
/// open (as for a candidate, [`Objective::decide`]).
pub fn validate(
    obj: &Objective,
    config: &Config,
    seeds: &[u64],
    more: &[u64],
) -> Result<Validation> {
    let runs = obj.runs(config, seeds, more)?;
    let (runs, added) = obj.decide(config, runs, more)?;
    let (_, _, meets) = score(&runs, &obj.targets, &obj.weights);
    Ok(Validation {
        seeds: [seeds, &added].concat(),
        stats: stats(&runs),
        judged: judged(&runs, &obj.targets),
        runs,
        meets_targets: meets,
    })
}

/// Local linear sensitivity of the targeted measures to one free parameter, fitted by least
/// squares on the candidates evaluated: change of each measure across the whole bound range.
#[derive(Clone, Debug, Serialize)]
pub struct Sensitivity {
    /// Parameter key.
    pub key: String,
    /// Change of each targeted measure over the parameter's range, in its unit.
    pub effects: BTreeMap<Measure, f64>,
    /// The targets cannot pin it down: every effect is below the seed spread.
    pub unidentified: bool,
}

/// Fits the sensitivities on `history` (needs more candidates than parameters + 1).
pub fn sensitivities(
    free: &[FreeParam],
    targets: &Targets,
    history: &[Evaluation],
) -> Option<Vec<Sensitivity>> {
    let pts: Vec<&Evaluation> = history
        .iter()
        .filter(|e| e.runs.iter().any(|r| r.error.is_none()))
        .collect();
    let n = free.len();
    if pts.len() < n + 2 {
        return None;
    }
    let a = nalgebra::DMatrix::from_fn(pts.len(), n + 1, |i, j| {
        if j == 0 {
            1.0
        } else {
            free[j - 1].coord(pts[i].params[j - 1])
        }
    });
    let svd = a.svd(true, true);
    // Per measure: its fitted slopes and its mean seed spread.
    let mut fits = Vec::new();
    for t in &targets.ranges {
        let y =
            nalgebra::DVector::from_iterator(pts.len(), pts.iter().map(|e| e.stat(t.measure).0));
        let b = svd.solve(&y, 1e-10).ok()?;
        let sd = pts.iter().map(|e| e.stat(t.measure).1).sum::<f64>() / pts.len() as f64;
        fits.push((t.measure, b, sd));
    }
    Some(
        free.iter()
            .enumerate()
            .map(|(k, f)| Sensitivity {
                key: f.key.name().to_string(),
                effects: fits.iter().map(|(m, b, _)| (*m, b[k + 1])).collect(),
                unidentified: fits.iter().all(|(_, b, sd)| b[k + 1].abs() < sd.max(1e-9)),
            })
            .collect(),
    )
}
