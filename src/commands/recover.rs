//! The recovery study: rocks made by bpmcal at parameter sets drawn over the campaign's
//! bounds, targets from their own seeds 201-206 with the reference dataset's relative band
//! widths, each calibrated from the campaign's start; table in OUT/recovery.md.

use super::*;

/// Arguments of `recover`.
#[derive(clap::Args)]
pub struct Args {
    /// Reference lab dataset: its bands' relative widths and whether a mode is a target.
    #[arg(default_value = "lab_data/gemencheh_granite")]
    pub reference: PathBuf,
    /// Campaign config (default: the default calibration campaign).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Number of rocks.
    #[arg(long, default_value_t = 5)]
    pub rocks: usize,
    /// Seed of the design that draws the rocks.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output folder.
    #[arg(long, default_value = "out/recovery")]
    pub out: PathBuf,
    /// Replay the rocks' ledgers.
    #[arg(long)]
    pub resume: bool,
}

/// Runs `recover` with its arguments.
pub fn run(a: Args) -> Result<ExitCode> {
    recover(&a.reference, a.config, a.rocks, a.seed, &a.out, a.resume)?;
    Ok(ExitCode::SUCCESS)
}

fn recover(
    reference: &Path,
    config: Option<PathBuf>,
    rocks: usize,
    seed: u64,
    out: &Path,
    resume: bool,
) -> Result<()> {
    use bpmcal::calibration::{job, recovery, simulator};
    if rocks == 0 {
        return Err(bpmcal::Error::invalid("--rocks", "must be at least 1"));
    }
    let (campaign, template) = job::campaign(config.as_deref())?;
    let reference = bpmcal::io::lab::Dataset::load(reference)?;
    let done = recovery::run(
        &reference,
        &campaign,
        &template,
        rocks,
        seed,
        simulator(),
        out,
        resume,
        &|k, r| {
            eprintln!(
                "rock {}: {} (its hidden set: {}) in {} simulations, {:.0} s",
                k + 1,
                if r.outcome.meets() { "met" } else { "not met" },
                if r.truth_meets { "met" } else { "not met" },
                r.outcome.simulations,
                r.outcome.wall_s
            )
        },
    )?;
    print!("{}", recovery::table(&campaign, &done));
    println!("outputs in {}", out.display());
    Ok(())
}
