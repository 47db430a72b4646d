//! Quasi-static and time-step checks: rerun at half the platen speed and half the step, and
//! with each numerical device the config uses (fast elastic branch, inertia scaling, both
//! platens moving) off.

use super::*;

/// Arguments of `check`.
#[derive(clap::Args)]
pub struct Args {
    /// Simulation config (TOML).
    pub config: PathBuf,
    /// Seeds per case (1..=N); the peak of one brittle run is chaotic, compare means.
    #[arg(long, default_value_t = 3)]
    pub seeds: u64,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Runs `check` with its arguments.
pub fn run(a: Args) -> Result<ExitCode> {
    check(&a.config, a.seeds, a.json)?;
    Ok(ExitCode::SUCCESS)
}

fn check(path: &Path, seeds: u64, json: bool) -> Result<()> {
    use bpmcal::checks;
    let (c, _) = load(path, None)?;
    let cases = checks::cases(&c);
    let jobs = checks::jobs(&cases, seeds);
    let results = run_all(jobs.iter().map(|(_, c)| c), "check: simulations");
    let rows = checks::rows(&cases, seeds, &results)?;
    if json {
        println!("{}", serde_json::json!({ "seeds": seeds, "cases": rows }));
    } else {
        print!("{}", checks::table(&rows, seeds));
    }
    Ok(())
}
