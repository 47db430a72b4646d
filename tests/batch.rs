//! The batch path end to end on the tiny synthetic datasets of `tests/data/batch/`: shards
//! cover the set once and merge into the unsharded result, bit for bit and on 1 or 2
//! threads; a baseline catches a moved figure; a compression-test target is met as the
//! baseline has it; bad data is an error row and the others run.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

const LAB: &str = "tests/data/batch/lab";
const CAMPAIGNS: &str = "tests/data/batch/campaigns";

fn bpmcal(args: &[&str], threads: &str) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_bpmcal"))
        .args(args)
        .env("RAYON_NUM_THREADS", threads)
        .output()
        .expect("runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into(),
        String::from_utf8_lossy(&out.stderr).into(),
    )
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("bpmcal-batch-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn summary(dir: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("batch.json")).unwrap()).unwrap()
}

/// The rows without their wall times (the only field that may differ between runs).
fn rows(s: &Value) -> Vec<Value> {
    let mut rows = s["rows"].as_array().unwrap().clone();
    for r in &mut rows {
        r.as_object_mut().unwrap().remove("wall_s");
    }
    rows
}

/// A root holding the datasets `names` of [`LAB`].
fn root(names: &[&str], tag: &str) -> PathBuf {
    let r = scratch(tag);
    for n in names {
        std::fs::create_dir_all(r.join(n)).unwrap();
        std::fs::copy(
            Path::new(LAB).join(n).join("dataset.toml"),
            r.join(n).join("dataset.toml"),
        )
        .unwrap();
    }
    r
}

/// The two Brazilian-only datasets: the shard test's set, cheap enough to run three times.
const BRAZILIAN: [&str; 2] = ["tiny_granite", "tiny_marble"];

fn batch(lab: &Path, out: &Path, extra: &[&str], threads: &str) -> (i32, String, String) {
    let (l, o) = (lab.to_str().unwrap(), out.to_str().unwrap());
    let mut args = vec!["batch", l, "--campaigns", CAMPAIGNS, "--out", o];
    args.extend_from_slice(extra);
    bpmcal(&args, threads)
}

#[test]
fn shards_merge_into_the_unsharded_batch_bit_for_bit_on_one_and_two_threads() {
    let lab = root(&BRAZILIAN, "brazilian");
    let whole = scratch("whole");
    let (code, _, err) = batch(&lab, &whole, &["--json"], "2");
    assert_eq!(code, 0, "{err}");
    let all = summary(&whole);
    assert_eq!(all["datasets"].as_array().unwrap().len(), 2);
    assert!(rows(&all).iter().all(|r| r["status"] == "met"), "{all}");
    for f in [
        "batch.csv",
        "batch.md",
        "tiny_granite/best.toml",
        "tiny_marble/ledger.jsonl",
    ] {
        assert!(whole.join(f).is_file(), "{f}");
    }

    let (s1, s2) = (scratch("s1"), scratch("s2"));
    // The shards run side by side, as two jobs of an array would, each on one thread.
    let ((c1, _, e1), (c2, _, e2)) = std::thread::scope(|t| {
        let one = t.spawn(|| batch(&lab, &s1, &["--shard", "1/2"], "1"));
        let two = t.spawn(|| batch(&lab, &s2, &["--shard", "2/2"], "1"));
        (one.join().unwrap(), two.join().unwrap())
    });
    assert_eq!((c1, c2), (0, 0), "{e1}\n{e2}");
    let n1 = summary(&s1)["rows"].as_array().unwrap().len();
    let n2 = summary(&s2)["rows"].as_array().unwrap().len();
    assert_eq!(n1 + n2, 2);
    assert!(n1 > 0 && n2 > 0, "both shards have work: {n1}, {n2}");

    let merged = scratch("merged");
    let m = merged.to_str().unwrap();
    let merge = |dirs: &[&Path], baseline: Option<&Path>| {
        let mut args = vec!["batch", "--merge"];
        args.extend(dirs.iter().map(|d| d.to_str().unwrap()));
        args.extend(["--out", m]);
        if let Some(b) = baseline {
            args.extend(["--baseline", b.to_str().unwrap()]);
        }
        bpmcal(&args, "2")
    };
    let (code, _, err) = merge(&[&s1, &s2], None);
    assert_eq!(code, 0, "{err}");
    // Shards on one thread, merged, equal the whole batch on two: same parameters and figures.
    assert_eq!(rows(&summary(&merged)), rows(&all));

    // The merged summary meets the shipped baseline (the one CI compares with; refresh it with
    // `cp out/batch/batch.json .ci/batch_baseline.json` after an intended change, README
    // "Batch"); an overlapping or incomplete merge is refused.
    let base = PathBuf::from(".ci/batch_baseline.json");
    let (code, out, err) = merge(&[&s1, &s2], Some(&base));
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("No regression against the baseline"), "{out}");
    let (code, _, err) = merge(&[&s1, &s1], None);
    assert!(code == 2 && err.contains("given twice"), "{code} {err}");
    let (code, _, err) = merge(&[&s1], None);
    assert!(
        code == 2 && err.contains("shard 2/2 missing"),
        "{code} {err}"
    );

    // A baseline whose parameter differs by 5 % fails the comparison with exit 1.
    let mut moved = all.clone();
    let p = moved["rows"][0]["params"]["bond.strengths"]
        .as_f64()
        .unwrap();
    moved["rows"][0]["params"]["bond.strengths"] = Value::from(p * 1.05);
    let moved_path = scratch("moved").with_extension("json");
    std::fs::write(&moved_path, moved.to_string()).unwrap();
    let (code, out, _) = merge(&[&s1, &s2], Some(&moved_path));
    assert_eq!(code, 1, "{out}");
    assert!(
        out.contains("Regressions against the baseline") && out.contains("bond.strengths"),
        "{out}"
    );

    // Resume: the finished ledgers are replayed, no simulation is redone, the result is equal.
    let lines = |d: &str| {
        std::fs::read_to_string(whole.join(d).join("ledger.jsonl"))
            .unwrap()
            .lines()
            .count()
    };
    let before: Vec<usize> = BRAZILIAN.map(lines).to_vec();
    let (code, _, err) = batch(&lab, &whole, &["--resume"], "2");
    assert_eq!(code, 0, "{err}");
    assert_eq!(rows(&summary(&whole)), rows(&all));
    let after: Vec<usize> = BRAZILIAN.map(lines).to_vec();
    assert_eq!(before, after, "no simulation rerun on resume");
}

/// The dataset whose E is a target: every candidate runs the compression test too, and the
/// batch meets it as the shipped baseline has it.
#[test]
fn a_compression_target_is_run_and_met_as_the_baseline_has_it() {
    let lab = root(&["tiny_sandstone"], "compression");
    let out = scratch("compression-out");
    let base = PathBuf::from(".ci/batch_baseline.json");
    let (code, stdout, err) = batch(&lab, &out, &["--baseline", base.to_str().unwrap()], "2");
    assert_eq!(code, 0, "{err}");
    assert!(
        stdout.contains("No regression against the baseline"),
        "{stdout}"
    );
    let sandstone = &summary(&out)["rows"][0];
    assert_eq!(sandstone["dataset"], "tiny_sandstone");
    assert_eq!(sandstone["status"], "met");
    assert!(sandstone["measures"]["youngs_modulus_gpa"]
        .as_f64()
        .is_some());
    assert!(out.join("tiny_sandstone/ledger.jsonl").is_file());
}

#[test]
fn a_bad_dataset_is_an_error_row_and_the_others_still_run() {
    let root = scratch("bad-root");
    std::fs::create_dir_all(root.join("broken")).unwrap();
    std::fs::write(
        root.join("broken/dataset.toml"),
        "version = 1\nname = \"broken\"\n[targets]\ntensile_strength_mpa = [9.0, 3.0]\n",
    )
    .unwrap();
    let good = root.join("tiny_marble");
    std::fs::create_dir_all(&good).unwrap();
    std::fs::copy(
        Path::new(LAB).join("tiny_marble/dataset.toml"),
        good.join("dataset.toml"),
    )
    .unwrap();
    let out = scratch("bad-out");
    let (code, stdout, _) = bpmcal(
        &[
            "batch",
            root.to_str().unwrap(),
            "--campaigns",
            CAMPAIGNS,
            "--out",
            out.to_str().unwrap(),
        ],
        "2",
    );
    assert_eq!(code, 2, "{stdout}");
    let s = summary(&out);
    let broken = &s["rows"][0];
    assert_eq!(broken["status"], "error");
    let e = broken["error"].as_str().unwrap();
    assert!(
        e.contains("broken") && e.contains("dataset.toml") && e.contains("tensile_strength_mpa"),
        "{e}"
    );
    assert_eq!(s["rows"][1]["status"], "met");
    // An empty root and a bad shard are clear errors.
    let empty = scratch("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let (code, _, err) = bpmcal(&["batch", empty.to_str().unwrap()], "2");
    assert!(
        code == 2 && err.contains("holds no dataset folder"),
        "{err}"
    );
    let (code, _, err) = bpmcal(&["batch", LAB, "--shard", "3/2"], "2");
    assert!(code == 2 && err.contains("K/N"), "{err}");
}
