//! The readings study: combinations, config edits, the axes file's checks and the acceptance
//! rule, on constructed outcomes.

use bpmcal::paper::{self, Axis, Outcome, Reading};
use bpmcal::protocols::failure::FailureMode;

fn axis(key: &str, values: &[toml::Value]) -> Axis {
    Axis {
        key: key.into(),
        values: values.to_vec(),
    }
}

#[test]
fn every_combination_is_enumerated_with_the_manual_literal_one_first() {
    let axes = [
        axis("bond.maxgap_rule", &["lsdyna".into(), "touching".into()]),
        axis("contact.ignore", &[0.into(), 1.into()]),
        axis(
            "bond.radius_rule",
            &["min".into(), "harmonic".into(), "mean".into()],
        ),
    ];
    let all = Reading::all(&axes);
    assert_eq!(all.len(), 12);
    assert_eq!(
        all[0].label(),
        "bond.maxgap_rule = \"lsdyna\", contact.ignore = 0, bond.radius_rule = \"min\""
    );
    let mut labels: Vec<String> = all.iter().map(Reading::label).collect();
    labels.sort();
    labels.dedup();
    assert_eq!(labels.len(), 12, "no combination twice");
}

#[test]
fn a_reading_edits_the_config_and_a_bad_key_or_value_is_named() {
    let trials = paper::trials().unwrap();
    let r = Reading(vec![
        ("bond.maxgap_rule".into(), "touching".into()),
        ("contact.ignore".into(), 1.into()),
    ]);
    let c = r.apply(&trials[2].config).unwrap();
    assert_eq!(c.bond.maxgap_rule, bpmcal::io::config::GapRule::Touching);
    assert_eq!(c.contact.ignore, 1);
    assert_eq!(
        c.bond.pbn_s, trials[2].config.bond.pbn_s,
        "the rest is kept"
    );
    let bad = Reading(vec![("bond.maxgap_rul".into(), "touching".into())]);
    let e = bad.apply(&trials[2].config).unwrap_err().to_string();
    assert!(e.contains("maxgap_rul"), "{e}");
    let dir = std::env::temp_dir().join(format!("bpmcal-axes-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("axes.toml");
    std::fs::write(
        &file,
        "[[axis]]\nkey = \"contact.ignore\"\nvalues = [0, 7]\n",
    )
    .unwrap();
    let e = paper::axes(&file, &trials).unwrap_err().to_string();
    assert!(
        e.contains("axes.toml") && e.contains("contact.ignore"),
        "{e}"
    );
    std::fs::write(&file, "[[axis]]\nkey = \"contact.ignore\"\nvalues = []\n").unwrap();
    let e = paper::axes(&file, &trials).unwrap_err().to_string();
    assert!(e.contains("at least one value"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

fn outcome(name: &str, study: (f64, f64), got: (f64, f64), mode: FailureMode) -> Outcome {
    Outcome {
        name: name.into(),
        study,
        strength_mpa: (got.0, 0.1),
        displacement_mm: (got.1, 0.01),
        modes: vec![mode; 5],
        coordination: 5.0,
        errors: Vec::new(),
        curve: Vec::new(),
    }
}

#[test]
fn acceptance_needs_every_trial_in_its_band_a_central_mode_and_the_study_order() {
    let central = FailureMode::CentralMultiple;
    let good = vec![
        outcome("trial1", (10.66, 0.92), (10.9, 1.0), central),
        outcome("trial2", (12.05, 0.88), (12.5, 0.9), central),
        outcome("trial3", (10.01, 1.18), (10.2, 1.2), FailureMode::Central),
        outcome("trial4", (9.33, 0.84), (9.1, 0.8), central),
    ];
    assert!(paper::accepted(&good));
    // 16 % too strong in one trial.
    let mut strong = good.clone();
    strong[0].strength_mpa.0 = 10.66 * 1.16;
    assert!(!paper::accepted(&strong));
    // 26 % too far in displacement.
    let mut far = good.clone();
    far[2].displacement_mm.0 = 1.18 * 1.26;
    assert!(!paper::accepted(&far));
    // Not split.
    let mut whole = good.clone();
    whole[3].modes = vec![FailureMode::None; 5];
    assert!(!paper::accepted(&whole));
    // Each in its band, but trial 1 stronger than trial 2.
    let mut order = good.clone();
    order[0].strength_mpa.0 = 12.2;
    order[1].strength_mpa.0 = 11.9;
    assert!(order.iter().all(Outcome::meets));
    assert!(!paper::accepted(&order));
    assert_eq!(paper::misses(&order), ["trial1 stronger than trial2"]);
    assert_eq!(paper::misses(&strong), ["trial1 strength +16 % (±15 %)"]);
    assert_eq!(paper::misses(&whole), ["trial4 mode none"]);
    // The distance counts each tolerance as 1.
    let o = outcome("trial3", (10.0, 1.0), (11.5, 1.25), FailureMode::Central);
    assert!((o.distance() - 2.0).abs() < 1e-9, "{}", o.distance());
}

#[test]
fn the_shipped_granite_dataset_holds_the_studys_lab_band() {
    use bpmcal::measure::Measure;
    let ds =
        bpmcal::io::lab::Dataset::load(std::path::Path::new("lab_data/gemencheh_granite")).unwrap();
    let t = &ds.targets;
    assert_eq!(
        t.range(Measure::TensileStrength),
        Some(paper::LAB_STRENGTH_MPA)
    );
    assert_eq!(
        t.range(Measure::PeakDisplacement),
        Some(paper::LAB_DISPLACEMENT_MM)
    );
    assert_eq!(
        t.failure_mode.map(|m| m.label().replace('-', " ")),
        Some(paper::LAB_MODE.to_string())
    );
}
