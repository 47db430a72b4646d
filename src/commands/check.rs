//! Quasi-static and time-step checks of a config's Brazilian or compression test: rerun at
//! half the platen speed and half the step, and with each numerical device the config uses
//! (fast elastic branch, inertia scaling, both platens moving) off.

use super::*;

/// Arguments of `check`.
#[derive(clap::Args)]
pub struct Args {
    /// Simulation config (TOML).
    pub config: PathBuf,
    /// The lab test judged: the config's Brazilian disc, or its compression cylinder.
    #[arg(long, value_enum, default_value_t = simulate::Test::Brazil)]
    pub test: simulate::Test,
    /// Seeds per case: N (seeds 1..=N), a range A-B, or a list a,b,c. The peak of one brittle
    /// run is chaotic, compare means; judge a protocol on seeds no choice used (e.g. 301-312).
    #[arg(long, default_value = "3", value_parser = seeds)]
    pub seeds: Seeds,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Runs `check` with its arguments.
pub fn run(a: Args) -> Result<ExitCode> {
    check(&a.config, a.test.into(), &a.seeds.0, a.json)?;
    Ok(ExitCode::SUCCESS)
}

/// The seeds `check` runs each case on.
#[derive(Clone, Debug)]
pub struct Seeds(Vec<u64>);

/// `N`, `A-B` or `a,b,c` as the seeds they name.
fn seeds(text: &str) -> std::result::Result<Seeds, String> {
    let num = |t: &str| {
        t.trim()
            .parse::<u64>()
            .map_err(|_| format!("{t:?} is not a seed: give N, A-B or a,b,c"))
    };
    let seeds: Vec<u64> = if let Some((a, b)) = text.split_once('-') {
        (num(a)?..=num(b)?).collect()
    } else if text.contains(',') {
        text.split(',')
            .map(num)
            .collect::<std::result::Result<_, _>>()?
    } else {
        (1..=num(text)?).collect()
    };
    match seeds.len() {
        1..=1000 => Ok(Seeds(seeds)),
        n => Err(format!("{text:?} names {n} seeds: give 1 to 1000")),
    }
}

fn check(path: &Path, test: bpmcal::measure::Test, seeds: &[u64], json: bool) -> Result<()> {
    use bpmcal::checks;
    let (c, _) = load(path, None)?;
    let cases = checks::cases(&c);
    let jobs = checks::jobs(&cases, seeds);
    let results = run_all(jobs.iter().map(|(_, c)| c), "check: simulations", |c| {
        checks::read(test, c)
    });
    let rows = checks::rows(test, &cases, seeds.len(), &results)?;
    if json {
        println!(
            "{}",
            serde_json::json!({ "test": test, "seeds": seeds, "cases": rows })
        );
    } else {
        print!("{}", checks::table(test, &rows, seeds));
    }
    Ok(())
}
