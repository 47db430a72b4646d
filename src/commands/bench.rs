//! Speed benchmark: particle-steps per second and wall time of one full test.

use super::*;

/// Arguments of `bench`.
#[derive(clap::Args)]
pub struct Args {
    /// Simulation configs (default: the splitting configuration and trial 3).
    #[arg(default_values = ["calibration/bench/split10.toml", "calibration/trials/trial3.toml"])]
    pub configs: Vec<PathBuf>,
    /// The lab test: the config's Brazilian disc, or its compression cylinder.
    #[arg(long, value_enum, default_value_t = simulate::Test::Brazil)]
    pub test: simulate::Test,
    /// Repetitions (seeds 1..=N).
    #[arg(long, default_value_t = 1)]
    pub runs: u64,
    /// Scale the particles: largest radius [mm], the smallest and an absolute MAXGAP in
    /// the config's ratio.
    #[arg(long)]
    pub r_max_mm: Option<f64>,
    /// Take this many loading steps instead of the whole test (throughput only).
    #[arg(long)]
    pub steps: Option<u64>,
    /// Scaling study instead: these largest radii [mm] (e.g. 2,1,0.5), on 1 and 2
    /// threads, `--steps` steps each (default 2000); writes out/bench/scaling.svg.
    #[arg(long, value_delimiter = ',')]
    pub scaling: Vec<f64>,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Runs `bench` with its arguments.
pub fn run(a: Args) -> Result<ExitCode> {
    if a.scaling.is_empty() {
        bench(
            &a.configs,
            a.runs,
            a.r_max_mm,
            a.steps,
            a.test.into(),
            a.json,
        )
    } else {
        bench_scaling(&a.configs[0], &a.scaling, a.steps.unwrap_or(2000), a.json)
    }?;
    Ok(ExitCode::SUCCESS)
}

fn bench(
    paths: &[PathBuf],
    runs: u64,
    r_max_mm: Option<f64>,
    steps: Option<u64>,
    test: bpmcal::measure::Test,
    json: bool,
) -> Result<()> {
    let mut out = Vec::new();
    for path in paths {
        let (mut c, _) = load(path, None)?;
        if let Some(r) = r_max_mm {
            c = bpmcal::bench::scaled(&c, r);
        }
        let name = stem(path);
        for seed in 1..=runs.max(1) {
            let r =
                bpmcal::bench::run(&name, &c, seed, steps, test).map_err(|e| e.in_file(path))?;
            if !json {
                eprintln!(
                    "{name} seed {seed}: {:.2} s, {:.3e} particle-steps/s",
                    r.total_s, r.particle_steps_per_s
                );
            }
            out.push(r);
        }
    }
    if json {
        println!("{}", serde_json::json!({ "runs": out }));
    } else {
        print!("{}", bpmcal::bench::table(&out));
    }
    Ok(())
}
fn bench_scaling(path: &Path, radii: &[f64], steps: u64, json: bool) -> Result<()> {
    let (c, _) = load(path, None)?;
    let name = stem(path);
    let runs =
        bpmcal::bench::scaling(&name, &c, radii, &[1, 2], steps).map_err(|e| e.in_file(path))?;
    let plot = PathBuf::from("out/bench/scaling.svg");
    bpmcal::bench::scaling_svg(&plot, &runs)?;
    if json {
        println!("{}", serde_json::json!({ "runs": runs }));
    } else {
        print!("{}", bpmcal::bench::table(&runs));
        println!("plot: {}", plot.display());
    }
    Ok(())
}
