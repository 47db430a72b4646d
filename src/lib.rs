//! bpmcal: a bonded-particle model (BPM) of the Brazilian disc test whose parameters mean what
//! LS-DYNA's `*DEFINE_DE_BOND` and `*CONTROL_DISCRETE_ELEMENT` fields mean, and an automatic
//! calibration of those parameters against lab data.
//!
//! Data flows one way:
//! `config` (TOML) → `model` (validated, SI) → `packing` + `bonds` (specimen) → `world`
//! (time stepping with `laws`, `contacts`, `platens`, `integrate`, `stability`) → `brazil` (test
//! protocol, `Measurements`) → `failure` (mode) → `output` (files, plots); `field` checks the
//! stress field against the elastic solution; `paper` runs the study's trials and ranks the
//! open readings of its fields.
//!
//! Calibration: `lab` (dataset, targets) + `campaign` (free parameters, seeds, budget) →
//! `calibration` (argmin Nelder-Mead over an `Objective` that runs seeds in parallel and keeps
//! every run in the `ledger`) → `report` (best config, history, summary, plots, `keyword` cards).
#![warn(missing_docs)]
#![forbid(unsafe_code)]

pub mod bench;
pub mod bonds;
pub mod brazil;
pub mod calibration;
pub mod campaign;
pub mod checks;
pub mod config;
pub mod contacts;
pub mod error;
pub mod failure;
pub mod field;
pub mod grid;
pub mod integrate;
pub mod keyword;
pub mod lab;
pub mod laws;
pub mod ledger;
pub mod math;
pub mod model;
pub mod output;
pub mod packing;
pub mod paper;
pub mod particles;
pub mod platens;
pub mod report;
pub mod rng;
pub mod stability;
pub mod world;

pub use config::Config;
pub use error::{Error, Result};
pub use model::Model;
