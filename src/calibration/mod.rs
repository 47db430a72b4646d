//! The calibration driver: argmin's Nelder-Mead over the free bond parameters, in normalised
//! bounded coordinates, against the named target ranges of a lab dataset, noise-aware.
//!
//! Pipeline: `Campaign` (TOML) + `Dataset` → `objective::Objective` (argmin `CostFunction`
//! over u ∈ [0, 1]^n) → each candidate runs the tests its targets need (`simulator`) on the
//! same k seeds in parallel (common random numbers), results cached in the `ledger` → cost
//! from the seed means → `search` with its stopping rules → `validation` on held-out seeds
//! and sensitivities → `Outcome` → `report`; `job` is the whole command, shared by
//! `calibrate` and `batch` (many datasets, in shards, against a baseline).

pub mod batch;
pub mod campaign;
pub mod job;
pub mod ledger;
pub mod objective;
pub mod report;
pub mod search;
pub mod simulator;
pub mod validation;

use crate::error::Result;
use crate::io::config::Config;
use crate::io::lab::{Dataset, Targets};
use crate::protocols::measure::Measure;
pub use campaign::{default_free, Campaign, FreeParam, Key, Scale, Weights};
use ledger::Ledger;
pub use objective::{score, Book, Evaluation, Objective};
pub use search::{search, StopReason};
pub use simulator::{simulator, watched, RunSummary, Simulator, Watch};
use std::sync::{Arc, Mutex};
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
    /// Simulations of the search, every seed counted.
    pub simulations: usize,
    /// Of the search's simulations, those read back from the ledger instead of run.
    pub replayed: usize,
    /// Wall time [s].
    pub wall_s: f64,
}

impl Outcome {
    /// Every target met beyond the seed spread, on the search and the held-out seeds.
    pub fn meets(&self) -> bool {
        self.best.meets && self.validation.meets_targets
    }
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
        informative: dataset.informative(),
        free: campaign.free.clone(),
        best: found.best,
        best_config,
        stop: found.stop,
        sensitivity: sensitivities(&campaign.free, &dataset.targets, &b.history),
        history: b.history.clone(),
        validation,
        simulations,
        replayed,
        wall_s: t0.elapsed().as_secs_f64(),
    })
}
