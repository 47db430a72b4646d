//! One calibration as a command, shared by `calibrate` and `batch`: the dataset and its
//! campaign in, the search run against the ledger in the output folder, the best set rerun
//! for its curve, every report written.

use super::campaign::Campaign;
use super::ledger::Ledger;
use super::objective::Evaluation;
use super::simulator::{watched, Watch};
use super::{calibrate, report, Outcome};
use crate::error::Result;
use crate::io::config::Config;
use crate::io::lab::Dataset;
use crate::model::Model;
use crate::protocols::brazil;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Trial 3 of the study, the default template, built into the binary.
const TRIAL3: &str = include_str!("../../calibration/trials/trial3.toml");

/// Where the built-in template is documented to come from.
pub const TRIAL3_PATH: &str = "calibration/trials/trial3.toml";

/// The study's trial 3, the default template.
pub fn trial3() -> Result<Config> {
    Config::from_toml(TRIAL3, Path::new(TRIAL3_PATH))
}

/// The default campaign and its template: trial 3, the five study parameters and SFP free.
pub fn default_campaign() -> Result<(Campaign, Config)> {
    Ok((Campaign::default_for(PathBuf::from(TRIAL3_PATH)), trial3()?))
}

/// The campaign at `path`, or the default one for `dataset`, with PBS free where Poisson's
/// ratio is a target ([`Campaign::for_targets`]).
pub fn campaign(path: Option<&Path>, dataset: &Dataset) -> Result<(Campaign, Config)> {
    match path {
        Some(p) => Campaign::load(p),
        None => {
            let (c, template) = default_campaign()?;
            Ok((c.for_targets(&dataset.targets), template))
        }
    }
}

/// The ledger of a calibration written to `out`.
pub fn ledger_path(out: &Path) -> PathBuf {
    out.join("ledger.jsonl")
}

/// What a calibration job reports as it goes.
#[derive(Clone)]
pub struct Hooks {
    /// Platen travel of the runs in flight.
    pub watch: Watch,
    /// Each finished candidate.
    pub on_eval: Arc<dyn Fn(&Evaluation) + Send + Sync>,
}

impl Hooks {
    /// Reports nothing.
    pub fn silent() -> Hooks {
        Hooks {
            watch: Arc::new(|_, _| {}),
            on_eval: Arc::new(|_| {}),
        }
    }
}

/// Calibrates `dataset` with `campaign` and its `template` (from [`campaign`]), keeping its
/// ledger in `out` (replayed with `resume`) and writing every report there.
pub fn run(
    dataset: &Dataset,
    campaign: &Campaign,
    template: &Config,
    out: &Path,
    resume: bool,
    hooks: &Hooks,
) -> Result<Outcome> {
    let ledger = Ledger::open(&ledger_path(out), resume)?;
    let outcome = calibrate(
        dataset,
        campaign,
        template,
        watched(hooks.watch.clone()),
        ledger,
        hooks.on_eval.clone(),
    )?;
    let best_run = brazil::run(&Model::from_config(&outcome.best_config)?, |_| {}).ok();
    report::write(out, &outcome, best_run.as_ref().map(|r| &r.0))?;
    Ok(outcome)
}
