//! Calibrate PBN, PBN_S, PBS_S, SFA, MAXGAP against a lab dataset (Nelder-Mead, noise-aware).

use super::*;

/// Arguments of `calibrate`.
#[derive(clap::Args)]
pub struct Args {
    /// Lab dataset folder (with dataset.toml).
    pub lab_dir: PathBuf,
    /// Campaign config (default: trial 3 as template, the five study parameters free).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Output folder (default: out/<dataset folder>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
    /// Continue an interrupted calibration from its ledger; finished runs are not redone.
    #[arg(long)]
    pub resume: bool,
}

/// Runs `calibrate` with its arguments.
pub fn run(a: Args) -> Result<ExitCode> {
    calibrate(&a.lab_dir, a.config, a.out, a.json, a.resume)?;
    Ok(ExitCode::SUCCESS)
}

fn calibrate(
    lab: &Path,
    config: Option<PathBuf>,
    out: Option<PathBuf>,
    json: bool,
    resume: bool,
) -> Result<()> {
    use bpmcal::calibration::{job, report};
    let (campaign, template) = job::campaign(config.as_deref())?;
    let name = lab
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "calibration".into());
    let dir = out.unwrap_or_else(|| PathBuf::from("out").join(name));
    let (pb, hooks) = progress::calibration(campaign.max_simulations as u64);
    let outcome = job::run(lab, &campaign, &template, &dir, resume, &hooks)?;
    pb.finish_and_clear();
    if resume {
        eprintln!(
            "resumed: {} of {} simulations replayed from {}",
            outcome.replayed,
            outcome.simulations,
            job::ledger_path(&dir).display()
        );
    }
    if json {
        println!("{}", report::outcome_json(&outcome));
    } else {
        println!("{}", report::summary_md(&outcome));
        println!("outputs in {}", dir.display());
    }
    Ok(())
}
