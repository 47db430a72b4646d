//! The calibration driver: argmin's Nelder-Mead over the free bond parameters, in normalised
//! bounded coordinates, against the ranges of a lab dataset, noise-aware.
//!
//! Pipeline: `Campaign` (TOML) + `Dataset` → `Objective` (argmin `CostFunction` over
//! u ∈ [0, 1]^n) → each candidate runs on the same k seeds in parallel (common random
//! numbers), results cached in the `Ledger` → cost from the seed means → stopping rules →
//! validation on held-out seeds → `Outcome`.
//!
//! Cost of a candidate (all terms finite; a failed run is a penalty with its reason kept):
//! for each range target with centre c and half-width h, ((|x̄ - c| - h)⁺ / h)² plus
//! `centring` ((x̄ - c) / h)², weighted; `failure_mode` weight times the fraction of seeds in
//! another mode; 10 times the fraction of failed seeds (unstable: no result) and 2 times the
//! fraction whose force never fell after the peak (their strength still counts, as a lower
//! bound); 10 d² for a step outside the bounds.
//! A candidate meets the targets when every range holds beyond the seed spread
//! (|x̄ - c| + sd ≤ h) and every seed passes its peak and fails in the target mode.

pub mod campaign;
pub mod ledger;
pub mod report;

use crate::error::{Error, Result};
use crate::io::config::Config;
use crate::io::lab::{Dataset, Targets};
use crate::protocols::failure::FailureMode;
use argmin::core::{CostFunction, IterState, Problem, Solver, State};
use argmin::solver::neldermead::NelderMead;
pub use campaign::{default_free, Campaign, FreeParam, Key, Scale, Weights};
use ledger::{Ledger, RunSummary};
use rayon::prelude::*;
use serde::Serialize;
use std::sync::{Arc, Mutex};

/// The simulator the objective calls: config in, summary out. Tests swap in a stand-in.
pub type Simulator = Arc<dyn Fn(&Config) -> RunSummary + Send + Sync>;

/// Travel of the simulations in flight, for a progress display: `watch(id, Some(mm))` as a
/// run advances, `watch(id, None)` when it ends; ids are distinct per run.
pub type Watch = Arc<dyn Fn(u64, Option<f64>) + Send + Sync>;

/// The real simulator: one Brazilian test; an error becomes a summary with its reason.
pub fn brazil_simulator() -> Simulator {
    watched_simulator(Arc::new(|_, _| {}))
}

/// [`brazil_simulator`], reporting the platen travel of each run to `watch`.
pub fn watched_simulator(watch: Watch) -> Simulator {
    let next = Arc::new(std::sync::atomic::AtomicU64::new(0));
    Arc::new(move |c: &Config| {
        let id = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let run = |m: &crate::model::Model| {
            crate::protocols::brazil::run(m, |p| watch(id, Some(p.displacement / crate::math::MM)))
        };
        let t = std::time::Instant::now();
        let failed = |e: Error| RunSummary {
            tensile_strength_mpa: 0.0,
            peak_displacement_mm: 0.0,
            failure_mode: FailureMode::None,
            crushing: false,
            post_peak: false,
            error: Some(e.to_string()),
            wall_s: t.elapsed().as_secs_f64(),
        };
        let result = crate::model::Model::from_config(c).and_then(|m| run(&m));
        watch(id, None);
        match result {
            Ok((r, _)) => RunSummary {
                tensile_strength_mpa: r.tensile_strength_mpa(),
                peak_displacement_mm: r.peak_displacement_mm(),
                failure_mode: r.failure.mode,
                crushing: r.failure.crushing,
                post_peak: r.post_peak,
                error: None,
                wall_s: r.wall_s,
            },
            Err(e) => failed(e),
        }
    })
}

/// Mean and sample standard deviation.
pub fn mean_sd(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    if x.is_empty() {
        return (0.0, 0.0);
    }
    let m = x.iter().sum::<f64>() / n;
    let sd = if x.len() > 1 {
        (x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (n - 1.0)).sqrt()
    } else {
        0.0
    };
    (m, sd)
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
    /// Mean and sd of the strength over successful seeds [MPa].
    pub strength: (f64, f64),
    /// Mean and sd of the displacement at peak [mm].
    pub displacement: (f64, f64),
    /// Most frequent failure mode.
    pub mode: FailureMode,
    /// Cost.
    pub cost: f64,
    /// Noise of the cost: its spread over the seeds over sqrt(k).
    pub cost_noise: f64,
    /// Every target met beyond the seed spread.
    pub meets: bool,
}

/// Scores per-seed results against the targets.
pub fn score(runs: &[RunSummary], targets: &Targets, w: &Weights) -> (f64, f64, bool) {
    let ok: Vec<&RunSummary> = runs.iter().filter(|r| r.error.is_none()).collect();
    let failed = (runs.len() - ok.len()) as f64 / runs.len() as f64;
    if ok.is_empty() {
        return (100.0, 0.0, false);
    }
    let one = |s: &[&RunSummary]| -> f64 {
        let mut c = 0.0;
        let mut range = |x: f64, r: Option<[f64; 2]>, wt: f64| {
            if let Some([lo, hi]) = r {
                let (m, h) = (0.5 * (lo + hi), 0.5 * (hi - lo));
                let out = ((x - m).abs() - h).max(0.0) / h;
                c += wt * (out * out + w.centring * ((x - m) / h).powi(2));
            }
        };
        let (s_mean, _) = mean_sd(&s.iter().map(|r| r.tensile_strength_mpa).collect::<Vec<_>>());
        let (d_mean, _) = mean_sd(&s.iter().map(|r| r.peak_displacement_mm).collect::<Vec<_>>());
        range(s_mean, targets.tensile_strength_mpa, w.tensile_strength);
        range(d_mean, targets.peak_displacement_mm, w.peak_displacement);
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
    let within = |vals: Vec<f64>, r: Option<[f64; 2]>| {
        r.is_none_or(|[lo, hi]| {
            let (m, sd) = mean_sd(&vals);
            (m - 0.5 * (lo + hi)).abs() + sd <= 0.5 * (hi - lo)
        })
    };
    let meets = failed == 0.0
        && unfinished == 0.0
        && within(
            ok.iter().map(|r| r.tensile_strength_mpa).collect(),
            targets.tensile_strength_mpa,
        )
        && within(
            ok.iter().map(|r| r.peak_displacement_mm).collect(),
            targets.peak_displacement_mm,
        )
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
    pub used: std::collections::HashSet<String>,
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

    /// Runs (or replays) `config` on `seeds`, in parallel, recording new runs in the ledger.
    pub fn runs(&self, config: &Config, seeds: &[u64]) -> Result<Vec<RunSummary>> {
        Ok(self.batch(std::slice::from_ref(config), seeds)?.remove(0))
    }

    /// Runs (or replays) every config on every seed in one parallel batch, recording new
    /// runs in the ledger; one list of summaries per config, in seed order.
    pub fn batch(&self, configs: &[Config], seeds: &[u64]) -> Result<Vec<Vec<RunSummary>>> {
        // (seed, seeded config, ledger key, free parameter values)
        type Job = (u64, Config, String, Vec<(String, f64)>);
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
                let k = ledger::key(&c.to_toml());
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
                    let r = (self.simulator)(c);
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
        let ok: Vec<&RunSummary> = runs.iter().filter(|r| r.error.is_none()).collect();
        let mode = FailureMode::most_frequent(ok.iter().map(|r| r.failure_mode))
            .unwrap_or(FailureMode::None);
        let mut book = self.book.lock().expect("book");
        let e = Evaluation {
            index: book.history.len(),
            params: self.free.iter().map(|f| f.key.get(&config)).collect(),
            strength: mean_sd(
                &ok.iter()
                    .map(|r| r.tensile_strength_mpa)
                    .collect::<Vec<_>>(),
            ),
            displacement: mean_sd(
                &ok.iter()
                    .map(|r| r.peak_displacement_mm)
                    .collect::<Vec<_>>(),
            ),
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

/// Why the search stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum StopReason {
    /// A candidate met every target beyond the seed spread.
    TargetsMet,
    /// No improvement beyond noise for `stall_evaluations` candidates.
    NoImprovement,
    /// The simulation budget is spent.
    Budget,
}

/// A search's result.
pub struct Search {
    /// Best candidate.
    pub best: Evaluation,
    /// Why it stopped.
    pub stop: StopReason,
}

/// Runs the warm start and the Nelder-Mead loop on `obj`.
pub fn search(obj: Objective, campaign: &Campaign) -> Result<Search> {
    let n = obj.free.len();
    let book = obj.book.clone();
    let mut u0: Vec<f64> = obj
        .free
        .iter()
        .map(|f| f.coord(f.key.get(&obj.template)).clamp(0.0, 1.0))
        .collect();
    if campaign.warm_start {
        // Ratio update (MatDEM style): the disc strength scales with the bond strengths at
        // fixed geometry, so scale PBN_S and PBS_S by target centre / measured strength.
        if let Some([lo, hi]) = obj.targets.tensile_strength_mpa {
            for _ in 0..2 {
                let e = obj.evaluate(&u0)?;
                if e.meets || e.strength.0 <= 0.0 {
                    break;
                }
                let ratio = 0.5 * (lo + hi) / e.strength.0;
                if (ratio - 1.0).abs() < 0.03 {
                    break;
                }
                for (f, u) in obj.free.iter().zip(u0.iter_mut()) {
                    if matches!(f.key, Key::PbnS | Key::PbsS | Key::Strengths) {
                        *u = f.coord(f.value(*u) * ratio).clamp(0.0, 1.0);
                    }
                }
            }
        }
        if best_of(&book).meets {
            return Ok(Search {
                best: best_of(&book),
                stop: StopReason::TargetsMet,
            });
        }
    }
    // Initial simplex from the bounds: the start plus one step along each axis, turned back
    // inward where it would leave [0, 1].
    let h = campaign.simplex_step;
    let mut simplex = vec![u0.clone()];
    for k in 0..n {
        let mut v = u0.clone();
        v[k] = if v[k] + h <= 1.0 { v[k] + h } else { v[k] - h };
        simplex.push(v);
    }
    // The vertices are independent: run all their seeds in one batch so every core is busy;
    // Nelder-Mead then reads them back from the ledger. Past the budget, it stops as usual.
    let vertices: Vec<Config> = simplex.iter().map(|u| obj.config_at(u)).collect();
    match obj.batch(&vertices, &obj.seeds) {
        Ok(_) | Err(Error::BudgetSpent) => {}
        Err(e) => return Err(e),
    }
    let mut solver = NelderMead::new(simplex)
        .with_sd_tolerance(0.0)
        .map_err(|e| Error::invalid("neldermead", e.to_string()))?;
    let mut problem = Problem::new(obj);
    let (mut state, _) = solver
        .init(&mut problem, IterState::new())
        .map_err(argmin_err)?;
    state.update();
    let mut best_cost = f64::INFINITY;
    let mut best_at = 0usize;
    let stop = loop {
        let (best, evals) = (best_of(&book), book.lock().expect("book").history.len());
        if best.meets {
            break StopReason::TargetsMet;
        }
        if best.cost < best_cost - best.cost_noise.max(1e-3) {
            best_cost = best.cost;
            best_at = evals;
        }
        if evals - best_at >= campaign.stall_evaluations {
            break StopReason::NoImprovement;
        }
        let (s, _) = match solver.next_iter(&mut problem, state) {
            Ok(next) => next,
            Err(e) => match argmin_err(e) {
                Error::BudgetSpent => break StopReason::Budget,
                other => return Err(other),
            },
        };
        state = s;
        state.update();
        state.increment_iter();
    };
    Ok(Search {
        best: best_of(&book),
        stop,
    })
}

/// The best candidate evaluated so far (at least one has been).
fn best_of(book: &Arc<Mutex<Book>>) -> Evaluation {
    let b = book.lock().expect("book");
    b.history
        .iter()
        .min_by(|a, c| rank(a).total_cmp(&rank(c)))
        .cloned()
        .expect("at least one evaluation")
}

/// Orders candidates: those meeting the targets first (closest to the centres), then by cost.
fn rank(e: &Evaluation) -> f64 {
    if e.meets {
        e.cost - 1.0
    } else {
        e.cost
    }
}

fn argmin_err(e: argmin::core::Error) -> Error {
    match e.downcast::<Error>() {
        Ok(err) => err,
        Err(other) => Error::invalid("calibration", other.to_string()),
    }
}

/// Held-out validation of a parameter set.
#[derive(Clone, Debug, Serialize)]
pub struct Validation {
    /// Seeds.
    pub seeds: Vec<u64>,
    /// Per-seed results.
    pub runs: Vec<RunSummary>,
    /// Mean strength [MPa].
    pub tensile_strength_mpa_mean: f64,
    /// Sd of strength [MPa].
    pub tensile_strength_mpa_sd: f64,
    /// Mean displacement at peak [mm].
    pub peak_displacement_mm_mean: f64,
    /// Sd of displacement at peak [mm].
    pub peak_displacement_mm_sd: f64,
    /// Every target met beyond spread on the held-out seeds.
    pub meets_targets: bool,
}

/// Reruns `config` on the held-out seeds.
pub fn validate(obj: &Objective, config: &Config, seeds: &[u64]) -> Result<Validation> {
    let runs = obj.runs(config, seeds)?;
    let (_, _, meets) = score(&runs, &obj.targets, &obj.weights);
    let ok: Vec<&RunSummary> = runs.iter().filter(|r| r.error.is_none()).collect();
    let (sm, ss) = mean_sd(
        &ok.iter()
            .map(|r| r.tensile_strength_mpa)
            .collect::<Vec<_>>(),
    );
    let (dm, ds) = mean_sd(
        &ok.iter()
            .map(|r| r.peak_displacement_mm)
            .collect::<Vec<_>>(),
    );
    Ok(Validation {
        seeds: seeds.to_vec(),
        runs,
        tensile_strength_mpa_mean: sm,
        tensile_strength_mpa_sd: ss,
        peak_displacement_mm_mean: dm,
        peak_displacement_mm_sd: ds,
        meets_targets: meets,
    })
}

/// Local linear sensitivity of each target to each free parameter, fitted by least squares
/// on the candidates evaluated: change of the target across the whole bound range.
#[derive(Clone, Debug, Serialize)]
pub struct Sensitivity {
    /// Parameter key.
    pub key: String,
    /// Strength change over the parameter's range [MPa].
    pub strength_mpa: f64,
    /// Displacement change over the parameter's range [mm].
    pub displacement_mm: f64,
    /// The targets cannot pin it down: both effects are below the seed spread.
    pub unidentified: bool,
}

/// Fits the sensitivities on `history` (needs more candidates than parameters + 1).
pub fn sensitivities(free: &[FreeParam], history: &[Evaluation]) -> Option<Vec<Sensitivity>> {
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
    let fit = |y: nalgebra::DVector<f64>| a.clone().svd(true, true).solve(&y, 1e-10).ok();
    let bs = fit(nalgebra::DVector::from_iterator(
        pts.len(),
        pts.iter().map(|e| e.strength.0),
    ))?;
    let bd = fit(nalgebra::DVector::from_iterator(
        pts.len(),
        pts.iter().map(|e| e.displacement.0),
    ))?;
    let sd_s = pts.iter().map(|e| e.strength.1).sum::<f64>() / pts.len() as f64;
    let sd_d = pts.iter().map(|e| e.displacement.1).sum::<f64>() / pts.len() as f64;
    Some(
        free.iter()
            .enumerate()
            .map(|(k, f)| Sensitivity {
                key: f.key.name().to_string(),
                strength_mpa: bs[k + 1],
                displacement_mm: bd[k + 1],
                unidentified: bs[k + 1].abs() < sd_s.max(1e-9) && bd[k + 1].abs() < sd_d.max(1e-9),
            })
            .collect(),
    )
}

/// Everything a calibration produced.
pub struct Outcome {
    /// Dataset name.
    pub dataset: String,
    /// Targets.
    pub targets: Targets,
    /// Free parameters.
    pub free: Vec<FreeParam>,
    /// The best candidate.
    pub best: Evaluation,
    /// The best set as a complete config (first search seed).
    pub best_config: Config,
    /// Why the search stopped.
    pub stop: StopReason,
    /// All candidates.
    pub history: Vec<Evaluation>,
    /// Validation on held-out seeds.
    pub validation: Validation,
    /// Sensitivities, if enough candidates.
    pub sensitivity: Option<Vec<Sensitivity>>,
    /// Simulations of the search, every seed counted.
    pub simulations: usize,
    /// Of the search's simulations, those read back from the ledger instead of run.
    pub replayed: usize,
    /// Wall time [s].
    pub wall_s: f64,
}

/// Calibrates `template` against `dataset` with `campaign`, `simulator` and `ledger`.
pub fn calibrate(
    dataset: &Dataset,
    campaign: &Campaign,
    template: &Config,
    simulator: Simulator,
    ledger: Ledger,
    on_eval: Arc<dyn Fn(&Evaluation) + Send + Sync>,
) -> Result<Outcome> {
    let t0 = std::time::Instant::now();
    let book = Arc::new(Mutex::new(Book {
        ledger,
        history: Vec::new(),
        used: Default::default(),
        fresh: 0,
        budget: Some(campaign.max_simulations),
    }));
    let make = |book: Arc<Mutex<Book>>| Objective {
        template: template.clone(),
        free: campaign.free.clone(),
        targets: dataset.targets.clone(),
        weights: campaign.weights.clone(),
        seeds: campaign.seeds.clone(),
        simulator: simulator.clone(),
        book,
        on_eval: on_eval.clone(),
    };
    let found = search(make(book.clone()), campaign)?;
    let (simulations, replayed) = {
        let mut b = book.lock().expect("book");
        b.budget = None;
        (b.used.len(), b.used.len() - b.fresh)
    };
    let checker = make(book.clone());
    let mut best_config = template.clone();
    for (f, &v) in campaign.free.iter().zip(&found.best.params) {
        f.key.set(&mut best_config, v);
    }
    best_config.seed = campaign.seeds[0];
    let validation = validate(&checker, &best_config, &campaign.validation_seeds)?;
    let b = book.lock().expect("book");
    Ok(Outcome {
        dataset: dataset.name.clone(),
        targets: dataset.targets.clone(),
        free: campaign.free.clone(),
        best: found.best,
        best_config,
        stop: found.stop,
        sensitivity: sensitivities(&campaign.free, &b.history),
        history: b.history.clone(),
        validation,
        simulations,
        replayed,
        wall_s: t0.elapsed().as_secs_f64(),
    })
}
