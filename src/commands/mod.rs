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
pub(crate) use bpmcal::protocols::brazil::{self, Measurements};
pub(crate) use bpmcal::protocols::ucs;
pub(crate) use bpmcal::results;
pub(crate) use bpmcal::{Config, Model, Result};
pub(crate) use progress::{bar, candidate_line, run_all, with_bar};
pub(crate) use std::path::{Path, PathBuf};
pub(crate) use std::process::ExitCode;
pub(crate) use std::sync::{Arc, Mutex};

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
