//! The `bpmcal` command line: parses the arguments and hands each command to its module in
//! `commands/`, which calls the library.

mod commands;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "bpmcal",
    version,
    about = "Bonded-particle Brazilian disc: simulate and calibrate LS-DYNA DES bond parameters"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run one Brazilian test and write curve.csv, summary, plots and a VTK file.
    Simulate(commands::simulate::Args),

    /// Quasi-static and time-step checks: rerun at half the platen speed and half the step, and
    /// with each numerical device the config uses (fast elastic branch, inertia scaling, both
    /// platens moving) off.
    Check(commands::check::Args),

    /// Elastic-field check: window stresses along and across the loaded diameter, before the
    /// first break and at the peak, against Hondros's solution.
    Field(commands::field::Args),

    /// Calibrate PBN, PBN_S, PBS_S, SFA, MAXGAP against a lab dataset (a sequential design on
    /// Gaussian processes of every target, noise-aware). Default campaign: trial 3 as template,
    /// the five and the platen coupling SFP free, PBN set from E where the lab gives it, PBS
    /// free where Poisson's ratio is a target.
    Calibrate(commands::calibrate::Args),

    /// The recovery study: rocks made by bpmcal at parameter sets drawn over the campaign's
    /// bounds, targets from their own seeds 201-206 with the reference dataset's relative band
    /// widths; the draws a calibration could meet are calibrated from the campaign's start;
    /// tables in OUT/recovery.md.
    Recover(commands::recover::Args),

    /// Calibrate every dataset folder under LAB_ROOT (each with its campaign
    /// CAMPAIGNS/<folder>.toml, or the default), or merge shard outputs; summary in
    /// batch.{json,csv,md}. Exit 0: all targets met; 1: some not met or a regression; 2: error.
    Batch(commands::batch::Args),

    /// Diagnose a dataset: calibrate the base model, show what it gets wrong beside its seed
    /// noise, test the named causes (seating, compliance, coupling, heterogeneity, size, rate,
    /// ucs_bts_ratio), fit the winner's extension and measure its gain. Default campaign:
    /// calibrate's, or with 3 curves or more one factor on trial 3's strengths, PBN from E.
    Diagnose(commands::diagnose::Args),

    /// Write a synthetic lab dataset built by the simulator, with one hidden effect
    /// (none, seating, compliance, coupling, heterogeneity, size, rate, ucs_bts_ratio).
    Synthesize(commands::synthesize::Args),

    /// Run the study's four trials on several seeds and set them beside its Table 3.
    Paper(commands::paper::Args),

    /// Write the packed, bonded specimen as text for other DEM codes (packing.txt, bonds.txt)
    /// and/or as a complete LS-DYNA deck (bpmcal.k, with the config beside it).
    Export(commands::export::Args),

    /// Read an LS-DYNA deck into a config: *DEFINE_DE_BOND, *CONTROL_DISCRETE_ELEMENT,
    /// *DEFINE_DE_TO_SURFACE_COUPLING, the DES part's *MAT_ELASTIC and sphere radii; names the
    /// keywords it ignores.
    ImportK(commands::import_k::Args),

    /// Speed benchmark: particle-steps per second and wall time of one full test.
    Bench(commands::bench::Args),
}

/// Exit codes: a command's own (0, or 1 where `batch` finds targets not met), 2 on an error.
fn main() -> ExitCode {
    let result = match Cli::parse().command {
        Command::Simulate(a) => commands::simulate::run(a),
        Command::Check(a) => commands::check::run(a),
        Command::Field(a) => commands::field::run(a),
        Command::Calibrate(a) => commands::calibrate::run(a),
        Command::Recover(a) => commands::recover::run(a),
        Command::Batch(a) => commands::batch::run(a),
        Command::Diagnose(a) => commands::diagnose::run(a),
        Command::Synthesize(a) => commands::synthesize::run(a),
        Command::Paper(a) => commands::paper::run(a),
        Command::Export(a) => commands::export::run(a),
        Command::ImportK(a) => commands::import_k::run(a),
        Command::Bench(a) => commands::bench::run(a),
    };
    result.unwrap_or_else(|e| {
        eprintln!("error: {e}");
        ExitCode::from(2)
    })
}
