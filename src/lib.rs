//! bpmcal: a bonded-particle model (BPM) of the Brazilian disc test whose parameters mean what
//! LS-DYNA's `*DEFINE_DE_BOND` and `*CONTROL_DISCRETE_ELEMENT` fields mean, and an automatic
//! calibration of those parameters against lab data.
//!
//! Data flows one way, and the folders show the layers (`tests/layers.rs` holds each import to
//! its own layer or one below):
//! `readings` (the open readings of LS-DYNA's fields), `measure` (the names of what the
//! tests measure, and the failure modes), `record` (a force-displacement record read as a
//! lab engineer reads it: pre-load, seating, ramp, peak) and `io::files` (the atomic writes and
//! line plots every layer uses), the bottom layer →
//! `model` (the validated parameters in SI) → `io::config` (TOML, every range checked and
//! turned into the model) → `engine` (specimen: `packing`, `bonds`;
//! time stepping: `world` with `laws`, `contacts`, `platens`, `integrate`, `stability`) →
//! `protocols` (lab tests on the engine through one `loading` driver: `brazil` with its
//! `failure` mode and elastic `field`, and `ucs`)
//! → `results` (what a run writes: summaries, curves, crack pictures, VTK); `paper` runs the
//! study's trials and ranks the open readings of its fields; `checks` and `bench` judge the
//! numerics and time them.
//!
//! Calibration: `io::lab` (dataset, named targets) + `calibration::campaign` (free
//! parameters, seeds, budget; `calibration::tie` holds PBN to a lab's E) → `calibration` (a search over an `Objective` that runs the
//! tests its targets need on seeds in parallel and keeps every run in the
//! `calibration::ledger`: by default a sequential design on `calibration::surrogate`'s
//! Gaussian processes, whose accepted sets are the `calibration::region`) → `calibration::report` (best config, history, summary, plots,
//! `io::keyword` cards); `calibration::job` is one dataset end to end, `calibration::batch`
//! many in shards with a merge and a baseline → `diagnose` (every run through the
//! calibration's `Simulator`; every record and model curve read by `record`, the residuals
//! beside the seed noise and the specimens' own scatter, seven named causes (`diagnose::cause`)
//! scored by AIC and by their gain on held-out specimens, the winners' extensions rerun; `diagnose::synthetic` builds datasets with a hidden effect to test it).
#![warn(missing_docs)]
#![forbid(unsafe_code)]

pub mod bench;
pub mod calibration;
pub mod checks;
pub mod diagnose;
pub mod engine;
pub mod error;
pub mod io;
pub mod math;
pub mod measure;
pub mod model;
pub mod paper;
pub mod protocols;
pub mod readings;
pub mod record;
pub mod results;
pub mod rng;

pub use error::{Error, Result};
pub use io::config::Config;
pub use model::Model;
