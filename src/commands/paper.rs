//! Run the study's four trials on several seeds and set them beside its Table 3.

use super::*;

/// Arguments of `paper`.
#[derive(clap::Args)]
pub struct Args {
    /// Output folder (default: out/paper).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
    /// Seeds per trial.
    #[arg(long, default_value_t = 3)]
    pub seeds: u64,
    /// Identify the readings instead: every combination of the axes file (e.g.
    /// calibration/readings.toml), ranked on trials 2 and 3; writes readings.{md,json,svg}.
    #[arg(long)]
    pub readings: Option<PathBuf>,
    /// With --readings: the nearest readings also run on trials 1 and 4 (predictions).
    #[arg(long, default_value_t = 3)]
    pub confirm: usize,
}

/// Runs `paper` with its arguments.
pub fn run(a: Args) -> Result<ExitCode> {
    paper(a.out, a.json, a.seeds, a.readings, a.confirm)?;
    Ok(ExitCode::SUCCESS)
}

fn paper(
    out: Option<PathBuf>,
    json: bool,
    seeds: u64,
    readings: Option<PathBuf>,
    confirm: usize,
) -> Result<()> {
    use bpmcal::paper;
    let dir = out.unwrap_or_else(|| PathBuf::from("out/paper"));
    let trials = paper::trials()?;
    if let Some(path) = readings {
        let axes = paper::axes(&path, &trials)?;
        let pb = bar(
            paper::readings_runs(&trials, &axes, seeds, confirm),
            "paper --readings: simulations",
        );
        let ranked = paper::readings(&trials, &axes, seeds, confirm, &|| pb.inc(1))?;
        pb.finish_and_clear();
        let table = paper::readings_table(&ranked, seeds);
        output::write_atomic(&dir.join("readings.md"), table.as_bytes())?;
        let j = serde_json::json!({ "seeds": seeds, "readings": ranked });
        output::write_json_atomic(&dir.join("readings.json"), &j)?;
        paper::readings_svg(&dir.join("readings.svg"), &ranked)?;
        if json {
            println!("{j}");
        } else {
            println!("{table}\nOutputs in {}", dir.display());
        }
        return Ok(());
    }
    let pb = bar(4 * seeds.max(1), "paper: simulations");
    let outcomes = paper::run_trials(&trials, &paper::Reading::default(), seeds, &|| pb.inc(1))?;
    pb.finish_and_clear();
    let table = paper::table(&outcomes);
    paper::trials_svg(&dir.join("trials.svg"), &outcomes)?;
    output::write_atomic(&dir.join("paper.md"), table.as_bytes())?;
    let j = serde_json::json!({ "trials": outcomes });
    output::write_json_atomic(&dir.join("paper.json"), &j)?;
    if json {
        println!("{j}");
    } else {
        let ([s0, s1], [u0, u1]) = (paper::LAB_STRENGTH_MPA, paper::LAB_DISPLACEMENT_MM);
        println!(
            "{table}\nlab: {s0}-{s1} MPa, {u0}-{u1} mm, {}. Outputs in {}",
            paper::LAB_MODE,
            dir.display()
        );
    }
    Ok(())
}
