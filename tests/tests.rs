//! The integration test binary: one module per topic.
mod batch;
mod brazil;
mod calibration;
mod cli;
mod diagnose;
mod extensions;
mod field;
mod layers;
mod lsdyna;
mod paper;
mod physics;
mod robustness;
mod ucs;
mod util;
