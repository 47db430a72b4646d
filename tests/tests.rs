//! The integration test binary: one module per topic.
mod brazil;
mod calibration;
mod cli;
mod field;
mod paper;
mod physics;
mod ucs;
mod util;
