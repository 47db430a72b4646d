//! Unit tests of the fits against hand-made residuals.

use super::*;

fn data(f: impl Fn(f64) -> f64, var: f64) -> Vec<Residual> {
    (1..=10)
        .map(|k| {
            let x = k as f64;
            Residual::known(x, f(x), var)
        })
        .collect()
}

fn zero() -> Model {
    Model::scattered(Shape::Zero)
}

#[test]
fn the_coupling_takes_a_level_of_either_sign_into_its_sfp() {
    let at = |r: f64| Residual::known(5.0, r, 1e-4);
    // The lab's ramp compliance is 0.05 mm/kN below the model's, whose coupling gives 0.1.
    let (f, bound) = coupling(&[at(-0.05), at(-0.048), at(-0.052)], 0.1, 1.0, false, "sfp");
    assert!(f.delta_aic < SUPPORT && f.holds_out() && !bound, "{f:?}");
    assert!((f.params[0].1 - 2.0).abs() < 1e-9, "{f:?}");
    // A lab 0.05 mm/kN softer: a coupling of 0.15 mm/kN, SFP 0.1 / 0.15 of the model's.
    let (g, _) = coupling(&[at(0.05), at(0.048), at(0.052)], 0.1, 1.0, false, "sfp");
    assert!(g.delta_aic < SUPPORT, "{g:?}");
    assert!((g.params[0].1 - 2.0 / 3.0).abs() < 1e-9, "{g:?}");
    // More than the coupling holds: SFP stops at ten times, or at a tenth, and says so.
    let (h, bound) = coupling(&[at(-0.2)], 0.1, 1.5, false, "sfp");
    assert_eq!((h.params[0].1, bound), (15.0, true));
    let (i, bound) = coupling(&[at(5.0)], 0.1, 1.5, false, "sfp");
    assert!((i.params[0].1 - 0.15).abs() < 1e-12 && bound, "{i:?}");
    // Nothing to take up: SFP kept, the parameter charged.
    let (j, _) = coupling(&[at(0.0), at(0.0), at(0.0)], 0.1, 1.5, false, "sfp");
    assert_eq!(j.params[0].1, 1.5);
    assert!((j.delta_aic - 2.0).abs() < 1e-9, "{j:?}");
}

#[test]
fn a_series_spring_is_found_and_charged_one_parameter() {
    let spring = Model::scattered(Shape::Proportional { signed: false });
    let fit = compare(&data(|x| 0.02 * x, 1e-4), zero(), spring, &["c"]);
    assert!((fit.params[0].1 - 0.02).abs() < 1e-12);
    assert!(fit.delta_aic < -30.0 && fit.holds_out(), "{fit:?}");
    assert!(fit.held_out.unwrap().rms_after < 1e-9, "{fit:?}");
    let none = compare(&data(|_| 0.0, 1e-4), zero(), spring, &["c"]);
    assert_eq!(
        none.delta_aic, 2.0,
        "nothing to explain costs its parameter"
    );
}

#[test]
fn the_specimens_own_scatter_is_charged_before_a_level_is_supported() {
    // ±0.1 from specimen to specimen, a level of 0.02 and a seed noise of 0.01: without
    // the lab's scatter in the likelihood the level would look 20 standard errors strong.
    let d = data(|x| 0.02 + if x as i64 % 2 == 0 { 0.1 } else { -0.1 }, 1e-4);
    let level = Model::scattered(Shape::Level { signed: false });
    let f = compare(&d, zero(), level, &["a"]);
    assert!(f.delta_aic > SUPPORT, "{f:?}");
    assert!(
        (f.scatter.0 - 0.1).abs() < 0.02,
        "the scatter it charged: {f:?}"
    );
    let naive = compare(
        &d,
        Model {
            scatter: false,
            ..zero()
        },
        Model {
            scatter: false,
            ..level
        },
        &["a"],
    );
    assert!(naive.delta_aic < -30.0, "{naive:?}");
    // The same level alone, with the noise: supported.
    let g = compare(
        &data(|x| 0.1 + 0.005 * (x % 3.0 - 1.0), 1e-4),
        zero(),
        level,
        &["a"],
    );
    assert!(g.delta_aic < SUPPORT && g.holds_out(), "{g:?}");
}

#[test]
fn a_mixture_names_its_carriers_and_each_ones_own_effect() {
    // Curves 2, 5 and 6 of 8 seat by 0.3-1.1 mm; the rest read within 0.01 mm.
    let travel = [0.0, 0.3, 0.0, 0.0, 0.7, 1.1, 0.0, 0.0];
    let d: Vec<Residual> = travel
        .iter()
        .enumerate()
        .map(|(i, &t)| Residual::known(1.0, t + 0.01 * (i as f64 - 3.5) / 3.5, 1e-4))
        .collect();
    let m = compare(&d, zero(), Model::scattered(Shape::Mixture), &["u"]);
    assert_eq!(m.carriers.as_deref(), Some(&[1, 4, 5][..]), "{m:?}");
    for &i in &[1, 4, 5] {
        assert!((m.effects[i] - d[i].r).abs() < 0.01, "{m:?}");
    }
    assert!(m.delta_aic < -20.0 && m.holds_out(), "{m:?}");
    let common = compare(
        &d,
        zero(),
        Model::scattered(Shape::Level { signed: false }),
        &["u"],
    );
    assert!(
        m.delta_aic < common.delta_aic,
        "mixture {m:?}, common {common:?}"
    );
    // Nothing: no support.
    let clean = data(|x| 0.005 * (x % 3.0 - 1.0), 1e-4);
    assert!(compare(&clean, zero(), Model::scattered(Shape::Mixture), &["u"]).delta_aic > SUPPORT);
}

#[test]
fn an_extension_that_fits_in_sample_only_loses_on_held_out_specimens() {
    // Two of four specimens carry 0.3 and 3 at a noise of 0.001: in-sample the mixture
    // fits them as a group of their own, but each, held out, is predicted from the other
    // alone, ten times off.
    let d: Vec<Residual> = [0.0, 0.001, 0.3, 3.0]
        .iter()
        .map(|&r| Residual::known(1.0, r, 1e-6))
        .collect();
    let m = compare(&d, zero(), Model::scattered(Shape::Mixture), &["u"]);
    assert!(m.delta_aic < SUPPORT, "{m:?}");
    let h = m.held_out.unwrap();
    assert!(h.gain <= 0.0 && !m.holds_out(), "{m:?}");
}

#[test]
fn a_trend_is_told_from_scatter() {
    let trendy = data(|x| 0.05 * x, 1e-4);
    let t = trend(&trendy, "b");
    assert!(
        t.delta_aic < SUPPORT && (t.params[0].1 - 0.05).abs() < 1e-9,
        "{t:?}"
    );
    assert!(t.delta_aic < scatter(&trendy, "tau").delta_aic);
    // Scatter without trend: alternating ±0.1, noise sd 0.01.
    let noisy = data(|x| if x as i64 % 2 == 0 { 0.1 } else { -0.1 }, 1e-4);
    let s = scatter(&noisy, "tau");
    assert!(s.delta_aic < SUPPORT && s.holds_out(), "{s:?}");
    assert!((s.params[0].1 - 0.1).abs() < 0.02, "τ {:?}", s.params);
    let t = trend(&noisy, "b");
    assert!(s.delta_aic < t.delta_aic, "a scatter, not a trend: {t:?}");
    // Within the noise: nothing supported.
    let clean = data(|x| if x as i64 % 2 == 0 { 0.01 } else { -0.01 }, 1e-4);
    assert!(scatter(&clean, "tau").delta_aic > SUPPORT);
    assert!(trend(&clean, "b").delta_aic > SUPPORT);
}

#[test]
fn a_ratio_beyond_its_noise_is_supported() {
    let at = |r: f64| Residual::known(0.0, r, 0.01);
    assert!(ratio(at(0.5), "k").delta_aic < SUPPORT);
    assert!(ratio(at(0.05), "k").delta_aic > SUPPORT);
}
