//! One module per command: its arguments (`Args`) and `run`, which calls the library.

pub mod batch;
pub mod bench;
pub mod calibrate;
pub mod check;
pub mod diagnose;
pub mod export;
pub mod field;
pub mod import_k;
pub mod paper;
pub mod progress;
pub mod recover;
pub mod simulate;
pub mod synthesize;

pub(crate) use bpmcal::io::files as output;
pub(crate) use bpmcal::protocols::brazil;
pub(crate) use bpmcal::protocols::ucs;
pub(crate) use bpmcal::results;
pub(crate) use bpmcal::{Config, Model, Result};
pub(crate) use progress::{bar, candidate_line, run_all, with_bar};
pub(crate) use std::path::{Path, PathBuf};
pub(crate) use std::process::ExitCode;
pub(crate) use std::sync::{Arc, Mutex};

/// What `calibrate` and `diagnose` are given: a dataset, a campaign and where outputs go.
#[derive(clap::Args)]
pub struct DatasetArgs {
    /// Lab dataset folder (with dataset.toml).
    pub lab_dir: PathBuf,
    /// Campaign config (default: the command's own, see above).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Output folder (default: out/<dataset folder>, with `-diagnosis` for diagnose).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
    /// Continue an interrupted run from its ledger; finished simulations are not redone.
    #[arg(long)]
    pub resume: bool,
}

impl DatasetArgs {
    /// The dataset folder's name.
    pub fn name(&self) -> String {
        self.lab_dir
            .file_name()
            .map_or("dataset".into(), |s| s.to_string_lossy().into_owned())
    }

    /// `--out`, else out/<dataset folder><suffix>.
    pub fn out_dir(&self, suffix: &str) -> PathBuf {
        self.out
            .clone()
            .unwrap_or_else(|| PathBuf::from("out").join(format!("{}{suffix}", self.name())))
    }

    /// Prints the JSON object with `--json`, else the summary and where the outputs are.
    pub fn print(
        &self,
        json: impl FnOnce() -> String,
        summary: impl FnOnce() -> String,
        dir: &Path,
    ) {
        if self.json {
            println!("{}", json());
        } else {
            println!("{}", summary());
            println!("outputs in {}", dir.display());
        }
    }
}

/// The file name of `path` without its extension.
pub fn stem(path: &Path) -> String {
    path.file_stem()
        .map_or("run".into(), |s| s.to_string_lossy().into_owned())
}

/// The config at `path` (its seed replaced by `seed`) and its checked model.
pub fn load(path: &Path, seed: Option<u64>) -> Result<(Config, Model)> {
    let mut c = Config::load(path)?;
    if let Some(s) = seed {
        c.seed = s;
    }
    let m = Model::from_config(&c).map_err(|e| e.in_file(path))?;
    Ok((c, m))
}
