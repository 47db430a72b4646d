//! The command line: bad input gets a clear error (file, key, accepted range) and exit code 2.

use std::path::PathBuf;
use std::process::Command;

fn bpmcal(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_bpmcal"))
        .args(args)
        .output()
        .expect("runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into(),
        String::from_utf8_lossy(&out.stderr).into(),
    )
}

fn scratch(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("bpmcal-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

const GOOD: &str =
    "version = 1\n[bond]\npbn = 20.76\npbn_s = 30.0\npbs_s = 20.0\nsfa = 1.35\nmaxgap = -1.35\n";

#[test]
fn bad_configs_name_the_file_the_key_and_the_accepted_range() {
    let cases: &[(&str, &str, &[&str])] = &[
        (
            "neg_radius.toml",
            "[specimen]\nr_min_mm = -1.0\n",
            &["specimen.r_min_mm", "> 0 mm", "-1"],
        ),
        (
            "rmin_gt_rmax.toml",
            "[specimen]\nr_min_mm = 2.5\nr_max_mm = 2.0\n",
            &["specimen.r_max_mm", ">= specimen.r_min_mm"],
        ),
        (
            "tiny_disc.toml",
            "[specimen]\ndiameter_mm = 6.0\nthickness_mm = 3.0\n",
            &["specimen.thickness_mm", "4 r_max"],
        ),
        (
            "unknown.toml",
            "[specimen]\ndiametre_mm = 50.0\n",
            &["unknown field", "diametre_mm", "line"],
        ),
        (
            "alpha.toml",
            "[loading]\nstop_fraction = 1.5\n",
            &["loading.stop_fraction", "(0, 1)"],
        ),
        (
            "idist.toml",
            "idist = 3\n",
            &["bond.idist", "0 (none), 1 (Gaussian) or 2 (Weibull)"],
        ),
        ("cov.toml", "idist = 1\n", &["bond.strength_cov", "(0, 1]"]),
        (
            "height.toml",
            "[specimen]\nucs_height_ratio = 9.0\n",
            &["specimen.ucs_height_ratio", "[0.5, 4]"],
        ),
        (
            "closure.toml",
            "[test_system]\nclosure_mm = 0.2\n",
            &["test_system.closure_kn", "> 0 kN"],
        ),
    ];
    for (name, extra, needles) in cases {
        let p = scratch(name, &format!("{GOOD}{extra}"));
        let (code, _, err) = bpmcal(&["simulate", p.to_str().unwrap(), "--json"]);
        assert_eq!(code, 2, "{name}: {err}");
        assert!(
            err.contains(name),
            "{name}: error should name the file: {err}"
        );
        for n in *needles {
            assert!(err.contains(n), "{name}: error should mention {n:?}: {err}");
        }
        assert!(!err.contains("panicked"), "{name}: {err}");
    }
    let sfa = scratch("sfa.toml", &GOOD.replace("sfa = 1.35", "sfa = 0.0"));
    let (code, _, err) = bpmcal(&["simulate", sfa.to_str().unwrap()]);
    assert!(
        code == 2 && err.contains("bond.sfa") && err.contains("(0, 3]"),
        "{err}"
    );
    let (code, _, err) = bpmcal(&["simulate", "no/such/file.toml"]);
    assert!(code == 2 && err.contains("no/such/file.toml"), "{err}");
}

#[test]
fn simulate_writes_the_public_json_and_files() {
    let dir = std::env::temp_dir().join(format!("bpmcal-cli-out-{}", std::process::id()));
    let (code, out, err) = bpmcal(&[
        "simulate",
        "tests/data/small_disc.toml",
        "--json",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let j: serde_json::Value = serde_json::from_str(out.trim()).expect("one JSON object on stdout");
    for key in [
        "tensile_strength_mpa",
        "peak_force_kn",
        "peak_displacement_mm",
        "failure_mode",
        "diameter_mm",
        "thickness_mm",
        "particles",
        "bonds",
        "bonds_broken",
        "coordination",
        "solid_fraction",
        "steps",
        "dt_s",
        "wall_s",
    ] {
        assert!(j.get(key).is_some(), "missing {key} in {j}");
    }
    assert_eq!(j["diameter_mm"].as_f64(), Some(30.0));
    let curve = std::fs::read_to_string(dir.join("curve.csv")).unwrap();
    assert!(curve
        .starts_with("displacement_mm,force_kn,stress_mpa,force_top_kn,force_bottom_kn,broken\n"));
    // The stress column is 2P/(pi D t) of the force column.
    let last: Vec<f64> = curve
        .lines()
        .last()
        .unwrap()
        .split(',')
        .map(|x| x.parse().unwrap())
        .collect();
    assert!((last[2] - 2.0 * last[1] * 1e3 / (std::f64::consts::PI * 30.0 * 15.0)).abs() < 1e-4);
    for f in [
        "summary.md",
        "summary.json",
        "curve.svg",
        "cracks.svg",
        "specimen.vtk",
        "config.toml",
    ] {
        assert!(dir.join(f).exists(), "{f} missing");
    }
    let vtk = std::fs::read_to_string(dir.join("specimen.vtk")).unwrap();
    assert!(
        vtk.starts_with("# vtk DataFile Version 3.0")
            && vtk.contains("POLYDATA")
            && vtk.contains("CELL_DATA")
    );
    // The written config is complete and reproduces the run bit for bit.
    let (code2, out2, _) = bpmcal(&[
        "simulate",
        dir.join("config.toml").to_str().unwrap(),
        "--json",
        "--out",
        dir.join("again").to_str().unwrap(),
    ]);
    assert_eq!(code2, 0);
    let j2: serde_json::Value = serde_json::from_str(out2.trim()).unwrap();
    assert_eq!(j["tensile_strength_mpa"], j2["tensile_strength_mpa"]);
    assert_eq!(j["peak_displacement_mm"], j2["peak_displacement_mm"]);
}

#[test]
fn export_writes_the_specimen_that_bench_steps() {
    let dir = std::env::temp_dir().join(format!("bpmcal-export-{}", std::process::id()));
    let (code, out, err) = bpmcal(&[
        "export",
        "tests/data/small_disc.toml",
        "--seed",
        "1",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let pack = std::fs::read_to_string(dir.join("packing.txt")).unwrap();
    let bonds = std::fs::read_to_string(dir.join("bonds.txt")).unwrap();
    let n = pack.lines().count();
    let pairs: Vec<(usize, usize)> = bonds
        .lines()
        .map(|l| {
            let mut it = l.split_whitespace().map(|x| x.parse::<usize>().unwrap());
            (it.next().unwrap(), it.next().unwrap())
        })
        .collect();
    assert!(
        out.contains(&format!("{n} particles, {} bonds", pairs.len())),
        "{out}"
    );
    assert!(
        pairs.iter().all(|&(i, j)| i < j && j < n),
        "bonds index the packing"
    );
    // Every sphere line is x y z r with a positive radius in metres.
    for l in pack.lines() {
        let v: Vec<f64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
        assert!(v.len() == 4 && v[3] > 1e-4 && v[3] < 2e-3, "{l}");
    }
    // bench (seeds 1..=runs) on the same config steps the same specimen.
    let (code, json, err) = bpmcal(&[
        "bench",
        "tests/data/small_disc.toml",
        "--steps",
        "20",
        "--json",
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    let run = &v["runs"][0];
    assert_eq!(run["particles"].as_u64(), Some(n as u64));
    assert_eq!(run["bonds"].as_u64(), Some(pairs.len() as u64));
    assert_eq!(run["steps"].as_u64(), Some(20));
    let shares: f64 = run["stage_share_pct"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s[1].as_f64().unwrap())
        .sum();
    assert!(
        (shares - 100.0).abs() < 1e-6,
        "stage shares add up to 100 %: {shares}"
    );
}

#[test]
fn bench_steps_the_compression_cylinder_with_test_ucs() {
    let run = |test: &str| {
        let (code, json, err) = bpmcal(&[
            "bench",
            "tests/data/small_disc.toml",
            "--test",
            test,
            "--steps",
            "20",
            "--json",
        ]);
        assert_eq!(code, 0, "{err}");
        let v: serde_json::Value = serde_json::from_str(&json).unwrap();
        v["runs"][0].clone()
    };
    let (disc, cylinder) = (run("brazil"), run("ucs"));
    assert_eq!(disc["test"], "brazil");
    assert_eq!(cylinder["test"], "ucs");
    assert_eq!(cylinder["steps"].as_u64(), Some(20));
    // The cylinder, the disc's diameter across and `ucs_height_ratio` (2) diameters tall,
    // holds more spheres than the disc.
    let n = |r: &serde_json::Value| r["particles"].as_u64().unwrap();
    assert!(n(&cylinder) > n(&disc), "{cylinder} against {disc}");
}

#[test]
#[cfg_attr(
    not(feature = "physics"),
    ignore = "physics tier: cargo test --release --features physics"
)]
fn paper_readings_ranks_the_combinations_and_confirms_the_nearest_on_all_four_trials() {
    let axes = scratch(
        "axes.toml",
        "[[axis]]\nkey = \"bond.maxgap_rule\"\nvalues = [\"touching\"]\n",
    );
    let out = axes.with_file_name("readings-out");
    let (code, stdout, stderr) = bpmcal(&[
        "paper",
        "--readings",
        axes.to_str().unwrap(),
        "--seeds",
        "1",
        "--confirm",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stderr}");
    assert!(
        stdout.contains("bond.maxgap_rule = \"touching\""),
        "{stdout}"
    );
    let md = std::fs::read_to_string(out.join("readings.md")).unwrap();
    assert!(
        md.contains("Rank 1: bond.maxgap_rule = \"touching\""),
        "{md}"
    );
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("readings.json")).unwrap()).unwrap();
    let all = j["readings"][0]["all"]
        .as_array()
        .expect("confirmed on all trials");
    let names: Vec<&str> = all.iter().map(|o| o["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["trial1", "trial2", "trial3", "trial4"]);
    // The verdict is the misses': accepted exactly when no trial missed its band or mode.
    let r = &j["readings"][0];
    let misses = r["misses"].as_array().expect("misses");
    assert_eq!(r["accepted"].as_bool(), Some(misses.is_empty()), "{r}");
    assert!(out.join("readings.svg").exists());
}

#[test]
fn simulate_ucs_prints_the_moduli_and_the_strength() {
    let dir = std::env::temp_dir().join(format!("bpmcal-cli-ucs-{}", std::process::id()));
    let (code, out, err) = bpmcal(&[
        "simulate",
        "tests/data/tiny_disc.toml",
        "--test",
        "ucs",
        "--json",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let j: serde_json::Value = serde_json::from_str(&out).expect("one JSON object");
    for k in [
        "ucs_mpa",
        "youngs_modulus_gpa",
        "poisson_ratio",
        "particles",
        "bonds",
        "steps",
        "wall_s",
    ] {
        assert!(j[k].as_f64().is_some_and(f64::is_finite), "{k}: {j}");
    }
    assert!(j["ucs_mpa"].as_f64().unwrap() > 0.0);
    let curve = std::fs::read_to_string(dir.join("curve.csv")).unwrap();
    assert!(curve.starts_with("axial_strain,stress_mpa,lateral_strain,"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn check_judges_each_change_against_the_tolerances() {
    // The disc: peak force (1 %), displacement at peak (2 %), first drop (shown only); the
    // cylinder: UCS (1 %), E and ν (2 %), displacement at peak (shown only).
    for (test, judged) in [
        ("brazil", vec![1.0, 2.0, 0.0]),
        ("ucs", vec![1.0, 2.0, 2.0, 0.0]),
    ] {
        let (code, out, err) = bpmcal(&[
            "check",
            "tests/data/tiny_disc.toml",
            "--test",
            test,
            "--seeds",
            "301-302",
            "--json",
        ]);
        assert_eq!(code, 0, "{test}: {err}");
        let j: serde_json::Value = serde_json::from_str(&out).expect("JSON");
        assert_eq!(j["test"], test, "{j}");
        assert_eq!(j["seeds"], serde_json::json!([301, 302]), "{j}");
        let cases = j["cases"].as_array().expect("cases");
        assert_eq!(cases.len(), 3, "{j}");
        for (k, c) in cases.iter().enumerate() {
            let qs = c["quantities"].as_array().expect("quantities");
            assert_eq!(qs.len(), judged.len(), "{test}: {j}");
            for (q, &tolerance) in qs.iter().zip(&judged) {
                let v = &q["verdict"];
                if k == 0 || tolerance == 0.0 {
                    assert!(v.is_null(), "{test}: {j}");
                    continue;
                }
                assert_eq!(q["tolerance_pct"].as_f64(), Some(tolerance), "{test}: {j}");
                // The verdict is the one its mean and standard error give.
                let (m, se) = (
                    q["change_pct"][0].as_f64().unwrap(),
                    q["change_pct"][1].as_f64().unwrap(),
                );
                let expect = if m.abs() + 2.0 * se <= tolerance {
                    "within"
                } else if m.abs() - 2.0 * se > tolerance {
                    "beyond"
                } else {
                    "unresolved"
                };
                assert_eq!(v, expect, "{test}: {j}");
            }
        }
        let e = cases[0]["quantities"][1]["value"][0].as_f64().unwrap();
        assert!(e.is_finite() && e > 0.0, "{test}: {j}");
    }
}

#[test]
fn check_refuses_seeds_it_cannot_read() {
    for bad in ["0", "5-2", "a-b", "1,x"] {
        let (code, _, err) = bpmcal(&["check", "tests/data/tiny_disc.toml", "--seeds", bad]);
        assert_eq!(code, 2, "{bad}: {err}");
        assert!(
            err.contains("--seeds") && err.contains("N, A-B or a,b,c")
                || err.contains("names 0 seeds"),
            "{bad}: {err}"
        );
    }
}
