//! Elastic-field check: window stresses along and across the loaded diameter, before the
//! first break and at the peak, against Hondros's solution.

use super::*;

/// Arguments of `field`.
#[derive(clap::Args)]
pub struct Args {
    /// Simulation config (TOML).
    pub config: PathBuf,
    /// Seeds (1..=N).
    #[arg(long, default_value_t = 8)]
    pub seeds: u64,
    /// Output folder (default: out/field/<config name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Runs `field` with its arguments.
pub fn run(a: Args) -> Result<ExitCode> {
    field(&a.config, a.seeds, a.out, a.json)?;
    Ok(ExitCode::SUCCESS)
}

fn field(path: &Path, seeds: u64, out: Option<PathBuf>, json: bool) -> Result<()> {
    use bpmcal::protocols::field;
    let (_, m) = load(path, None)?;
    let dir = out.unwrap_or_else(|| Path::new("out/field").join(stem(path)));
    let ids: Vec<u64> = (1..=seeds).collect();
    let spinner = progress::spinner(format!("field: {seeds} simulations"));
    let measured = field::measure(&m, &ids)?;
    spinner.finish_and_clear();
    let elastic = field::rows(&measured, |s| &s.elastic);
    let peak = field::rows(&measured, |s| &s.peak);
    let n = measured.len();
    results::field_svg(
        &dir.join("elastic.svg"),
        "Before the first bond break",
        &elastic,
    )?;
    results::field_svg(&dir.join("peak.svg"), "At the peak", &peak)?;
    let value = serde_json::json!({ "seeds": measured, "elastic": elastic, "peak": peak });
    bpmcal::io::files::write_json_atomic(&dir.join("field.json"), &value)?;
    if json {
        println!("{value}");
    } else {
        println!(
            "{}",
            field::table("Before the first bond break", &elastic, n)
        );
        println!("{}", field::table("At the peak", &peak, n));
        println!(
            "plots: {}, {}",
            dir.join("elastic.svg").display(),
            dir.join("peak.svg").display()
        );
    }
    Ok(())
}
