//! The recovery study: rocks made by bpmcal itself, at parameter sets drawn over a campaign's
//! bounds (uniformly, in the normalised coordinates of each bound), with targets from their own seeds and bands as narrow,
//! relative to their centres, as a reference dataset's; each is then calibrated from the
//! campaign's start, as a user's rock would be.
//!
//! A target that bpmcal made is reachable in its means by construction, but the met rule asks
//! more: the interval of the seed mean must fit in the band, on the search seeds and again on
//! the held-out ones. So a draw becomes a rock of the study only when it is one a calibration
//! could meet, and the study says why each other draw was passed over:
//! 1. it splits as a valid Brazilian test does: its most frequent mode has a central crack;
//! 2. its scatter on the target seeds lets the band hold an interval at `max_seeds` seeds;
//! 3. the hidden set itself meets its targets as the calibration judges a set: on the search
//!    seeds (more added while undecided), then on the held-out seeds.
//!
//! A rock whose calibration then does not meet is the search's failure.

use super::campaign::Campaign;
use super::ledger::{self, Ledger};
use super::met::t95;
use super::objective::{decide, score};
use super::{calibrate, report, Outcome, RunSummary, Simulator, Weights};
use crate::error::{Error, Result};
use crate::io::config::Config;
use crate::io::files::write_atomic;
use crate::io::lab::{Dataset, Source, Target, Targets};
use crate::math::mean_sd;
use crate::measure::{Measure, Test};
use crate::protocols::failure::FailureMode;
use crate::rng::Rng;
use rayon::prelude::*;
use std::fmt::Write as _;
use std::path::Path;
use std::sync::{Arc, Mutex};

/// The seeds a rock's targets are made on: apart from the search's and the held-out ones.
pub const TRUTH_SEEDS: [u64; 6] = [201, 202, 203, 204, 205, 206];

/// How many rocks, from how many draws at most, on which seed.
#[derive(Clone, Copy, Debug)]
pub struct Plan {
    /// Rocks to calibrate.
    pub rocks: usize,
    /// Draws at most, taken in order until `rocks` are rocks of the study.
    pub draws: usize,
    /// Seed of the draws.
    pub seed: u64,
    /// Find the rocks and do not calibrate them (a later run with `resume` does, on the
    /// screening replayed).
    pub screen_only: bool,
}

/// Why a draw is no rock of the study.
#[derive(Clone, Debug, PartialEq)]
pub enum Passed {
    /// A run of the hidden set failed.
    Failed(String),
    /// Its most frequent mode on the target seeds has no central crack.
    NotSplit(Option<FailureMode>),
    /// Its seed sd on the target seeds makes the interval at `max_seeds` seeds wider than the
    /// band: (measure, interval half-width, band half-width).
    Scatters(Measure, f64, f64),
    /// The hidden set does not meet its targets on these seeds.
    HiddenMisses(&'static str),
}

impl Passed {
    /// What the table says.
    pub fn show(&self) -> String {
        match self {
            Passed::Failed(e) => format!("a run failed: {e}"),
            Passed::NotSplit(m) => format!(
                "does not split centrally (mode {})",
                m.map_or("none", |m| m.label())
            ),
            Passed::Scatters(m, w, h) => format!(
                "scatters: {} interval ±{} against a band of ±{}",
                m.label(),
                m.show(*w),
                m.show(*h)
            ),
            Passed::HiddenMisses(seeds) => format!("its hidden set misses on the {seeds}"),
        }
    }
}

/// One draw: its hidden set, its targets where they were made, and why it was
/// passed over, if it was.
pub struct Draw {
    /// The hidden parameter set, in campaign order.
    pub truth: Vec<f64>,
    /// Its targets, made on [`TRUTH_SEEDS`].
    pub targets: Option<Targets>,
    /// Why it is no rock of the study.
    pub passed: Option<Passed>,
}

/// One rock of the study and what its calibration found.
pub struct Rock {
    /// The hidden parameter set, in campaign order.
    pub truth: Vec<f64>,
    /// Its targets.
    pub targets: Targets,
    /// The calibration.
    pub outcome: Outcome,
}

/// What the study did: every draw looked at, and the rocks calibrated.
pub struct Study {
    /// The draws in order, up to the last one needed.
    pub draws: Vec<Draw>,
    /// The rocks (the draws passed over by nothing), calibrated.
    pub rocks: Vec<Rock>,
}

impl Study {
    /// The rocks found among the draws, calibrated or not.
    pub fn found(&self) -> usize {
        self.draws.iter().filter(|d| d.passed.is_none()).count()
    }
}

/// The Brazilian tests of `config` on `seeds` in parallel, replayed from `ledger` where done.
fn brazil_runs(
    config: &Config,
    seeds: &[u64],
    simulator: &Simulator,
    ledger: &Mutex<Ledger>,
) -> Result<Vec<RunSummary>> {
    seeds
        .par_iter()
        .map(|&s| {
            let mut c = config.clone();
            c.seed = s;
            let key = ledger::key(&c.to_toml(), &[Test::Brazil]);
            if let Some(r) = ledger.lock().expect("ledger").get(&key) {
                return Ok(r.clone());
            }
            let r = simulator(&c, &[Test::Brazil]);
            ledger.lock().expect("ledger").record(&key, s, &[], &r)?;
            Ok(r)
        })
        .collect()
}

/// The targets of `runs`: each of the reference's Brazilian ranges centred on the runs' mean
/// with the reference's relative half-width, and their most frequent mode if the reference
/// has a mode target.
fn targets_of(runs: &[RunSummary], reference: &Targets) -> Targets {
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
    Targets {
        ranges,
        failure_mode: reference
            .failure_mode
            .and_then(|_| FailureMode::most_frequent(runs.iter().map(|r| r.failure_mode))),
    }
}

/// Why the runs of a hidden set on [`TRUTH_SEEDS`] make no rock whose interval can fit at
/// `n` seeds, if they do not: a failed run, no central split, or a range whose interval at
/// the runs' sd is wider than its band.
pub fn screen(runs: &[RunSummary], targets: &Targets, n: usize) -> Option<Passed> {
    if let Some(e) = runs.iter().find_map(|r| r.error.clone()) {
        return Some(Passed::Failed(e));
    }
    let mode = FailureMode::most_frequent(runs.iter().map(|r| r.failure_mode));
    if !mode.is_some_and(FailureMode::is_central) {
        return Some(Passed::NotSplit(mode));
    }
    targets.ranges.iter().find_map(|t| {
        let v: Vec<f64> = runs.iter().filter_map(|r| r.get(t.measure)).collect();
        let w = t95(n.saturating_sub(1)) * mean_sd(&v).1 / (n as f64).sqrt();
        (w >= t.half()).then_some(Passed::Scatters(t.measure, w, t.half()))
    })
}

/// Whether `config` meets `targets` on `seeds`, with `more` added while undecided, by the
/// met rule ([`score`]).
fn meets_on(
    config: &Config,
    targets: &Targets,
    seeds: &[u64],
    more: &[u64],
    simulator: &Simulator,
    ledger: &Mutex<Ledger>,
) -> Result<bool> {
    let runs = brazil_runs(config, seeds, simulator, ledger)?;
    let (runs, _) = decide(runs, more, targets, |s, _| {
        brazil_runs(config, s, simulator, ledger)
    })?;
    Ok(score(&runs, targets, &Weights::default()).2)
}

/// Looks at the draws of `plan` over `campaign`'s bounds in order (a stream: more draws keep
/// the first ones), with the bands of
/// `reference`, until `plan.rocks` are rocks of the study, and calibrates each from
/// `template` with `campaign`: its hidden set (`truth.toml`), outputs and ledger in
/// `out/rock_<k>`, the screening runs in `out/screen.jsonl` (`resume` replays the ledgers).
#[allow(clippy::too_many_arguments)]
pub fn run(
    reference: &Dataset,
    campaign: &Campaign,
    template: &Config,
    plan: Plan,
    simulator: Simulator,
    out: &Path,
    resume: bool,
    on_draw: &dyn Fn(usize, &Draw, Option<&Rock>),
) -> Result<Study> {
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
    let screening = Mutex::new(Ledger::open(&out.join("screen.jsonl"), resume)?);
    let mut rng = Rng::new(plan.seed);
    let design: Vec<Vec<f64>> = (0..plan.draws)
        .map(|_| campaign.free.iter().map(|_| rng.uniform()).collect())
        .collect();
    let mut study = Study {
        draws: Vec::new(),
        rocks: Vec::new(),
    };
    for (k, u) in design.iter().enumerate() {
        if study.found() == plan.rocks {
            break;
        }
        let mut truth = template.clone();
        for (f, &x) in campaign.free.iter().zip(u) {
            f.key.set(&mut truth, f.value(x));
        }
        let runs = brazil_runs(&truth, &TRUTH_SEEDS, &simulator, &screening)?;
        let targets = targets_of(&runs, &reference.targets);
        let mut passed = screen(&runs, &targets, campaign.max_seeds);
        // The hidden set judged as the calibration judges a set: search seeds, then held out.
        let judged = [
            ("search seeds", &campaign.seeds, campaign.more_seeds()),
            (
                "held-out seeds",
                &campaign.validation_seeds,
                campaign.more_validation_seeds(),
            ),
        ];
        for (which, seeds, more) in judged {
            if passed.is_none()
                && !meets_on(&truth, &targets, seeds, &more, &simulator, &screening)?
            {
                passed = Some(Passed::HiddenMisses(which));
            }
        }
        let draw = Draw {
            truth: campaign.free.iter().map(|f| f.key.get(&truth)).collect(),
            targets: passed
                .as_ref()
                .is_none_or(|p| !matches!(p, Passed::Failed(_)))
                .then(|| targets.clone()),
            passed,
        };
        let rock = if draw.passed.is_none() && !plan.screen_only {
            // Rocks are numbered in the order found, calibrated or not.
            Some(calibrate_rock(
                study.found() + 1,
                &truth,
                &draw,
                targets,
                reference,
                campaign,
                template,
                &simulator,
                out,
                resume,
            )?)
        } else {
            None
        };
        on_draw(k, &draw, rock.as_ref());
        study.draws.push(draw);
        study.rocks.extend(rock);
    }
    write_atomic(&out.join("recovery.md"), table(campaign, &study).as_bytes())?;
    Ok(study)
}

/// Calibrates rock `n` (hidden set `truth`) as a user's dataset in `out/rock_<n>`.
#[allow(clippy::too_many_arguments)]
fn calibrate_rock(
    n: usize,
    truth: &Config,
    draw: &Draw,
    targets: Targets,
    reference: &Dataset,
    campaign: &Campaign,
    template: &Config,
    simulator: &Simulator,
    out: &Path,
    resume: bool,
) -> Result<Rock> {
    let dataset = Dataset {
        name: format!("rock_{n}"),
        dir: out.join(format!("rock_{n}")),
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
    Ok(Rock {
        truth: draw.truth.clone(),
        targets,
        outcome,
    })
}

/// The study's tables: every draw looked at and why it was passed over, then per rock its
/// hidden set, targets, and what the calibration found.
pub fn table(campaign: &Campaign, study: &Study) -> String {
    let fields: Vec<&str> = campaign.free.iter().map(|f| f.key.field()).collect();
    let show = |p: &[f64]| {
        p.iter()
            .map(|x| format!("{x:.3}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let bands = |t: &Targets| -> String {
        t.ranges
            .iter()
            .map(|t| {
                format!(
                    "{}-{}",
                    t.measure.show(t.range[0]),
                    t.measure.show(t.range[1])
                )
            })
            .chain(t.failure_mode.map(|m| m.label().to_string()))
            .collect::<Vec<_>>()
            .join("; ")
    };
    let mut s = format!(
        "| draw | hidden {} | targets (seeds 201-206) | rock of the study |\n|---|---|---|---|\n",
        fields.join(", ")
    );
    let mut n = 0;
    for (k, d) in study.draws.iter().enumerate() {
        let verdict = match &d.passed {
            Some(p) => format!("no: {}", p.show()),
            None => {
                n += 1;
                format!("rock {n}")
            }
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} |",
            k + 1,
            show(&d.truth),
            d.targets.as_ref().map_or(String::new(), bands),
            verdict
        );
    }
    let _ = write!(
        s,
        "\n| rock | met | simulations | wall (s) | found {} | held-out means | hidden set within the region's 5-95 % spread |\n|---|---|---|---|---|---|---|\n",
        fields.join(", ")
    );
    for (k, r) in study.rocks.iter().enumerate() {
        let o = &r.outcome;
        let held: Vec<String> = r
            .targets
            .ranges
            .iter()
            .map(|t| t.measure.show(o.validation.stat(t.measure).0))
            .collect();
        let within = match o.region.as_ref().map(|g| g.spans(&r.truth)) {
            None => "no region (steps)".to_string(),
            Some(None) => "no set accepted".to_string(),
            Some(Some(yes)) => if yes { "yes" } else { "no" }.to_string(),
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} | {:.0} | {} | {} | {within} |",
            k + 1,
            if o.meets() { "yes" } else { "no" },
            o.simulations,
            o.wall_s,
            show(&o.best.params),
            held.join(", ")
        );
    }
    let met = study.rocks.iter().filter(|r| r.outcome.meets()).count();
    let uncalibrated = study.found() - study.rocks.len();
    let _ = writeln!(
        s,
        "\n{met} of {} rocks met on their held-out seeds{}; draws looked at: {}. A draw is a rock of the study when it splits centrally, scatters little enough for its bands at `max_seeds` = {} and its hidden set meets its targets on the search and the held-out seeds.",
        study.rocks.len(),
        if uncalibrated > 0 {
            format!(" ({uncalibrated} more found, not calibrated)")
        } else {
            String::new()
        },
        study.draws.len(),
        campaign.max_seeds
    );
    s
}
