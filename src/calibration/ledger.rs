//! The append-only evaluation ledger: one JSON line per finished simulation, keyed by a hash of
//! the complete config (seed included). Written and flushed as each run finishes, so an
//! interrupted calibration loses nothing; `--resume` replays it and redoes no finished run.

use super::simulator::RunSummary;
use crate::error::{Error, Result};
use crate::measure::Test;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::io::Write;
use std::path::{Path, PathBuf};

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

/// FNV-1a 64-bit hash: stable across runs, machines and versions of Rust.
pub fn fnv1a(text: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// The revision of what a run computes from its config: the physics, the measurements and
/// the failure classification. Raise it with any change that moves a run's result, so that
/// `--resume` never replays results of older code.
pub const REVISION: u32 = 2;

/// The ledger key of a run: [`fnv1a`] of the config's TOML text, the tests run on it and the
/// [`REVISION`].
pub fn key(config_toml: &str, tests: &[Test]) -> String {
    key_at(config_toml, tests, REVISION)
}

fn key_at(config_toml: &str, tests: &[Test], revision: u32) -> String {
    let names: Vec<String> = tests.iter().map(|t| format!("{t:?}")).collect();
    let text = format!(
        "{config_toml}\n# tests: {}\n# revision: {revision}\n",
        names.join(", ")
    );
    format!("{:016x}", fnv1a(&text))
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
                // A run killed while writing leaves a torn last line: cut it off, so the next
                // record starts on a line of its own.
                if !text.is_empty() && !text.ends_with('\n') {
                    let keep = text.rfind('\n').map_or(0, |i| i + 1);
                    std::fs::OpenOptions::new()
                        .write(true)
                        .open(path)
                        .and_then(|f| f.set_len(keep as u64))
                        .map_err(|e| Error::io(path, e))?;
                }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_key_names_the_revision_so_older_code_is_not_replayed() {
        let text = "version = 1\nseed = 3\n";
        let now = key(text, &[Test::Brazil]);
        assert_eq!(now, key_at(text, &[Test::Brazil], REVISION));
        assert_ne!(now, key_at(text, &[Test::Brazil], REVISION - 1));
        assert_ne!(now, key(text, &[Test::Brazil, Test::Ucs]));
        // A ledger written under the previous revision holds nothing the current key finds.
        let dir = std::env::temp_dir().join(format!("bpmcal-ledger-rev-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("ledger.jsonl");
        let old = key_at(text, &[Test::Brazil], REVISION - 1);
        let mut l = Ledger::open(&path, false).unwrap();
        l.record(&old, 3, &[], &RunSummary::failed("stand-in".into(), 0.0))
            .unwrap();
        let l = Ledger::open(&path, true).unwrap();
        assert!(l.get(&old).is_some() && l.get(&now).is_none());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
