//! The compression test on a small cylinder: its gauge modulus and Poisson's ratio against
//! the affine estimate of its own bond network, its platen modulus below the gauge modulus
//! (the platen contacts are a series spring), and a compressive strength above the tensile.

use bpmcal::engine::packing;
use bpmcal::math::{Real, MPA};
use bpmcal::protocols::{brazil, ucs};
use bpmcal::{Config, Model};
use std::f64::consts::PI;
use std::path::Path;

#[test]
#[cfg_attr(
    not(feature = "physics"),
    ignore = "physics tier: cargo test --release --features physics"
)]
fn a_small_cylinder_has_the_modulus_of_its_bond_network() {
    let rough = Config::load(Path::new("tests/data/small_disc.toml")).unwrap();
    let mut smooth = rough.clone();
    smooth.platen.fric = 0.0;
    let m = Model::from_config(&smooth).unwrap();
    // Affine (Voigt) moduli of the network (model.md 2.6; E checked against a hand sum of the
    // bonds below): ν = (1 - a) / (4 + a), a = PBS.
    let e_affine = ucs::affine_modulus(&m, &ucs::cylinder(&m).unwrap());
    let nu_affine = ucs::affine_poisson(m.bond.pbs);
    let (r, _) = ucs::run(&m, |_| {}).unwrap();
    // Frictionless platens: uniaxial stress. A random network relaxes non-affinely, softer
    // than the Voigt bound (not by half); the soft contacts of touching unbonded pairs add
    // a few percent.
    let e = r.youngs_modulus_tangent;
    assert!(
        e > 0.5 * e_affine && e < 1.05 * e_affine,
        "E {:.2} GPa against the affine {:.2} GPa",
        e / 1e9,
        e_affine / 1e9
    );
    assert!(
        (r.youngs_modulus_secant / e - 1.0).abs() < 0.1,
        "a bonded cylinder is linear to half its peak: secant {:.2} GPa, tangent {:.2} GPa",
        r.youngs_modulus_secant / 1e9,
        e / 1e9
    );
    // Relaxation frees the lateral motion the affine field forbids.
    assert!(
        r.poisson_ratio > nu_affine - 0.02 && r.poisson_ratio < 0.5,
        "nu {:.3} against the affine {nu_affine:.3}",
        r.poisson_ratio
    );
    assert!(
        r.youngs_modulus_platen < e,
        "the platen contacts add compliance: platen {:.2} GPa, gauges {:.2} GPa",
        r.youngs_modulus_platen / 1e9,
        e / 1e9
    );
    assert!(r.run.post_peak, "the force must fall after the peak");
    assert_eq!(r.curve.len(), r.gauges.len());
    // Platen friction holds the ends from spreading: the gauges read a stiffer, less
    // expansive cylinder.
    let (f, _) = ucs::run(&Model::from_config(&rough).unwrap(), |_| {}).unwrap();
    assert!(
        f.youngs_modulus_tangent > e && f.poisson_ratio < r.poisson_ratio,
        "friction {}: E {:.2} GPa, nu {:.3}; frictionless: E {:.2} GPa, nu {:.3}",
        rough.platen.fric,
        f.youngs_modulus_tangent / 1e9,
        f.poisson_ratio,
        e / 1e9,
        r.poisson_ratio
    );
    let (b, _) = brazil::run(&Model::from_config(&rough).unwrap(), |_| {}).unwrap();
    assert!(
        f.ucs > 2.0 * b.tensile_strength,
        "UCS {:.1} MPa, BTS {:.1} MPa",
        f.ucs / MPA,
        b.tensile_strength / MPA
    );
}

#[test]
fn a_specimens_particle_count_is_drawn_without_packing_it() {
    for path in [
        "tests/data/small_disc.toml",
        "calibration/trials/trial3.toml",
    ] {
        let m = Model::from_config(&Config::load(Path::new(path)).unwrap()).unwrap();
        let disc = brazil::specimen(&m).unwrap().0.particles.len();
        assert_eq!(brazil::particles(&m), disc, "{path}");
        assert_eq!(
            ucs::particles(&m),
            ucs::cylinder(&m).unwrap().len(),
            "{path}"
        );
    }
}

#[test]
fn a_packing_made_again_is_the_fresh_one_to_the_bit_with_its_own_models_masses() {
    let m = Model::from_config(&Config::load(Path::new("tests/data/small_disc.toml")).unwrap())
        .unwrap();
    let (pos, radius, _) = packing::fresh(&m, m.disc_radius, m.thickness).unwrap();
    let (first, _) = packing::pack(&m).unwrap();
    let (again, _) = packing::pack(&m).unwrap();
    for p in [&first, &again] {
        assert!(p.pos == pos && p.radius == radius);
    }
    // The density sets the masses, not the packing.
    let mut dense = m.clone();
    dense.density *= 2.0;
    let (heavy, _) = packing::pack(&dense).unwrap();
    assert!(heavy.pos == pos);
    assert!((heavy.mass.iter().zip(&first.mass)).all(|(a, b)| (a / b - 2.0).abs() < 1e-12));
    // Another seed or another radius range is another packing.
    for other in [
        Model {
            seed: m.seed + 1,
            ..m.clone()
        },
        Model {
            r_max: 0.95 * m.r_max,
            ..m.clone()
        },
    ] {
        let (p, _) = packing::pack(&other).unwrap();
        let (q, r, _) = packing::fresh(&other, m.disc_radius, m.thickness).unwrap();
        assert!(p.pos != pos && p.pos == q && p.radius == r);
    }
    // The compression cylinder of the same seed is a packing of its own.
    let cylinder = ucs::cylinder(&m).unwrap().len();
    let fresh = packing::fresh(&m, m.disc_radius, m.ucs_height)
        .unwrap()
        .0
        .len();
    assert!(cylinder == fresh && cylinder != first.len());
}

#[test]
fn the_affine_modulus_is_the_voigt_sum_of_the_bonds_and_scales_as_pbn_and_sfa_squared() {
    let c = Config::load(Path::new("tests/data/small_disc.toml")).unwrap();
    let m = Model::from_config(&c).unwrap();
    let cylinder = ucs::cylinder(&m).unwrap();
    // By hand from the bonds the specimen makes (model.md 2.6): E = C0 (2 + 3a) / (3 (4 + a)).
    let (w, _) = ucs::specimen(&m).unwrap();
    let volume = PI * m.disc_radius * m.disc_radius * m.ucs_height;
    let c0: Real = w
        .bonds
        .info
        .iter()
        .map(|b| b.section.kn * b.l0 * b.l0)
        .sum::<Real>()
        / volume;
    let a = m.bond.pbs;
    let e = ucs::affine_modulus(&m, &cylinder);
    crate::util::assert_rel(
        e,
        c0 * (2.0 + 3.0 * a) / (3.0 * (4.0 + a)),
        1e-12,
        "affine E",
    );
    let with = |edit: &dyn Fn(&mut Config)| {
        let mut d = c.clone();
        edit(&mut d);
        ucs::affine_modulus(&Model::from_config(&d).unwrap(), &cylinder)
    };
    crate::util::assert_rel(with(&|d| d.bond.pbn *= 2.0), 2.0 * e, 1e-12, "2 PBN");
    // The bond radius is SFA times the smaller radius: its area, so k_n, goes as SFA².
    crate::util::assert_rel(with(&|d| d.bond.sfa *= 1.1), 1.21 * e, 1e-12, "1.1 SFA");
    // A shorter MAXGAP bonds fewer pairs.
    let fewer = with(&|d| d.bond.maxgap = -0.3);
    assert!(
        fewer < 0.9 * e,
        "MAXGAP -0.3 mm: {fewer:.3e} Pa against {e:.3e} Pa"
    );
}
