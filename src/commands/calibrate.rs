//! Calibrate PBN, PBN_S, PBS_S, SFA, MAXGAP against a lab dataset (the `calibration` search,
//! noise-aware).

use super::*;

/// Arguments of `calibrate`.
pub type Args = DatasetArgs;

/// Runs `calibrate` with its arguments.
pub fn run(a: Args) -> Result<ExitCode> {
    use bpmcal::calibration::{job, report};
    let dataset = bpmcal::io::lab::Dataset::load(&a.lab_dir)?;
    let (campaign, template) = job::campaign(a.config.as_deref(), &dataset)?;
    let dir = a.out_dir("");
    let (pb, hooks) = progress::calibration(campaign.max_simulations as u64);
    let outcome = job::run(&dataset, &campaign, &template, &dir, a.resume, &hooks)?;
    pb.finish_and_clear();
    if a.resume {
        eprintln!(
            "resumed: {} of {} simulations replayed from {}",
            outcome.replayed,
            outcome.simulations,
            job::ledger_path(&dir).display()
        );
    }
    a.print(
        || report::outcome_json(&outcome).to_string(),
        || report::summary_md(&outcome),
        &dir,
    );
    Ok(ExitCode::SUCCESS)
}
