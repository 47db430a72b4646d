//! The elastic-field check against hand calculations: Hondros's solution in its point-load
//! limit, and the window stress of one stretched bond.

use crate::util::{assert_rel, config, model, pair, pin};
use bpmcal::math::{Real, Vec3, MM};
use bpmcal::protocols::field::{self, Line};

#[test]
fn hondros_tends_to_the_point_load_solution_and_gives_sigma0_at_the_centre() {
    // Point load (Timoshenko & Goodier): on the loaded diameter σ_xx = σ0 and
    // σ_yy = -σ0 (3 + ρ²) / (1 - ρ²); across it σ_xx = σ0 ((1 - ρ²) / (1 + ρ²))².
    for rho in [0.0, 0.3, 0.6, 0.9] {
        let r2: Real = rho * rho;
        let (xx, yy) = field::hondros(Line::Loaded, rho, 1e-5);
        assert_rel(xx, 1.0, 1e-6, "σ_xx on the loaded diameter");
        assert_rel(
            yy,
            -(3.0 + r2) / (1.0 - r2),
            1e-6,
            "σ_yy on the loaded diameter",
        );
        let (xx, _) = field::hondros(Line::Across, rho, 1e-5);
        let want = ((1.0 - r2) / (1.0 + r2)).powi(2);
        assert!((xx - want).abs() < 1e-6, "σ_xx across: {xx} against {want}");
    }
    // A 10° arc lowers the centre's tension by about 4α²/3 (calibration.md 3.1, row 7).
    let a = 10f64.to_radians();
    let (xx, _) = field::hondros(Line::Loaded, 0.0, a);
    assert_rel(xx, (2.0 * a).sin() / a - 1.0, 1e-12, "centre, exact");
    assert_rel(
        xx,
        1.0 - 4.0 * a * a / 3.0,
        2e-3,
        "centre, small-angle series",
    );
}

#[test]
fn one_stretched_bond_gives_the_window_stress_force_times_length_over_volume() {
    let m = model(&config(|c| {
        c.bond.pbn_s = 0.0;
        c.bond.pbs_s = 0.0;
    }));
    let r = 1.875 * MM;
    let mut w = pair(&m, r, r, 0.0);
    pin(&mut w, 0);
    pin(&mut w, 1);
    w.particles.vel[1] = Vec3::new(1e-3, 0.0, 0.0);
    for _ in 0..100 {
        w.step(&m).unwrap();
    }
    let (c, l) = (
        w.bonds.core(0),
        (w.particles.pos[1] - w.particles.pos[0]).norm(),
    );
    let force = c.k[0] * (l - c.l0);
    let (half, t) = ((5.0 * MM, 3.0 * MM), 4.0 * MM);
    let s = field::window(&w, (0.5 * l, 0.0), half, t);
    let v = 4.0 * half.0 * half.1 * t;
    assert!(force > 0.0);
    assert_rel(
        s[0],
        force * l / v,
        1e-12,
        "σ_xx = F L / V, tension positive",
    );
    assert!(
        s[1].abs() < 1e-9 * s[0] && s[2].abs() < 1e-9 * s[0],
        "{s:?}"
    );
    // A window that misses the bond centre sees nothing.
    assert_eq!(field::window(&w, (0.5 * l, 4.0 * MM), half, t), [0.0; 3]);
}
