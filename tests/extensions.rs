//! The model extensions against hand calculations: the test system's reading, the IDIST
//! scatter of bond strengths, the size and rate factors on the strengths.

use crate::util::{assert_rel, config, model};
use bpmcal::engine::packing;
use bpmcal::engine::world::World;
use bpmcal::math::mean_sd;
use bpmcal::math::{Real, KN, MM, MPA};

#[test]
fn the_test_system_adds_seating_and_a_series_spring_to_the_travel() {
    let m = model(&config(|c| {
        c.test_system.closure_mm = 0.2;
        c.test_system.closure_kn = 5.0;
        c.test_system.compliance_mm_per_kn = 0.01;
    }));
    let ts = m.test_system;
    // 0.5 mm travel at 10 kN: 0.5 + 0.2 (1 - e^-2) + 0.01 x 10 = 0.77293 mm.
    assert_rel(
        ts.reading(0.5 * MM, 10.0 * KN),
        (0.5 + 0.2 * (1.0 - (-2.0f64).exp()) + 0.1) * MM,
        1e-12,
        "reading",
    );
    assert_eq!(ts.reading(0.3 * MM, 0.0), 0.3 * MM, "no force, no extra");
    let plain = model(&config(|_| {})).test_system;
    assert_eq!(
        plain.reading(0.3 * MM, 10.0 * KN),
        0.3 * MM,
        "default: the travel"
    );
}

/// The per-bond tensile strength factors of a small disc under `edit`.
fn factors(edit: impl FnOnce(&mut bpmcal::Config)) -> Vec<Real> {
    let c = config(|c| {
        c.specimen.diameter_mm = 30.0;
        c.specimen.thickness_mm = 15.0;
        edit(c);
    });
    let m = model(&c);
    let (p, _) = packing::pack(&m).unwrap();
    let w = World::free(&m, p);
    let base = c.bond.pbn_s * MPA;
    w.bonds
        .info
        .iter()
        .map(|b| b.section.tensile.unwrap() / base)
        .collect()
}

#[test]
fn idist_scatters_each_bond_strength_as_its_distribution_says() {
    let none = factors(|_| {});
    assert!(none.iter().all(|&f| f == 1.0), "IDIST 0: one value");
    let gauss = factors(|c| {
        c.bond.idist = 1;
        c.bond.strength_cov = 0.2;
    });
    let (m, sd) = mean_sd(&gauss);
    // Over n ~ 2000 bonds the sample mean has an sd of 0.2 / sqrt(n) ~ 0.005.
    assert!(
        (m - 1.0).abs() < 0.02 && (sd - 0.2).abs() < 0.02,
        "Gaussian: {m:.4} ± {sd:.4}"
    );
    let weibull = factors(|c| {
        c.bond.idist = 2;
        c.bond.weibull_modulus = 5.0;
    });
    let (m, sd) = mean_sd(&weibull);
    // Scale 1, shape 5: mean Γ(1.2) = 0.91817, sd sqrt(Γ(1.4) - Γ(1.2)²) = 0.21013.
    assert!(
        (m - 0.91817).abs() < 0.02 && (sd - 0.21013).abs() < 0.02,
        "Weibull: {m:.4} ± {sd:.4}"
    );
    let again = factors(|c| {
        c.bond.idist = 2;
        c.bond.weibull_modulus = 5.0;
    });
    assert_eq!(weibull, again, "the same seed draws the same bonds");
}

#[test]
fn size_and_rate_factors_scale_both_strengths() {
    let m = model(&config(|c| {
        c.specimen.diameter_mm = 40.0;
        c.bond.size_exponent = 0.5;
        c.bond.size_reference_mm = 50.0;
        c.bond.rate_coefficient = 0.05;
        c.bond.rate_reference_kn_s = 0.01;
        c.loading.lab_rate_kn_s = Some(1.0);
    }));
    // (50 / 40)^0.5 (1 + 0.05 ln 100) = 1.118034 x 1.230259
    let f = (50.0f64 / 40.0).sqrt() * (1.0 + 0.05 * 100.0f64.ln());
    assert_rel(
        m.bond.tensile_strength.unwrap(),
        30.0 * MPA * f,
        1e-12,
        "PBN_S",
    );
    assert_rel(
        m.bond.shear_strength.unwrap(),
        20.0 * MPA * f,
        1e-12,
        "PBS_S",
    );
    let err = bpmcal::Model::from_config(&config(|c| c.bond.idist = -2)).unwrap_err();
    assert!(err.to_string().contains("bond.idist"), "{err}");
}
