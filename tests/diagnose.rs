//! Diagnosis on synthetic datasets built by the simulator with one hidden effect, its
//! magnitude drawn from a seeded generator between barely detectable and strong, and
//! measurement noise: the diagnosis must name the effect, and `none` on clean data.

use bpmcal::calibration::{self, ledger::Ledger, Campaign};
use bpmcal::diagnose::synthetic::Machine;
use bpmcal::diagnose::{self, synthetic, Cause, Diagnosis, Options, Status};
use bpmcal::record::Seating;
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
    /// What the records hide besides.
    records: synthetic::Records,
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
            records: synthetic::Records::default(),
        }
    }

    /// Builds the dataset and diagnoses it.
    fn diagnose(self) -> Diagnosis {
        self.diagnose_with_truth().0
    }

    /// Builds the dataset, diagnoses it, and gives what its records hide per specimen
    /// (`hidden.csv`: id, plateau travel mm, its held force kN).
    fn diagnose_with_truth(self) -> (Diagnosis, Vec<(String, f64, f64)>) {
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
            records: self.records,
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
        let hidden = std::fs::read_to_string(dir.join("hidden.csv")).unwrap();
        let truth = hidden
            .lines()
            .skip(1)
            .map(|l| {
                let v: Vec<&str> = l.split(',').collect();
                (
                    v[0].to_string(),
                    v[1].parse().unwrap(),
                    v[2].parse().unwrap(),
                )
            })
            .collect();
        let _ = std::fs::remove_dir_all(&dir);
        (d, truth)
    }
}

fn summary(d: &Diagnosis) -> String {
    let findings = |fs: &[bpmcal::diagnose::Finding]| {
        fs.iter()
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
    };
    format!(
        "{}\n after the first extension: {}\n gain {:?}\n unexplained: {:?}",
        findings(&d.causes),
        findings(&d.causes_after),
        d.gain,
        d.unexplained
    )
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
                // Held out where its values can be (a single UCS cannot).
                assert!(g.held_out.is_none_or(|h| h.gain > 0.0), "held out {g:?}");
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
/// This one, on clean records, is in the physics tier: the real-like records of the next
/// tests cover what it shows.
#[test]
#[cfg_attr(
    not(feature = "physics"),
    ignore = "physics tier: cargo test --release --features physics"
)]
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
    spring_matches(&d, u);
}

/// Real-like records on the tiny disc (a pre-load of 15 % of the peak, 30-130 points at
/// irregular displacements, force noise of 0.5 % of the peak): clean data stays `none`. In the
/// physics tier: tier 1 keeps clean records staying `none` beside one zeroed late.
#[test]
#[cfg_attr(
    not(feature = "physics"),
    ignore = "physics tier: cargo test --release --features physics"
)]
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

/// The same records with a series spring hidden at a drawn magnitude: named compliance. In the
/// physics tier: tier 1 names a series spring on a stand-in, and a real cause on stroke-only
/// records (the coupling of a stiffer lab).
#[test]
#[cfg_attr(
    not(feature = "physics"),
    ignore = "physics tier: cargo test --release --features physics"
)]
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
    spring_matches(&d, u);
}

/// The series spring a diagnosis named against the one hidden at magnitude `u`: within 20 %,
/// with a held-out gain > 0.
fn spring_matches(d: &Diagnosis, u: f64) {
    let synthetic::Effect::Compliance(hidden) =
        synthetic::Effect::at(Some(Cause::Compliance), u, 3.3, 0.9)
    else {
        unreachable!("a series spring's effect")
    };
    let c = d
        .extension_params
        .iter()
        .find(|p| p.0 == "test_system.compliance_mm_per_kn")
        .expect("the spring's compliance")
        .1;
    assert!(
        (c / hidden - 1.0).abs() <= 0.2,
        "{c:.4} mm/kN against the hidden {hidden:.4}: {}",
        summary(d)
    );
    let g = d.gain.as_ref().expect("a named cause has a measured gain");
    assert!(g.held_out.unwrap().gain > 0.0, "held out {g:?}");
}

/// The seating a diagnosis read on each carrier, against what the records hid: the same
/// specimens; the travel within 20 % in the median over them and each carrier's within 0.1 mm
/// (what a pre-peak event in a tiny disc's own ramp moves its foot by); each held force
/// within 20 %.
fn seating_matches(d: &Diagnosis, truth: &[(String, f64, f64)]) {
    let hidden: Vec<&str> = truth
        .iter()
        .filter(|t| t.1 > 0.0)
        .map(|t| t.0.as_str())
        .collect();
    let Some(e) = d.extension(Cause::Seating) else {
        panic!("seating not named: {}", summary(d));
    };
    assert_eq!(e.carriers, hidden, "{}", summary(d));
    let mut ratios = Vec::new();
    let mut plateaus = 0;
    for (id, p) in &e.per_specimen {
        let t = truth.iter().find(|t| &t.0 == id).unwrap();
        let get = |k: &str| p.iter().find(|q| q.0 == k).map(|q| q.1).unwrap();
        let (travel, force) = (get("test_system.plateau_mm"), get("test_system.plateau_kn"));
        // A record read as a plateau gives its travel within 0.1 mm. One read as gradual
        // closes its own toe too (the packing's first slips, which the model's seeds do
        // not share); it counts in the median only.
        let row = d.rows.iter().find(|r| &r.id == id).unwrap();
        let kind = row.lab_reading.as_ref().map(|r| r.seating);
        if kind == Some(Seating::Plateau) {
            plateaus += 1;
            assert!(
                (travel - t.1).abs() <= 0.1,
                "{id}: travel {travel:.3} against the hidden {:.3}",
                t.1
            );
        }
        ratios.push(travel / t.1);
        assert!(
            (force / t.2 - 1.0).abs() <= 0.2,
            "{id}: force {force:.3} against the hidden {:.3}",
            t.2
        );
    }
    assert!(
        2 * plateaus > hidden.len(),
        "{plateaus} of {} read as plateaus",
        hidden.len()
    );
    ratios.sort_by(f64::total_cmp);
    let median = ratios[ratios.len() / 2];
    assert!(
        (median - 1.0).abs() <= 0.2,
        "median travel ratio {median:.3}"
    );
    let g = e.gain.as_ref().expect("a named cause has a measured gain");
    assert!(g.error_after < g.error_before, "gain {g:?}");
    assert!(g.held_out.unwrap().gain > 0.0, "held out {g:?}");
}

/// Real-like records of 10 specimens of which 7 travel at a held pre-load (10-25 % of the
/// peak, 0.3-1.2 mm, drawn per record) before their ramp: named seating on exactly those 7,
/// each one's travel and force read within 20 %, with a gain on held-out specimens.
/// In the physics tier: tier 1 keeps seating on a stand-in, and the 50 mm records of the
/// physics tier name their plateaus on exactly their carriers too.
#[test]
#[cfg_attr(
    not(feature = "physics"),
    ignore = "physics tier: cargo test --release --features physics"
)]
fn plateaus_on_seven_of_ten_records_are_named_seating_on_exactly_those_with_their_travel() {
    let (d, truth) = Case {
        specimens: 10,
        machine: Machine::REAL_LIKE,
        records: synthetic::Records {
            plateaus: vec![0, 1, 3, 4, 6, 7, 9],
            ..Default::default()
        },
        ..Case::tiny("none", 0.0, 13)
    }
    .diagnose_with_truth();
    assert_eq!(d.cause, Some(Cause::Seating), "{}", summary(&d));
    seating_matches(&d, &truth);
}

/// The same records made at 2.9 times the model's SFP, a lab ramp about twice as stiff, behind
/// the plateaus: seating named on those 7, and the coupling with it, SFP up, within 20 %,
/// resolved to 20 % by its rerun, the hidden SFP inside its interval.
/// In the physics tier, beside the plateaus alone.
#[test]
#[cfg_attr(
    not(feature = "physics"),
    ignore = "physics tier: cargo test --release --features physics"
)]
fn a_stiffer_lab_ramp_behind_plateaus_is_named_seating_and_coupling_with_sfp_up() {
    let u = 0.3;
    let synthetic::Effect::Coupling(k) = synthetic::Effect::at(Some(Cause::Coupling), u, 3.3, 0.9)
    else {
        unreachable!()
    };
    let (d, truth) = Case {
        specimens: 10,
        machine: Machine::REAL_LIKE,
        records: synthetic::Records {
            plateaus: vec![0, 1, 3, 4, 6, 7, 9],
            ..Default::default()
        },
        ..Case::tiny("coupling", u, 14)
    }
    .diagnose_with_truth();
    // Either may come first: each is fitted on the runs with the other's extension.
    let mut named = d.named();
    named.sort_by_key(|c| c.name());
    assert_eq!(named, [Cause::Coupling, Cause::Seating], "{}", summary(&d));
    seating_matches(&d, &truth);
    let c = d.extension(Cause::Coupling).unwrap();
    let sfp = c.extension_params[0].1;
    assert!(
        (sfp / k - 1.0).abs() <= 0.2,
        "SFP {sfp:.2} against {k:.2}: {}",
        summary(&d)
    );
    let g = c.gain.as_ref().unwrap();
    assert!(
        g.error_after < g.error_before && g.held_out.unwrap().gain > 0.0,
        "{g:?}"
    );
    // At 2.9 times, the ramp still moves with SFP: the rerun resolves it, and the hidden SFP
    // lies in its interval.
    let r = g
        .resolution
        .as_ref()
        .expect("the coupling says how closely");
    assert!(r.resolved(), "{r:?}");
    let [lo, hi] = r.interval.unwrap();
    assert!(lo <= k && k <= hi, "SFP {k:.2} outside {r:?}");
}

/// The case on the 50 mm granite set (docs/diagnose.md): 10 stroke-only real-like
/// records made at 4.1 times its SFP (a lab ramp about twice as stiff), one size, no E, a
/// plateau on 7: the coupling named with SFP up within 20 % and the note that PBN would look
/// the same, the seating on exactly those 7 with their travels and forces, each with a
/// held-out gain > 0, and nothing else named.
#[test]
#[cfg_attr(
    not(feature = "physics"),
    ignore = "physics tier: cargo test --release --features physics"
)]
fn fifty_mm_stroke_only_records_name_the_coupling_and_the_plateaus() {
    let u = 0.7;
    let synthetic::Effect::Coupling(k) = synthetic::Effect::at(Some(Cause::Coupling), u, 3.3, 0.9)
    else {
        unreachable!()
    };
    let case = Case {
        campaign: "calibration/diagnose_granite.toml",
        specimens: 10,
        machine: Machine::REAL_LIKE,
        records: synthetic::Records {
            plateaus: vec![0, 1, 2, 4, 5, 7, 8],
            stroke_only: true,
            ..Default::default()
        },
        ..Case::tiny("coupling", u, 21)
    };
    let (_, template) = Campaign::load(Path::new(case.campaign)).unwrap();
    let (d, truth) = case.diagnose_with_truth();
    let mut named = d.named();
    named.sort_by_key(|c| c.name());
    assert_eq!(named, [Cause::Coupling, Cause::Seating], "{}", summary(&d));
    seating_matches(&d, &truth);
    let c = d.extension(Cause::Coupling).unwrap();
    let sfp = c
        .extension_params
        .iter()
        .find(|p| p.0 == "platen.sfp")
        .unwrap()
        .1;
    let hidden = k * template.platen.sfp;
    assert!(
        (sfp / hidden - 1.0).abs() <= 0.2,
        "SFP {sfp:.2} against {hidden:.2}"
    );
    let g = c.gain.unwrap();
    assert!(g.held_out.unwrap().gain > 0.0);
    let r = g.resolution.expect("the coupling says how closely");
    let [lo, hi] = r.interval.expect("an interval");
    assert!(
        lo <= hidden && hidden <= hi,
        "SFP {hidden:.2} outside {r:?}"
    );
    let note = &d
        .causes
        .iter()
        .find(|f| f.cause == Cause::Coupling)
        .unwrap()
        .note;
    assert!(note.contains("SFP up") && note.contains("PBN"), "{note}");
}

/// A record zeroed late (its displacement at peak reads 0.02-0.05 mm) among clean real-like
/// records: named in the report and left out of what needs its zero, the rest `none`.
#[test]
fn a_record_zeroed_late_is_named_and_left_out_and_clean_records_stay_none() {
    let d = Case {
        specimens: 6,
        machine: Machine::REAL_LIKE,
        records: synthetic::Records {
            late_zero: Some(2),
            ..Default::default()
        },
        ..Case::tiny("none", 0.0, 15)
    }
    .diagnose();
    assert!(
        d.left_out
            .iter()
            .any(|l| l.starts_with("s3: its displacement at peak") && l.contains("zeroed late")),
        "{:?}",
        d.left_out
    );
    assert!(
        d.causes.iter().all(|c| c.status != Status::Supported),
        "{}",
        summary(&d)
    );
}

/// Stroke-only records (no E, ν or UCS, one diameter, one rate) of a lab ramp stiffer than
/// the model's: the coupling's reading has the right sign (SFP up) and says that a bond
/// modulus would look the same; the compliance, the size and the rate cannot be tested, and
/// say why.
#[test]
fn stroke_only_records_of_a_stiffer_lab_read_sfp_up_and_say_pbn_looks_alike() {
    let d = Case {
        specimens: 6,
        machine: Machine::REAL_LIKE,
        records: synthetic::Records {
            stroke_only: true,
            ..Default::default()
        },
        ..Case::tiny("coupling", 0.3, 16)
    }
    .diagnose();
    let coupling = d
        .causes
        .iter()
        .find(|c| c.cause == Cause::Coupling)
        .unwrap();
    let sfp = coupling.fit.as_ref().unwrap().params[0].1;
    assert!(sfp > 1.0, "SFP up: {}", coupling.note);
    assert!(
        coupling.note.contains("PBN") && coupling.note.contains("SFP up"),
        "{}",
        coupling.note
    );
    for c in [Cause::Compliance, Cause::Size, Cause::Rate] {
        let f = d.causes.iter().find(|f| f.cause == c).unwrap();
        assert_eq!(f.status, Status::Untestable, "{}", summary(&d));
        assert!(
            f.note.starts_with("no E") || f.note.starts_with("needs"),
            "{}",
            f.note
        );
    }
}

/// A record the model itself made, sampled and noised as a lab's (real-like machine, drops
/// included), read as the model's own curve is: its ramp stiffness within three of its
/// standard errors, its seating within the noise of a foot, its ramp-based displacement at
/// peak within 0.02 mm.
#[test]
fn a_record_made_by_the_model_itself_reads_as_its_curve_within_its_noise() {
    use bpmcal::record;
    let c = bpmcal::Config::load(Path::new("tests/data/tiny_disc.toml")).unwrap();
    let m = bpmcal::Model::from_config(&c).unwrap();
    let (r, _) = bpmcal::protocols::brazil::run(&m, |_| {}).unwrap();
    let curve: Vec<(f64, f64)> = r.curve[..=r.peak_index]
        .iter()
        .map(|s| (s.displacement * 1e3, s.force() / 1e3))
        .collect();
    let mut misses = 0;
    for seed in 0..20 {
        let mut rng = Rng::new(seed);
        let rec = synthetic::record(
            &curve,
            r.peak_index,
            &Machine::REAL_LIKE,
            None,
            false,
            &mut rng,
        );
        let lab = record::read(&rec).unwrap();
        let model = record::read_as(&curve, &lab).unwrap();
        let dk = lab.ramp.stiffness_kn_mm - model.ramp.stiffness_kn_mm;
        if dk.abs() > 3.0 * lab.ramp.se_kn_mm {
            misses += 1;
        }
        assert!(
            (lab.seating_mm - model.seating_mm).abs() < 0.02,
            "seed {seed}: {lab:?} {model:?}"
        );
        assert!(
            (lab.ramp_peak_mm - model.ramp_peak_mm).abs() < 0.02,
            "seed {seed}: {lab:?} {model:?}"
        );
    }
    assert!(misses <= 1, "{misses} of 20 stiffnesses beyond 3 SE");
}

/// A lab whose platen coupling is stiffer than the model's (real-like records made at a drawn
/// 2-5 times the template's SFP): the model is the softer one, and the cause names its
/// coupling with SFP up, measured on the rerun, which brings the model's ramp to the lab's
/// within the noise. Its size is within 20 % of the hidden SFP where the reruns resolve it
/// to 20 %; where they do not (above about 3 times the template's, the tiny disc's ramp
/// hardly moves with SFP), the report says so, and the hidden SFP lies in the interval given.
/// In the physics tier: tier 1 keeps the stroke-only records of a stiffer lab, SFP up.
#[test]
#[cfg_attr(
    not(feature = "physics"),
    ignore = "physics tier: cargo test --release --features physics"
)]
fn a_stiffer_lab_coupling_is_named_coupling_with_sfp_up() {
    let u = magnitude(8);
    let d = Case {
        specimens: 6,
        machine: Machine::REAL_LIKE,
        ..Case::tiny("coupling", u, 8)
    }
    .diagnose();
    assert_eq!(d.cause, Some(Cause::Coupling), "{}", summary(&d));
    assert!(d.extension_params[0].1 > 1.5, "SFP up: {}", summary(&d));
    let g = d.gain.as_ref().expect("a named cause has a measured gain");
    assert_eq!(g.measured_by, "rerun");
    assert!(g.error_after < g.error_before, "gain {g:?}");
    assert!(g.held_out.unwrap().gain > 0.0, "held out {g:?}");
    let (_, template) =
        Campaign::load(Path::new("tests/data/diagnose_tiny_campaign.toml")).unwrap();
    let synthetic::Effect::Coupling(k) = synthetic::Effect::at(Some(Cause::Coupling), u, 3.3, 0.9)
    else {
        unreachable!("a coupling's effect")
    };
    let hidden = template.platen.sfp * k;
    let r = g
        .resolution
        .as_ref()
        .expect("the coupling's reruns say how closely");
    let sfp = d.extension_params[0].1;
    if r.resolved() {
        assert!(
            (sfp / hidden - 1.0).abs() < 0.2,
            "SFP {sfp:.3}, hidden {hidden:.3}: {r:?}"
        );
    } else {
        let said = diagnose::report::summary_md(&d);
        assert!(said.contains("not resolved"), "{said}");
        if let Some([lo, hi]) = r.interval {
            assert!(lo <= hidden && hidden <= hi, "hidden {hidden:.3}: {r:?}");
        }
    }
    let after = d
        .causes_after
        .iter()
        .find(|c| c.cause == Cause::Coupling)
        .unwrap();
    assert_ne!(
        after.status,
        Status::Supported,
        "the rerun's ramp still off: {}",
        after.note
    );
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
    let r = stiff.gain.as_ref().unwrap().resolution.as_ref().unwrap();
    assert!(r.resolved(), "{r:?}");
    let [lo, hi] = r.interval.unwrap();
    assert!(lo <= 2.0 && 2.0 <= hi, "{r:?}");

    // Ramps that scatter from specimen to specimen (±30 % of the stand-in's compliance), with
    // no common level: nothing named, and the reason said.
    let (scattered, dir) = standin_dataset("scatter", 1.0, |i, f| {
        0.03 * f * [1.0, -1.0, 0.5, -0.5, 0.0][i]
    });
    let _ = std::fs::remove_dir_all(dir);
    assert_eq!(scattered.cause, None, "{}", summary(&scattered));
    assert!(
        scattered
            .unexplained
            .iter()
            .any(|u| u.starts_with("compliance: the records scatter")),
        "{:?}",
        scattered.unexplained
    );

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
