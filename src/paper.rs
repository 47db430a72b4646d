//! The study's four trials (its Tables 2 and 3) and the identification of the readings the
//! LS-DYNA field help leaves open.
//!
//! `trials` runs the four trial configs on seeds 1..=N. `readings` enumerates every
//! combination of the open readings of an axes file (`calibration/readings.toml`: a config key
//! and the values it may take, the manual-literal one first) and ranks the combinations on
//! trials 2 and 3 only; the best few are then run on trials 1 and 4, which are predictions.
//! A combination is accepted as a preset only if, with no continuous factor fitted, every
//! trial's mean strength lies within ±15 % of Table 3, every displacement at peak within
//! ±25 %, every trial's most frequent mode is central or central-multiple, and trial 2 is the
//! strongest and trial 4 the weakest.

use crate::error::{Error, Result};
use crate::io::config::Config;
use crate::math::mean_sd;
use crate::model::Model;
use crate::protocols::brazil::{self, Measurements};
use crate::protocols::failure::FailureMode;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// One trial of the study: its config and its Table 3 results.
#[derive(Clone, Debug)]
pub struct Trial {
    /// `trial1` .. `trial4`.
    pub name: &'static str,
    /// Its config (Table 2).
    pub config: Config,
    /// Table 3 tensile strength [MPa].
    pub strength_mpa: f64,
    /// Table 3 displacement at peak [mm].
    pub displacement_mm: f64,
}

/// The trials' configs as shipped, built into the binary; Table 3's figures.
const TRIALS: [(&str, &str, f64, f64); 4] = [
    (
        "trial1",
        include_str!("../calibration/trials/trial1.toml"),
        10.66,
        0.92,
    ),
    (
        "trial2",
        include_str!("../calibration/trials/trial2.toml"),
        12.05,
        0.88,
    ),
    (
        "trial3",
        include_str!("../calibration/trials/trial3.toml"),
        10.01,
        1.18,
    ),
    (
        "trial4",
        include_str!("../calibration/trials/trial4.toml"),
        9.33,
        0.84,
    ),
];

/// The trials used to choose a reading; the others are predictions.
pub const SELECTION: [&str; 2] = ["trial2", "trial3"];

/// The study's lab ranges (Table 3) and the failure mode it observed.
pub const LAB_STRENGTH_MPA: [f64; 2] = [8.71, 10.42];
/// Displacement at peak, the study's "maximum tensile strain" [mm].
pub const LAB_DISPLACEMENT_MM: [f64; 2] = [0.95, 1.18];
/// The lab's failure mode.
pub const LAB_MODE: &str = "central multiple";

/// The four trials as the study gives them: the copies of `calibration/trials/` built into the
/// binary, so that `paper` runs the same trials from any working directory.
pub fn trials() -> Result<Vec<Trial>> {
    TRIALS
        .iter()
        .map(|&(name, text, strength_mpa, displacement_mm)| {
            let path = PathBuf::from(format!("calibration/trials/{name}.toml"));
            let config = Config::from_toml(text, &path)?;
            Model::from_config(&config).map_err(|e| e.in_file(&path))?;
            Ok(Trial {
                name,
                config,
                strength_mpa,
                displacement_mm,
            })
        })
        .collect()
}

/// What one trial gave over its seeds.
#[derive(Clone, Debug, Serialize)]
pub struct Outcome {
    /// Trial name.
    pub name: String,
    /// Table 3 strength and displacement at peak [MPa, mm].
    pub study: (f64, f64),
    /// Mean and standard deviation of the strength over seeds [MPa].
    pub strength_mpa: (f64, f64),
    /// Mean and standard deviation of the displacement at peak [mm].
    pub displacement_mm: (f64, f64),
    /// Each seed's failure mode.
    pub modes: Vec<FailureMode>,
    /// Bonds per particle (first seed).
    pub coordination: f64,
    /// Runs that failed, with their reasons.
    pub errors: Vec<String>,
    /// Load curve of the first seed (displacement [mm], stress [MPa]).
    #[serde(skip)]
    pub curve: Vec<(f64, f64)>,
}

impl Outcome {
    /// Summarises the runs of `trial`.
    pub fn of(trial: &Trial, runs: &[&Result<Measurements>]) -> Outcome {
        let ok: Vec<&Measurements> = runs.iter().filter_map(|r| r.as_ref().ok()).collect();
        let pick =
            |f: fn(&Measurements) -> f64| mean_sd(&ok.iter().map(|m| f(m)).collect::<Vec<_>>());
        Outcome {
            name: trial.name.to_string(),
            study: (trial.strength_mpa, trial.displacement_mm),
            strength_mpa: pick(Measurements::tensile_strength_mpa),
            displacement_mm: pick(Measurements::peak_displacement_mm),
            modes: ok.iter().map(|m| m.failure.mode).collect(),
            coordination: ok.first().map_or(0.0, |m| m.coordination),
            errors: runs
                .iter()
                .filter_map(|r| r.as_ref().err().map(|e| e.to_string()))
                .collect(),
            curve: ok
                .first()
                .map_or(Vec::new(), |m| crate::results::brazil::curve_points(m)),
        }
    }

    /// The most frequent mode.
    pub fn mode(&self) -> FailureMode {
        FailureMode::most_frequent(self.modes.iter().copied()).unwrap_or(FailureMode::None)
    }

    /// Relative errors of the mean strength and displacement against Table 3.
    pub fn errors_rel(&self) -> (f64, f64) {
        (
            self.strength_mpa.0 / self.study.0 - 1.0,
            self.displacement_mm.0 / self.study.1 - 1.0,
        )
    }

    /// Within ±15 % in strength, ±25 % in displacement, with a central mode most frequent.
    pub fn meets(&self) -> bool {
        let (s, d) = self.errors_rel();
        self.errors.is_empty() && s.abs() <= 0.15 && d.abs() <= 0.25 && self.mode().is_central()
    }

    /// Distance to Table 3 in units of the tolerances, plus 1 for a mode that is not central.
    pub fn distance(&self) -> f64 {
        let (s, d) = self.errors_rel();
        let mode = if self.mode().is_central() { 0.0 } else { 1.0 };
        let failed = if self.errors.is_empty() { 0.0 } else { 10.0 };
        (s / 0.15).powi(2) + (d / 0.25).powi(2) + mode + failed
    }
}

/// Runs `trials` under `reading` on seeds 1..=`seeds`.
pub fn run_trials(
    trials: &[Trial],
    reading: &Reading,
    seeds: u64,
    done: &(dyn Fn() + Sync),
) -> Result<Vec<Outcome>> {
    let mut jobs = Vec::new();
    for t in trials {
        let c = reading.apply(&t.config)?;
        for seed in 1..=seeds.max(1) {
            jobs.push((t.name, Config { seed, ..c.clone() }));
        }
    }
    let configs: Vec<&Config> = jobs.iter().map(|(_, c)| c).collect();
    let results = brazil::run_configs(&configs, done);
    Ok(trials
        .iter()
        .map(|t| {
            let runs: Vec<&Result<Measurements>> = jobs
                .iter()
                .zip(&results)
                .filter(|((n, _), _)| *n == t.name)
                .map(|(_, r)| r)
                .collect();
            Outcome::of(t, &runs)
        })
        .collect())
}

/// The trials beside Table 3, as markdown.
pub fn table(outcomes: &[Outcome]) -> String {
    let mut s = String::from(
        "| trial | study strength (MPa) | bpmcal strength (MPa, mean ± sd) | study disp. at peak (mm) | bpmcal disp. at peak (mm) | bpmcal modes | bonds/particle |\n|---|---|---|---|---|---|---|\n",
    );
    for o in outcomes {
        let modes: Vec<&str> = o.modes.iter().map(|m| m.label()).collect();
        s.push_str(&format!(
            "| {} | {} | {:.2} ± {:.2} | {} | {:.3} ± {:.3} | {} | {:.2} |\n",
            o.name,
            o.study.0,
            o.strength_mpa.0,
            o.strength_mpa.1,
            o.study.1,
            o.displacement_mm.0,
            o.displacement_mm.1,
            modes.join(", "),
            o.coordination
        ));
        for e in &o.errors {
            s.push_str(&format!("|  | run failed: {e} | | | | | |\n"));
        }
    }
    s
}

/// One open reading: a config key (`section.field`) and the values it may take, the
/// manual-literal one first.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Axis {
    /// Config key, e.g. `bond.maxgap_rule`.
    pub key: String,
    /// Its values.
    pub values: Vec<toml::Value>,
}

/// The axes file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Axes {
    axis: Vec<Axis>,
}

/// Reads an axes file; every value of every axis must make a valid config of trial 3.
pub fn axes(path: &Path, trials: &[Trial]) -> Result<Vec<Axis>> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let a: Axes =
        toml::from_str(&text).map_err(|e| Error::invalid("axes", e.to_string()).in_file(path))?;
    if a.axis.iter().any(|x| x.values.is_empty()) {
        return Err(
            Error::invalid("axis.values", "every axis needs at least one value").in_file(path),
        );
    }
    for x in &a.axis {
        for v in &x.values {
            let r = Reading(vec![(x.key.clone(), v.clone())]);
            for t in trials {
                let c = r.apply(&t.config).map_err(|e| e.in_file(path))?;
                Model::from_config(&c).map_err(|e| e.in_file(path))?;
            }
        }
    }
    Ok(a.axis)
}

/// A combination of readings: (key, value) pairs applied over a config.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Reading(pub Vec<(String, toml::Value)>);

impl Reading {
    /// Every combination of the axes' values, the manual-literal one first.
    pub fn all(axes: &[Axis]) -> Vec<Reading> {
        let mut out = vec![Reading::default()];
        for a in axes {
            out = out
                .into_iter()
                .flat_map(|r| {
                    a.values.iter().map(move |v| {
                        let mut r = r.clone();
                        r.0.push((a.key.clone(), v.clone()));
                        r
                    })
                })
                .collect();
        }
        out
    }

    /// `key = value, …`, for tables.
    pub fn label(&self) -> String {
        if self.0.is_empty() {
            return "as configured".into();
        }
        let parts: Vec<String> = self.0.iter().map(|(k, v)| format!("{k} = {v}")).collect();
        parts.join(", ")
    }

    /// `config` with these readings set.
    pub fn apply(&self, config: &Config) -> Result<Config> {
        let mut table: toml::Table = config
            .to_toml()
            .parse()
            .map_err(|e: toml::de::Error| Error::invalid("config", e.to_string()))?;
        for (key, value) in &self.0 {
            let (section, field) = key
                .split_once('.')
                .ok_or_else(|| Error::invalid(key, "must be `section.field`"))?;
            let t = table
                .entry(section)
                .or_insert_with(|| toml::Value::Table(toml::Table::new()))
                .as_table_mut()
                .ok_or_else(|| Error::invalid(key, format!("`{section}` is not a table")))?;
            t.insert(field.to_string(), value.clone());
        }
        let text = toml::to_string(&table).map_err(|e| Error::invalid("config", e.to_string()))?;
        Config::from_toml(&text, Path::new(&self.label()))
    }
}

/// One reading's results: on the selection trials, and on all four if it was confirmed.
#[derive(Clone, Debug, Serialize)]
pub struct Ranked {
    /// The reading.
    pub reading: Reading,
    /// Its label.
    pub label: String,
    /// Sum of the selection trials' distances (`Outcome::distance`).
    pub distance: f64,
    /// The selection trials.
    pub selection: Vec<Outcome>,
    /// All four trials, for the confirmed readings.
    pub all: Option<Vec<Outcome>>,
    /// It meets every acceptance criterion on all four trials.
    pub accepted: bool,
    /// The criteria it misses on all four trials (confirmed readings only).
    pub misses: Vec<String>,
}

/// The acceptance criteria that `all` (the four trials) misses, in words; none when accepted.
pub fn misses(all: &[Outcome]) -> Vec<String> {
    let mut out = Vec::new();
    for o in all {
        let (s, d) = o.errors_rel();
        if !o.errors.is_empty() {
            out.push(format!("{}: {} runs failed", o.name, o.errors.len()));
        }
        if s.abs() > 0.15 {
            out.push(format!("{} strength {:+.0} % (±15 %)", o.name, 100.0 * s));
        }
        if d.abs() > 0.25 {
            out.push(format!(
                "{} displacement {:+.0} % (±25 %)",
                o.name,
                100.0 * d
            ));
        }
        if !o.mode().is_central() {
            out.push(format!("{} mode {}", o.name, o.mode().label()));
        }
    }
    let by = |n: &str| all.iter().find(|o| o.name == n);
    match (by("trial2"), by("trial4")) {
        (Some(t2), Some(t4)) => {
            for o in all {
                if o.strength_mpa.0 > t2.strength_mpa.0 {
                    out.push(format!("{} stronger than trial2", o.name));
                }
                if o.strength_mpa.0 < t4.strength_mpa.0 {
                    out.push(format!("{} weaker than trial4", o.name));
                }
            }
        }
        _ => out.push("trials 2 and 4 are both needed for the order".into()),
    }
    out
}

/// Every criterion on all four trials, the ordering included.
pub fn accepted(all: &[Outcome]) -> bool {
    misses(all).is_empty()
}

/// Simulations `readings` runs: every combination on the selection trials, and the `confirm`
/// nearest on the others, each on `seeds` seeds.
pub fn readings_runs(trials: &[Trial], axes: &[Axis], seeds: u64, confirm: usize) -> u64 {
    let combos = Reading::all(axes).len();
    let chosen = trials
        .iter()
        .filter(|t| SELECTION.contains(&t.name))
        .count();
    let others = trials.len() - chosen;
    ((combos * chosen + confirm.min(combos) * others) as u64) * seeds.max(1)
}

/// Ranks every combination of `axes` on the selection trials, then confirms the `confirm`
/// nearest on all four trials. `done` is called after each simulation.
pub fn readings(
    trials: &[Trial],
    axes: &[Axis],
    seeds: u64,
    confirm: usize,
    done: &(dyn Fn() + Sync),
) -> Result<Vec<Ranked>> {
    let selection: Vec<Trial> = trials
        .iter()
        .filter(|t| SELECTION.contains(&t.name))
        .cloned()
        .collect();
    let mut ranked = Vec::new();
    for reading in Reading::all(axes) {
        let outcomes = run_trials(&selection, &reading, seeds, done)?;
        ranked.push(Ranked {
            label: reading.label(),
            distance: outcomes.iter().map(Outcome::distance).sum(),
            reading,
            selection: outcomes,
            all: None,
            accepted: false,
            misses: Vec::new(),
        });
    }
    ranked.sort_by(|a, b| a.distance.total_cmp(&b.distance));
    let predictions: Vec<Trial> = trials
        .iter()
        .filter(|t| !SELECTION.contains(&t.name))
        .cloned()
        .collect();
    for r in ranked.iter_mut().take(confirm) {
        let mut all = r.selection.clone();
        all.extend(run_trials(&predictions, &r.reading, seeds, done)?);
        all.sort_by(|a, b| a.name.cmp(&b.name));
        r.misses = misses(&all);
        r.accepted = r.misses.is_empty();
        r.all = Some(all);
    }
    Ok(ranked)
}

/// The readings table, nearest first: strength and displacement of trials 2 and 3 against
/// Table 3, their modes, and for the confirmed readings trials 1 and 4 and the verdict.
pub fn readings_table(ranked: &[Ranked], seeds: u64) -> String {
    let cell = |o: &Outcome| {
        format!(
            "{:.2} ± {:.2} ({:+.0} %) | {:.2} ± {:.2} ({:+.0} %) | {}",
            o.strength_mpa.0,
            o.strength_mpa.1,
            100.0 * o.errors_rel().0,
            o.displacement_mm.0,
            o.displacement_mm.1,
            100.0 * o.errors_rel().1,
            o.mode().label()
        )
    };
    let mut s = format!(
        "Readings ranked on trials 2 and 3 ({seeds} seeds; mean ± sd, change against Table 3)\n\n\
         | rank | reading | distance | trial 2 strength (MPa) | disp. (mm) | mode | trial 3 strength (MPa) | disp. (mm) | mode |\n|---|---|---|---|---|---|---|---|---|\n"
    );
    for (k, r) in ranked.iter().enumerate() {
        let cells: Vec<String> = r.selection.iter().map(cell).collect();
        s.push_str(&format!(
            "| {} | {} | {:.1} | {} |\n",
            k + 1,
            r.label,
            r.distance,
            cells.join(" | ")
        ));
    }
    for (k, r) in ranked.iter().enumerate() {
        if let Some(all) = &r.all {
            s.push_str(&format!(
                "\nRank {}: {} — {}\n\n{}",
                k + 1,
                r.label,
                if r.accepted {
                    "meets every criterion on all four trials".to_string()
                } else {
                    format!(
                        "misses: {} (trials 1 and 4 are predictions)",
                        r.misses.join("; ")
                    )
                },
                table(all)
            ));
        }
    }
    s
}

/// The trials' curves (first seed) over the lab's strength and displacement ranges.
pub fn trials_svg(path: &Path, outcomes: &[Outcome]) -> Result<()> {
    let curves: Vec<(String, Vec<(f64, f64)>)> = outcomes
        .iter()
        .map(|o| (format!("{} (seed 1)", o.name), o.curve.clone()))
        .collect();
    crate::io::files::curves_svg(
        path,
        "The study's four trials in bpmcal (seed 1)",
        &curves,
        Some((LAB_STRENGTH_MPA, LAB_DISPLACEMENT_MM)),
    )
}

/// Strength and displacement of trials 2 and 3 over Table 3's, by rank.
pub fn readings_svg(path: &Path, ranked: &[Ranked]) -> Result<()> {
    let mut series = Vec::new();
    for (k, name) in SELECTION.iter().enumerate() {
        let points = |f: &dyn Fn(&Outcome) -> f64| -> Vec<(f64, f64)> {
            ranked
                .iter()
                .enumerate()
                .filter_map(|(i, r)| r.selection.get(k).map(|o| ((i + 1) as f64, f(o))))
                .collect()
        };
        series.push((
            format!("{name} strength / study"),
            points(&|o| o.strength_mpa.0 / o.study.0),
        ));
        series.push((
            format!("{name} disp. at peak / study"),
            points(&|o| o.displacement_mm.0 / o.study.1),
        ));
    }
    crate::io::files::xy_svg(
        path,
        "Readings ranked on trials 2 and 3 (1 = Table 3)",
        ("rank", "bpmcal / study"),
        &series,
        true,
    )
}
