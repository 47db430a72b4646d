//! The `bpmcal` command line.

use bpmcal::io::output;
use bpmcal::protocols::brazil::{self, Measurements};
use bpmcal::protocols::ucs;
use bpmcal::{Config, Model, Result};
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::{Arc, Mutex};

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

/// The lab tests `simulate` runs.
#[derive(Clone, Copy, clap::ValueEnum)]
enum Test {
    /// Brazilian (indirect tensile) disc test.
    Brazil,
    /// Unconfined compression of a cylinder.
    Ucs,
}

#[derive(Subcommand)]
enum Command {
    /// Run one Brazilian test and write curve.csv, summary, plots and a VTK file.
    Simulate {
        /// Simulation config (TOML).
        config: PathBuf,
        /// The lab test: the Brazilian disc, or unconfined compression of a cylinder of the
        /// disc's diameter and `specimen.ucs_height_ratio` times its height.
        #[arg(long, value_enum, default_value_t = Test::Brazil)]
        test: Test,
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
    /// Quasi-static and time-step checks: rerun at half the platen speed and half the step, and
    /// with each numerical device the config uses (fast elastic branch, inertia scaling, both
    /// platens moving) off.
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
    /// Elastic-field check: window stresses along and across the loaded diameter, before the
    /// first break and at the peak, against Hondros's solution.
    Field {
        /// Simulation config (TOML).
        config: PathBuf,
        /// Seeds (1..=N).
        #[arg(long, default_value_t = 8)]
        seeds: u64,
        /// Output folder (default: out/field/<config name>).
        #[arg(long)]
        out: Option<PathBuf>,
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
    /// The recovery study: rocks made by bpmcal at parameter sets drawn over the campaign's
    /// bounds, targets from their own seeds 201-206 with the reference dataset's relative band
    /// widths, each calibrated from the campaign's start; table in OUT/recovery.md.
    Recover {
        /// Reference lab dataset: its bands' relative widths and whether a mode is a target.
        #[arg(default_value = "lab_data/gemencheh_granite")]
        reference: PathBuf,
        /// Campaign config (default: the default calibration campaign).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Number of rocks.
        #[arg(long, default_value_t = 5)]
        rocks: usize,
        /// Seed of the design that draws the rocks.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Output folder.
        #[arg(long, default_value = "out/recovery")]
        out: PathBuf,
        /// Replay the rocks' ledgers.
        #[arg(long)]
        resume: bool,
    },
    /// Calibrate every dataset folder under LAB_ROOT (each with its campaign
    /// CAMPAIGNS/<folder>.toml, or the default), or merge shard outputs; summary in
    /// batch.{json,csv,md}. Exit 0: all targets met; 1: some not met or a regression; 2: error.
    Batch {
        /// Folder of dataset folders (each with dataset.toml).
        #[arg(required_unless_present = "merge")]
        lab_root: Option<PathBuf>,
        /// Folder of the campaigns paired by name: CAMPAIGNS/<dataset folder>.toml.
        #[arg(long, default_value = "calibration")]
        campaigns: PathBuf,
        /// Run only shard K of N (e.g. 2/4): a dataset's shard is a hash of its folder name.
        #[arg(long)]
        shard: Option<String>,
        /// Merge the batch.json of these shard output folders instead of calibrating.
        #[arg(long, num_args = 1.., conflicts_with = "lab_root")]
        merge: Vec<PathBuf>,
        /// Output folder (default: out/batch); each dataset's outputs in OUT/<folder>/.
        #[arg(long)]
        out: Option<PathBuf>,
        /// A stored batch.json: fail (exit 1) when a status, parameter or measure moved.
        #[arg(long)]
        baseline: Option<PathBuf>,
        /// Relative change of a parameter or measure allowed against the baseline.
        #[arg(long, default_value_t = 0.02)]
        tolerance: f64,
        /// Continue interrupted calibrations from their ledgers.
        #[arg(long)]
        resume: bool,
        /// Print the summary as one JSON object on stdout.
        #[arg(long)]
        json: bool,
    },
    /// Diagnose a dataset: calibrate the base model, show what it gets wrong beside its seed
    /// noise, test the named causes (seating, compliance, heterogeneity, size, rate,
    /// ucs_bts_ratio), fit the winner's extension and measure its gain.
    Diagnose {
        /// Lab dataset folder (with dataset.toml).
        lab_dir: PathBuf,
        /// Campaign config of the base calibration (default: as `calibrate`).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Output folder (default: out/<dataset folder>-diagnosis).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print one JSON object on stdout.
        #[arg(long)]
        json: bool,
        /// Continue an interrupted diagnosis from its base calibration's ledger.
        #[arg(long)]
        resume: bool,
    },
    /// Write a synthetic lab dataset built by the simulator, with one hidden effect
    /// (none, seating, compliance, heterogeneity, size, rate, ucs_bts_ratio).
    Synthesize {
        /// The hidden cause.
        cause: String,
        /// True model config (its diameter is the middle specimen's).
        #[arg(long)]
        config: PathBuf,
        /// Magnitude in [0, 1] of the cause's range (README, diagnose section).
        #[arg(long, default_value_t = 0.5)]
        magnitude: f64,
        /// Number of specimens (at least 3).
        #[arg(long, default_value_t = 6)]
        specimens: usize,
        /// Seed of the packings and the noise.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Output dataset folder.
        #[arg(long)]
        out: PathBuf,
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
        /// Identify the readings instead: every combination of the axes file (e.g.
        /// calibration/readings.toml), ranked on trials 2 and 3; writes readings.{md,json,svg}.
        #[arg(long)]
        readings: Option<PathBuf>,
        /// With --readings: the nearest readings also run on trials 1 and 4 (predictions).
        #[arg(long, default_value_t = 3)]
        confirm: usize,
    },
    /// Write the packed, bonded specimen as text for other DEM codes (packing.txt, bonds.txt)
    /// and/or as a complete LS-DYNA deck (bpmcal.k, with the config beside it).
    Export {
        /// Simulation config (TOML), e.g. a calibration's best.toml.
        config: PathBuf,
        /// Packing seed (overrides the config's).
        #[arg(long)]
        seed: Option<u64>,
        /// Folder for packing.txt and bonds.txt.
        #[arg(long, required_unless_present = "lsdyna")]
        out: Option<PathBuf>,
        /// Folder for the LS-DYNA deck bpmcal.k and the config.toml it was written from.
        #[arg(long)]
        lsdyna: Option<PathBuf>,
    },
    /// Read an LS-DYNA deck into a config: *DEFINE_DE_BOND, *CONTROL_DISCRETE_ELEMENT,
    /// *DEFINE_DE_TO_SURFACE_COUPLING, the DES part's *MAT_ELASTIC and sphere radii; names the
    /// keywords it ignores.
    ImportK {
        /// The deck (.k).
        deck: PathBuf,
        /// Config supplying everything the cards do not (default: trial 3).
        #[arg(long)]
        base: Option<PathBuf>,
    },
    /// Speed benchmark: particle-steps per second and wall time of one full test.
    Bench {
        /// Simulation configs (default: the splitting configuration and trial 3).
        #[arg(default_values = ["calibration/bench/split10.toml", "calibration/trials/trial3.toml"])]
        configs: Vec<PathBuf>,
        /// Repetitions (seeds 1..=N).
        #[arg(long, default_value_t = 1)]
        runs: u64,
        /// Scale the particles: largest radius [mm], the smallest and an absolute MAXGAP in
        /// the config's ratio.
        #[arg(long)]
        r_max_mm: Option<f64>,
        /// Take this many loading steps instead of the whole test (throughput only).
        #[arg(long)]
        steps: Option<u64>,
        /// Scaling study instead: these largest radii [mm] (e.g. 2,1,0.5), on 1 and 2
        /// threads, `--steps` steps each (default 2000); writes out/bench/scaling.svg.
        #[arg(long, value_delimiter = ',')]
        scaling: Vec<f64>,
        /// Print one JSON object on stdout.
        #[arg(long)]
        json: bool,
    },
}

fn main() -> ExitCode {
    let result = match Cli::parse().command {
        Command::Batch {
            lab_root,
            campaigns,
            shard,
            merge,
            out,
            baseline,
            tolerance,
            resume,
            json,
        } => batch(
            lab_root.as_deref(),
            &campaigns,
            shard.as_deref(),
            &merge,
            out,
            baseline.as_deref(),
            tolerance,
            resume,
            json,
        ),
        command => run(command).map(|()| 0),
    };
    match result {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

/// Every command but `batch`, which has its own exit codes.
fn run(command: Command) -> Result<()> {
    match command {
        Command::Simulate {
            config,
            test,
            seed,
            out,
            json,
        } => match test {
            Test::Brazil => simulate(&config, seed, out, json),
            Test::Ucs => simulate_ucs(&config, seed, out, json),
        },
        Command::Check {
            config,
            seeds,
            json,
        } => check(&config, seeds, json),
        Command::Field {
            config,
            seeds,
            out,
            json,
        } => field(&config, seeds, out, json),
        Command::Bench {
            configs,
            runs,
            r_max_mm,
            steps,
            scaling,
            json,
        } => {
            if scaling.is_empty() {
                bench(&configs, runs, r_max_mm, steps, json)
            } else {
                bench_scaling(&configs[0], &scaling, steps.unwrap_or(2000), json)
            }
        }
        Command::Calibrate {
            lab_dir,
            config,
            out,
            json,
            resume,
        } => calibrate(&lab_dir, config, out, json, resume),
        Command::Recover {
            reference,
            config,
            rocks,
            seed,
            out,
            resume,
        } => recover(&reference, config, rocks, seed, &out, resume),
        Command::Diagnose {
            lab_dir,
            config,
            out,
            json,
            resume,
        } => diagnose(&lab_dir, config, out, json, resume),
        Command::Synthesize {
            cause,
            config,
            magnitude,
            specimens,
            seed,
            out,
        } => synthesize(&cause, &config, magnitude, specimens, seed, &out),
        Command::Paper {
            out,
            json,
            seeds,
            readings,
            confirm,
        } => paper(out, json, seeds, readings, confirm),
        Command::ImportK { deck, base } => import_k(&deck, base),
        Command::Export {
            config,
            seed,
            out,
            lsdyna,
        } => export(&config, seed, out.as_deref(), lsdyna.as_deref()),
        Command::Batch { .. } => unreachable!("dispatched in main"),
    }
}

/// The file name of `path` without its extension.
fn stem(path: &Path) -> String {
    path.file_stem()
        .map_or("run".into(), |s| s.to_string_lossy().into_owned())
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

/// Runs one test of `m` (`brazil::run` or `ucs::run`) with a progress bar of its platen travel.
fn with_bar<T>(
    m: &Model,
    label: &str,
    run: impl FnOnce(&Model, &mut dyn FnMut(brazil::Progress)) -> Result<T>,
) -> Result<T> {
    let pb = bar(
        (m.loading.max_displacement * 1e6) as u64,
        &format!("{label} travel um"),
    );
    let r = run(m, &mut |p| {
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
    let configs: Vec<&Config> = configs.collect();
    let pb = bar(configs.len() as u64, what);
    let results = brazil::run_configs(&configs, &|| pb.inc(1));
    pb.finish_and_clear();
    results
}

fn simulate(path: &Path, seed: Option<u64>, out: Option<PathBuf>, json: bool) -> Result<()> {
    let (c, m) = load(path, seed)?;
    let stem = stem(path);
    let dir = out.unwrap_or_else(|| PathBuf::from("out").join(&stem));
    let (r, w) = with_bar(&m, &stem, |m, p| brazil::run(m, p)).map_err(|e| e.in_file(path))?;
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

fn simulate_ucs(path: &Path, seed: Option<u64>, out: Option<PathBuf>, json: bool) -> Result<()> {
    let (c, m) = load(path, seed)?;
    let stem = format!("{}_ucs", stem(path));
    let dir = out.unwrap_or_else(|| PathBuf::from("out").join(&stem));
    let (r, w) = with_bar(&m, &stem, |m, p| ucs::run(m, p)).map_err(|e| e.in_file(path))?;
    let title = format!("{stem} (seed {})", c.seed);
    output::write_ucs_run(&dir, &w, &r, &title)?;
    output::write_atomic(&dir.join("config.toml"), c.to_toml().as_bytes())?;
    if json {
        println!("{}", output::ucs_summary_json(&r));
    } else {
        println!("{}", output::ucs_summary_md(&r, &title));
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

fn field(path: &Path, seeds: u64, out: Option<PathBuf>, json: bool) -> Result<()> {
    use bpmcal::protocols::field;
    let (_, m) = load(path, None)?;
    let dir = out.unwrap_or_else(|| Path::new("out/field").join(stem(path)));
    let ids: Vec<u64> = (1..=seeds).collect();
    let spinner = ProgressBar::new_spinner().with_message(format!("field: {seeds} simulations"));
    spinner.enable_steady_tick(std::time::Duration::from_millis(200));
    let measured = field::measure(&m, &ids)?;
    spinner.finish_and_clear();
    let elastic = field::rows(&measured, |s| &s.elastic);
    let peak = field::rows(&measured, |s| &s.peak);
    let n = measured.len();
    field::svg(
        &dir.join("elastic.svg"),
        "Before the first bond break",
        &elastic,
    )?;
    field::svg(&dir.join("peak.svg"), "At the peak", &peak)?;
    let value = serde_json::json!({ "seeds": measured, "elastic": elastic, "peak": peak });
    let text = serde_json::to_string_pretty(&value).expect("json");
    bpmcal::io::output::write_atomic(&dir.join("field.json"), text.as_bytes())?;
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

fn bench(
    paths: &[PathBuf],
    runs: u64,
    r_max_mm: Option<f64>,
    steps: Option<u64>,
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
            let r = bpmcal::bench::run(&name, &c, seed, steps).map_err(|e| e.in_file(path))?;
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

fn calibrate(
    lab: &Path,
    config: Option<PathBuf>,
    out: Option<PathBuf>,
    json: bool,
    resume: bool,
) -> Result<()> {
    use bpmcal::calibration::{job, report, Evaluation, Watch};
    let (campaign, template) = job::campaign(config.as_deref())?;
    let name = lab
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "calibration".into());
    let dir = out.unwrap_or_else(|| PathBuf::from("out").join(name));
    let pb = ProgressBar::new(campaign.max_simulations as u64);
    pb.set_style(
        ProgressStyle::with_template("{elapsed:>4} {bar:20} {pos}/{len} runs {msg}")
            .expect("template")
            .progress_chars("=> "),
    );
    pb.enable_steady_tick(std::time::Duration::from_millis(250));
    let state = Arc::new(Mutex::new(Live {
        best: f64::INFINITY,
        meet: 0,
        travel: std::collections::BTreeMap::new(),
    }));
    let (pb_run, state_run) = (pb.clone(), state.clone());
    let watch: Watch = Arc::new(move |id, travel| {
        let mut s = state_run.lock().expect("progress");
        match travel {
            Some(mm) => {
                s.travel.insert(id, mm);
            }
            None => {
                s.travel.remove(&id);
                pb_run.inc(1);
            }
        };
        pb_run.set_message(s.line());
    });
    let (pb_eval, state_eval) = (pb.clone(), state.clone());
    let on_eval = Arc::new(move |e: &Evaluation| {
        let mut s = state_eval.lock().expect("progress");
        s.best = s.best.min(e.cost);
        s.meet += e.meets as usize;
        let line = candidate_line(e);
        // Without a terminal the bar is hidden; the candidate lines still go to the log.
        if pb_eval.is_hidden() {
            eprintln!("{line}");
        } else {
            pb_eval.println(line);
        }
        pb_eval.set_message(s.line());
    });
    let outcome = job::run(
        lab,
        &campaign,
        &template,
        &dir,
        resume,
        &job::Hooks { watch, on_eval },
    )?;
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

fn recover(
    reference: &Path,
    config: Option<PathBuf>,
    rocks: usize,
    seed: u64,
    out: &Path,
    resume: bool,
) -> Result<()> {
    use bpmcal::calibration::{job, recovery, simulator};
    if rocks == 0 {
        return Err(bpmcal::Error::invalid("--rocks", "must be at least 1"));
    }
    let (campaign, template) = job::campaign(config.as_deref())?;
    let reference = bpmcal::io::lab::Dataset::load(reference)?;
    let done = recovery::run(
        &reference,
        &campaign,
        &template,
        rocks,
        seed,
        simulator(),
        out,
        resume,
        &|k, r| {
            eprintln!(
                "rock {}: {} in {} simulations, {:.0} s",
                k + 1,
                if r.outcome.meets() { "met" } else { "not met" },
                r.outcome.simulations,
                r.outcome.wall_s
            )
        },
    )?;
    print!("{}", recovery::table(&campaign, &done));
    println!("outputs in {}", out.display());
    Ok(())
}

/// One line per candidate for the log: its targeted measures, mode and cost.
fn candidate_line(e: &bpmcal::calibration::Evaluation) -> String {
    let values: Vec<String> = e.stats.iter().map(|(m, (x, _))| m.show(*x)).collect();
    format!(
        "candidate {:>3}: {}, {:<16} cost {:.3} ({} seeds{})",
        e.index,
        values.join(", "),
        e.mode.label(),
        e.cost,
        e.runs.len(),
        if e.meets { ", met" } else { "" }
    )
}

#[allow(clippy::too_many_arguments)]
fn batch(
    root: Option<&Path>,
    campaigns: &Path,
    shard: Option<&str>,
    merge: &[PathBuf],
    out: Option<PathBuf>,
    baseline: Option<&Path>,
    tolerance: f64,
    resume: bool,
    json: bool,
) -> Result<u8> {
    use bpmcal::calibration::{batch, job::Hooks};
    if !(tolerance.is_finite() && tolerance >= 0.0) {
        return Err(bpmcal::Error::invalid(
            "--tolerance",
            format!("must be a relative change >= 0, got {tolerance}"),
        ));
    }
    let dir = out.unwrap_or_else(|| PathBuf::from("out/batch"));
    let summary = if merge.is_empty() {
        let root = root.expect("clap requires LAB_ROOT without --merge");
        let shard = shard.map_or(Ok(batch::Shard::ALL), batch::Shard::parse)?;
        let entries = batch::discover(root, campaigns)?;
        let mine = entries.iter().filter(|e| shard.holds(&e.name)).count();
        eprintln!(
            "batch {}: shard {shard}, {mine} of {} datasets",
            root.display(),
            entries.len()
        );
        let hooks = |name: &str| {
            let name = name.to_string();
            eprintln!("{name}: calibrating");
            Hooks {
                watch: Arc::new(|_, _| {}),
                on_eval: Arc::new(move |e: &bpmcal::calibration::Evaluation| {
                    eprintln!("{name}: {}", candidate_line(e))
                }),
            }
        };
        let done = |r: &batch::Row| {
            eprintln!(
                "{}: {:?} after {} simulations, {:.0} s{}",
                r.dataset,
                r.status,
                r.simulations,
                r.wall_s,
                r.error.as_ref().map_or(String::new(), |e| format!(": {e}"))
            )
        };
        batch::run(&entries, shard, &dir, resume, &hooks, &done)
    } else {
        if shard.is_some() {
            return Err(bpmcal::Error::invalid(
                "--shard",
                "cannot be given with --merge (a merge covers every shard)",
            ));
        }
        let parts = merge
            .iter()
            .map(|d| Ok((d.clone(), batch::read(&batch::summary_path(d))?)))
            .collect::<Result<Vec<_>>>()?;
        batch::merge(&parts)?
    };
    let regressions = match baseline {
        Some(b) => Some(batch::compare(&summary, &batch::read(b)?, tolerance)),
        None => None,
    };
    batch::write(&dir, &summary, regressions.as_deref())?;
    if json {
        println!(
            "{}",
            serde_json::json!({ "summary": summary, "regressions": regressions })
        );
    } else {
        println!("{}", batch::markdown(&summary, regressions.as_deref()));
        println!("outputs in {}", dir.display());
    }
    Ok(batch::exit_code(
        &summary,
        regressions.as_deref().unwrap_or(&[]),
    ))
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
    let (campaign, template) = bpmcal::calibration::job::campaign(config.as_deref())?;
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

fn synthesize(
    cause: &str,
    config: &Path,
    magnitude: f64,
    specimens: usize,
    seed: u64,
    out: &Path,
) -> Result<()> {
    use bpmcal::diagnose::synthetic::{self, Effect, Plan};
    if !(0.0..=1.0).contains(&magnitude) {
        return Err(bpmcal::Error::invalid(
            "--magnitude",
            format!("must be in [0, 1], got {magnitude}"),
        ));
    }
    let (base, m) = load(config, None)?;
    // The effect's scale: the true model's own peak on its first specimen seed.
    let (r, _) = brazil::run(&m, |_| {})?;
    let effect = Effect::at(
        cause,
        magnitude,
        r.peak_force_kn(),
        r.peak_displacement_mm(),
    )
    .ok_or_else(|| {
        bpmcal::Error::invalid(
            "cause",
            format!(
                "must be one of {}, got {cause:?}",
                synthetic::CAUSES.join(", ")
            ),
        )
    })?;
    let ds = synthetic::write(
        &Plan {
            base,
            effect,
            specimens,
            seed,
        },
        out,
    )?;
    println!(
        "{}: {} specimens, hidden {:?}, in {}",
        ds.name,
        ds.specimens.len(),
        effect,
        out.display()
    );
    Ok(())
}

/// What the calibration's progress line shows.
struct Live {
    best: f64,
    meet: usize,
    /// Platen travel of each simulation in flight [mm].
    travel: std::collections::BTreeMap<u64, f64>,
}

impl Live {
    /// At most about 50 columns: best cost, sets meeting the targets, runs in flight.
    fn line(&self) -> String {
        let mut s = if self.best.is_finite() {
            format!("best {:.3}, {} meet", self.best, self.meet)
        } else {
            "first candidate".to_string()
        };
        if !self.travel.is_empty() {
            let t: Vec<String> = self
                .travel
                .values()
                .take(4)
                .map(|x| format!("{x:.2}"))
                .collect();
            s.push_str(&format!("; running at {} mm", t.join(", ")));
        }
        s
    }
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
        let combos = bpmcal::paper::Reading::all(&axes).len();
        let sims = (combos * 2 + confirm.min(combos) * 2) as u64 * seeds.max(1);
        let pb = bar(sims, "paper --readings: simulations");
        let ranked = paper::readings(&trials, &axes, seeds, confirm, &|| pb.inc(1))?;
        pb.finish_and_clear();
        let table = paper::readings_table(&ranked, seeds);
        output::write_atomic(&dir.join("readings.md"), table.as_bytes())?;
        let j = serde_json::json!({ "seeds": seeds, "readings": ranked });
        let text = serde_json::to_string_pretty(&j).expect("json");
        output::write_atomic(&dir.join("readings.json"), text.as_bytes())?;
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
    let text = serde_json::to_string_pretty(&j).expect("json");
    output::write_atomic(&dir.join("paper.json"), text.as_bytes())?;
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

fn export(path: &Path, seed: Option<u64>, out: Option<&Path>, lsdyna: Option<&Path>) -> Result<()> {
    let (c, m) = load(path, seed)?;
    if let Some(out) = out {
        let (w, _) = brazil::specimen(&m)?;
        output::write_specimen_text(out, &w)?;
        println!(
            "{} particles, {} bonds, dt {:.4e} s: {}/packing.txt, bonds.txt",
            w.particles.len(),
            w.bonds.len(),
            w.dt,
            out.display()
        );
    }
    if let Some(dir) = lsdyna {
        std::fs::create_dir_all(dir).map_err(|e| bpmcal::Error::io(dir, e))?;
        output::write_atomic(&dir.join("bpmcal.k"), brazil::deck(&c)?.as_bytes())?;
        output::write_atomic(&dir.join("config.toml"), c.to_toml().as_bytes())?;
        println!("LS-DYNA deck (mm, ms, kg, kN): {}/bpmcal.k", dir.display());
    }
    Ok(())
}

fn import_k(deck: &Path, base: Option<PathBuf>) -> Result<()> {
    let base = match &base {
        Some(p) => Config::load(p)?,
        None => bpmcal::calibration::job::trial3()?,
    };
    let k = bpmcal::io::keyword::read(deck, &base)?;
    for r in &k.read {
        eprintln!("read {r}");
    }
    for (kw, n) in &k.ignored {
        eprintln!("ignored {kw} ({n}x): bpmcal takes nothing from it");
    }
    print!("{}", k.config.to_toml());
    Ok(())
}
