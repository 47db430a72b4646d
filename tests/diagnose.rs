//! Diagnosis on synthetic datasets built by the simulator with one hidden effect, its
//! magnitude drawn from a seeded generator between barely detectable and strong, and
//! measurement noise: the diagnosis must name the effect, and `none` on clean data.

use bpmcal::calibration::{self, ledger::Ledger, Campaign};
use bpmcal::diagnose::synthetic::Machine;
use bpmcal::diagnose::{self, synthetic, Cause, Diagnosis, Options, Status};
use bpmcal::rng::Rng;
use std::path::{Path, PathBuf};
use std::sync::Arc;

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("bpmcal-diagnose-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Builds the dataset of `cause` at strength `u` on the 30 mm disc and diagnoses it.
pub fn case(cause: &str, u: f64, seed: u64) -> Diagnosis {
    // The small disc peaks near 7 kN at about 1 mm.
    Case {
        campaign: "tests/data/diagnose_campaign.toml",
        peak: (7.0, 1.0),
        specimens: 6,
        ..Case::tiny(cause, u, seed)
    }
    .diagnose()
}

/// A synthetic dataset and its diagnosis.
struct Case<'a> {
    /// The base calibration's campaign; its template is the true model.
    campaign: &'a str,
    /// The true model's peak (kN, mm), which scales the effect.
    peak: (f64, f64),
    specimens: usize,
    cause: &'a str,
    /// The effect's magnitude in [0, 1].
    u: f64,
    seed: u64,
    machine: Machine,
    /// The specimens the effect is hidden in (`None`: all).
    carriers: Option<Vec<usize>>,
}

impl<'a> Case<'a> {
    /// 4 specimens of the 21 mm tiny disc (peak about 3.3 kN at 0.9 mm), clean records.
    fn tiny(cause: &'a str, u: f64, seed: u64) -> Case<'a> {
        Case {
            campaign: "tests/data/diagnose_tiny_campaign.toml",
            peak: (3.3, 0.9),
            specimens: 4,
            cause,
            u,
            seed,
            machine: Machine::CLEAN,
            carriers: None,
        }
    }

    /// Builds the dataset and diagnoses it.
    fn diagnose(self) -> Diagnosis {
        let (campaign, template) = Campaign::load(Path::new(self.campaign)).unwrap();
        let hidden = synthetic::parse_hidden(self.cause).expect("a cause or none");
        let effect = synthetic::Effect::at(hidden, self.u, self.peak.0, self.peak.1);
        let dir = scratch(&format!("{}-{}-{}", self.cause, self.seed, self.specimens));
        let plan = synthetic::Plan {
            base: template.clone(),
            effect,
            specimens: self.specimens,
            seed: self.seed,
            machine: self.machine,
            carriers: self.carriers,
        };
        let ds = synthetic::write(&plan, &dir).unwrap();
        let d = diagnose::diagnose(
            &ds,
            &campaign,
            &template,
            calibration::simulator(),
            Ledger::memory(),
            &Options::default(),
            Arc::new(|_| {}),
        )
        .unwrap();
        let _ = std::fs::remove_dir_all(&dir);
        d
    }
}

fn summary(d: &Diagnosis) -> String {
    d.causes
        .iter()
        .map(|c| {
            format!(
                "{} {:?} {:?} [{}]",
                c.cause.name(),
                c.status,
                c.score.map(|s| (s * 10.0).round() / 10.0),
                c.note
            )
        })
        .collect::<Vec<_>>()
        .join("; ")
}

/// The magnitude of a case: drawn in [0, 1] from the test's seeded generator.
fn magnitude(seed: u64) -> f64 {
    Rng::new(seed).uniform()
}

macro_rules! named {
    ($test:ident, $cause:expr, $seed:expr) => {
        #[test]
        #[cfg_attr(
            not(feature = "physics"),
            ignore = "physics tier: cargo test --release --features physics"
        )]
        fn $test() {
            let u = magnitude($seed);
            let d = case($cause, u, $seed);
            assert_eq!(d.cause_name(), $cause, "magnitude {u:.2}: {}", summary(&d));
            let j = diagnose::report::json(&d);
            assert_eq!(j["cause"], $cause);
            let tested = j["causes_tested"].as_array().expect("causes_tested");
            assert_eq!(tested.len(), 7, "{j}");
            assert!(tested
                .iter()
                .all(|c| c["name"].is_string() && c["status"].is_string()));
            assert!(
                j["extension_params"].is_object() && j.get("gain").is_some(),
                "{j}"
            );
            if $cause != "none" {
                let g = d.gain.as_ref().expect("a named cause has a measured gain");
                assert!(g.error_after < g.error_before, "gain {g:?}");
                assert!(!d.extension_params.is_empty() || $cause == "ucs_bts_ratio");
            } else {
                assert!(
                    d.causes.iter().all(|c| c.status != Status::Supported),
                    "{}",
                    summary(&d)
                );
            }
        }
    };
}

/// The fast tier's real-physics diagnoses run on the 21 mm tiny disc, at drawn magnitudes.
#[test]
fn a_hidden_series_spring_on_the_tiny_disc_is_named_compliance() {
    let u = magnitude(3);
    let d = Case::tiny("compliance", u, 3).diagnose();
    assert_eq!(
        d.cause,
        Some(Cause::Compliance),
        "magnitude {u:.2}: {}",
        summary(&d)
    );
    let g = d.gain.as_ref().expect("a named cause has a measured gain");
    assert!(g.error_after < g.error_before, "gain {g:?}");
}

/// Real-like records on the tiny disc (a pre-load of 15 % of the peak, 30-130 points at
/// irregular displacements, force noise of 0.5 % of the peak): clean data stays `none`.
#[test]
fn real_like_clean_records_on_the_tiny_disc_come_back_none() {
    let d = Case {
        machine: Machine::REAL_LIKE,
        ..Case::tiny("none", 0.0, 11)
    }
    .diagnose();
    assert!(
        d.causes.iter().all(|c| c.status != Status::Supported),
        "{}",
        summary(&d)
    );
}

/// The same records with a series spring hidden at a drawn magnitude: named compliance.
#[test]
fn a_series_spring_in_real_like_records_on_the_tiny_disc_is_named_compliance() {
    let u = magnitude(12);
    let d = Case {
        machine: Machine::REAL_LIKE,
        ..Case::tiny("compliance", u, 12)
    }
    .diagnose();
    assert_eq!(
        d.cause,
        Some(Cause::Compliance),
        "magnitude {u:.2}: {}",
        summary(&d)
    );
}

/// Real-like records in which 3 of 6 specimens seat and the rest do not: named seating, as a
/// mixture that names the three. The records start at a seating load of 2 % of the peak: a
/// toe that closes below the pre-load is gone from the record, for any reader.
#[test]
fn seating_on_some_real_like_records_is_named_with_the_specimens_that_carry_it() {
    let u = magnitude(13);
    let d = Case {
        specimens: 6,
        machine: Machine {
            preload: 0.02,
            ..Machine::REAL_LIKE
        },
        carriers: Some(vec![0, 2, 3]),
        ..Case::tiny("seating", u, 13)
    }
    .diagnose();
    assert_eq!(
        d.cause,
        Some(Cause::Seating),
        "magnitude {u:.2}: {}",
        summary(&d)
    );
    assert_eq!(d.carriers, ["s1", "s3", "s4"], "{}", summary(&d));
    let g = d.gain.as_ref().expect("a named cause has a measured gain");
    assert!(g.error_after < g.error_before, "gain {g:?}");
}

/// A lab whose platen coupling is stiffer than the model's (real-like records made at a higher
/// SFP than the template's 1): the model is the softer one, and the cause names its coupling,
/// with the SFP fitted within 20 % of the hidden one and the gain measured on the rerun.
#[test]
fn a_stiffer_lab_coupling_is_named_coupling_with_its_sfp() {
    let u = magnitude(8);
    let synthetic::Effect::Coupling(k) = synthetic::Effect::at(Some(Cause::Coupling), u, 3.3, 0.9)
    else {
        unreachable!()
    };
    let d = Case {
        specimens: 6,
        machine: Machine::REAL_LIKE,
        ..Case::tiny("coupling", u, 8)
    }
    .diagnose();
    assert_eq!(
        d.cause,
        Some(Cause::Coupling),
        "SFP x {k:.2}: {}",
        summary(&d)
    );
    let sfp = d.extension_params[0].1;
    assert!(
        (sfp / k - 1.0).abs() <= 0.2,
        "SFP {sfp:.2} against the hidden {k:.2}: {}",
        summary(&d)
    );
    let g = d.gain.as_ref().expect("a named cause has a measured gain");
    assert_eq!(g.measured_by, "rerun");
    assert!(g.error_after < g.error_before, "gain {g:?}");
}

named!(clean_data_comes_back_none, "none", 1);
named!(a_hidden_toe_is_named_seating, "seating", 2);
named!(a_hidden_series_spring_is_named_compliance, "compliance", 3);
named!(
    hidden_specimen_scatter_is_named_heterogeneity,
    "heterogeneity",
    4
);
named!(a_hidden_size_trend_is_named_size, "size", 5);
named!(a_hidden_rate_trend_is_named_rate, "rate", 6);
named!(
    a_hidden_strength_ratio_is_named_ucs_bts_ratio,
    "ucs_bts_ratio",
    7
);

/// The larger study behind the README's confusion matrix: every cause at `STUDY` magnitudes
/// spread over its range, each on its own seed (from 100, or `BPMCAL_STUDY_SEED`). Run with
/// `cargo test --release --test tests diagnose::study -- --ignored --nocapture`.
#[test]
#[ignore]
fn study() {
    const STUDY: usize = 3;
    let base: u64 = std::env::var("BPMCAL_STUDY_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(100);
    let mut rows = Vec::new();
    let names: Vec<&str> = synthetic::hidden()
        .map(|c| c.map_or("none", Cause::name))
        .collect();
    for (ci, cause) in names.iter().enumerate() {
        for k in 0..STUDY {
            let u = (k as f64 + 0.5) / STUDY as f64;
            let seed = base + (ci * STUDY + k) as u64;
            let d = case(cause, u, seed);
            eprintln!(
                "{cause} u {u:.2} seed {seed}: named {} ({})",
                d.cause_name(),
                summary(&d)
            );
            rows.push((cause.to_string(), d.cause_name().to_string()));
        }
    }
    println!("| hidden \\ named | {} |", names.join(" | "));
    println!("|---|{}", "---|".repeat(names.len()));
    for &h in &names {
        let counts: Vec<String> = names
            .iter()
            .map(|n| {
                rows.iter()
                    .filter(|r| r.0 == h && r.1 == *n)
                    .count()
                    .to_string()
            })
            .collect();
        println!("| {h} | {} |", counts.join(" | "));
    }
    let hits = rows.iter().filter(|r| r.0 == r.1).count();
    println!("named correctly: {hits} of {}", rows.len());
}

/// ±1 from a seed and a stream, deterministic.
fn wobble(seed: u64, k: u64) -> f64 {
    ((seed * 7919 + k * 104_729) % 13) as f64 / 6.0 - 1.0
}

/// A stand-in disc, linear to its peak: strength 0.33 PBN_S (1 ± 1 %) MPa; platen travel
/// u = F (30 / (PBN t) + 1.2 / (SFP t)) (1 ± 1 %) ± 0.005 mm (F kN, PBN GPa, t mm: the rock and
/// the platen contacts in series, the latter the indentation); E = 2.3 PBN, UCS 6 times the
/// strength, ν 0.2.
fn elastic() -> calibration::Simulator {
    use bpmcal::calibration::{Detail, RunSummary};
    use bpmcal::measure::{Measure, Test};
    use bpmcal::protocols::failure::FailureMode;
    Arc::new(|c: &bpmcal::io::config::Config, tests: &[Test]| {
        let (b, t, d) = (&c.bond, c.specimen.thickness_mm, c.specimen.diameter_mm);
        let s = 0.33 * b.pbn_s * (1.0 + 0.01 * wobble(c.seed, 0));
        let p = s * std::f64::consts::PI * d * t / 2.0 / 1e3;
        let (rock, platen) = (30.0 / (b.pbn * t), 1.2 / (c.platen.sfp * t));
        let k = (rock + platen) * (1.0 + 0.01 * wobble(c.seed, 1));
        let toe = 0.005 * wobble(c.seed, 2);
        let curve: Vec<(f64, f64)> = (0..=40)
            .map(|i| {
                let f = p * i as f64 / 40.0;
                (toe.max(0.0) + k * f, f)
            })
            .collect();
        let mut values = std::collections::BTreeMap::from([
            (Measure::TensileStrength, s),
            (Measure::PeakDisplacement, curve[40].0),
        ]);
        if tests.contains(&Test::Ucs) {
            values.insert(Measure::YoungsModulus, 2.3 * b.pbn);
            values.insert(Measure::Ucs, 6.0 * s);
            values.insert(Measure::PoissonRatio, 0.2);
        }
        RunSummary {
            values,
            failure_mode: FailureMode::CentralMultiple,
            crushing: false,
            post_peak: true,
            error: None,
            wall_s: 0.0,
            detail: Detail {
                curve,
                indentation_mm: platen * p,
                platen_modulus_gpa: Some(b.pbn),
            },
        }
    })
}

/// Five lab specimens of the stand-in at the template's bonds, 17-25 mm across, made at
/// `sfp` times the template's SFP, each read through `extra(i, F)` [mm] added to the travel.
fn standin_dataset(
    name: &str,
    sfp: f64,
    extra: impl Fn(usize, f64) -> f64,
) -> (Diagnosis, PathBuf) {
    use std::fmt::Write as _;
    let (campaign, template) =
        Campaign::load(Path::new("tests/data/diagnose_tiny_campaign.toml")).unwrap();
    let dir = scratch(&format!("standin-{name}"));
    std::fs::create_dir_all(dir.join("curves")).unwrap();
    let sim = elastic();
    let mut rows = String::from(
        "id,diameter_mm,thickness_mm,curve,tensile_strength_mpa,peak_displacement_mm,failure_mode\n",
    );
    for i in 0..5 {
        let mut c = template.clone();
        c.specimen.diameter_mm = 17.0 + 2.0 * i as f64;
        c.specimen.thickness_mm = c.specimen.diameter_mm / 2.0;
        c.platen.sfp *= sfp;
        c.seed = 100 + i as u64;
        let r = sim(&c, &[bpmcal::measure::Test::Brazil]);
        let mut curve = String::from("displacement_mm,force_kn\n");
        for &(u, f) in &r.detail.curve {
            let _ = writeln!(curve, "{:.6},{f:.6}", u + extra(i, f));
        }
        std::fs::write(dir.join(format!("curves/s{}.csv", i + 1)), curve).unwrap();
        let (u, f) = *r.detail.curve.last().unwrap();
        let _ = writeln!(
            rows,
            "s{},{},{},curves/s{}.csv,{:.4},{:.4},central-multiple",
            i + 1,
            c.specimen.diameter_mm,
            c.specimen.thickness_mm,
            i + 1,
            r.strength(),
            u + extra(i, f)
        );
    }
    std::fs::write(dir.join("specimens.csv"), rows).unwrap();
    std::fs::write(
        dir.join("dataset.toml"),
        format!(
            "version = 1\nname = \"standin-{name}\"\n[material]\nyoungs_modulus_gpa = {}\n",
            2.3 * template.bond.pbn
        ),
    )
    .unwrap();
    let ds = bpmcal::io::lab::Dataset::load(&dir).unwrap();
    let d = diagnose::diagnose(
        &ds,
        &campaign,
        &template,
        sim,
        Ledger::memory(),
        &Options::default(),
        Arc::new(|_| {}),
    )
    .unwrap();
    (d, dir)
}

/// The diagnosis runs every simulation through the injected simulator: on a stand-in, clean
/// specimens come back `none`, a series spring is named `compliance` at its value, a lab
/// coupling twice as stiff is named `coupling` at SFP 2, and a closure on two of five
/// specimens is named `seating` with those two.
#[test]
fn diagnose_on_a_stand_in_names_each_test_system_cause_and_its_size() {
    let (clean, dir) = standin_dataset("clean", 1.0, |_, _| 0.0);
    let _ = std::fs::remove_dir_all(dir);
    assert_eq!(clean.cause, None, "{}", summary(&clean));

    let (spring, dir) = standin_dataset("spring", 1.0, |_, f| 0.04 * f);
    let _ = std::fs::remove_dir_all(dir);
    assert_eq!(
        spring.cause,
        Some(Cause::Compliance),
        "{}",
        summary(&spring)
    );
    let c = spring.extension_params[0].1;
    assert!(
        (c / 0.04 - 1.0).abs() < 0.1,
        "compliance {c}: {}",
        summary(&spring)
    );

    let (stiff, dir) = standin_dataset("coupling", 2.0, |_, _| 0.0);
    let _ = std::fs::remove_dir_all(dir);
    assert_eq!(stiff.cause, Some(Cause::Coupling), "{}", summary(&stiff));
    let sfp = stiff.extension_params[0].1;
    assert!(
        (sfp / 2.0 - 1.0).abs() < 0.1,
        "SFP {sfp}: {}",
        summary(&stiff)
    );
    assert_eq!(stiff.gain.as_ref().unwrap().measured_by, "rerun");

    let (seated, dir) = standin_dataset("seating", 1.0, |i, f| {
        if [1, 3].contains(&i) {
            0.1 * (1.0 - (-f / 0.2).exp())
        } else {
            0.0
        }
    });
    let _ = std::fs::remove_dir_all(dir);
    assert_eq!(seated.cause, Some(Cause::Seating), "{}", summary(&seated));
    assert_eq!(seated.carriers, ["s2", "s4"], "{}", summary(&seated));
}
