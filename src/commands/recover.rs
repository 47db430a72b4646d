//! The recovery study: rocks made by bpmcal at parameter sets drawn over the campaign's
//! bounds, targets from their own seeds 201-206 with the reference dataset's relative band
//! widths; the draws a calibration could meet are calibrated from the campaign's start;
//! tables in OUT/recovery.md.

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
    /// Draws looked at, at most, to find the rocks (more keep the first ones, so a study can
    /// go on with --resume).
    #[arg(long, default_value_t = 100)]
    pub draws: usize,
    /// Seed of the draws.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output folder.
    #[arg(long, default_value = "out/recovery")]
    pub out: PathBuf,
    /// Find the rocks and stop: no calibration (a later `--resume` replays the screening
    /// and calibrates them).
    #[arg(long)]
    pub screen_only: bool,
    /// Replay the screening runs and the rocks' ledgers (`OUT/screen.jsonl`,
    /// `OUT/rock_<k>/ledger.jsonl`).
    #[arg(long)]
    pub resume: bool,
}

/// Runs `recover` with its arguments.
pub fn run(a: Args) -> Result<ExitCode> {
    use bpmcal::calibration::{job, recovery, simulator};
    if a.rocks == 0 || a.draws < a.rocks {
        return Err(bpmcal::Error::invalid(
            "--rocks, --draws",
            "need 1 <= rocks <= draws",
        ));
    }
    let reference = bpmcal::io::lab::Dataset::load(&a.reference)?;
    let (campaign, template) = job::campaign(a.config.as_deref(), &reference)?;
    let plan = recovery::Plan {
        rocks: a.rocks,
        draws: a.draws,
        seed: a.seed,
        screen_only: a.screen_only,
    };
    let study = recovery::run(
        &reference,
        &campaign,
        &template,
        plan,
        simulator(),
        &a.out,
        a.resume,
        &|k, d, rock| match (rock, &d.passed) {
            (Some(r), _) => eprintln!(
                "draw {}: calibrated, {} in {} simulations, {:.0} s",
                k + 1,
                if r.outcome.meets() { "met" } else { "not met" },
                r.outcome.simulations,
                r.outcome.wall_s
            ),
            (None, Some(p)) => eprintln!("draw {}: passed over, {}", k + 1, p.show()),
            (None, None) => eprintln!("draw {}: a rock, not calibrated (--screen-only)", k + 1),
        },
    )?;
    print!("{}", recovery::table(&campaign, &study));
    if study.found() < a.rocks {
        println!(
            "only {} of {} rocks among {} draws",
            study.found(),
            a.rocks,
            a.draws
        );
    }
    println!("outputs in {}", a.out.display());
    Ok(ExitCode::SUCCESS)
}
