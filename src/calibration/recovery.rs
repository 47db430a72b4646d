//! The recovery study: rocks made by bpmcal itself, at parameter sets drawn over a campaign's
//! bounds (a Latin hypercube), with targets from their own seeds and bands as narrow,
//! relative to their centres, as a reference dataset's; each is then calibrated from the
//! campaign's start, as a user's rock would be. A target that bpmcal made is reachable in its
//! means by construction; the met rule also asks the interval of the mean to fit in the band,
//! which a rock that scatters too much from one packing to the next cannot do even at its
//! hidden set. So the hidden set is judged on the held-out seeds too: a rock whose hidden set
//! meets there and whose calibration does not is the search's failure.

use super::campaign::Campaign;
use super::ledger::Ledger;
use super::objective::{decide, score};
use super::search::latin_hypercube;
use super::{calibrate, report, Outcome, RunSummary, Simulator, Weights};
use crate::error::{Error, Result};
use crate::io::config::Config;
use crate::io::files::write_atomic;
use crate::io::lab::{Dataset, Source, Target, Targets};
use crate::math::mean_sd;
use crate::measure::Test;
use crate::protocols::failure::FailureMode;
use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::Path;
use std::sync::Arc;

/// The seeds a rock's targets are made on: apart from the search's and the held-out ones.
pub const TRUTH_SEEDS: [u64; 6] = [201, 202, 203, 204, 205, 206];

/// One made rock and what its calibration found.
pub struct Rock {
    /// The hidden parameter set, in campaign order.
    pub truth: Vec<f64>,
    /// Its targets.
    pub targets: Targets,
    /// The hidden set meets its own targets on the campaign's held-out seeds.
    pub truth_meets: bool,
    /// The calibration.
    pub outcome: Outcome,
}

/// The targets of `truth` on [`TRUTH_SEEDS`]: each of the reference's ranges centred on the
/// seeds' mean with the reference's relative half-width, and their most frequent mode if the
/// reference has a mode target.
fn targets_of(truth: &Config, reference: &Targets, simulator: &Simulator) -> Result<Targets> {
    let runs = brazil_runs(truth, &TRUTH_SEEDS, simulator);
    if let Some(e) = runs.iter().find_map(|r| r.error.clone()) {
        return Err(Error::invalid(
            "recovery",
            format!("a truth run failed: {e}"),
        ));
    }
    let ranges = reference
        .ranges
        .iter()
        .filter(|t| t.measure.test() == Test::Brazil)
        .map(|t| {
            let v: Vec<f64> = runs.iter().filter_map(|r| r.get(t.measure)).collect();
            let m = mean_sd(&v).0;
            let h = m * t.half() / t.centre();
            Target {
                measure: t.measure,
                range: [m - h, m + h],
                source: Source::Targets,
            }
        })
        .collect();
    Ok(Targets {
        ranges,
        failure_mode: reference
            .failure_mode
            .and_then(|_| FailureMode::most_frequent(runs.iter().map(|r| r.failure_mode))),
    })
}

/// The Brazilian test of `config` on each of `seeds`, in parallel.
fn brazil_runs(config: &Config, seeds: &[u64], simulator: &Simulator) -> Vec<RunSummary> {
    seeds
        .par_iter()
        .map(|&s| {
            let mut c = config.clone();
            c.seed = s;
            simulator(&c, &[Test::Brazil])
        })
        .collect()
}

/// Whether `config` meets `targets` on the held-out seeds of `campaign` by the met rule of
/// its best set ([`score`], with more held-out seeds while undecided).
fn meets_on(
    config: &Config,
    targets: &Targets,
    campaign: &Campaign,
    simulator: &Simulator,
) -> Result<bool> {
    let runs = brazil_runs(config, &campaign.validation_seeds, simulator);
    let (runs, _) = decide(runs, &campaign.more_validation_seeds(), targets, |s| {
        Ok(brazil_runs(config, s, simulator))
    })?;
    Ok(score(&runs, targets, &Weights::default()).2)
}

/// Makes `rocks` rocks over `campaign`'s bounds (design seed `seed`) with the bands of
/// `reference`, and calibrates each from `template` with `campaign`, its hidden set
/// (`truth.toml`), outputs and ledger in `out/rock_<k>` (`resume` replays the ledgers).
#[allow(clippy::too_many_arguments)]
pub fn run(
    reference: &Dataset,
    campaign: &Campaign,
    template: &Config,
    rocks: usize,
    seed: u64,
    simulator: Simulator,
    out: &Path,
    resume: bool,
    on_rock: &dyn Fn(usize, &Rock),
) -> Result<Vec<Rock>> {
    let design = latin_hypercube(rocks, campaign.free.len(), seed);
    let mut done = Vec::new();
    for (k, u) in design.iter().enumerate() {
        let mut truth = template.clone();
        for (f, &x) in campaign.free.iter().zip(u) {
            f.key.set(&mut truth, f.value(x));
        }
        let targets = targets_of(&truth, &reference.targets, &simulator)?;
        let truth_meets = meets_on(&truth, &targets, campaign, &simulator)?;
        let dataset = Dataset {
            name: format!("rock_{}", k + 1),
            dir: out.join(format!("rock_{}", k + 1)),
            material: Default::default(),
            targets: targets.clone(),
            specimens: Vec::new(),
            tests: reference.tests.clone(),
        };
        std::fs::create_dir_all(&dataset.dir).map_err(|e| Error::io(&dataset.dir, e))?;
        write_atomic(
            &dataset.dir.join("truth.toml"),
            format!("# the hidden set of {}\n{}", dataset.name, truth.to_toml()).as_bytes(),
        )?;
        let ledger = Ledger::open(&dataset.dir.join("ledger.jsonl"), resume)?;
        let outcome = calibrate(
            &dataset,
            campaign,
            template,
            simulator.clone(),
            ledger,
            Arc::new(|_| {}),
        )?;
        report::write(&dataset.dir, &outcome, None)?;
        let rock = Rock {
            truth: campaign.free.iter().map(|f| f.key.get(&truth)).collect(),
            targets,
            truth_meets,
            outcome,
        };
        on_rock(k, &rock);
        done.push(rock);
    }
    write_atomic(&out.join("recovery.md"), table(campaign, &done).as_bytes())?;
    Ok(done)
}

/// The study's table: per rock its hidden set, targets, and what the calibration found.
pub fn table(campaign: &Campaign, rocks: &[Rock]) -> String {
    let fields: Vec<&str> = campaign.free.iter().map(|f| f.key.field()).collect();
    let mut s = format!(
        "| rock | hidden {} | targets | hidden set met on the held-out seeds | met | simulations | wall (s) | found {} | held-out means |\n|---|---|---|---|---|---|---|---|---|\n",
        fields.join(", "),
        fields.join(", ")
    );
    let show = |p: &[f64]| {
        p.iter()
            .map(|x| format!("{x:.3}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    for (k, r) in rocks.iter().enumerate() {
        let o = &r.outcome;
        let targets: Vec<String> = r
            .targets
            .ranges
            .iter()
            .map(|t| {
                format!(
                    "{}-{}",
                    t.measure.show(t.range[0]),
                    t.measure.show(t.range[1])
                )
            })
            .chain(r.targets.failure_mode.map(|m| m.label().to_string()))
            .collect();
        let held: Vec<String> = r
            .targets
            .ranges
            .iter()
            .map(|t| o.validation.stat(t.measure))
            .zip(&r.targets.ranges)
            .map(|((m, _), t)| t.measure.show(m))
            .collect();
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {:.0} | {} | {} |",
            k + 1,
            show(&r.truth),
            targets.join("; "),
            if r.truth_meets { "yes" } else { "no" },
            if o.meets() { "yes" } else { "no" },
            o.simulations,
            o.wall_s,
            show(&o.best.params),
            held.join(", ")
        );
    }
    let met = rocks.iter().filter(|r| r.outcome.meets()).count();
    let fair: Vec<&Rock> = rocks.iter().filter(|r| r.truth_meets).collect();
    let _ = writeln!(
        s,
        "\n{met} of {} rocks met on their held-out seeds. The hidden set itself meets its targets there for {} of them, and the calibration met {} of those; a rock whose hidden set does not meet scatters too much for the met rule at this `max_seeds`.",
        rocks.len(),
        fair.len(),
        fair.iter().filter(|r| r.outcome.meets()).count()
    );
    s
}
