//! The calibration driver: a search over the free bond parameters, in normalised bounded
//! coordinates, against the named target ranges of a lab dataset, noise-aware.
//!
//! Pipeline: `Campaign` (TOML) + `Dataset` → `objective::Objective` (argmin `CostFunction`
//! over u ∈ [0, 1]^n) → each candidate runs the tests its targets need (`simulator`) on the
//! same k seeds in parallel (common random numbers), results cached in the `ledger` → cost
//! from the seed means → `search` (the `surrogate`'s sequential design, or steps and argmin's
//! Nelder-Mead) with its stopping rules → `validation` on held-out seeds, sensitivities and
//! the `region` of accepted sets → `Outcome` → `report`; `job` is the whole command, shared by
//! `calibrate` and `batch` (many datasets, in shards, against a baseline).

pub mod batch;
pub mod campaign;
pub mod free;
pub mod job;
pub mod ledger;
pub mod met;
pub mod objective;
pub mod recovery;
pub mod region;
pub mod report;
pub mod search;
pub mod seed_effects;
pub mod simulator;
pub mod surrogate;
pub mod tie;
pub mod validation;

use crate::error::{Error, Result};
use crate::io::config::Config;
use crate::io::lab::{Dataset, Targets};
use crate::measure::{Measure, Test};
pub use campaign::{Acquisition, Campaign, SeedScatter, Strategy, Weights};
pub use free::{default_free, FreeParam, Key, Scale};
use ledger::Ledger;
pub use objective::{mode_leads, score, Book, Evaluation, Objective};
pub use search::{search, StopReason};
use serde::Serialize;
pub use simulator::{simulator, steps_in_parallel, watched, Detail, RunSummary, Simulator, Watch};
use std::sync::{Arc, Mutex};
pub use tie::ModulusTie;
pub use validation::{sensitivities, validate, Sensitivity, Validation};

/// Everything a calibration produced.
pub struct Outcome {
    /// Dataset name.
    pub dataset: String,
    /// Targets.
    pub targets: Targets,
    /// The dataset's `[material]` values that are not targets (reported, not fitted).
    pub informative: Vec<(Measure, f64)>,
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
    /// The best set's compression test on the first search seed, when the lab gives E, ν or
    /// UCS that no target made the candidates run.
    pub compression: Option<RunSummary>,
    /// PBN held to the lab's E, if it was.
    pub tie: Option<ModulusTie>,
    /// The lab's own scatter of each target, beside the model's seed spread.
    pub lab_scatter: Vec<met::Scatter>,
    /// The design points screened on the first seed before the local search.
    pub screened: Vec<Evaluation>,
    /// Simulations of the search and the held-out validation, every seed counted.
    pub simulations: usize,
    /// Of the search's simulations, those read back from the ledger instead of run.
    pub replayed: usize,
    /// Simulations run ahead on a thread that would have idled and never needed: beside the
    /// count, which they do not enter.
    pub ahead: usize,
    /// Wall time [s].
    pub wall_s: f64,
    /// Where it went.
    pub phases: Phases,
    /// How the search chose its candidates.
    pub strategy: Strategy,
    /// Where the surrogate placed its candidates (`None`: the strategy has no surrogate).
    pub acquisition: Option<Acquisition>,
    /// The sets the search's surrogate accepts, where it has one.
    pub region: Option<region::Region>,
}

/// Where a calibration's wall time went [s].
#[derive(Clone, Debug, Default, Serialize)]
pub struct Phases {
    /// PBN's tie to E: the template's compression test (0 without a tie).
    pub tie_s: f64,
    /// The search, with its held-out runs and its region.
    pub search_s: f64,
    /// After the search: the best set's held-out runs if still due, and its compression test.
    pub after_s: f64,
    /// One core's seconds in the simulations run in this process (runs ahead included).
    pub run_s: f64,
}

impl Outcome {
    /// Every target met ([`met`]), on the candidate's seeds and on the held-out seeds.
    pub fn meets(&self) -> bool {
        self.best.meets && self.validation.meets_targets
    }
}

/// `config` run on `tests` by `simulator`, or replayed from the ledger of `book`, where a new
/// run is recorded: the compression tests a calibration runs beside its candidates, which no
/// budget counts, so that `--resume` does not redo them.
fn recorded(
    book: &Mutex<Book>,
    simulator: &Simulator,
    config: &Config,
    tests: &[Test],
) -> Result<RunSummary> {
    let key = ledger::key(&config.to_toml(), tests);
    if let Some(r) = book.lock().expect("book").ledger.get(&key) {
        return Ok(r.clone());
    }
    let r = simulator(config, tests);
    (book.lock().expect("book")).record(&key, config.seed, &[], &r)?;
    Ok(r)
}

/// PBN held to the lab's E (where the campaign asks it and frees PBN, and E is no target),
/// from one compression test of the template on the first seed.
fn modulus_tie(
    dataset: &Dataset,
    campaign: &Campaign,
    template: &Config,
    simulator: &Simulator,
    book: &Mutex<Book>,
) -> Result<Option<ModulusTie>> {
    let lab_e = dataset.material.youngs_modulus_gpa;
    Ok(match lab_e {
        Some(lab)
            if campaign.pbn_from_e
                && dataset.targets.get(Measure::YoungsModulus).is_none()
                && campaign.free.iter().any(|f| f.key == Key::Pbn) =>
        {
            let mut c = template.clone();
            c.seed = campaign.seeds[0];
            let r = recorded(book, simulator, &c, &[Test::Ucs])?;
            match r.get(Measure::YoungsModulus) {
                Some(e) if e > 0.0 && e.is_finite() => {
                    Some(ModulusTie::new(template, c.seed, e, lab)?)
                }
                _ => {
                    return Err(Error::invalid(
                        "pbn_from_e",
                        format!(
                            "the template's compression test gave no Young's modulus ({}); set pbn_from_e = false",
                            r.error.unwrap_or_default()
                        ),
                    ))
                }
            }
        }
        _ => None,
    })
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
    campaign.check()?;
    let t0 = std::time::Instant::now();
    let book = Arc::new(Mutex::new(Book::new(
        ledger,
        Some(campaign.max_simulations),
        campaign.validation_seeds.len(),
    )));
    let tie = modulus_tie(dataset, campaign, template, &simulator, &book)?;
    let tie_s = t0.elapsed().as_secs_f64();
    let mut campaign = campaign.clone();
    if tie.is_some() {
        campaign.free.retain(|f| f.key != Key::Pbn);
    }
    let campaign = &campaign;
    let make = |book: Arc<Mutex<Book>>, held_out: bool| Objective {
        template: template.clone(),
        free: campaign.free.clone(),
        targets: dataset.targets.clone(),
        weights: campaign.weights.clone(),
        seeds: campaign.seeds.clone(),
        more_seeds: campaign.more_seeds(),
        simulator: simulator.clone(),
        book,
        on_eval: on_eval.clone(),
        held_out,
        tie: tie.clone(),
    };
    let checker = make(book.clone(), true);
    let config_of = |params: &[f64]| {
        let mut c = template.clone();
        for (f, &v) in campaign.free.iter().zip(params) {
            f.key.set(&mut c, v);
        }
        if let Some(t) = &tie {
            t.apply(&mut c);
        }
        c.seed = campaign.seeds[0];
        c
    };
    let held_more = campaign.more_validation_seeds();
    // Held-out runs of candidates met on their seeds, by candidate index.
    let validations: Mutex<Vec<(usize, Validation)>> = Mutex::new(Vec::new());
    let accept = |e: &Evaluation| -> Result<bool> {
        let v = validate(
            &checker,
            &config_of(&e.params),
            &campaign.validation_seeds,
            &held_more,
        )?;
        let ok = v.meets_targets;
        validations.lock().expect("validations").push((e.index, v));
        Ok(ok)
    };
    let found = search(make(book.clone(), false), campaign, &accept)?;
    let searched_s = t0.elapsed().as_secs_f64();
    let best_config = config_of(&found.best.params);
    let done = validations
        .lock()
        .expect("validations")
        .iter()
        .find(|(i, _)| *i == found.best.index)
        .map(|(_, v)| v.clone());
    // E, ν and UCS of the best set from one compression test, when the lab gives one of
    // them and the candidates did not run it; beside the held-out runs if they are still due.
    let compress = dataset
        .informative()
        .iter()
        .any(|(m, _)| m.test() == Test::Ucs)
        && !dataset.targets.tests().contains(&Test::Ucs);
    let (validation, compression) = rayon::join(
        || match done {
            Some(v) => Ok(v),
            None => validate(
                &checker,
                &best_config,
                &campaign.validation_seeds,
                &held_more,
            ),
        },
        || compress.then(|| recorded(&book, &simulator, &best_config, &[Test::Ucs])),
    );
    let (validation, compression) = (validation?, compression.transpose()?);
    let (simulations, replayed, ahead) = {
        let b = book.lock().expect("book");
        (b.used.len(), b.used.len() - b.fresh, b.ahead.len())
    };
    let b = book.lock().expect("book");
    let wall_s = t0.elapsed().as_secs_f64();
    Ok(Outcome {
        dataset: dataset.name.clone(),
        targets: dataset.targets.clone(),
        informative: dataset.informative(),
        free: campaign.free.clone(),
        best: found.best,
        best_config,
        stop: found.stop,
        sensitivity: sensitivities(&campaign.free, &dataset.targets, &b.history),
        history: b.history.clone(),
        screened: b.screened.clone(),
        lab_scatter: met::lab_scatter(dataset),
        compression,
        tie,
        validation,
        simulations,
        replayed,
        ahead,
        wall_s,
        phases: Phases {
            tie_s,
            search_s: searched_s - tie_s,
            after_s: wall_s - searched_s,
            run_s: b.run_s,
        },
        strategy: campaign.strategy,
        acquisition: (campaign.strategy == Strategy::Surrogate).then(|| campaign.acquisition()),
        region: found.region,
    })
}
