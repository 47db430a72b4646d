//! Diagnose a dataset: calibrate the base model, show what it gets wrong beside its seed
//! noise, test the named causes (seating, compliance, coupling, heterogeneity, size, rate,
//! ucs_bts_ratio), fit the winner's extension and measure its gain.

use super::*;

/// Arguments of `diagnose`.
#[derive(clap::Args)]
pub struct Args {
    /// Lab dataset folder (with dataset.toml).
    pub lab_dir: PathBuf,
    /// Campaign config of the base calibration (default: as `calibrate`, or with 3 curves or
    /// more one factor on the strengths of trial 3, PBN set from E).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Output folder (default: out/<dataset folder>-diagnosis).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
    /// Continue an interrupted diagnosis from its base calibration's ledger.
    #[arg(long)]
    pub resume: bool,
}

/// Runs `diagnose` with its arguments.
pub fn run(a: Args) -> Result<ExitCode> {
    diagnose(&a.lab_dir, a.config, a.out, a.json, a.resume)?;
    Ok(ExitCode::SUCCESS)
}

fn diagnose(
    lab: &Path,
    config: Option<PathBuf>,
    out: Option<PathBuf>,
    json: bool,
    resume: bool,
) -> Result<()> {
    use bpmcal::diagnose::{self, report, Options};
    let dataset = bpmcal::io::lab::Dataset::load(lab)?;
    let (campaign, template) = match config.as_deref() {
        Some(p) => bpmcal::calibration::Campaign::load(p)?,
        None => diagnose::default_campaign(&dataset)?,
    };
    let name = lab
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "dataset".into());
    let dir = out.unwrap_or_else(|| PathBuf::from("out").join(format!("{name}-diagnosis")));
    let ledger = bpmcal::calibration::ledger::Ledger::open(
        &bpmcal::calibration::job::ledger_path(&dir),
        resume,
    )?;
    eprintln!("diagnose {name}: base calibration ({} simulations at most), then the noise floor and the causes", campaign.max_simulations);
    let on_eval = Arc::new(|e: &bpmcal::calibration::Evaluation| {
        eprintln!("{}", candidate_line(e));
    });
    let d = diagnose::diagnose(
        &dataset,
        &campaign,
        &template,
        bpmcal::calibration::simulator(),
        ledger,
        &Options::default(),
        on_eval,
    )?;
    report::write(&dir, &d)?;
    if json {
        println!("{}", report::json(&d));
    } else {
        println!("{}", report::summary_md(&d));
        println!("outputs in {}", dir.display());
    }
    Ok(())
}
