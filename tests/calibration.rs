//! The calibrator: identity tests (it recovers parameters from targets the simulator itself
//! produced), the ledger's resume, and clear errors for bad lab data and campaigns.

use bpmcal::calibration::ledger::Ledger;
use bpmcal::calibration::region::ACCEPT;
use bpmcal::calibration::{
    self, search, steps_in_parallel, Acquisition, Campaign, FreeParam, Key, RunSummary,
    SeedScatter, Simulator, Strategy,
};
use bpmcal::diagnose::synthetic;
use bpmcal::io::lab::Dataset;
use bpmcal::measure::{Measure, Test};
use bpmcal::protocols::failure::FailureMode;
use bpmcal::Config;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

fn template() -> Config {
    Config::load(Path::new("calibration/trials/trial3.toml")).unwrap()
}

/// Analytic stand-in: strength ∝ PBN_S SFA², displacement grows with strength and softens
/// with PBN; ±1 % seed noise; central-multiple above a strength ratio PBS_S / PBN_S of 0.5.
/// Calibrates `ds` from Trial 3 with `campaign` on `sim`, with an in-memory ledger.
fn calibrate(ds: &Dataset, campaign: &Campaign, sim: Simulator) -> calibration::Outcome {
    calibration::calibrate(
        ds,
        campaign,
        &template(),
        sim,
        Ledger::memory(),
        Arc::new(|_| {}),
    )
    .unwrap()
}

/// A compression test, when asked for, gives E = 2.3 PBN, UCS = 6 x strength, ν = 0.2.
fn standin(calls: Arc<AtomicUsize>) -> Simulator {
    Arc::new(move |c: &Config, tests: &[Test]| {
        calls.fetch_add(1, Ordering::SeqCst);
        let noise = seed_noise(c.seed);
        let b = &c.bond;
        let s = 0.33 * b.pbn_s * (b.sfa / 1.35).powi(2) * noise;
        let mut values = std::collections::BTreeMap::from([
            (Measure::TensileStrength, s),
            (
                Measure::PeakDisplacement,
                0.1 * s * (20.76 / b.pbn).sqrt() * noise,
            ),
        ]);
        if tests.contains(&Test::Ucs) {
            values.insert(Measure::YoungsModulus, 2.3 * b.pbn * noise);
            values.insert(Measure::Ucs, 6.0 * s);
            values.insert(Measure::PoissonRatio, 0.2);
        }
        RunSummary {
            values,
            failure_mode: if b.pbs_s / b.pbn_s > 0.5 {
                FailureMode::CentralMultiple
            } else {
                FailureMode::Central
            },
            crushing: false,
            post_peak: true,
            error: None,
            wall_s: 0.0,
            detail: Default::default(),
        }
    })
}

fn dataset(dir: &Path, strength: [f64; 2], disp: [f64; 2]) -> Dataset {
    std::fs::create_dir_all(dir).unwrap();
    std::fs::write(
        dir.join("dataset.toml"),
        format!("version = 1\nname = \"synthetic\"\n[targets]\ntensile_strength_mpa = {strength:?}\npeak_displacement_mm = {disp:?}\nfailure_mode = \"central-multiple\"\n"),
    )
    .unwrap();
    Dataset::load(dir).unwrap()
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("bpmcal-cal-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn two_free() -> Campaign {
    let mut c = Campaign::default_for(PathBuf::from("calibration/trials/trial3.toml"));
    c.free = vec![
        FreeParam::log(Key::Pbn, 5.0, 60.0),
        FreeParam::log(Key::PbnS, 5.0, 80.0),
    ];
    c.max_simulations = 300;
    c.stall_evaluations = 40;
    c
}

/// The stand-ins' seed noise: ±1 %, fixed per seed.
fn seed_noise(seed: u64) -> f64 {
    1.0 + 0.01 * (((seed * 7919) % 13) as f64 / 6.0 - 1.0)
}

/// A stand-in's Brazilian test: strength, displacement at peak and mode, split after a peak.
fn brazil(strength: f64, displacement: f64, mode: FailureMode) -> RunSummary {
    RunSummary {
        values: std::collections::BTreeMap::from([
            (Measure::TensileStrength, strength),
            (Measure::PeakDisplacement, displacement),
        ]),
        failure_mode: mode,
        crushing: false,
        post_peak: true,
        error: None,
        wall_s: 0.0,
        detail: Default::default(),
    }
}

#[test]
fn recovers_known_parameters_from_targets_the_standin_produced() {
    // Truth: PBN = 12 GPa, PBN_S = 40 MPa (trial 3 starts at 20.76 and 30).
    let calls = Arc::new(AtomicUsize::new(0));
    let sim = standin(calls.clone());
    let mut truth = template();
    truth.bond.pbn = 12.0;
    truth.bond.pbn_s = 40.0;
    let r = sim(&truth, &[Test::Brazil]);
    let (s, d) = (r.strength(), r.displacement());
    let ds = dataset(
        &scratch("identity"),
        [0.96 * s, 1.04 * s],
        [0.96 * d, 1.04 * d],
    );
    let campaign = two_free();
    let o = calibrate(&ds, &campaign, sim);
    assert!(
        o.best.meets && o.validation.meets_targets,
        "stop {:?}, best {:?}",
        o.stop,
        o.best
    );
    assert_eq!(o.stop, calibration::StopReason::TargetsMet);
    // With two targets and two free parameters the answer is unique: within the band's reach.
    assert!(
        (o.best.params[0] / 12.0 - 1.0).abs() < 0.2,
        "PBN {}",
        o.best.params[0]
    );
    assert!(
        (o.best.params[1] / 40.0 - 1.0).abs() < 0.06,
        "PBN_S {}",
        o.best.params[1]
    );
    assert!(o.simulations <= campaign.max_simulations);
    // On one thread, where nothing runs ahead, on two and on four (a thread idle beside the
    // three seeds: their next seed runs ahead) the path is the same run for run.
    let path = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let o = pool.install(|| calibrate(&ds, &campaign, standin(Arc::new(AtomicUsize::new(0)))));
        let runs: Vec<Vec<f64>> = (o.history.iter())
            .map(|e| e.runs.iter().map(|r| r.strength()).collect())
            .collect();
        (runs, o.simulations, o.best.params, o.ahead)
    };
    let one = path(1);
    assert_eq!(one.3, 0);
    for other in [path(2), path(4)] {
        assert_eq!((&one.0, one.1, &one.2), (&other.0, other.1, &other.2));
    }
}

#[test]
fn a_target_out_of_reach_is_reported_not_met_with_the_reason() {
    let calls = Arc::new(AtomicUsize::new(0));
    let ds = dataset(&scratch("unreachable"), [9.0, 10.0], [5.0, 6.0]);
    let mut campaign = two_free();
    campaign.max_simulations = 90;
    let o = calibrate(&ds, &campaign, standin(calls));
    assert!(!o.best.meets);
    assert_ne!(o.stop, calibration::StopReason::TargetsMet);
    let why = bpmcal::calibration::report::unmet(&o).join("\n");
    assert!(why.contains("displacement at peak"), "{why}");
    assert!(o.history.iter().all(|e| e.cost.is_finite()));
}

#[test]
fn an_interrupted_calibration_resumes_without_redoing_a_run_and_ends_the_same() {
    let ds = dataset(&scratch("resume-data"), [11.0, 12.0], [0.3, 0.36]);
    let mut campaign = two_free();
    campaign.max_simulations = 60;
    let full_calls = Arc::new(AtomicUsize::new(0));
    let full = calibrate(&ds, &campaign, standin(full_calls.clone()));
    let total = full_calls.load(Ordering::SeqCst);
    assert!(total > 12, "the search should take a while: {total} runs");

    // A simulator that dies after 10 runs, as a killed process would.
    let dir = scratch("resume-out");
    let ledger_path = dir.join("ledger.jsonl");
    let n = Arc::new(AtomicUsize::new(0));
    let inner = standin(Arc::new(AtomicUsize::new(0)));
    let dying: Simulator = {
        let n = n.clone();
        Arc::new(move |c: &Config, t: &[Test]| {
            if n.fetch_add(1, Ordering::SeqCst) >= 10 {
                panic!("killed");
            }
            inner(c, t)
        })
    };
    let campaign2 = campaign.clone();
    let ds2 = ds.clone();
    let lp = ledger_path.clone();
    let died = std::thread::spawn(move || {
        let ledger = Ledger::open(&lp, false).unwrap();
        calibration::calibrate(
            &ds2,
            &campaign2,
            &template(),
            dying,
            ledger,
            Arc::new(|_| {}),
        )
        .map(|_| ())
    })
    .join();
    assert!(died.is_err(), "the first attempt must die");
    let saved = std::fs::read_to_string(&ledger_path)
        .unwrap()
        .lines()
        .count();
    assert!((9..=10).contains(&saved), "{saved} runs in the ledger");

    // The resumed run simulates no run the ledger holds, and none twice. (How many it runs
    // ahead on an idle thread depends on which runs the ledger holds, so its count is not
    // the full run's less the saved ones.)
    let saved_keys: Vec<String> = std::fs::read_to_string(&ledger_path)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap()["key"].to_string())
        .map(|k| k.trim_matches('"').to_string())
        .collect();
    let resumed = Arc::new(std::sync::Mutex::new(Vec::new()));
    let recording: Simulator = {
        let (resumed, inner) = (resumed.clone(), standin(Arc::new(AtomicUsize::new(0))));
        Arc::new(move |c: &Config, t: &[Test]| {
            let key = calibration::ledger::key(&c.to_toml(), t);
            resumed.lock().unwrap().push(key);
            inner(c, t)
        })
    };
    let ledger = Ledger::open(&ledger_path, true).unwrap();
    assert_eq!(ledger.len(), saved);
    let again = calibration::calibrate(
        &ds,
        &campaign,
        &template(),
        recording,
        ledger,
        Arc::new(|_| {}),
    )
    .unwrap();
    let mut resumed = resumed.lock().unwrap().clone();
    assert!(!resumed.is_empty());
    assert!(
        resumed.iter().all(|k| !saved_keys.contains(k)),
        "a finished run was redone"
    );
    let n = resumed.len();
    resumed.sort();
    resumed.dedup();
    assert_eq!(resumed.len(), n, "a run was made twice");
    assert_eq!(again.simulations, full.simulations);
    assert_eq!(again.best.params, full.best.params);
    assert_eq!(again.history.len(), full.history.len());
    assert_eq!(again.stop, full.stop);
}

/// A dataset folder with `dataset.toml`, and `specimens.csv` and `curves/a.csv` where given.
fn lab_folder(name: &str, dataset: &str, specimens: Option<&str>, curve: Option<&str>) -> PathBuf {
    let d = scratch(name);
    std::fs::create_dir_all(d.join("curves")).unwrap();
    std::fs::write(d.join("dataset.toml"), dataset).unwrap();
    if let Some(t) = specimens {
        std::fs::write(d.join("specimens.csv"), t).unwrap();
    }
    if let Some(t) = curve {
        std::fs::write(d.join("curves/a.csv"), t).unwrap();
    }
    d
}

#[test]
fn a_curve_alone_gives_the_strength_and_the_displacement_at_its_peak() {
    let d = lab_folder(
        "lab-curve",
        "version = 1\nname = \"x\"\n[targets]\nfailure_mode = \"central\"\n",
        Some("id,diameter_mm,thickness_mm,curve\nA,50,25,curves/a.csv\n"),
        Some("displacement_mm,force_kn\n0.0,0.0\n0.5,19.0\n0.6,10.0\n"),
    );
    let ok = Dataset::load(&d).unwrap();
    let s = ok.targets.range(Measure::TensileStrength).unwrap();
    // 2 P / (pi D t) = 2 x 19 kN / (pi x 50 x 25 mm^2) = 9.677 MPa, derived from the curve.
    assert!((s[0] - 9.677).abs() < 1e-3 && s[0] == s[1], "{s:?}");
    assert_eq!(
        ok.targets.range(Measure::PeakDisplacement),
        Some([0.5, 0.5])
    );
}

/// dataset.toml, specimens.csv, curves/a.csv, and what the error names.
type LabCase<'a> = (&'a str, Option<String>, Option<&'a str>, &'a [&'a str]);

#[test]
fn bad_lab_data_and_campaigns_get_clear_errors() {
    let mode = "version = 1\nname = \"x\"\n[targets]\nfailure_mode = \"central\"\n";
    let header = "id,diameter_mm,thickness_mm,curve";
    let labs: [LabCase; 5] = [
        (
            mode,
            Some(format!("{header}\nA,50,25,curves/a.csv\n")),
            Some("displacement_mm,force_kn\n0.0,0.0\n0.1,abc\n0.2,3.0\n"),
            &["a.csv:3", "force_kn"],
        ),
        (
            mode,
            Some(format!("{header}\nA,-50,25,\n")),
            None,
            &["specimens.csv", "diameter_mm", "> 0 mm"],
        ),
        (
            mode,
            Some(format!("{header},tensile_strength_mpa\nA,50,25,,0\n")),
            None,
            &["specimens.csv", "tensile_strength_mpa", "> 0 MPa"],
        ),
        (
            "version = 1\nname = \"x\"\n[targets]\nfailure_mode = \"splits\"\n",
            None,
            None,
            &["dataset.toml", "failure_mode", "central-multiple"],
        ),
        (
            "version = 1\nname = \"x\"\n[targets]\ntensile_strength = [1, 2]\n",
            None,
            None,
            &["dataset.toml", "line 4", "tensile_strength"],
        ),
    ];
    for (i, (dataset, specimens, curve, names)) in labs.iter().enumerate() {
        let d = lab_folder(
            &format!("bad-lab-{i}"),
            dataset,
            specimens.as_deref(),
            *curve,
        );
        let e = Dataset::load(&d).unwrap_err().to_string();
        assert!(names.iter().all(|n| e.contains(n)), "case {i}: {e}");
    }

    let c = scratch("bad-campaign");
    std::fs::create_dir_all(&c).unwrap();
    let camp = c.join("cal.toml");
    let tpl = std::fs::canonicalize("calibration/trials/trial3.toml").unwrap();
    // (the [[free]] entry, what the error names)
    let campaigns: [(&str, &[&str]); 2] = [
        (
            "key = \"bond.pbn\"\nmin = 30.0\nmax = 10.0",
            &["cal.toml", "free[0] (bond.pbn)", "min < max"],
        ),
        (
            "key = \"bond.pbx\"\nmin = 1.0\nmax = 10.0",
            &["cal.toml", "bond.pbx", "line"],
        ),
    ];
    for (free, names) in campaigns {
        let text = format!("version = 1\ntemplate = {tpl:?}\n[[free]]\n{free}\n");
        std::fs::write(&camp, text).unwrap();
        let e = Campaign::load(&camp).unwrap_err().to_string();
        assert!(names.iter().all(|n| e.contains(n)), "{free}: {e}");
    }
}

#[test]
#[cfg_attr(
    not(feature = "physics"),
    ignore = "physics tier: cargo test --release --features physics"
)]
fn recovers_the_bond_strength_of_a_small_real_disc_from_its_own_results() {
    // Targets from the simulator itself at PBN_S = 10 MPa (seeds 1, 2); the search starts at 20.
    let truth = Config::load(Path::new("tests/data/small_disc.toml")).unwrap();
    let sim = calibration::simulator();
    let runs: Vec<RunSummary> = [1, 2]
        .iter()
        .map(|&s| {
            let mut c = truth.clone();
            c.seed = s;
            sim(&c, &[Test::Brazil])
        })
        .collect();
    assert!(runs.iter().all(|r| r.error.is_none()), "{runs:?}");
    let (m, sd) = bpmcal::math::mean_sd(&runs.iter().map(|r| r.strength()).collect::<Vec<_>>());
    let half = (0.1 * m).max(3.0 * sd);
    let dir = scratch("real-disc");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("dataset.toml"),
        format!(
            "version = 1\nname = \"self\"\n[targets]\ntensile_strength_mpa = [{}, {}]\n",
            m - half,
            m + half
        ),
    )
    .unwrap();
    let ds = Dataset::load(&dir).unwrap();
    let mut start = truth.clone();
    start.bond.pbn_s = 20.0;
    let mut campaign = Campaign::default_for(PathBuf::from("tests/data/small_disc.toml"));
    campaign.seeds = vec![1, 2];
    campaign.max_seeds = 4;
    campaign.validation_seeds = vec![11, 12, 13, 14];
    campaign.max_simulations = 40;
    campaign.strategy = Strategy::Steps;
    campaign.design = Some(0);
    campaign.free = vec![FreeParam::log(Key::PbnS, 3.0, 40.0)];
    let o = calibration::calibrate(
        &ds,
        &campaign,
        &start,
        sim,
        Ledger::memory(),
        Arc::new(|_| {}),
    )
    .unwrap();
    // best.toml reproduces the best set bit for bit: its text reloads to the same config, and
    // simulating it gives the search's result on its first seed.
    let text = o.best_config.to_toml();
    let back = Config::from_toml(&text, Path::new("best.toml")).unwrap();
    assert_eq!(back, o.best_config);
    let again = calibration::simulator()(&back, &[Test::Brazil]);
    assert_eq!(again.values, o.best.runs[0].values);
    assert!(o.best.meets, "best {:?}", o.best);
    assert!(
        (o.best.params[0] / 10.0 - 1.0).abs() < 0.15,
        "PBN_S {} (truth 10)",
        o.best.params[0]
    );
}

fn material_dataset(dir: &Path, material: &str) -> Result<Dataset, String> {
    std::fs::create_dir_all(dir).unwrap();
    std::fs::write(
        dir.join("dataset.toml"),
        format!("version = 1\nname = \"m\"\n[material]\n{material}\n[targets]\ntensile_strength_mpa = [12.0, 14.0]\nfailure_mode = \"central-multiple\"\n"),
    )
    .unwrap();
    Dataset::load(dir).map_err(|e| e.to_string())
}

#[test]
fn material_values_named_as_targets_become_ranges_and_the_rest_stay_informative() {
    let dir = scratch("material");
    let ds = material_dataset(
        &dir,
        "youngs_modulus_gpa = 27.6\npoisson_ratio = 0.25\nucs_mpa = 80.0\ntargets = [\"youngs_modulus_gpa\"]\ntolerance = 0.05",
    )
    .unwrap();
    let e = ds.targets.get(Measure::YoungsModulus).unwrap();
    assert!((e.range[0] - 26.22).abs() < 1e-9 && (e.range[1] - 28.98).abs() < 1e-9);
    assert_eq!(ds.targets.tests(), vec![Test::Brazil, Test::Ucs]);
    assert_eq!(
        ds.informative(),
        vec![(Measure::PoissonRatio, 0.25), (Measure::Ucs, 80.0)]
    );
    // Without `targets`, every material value is informative and no compression test runs.
    let plain = material_dataset(&dir, "youngs_modulus_gpa = 27.6").unwrap();
    assert_eq!(plain.targets.tests(), vec![Test::Brazil]);
    assert_eq!(plain.informative(), vec![(Measure::YoungsModulus, 27.6)]);
    for (material, needle) in [
        (
            "targets = [\"youngs_modulus_gpa\"]",
            "which [material] does not give",
        ),
        (
            "ucs_mpa = 80.0\ntargets = [\"ucs\"]",
            "must be one of youngs_modulus_gpa, poisson_ratio, ucs_mpa",
        ),
        (
            "ucs_mpa = 80.0\ntargets = [\"tensile_strength_mpa\"]",
            "must be one of",
        ),
        (
            "ucs_mpa = 80.0\ntargets = [\"ucs_mpa\", \"ucs_mpa\"]",
            "twice",
        ),
        (
            "ucs_mpa = 80.0\ntargets = [\"ucs_mpa\"]\ntolerance = 1.5",
            "material.tolerance",
        ),
        ("ucs_mpa = -3.0\ntargets = [\"ucs_mpa\"]", "must be > 0"),
    ] {
        let e = material_dataset(&dir, material).unwrap_err();
        assert!(
            e.contains(needle) && e.contains("dataset.toml"),
            "{material}: {e}"
        );
    }
}

#[test]
fn a_modulus_target_runs_the_compression_test_and_pins_the_bond_stiffness() {
    // Strength alone leaves PBN free; E = 27.6 GPa ± 5 % pins it at 12 GPa in the stand-in.
    let dir = scratch("modulus");
    let ds = material_dataset(
        &dir,
        "youngs_modulus_gpa = 27.6\nucs_mpa = 80.0\ntargets = [\"youngs_modulus_gpa\"]\ntolerance = 0.05",
    )
    .unwrap();
    let o = calibrate(&ds, &two_free(), standin(Arc::new(AtomicUsize::new(0))));
    assert!(o.best.meets, "stop {:?}, best {:?}", o.stop, o.best);
    let e = o.best.stat(Measure::YoungsModulus).0;
    assert!((e / 27.6 - 1.0).abs() < 0.05, "E {e}");
    assert!(
        (o.best.params[0] / 12.0 - 1.0).abs() < 0.06,
        "PBN {}",
        o.best.params[0]
    );
    let md = calibration::report::summary_md(&o);
    assert!(
        md.contains("Young's modulus (GPa) | 26.22-28.98 (material ± tolerance)"),
        "{md}"
    );
    assert!(md.contains("UCS: lab 80.00 MPa; model"), "{md}");
    let j = calibration::report::outcome_json(&o);
    assert!(
        j["youngs_modulus_gpa"].as_f64().is_some()
            && j["validation"]["ucs_mpa_mean"].as_f64().is_some()
    );
    assert_eq!(j["informative"]["ucs_mpa"], 80.0);
    assert!(calibration::report::history_csv(&o).starts_with("evaluation,bond.pbn,bond.pbn_s,tensile_strength_mpa,tensile_strength_mpa_sd,peak_displacement_mm,peak_displacement_mm_sd,youngs_modulus_gpa,"));
}

/// A UCS target beyond the model's UCS/BTS ratio: the stand-in's UCS is 6 times its strength,
/// and a strength of 12-14 MPa with a UCS of 100 MPa ± 5 % asks for at least 95 / 14 = 6.79.
/// The report names the ratio the search reached and what the UCS band cost the strength.
#[test]
fn a_ucs_beyond_the_models_ratio_is_reported_with_the_ratio_it_reached() {
    let dir = scratch("ratio");
    let ds = material_dataset(
        &dir,
        "ucs_mpa = 100.0\ntargets = [\"ucs_mpa\"]\ntolerance = 0.05",
    )
    .unwrap();
    let mut campaign = two_free();
    campaign.max_simulations = 60;
    let o = calibrate(&ds, &campaign, standin(Arc::new(AtomicUsize::new(0))));
    assert!(!o.best.meets);
    let why = calibration::report::unmet(&o).join("\n");
    let line = why
        .lines()
        .find(|l| l.starts_with("UCS and strength pulled against each other"))
        .unwrap_or_else(|| panic!("{why}"));
    assert!(line.contains("lay in 12-14 MPa"), "{line}");
    assert!(line.contains("the bands ask for at least 6.79"), "{line}");
    let ratio: f64 = line.split("UCS/BTS ").nth(1).unwrap()[..4].parse().unwrap();
    assert!((ratio - 6.0).abs() < 0.01, "{line}");
    let least: f64 = line.split("had a strength of ").nth(1).unwrap()[..5]
        .parse()
        .unwrap();
    assert!(least >= 95.0 / 6.0 - 0.01, "{line}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_real_simulator_runs_both_tests_on_one_config_as_the_protocols_do() {
    let c = Config::load(Path::new("tests/data/tiny_disc.toml")).unwrap();
    let r = calibration::simulator()(&c, &[Test::Brazil, Test::Ucs]);
    assert!(r.error.is_none(), "{r:?}");
    let m = bpmcal::Model::from_config(&c).unwrap();
    let (b, _) = bpmcal::protocols::brazil::run(&m, |_| {}).unwrap();
    let (u, _) = bpmcal::protocols::ucs::run(&m, |_| {}).unwrap();
    assert_eq!(
        r.get(Measure::TensileStrength),
        Some(b.tensile_strength_mpa())
    );
    assert_eq!(
        r.get(Measure::PeakDisplacement),
        Some(b.peak_displacement_mm())
    );
    assert_eq!(r.get(Measure::Ucs), Some(u.ucs_mpa()));
    assert_eq!(r.get(Measure::YoungsModulus), Some(u.youngs_modulus_gpa()));
    assert_eq!(r.get(Measure::PoissonRatio), Some(u.poisson_ratio));
    assert_eq!(r.failure_mode, b.failure.mode);
    // The ledger keys the two kinds of run apart.
    let text = c.to_toml();
    assert_ne!(
        calibration::ledger::key(&text, &[Test::Brazil]),
        calibration::ledger::key(&text, &[Test::Brazil, Test::Ucs])
    );
}

/// The stand-in with a seed noise of ±`spread` on both measures instead of ±1 %.
fn noisy(spread: f64) -> Simulator {
    let inner = standin(Arc::new(AtomicUsize::new(0)));
    Arc::new(move |c: &Config, tests: &[Test]| {
        let mut r = inner(c, tests);
        let z = ((c.seed * 7919) % 13) as f64 / 6.0 - 1.0;
        for v in r.values.values_mut() {
            *v *= 1.0 + spread * z;
        }
        r
    })
}

/// The objective of `campaign` on `ds` from `template`, with no budget and a fresh book.
fn objective(
    template: &Config,
    campaign: &Campaign,
    ds: &Dataset,
    sim: Simulator,
) -> bpmcal::calibration::objective::Objective {
    use bpmcal::calibration::objective::{Book, Objective};
    Objective {
        template: template.clone(),
        free: campaign.free.clone(),
        targets: ds.targets.clone(),
        weights: campaign.weights.clone(),
        seeds: campaign.seeds.clone(),
        more_seeds: campaign.more_seeds(),
        simulator: sim,
        book: Arc::new(std::sync::Mutex::new(Book::new(Ledger::memory(), None, 0))),
        on_eval: Arc::new(|_| {}),
        held_out: false,
        tie: None,
    }
}

/// The strengths `sim` gives `truth` on `seeds`.
fn strengths(sim: &Simulator, truth: &Config, seeds: &[u64]) -> Vec<f64> {
    seeds
        .iter()
        .map(|&s| {
            let mut c = truth.clone();
            c.seed = s;
            sim(&c, &[Test::Brazil]).strength()
        })
        .collect()
}

/// A strength band about the 90 % interval of `values`' mean, from the mean less `below` to
/// the mean plus `above` interval half-widths, and a wide displacement band.
fn straddled(values: &[f64], below: f64, above: f64, name: &str) -> Dataset {
    let (a, b) = bpmcal::calibration::met::interval(values);
    let (m, w) = (0.5 * (a + b), 0.5 * (b - a));
    dataset(
        &scratch(name),
        [m - below * w, m + above * w],
        [0.01, 100.0],
    )
}

/// PBN_S 30 on the 5 % noisy stand-in, and a band whose edge its three-seed interval
/// straddles (its low edge at the 3-seed mean less 0.6 of the interval's half-width, its
/// high edge far off), in `name`; the campaign frees PBN_S alone.
fn open_band(name: &str) -> (Simulator, Config, Dataset, Campaign, Vec<f64>) {
    let sim = noisy(0.05);
    let mut truth = template();
    truth.bond.pbn_s = 30.0;
    let three = strengths(&sim, &truth, &[1, 2, 3]);
    let ds = straddled(&three, 0.6, 3.0, name);
    let mut campaign = two_free();
    campaign.free.truncate(1);
    campaign.free[0] = FreeParam::log(Key::PbnS, 5.0, 80.0);
    (sim, truth, ds, campaign, three)
}

#[test]
fn seeds_are_added_where_the_verdict_is_open_and_nowhere_else() {
    use bpmcal::calibration::met::{self, Verdict};
    let (sim, truth, ds, campaign, three) = open_band("adaptive");
    let t = ds.targets.get(Measure::TensileStrength).unwrap();
    assert_eq!(met::verdict(t, &three), Verdict::Open);
    let obj = objective(&truth, &campaign, &ds, sim.clone());
    assert_eq!(campaign.more_seeds(), vec![4, 5, 6, 7, 8]);
    let u = campaign.free[0].coord(30.0);
    let e = obj.evaluate(&[u]).unwrap();
    assert!(e.runs.len() > 3, "{} seeds", e.runs.len());
    // The verdict is that of every seed run, and seeds stop once it is decided.
    let all: Vec<f64> = e.runs.iter().map(|r| r.strength()).collect();
    let v = met::verdict(t, &all);
    assert_eq!(e.meets, v == Verdict::Met);
    assert!(
        v != Verdict::Open || e.runs.len() == 8,
        "{v:?} at {}",
        e.runs.len()
    );
    // The cost is the one of the three common seeds.
    let common = bpmcal::calibration::score(&e.runs[..3], &ds.targets, &campaign.weights).0;
    assert_eq!(e.cost, common);
    // A candidate far from the band runs its three seeds only.
    let far = obj.evaluate(&[campaign.free[0].coord(8.0)]).unwrap();
    assert_eq!(far.runs.len(), 3);
}

#[test]
fn a_seed_run_ahead_on_an_idle_thread_is_replayed_when_asked_for_and_changes_no_result() {
    // The open band of the test above: the candidate goes on to more seeds.
    let (sim, truth, ds, campaign, _) = open_band("ahead");
    let counting = |calls: &Arc<AtomicUsize>| -> Simulator {
        let (calls, inner) = (calls.clone(), sim.clone());
        Arc::new(move |c: &Config, t: &[Test]| {
            calls.fetch_add(1, Ordering::SeqCst);
            inner(c, t)
        })
    };
    let pool = |n| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap()
    };
    let calls = Arc::new(AtomicUsize::new(0));
    let obj = objective(&truth, &campaign, &ds, counting(&calls));
    let count = || {
        let b = obj.book.lock().unwrap();
        (
            calls.load(Ordering::SeqCst),
            b.fresh,
            b.ahead.len(),
            b.ledger.len(),
        )
    };
    // Three seeds on two threads leave one idle at the end: seed 4 runs beside seed 3.
    let first = pool(2)
        .install(|| obj.runs(&truth, &[1, 2, 3], &[4, 5]))
        .unwrap();
    assert_eq!(count(), (4, 3, 1, 4));
    // Asked for, seed 4 is replayed from the ledger and counts as run here; seed 5, the one
    // left to run, would leave a thread idle, so seed 6 runs ahead beside it.
    let next = pool(2).install(|| obj.runs(&truth, &[4, 5], &[6])).unwrap();
    assert_eq!(count(), (6, 5, 1, 6));
    // With every seed in the ledger nothing runs, so nothing runs ahead either.
    pool(2)
        .install(|| obj.runs(&truth, &[1, 2, 3], &[7]))
        .unwrap();
    assert_eq!(count(), (6, 5, 1, 6));
    // The same values as on one thread, where nothing runs ahead.
    let calls1 = Arc::new(AtomicUsize::new(0));
    let alone = objective(&truth, &campaign, &ds, counting(&calls1));
    let one = pool(1)
        .install(|| alone.runs(&truth, &[1, 2, 3, 4, 5], &[6]))
        .unwrap();
    assert_eq!(calls1.load(Ordering::SeqCst), 5);
    let values = |r: &[RunSummary]| r.iter().map(|x| x.strength()).collect::<Vec<_>>();
    assert_eq!(values(&one), values(&[first, next].concat()));
    // A run that steps on every thread leaves none idle: nothing runs ahead of a disc of
    // 4096 particles or more (finer particles), nor of a test on the template's cylinder.
    let mut fine = truth.clone();
    (fine.specimen.r_min_mm, fine.specimen.r_max_mm) = (1.1, 1.2);
    assert!(steps_in_parallel(&fine, &[Test::Brazil]));
    assert!(steps_in_parallel(&truth, &[Test::Ucs]));
    assert!(!steps_in_parallel(&truth, &[Test::Brazil]));
    let calls_fine = Arc::new(AtomicUsize::new(0));
    let obj_fine = objective(&fine, &campaign, &ds, counting(&calls_fine));
    pool(2)
        .install(|| obj_fine.runs(&fine, &[1, 2, 3], &[4, 5]))
        .unwrap();
    assert_eq!(calls_fine.load(Ordering::SeqCst), 3);
    assert!(obj_fine.book.lock().unwrap().ahead.is_empty());
    // A candidate takes the same seeds to the same verdict on one thread and on two.
    let u = [campaign.free[0].coord(30.0)];
    let on = |n| {
        let obj = objective(&truth, &campaign, &ds, sim.clone());
        let e = pool(n).install(|| obj.evaluate(&u)).unwrap();
        let ahead = obj.book.lock().unwrap().ahead.len();
        (values(&e.runs), e.cost, e.meets, ahead)
    };
    let (two, single) = (on(2), on(1));
    assert!(two.0.len() > 3, "{} seeds", two.0.len());
    assert_eq!((&two.0, two.1, two.2), (&single.0, single.1, single.2));
    assert_eq!(single.3, 0);
}

#[test]
fn the_design_finds_targets_far_from_the_start() {
    // Truth: PBN 50 GPa, PBN_S 6 MPa, far from trial 3's 20.76 GPa and 30 MPa; bands of ±4 %
    // (at ±2 % the stand-in's 1.2 % seed sd leaves the held-out interval a 0.8 % window).
    let sim = noisy(0.01);
    let mut truth = template();
    truth.bond.pbn = 50.0;
    truth.bond.pbn_s = 6.0;
    truth.bond.pbs_s = 12.0;
    // The targets centre on the truth's mean over the search's and the held-out seeds.
    let (mut s, mut d) = (0.0, 0.0);
    for seed in (1..=8).chain(101..=108) {
        truth.seed = seed;
        let r = sim(&truth, &[Test::Brazil]);
        s += r.strength() / 16.0;
        d += r.displacement() / 16.0;
    }
    let ds = dataset(
        &scratch("design"),
        [0.96 * s, 1.04 * s],
        [0.96 * d, 1.04 * d],
    );
    let mut campaign = two_free();
    campaign.max_simulations = 150;
    campaign.stall_evaluations = 8;
    let run = |design: usize| {
        let mut c = campaign.clone();
        c.strategy = Strategy::Steps;
        c.design = Some(design);
        calibrate(&ds, &c, sim.clone())
    };
    let with = run(16);
    assert!(with.meets(), "stop {:?}, best {:?}", with.stop, with.best);
    // 16 points and the template, then the best 4 again with their strengths scaled.
    assert_eq!(with.screened.len(), 21);
    assert!(with.simulations <= 150, "{}", with.simulations);
    assert!(
        (with.best.params[0] / 50.0 - 1.0).abs() < 0.15,
        "PBN {}",
        with.best.params[0]
    );
    assert!(
        (with.best.params[1] / 6.0 - 1.0).abs() < 0.1,
        "PBN_S {}",
        with.best.params[1]
    );
}

/// The recovery study of `rocks` rocks from at most `draws` draws of seed 1, on the
/// reference dataset, campaign and template of `study`, written to `out`.
fn recover(
    (reference, campaign, template): (&Dataset, &Campaign, &Config),
    (rocks, draws): (usize, usize),
    sim: Simulator,
    out: &Path,
    resume: bool,
) -> calibration::recovery::Study {
    let plan = calibration::recovery::Plan {
        rocks,
        draws,
        seed: 1,
        screen_only: false,
    };
    calibration::recovery::run(
        reference,
        campaign,
        template,
        plan,
        sim,
        out,
        resume,
        &|_, _, _| {},
    )
    .unwrap()
}

#[test]
fn the_recovery_study_meets_rocks_made_over_the_default_bounds_on_a_standin() {
    // The study's pipeline on the stand-in: rocks drawn over the default campaign's six
    // bounds, the granite's relative band widths and its mode target, 150 simulations each.
    let reference = Dataset::load(Path::new("lab_data/gemencheh_granite")).unwrap();
    let campaign = Campaign::default_for(PathBuf::from("calibration/trials/trial3.toml"));
    let out = scratch("recovery");
    let template = template();
    let inputs = (&reference, &campaign, &template);
    let counted = |calls: &Arc<AtomicUsize>| -> Simulator {
        let (calls, inner) = (calls.clone(), noisy(0.01));
        Arc::new(move |c: &Config, t: &[Test]| {
            calls.fetch_add(1, Ordering::SeqCst);
            inner(c, t)
        })
    };
    // The screening alone finds the rocks and calibrates none.
    let screening = Arc::new(AtomicUsize::new(0));
    let plan = calibration::recovery::Plan {
        rocks: 5,
        draws: 8,
        seed: 1,
        screen_only: true,
    };
    let screen = calibration::recovery::run(
        &reference,
        &campaign,
        &template,
        plan,
        counted(&screening),
        &out,
        false,
        &|_, _, _| {},
    )
    .unwrap();
    assert_eq!((screen.found(), screen.rocks.len()), (5, 0));
    let table = std::fs::read_to_string(out.join("recovery.md")).unwrap();
    assert!(table.contains("(5 more found, not calibrated)"), "{table}");
    // Resumed, it replays the screening and calibrates them: no screening run is redone.
    let screened = screening.load(Ordering::SeqCst);
    let calibrating = Arc::new(AtomicUsize::new(0));
    let study = recover(inputs, (5, 8), counted(&calibrating), &out, true);
    let simulations: usize = (study.rocks.iter())
        .map(|r| r.outcome.simulations + r.outcome.ahead)
        .sum();
    assert_eq!(calibrating.load(Ordering::SeqCst), simulations);
    assert!(screened > 0);
    let table = std::fs::read_to_string(out.join("recovery.md")).unwrap();
    // At 1 % seed noise every draw the stand-in splits is a rock of the study.
    assert_eq!(study.rocks.len(), 5, "{table}");
    for r in &study.rocks {
        // Bands as narrow as the granite's: ±8.9 % and ±10.8 % about the rock's own means.
        let s = r.targets.get(Measure::TensileStrength).unwrap();
        assert!((s.half() / s.centre() - 0.855 / 9.565).abs() < 1e-9);
        assert!(r.outcome.simulations <= 150, "{}", r.outcome.simulations);
    }
    let met = study.rocks.iter().filter(|r| r.outcome.meets()).count();
    assert!(met >= 4, "{met} of 5 met\n{table}");
    // Each rock keeps its hidden set beside its calibration.
    let truth = Config::load(&out.join("rock_1/truth.toml")).unwrap();
    assert_eq!(truth.bond.pbn, study.rocks[0].truth[0]);
    assert!(table.contains(&format!("{met} of 5 rocks met")), "{table}");
    // A resumed study replays every run: the stand-in is never called.
    let calls = Arc::new(AtomicUsize::new(0));
    let again = recover(inputs, (5, 8), counted(&calls), &out, true);
    assert_eq!(calls.load(Ordering::SeqCst), 0);
    // The same draws passed over for the same reasons, and the same rocks found (the table's
    // wall times differ).
    let passed = |s: &calibration::recovery::Study| -> Vec<_> {
        s.draws.iter().map(|d| d.passed.clone()).collect()
    };
    assert_eq!(passed(&again), passed(&study));
    assert_eq!(passed(&screen), passed(&study));
    for (a, b) in again.rocks.iter().zip(&study.rocks) {
        assert_eq!(a.outcome.best.params, b.outcome.best.params);
        assert_eq!(a.outcome.simulations, b.outcome.simulations);
    }
}

#[test]
fn a_real_rock_made_on_the_tiny_disc_is_met_by_its_calibration() {
    // The recovery study's pipeline on the real simulator, small: the tiny disc (154
    // particles), one factor on both strengths free over 3-30 MPa, targets from seeds
    // 201-206, 2 search seeds (up to 4), 4 held out. The tiny disc scatters 12-16 % from seed
    // to seed, so bands as narrow as the granite's (±8.9 %) cannot hold the interval of 4
    // seeds (every draw of seed 1 is passed over so); the reference bands here are ±25 %.
    // No mode target: on the tiny disc `central` and `non-central` are a coin at every
    // strength tried, so 4 held-out seeds would judge the coin (a 2-2 tie meets no mode).
    let dir = scratch("real-rock-reference");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("dataset.toml"),
        "version = 1\nname = \"wide\"\n[targets]\ntensile_strength_mpa = [7.5, 12.5]\npeak_displacement_mm = [0.75, 1.25]\n",
    )
    .unwrap();
    let reference = Dataset::load(&dir).unwrap();
    let mut campaign = Campaign::default_for(PathBuf::from("tests/data/tiny_disc.toml"));
    campaign.free = vec![FreeParam::log(Key::Strengths, 3.0, 30.0)];
    campaign.seeds = vec![1, 2];
    campaign.max_seeds = 4;
    campaign.validation_seeds = vec![11, 12, 13, 14];
    campaign.max_simulations = 30;
    campaign.strategy = Strategy::Steps;
    campaign.design = Some(0);
    campaign.stall_evaluations = 4;
    let template = Config::load(Path::new("tests/data/tiny_disc.toml")).unwrap();
    let out = scratch("real-rock");
    let inputs = (&reference, &campaign, &template);
    let study = recover(inputs, (1, 6), calibration::simulator(), &out, false);
    let table = std::fs::read_to_string(out.join("recovery.md")).unwrap();
    assert_eq!(study.rocks.len(), 1, "{table}");
    let rock = &study.rocks[0];
    assert!(rock.outcome.meets(), "{table}");
    assert!(rock.outcome.simulations <= 30, "{table}");
    // Every draw passed over says why, and the rock is the last draw looked at.
    assert!(study.draws[..study.draws.len() - 1]
        .iter()
        .all(|d| d.passed.is_some()));
    assert!(study.draws.last().unwrap().passed.is_none());
}

#[test]
fn a_draw_is_a_rock_of_the_study_only_when_it_splits_and_its_scatter_fits_the_band() {
    use bpmcal::calibration::recovery::{screen, Passed};
    use bpmcal::io::lab::{Source, Target, Targets};
    // A strength only: the bands below are on the strength.
    let run = |strength: f64, mode: FailureMode| {
        let mut r = brazil(strength, 0.0, mode);
        r.values.remove(&Measure::PeakDisplacement);
        r
    };
    let band = |lo: f64, hi: f64| Targets {
        ranges: vec![Target {
            measure: Measure::TensileStrength,
            range: [lo, hi],
            source: Source::Targets,
        }],
        failure_mode: None,
    };
    // Six seeds at 9, 10, 11 MPa twice: sd 0.894, so at 8 seeds the interval is
    // ±1.895 x 0.894 / √8 = ±0.599 MPa, inside a band of ±0.855 and outside one of ±0.5.
    let split: Vec<RunSummary> = [9.0, 10.0, 11.0, 9.0, 10.0, 11.0]
        .iter()
        .map(|&x| run(x, FailureMode::CentralMultiple))
        .collect();
    assert_eq!(screen(&split, &band(9.145, 10.855), 8), None);
    match screen(&split, &band(9.5, 10.5), 8) {
        Some(Passed::Scatters(Measure::TensileStrength, w, h)) => {
            assert!(
                (w - 0.599).abs() < 1e-3 && (h - 0.5).abs() < 1e-12,
                "{w} {h}"
            )
        }
        other => panic!("{other:?}"),
    }
    // Four of six seeds non-central: no valid Brazilian test, whatever its scatter.
    let mut skew = split.clone();
    for r in &mut skew[..4] {
        r.failure_mode = FailureMode::NonCentral;
    }
    assert_eq!(
        screen(&skew, &band(9.145, 10.855), 8),
        Some(Passed::NotSplit(Some(FailureMode::NonCentral)))
    );
}

#[test]
fn pbn_is_held_to_the_lab_modulus_by_the_affine_modulus_of_each_candidate() {
    // The lab gives E but no E target: PBN leaves the search and follows E. The stand-in's
    // template gives E = 2.3 x 20.76 GPa, so at the template's SFA and MAXGAP PBN is 27.6 / 2.3.
    let dir = scratch("tie");
    let ds = material_dataset(&dir, "youngs_modulus_gpa = 27.6").unwrap();
    let o = calibrate(&ds, &two_free(), standin(Arc::new(AtomicUsize::new(0))));
    assert!(o.free.iter().all(|f| f.key != Key::Pbn), "{:?}", o.free);
    let tie = o.tie.clone().expect("PBN is tied to E");
    let noise = tie.template_gpa / (2.3 * 20.76);
    assert!((noise - 1.0).abs() <= 0.01, "stand-in noise {noise}");
    let pbn = o.best_config.bond.pbn;
    assert!((pbn * noise / 12.0 - 1.0).abs() < 1e-9, "PBN {pbn}");
    let summary = calibration::report::summary_md(&o);
    assert!(summary.contains("PBN is held to the lab's E 27.60 GPa"));
    // The report sets the best set's own E beside the lab's: what the tie missed by.
    let e = (o.compression.as_ref())
        .and_then(|r| r.get(Measure::YoungsModulus))
        .expect("the best set's compression test");
    let missed = format!(
        "gives E {e:.2} GPa, {:+.1} % from the lab's",
        100.0 * (e / 27.6 - 1.0)
    );
    assert!(summary.contains(&missed), "{missed}\n{summary}");
    // Away from the template, PBN moves so that the expected E stays the lab's.
    let mut c = template();
    c.bond.sfa = 1.0;
    c.bond.maxgap = -0.4;
    tie.apply(&mut c);
    assert!((tie.expected_gpa(&c).unwrap() / 27.6 - 1.0).abs() < 1e-9);
    assert!(
        c.bond.pbn > 2.0 * pbn,
        "a thinner, sparser network needs a stiffer bond: PBN {}",
        c.bond.pbn
    );
    // Its compression tests (the template's for the tie, the best set's for E, ν and UCS) go
    // to the ledger with the candidates' runs: a resumed calibration runs nothing again.
    let path = dir.join("out/ledger.jsonl");
    let run = |resume: bool, calls: &Arc<AtomicUsize>| {
        calibration::calibrate(
            &ds,
            &two_free(),
            &template(),
            standin(calls.clone()),
            Ledger::open(&path, resume).unwrap(),
            Arc::new(|_| {}),
        )
        .unwrap()
    };
    let (first, again) = (Arc::new(AtomicUsize::new(0)), Arc::new(AtomicUsize::new(0)));
    let o1 = run(false, &first);
    let o2 = run(true, &again);
    assert!(o1.compression.is_some() && first.load(Ordering::SeqCst) > 2);
    assert_eq!(
        again.load(Ordering::SeqCst),
        0,
        "a resumed run simulated again"
    );
    assert_eq!(o2.best_config.bond.pbn, o1.best_config.bond.pbn);
    assert_eq!(
        o2.tie.unwrap().template_gpa,
        o1.tie.as_ref().unwrap().template_gpa
    );
    // The summary says where the time went, the tie's test first.
    let md = calibration::report::summary_md(&o1);
    assert!(md.contains("s for PBN's tie to E"), "{md}");
    let p = &o1.phases;
    assert!((p.tie_s + p.search_s + p.after_s - o1.wall_s).abs() < 1e-6);
    assert!(p.tie_s > 0.0 && p.search_s > 0.0);
    let untied = calibrate(
        &dataset(&scratch("untied"), [11.0, 12.0], [0.3, 0.36]),
        &two_free(),
        standin(Arc::new(AtomicUsize::new(0))),
    );
    assert!(!calibration::report::summary_md(&untied).contains("tie to E"));
}

/// A stand-in with a platen coupling: strength ∝ PBN_S SFP^-0.27 (a stiffer coupling loads
/// fewer spheres), displacement at peak = strength x (0.05 + 0.08 / SFP) mm/MPa (rock and
/// platen contacts in series); ±1 % seed noise; central-multiple always.
fn coupled() -> Simulator {
    Arc::new(|c: &Config, _: &[Test]| {
        let noise = seed_noise(c.seed);
        let sfp = c.platen.sfp;
        let s = 0.33 * c.bond.pbn_s * sfp.powf(-0.27) * noise;
        brazil(
            s,
            s * (0.05 + 0.08 / sfp) * noise,
            FailureMode::CentralMultiple,
        )
    })
}

/// The default campaign over `keys` only, with their default bounds, and no design: the
/// search starts at Trial 3.
fn design_free(keys: &[Key]) -> Campaign {
    let mut c = Campaign::default_for(PathBuf::from("calibration/trials/trial3.toml"));
    c.free = calibration::default_free()
        .into_iter()
        .filter(|f| keys.contains(&f.key))
        .collect();
    c.strategy = Strategy::Steps;
    c.design = Some(0);
    c
}

#[test]
fn the_warm_start_moves_the_platen_coupling_to_carry_the_displacement() {
    // Strength 9.5 MPa at 0.728 mm needs SFP 3 (0.05 + 0.08 / 3 = 0.0767 mm/MPa); the
    // template has SFP 1 and PBN_S 30 MPa, so both targets are off at the start.
    let ds = dataset(&scratch("coupling"), [9.0, 10.0], [0.69, 0.77]);
    let campaign = design_free(&[Key::PbnS, Key::Sfp]);
    let run = |warm: bool| {
        let mut c = campaign.clone();
        c.warm_start = warm;
        calibrate(&ds, &c, coupled())
    };
    let warm = run(true);
    assert!(warm.meets(), "stop {:?}, best {:?}", warm.stop, warm.best);
    assert!(warm.history.len() <= 4, "{} candidates", warm.history.len());
    let sfp = warm.best_config.platen.sfp;
    assert!((sfp / 3.0 - 1.0).abs() < 0.25, "SFP {sfp}");
    // Without the warm start, Nelder-Mead spends more candidates.
    let cold = run(false);
    assert!(
        cold.history.len() > warm.history.len(),
        "{} against {}",
        cold.history.len(),
        warm.history.len()
    );
}

/// A stand-in whose mode is carried by the bond size: strength = 0.33 PBN_S (SFA / 1.35)²
/// (a bond's force at break is its strength times its area), displacement at peak 0.1 mm/MPa,
/// ±1 % seed noise; `central-multiple` from SFA 1.5 up, `central` below.
fn sized() -> Simulator {
    Arc::new(|c: &Config, _: &[Test]| {
        let s = 0.33 * c.bond.pbn_s * (c.bond.sfa / 1.35).powi(2) * seed_noise(c.seed);
        let mode = if c.bond.sfa >= 1.5 {
            FailureMode::CentralMultiple
        } else {
            FailureMode::Central
        };
        brazil(s, 0.1 * s, mode)
    })
}

#[test]
fn the_warm_start_steps_the_bond_size_toward_the_target_mode_at_a_fixed_strength() {
    // Trial 3 (PBN_S 30 MPa, SFA 1.35) gives 9.9 MPa and 0.99 mm, in band, and splits
    // `central` against a `central-multiple` target: only the mode is off.
    let ds = dataset(&scratch("mode-step"), [9.0, 10.5], [0.9, 1.1]);
    let o = calibrate(&ds, &design_free(&[Key::PbnS, Key::Sfa]), sized());
    assert!(o.meets(), "stop {:?}, best {:?}", o.stop, o.best);
    // SFA up toward `central-multiple` by at most one mode step of its range (0.8-1.6), PBN_S
    // by the inverse square, so PBN_S SFA² and the strength are held.
    let (sfa, pbn_s) = (o.best_config.bond.sfa, o.best_config.bond.pbn_s);
    assert!(
        sfa > 1.35 && sfa <= 1.35 + search::MODE_STEP * 0.8 + 1e-9,
        "SFA {sfa}"
    );
    assert!(
        (pbn_s * sfa * sfa / (30.0 * 1.35 * 1.35) - 1.0).abs() < 1e-9,
        "PBN_S {pbn_s}"
    );
    let (was, now) = (o.history[0].strength().0, o.best.strength().0);
    assert!((now / was - 1.0).abs() < 0.01, "{was} MPa to {now} MPa");
}

#[test]
fn where_sfa_meets_its_bound_maxgap_takes_the_rest_of_the_mode_step_at_a_fixed_strength() {
    // Strength ∝ PBN_S SFA² exp(−MAXGAP_HOLD MAXGAP), the law the step holds;
    // `central-multiple` only below MAXGAP −0.8 mm. From SFA 1.5 and MAXGAP −0.65 mm,
    // splitting `central`.
    let hold = search::MAXGAP_HOLD;
    let bonded: Simulator = Arc::new(move |c: &Config, _: &[Test]| {
        let b = &c.bond;
        let s = 0.33 * b.pbn_s * (b.sfa / 1.35).powi(2) * (-hold * (b.maxgap + 0.65)).exp();
        let mode = if b.maxgap < -0.8 {
            FailureMode::CentralMultiple
        } else {
            FailureMode::Central
        };
        brazil(s * seed_noise(c.seed), 0.1 * s, mode)
    });
    let mut start = template();
    (start.bond.sfa, start.bond.maxgap) = (1.5, -0.65);
    let ds = dataset(&scratch("maxgap-step"), [11.5, 13.0], [1.15, 1.3]);
    let campaign = design_free(&[Key::PbnS, Key::Sfa, Key::Maxgap]);
    let o = calibration::calibrate(
        &ds,
        &campaign,
        &start,
        bonded,
        Ledger::memory(),
        Arc::new(|_| {}),
    )
    .unwrap();
    assert!(o.meets(), "stop {:?}, best {:?}", o.stop, o.best);
    // SFA at its bound (1.6) takes 0.125 of the normalised range; MAXGAP the rest of one mode
    // step of it, down (more bonds), over its 1.55 mm.
    let b = &o.best_config.bond;
    assert!((b.sfa - 1.6).abs() < 1e-9, "SFA {}", b.sfa);
    let rest = (search::MODE_STEP - 0.125) * 1.55;
    assert!(
        b.maxgap < -0.8 && b.maxgap >= -0.65 - rest - 1e-9,
        "MAXGAP {}",
        b.maxgap
    );
    let (was, now) = (o.history[0].strength().0, o.best.strength().0);
    assert!((now / was - 1.0).abs() < 0.01, "{was} MPa to {now} MPa");
}

#[test]
fn a_met_candidate_whose_mode_is_a_bare_majority_is_stepped_toward_it_before_its_held_out_check() {
    // Below SFA 1.5 `central-multiple` on the odd seeds only: 2 of the search seeds 1-3 (met,
    // the most frequent), 4 of the held-out 101-108 (a tie, which goes to `central`).
    let coin: Simulator = Arc::new(|c: &Config, tests: &[Test]| {
        let mut r = sized()(c, tests);
        if c.bond.sfa < 1.5 && c.seed % 2 == 1 {
            r.failure_mode = FailureMode::CentralMultiple;
        }
        r
    });
    let ds = dataset(&scratch("mode-share"), [9.0, 10.5], [0.9, 1.1]);
    let o = calibrate(&ds, &design_free(&[Key::PbnS, Key::Sfa]), coin);
    assert!(o.history[0].meets, "{:?}", o.history[0]);
    assert!(o.meets(), "stop {:?}, best {:?}", o.stop, o.best);
    // Trial 3 met at a share of 2/3, below the mode share, and SFA stepped up from it.
    assert!(
        o.best_config.bond.sfa > 1.35,
        "SFA {}",
        o.best_config.bond.sfa
    );
    assert!(o.best.cost < o.history[0].cost);
}

#[test]
fn nelder_meads_best_candidate_is_stepped_to_the_target_strength() {
    // Without the warm start: the best vertex of the initial simplex is scaled to the band's
    // centre (12.5 MPa at PBN_S 37.9 MPa) and meets, where Nelder-Mead would walk.
    let ds = dataset(&scratch("nm-step"), [12.0, 13.0], [1.5, 1.75]);
    let mut campaign = design_free(&[Key::PbnS]);
    campaign.warm_start = false;
    let o = calibrate(&ds, &campaign, coupled());
    assert!(o.meets(), "stop {:?}, best {:?}", o.stop, o.best);
    let s = o.best.strength().0;
    assert!((s / 12.5 - 1.0).abs() < 1e-6, "{s} MPa");
}

#[test]
fn a_target_mode_on_a_minority_of_the_first_seeds_gets_more_seeds_to_decide_it() {
    use bpmcal::calibration::objective::Objective;
    // Central-multiple on seeds 3, 4, 5, 7 and 8: 1 of the first 3, 3 of 6 (a tie, which
    // `most_frequent` gives to `central`), 5 of 8.
    let inner = standin(Arc::new(AtomicUsize::new(0)));
    let sim: Simulator = Arc::new(move |c: &Config, tests: &[Test]| {
        let mut r = inner(c, tests);
        r.failure_mode = if [3, 4, 5, 7, 8].contains(&c.seed) {
            FailureMode::CentralMultiple
        } else {
            FailureMode::Central
        };
        r
    });
    let truth = template();
    let at = |seed: u64| {
        let mut c = truth.clone();
        c.seed = seed;
        sim(&c, &[Test::Brazil])
    };
    let (s, d) = (at(1).strength(), at(1).displacement());
    // Wide bands: both ranges are met on the first three seeds already.
    let ds = dataset(
        &scratch("mode-seeds"),
        [0.5 * s, 2.0 * s],
        [0.5 * d, 2.0 * d],
    );
    let mut campaign = two_free();
    campaign.free.truncate(1);
    let obj = objective(&truth, &campaign, &ds, sim.clone());
    let e = obj
        .evaluate(&[campaign.free[0].coord(truth.bond.pbn)])
        .unwrap();
    assert_eq!(e.runs.len(), 8);
    assert_eq!(e.mode, FailureMode::CentralMultiple);
    assert!(e.meets, "{e:?}");
    // Where the target mode is on no seed, three seeds decide.
    let mut none = dataset(
        &scratch("mode-none"),
        [0.5 * s, 2.0 * s],
        [0.5 * d, 2.0 * d],
    );
    none.targets.failure_mode = Some(FailureMode::NonCentral);
    let obj = Objective {
        targets: none.targets.clone(),
        ..obj
    };
    let e = obj
        .evaluate(&[campaign.free[0].coord(0.9 * truth.bond.pbn)])
        .unwrap();
    assert_eq!(e.runs.len(), 3);
    assert!(!e.meets);
}

#[test]
fn a_target_mode_that_only_ties_with_another_does_not_meet() {
    // `central` on seeds 1, 4, 6 and 8: 1 of the first 3, then 3 of 6 and 4 of 8, each a tie
    // with `central-multiple`. The label `most_frequent` gives a tie (`central`) is the
    // target's, yet no seed count shows it more frequent: the seeds go to 8 and it does not meet.
    let inner = standin(Arc::new(AtomicUsize::new(0)));
    let sim: Simulator = Arc::new(move |c: &Config, tests: &[Test]| {
        let mut r = inner(c, tests);
        r.failure_mode = if [1, 4, 6, 8].contains(&c.seed) {
            FailureMode::Central
        } else {
            FailureMode::CentralMultiple
        };
        r
    });
    let truth = template();
    let mut one = truth.clone();
    one.seed = 1;
    let first = sim(&one, &[Test::Brazil]);
    let (s, d) = (first.strength(), first.displacement());
    let mut ds = dataset(&scratch("mode-tie"), [0.5 * s, 2.0 * s], [0.5 * d, 2.0 * d]);
    ds.targets.failure_mode = Some(FailureMode::Central);
    let mut campaign = two_free();
    campaign.free.truncate(1);
    let obj = objective(&truth, &campaign, &ds, sim);
    let e = obj
        .evaluate(&[campaign.free[0].coord(truth.bond.pbn)])
        .unwrap();
    assert_eq!(e.runs.len(), 8);
    assert_eq!(e.mode, FailureMode::Central, "the tie's label");
    assert!(!e.meets, "{e:?}");
}

#[test]
fn the_held_out_validation_adds_seeds_no_candidate_runs_on() {
    let mut c = Campaign::default_for(PathBuf::from("calibration/trials/trial3.toml"));
    assert_eq!(c.more_seeds(), (4..=8).collect::<Vec<u64>>());
    assert!(
        c.more_validation_seeds().is_empty(),
        "8 held out, at most 8"
    );
    c.max_seeds = 16;
    assert_eq!(c.more_seeds(), (4..=16).collect::<Vec<u64>>());
    assert_eq!(c.more_validation_seeds(), (109..=116).collect::<Vec<u64>>());
    // Seeds 1-2 searched, 3-4 held out, 6 at most: the candidates take 5-8, the held-out 9-12.
    c.seeds = vec![1, 2];
    c.validation_seeds = vec![3, 4];
    c.max_seeds = 6;
    assert_eq!(c.more_seeds(), vec![5, 6, 7, 8]);
    assert_eq!(c.more_validation_seeds(), vec![9, 10, 11, 12]);
}

#[test]
fn a_held_out_interval_that_straddles_an_edge_gets_the_next_held_out_seeds() {
    use bpmcal::calibration::met::{self, Verdict};
    let sim = noisy(0.05);
    let truth = template();
    let mut campaign = Campaign::default_for(PathBuf::from("calibration/trials/trial3.toml"));
    campaign.max_seeds = 16;
    let held = strengths(&sim, &truth, &campaign.validation_seeds);
    // The low edge at the 8-seed mean less 0.8 of the interval's half-width: open on 8.
    let mut ds = straddled(&held, 0.8, 5.0, "held-more");
    ds.targets.failure_mode = None;
    let t = ds.targets.get(Measure::TensileStrength).unwrap();
    assert_eq!(met::verdict(t, &held), Verdict::Open);
    let obj = objective(&truth, &campaign, &ds, sim);
    let v = calibration::validate(
        &obj,
        &truth,
        &campaign.validation_seeds,
        &campaign.more_validation_seeds(),
    )
    .unwrap();
    assert_eq!(v.seeds.len(), 16, "{:?}", v.seeds);
    assert_eq!(&v.seeds[8..], &campaign.more_validation_seeds()[..]);
    let all: Vec<f64> = v.runs.iter().map(|r| r.strength()).collect();
    assert_eq!(v.meets_targets, met::verdict(t, &all) == Verdict::Met);
}

/// `specimens` stroke-only real-like records (a pre-load of 15 % of the peak, noise, drops;
/// one size, no E) of rock `truth`, one packing seed each, from draw stream 5.
fn stroke_only(truth: Config, specimens: usize) -> synthetic::Plan {
    synthetic::Plan {
        base: truth,
        effect: synthetic::Effect::None,
        specimens,
        seed: 5,
        machine: synthetic::Machine::REAL_LIKE,
        carriers: None,
        records: synthetic::Records {
            stroke_only: true,
            ..Default::default()
        },
    }
}

/// Records give ramp targets, and the simulator reads its own curve as a record is read: 5
/// real-like records (a pre-load of 15 % of the peak, noise, drops; a held pre-load's travel
/// on two, a late zero on one) of a rock at twice the template's SFP give each the ramp
/// stiffness / thickness and the displacement at peak along the ramp that the simulator
/// reports for the same packing, within three of the record's own standard errors (a ramp
/// after a plateau has fewer points); the records' ranges are the targets, and the
/// displacement from each record's zero, which holds the plateaus' travel, is none.
#[test]
fn records_give_ramp_targets_that_the_simulator_reads_alike() {
    let mut truth = Config::load(Path::new("tests/data/tiny_disc.toml")).unwrap();
    truth.platen.sfp *= 2.0;
    let dir = scratch("ramp-target");
    let mut plan = stroke_only(truth.clone(), 5);
    plan.records.plateaus = vec![0, 2];
    plan.records.late_zero = Some(3);
    let ds = synthetic::write(&plan, &dir).unwrap();
    assert!(ds.targets.get(Measure::PeakDisplacement).is_none());
    let measures = [Measure::RampModulus, Measure::RampPeakDisplacement];
    let lab = |s: &bpmcal::io::lab::Specimen| [s.ramp_modulus_gpa, s.ramp_peak_displacement_mm];
    for (k, m) in measures.into_iter().enumerate() {
        let v: Vec<f64> = ds.specimens.iter().map(|s| lab(s)[k].unwrap()).collect();
        let lo = v.iter().cloned().fold(f64::INFINITY, f64::min);
        let hi = v.iter().cloned().fold(0.0, f64::max);
        assert_eq!(ds.targets.get(m).unwrap().range, [lo, hi], "{m:?}");
    }
    for (i, s) in ds.specimens.iter().enumerate() {
        // The packing seed `synthetic::write` gives specimen i.
        let mut c = truth.clone();
        c.seed = 1000 + 100 * plan.seed + i as u64;
        let model = calibration::simulator()(&c, &[Test::Brazil]);
        // The record's own standard errors: its ramp's fit, and for the displacement the
        // slope's error at the lever of the fit's centre force, beside two points' 2 µm.
        let ramp = bpmcal::record::peak_ramp(s.curve.as_ref().unwrap()).unwrap();
        let (k, se) = (ramp.stiffness_kn_mm, ramp.se_kn_mm);
        let sd = [
            se / s.thickness_mm,
            ramp.centre.1 * se / (k * k) + 0.002 * 2f64.sqrt(),
        ];
        for (j, m) in measures.into_iter().enumerate() {
            let (x, r) = (model.get(m).unwrap(), lab(s)[j].unwrap());
            assert!(
                (x - r).abs() < 3.0 * sd[j],
                "s{} {m:?}: model {x:.4}, record {r:.4} ± {:.4}",
                i + 1,
                sd[j]
            );
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A rock made on the 30 mm small disc at twice the template's platen coupling SFP and 1.3
/// times its strengths, given as 10 stroke-only real-like records (no E, one size, a held
/// pre-load's travel on 3): calibrated on its curves by the default search, strengths and SFP
/// free, it meets the records' strength, ramp stiffness and displacement at peak along the
/// ramp on 8 held-out seeds, and the report says that SFP carries the ramp and PBN would look
/// the same.
#[test]
#[cfg_attr(
    not(feature = "physics"),
    ignore = "physics tier: cargo test --release --features physics"
)]
fn records_without_e_calibrate_the_strength_and_the_ramp() {
    let template = Config::load(Path::new("tests/data/small_disc.toml")).unwrap();
    let mut truth = template.clone();
    truth.platen.sfp *= 2.0;
    truth.bond.pbn_s *= 1.3;
    truth.bond.pbs_s *= 1.3;
    let dir = scratch("curves-without-e");
    let mut plan = stroke_only(truth, 10);
    plan.records.plateaus = vec![1, 4, 7];
    let ds = synthetic::write(&plan, &dir).unwrap();
    let sfp = template.platen.sfp;
    let mut campaign = Campaign::default_for(PathBuf::from("tests/data/small_disc.toml"));
    campaign.free = vec![
        FreeParam::log(Key::Strengths, 3.0, 60.0),
        FreeParam::log(Key::Sfp, sfp / 4.0, 8.0 * sfp),
    ];
    campaign.seeds = vec![1, 2, 3, 4];
    campaign.max_seeds = 8;
    campaign.validation_seeds = (11..19).collect();
    campaign.max_simulations = 80;
    let o = calibration::calibrate(
        &ds,
        &campaign,
        &template,
        calibration::simulator(),
        Ledger::memory(),
        Arc::new(|_| {}),
    )
    .unwrap();
    let summary = calibration::report::summary_md(&o);
    for m in [
        Measure::TensileStrength,
        Measure::RampModulus,
        Measure::RampPeakDisplacement,
    ] {
        let j = o.validation.judged.iter().find(|j| j.measure == m).unwrap();
        assert_eq!(
            j.verdict,
            calibration::met::Verdict::Met,
            "{m:?}: {summary}"
        );
    }
    assert!(summary.contains("carried by SFP"), "{summary}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The stand-in, and a rock made on it at PBN 12, PBN_S 40, PBS_S 30 and SFA 1.2 with bands of
/// ±5 % (its lab data in the scratch folder `name`): the rock's strength and displacement.
fn standin_rock(name: &str) -> (Simulator, Dataset, (f64, f64)) {
    let sim = standin(Arc::new(AtomicUsize::new(0)));
    let mut truth = template();
    (
        truth.bond.pbn,
        truth.bond.pbn_s,
        truth.bond.pbs_s,
        truth.bond.sfa,
    ) = (12.0, 40.0, 30.0, 1.2);
    let r = sim(&truth, &[Test::Brazil]);
    let (s, d) = (r.strength(), r.displacement());
    let band = |x: f64| [0.95 * x, 1.05 * x];
    let ds = dataset(&scratch(name), band(s), band(d));
    (sim, ds, (s, d))
}

/// The surrogate's sequential design over the six default parameters meets a stand-in rock
/// within sixty simulations, the same on one thread; the sets its region accepts meet the bands
/// on the stand-in itself at least as often as the region's threshold says, and MAXGAP, which
/// the stand-in ignores, stays free in the region.
#[test]
fn the_surrogate_meets_a_standin_rock_in_sixty_simulations_and_its_region_holds() {
    let (sim, ds, (s, d)) = standin_rock("surrogate");
    let band = |x: f64| [0.95 * x, 1.05 * x];
    let mut c = Campaign::default_for(PathBuf::from("calibration/trials/trial3.toml"));
    c.max_simulations = 60;
    let o = calibrate(&ds, &c, sim.clone());
    assert!(o.meets(), "stop {:?}, best {:?}", o.stop, o.best);
    assert!(o.simulations <= 60, "{} simulations", o.simulations);
    // The same search on one thread as on the test's pool.
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let again = one.install(|| calibrate(&ds, &c, sim.clone()));
    assert_eq!(
        again.best.params, o.best.params,
        "the same search on one thread"
    );
    assert_eq!(again.simulations, o.simulations);

    let region = o.region.as_ref().expect("the surrogate's region");
    assert!(!region.accepted.is_empty());
    let meets = |set: &[f64]| {
        let runs = held_out(&sim, &o.free, set);
        let mean = |m: Measure| runs.iter().map(|r| r.get(m).unwrap()).sum::<f64>() / 8.0;
        let inside = |x: f64, b: [f64; 2]| (b[0]..=b[1]).contains(&x);
        inside(mean(Measure::TensileStrength), band(s))
            && inside(mean(Measure::PeakDisplacement), band(d))
            && mostly_multiple(&runs)
    };
    holds(region, meets);
    let k = o.free.iter().position(|f| f.key == Key::Maxgap).unwrap();
    let q = region.spread()[k];
    assert!(q[2] - q[0] > 0.6 * 1.55, "MAXGAP's 5-95 % {q:?}");
}

/// The optimistic acquisition meets the same stand-in rock within sixty simulations, its search
/// differs from the default's (the next candidates go elsewhere), and the report says which
/// acquisition placed them.
#[test]
fn the_optimistic_acquisition_meets_the_standin_rock_in_sixty_simulations_by_another_path() {
    let (sim, ds, _) = standin_rock("optimistic");
    let mut c = Campaign::default_for(PathBuf::from("calibration/trials/trial3.toml"));
    c.max_simulations = 60;
    let greedy = calibrate(&ds, &c, sim.clone());
    c.acquisition = Some(Acquisition::Optimistic);
    let o = calibrate(&ds, &c, sim.clone());
    assert!(o.meets(), "stop {:?}, best {:?}", o.stop, o.best);
    assert!(o.simulations <= 60, "{} simulations", o.simulations);
    let path = |o: &calibration::Outcome| {
        (o.history.iter())
            .map(|e| e.params.clone())
            .collect::<Vec<_>>()
    };
    assert_ne!(path(&o), path(&greedy));
    let says = |o: &calibration::Outcome| {
        calibration::report::summary_md(o).contains("(the optimistic acquisition)")
    };
    assert!(says(&o) && !says(&greedy));
}

/// A stand-in whose displacement at peak scatters over the seeds by 1 % at MAXGAP = -0.05 mm
/// and by 21 % at -1.6 mm, its means (those of [`standin`]) not depending on MAXGAP.
fn scattered() -> Simulator {
    let base = standin(Arc::new(AtomicUsize::new(0)));
    Arc::new(move |c: &Config, tests: &[Test]| {
        let mut r = base(c, tests);
        let w = 0.01 + 0.2 * ((-0.05 - c.bond.maxgap) / 1.55).clamp(0.0, 1.0);
        // Its own per-seed sequence in [-1, 1], independent of the strength's.
        let e = ((c.seed * 104_729) % 17) as f64 / 8.0 - 1.0;
        let d = r.values[&Measure::PeakDisplacement] / seed_noise(c.seed);
        r.values
            .insert(Measure::PeakDisplacement, d * (1.0 + w * e));
        r
    })
}

/// Where the seed scatter differs over the parameters, the surrogate follows it: the sets its
/// region accepts meet the met rule itself (the 90 % interval of the mean of eight held-out
/// seeds inside each band, the mode on most of them) on the stand-in at least as often as the
/// region's threshold says, which a scatter pooled over the whole box does not give.
#[test]
fn the_surrogate_follows_a_seed_scatter_that_differs_over_the_parameters() {
    let sim = scattered();
    let mut truth = template();
    (
        truth.bond.pbn,
        truth.bond.pbn_s,
        truth.bond.pbs_s,
        truth.bond.sfa,
        truth.bond.maxgap,
    ) = (12.0, 40.0, 30.0, 1.2, -0.1);
    let r = sim(&truth, &[Test::Brazil]);
    let (s, d) = (r.strength(), r.displacement());
    let band = |x: f64| [0.95 * x, 1.05 * x];
    let ds = dataset(&scratch("scattered"), band(s), band(d));
    let mut c = Campaign::default_for(PathBuf::from("calibration/trials/trial3.toml"));
    c.max_simulations = 80;
    c.scatter = Some(SeedScatter::Local);
    let o = calibrate(&ds, &c, sim.clone());
    let region = o.region.as_ref().expect("the surrogate's region");
    assert!(o.meets(), "stop {:?}, best {:?}", o.stop, o.best);
    assert!(!region.accepted.is_empty());
    let meets = |set: &[f64]| {
        let runs = held_out(&sim, &o.free, set);
        let inside = |m: Measure, b: [f64; 2]| {
            let v: Vec<f64> = runs.iter().map(|r| r.get(m).unwrap()).collect();
            let (lo, hi) = calibration::met::interval(&v);
            b[0] <= lo && hi <= b[1]
        };
        inside(Measure::TensileStrength, band(s))
            && inside(Measure::PeakDisplacement, band(d))
            && mostly_multiple(&runs)
    };
    holds(region, meets);
}

/// The runs of a set of the `free` parameters on the held-out seeds 101-108.
fn held_out(sim: &Simulator, free: &[FreeParam], set: &[f64]) -> Vec<RunSummary> {
    let mut cfg = template();
    for (f, &v) in free.iter().zip(set) {
        f.key.set(&mut cfg, v);
    }
    (101..=108)
        .map(|seed| {
            cfg.seed = seed;
            sim(&cfg, &[Test::Brazil])
        })
        .collect()
}

/// More than half of `runs` fail `central-multiple`.
fn mostly_multiple(runs: &[RunSummary]) -> bool {
    let n = (runs.iter())
        .filter(|r| r.failure_mode == FailureMode::CentralMultiple)
        .count();
    2 * n > runs.len()
}

/// Each set `region` accepts meets with a probability of ACCEPT or more: so should their
/// share that `meets`.
fn holds(region: &calibration::region::Region, meets: impl Fn(&[f64]) -> bool) {
    let held = region.accepted.iter().filter(|a| meets(&a.0)).count();
    assert!(
        held as f64 >= ACCEPT * region.accepted.len() as f64,
        "{held} of {} accepted sets meet",
        region.accepted.len()
    );
}

/// The shipped variants of the main job's campaign are the documented one
/// (`calibration/gemencheh_granite.toml`, itself the default campaign) but for what they say
/// they change: the quasi-static one its template's platen speed (0.125 m/s), the
/// pooled-scatter one its reading of the seed scatter, the optimistic one its acquisition.
#[test]
fn the_shipped_variants_of_the_main_campaign_differ_from_it_only_where_they_say() {
    use bpmcal::calibration::job;
    let load = |p: &str| Campaign::load(Path::new(p)).unwrap();
    // Campaigns compared as JSON, the template's path and the design's size left out, the
    // seed scatter and the acquisition as read.
    let json = |c: &Campaign| {
        let mut v = serde_json::to_value(c).unwrap();
        let o = v.as_object_mut().unwrap();
        o.remove("template");
        o.remove("design_points");
        o.insert("scatter".into(), serde_json::to_value(c.scatter()).unwrap());
        o.insert(
            "acquisition".into(),
            serde_json::to_value(c.acquisition()).unwrap(),
        );
        v
    };
    let (default, trial3) = job::default_campaign().unwrap();
    let (main, main_template) = load("calibration/gemencheh_granite.toml");
    assert_eq!(json(&main), json(&default));
    assert_eq!(main_template, trial3);
    // The default's 2 (free + 1) design points once PBN leaves the search for E.
    assert_eq!(main.design_points(), 2 * (default.free.len() - 1 + 1));
    let design = |c: &Campaign| c.design_points();

    let (slow, slow_template) = load("calibration/quasi_static/gemencheh_granite.toml");
    assert_eq!(json(&slow), json(&main));
    assert_eq!(design(&slow), design(&main));
    let mut expected = trial3.clone();
    expected.loading.velocity_m_s = 0.125;
    assert_eq!(slow_template, expected);

    // A variant that differs from the main campaign by `edit` alone, on its template.
    let variant = |path: &str, edit: &dyn Fn(&mut Campaign)| {
        let (variant, variant_template) = load(path);
        let mut expected = main.clone();
        edit(&mut expected);
        assert_eq!(json(&variant), json(&expected), "{path}");
        assert_eq!(design(&variant), design(&main), "{path}");
        assert_eq!(variant_template, trial3, "{path}");
        variant
    };
    assert_eq!(main.scatter(), SeedScatter::Local);
    let pooled = variant("calibration/gemencheh_granite_pooled_scatter.toml", &|c| {
        c.scatter = Some(SeedScatter::Pooled)
    });
    assert_eq!(pooled.scatter(), SeedScatter::Pooled);
    assert_eq!(main.acquisition(), Acquisition::MetProbability);
    let optimistic = variant("calibration/gemencheh_granite_optimistic.toml", &|c| {
        c.acquisition = Some(Acquisition::Optimistic)
    });
    assert_eq!(optimistic.acquisition(), Acquisition::Optimistic);
}

/// The default campaign frees PBS where Poisson's ratio is a target and BENDSF where the UCS
/// is, each once, and neither where they are informative (the shipped granite).
#[test]
fn the_default_campaign_frees_pbs_for_poisson_and_bendsf_for_ucs() {
    use bpmcal::calibration::job;
    let count = |c: &Campaign, k: Key| c.free.iter().filter(|f| f.key == k).count();
    let granite_ds = Dataset::load(Path::new("lab_data/gemencheh_granite")).unwrap();
    let (granite, _) = job::campaign(None, &granite_ds).unwrap();
    assert_eq!(
        (count(&granite, Key::Pbs), count(&granite, Key::Bendsf)),
        (0, 0)
    );
    let dir = scratch("nu-target");
    std::fs::create_dir_all(&dir).unwrap();
    for (targets, pbs, bendsf) in [
        ("[\"poisson_ratio\"]", 1, 0),
        ("[\"ucs_mpa\"]", 0, 1),
        ("[\"poisson_ratio\", \"ucs_mpa\"]", 1, 1),
    ] {
        let toml = std::fs::read_to_string("lab_data/gemencheh_granite/dataset.toml")
            .unwrap()
            .replace(
                "ucs_mpa = 87.96",
                &format!("ucs_mpa = 87.96\ntargets = {targets}"),
            );
        std::fs::write(dir.join("dataset.toml"), toml).unwrap();
        let ds = Dataset::load(&dir).unwrap();
        let (c, _) = job::campaign(None, &ds).unwrap();
        assert_eq!(
            (count(&c, Key::Pbs), count(&c, Key::Bendsf)),
            (pbs, bendsf),
            "{targets}"
        );
        assert_eq!(c.free.len(), granite.free.len() + pbs + bendsf);
        let again = c.clone().for_targets(&ds.targets);
        assert_eq!(again.free.len(), c.free.len(), "{targets}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
