//! The objective: a candidate's seeds run in parallel (or replayed from the ledger), scored
//! against the dataset's named targets.
//!
//! Cost of a candidate (all terms finite; a failed run is a penalty with its reason kept):
//! for each target range with centre c and half-width h, weight times ((|x̄ - c| - h)⁺ / h)²
//! plus `centring` ((x̄ - c) / h)²; `failure_mode` weight times the fraction of seeds in
//! another mode; 10 times the fraction of failed seeds (unstable: no result) and 2 times the
//! fraction whose force never fell after the peak (their strength still counts, as a lower
//! bound); 10 d² for a step outside the bounds. A candidate meets the targets when every
//! range holds beyond the seed spread ([`Target::holds`]) and every seed passes its peak and
//! fails in the target mode.

use super::campaign::{FreeParam, Weights};
use super::ledger::{self, Ledger};
use super::simulator::{RunSummary, Simulator};
use crate::error::{Error, Result};
use crate::io::config::Config;
use crate::io::lab::{Target, Targets};
use crate::math::mean_sd;
use crate::protocols::failure::FailureMode;
use crate::protocols::measure::{Measure, Test};
use argmin::core::CostFunction;
use rayon::prelude::*;
use serde::Serialize;
use std::collections::{BTreeMap, HashSet};
use std::sync::{Arc, Mutex};

/// Mean and sd over the successful runs, of every measure they report.
pub type Stats = BTreeMap<Measure, (f64, f64)>;

/// [`Stats`] of `runs`.
pub fn stats(runs: &[RunSummary]) -> Stats {
    let ok: Vec<&RunSummary> = runs.iter().filter(|r| r.error.is_none()).collect();
    let mut out = Stats::new();
    for m in Measure::ALL {
        let v: Vec<f64> = ok.iter().filter_map(|r| r.get(m)).collect();
        if !v.is_empty() {
            out.insert(m, mean_sd(&v));
        }
    }
    out
}

/// One candidate parameter set and what its seeds gave.
#[derive(Clone, Debug, Serialize)]
pub struct Evaluation {
    /// Order of evaluation (0-based).
    pub index: usize,
    /// Physical values of the free parameters, in campaign order.
    pub params: Vec<f64>,
    /// Per-seed results.
    pub runs: Vec<RunSummary>,
    /// Mean and sd of each measure over the successful seeds.
    pub stats: Stats,
    /// Most frequent failure mode.
    pub mode: FailureMode,
    /// Cost.
    pub cost: f64,
    /// Noise of the cost: its spread over the seeds over sqrt(k).
    pub cost_noise: f64,
    /// Every target met beyond the seed spread.
    pub meets: bool,
}

impl Evaluation {
    /// Mean and sd of `m` ((0, 0) when not measured).
    pub fn stat(&self, m: Measure) -> (f64, f64) {
        self.stats.get(&m).copied().unwrap_or((0.0, 0.0))
    }

    /// Mean and sd of the tensile strength [MPa].
    pub fn strength(&self) -> (f64, f64) {
        self.stat(Measure::TensileStrength)
    }

    /// Mean and sd of the displacement at peak [mm].
    pub fn displacement(&self) -> (f64, f64) {
        self.stat(Measure::PeakDisplacement)
    }
}

/// The normalised miss of mean `x` from target `t`: outside the band, and from its centre.
fn miss(t: &Target, x: f64) -> (f64, f64) {
    // A range of zero width (one specimen) is scored on 1 % of its centre.
    let h = t.half().max(0.01 * t.centre().abs()).max(f64::MIN_POSITIVE);
    let d = x - t.centre();
    ((d.abs() - t.half()).max(0.0) / h, d / h)
}

/// Scores per-seed results against the targets: (cost, its seed noise, targets met).
pub fn score(runs: &[RunSummary], targets: &Targets, w: &Weights) -> (f64, f64, bool) {
    let ok: Vec<&RunSummary> = runs.iter().filter(|r| r.error.is_none()).collect();
    let failed = (runs.len() - ok.len()) as f64 / runs.len() as f64;
    if ok.is_empty() {
        return (100.0, 0.0, false);
    }
    let values = |s: &[&RunSummary], m: Measure| -> Vec<f64> {
        s.iter().map(|r| r.get(m).unwrap_or(0.0)).collect()
    };
    let one = |s: &[&RunSummary]| -> f64 {
        let mut c = 0.0;
        for t in &targets.ranges {
            let (out, off) = miss(t, mean_sd(&values(s, t.measure)).0);
            c += w.of(t.measure) * (out * out + w.centring * off * off);
        }
        if let Some(m) = targets.failure_mode {
            c += w.failure_mode * s.iter().filter(|r| r.failure_mode != m).count() as f64
                / s.len() as f64;
        }
        c
    };
    // A run whose force never fell after the peak still measured a strength (a lower bound):
    // it counts in the means, with a penalty, and never meets the targets.
    let unfinished = ok.iter().filter(|r| !r.post_peak).count() as f64 / runs.len() as f64;
    let cost = one(&ok) + 10.0 * failed + 2.0 * unfinished;
    let per_seed: Vec<f64> = ok.iter().map(|r| one(&[*r])).collect();
    let noise = mean_sd(&per_seed).1 / (per_seed.len() as f64).sqrt();
    let meets = failed == 0.0
        && unfinished == 0.0
        && targets.ranges.iter().all(|t| {
            let (m, sd) = mean_sd(&values(&ok, t.measure));
            t.holds(m, sd)
        })
        && targets
            .failure_mode
            .is_none_or(|m| ok.iter().all(|r| r.failure_mode == m));
    (cost, noise, meets)
}

/// Shared state of a calibration: the ledger and the evaluation history.
pub struct Book {
    /// Finished simulations.
    pub ledger: Ledger,
    /// Candidates in order.
    pub history: Vec<Evaluation>,
    /// Distinct simulations (config and seed) the search used, run now or replayed.
    pub used: HashSet<String>,
    /// Simulations actually run in this process (not replayed).
    pub fresh: usize,
    /// Largest `used.len()` allowed; `None` = no limit (validation).
    pub budget: Option<usize>,
}

/// The argmin cost function over normalised coordinates.
pub struct Objective {
    /// Template config.
    pub template: Config,
    /// Free parameters.
    pub free: Vec<FreeParam>,
    /// Targets.
    pub targets: Targets,
    /// Weights.
    pub weights: Weights,
    /// Seeds.
    pub seeds: Vec<u64>,
    /// The simulator.
    pub simulator: Simulator,
    /// Ledger and history.
    pub book: Arc<Mutex<Book>>,
    /// Called after each candidate.
    pub on_eval: Arc<dyn Fn(&Evaluation) + Send + Sync>,
}

impl Objective {
    /// The config of normalised point `u` (clamped into the bounds).
    pub fn config_at(&self, u: &[f64]) -> Config {
        let mut c = self.template.clone();
        for (f, &x) in self.free.iter().zip(u) {
            f.key.set(&mut c, f.value(x));
        }
        c
    }

    /// The tests each simulation runs.
    fn tests(&self) -> Vec<Test> {
        self.targets.tests()
    }

    /// Runs (or replays) `config` on `seeds`, in parallel, recording new runs in the ledger.
    pub fn runs(&self, config: &Config, seeds: &[u64]) -> Result<Vec<RunSummary>> {
        Ok(self.batch(std::slice::from_ref(config), seeds)?.remove(0))
    }

    /// Runs (or replays) every config on every seed in one parallel batch, recording new
    /// runs in the ledger; one list of summaries per config, in seed order.
    pub fn batch(&self, configs: &[Config], seeds: &[u64]) -> Result<Vec<Vec<RunSummary>>> {
        // (seed, seeded config, ledger key, free parameter values)
        type Job = (u64, Config, String, Vec<(String, f64)>);
        let tests = self.tests();
        let mut jobs: Vec<Job> = Vec::new();
        for config in configs {
            let params: Vec<(String, f64)> = self
                .free
                .iter()
                .map(|f| (f.key.name().to_string(), f.key.get(config)))
                .collect();
            for &s in seeds {
                let mut c = config.clone();
                c.seed = s;
                let k = ledger::key(&c.to_toml(), &tests);
                jobs.push((s, c, k, params.clone()));
            }
        }
        let cached: Vec<Option<RunSummary>> = {
            let mut book = self.book.lock().expect("book");
            let mut new: Vec<&String> = jobs
                .iter()
                .map(|j| &j.2)
                .filter(|k| !book.used.contains(*k))
                .collect();
            new.sort();
            new.dedup();
            if book.budget.is_some_and(|b| book.used.len() + new.len() > b) {
                return Err(Error::BudgetSpent);
            }
            if book.budget.is_some() {
                book.used.extend(jobs.iter().map(|j| j.2.clone()));
            }
            jobs.iter()
                .map(|j| book.ledger.get(&j.2).cloned())
                .collect()
        };
        let results: Vec<Result<RunSummary>> = jobs
            .par_iter()
            .zip(cached)
            .map(|((seed, c, k, params), hit)| match hit {
                Some(r) => Ok(r),
                None => {
                    let r = (self.simulator)(c, &tests);
                    let mut book = self.book.lock().expect("book");
                    book.ledger.record(k, *seed, params, &r)?;
                    book.fresh += 1;
                    Ok(r)
                }
            })
            .collect();
        let mut all = results.into_iter();
        configs
            .iter()
            .map(|_| all.by_ref().take(seeds.len()).collect())
            .collect()
    }

    /// Evaluates normalised point `u`: runs, score, history entry.
    pub fn evaluate(&self, u: &[f64]) -> Result<Evaluation> {
        let config = self.config_at(u);
        let runs = self.runs(&config, &self.seeds)?;
        let (mut cost, noise, meets) = score(&runs, &self.targets, &self.weights);
        let outside: f64 = u.iter().map(|x| (x - x.clamp(0.0, 1.0)).powi(2)).sum();
        cost += 10.0 * outside;
        let mode = FailureMode::most_frequent(
            runs.iter()
                .filter(|r| r.error.is_none())
                .map(|r| r.failure_mode),
        )
        .unwrap_or(FailureMode::None);
        let mut book = self.book.lock().expect("book");
        let e = Evaluation {
            index: book.history.len(),
            params: self.free.iter().map(|f| f.key.get(&config)).collect(),
            stats: stats(&runs),
            mode,
            cost,
            cost_noise: noise,
            meets: meets && outside == 0.0,
            runs,
        };
        book.history.push(e.clone());
        drop(book);
        (self.on_eval)(&e);
        Ok(e)
    }
}

impl CostFunction for Objective {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, u: &Self::Param) -> std::result::Result<f64, argmin::core::Error> {
        // A candidate that meets every target beyond noise is pulled below all others, so the
        // simplex keeps it as its best vertex.
        let e = self.evaluate(u)?;
        Ok(if e.meets { e.cost - 1.0 } else { e.cost })
    }
}
