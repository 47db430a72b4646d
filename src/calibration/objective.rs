//! The objective: a candidate's seeds run in parallel (or replayed from the ledger), scored
//! against the dataset's named targets.
//!
//! Cost of a candidate (all terms finite; a failed run is a penalty with its reason kept):
//! for each target range with centre c and half-width h, weight times ((|x̄ - c| - h)⁺ / h)²
//! plus `centring` ((x̄ - c) / h)²; `failure_mode` weight times the fraction of seeds in
//! another mode; 10 times the fraction of failed seeds (unstable: no result) and 2 times the
//! fraction whose force never fell after the peak (their strength still counts, as a lower
//! bound); 10 d² for a step outside the bounds. The cost is taken on the campaign's seeds,
//! which every candidate shares (common random numbers). A candidate meets the targets when
//! every range is met by the interval of its seed mean ([`met`]), every seed passes its
//! peak and the target mode is the most frequent one; a candidate whose intervals straddle a
//! band's edge, or whose target mode is seen on some seeds without being the most frequent,
//! is run on more seeds, up to the campaign's `max_seeds`, so that its verdict is taken on
//! them all.

use super::campaign::Weights;
use super::free::FreeParam;
use super::ledger::{self, Ledger};
use super::met::{self, Judged, Verdict};
use super::simulator::{steps_in_parallel, RunSummary, Simulator};
use super::tie::ModulusTie;
use crate::error::{Error, Result};
use crate::io::config::Config;
use crate::io::lab::{Target, Targets};
use crate::math::mean_sd;
use crate::measure::{Measure, Test};
use crate::protocols::failure::FailureMode;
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
    /// Per-seed results: the campaign's seeds, then any added ones.
    pub runs: Vec<RunSummary>,
    /// Mean and sd of each measure over the successful seeds.
    pub stats: Stats,
    /// Most frequent failure mode.
    pub mode: FailureMode,
    /// Cost.
    pub cost: f64,
    /// Noise of the cost: its spread over the seeds over sqrt(k).
    pub cost_noise: f64,
    /// Every target met ([`met`]) on all its seeds.
    pub meets: bool,
    /// Each target range judged on the successful seeds, in the targets' order.
    pub judged: Vec<Judged>,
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

/// The met rule's mode test: mode `m` leads ([`FailureMode::leads`]) over the successful
/// `runs`.
pub fn mode_leads(runs: &[RunSummary], m: FailureMode) -> bool {
    m.leads(
        runs.iter()
            .filter(|r| r.error.is_none())
            .map(|r| r.failure_mode),
    )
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
        && judged(runs, targets)
            .iter()
            .all(|j| j.verdict == Verdict::Met)
        && (targets.failure_mode).is_none_or(|m| mode_leads(runs, m));
    (cost, noise, meets)
}

/// The values of `m` over the successful runs (0 where one did not measure it, as in
/// [`score`]): what the met rule judges.
fn seed_values(runs: &[RunSummary], m: Measure) -> Vec<f64> {
    runs.iter()
        .filter(|r| r.error.is_none())
        .map(|r| r.get(m).unwrap_or(0.0))
        .collect()
}

/// Each target range judged by [`met`] on the successful runs, in the targets' order.
pub fn judged(runs: &[RunSummary], targets: &Targets) -> Vec<Judged> {
    targets
        .ranges
        .iter()
        .map(|t| met::judge(t, &seed_values(runs, t.measure)))
        .collect()
}

/// More seeds would decide: no range is missed, and some range is open or the target mode
/// is seen on some seeds without leading the others (a mode near an even share is a
/// count of a few seeds: more of them decide it as they narrow an interval).
fn undecided(runs: &[RunSummary], targets: &Targets) -> bool {
    let v = judged(runs, targets);
    let mode_open = targets.failure_mode.is_some_and(|m| {
        runs.iter()
            .any(|r| r.error.is_none() && r.failure_mode == m)
            && !mode_leads(runs, m)
    });
    v.iter().all(|x| x.verdict != Verdict::Missed)
        && (mode_open || v.iter().any(|x| x.verdict == Verdict::Open))
}

/// Seeds where they decide: `runs` extended by `run` on the next of `more`, their count
/// doubled each time, while the verdict on `targets` is [`undecided`]; with the seeds added.
/// `run` is given the seeds to run and the seeds after them. A budget spent ends the
/// extension, and the verdict is taken on the runs so far.
pub fn decide(
    mut runs: Vec<RunSummary>,
    mut more: &[u64],
    targets: &Targets,
    run: impl Fn(&[u64], &[u64]) -> Result<Vec<RunSummary>>,
) -> Result<(Vec<RunSummary>, Vec<u64>)> {
    let mut added = Vec::new();
    while !more.is_empty() && undecided(&runs, targets) {
        let (now, rest) = more.split_at(runs.len().min(more.len()));
        match run(now, rest) {
            Ok(r) => runs.extend(r),
            Err(Error::BudgetSpent) => break,
            Err(e) => return Err(e),
        }
        added.extend_from_slice(now);
        more = rest;
    }
    Ok((runs, added))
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
    /// Largest `used.len()` allowed; `None` = no limit.
    pub budget: Option<usize>,
    /// Of the budget, the simulations kept for the held-out seeds: the search leaves them.
    pub reserve: usize,
    /// The design points screened on one seed before the search, in order.
    pub screened: Vec<Evaluation>,
    /// Runs made ahead in this process (see [`Objective::batch`]) and not yet used.
    pub ahead: HashSet<String>,
    /// One core's seconds in the simulations run in this process.
    pub run_s: f64,
}

impl Book {
    /// An empty book on `ledger`, with its `budget` and the `reserve` kept for held-out seeds.
    pub fn new(ledger: Ledger, budget: Option<usize>, reserve: usize) -> Book {
        Book {
            ledger,
            history: Vec::new(),
            used: HashSet::new(),
            fresh: 0,
            budget,
            reserve,
            screened: Vec::new(),
            ahead: HashSet::new(),
            run_s: 0.0,
        }
    }

    /// Records the run `r` of `seed` (free parameter values `params`) under `key` in the
    /// ledger, and counts its time as run in this process.
    pub fn record(
        &mut self,
        key: &str,
        seed: u64,
        params: &[(String, f64)],
        r: &RunSummary,
    ) -> Result<()> {
        self.ledger.record(key, seed, params, r)?;
        self.run_s += r.wall_s;
        Ok(())
    }
}

/// The argmin cost function over normalised coordinates.
#[derive(Clone)]
pub struct Objective {
    /// Template config.
    pub template: Config,
    /// Free parameters.
    pub free: Vec<FreeParam>,
    /// Targets.
    pub targets: Targets,
    /// Weights.
    pub weights: Weights,
    /// Seeds every candidate runs on.
    pub seeds: Vec<u64>,
    /// Seeds added in turn to a candidate whose verdict is open, a range or the mode
    /// (`max_seeds` in all).
    pub more_seeds: Vec<u64>,
    /// The simulator.
    pub simulator: Simulator,
    /// Ledger and history.
    pub book: Arc<Mutex<Book>>,
    /// Called after each candidate.
    pub on_eval: Arc<dyn Fn(&Evaluation) + Send + Sync>,
    /// Runs the held-out seeds: it may spend the budget's reserve.
    pub held_out: bool,
    /// PBN held to the lab's E, if so.
    pub tie: Option<ModulusTie>,
}

impl Objective {
    /// The config of normalised point `u` (clamped into the bounds).
    pub fn config_at(&self, u: &[f64]) -> Config {
        let mut c = self.template.clone();
        for (f, &x) in self.free.iter().zip(u) {
            f.key.set(&mut c, f.value(x));
        }
        if let Some(t) = &self.tie {
            t.apply(&mut c);
        }
        c
    }

    /// The tests each simulation runs.
    fn tests(&self) -> Vec<Test> {
        self.targets.tests()
    }

    /// Runs (or replays) `config` on `seeds`, in parallel, recording new runs in the ledger;
    /// where the runs leave a thread of the pool idle at the end, the first of `next` run
    /// ahead beside them ([`Objective::batch`]). A run that steps on every thread
    /// ([`steps_in_parallel`]) leaves none idle.
    pub fn runs(&self, config: &Config, seeds: &[u64], next: &[u64]) -> Result<Vec<RunSummary>> {
        let ahead = self.ahead_of(config, seeds, next);
        Ok(self
            .batch(std::slice::from_ref(config), seeds, &ahead)?
            .remove(0))
    }

    /// The first of `next` that fill the threads the runs of `config` on `seeds` not yet in
    /// the ledger leave idle at the end; none beside a run that steps on every thread.
    fn ahead_of(&self, config: &Config, seeds: &[u64], next: &[u64]) -> Vec<Config> {
        let seeded = |seed: u64| Config {
            seed,
            ..config.clone()
        };
        if next.is_empty() {
            return Vec::new();
        }
        let to_run = {
            let book = self.book.lock().expect("book");
            (seeds.iter())
                .filter(|&&s| book.ledger.get(&self.key(&seeded(s))).is_none())
                .count()
        };
        let threads = rayon::current_num_threads();
        let idle = (threads - to_run % threads) % threads;
        if idle == 0 || steps_in_parallel(config, &self.tests()) {
            return Vec::new();
        }
        next.iter().take(idle).map(|&s| seeded(s)).collect()
    }

    /// The ledger key of the seeded `config`'s run.
    fn key(&self, config: &Config) -> String {
        ledger::key(&config.to_toml(), &self.tests())
    }

    /// Runs (or replays) every config on every seed in one parallel batch, recording new
    /// runs in the ledger; one list of summaries per config, in seed order. The seeded
    /// configs `ahead` run beside them, uncounted, where the budget leaves room for them and
    /// the ledger lacks them: the seeds a later step may ask for, recorded so that it replays
    /// them. They change no result and no count until used, and [`Book::ahead`] keeps those
    /// never used.
    pub fn batch(
        &self,
        configs: &[Config],
        seeds: &[u64],
        ahead: &[Config],
    ) -> Result<Vec<Vec<RunSummary>>> {
        // (seed, seeded config, ledger key, free parameter values)
        type Job = (u64, Config, String, Vec<(String, f64)>);
        let tests = self.tests();
        let job = |c: Config| -> Job {
            let params: Vec<(String, f64)> = (self.free.iter())
                .map(|f| (f.key.name().to_string(), f.key.get(&c)))
                .collect();
            let k = self.key(&c);
            (c.seed, c, k, params)
        };
        let jobs: Vec<Job> = (configs.iter())
            .flat_map(|config| {
                seeds.iter().map(|&s| Config {
                    seed: s,
                    ..config.clone()
                })
            })
            .map(job)
            .collect();
        let (cached, early): (Vec<Option<RunSummary>>, Vec<Job>) = {
            let mut book = self.book.lock().expect("book");
            let mut new: Vec<&String> = jobs
                .iter()
                .map(|j| &j.2)
                .filter(|k| !book.used.contains(*k))
                .collect();
            new.sort();
            new.dedup();
            let reserve = if self.held_out { 0 } else { book.reserve };
            let room = |n: usize| {
                book.budget
                    .is_none_or(|b| book.used.len() + n + reserve <= b)
            };
            if !room(new.len()) {
                return Err(Error::BudgetSpent);
            }
            let early: Vec<Job> = (ahead.iter().cloned().map(job))
                .filter(|j| !book.used.contains(&j.2) && book.ledger.get(&j.2).is_none())
                .collect();
            let early = if room(new.len() + early.len()) {
                early
            } else {
                Vec::new()
            };
            // A run made ahead, now used, was run in this process.
            for k in new {
                if book.ahead.remove(k) {
                    book.fresh += 1;
                }
            }
            if book.budget.is_some() {
                book.used.extend(jobs.iter().map(|j| j.2.clone()));
            }
            let cached = (jobs.iter())
                .map(|j| book.ledger.get(&j.2).cloned())
                .collect();
            (cached, early)
        };
        let run = |(seed, c, k, params): &Job, counted: bool| -> Result<RunSummary> {
            let r = (self.simulator)(c, &tests);
            let mut book = self.book.lock().expect("book");
            book.record(k, *seed, params, &r)?;
            if counted {
                book.fresh += 1;
            } else {
                book.ahead.insert(k.clone());
            }
            Ok(r)
        };
        let counted = jobs.len();
        let results: Vec<Result<RunSummary>> = (jobs.par_iter().zip(cached))
            .map(|(j, hit)| hit.map_or_else(|| run(j, true), Ok))
            .chain(early.par_iter().map(|j| run(j, false)))
            .collect();
        let mut all = results
            .into_iter()
            .take(counted)
            .collect::<Result<Vec<_>>>()?
            .into_iter();
        Ok(configs
            .iter()
            .map(|_| all.by_ref().take(seeds.len()).collect())
            .collect())
    }

    /// Seeds where they decide ([`decide`]) for `config`: the seeds it added.
    pub fn decide(
        &self,
        config: &Config,
        runs: Vec<RunSummary>,
        more: &[u64],
    ) -> Result<(Vec<RunSummary>, Vec<u64>)> {
        decide(runs, more, &self.targets, |seeds, next| {
            self.runs(config, seeds, next)
        })
    }

    /// Screens the normalised `points` on the first seed alone, in one parallel batch, the
    /// seeded configs `ahead` run beside them ([`Objective::batch`]): their evaluations, kept
    /// in `Book::screened`, not in the history.
    pub fn screen(&self, points: &[Vec<f64>], ahead: &[Config]) -> Result<Vec<Evaluation>> {
        let configs: Vec<Config> = points.iter().map(|u| self.config_at(u)).collect();
        let all = self.batch(&configs, &self.seeds[..1], ahead)?;
        let mut book = self.book.lock().expect("book");
        let mut out = Vec::new();
        for (config, runs) in configs.iter().zip(all) {
            let (cost, noise, _) = score(&runs, &self.targets, &self.weights);
            let e = self.evaluation(book.screened.len(), config, runs, cost, noise, false);
            book.screened.push(e.clone());
            out.push(e);
        }
        Ok(out)
    }

    /// The evaluation of `config` from its `runs` and their score.
    fn evaluation(
        &self,
        index: usize,
        config: &Config,
        runs: Vec<RunSummary>,
        cost: f64,
        cost_noise: f64,
        meets: bool,
    ) -> Evaluation {
        Evaluation {
            index,
            params: self.free.iter().map(|f| f.key.get(config)).collect(),
            stats: stats(&runs),
            mode: FailureMode::most_frequent(
                runs.iter()
                    .filter(|r| r.error.is_none())
                    .map(|r| r.failure_mode),
            )
            .unwrap_or(FailureMode::None),
            cost,
            cost_noise,
            meets,
            judged: judged(&runs, &self.targets),
            runs,
        }
    }

    /// Evaluates normalised point `u`: runs, score, history entry. A point whose parameters
    /// were evaluated before gets that evaluation back, with no new entry.
    pub fn evaluate(&self, u: &[f64]) -> Result<Evaluation> {
        let config = self.config_at(u);
        let params: Vec<f64> = self.free.iter().map(|f| f.key.get(&config)).collect();
        if let Some(e) =
            (self.book.lock().expect("book").history.iter()).find(|e| e.params == params)
        {
            return Ok(e.clone());
        }
        let runs = self.runs(&config, &self.seeds, &self.more_seeds)?;
        let (mut cost, noise, _) = score(&runs, &self.targets, &self.weights);
        let (runs, _) = self.decide(&config, runs, &self.more_seeds)?;
        let (_, _, meets) = score(&runs, &self.targets, &self.weights);
        let outside: f64 = u.iter().map(|x| (x - x.clamp(0.0, 1.0)).powi(2)).sum();
        cost += 10.0 * outside;
        let mut book = self.book.lock().expect("book");
        let index = book.history.len();
        let e = self.evaluation(index, &config, runs, cost, noise, meets && outside == 0.0);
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
        // Ranked on (meets, cost): a met candidate maps into (-1, 0), in its cost's order, below
        // every other (costs are >= 0), whatever the weights, so the simplex keeps it as its
        // best vertex.
        let e = self.evaluate(u)?;
        Ok(if e.meets {
            -1.0 / (1.0 + e.cost)
        } else {
            e.cost
        })
    }
}
