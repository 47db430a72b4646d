//! The append-only evaluation ledger: one JSON line per finished simulation, keyed by a hash of
//! the complete config (seed included). Written and flushed as each run finishes, so an
//! interrupted calibration loses nothing; `--resume` replays it and redoes no finished run.

use crate::error::{Error, Result};
use crate::protocols::failure::FailureMode;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::io::Write;
use std::path::{Path, PathBuf};

/// What the calibration keeps of one simulation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    /// Tensile strength [MPa].
    pub tensile_strength_mpa: f64,
    /// Displacement at peak [mm].
    pub peak_displacement_mm: f64,
    /// Failure mode.
    pub failure_mode: FailureMode,
    /// Crushing at a platen.
    pub crushing: bool,
    /// The force dropped after the peak.
    pub post_peak: bool,
    /// Why the run failed (unstable, ...), if it did; then the numbers are zero.
    pub error: Option<String>,
    /// Wall time [s].
    pub wall_s: f64,
}

#[derive(Serialize, Deserialize)]
struct Line {
    key: String,
    seed: u64,
    params: Vec<(String, f64)>,
    result: RunSummary,
}

/// The ledger file and its in-memory index.
#[derive(Debug)]
pub struct Ledger {
    path: Option<PathBuf>,
    done: HashMap<String, RunSummary>,
}

/// FNV-1a 64-bit hash of a config's TOML text: stable across runs and versions of Rust.
pub fn key(config_toml: &str) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in config_toml.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}

impl Ledger {
    /// A ledger that lives in memory only.
    pub fn memory() -> Ledger {
        Ledger {
            path: None,
            done: HashMap::new(),
        }
    }

    /// Opens `path`: with `resume`, replays its finished runs (a torn last line is ignored);
    /// without, starts afresh (an old ledger is kept as `ledger.jsonl.old`).
    pub fn open(path: &Path, resume: bool) -> Result<Ledger> {
        let mut done = HashMap::new();
        if path.exists() {
            if resume {
                let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
                for l in text.lines() {
                    if let Ok(line) = serde_json::from_str::<Line>(l) {
                        done.insert(line.key, line.result);
                    }
                }
            } else {
                let old = path.with_extension("jsonl.old");
                std::fs::rename(path, &old).map_err(|e| Error::io(&old, e))?;
            }
        }
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        }
        Ok(Ledger {
            path: Some(path.to_path_buf()),
            done,
        })
    }

    /// The finished run with this key, if any.
    pub fn get(&self, key: &str) -> Option<&RunSummary> {
        self.done.get(key)
    }

    /// Records a finished run: appended and flushed to disk before it counts.
    pub fn record(
        &mut self,
        key: &str,
        seed: u64,
        params: &[(String, f64)],
        result: &RunSummary,
    ) -> Result<()> {
        if let Some(path) = &self.path {
            let line = serde_json::to_string(&Line {
                key: key.into(),
                seed,
                params: params.to_vec(),
                result: result.clone(),
            })
            .expect("json");
            let mut f = std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(path)
                .map_err(|e| Error::io(path, e))?;
            writeln!(f, "{line}")
                .and_then(|_| f.sync_data())
                .map_err(|e| Error::io(path, e))?;
        }
        self.done.insert(key.into(), result.clone());
        Ok(())
    }

    /// Finished runs known.
    pub fn len(&self) -> usize {
        self.done.len()
    }

    /// True when no run is known.
    pub fn is_empty(&self) -> bool {
        self.done.is_empty()
    }
}
