//! The `bpmcal` command line.

use bpmcal::brazil::{self, Measurements};
use bpmcal::{output, Config, Model, Result};
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "bpmcal",
    version,
    about = "Bonded-particle Brazilian disc: simulate and calibrate LS-DYNA DES bond parameters"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run one Brazilian test and write curve.csv, summary, plots and a VTK file.
    Simulate {
        /// Simulation config (TOML).
        config: PathBuf,
        /// Packing seed (overrides the config's).
        #[arg(long)]
        seed: Option<u64>,
        /// Output folder (default: out/<config name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print one JSON object on stdout.
        #[arg(long)]
        json: bool,
    },
    /// Quasi-static and time-step checks: rerun at half the platen speed and half the step.
    Check {
        /// Simulation config (TOML).
        config: PathBuf,
        /// Seeds per case (1..=N); the peak of one brittle run is chaotic, compare means.
        #[arg(long, default_value_t = 3)]
        seeds: u64,
        /// Print one JSON object on stdout.
        #[arg(long)]
        json: bool,
    },
    /// Calibrate PBN, PBN_S, PBS_S, SFA, MAXGAP against a lab dataset (Nelder-Mead, noise-aware).
    Calibrate {
        /// Lab dataset folder (with dataset.toml).
        lab_dir: PathBuf,
        /// Campaign config (default: trial 3 as template, the five study parameters free).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Output folder (default: out/<dataset folder>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print one JSON object on stdout.
        #[arg(long)]
        json: bool,
        /// Continue an interrupted calibration from its ledger; finished runs are not redone.
        #[arg(long)]
        resume: bool,
    },
    /// Run the study's four trials on several seeds and set them beside its Table 3.
    Paper {
        /// Output folder (default: out/paper).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print one JSON object on stdout.
        #[arg(long)]
        json: bool,
        /// Seeds per trial.
        #[arg(long, default_value_t = 3)]
        seeds: u64,
    },
    /// Read *DEFINE_DE_BOND and *CONTROL_DISCRETE_ELEMENT from an LS-DYNA deck into a config.
    ImportK {
        /// The deck (.k).
        deck: PathBuf,
        /// Config supplying everything the cards do not (default: trial 3).
        #[arg(long)]
        base: Option<PathBuf>,
    },
    /// Speed benchmark: particle-steps per second and wall time of one full test.
    Bench {
        /// Simulation config (default: calibration/trials/trial3.toml).
        #[arg(default_value = "calibration/trials/trial3.toml")]
        config: PathBuf,
        /// Repetitions (seeds 1..=N).
        #[arg(long, default_value_t = 1)]
        runs: u64,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Simulate {
            config,
            seed,
            out,
            json,
        } => simulate(&config, seed, out, json),
        Command::Check {
            config,
            seeds,
            json,
        } => check(&config, seeds, json),
        Command::Bench { config, runs } => bench(&config, runs),
        Command::Calibrate {
            lab_dir,
            config,
            out,
            json,
            resume,
        } => calibrate(&lab_dir, config, out, json, resume),
        Command::Paper { out, json, seeds } => paper(out, json, seeds),
        Command::ImportK { deck, base } => import_k(&deck, base),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

fn load(path: &Path, seed: Option<u64>) -> Result<(Config, Model)> {
    let mut c = Config::load(path)?;
    if let Some(s) = seed {
        c.seed = s;
    }
    let m = Model::from_config(&c).map_err(|e| e.in_file(path))?;
    Ok((c, m))
}

fn bar(len: u64, what: &str) -> ProgressBar {
    let pb = ProgressBar::new(len);
    pb.set_style(
        ProgressStyle::with_template(&format!(
            "{what} {{bar:40}} {{pos}}/{{len}} {{msg}} [{{elapsed}}<{{eta}}]"
        ))
        .expect("template")
        .progress_chars("=> "),
    );
    pb
}

fn run_with_bar(m: &Model, label: &str) -> Result<(Measurements, bpmcal::world::World)> {
    let pb = bar(
        (m.loading.max_displacement * 1e6) as u64,
        &format!("{label} travel um"),
    );
    let r = brazil::run(m, |p| {
        pb.set_position((p.displacement * 1e6) as u64);
        pb.set_message(format!(
            "F {:.2} kN, peak {:.2} kN",
            p.force / 1e3,
            p.peak / 1e3
        ));
    });
    pb.finish_and_clear();
    r
}

/// Runs one Brazilian test per config, in parallel, with one progress bar over them all.
fn run_all<'a>(configs: impl Iterator<Item = &'a Config>, what: &str) -> Vec<Result<Measurements>> {
    use rayon::prelude::*;
    let configs: Vec<&Config> = configs.collect();
    let pb = bar(configs.len() as u64, what);
    let results = configs
        .par_iter()
        .map(|c| {
            let r = brazil::run(&Model::from_config(c)?, |_| {}).map(|r| r.0);
            pb.inc(1);
            r
        })
        .collect();
    pb.finish_and_clear();
    results
}

fn simulate(path: &Path, seed: Option<u64>, out: Option<PathBuf>, json: bool) -> Result<()> {
    let (c, m) = load(path, seed)?;
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "run".into());
    let dir = out.unwrap_or_else(|| PathBuf::from("out").join(&stem));
    let (r, w) = run_with_bar(&m, &stem)?;
    output::write_run(&dir, &w, &r, &format!("{stem} (seed {})", c.seed))?;
    output::write_atomic(&dir.join("config.toml"), c.to_toml().as_bytes())?;
    if json {
        println!("{}", output::summary_json(&r));
    } else {
        println!(
            "{}",
            output::summary_md(&r, &format!("{stem}, seed {}", c.seed))
        );
        println!("outputs in {}", dir.display());
    }
    Ok(())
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

fn bench(path: &Path, runs: u64) -> Result<()> {
    let (c, _) = load(path, None)?;
    let names: Vec<&str> = bpmcal::world::STAGES.iter().map(|s| s.1).collect();
    println!("| seed | particles | bonds | steps | dt (s) | packing (s) | dt setup (s) | stepping (s) | total (s) | particle-steps/s | {} | strength (MPa) |", names.join(" | "));
    println!(
        "|---|---|---|---|---|---|---|---|---|---|{}---|",
        "---|".repeat(names.len())
    );
    for seed in 1..=runs {
        let mut cfg = c.clone();
        cfg.seed = seed;
        let m = Model::from_config(&cfg)?;
        let t0 = std::time::Instant::now();
        let (_, _) = bpmcal::packing::pack(&m)?;
        let pack_s = t0.elapsed().as_secs_f64();
        let t1 = std::time::Instant::now();
        let (mut w, stats) = bpmcal::world::World::brazilian(&m)?;
        let setup_s = t1.elapsed().as_secs_f64() - pack_s;
        w.stage_times = Some(Default::default());
        let t2 = std::time::Instant::now();
        let (r, w) = brazil::run_on(&m, w, stats, t2, |_| {})?;
        let step_s = r.wall_s;
        let times = w.stage_times.unwrap_or_default();
        let total: f64 = times.iter().sum();
        let shares: Vec<String> = times
            .iter()
            .map(|t| format!("{:.1} %", 100.0 * t / total))
            .collect();
        println!(
            "| {seed} | {} | {} | {} | {:.3e} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3e} | {} | {:.3} |",
            r.packing.particles,
            r.bonds,
            r.steps,
            r.dt,
            pack_s,
            setup_s,
            step_s,
            pack_s + setup_s + step_s,
            (r.packing.particles as f64 * r.steps as f64) / step_s,
            shares.join(" | "),
            r.tensile_strength_mpa()
        );
    }
    Ok(())
}

/// Trial 3 of the study, the default calibration template, built into the binary.
const TRIAL3: &str = include_str!("../calibration/trials/trial3.toml");

const TRIALS: [(&str, &str, f64, f64); 4] = [
    (
        "trial1",
        include_str!("../calibration/trials/trial1.toml"),
        10.66,
        0.92,
    ),
    (
        "trial2",
        include_str!("../calibration/trials/trial2.toml"),
        12.05,
        0.88,
    ),
    ("trial3", TRIAL3, 10.01, 1.18),
    (
        "trial4",
        include_str!("../calibration/trials/trial4.toml"),
        9.33,
        0.84,
    ),
];

fn calibrate(
    lab: &Path,
    config: Option<PathBuf>,
    out: Option<PathBuf>,
    json: bool,
    resume: bool,
) -> Result<()> {
    use bpmcal::calibration::{self, Campaign};
    let dataset = bpmcal::lab::Dataset::load(lab)?;
    let (campaign, template) = match &config {
        Some(p) => Campaign::load(p)?,
        None => {
            let path = PathBuf::from("calibration/trials/trial3.toml");
            (
                Campaign::default_for(path.clone()),
                Config::from_toml(TRIAL3, &path)?,
            )
        }
    };
    let name = lab
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "calibration".into());
    let dir = out.unwrap_or_else(|| PathBuf::from("out").join(name));
    let ledger = bpmcal::ledger::Ledger::open(&dir.join("ledger.jsonl"), resume)?;
    if resume {
        eprintln!(
            "resuming: {} finished simulations in {}",
            ledger.len(),
            dir.join("ledger.jsonl").display()
        );
    }
    let pb = bar(campaign.max_simulations as u64, "calibrate: simulations");
    let seeds = campaign.seeds.len() as u64;
    let pb2 = pb.clone();
    let best = std::sync::Mutex::new((f64::INFINITY, 0usize));
    let on_eval = std::sync::Arc::new(move |e: &calibration::Evaluation| {
        let mut b = best.lock().expect("progress");
        b.0 = b.0.min(e.cost);
        b.1 += e.meets as usize;
        pb2.inc(seeds);
        pb2.set_message(format!(
            "candidate {}: {:.2} MPa, {:.3} mm, {}; best cost {:.3}; {} candidates meet the targets",
            e.index,
            e.strength.0,
            e.displacement.0,
            e.mode.label(),
            b.0,
            b.1
        ));
    });
    let outcome = calibration::calibrate(
        &dataset,
        &campaign,
        &template,
        calibration::brazil_simulator(),
        ledger,
        on_eval,
    )?;
    pb.finish_and_clear();
    let best_run = brazil::run(&Model::from_config(&outcome.best_config)?, |_| {}).ok();
    bpmcal::report::write(&dir, &outcome, best_run.as_ref().map(|r| &r.0))?;
    if json {
        println!("{}", bpmcal::report::outcome_json(&outcome));
    } else {
        println!("{}", bpmcal::report::summary_md(&outcome));
        println!("outputs in {}", dir.display());
    }
    Ok(())
}

fn paper(out: Option<PathBuf>, json: bool, seeds: u64) -> Result<()> {
    let dir = out.unwrap_or_else(|| PathBuf::from("out/paper"));
    let mut jobs = Vec::new();
    for (name, text, _, _) in TRIALS {
        let path = PathBuf::from(format!("calibration/trials/{name}.toml"));
        let c = match std::fs::read_to_string(&path) {
            Ok(t) => Config::from_toml(&t, &path)?,
            Err(_) => Config::from_toml(text, &path)?,
        };
        Model::from_config(&c).map_err(|e| e.in_file(&path))?;
        for seed in 1..=seeds.max(1) {
            let mut c = c.clone();
            c.seed = seed;
            jobs.push((name, c));
        }
    }
    let results = run_all(jobs.iter().map(|(_, c)| c), "paper: simulations");
    let mut rows = Vec::new();
    let mut curves = Vec::new();
    let mut table = String::from("| trial | paper strength (MPa) | bpmcal strength (MPa, mean ± sd) | paper disp. at peak (mm) | bpmcal disp. at peak (mm) | bpmcal modes | bonds/particle |\n|---|---|---|---|---|---|---|\n");
    for (name, _, ps, pd) in TRIALS {
        let mine: Vec<&Measurements> = jobs
            .iter()
            .zip(&results)
            .filter(|((n, _), _)| *n == name)
            .filter_map(|(_, r)| r.as_ref().ok())
            .collect();
        let errors: Vec<String> = jobs
            .iter()
            .zip(&results)
            .filter(|((n, _), _)| *n == name)
            .filter_map(|(_, r)| r.as_ref().err().map(|e| e.to_string()))
            .collect();
        let (sm, ss) = bpmcal::calibration::mean_sd(
            &mine
                .iter()
                .map(|m| m.tensile_strength_mpa())
                .collect::<Vec<_>>(),
        );
        let (dm, ds) = bpmcal::calibration::mean_sd(
            &mine
                .iter()
                .map(|m| m.peak_displacement_mm())
                .collect::<Vec<_>>(),
        );
        let modes: Vec<&str> = mine.iter().map(|m| m.failure.mode.label()).collect();
        let z = mine.first().map_or(0.0, |m| m.coordination);
        table.push_str(&format!(
            "| {name} | {ps} | {sm:.2} ± {ss:.2} | {pd} | {dm:.3} ± {ds:.3} | {} | {z:.2} |\n",
            modes.join(", ")
        ));
        for e in &errors {
            table.push_str(&format!("|  | run failed: {e} | | | | | |\n"));
        }
        if let Some(m) = mine.first() {
            curves.push((format!("{name} (seed 1)"), bpmcal::output::curve_points(m)));
        }
        let mode = modes.first().copied().unwrap_or("none");
        rows.push(serde_json::json!({
            "name": name, "tensile_strength_mpa": sm, "tensile_strength_mpa_sd": ss,
            "peak_displacement_mm": dm, "peak_displacement_mm_sd": ds, "failure_mode": mode, "failure_modes": modes,
            "paper_tensile_strength_mpa": ps, "paper_peak_displacement_mm": pd, "coordination": z, "errors": errors,
        }));
    }
    let band = Some(([8.71, 10.42], [0.95, 1.18]));
    bpmcal::output::curves_svg(
        &dir.join("trials.svg"),
        "The study's four trials in bpmcal (seed 1)",
        &curves,
        band,
    )?;
    bpmcal::output::write_atomic(&dir.join("paper.md"), table.as_bytes())?;
    let j = serde_json::json!({ "trials": rows });
    bpmcal::output::write_atomic(
        &dir.join("paper.json"),
        serde_json::to_string_pretty(&j).expect("json").as_bytes(),
    )?;
    if json {
        println!("{j}");
    } else {
        println!(
            "{table}\nlab: 8.71-10.42 MPa, 0.95-1.18 mm, central multiple. Outputs in {}",
            dir.display()
        );
    }
    Ok(())
}

fn import_k(deck: &Path, base: Option<PathBuf>) -> Result<()> {
    let base = match &base {
        Some(p) => Config::load(p)?,
        None => Config::from_toml(TRIAL3, Path::new("calibration/trials/trial3.toml"))?,
    };
    print!("{}", bpmcal::keyword::read(deck, &base)?.to_toml());
    Ok(())
}
