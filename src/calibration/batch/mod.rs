//! Many datasets, one summary: every dataset folder under a root calibrated with its paired
//! campaign, in deterministic shards that scheduler tasks (Slurm array, CI matrix) share out,
//! merged back into one summary and compared with a stored baseline.
//!
//! Pairing: dataset `ROOT/<rock>/` (a folder with `dataset.toml`) uses campaign
//! `CAMPAIGNS/<rock>.toml` when it exists, else the built-in default. Shards: `<rock>` belongs
//! to shard K of N when FNV-1a(`<rock>`) mod N = K − 1, so a dataset's shard never depends on
//! which other datasets exist.

use super::job::{self, Hooks};
use super::ledger::fnv1a;
use super::Outcome;
use crate::error::{Error, Result};
use crate::io::files::{write_atomic, write_json_atomic};
use crate::io::lab::Dataset;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// A share K of N of the datasets (1 ≤ K ≤ N).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// This shard, from 1.
    pub k: usize,
    /// Number of shards.
    pub n: usize,
}

impl Shard {
    /// All datasets in one shard.
    pub const ALL: Shard = Shard { k: 1, n: 1 };

    /// Reads `K/N`.
    pub fn parse(s: &str) -> Result<Shard> {
        let bad = || {
            Error::invalid(
                "--shard",
                format!("must be K/N with 1 <= K <= N (e.g. 2/4), got {s:?}"),
            )
        };
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let (k, n): (usize, usize) = (
            k.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        if k == 0 || k > n {
            return Err(bad());
        }
        Ok(Shard { k, n })
    }

    /// Whether the dataset named `name` is in this shard.
    pub fn holds(&self, name: &str) -> bool {
        (fnv1a(name) % self.n as u64) as usize == self.k - 1
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.k, self.n)
    }
}

/// A dataset folder and the campaign paired with it.
#[derive(Clone, Debug)]
pub struct Entry {
    /// Folder name: the dataset's key in summaries.
    pub name: String,
    /// The folder.
    pub dir: PathBuf,
    /// Its campaign, or `None` for the built-in default.
    pub campaign: Option<PathBuf>,
}

/// Every dataset folder under `root`, by name, each with its campaign from `campaigns`.
pub fn discover(root: &Path, campaigns: &Path) -> Result<Vec<Entry>> {
    let read = std::fs::read_dir(root).map_err(|e| Error::io(root, e))?;
    let mut out = Vec::new();
    for item in read {
        let dir = item.map_err(|e| Error::io(root, e))?.path();
        if !dir.join("dataset.toml").is_file() {
            continue;
        }
        let name = dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let campaign = Some(campaigns.join(format!("{name}.toml"))).filter(|p| p.is_file());
        out.push(Entry {
            name,
            dir,
            campaign,
        });
    }
    out.sort_by(|a, b| a.name.cmp(&b.name));
    if out.is_empty() {
        return Err(Error::invalid(
            root.display().to_string(),
            "holds no dataset folder (a folder with dataset.toml)",
        ));
    }
    Ok(out)
}

/// How one dataset's calibration ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Status {
    /// Every target met, on the search and the held-out seeds.
    Met,
    /// The calibration ran; some target is not met.
    NotMet,
    /// The dataset or its campaign could not be calibrated (bad data, ...).
    Error,
}

/// One dataset's line of a batch summary.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// Dataset folder name.
    pub dataset: String,
    /// Campaign file, or "default".
    pub campaign: String,
    /// How it ended.
    pub status: Status,
    /// The free parameters found, by config key.
    pub params: BTreeMap<String, f64>,
    /// Means of the measures on the search seeds, by name.
    pub measures: BTreeMap<String, f64>,
    /// Means of the measures on the held-out seeds, by name.
    pub held_out: BTreeMap<String, f64>,
    /// Most frequent failure mode of the best set.
    pub failure_mode: String,
    /// Simulations of the search.
    pub simulations: usize,
    /// Wall time [s].
    pub wall_s: f64,
    /// Why the search stopped.
    pub stop_reason: String,
    /// Why it could not run, for `Status::Error`.
    pub error: Option<String>,
}

impl Row {
    fn of(entry: &Entry, o: &Outcome) -> Row {
        let names = |s: &super::objective::Stats| {
            s.iter()
                .map(|(m, (x, _))| (m.name().to_string(), *x))
                .collect()
        };
        Row {
            dataset: entry.name.clone(),
            campaign: campaign_name(entry),
            status: if o.meets() {
                Status::Met
            } else {
                Status::NotMet
            },
            params: o
                .free
                .iter()
                .zip(&o.best.params)
                .map(|(f, v)| (f.key.name().to_string(), *v))
                .collect(),
            measures: names(&o.best.stats),
            held_out: names(&o.validation.stats),
            failure_mode: o.best.mode.label().to_string(),
            simulations: o.simulations,
            wall_s: o.wall_s,
            stop_reason: serde_json::to_value(o.stop)
                .ok()
                .and_then(|v| v.as_str().map(String::from))
                .unwrap_or_default(),
            error: None,
        }
    }

    fn failed(entry: &Entry, e: &Error, wall_s: f64) -> Row {
        Row {
            dataset: entry.name.clone(),
            campaign: campaign_name(entry),
            status: Status::Error,
            params: BTreeMap::new(),
            measures: BTreeMap::new(),
            held_out: BTreeMap::new(),
            failure_mode: String::new(),
            simulations: 0,
            wall_s,
            stop_reason: String::new(),
            error: Some(e.to_string()),
        }
    }
}

fn campaign_name(entry: &Entry) -> String {
    entry
        .campaign
        .as_ref()
        .map_or("default".into(), |p| p.display().to_string())
}

/// A batch summary: one shard's, or merged.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Format version (1).
    pub version: u32,
    /// The shard these rows are (1/1 once merged).
    pub shard: Shard,
    /// Every dataset under the root, in every shard: what a merge must cover.
    pub datasets: Vec<String>,
    /// This shard's datasets, by name.
    pub rows: Vec<Row>,
}

/// Calibrates the datasets of `shard` one after another (each uses every core), writing each
/// into `out/<rock>/`; a dataset that fails becomes an error row and the others still run.
/// `hooks(name)` reports a dataset's progress; `done(row)` is called as each finishes.
pub fn run(
    entries: &[Entry],
    shard: Shard,
    out: &Path,
    resume: bool,
    hooks: &dyn Fn(&str) -> Hooks,
    done: &dyn Fn(&Row),
) -> Summary {
    let mut rows = Vec::new();
    for entry in entries.iter().filter(|e| shard.holds(&e.name)) {
        let t = std::time::Instant::now();
        let calibrated = Dataset::load(&entry.dir).and_then(|dataset| {
            let (c, template) = job::campaign(entry.campaign.as_deref(), &dataset)?;
            job::run(
                &dataset,
                &c,
                &template,
                &out.join(&entry.name),
                resume,
                &hooks(&entry.name),
            )
        });
        let row = match calibrated {
            Ok(o) => Row::of(entry, &o),
            Err(e) => Row::failed(entry, &e, t.elapsed().as_secs_f64()),
        };
        done(&row);
        rows.push(row);
    }
    Summary {
        version: 1,
        shard,
        datasets: entries.iter().map(|e| e.name.clone()).collect(),
        rows,
    }
}

/// The summary file a batch leaves in its output folder.
pub fn summary_path(out: &Path) -> PathBuf {
    out.join("batch.json")
}

/// Reads a `batch.json`.
pub fn read(path: &Path) -> Result<Summary> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let s: Summary = serde_json::from_str(&text)
        .map_err(|e| Error::invalid("batch summary", e.to_string()).in_file(path))?;
    if s.version != 1 {
        return Err(Error::invalid("version", "must be 1").in_file(path));
    }
    if s.shard.k == 0 || s.shard.k > s.shard.n {
        return Err(
            Error::invalid("shard", format!("must have 1 <= k <= n, got {}", s.shard))
                .in_file(path),
        );
    }
    Ok(s)
}

/// Merges shard summaries into one; refuses a shard given twice, a missing shard, shards of
/// different dataset sets and a dataset in two shards.
pub fn merge(parts: &[(PathBuf, Summary)]) -> Result<Summary> {
    let Some((first_path, first)) = parts.first() else {
        return Err(Error::invalid("--merge", "needs at least one shard folder"));
    };
    let n = first.shard.n;
    let mut seen: BTreeMap<usize, &Path> = BTreeMap::new();
    let mut rows: BTreeMap<String, Row> = BTreeMap::new();
    for (path, s) in parts {
        if s.shard.n != n {
            return Err(Error::invalid(
                "--merge",
                format!(
                    "{} is shard {} but {} is shard {}: shards of different splits",
                    path.display(),
                    s.shard,
                    first_path.display(),
                    first.shard
                ),
            ));
        }
        if let Some(other) = seen.insert(s.shard.k, path) {
            return Err(Error::invalid(
                "--merge",
                format!(
                    "shard {} is given twice ({} and {})",
                    s.shard,
                    other.display(),
                    path.display()
                ),
            ));
        }
        if s.datasets != first.datasets {
            return Err(Error::invalid(
                "--merge",
                format!(
                    "{} and {} were run on different sets of datasets",
                    first_path.display(),
                    path.display()
                ),
            ));
        }
        for r in &s.rows {
            if rows.insert(r.dataset.clone(), r.clone()).is_some() {
                return Err(Error::invalid(
                    "--merge",
                    format!("dataset {} is in two shards", r.dataset),
                ));
            }
        }
    }
    let missing: Vec<String> = (1..=n)
        .filter(|k| !seen.contains_key(k))
        .map(|k| format!("{k}/{n}"))
        .collect();
    if !missing.is_empty() {
        return Err(Error::invalid(
            "--merge",
            format!("shard {} missing", missing.join(", ")),
        ));
    }
    let uncovered: Vec<&String> = first
        .datasets
        .iter()
        .filter(|d| !rows.contains_key(*d))
        .collect();
    if !uncovered.is_empty() {
        return Err(Error::invalid(
            "--merge",
            format!("no shard has a row for {uncovered:?}"),
        ));
    }
    Ok(Summary {
        version: 1,
        shard: Shard::ALL,
        datasets: first.datasets.clone(),
        rows: rows.into_values().collect(),
    })
}

/// A figure that moved beyond the tolerance from the baseline.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Regression {
    /// Dataset.
    pub dataset: String,
    /// What moved: a parameter key, a measure name, `status` or `missing`.
    pub what: String,
    /// Baseline value.
    pub baseline: String,
    /// Value now.
    pub now: String,
}

/// Compares `now` with `baseline`: a changed status, a dataset of the baseline without a row,
/// or a parameter or measure whose relative change exceeds `tolerance`. Datasets new since
/// the baseline are not regressions. Wall time is never compared.
pub fn compare(now: &Summary, baseline: &Summary, tolerance: f64) -> Vec<Regression> {
    let mut out = Vec::new();
    let reg = |d: &str, what: &str, b: String, n: String| Regression {
        dataset: d.into(),
        what: what.into(),
        baseline: b,
        now: n,
    };
    for b in &baseline.rows {
        // A baseline of all shards is compared only on the datasets this summary ran.
        if !now.datasets.contains(&b.dataset) || !now.shard.holds(&b.dataset) {
            continue;
        }
        let Some(r) = now.rows.iter().find(|r| r.dataset == b.dataset) else {
            out.push(reg(&b.dataset, "missing", "a row".into(), "none".into()));
            continue;
        };
        if r.status != b.status {
            out.push(reg(
                &b.dataset,
                "status",
                format!("{:?}", b.status),
                format!("{:?}", r.status),
            ));
        }
        for (kind, base, new) in [
            ("parameter", &b.params, &r.params),
            ("measure", &b.measures, &r.measures),
        ] {
            for (k, x) in base {
                match new.get(k) {
                    None => out.push(reg(&b.dataset, k, format!("{x}"), format!("no {kind}"))),
                    Some(y) if (y - x).abs() > tolerance * x.abs().max(1e-12) => {
                        out.push(reg(&b.dataset, k, format!("{x}"), format!("{y}")))
                    }
                    Some(_) => {}
                }
            }
        }
    }
    out
}

/// The exit code: 2 if a dataset could not run, else 1 if a target is not met or a figure
/// regressed, else 0.
pub fn exit_code(s: &Summary, regressions: &[Regression]) -> u8 {
    if s.rows.iter().any(|r| r.status == Status::Error) {
        2
    } else if !regressions.is_empty() || s.rows.iter().any(|r| r.status != Status::Met) {
        1
    } else {
        0
    }
}

/// `batch.csv`: one row per dataset; parameter and measure columns are the union over rows.
pub fn csv(s: &Summary) -> String {
    let keys = |f: &dyn Fn(&Row) -> &BTreeMap<String, f64>| {
        let mut k: Vec<String> = s.rows.iter().flat_map(|r| f(r).keys().cloned()).collect();
        k.sort();
        k.dedup();
        k
    };
    let (pk, mk) = (keys(&|r| &r.params), keys(&|r| &r.measures));
    let mut out =
        String::from("dataset,status,campaign,simulations,wall_s,stop_reason,failure_mode");
    for k in pk.iter().chain(&mk) {
        let _ = write!(out, ",{k}");
    }
    out.push_str(",error\n");
    for r in &s.rows {
        let status = serde_json::to_value(r.status).expect("status");
        let _ = write!(
            out,
            "{},{},{},{},{:.1},{},{}",
            r.dataset,
            status.as_str().unwrap_or(""),
            r.campaign,
            r.simulations,
            r.wall_s,
            r.stop_reason,
            r.failure_mode
        );
        for (k, map) in pk
            .iter()
            .map(|k| (k, &r.params))
            .chain(mk.iter().map(|k| (k, &r.measures)))
        {
            let _ = write!(
                out,
                ",{}",
                map.get(k).map_or(String::new(), |v| format!("{v}"))
            );
        }
        let err = r.error.as_deref().unwrap_or("").replace('"', "'");
        let _ = writeln!(out, ",\"{err}\"");
    }
    out
}

/// `batch.md`: the table a reviewer reads, and the regressions if a baseline was given.
pub fn markdown(s: &Summary, regressions: Option<&[Regression]>) -> String {
    let count = |st: Status| s.rows.iter().filter(|r| r.status == st).count();
    let mut out = format!(
        "# Batch calibration, shard {}\n\n{} datasets in this shard ({} in all): {} met, {} not met, {} errors.\n\n",
        s.shard,
        s.rows.len(),
        s.datasets.len(),
        count(Status::Met),
        count(Status::NotMet),
        count(Status::Error)
    );
    out.push_str("| dataset | status | parameters | measures (search seeds) | simulations | wall (s) | stop |\n|---|---|---|---|---|---|---|\n");
    let join = |m: &BTreeMap<String, f64>| {
        m.iter()
            .map(|(k, v)| format!("{k} {v:.4}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    for r in &s.rows {
        let status = match r.status {
            Status::Met => "met".to_string(),
            Status::NotMet => "not met".to_string(),
            Status::Error => format!("error: {}", r.error.as_deref().unwrap_or("")),
        };
        let _ = writeln!(
            out,
            "| {} | {status} | {} | {} | {} | {:.0} | {} |",
            r.dataset,
            join(&r.params),
            join(&r.measures),
            r.simulations,
            r.wall_s,
            r.stop_reason
        );
    }
    if let Some(regs) = regressions {
        if regs.is_empty() {
            out.push_str("\nNo regression against the baseline.\n");
        } else {
            out.push_str("\n## Regressions against the baseline\n\n| dataset | what | baseline | now |\n|---|---|---|---|\n");
            for g in regs {
                let _ = writeln!(
                    out,
                    "| {} | {} | {} | {} |",
                    g.dataset, g.what, g.baseline, g.now
                );
            }
        }
    }
    out
}

/// Writes `batch.json`, `batch.csv` and `batch.md` into `out`, each atomically.
pub fn write(out: &Path, s: &Summary, regressions: Option<&[Regression]>) -> Result<()> {
    write_json_atomic(&summary_path(out), s)?;
    write_atomic(&out.join("batch.csv"), csv(s).as_bytes())?;
    write_atomic(&out.join("batch.md"), markdown(s, regressions).as_bytes())
}

#[cfg(test)]
mod tests;
