//! Diagnose a dataset: calibrate the base model, show what it gets wrong beside its seed
//! noise, test the named causes (seating, compliance, coupling, heterogeneity, size, rate,
//! ucs_bts_ratio), fit the winner's extension and measure its gain.

use super::*;

/// Arguments of `diagnose`.
pub type Args = DatasetArgs;

/// Runs `diagnose` with its arguments.
pub fn run(a: Args) -> Result<ExitCode> {
    use bpmcal::diagnose::{self, report, Options};
    let dataset = bpmcal::io::lab::Dataset::load(&a.lab_dir)?;
    let (campaign, template) = match a.config.as_deref() {
        Some(p) => bpmcal::calibration::Campaign::load(p)?,
        None => diagnose::default_campaign(&dataset)?,
    };
    let dir = a.out_dir("-diagnosis");
    let ledger = bpmcal::calibration::ledger::Ledger::open(
        &bpmcal::calibration::job::ledger_path(&dir),
        a.resume,
    )?;
    eprintln!(
        "diagnose {}: base calibration ({} simulations at most), then the noise floor and the causes",
        a.name(),
        campaign.max_simulations
    );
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
    a.print(
        || report::json(&d).to_string(),
        || report::summary_md(&d),
        &dir,
    );
    Ok(ExitCode::SUCCESS)
}
