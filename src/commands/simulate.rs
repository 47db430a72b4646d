//! Run one Brazilian test and write curve.csv, summary, plots and a VTK file.

use super::*;

/// The lab tests `simulate` runs.
#[derive(Clone, Copy, clap::ValueEnum)]
pub enum Test {
    /// Brazilian (indirect tensile) disc test.
    Brazil,
    /// Unconfined compression of a cylinder.
    Ucs,
}

impl From<Test> for bpmcal::measure::Test {
    fn from(t: Test) -> Self {
        match t {
            Test::Brazil => bpmcal::measure::Test::Brazil,
            Test::Ucs => bpmcal::measure::Test::Ucs,
        }
    }
}

/// Arguments of `simulate`.
#[derive(clap::Args)]
pub struct Args {
    /// Simulation config (TOML).
    pub config: PathBuf,
    /// The lab test: the Brazilian disc, or unconfined compression of a cylinder of the
    /// disc's diameter and `specimen.ucs_height_ratio` times its height.
    #[arg(long, value_enum, default_value_t = Test::Brazil)]
    pub test: Test,
    /// Packing seed (overrides the config's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Output folder (default: out/<config name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Runs `simulate` with its arguments.
pub fn run(a: Args) -> Result<ExitCode> {
    match a.test {
        Test::Brazil => simulate(&a.config, a.seed, a.out, a.json),
        Test::Ucs => simulate_ucs(&a.config, a.seed, a.out, a.json),
    }?;
    Ok(ExitCode::SUCCESS)
}

fn simulate(path: &Path, seed: Option<u64>, out: Option<PathBuf>, json: bool) -> Result<()> {
    let (c, m) = load(path, seed)?;
    let stem = stem(path);
    let dir = out.unwrap_or_else(|| PathBuf::from("out").join(&stem));
    let (r, w) = with_bar(&m, &stem, |m, p| brazil::run(m, p)).map_err(|e| e.in_file(path))?;
    results::brazil::write_run(&dir, &w, &r, &format!("{stem} (seed {})", c.seed))?;
    output::write_atomic(&dir.join("config.toml"), c.to_toml().as_bytes())?;
    if json {
        println!("{}", results::brazil::summary_json(&r));
    } else {
        println!(
            "{}",
            results::brazil::summary_md(&r, &format!("{stem}, seed {}", c.seed))
        );
        println!("outputs in {}", dir.display());
    }
    Ok(())
}
fn simulate_ucs(path: &Path, seed: Option<u64>, out: Option<PathBuf>, json: bool) -> Result<()> {
    let (c, m) = load(path, seed)?;
    let stem = format!("{}_ucs", stem(path));
    let dir = out.unwrap_or_else(|| PathBuf::from("out").join(&stem));
    let (r, w) = with_bar(&m, &stem, |m, p| ucs::run(m, p)).map_err(|e| e.in_file(path))?;
    let title = format!("{stem} (seed {})", c.seed);
    results::ucs::write_run(&dir, &w, &r, &title)?;
    output::write_atomic(&dir.join("config.toml"), c.to_toml().as_bytes())?;
    if json {
        println!("{}", results::ucs::summary_json(&r));
    } else {
        println!("{}", results::ucs::summary_md(&r, &title));
        println!("outputs in {}", dir.display());
    }
    Ok(())
}
