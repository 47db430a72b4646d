//! The fits of the causes' compact extensions to the residuals, each scored by Akaike's
//! criterion against the model alone (reference notes ../shared/reference/calibration.md §3).
//! The cause that calls a fit names its parameters.
//!
//! Every residual carries its noise: the model's own seed variance (of one specimen around
//! the seed mean, plus the mean's own variance) and a measurement floor. With that noise
//! known, −2 ln L = χ² + Σ ln σ², and an extension of k parameters scores
//! ΔAIC = Δ(−2 ln L) + 2k. A cause is supported when ΔAIC < −5: for one parameter that is
//! Δχ² > 7, a chance of 0.8 % on clean data, so that over the seven causes a clean dataset
//! raises a false alarm in about 6 % of cases (Bonferroni). The winner is the supported
//! cause of lowest ΔAIC.

use serde::Serialize;

/// ΔAIC below which a cause is supported.
pub const SUPPORT: f64 = -5.0;

/// One residual: what the lab measured minus what the model gave, its covariate, its noise.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Residual {
    /// The covariate (force [kN] for displacements; ln D or ln rate for strengths).
    pub x: f64,
    /// Lab minus model.
    pub r: f64,
    /// Noise variance.
    pub var: f64,
}

/// A fitted extension.
#[derive(Clone, Debug, Serialize)]
pub struct Fit {
    /// Fitted parameters, named with units.
    pub params: Vec<(String, f64)>,
    /// ΔAIC against the model alone.
    pub delta_aic: f64,
    /// RMS residual before, in the residuals' units.
    pub rms_before: f64,
    /// RMS residual after.
    pub rms_after: f64,
}

fn rms(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x * x, n + 1));
    if n == 0 {
        0.0
    } else {
        (s / n as f64).sqrt()
    }
}

fn chi2(d: &[Residual], model: impl Fn(f64) -> f64) -> f64 {
    d.iter().map(|p| (p.r - model(p.x)).powi(2) / p.var).sum()
}

/// Weighted mean of the residuals.
fn offset(d: &[Residual]) -> f64 {
    let w: f64 = d.iter().map(|p| 1.0 / p.var).sum();
    d.iter().map(|p| p.r / p.var).sum::<f64>() / w
}

/// Residuals that share one non-negative level: r = a ≥ 0 against r = 0, charged `k`
/// parameters (a seating offset in the intercepts, a compliance in the slopes).
pub fn level(d: &[Residual], key: &str, k: usize) -> Fit {
    let a = offset(d).max(0.0);
    Fit {
        params: vec![(key.into(), a)],
        delta_aic: chi2(d, |_| a) - chi2(d, |_| 0.0) + 2.0 * k as f64,
        rms_before: rms(d.iter().map(|p| p.r)),
        rms_after: rms(d.iter().map(|p| p.r - a)),
    }
}

/// Displacement residual proportional to force: r = c F, c ≥ 0 (a series spring; 1 param).
pub fn compliance(d: &[Residual], key: &str) -> Fit {
    let num: f64 = d.iter().map(|p| p.r * p.x / p.var).sum();
    let den: f64 = d.iter().map(|p| p.x * p.x / p.var).sum();
    let c = if den > 0.0 { (num / den).max(0.0) } else { 0.0 };
    Fit {
        params: vec![(key.into(), c)],
        delta_aic: chi2(d, |x| c * x) - chi2(d, |_| 0.0) + 2.0,
        rms_before: rms(d.iter().map(|p| p.r)),
        rms_after: rms(d.iter().map(|p| p.r - c * p.x)),
    }
}

/// The weighted level a of the residuals, of either sign: r = a, or r = a x with `per_force`.
pub fn signed_level(d: &[Residual], per_force: bool) -> f64 {
    let g = |x: f64| if per_force { x } else { 1.0 };
    let num: f64 = d.iter().map(|p| p.r * g(p.x) / p.var).sum();
    let den: f64 = d.iter().map(|p| g(p.x).powi(2) / p.var).sum();
    if den > 0.0 {
        num / den
    } else {
        0.0
    }
}

/// The model's own platen coupling softer than the lab's: the residuals (lab − model slopes
/// [mm/kN], or peak displacements over their force) share a level a < 0, which the coupling
/// takes up. Its compliance `c_p` [mm/kN] scales as 1 / SFP, so SFP' = SFP c_p / (c_p + a), at
/// most 10 SFP (1 param). `per_force`: the residuals are peak displacements, r = a F. A level
/// ≥ 0 is no evidence for it (that is a lab-side compliance).
pub fn coupling(d: &[Residual], c_p: f64, sfp: f64, per_force: bool, key: &str) -> Fit {
    let g = |x: f64| if per_force { x } else { 1.0 };
    let a = signed_level(d, per_force).min(0.0);
    let left = c_p + a;
    let sfp_new = if a == 0.0 || c_p <= 0.0 {
        sfp
    } else if left > 0.1 * c_p {
        sfp * c_p / left
    } else {
        10.0 * sfp
    };
    Fit {
        params: vec![(key.into(), sfp_new)],
        delta_aic: chi2(d, |x| a * g(x)) - chi2(d, |_| 0.0) + 2.0,
        rms_before: rms(d.iter().map(|p| p.r)),
        rms_after: rms(d.iter().map(|p| p.r - a * g(p.x))),
    }
}

/// Displacement residual that closes with force: r = u_c (1 − e^(−F/F_c)), u_c ≥ 0 (seating;
/// 2 params, named `keys`). F_c is searched on a log grid from 1 % to 100 % of the largest
/// force.
pub fn seating(d: &[Residual], keys: [&str; 2]) -> Fit {
    let f_max = d.iter().map(|p| p.x).fold(0.0, f64::max).max(1e-12);
    let mut best = (f64::INFINITY, 0.0, f_max);
    for k in 0..=40 {
        let fc = f_max * 10f64.powf(-2.0 + 2.0 * k as f64 / 40.0);
        let g = |x: f64| 1.0 - (-x / fc).exp();
        let num: f64 = d.iter().map(|p| p.r * g(p.x) / p.var).sum();
        let den: f64 = d.iter().map(|p| g(p.x).powi(2) / p.var).sum();
        let uc = if den > 0.0 { (num / den).max(0.0) } else { 0.0 };
        let c = chi2(d, |x| uc * g(x));
        if c < best.0 {
            best = (c, uc, fc);
        }
    }
    let (c, uc, fc) = best;
    let model = |x: f64| uc * (1.0 - (-x / fc).exp());
    Fit {
        params: vec![(keys[0].into(), uc), (keys[1].into(), fc)],
        delta_aic: c - chi2(d, |_| 0.0) + 2.0 * 2.0,
        rms_before: rms(d.iter().map(|p| p.r)),
        rms_after: rms(d.iter().map(|p| p.r - model(p.x))),
    }
}

/// Strength log-residuals with a trend in the covariate: r = a + b x against r = a (1 param).
/// `key` names the parameter b lands in (negated for a size exponent by the caller).
pub fn trend(d: &[Residual], key: &str) -> Fit {
    let a0 = offset(d);
    let w: f64 = d.iter().map(|p| 1.0 / p.var).sum();
    let xm = d.iter().map(|p| p.x / p.var).sum::<f64>() / w;
    let sxx: f64 = d.iter().map(|p| (p.x - xm).powi(2) / p.var).sum();
    let sxy: f64 = d.iter().map(|p| (p.x - xm) * (p.r - a0) / p.var).sum();
    let b = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    let a = a0 - b * xm;
    Fit {
        params: vec![(key.into(), b)],
        delta_aic: chi2(d, |x| a + b * x) - chi2(d, |_| a0) + 2.0,
        rms_before: rms(d.iter().map(|p| p.r - a0)),
        rms_after: rms(d.iter().map(|p| p.r - a - b * p.x)),
    }
}

/// Strength log-residuals scattered beyond their noise: r ~ N(a, var + τ²) against
/// N(a, var) (1 param, τ, named `key`). τ is searched on a grid up to 5 times the largest
/// noise sd.
pub fn scatter(d: &[Residual], key: &str) -> Fit {
    let m2l = |tau2: f64| -> f64 {
        let w: f64 = d.iter().map(|p| 1.0 / (p.var + tau2)).sum();
        let a = d.iter().map(|p| p.r / (p.var + tau2)).sum::<f64>() / w;
        d.iter()
            .map(|p| (p.r - a).powi(2) / (p.var + tau2) + (p.var + tau2).ln())
            .sum()
    };
    let sd_max = d.iter().map(|p| p.var.sqrt()).fold(0.0, f64::max);
    let spread = {
        let a = offset(d);
        rms(d.iter().map(|p| p.r - a))
    };
    let top = (5.0 * sd_max).max(2.0 * spread);
    let mut best = (m2l(0.0), 0.0);
    for k in 1..=200 {
        let tau = top * k as f64 / 200.0;
        let v = m2l(tau * tau);
        if v < best.0 {
            best = (v, tau);
        }
    }
    let noise = rms(d.iter().map(|p| p.var.sqrt()));
    Fit {
        params: vec![(key.into(), best.1)],
        delta_aic: best.0 - m2l(0.0) + 2.0,
        // Spread in units of the model's own noise, before and after adding τ.
        rms_before: spread / noise.max(1e-12),
        rms_after: spread / (noise * noise + best.1 * best.1).sqrt().max(1e-12),
    }
}

/// [`scatter`] from a summary: n lab values of sample variance `s2` against noise `var`.
pub fn scatter_summary(n: usize, s2: f64, var: f64, key: &str) -> Fit {
    let nf = n as f64;
    let m2l = |v: f64| nf * v.ln() + (nf - 1.0) * s2 / v;
    let fitted = ((nf - 1.0) * s2 / nf).max(var);
    Fit {
        params: vec![(key.into(), (fitted - var).sqrt())],
        delta_aic: m2l(fitted) - m2l(var) + 2.0,
        rms_before: (s2 / var).sqrt(),
        rms_after: (s2 / fitted).sqrt(),
    }
}

/// One residual, r = ln(lab / model), explained by a free factor (1 param): the UCS/BTS
/// ratio the model misses (named `key`).
pub fn ratio(d: Residual, key: &str) -> Fit {
    Fit {
        params: vec![(key.into(), d.r.exp())],
        delta_aic: -d.r * d.r / d.var + 2.0,
        rms_before: d.r.abs(),
        rms_after: 0.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn data(f: impl Fn(f64) -> f64, var: f64) -> Vec<Residual> {
        (1..=10)
            .map(|k| {
                let x = k as f64;
                Residual { x, r: f(x), var }
            })
            .collect()
    }

    #[test]
    fn a_stiffer_lab_names_the_coupling_and_a_softer_one_does_not() {
        let at = |r: f64| Residual {
            x: 5.0,
            r,
            var: 1e-4,
        };
        // The lab's slope is 0.05 mm/kN below the model's, whose coupling gives 0.1 of it.
        let f = coupling(&[at(-0.05), at(-0.048), at(-0.052)], 0.1, 1.0, false, "sfp");
        assert!(f.delta_aic < SUPPORT, "{f:?}");
        assert!((f.params[0].1 - 2.0).abs() < 1e-9, "{f:?}");
        // A lab softer than the model is a compliance, not the coupling: no change, no support.
        let g = coupling(&[at(0.05), at(0.048), at(0.052)], 0.1, 1.0, false, "sfp");
        assert_eq!(g.params[0].1, 1.0);
        assert!((g.delta_aic - 2.0).abs() < 1e-9, "{g:?}");
        // More than the coupling holds: SFP stops at ten times.
        let h = coupling(&[at(-0.2)], 0.1, 1.5, false, "sfp");
        assert_eq!(h.params[0].1, 15.0);
    }

    #[test]
    fn a_series_spring_is_found_and_charged_one_parameter() {
        let d = data(|x| 0.02 * x, 1e-4);
        let fit = compliance(&d, "c");
        assert!((fit.params[0].1 - 0.02).abs() < 1e-12);
        // χ² falls from Σ (0.02 k)² / 1e-4 = 4 Σ k² = 1540 to 0.
        assert!((fit.delta_aic - (-1540.0 + 2.0)).abs() < 1e-6, "{fit:?}");
        let none = compliance(&data(|_| 0.0, 1e-4), "c");
        assert_eq!(
            none.delta_aic, 2.0,
            "nothing to explain costs its parameter"
        );
    }

    #[test]
    fn seating_closes_at_its_force() {
        let d = data(|x| 0.1 * (1.0 - (-x / 2.0).exp()), 1e-6);
        let fit = seating(&d, ["u", "f"]);
        assert!((fit.params[0].1 - 0.1).abs() < 0.01, "{fit:?}");
        assert!((fit.params[1].1 / 2.0 - 1.0).abs() < 0.15, "{fit:?}");
        assert!(fit.delta_aic < -100.0 && fit.rms_after < 0.1 * fit.rms_before);
        // A pure spring is better told by compliance than by a closure.
        let spring = data(|x| 0.01 * x, 1e-6);
        assert!(compliance(&spring, "c").delta_aic < seating(&spring, ["u", "f"]).delta_aic);
    }

    #[test]
    fn a_trend_is_told_from_scatter() {
        let trendy = data(|x| 0.05 * x, 1e-4);
        assert!(trend(&trendy, "b").delta_aic < scatter(&trendy, "tau").delta_aic);
        // Scatter without trend: alternating ±0.1, noise sd 0.01.
        let noisy: Vec<Residual> = (1..=10)
            .map(|k| Residual {
                x: k as f64,
                r: if k % 2 == 0 { 0.1 } else { -0.1 },
                var: 1e-4,
            })
            .collect();
        let s = scatter(&noisy, "tau");
        assert!(s.delta_aic < SUPPORT, "{s:?}");
        assert!((s.params[0].1 - 0.1).abs() < 0.01, "τ {:?}", s.params);
        // The alternation leans a little with x (it starts low and ends high), so a trend
        // explains part of it too (Δχ² = 0.5² / 82.5 / 1e-4 = 30); the scatter explains more.
        let t = trend(&noisy, "b");
        assert!(
            (t.delta_aic - (2.0 - 0.25 / 82.5 / 1e-4)).abs() < 1e-6,
            "{t:?}"
        );
        assert!(s.delta_aic < t.delta_aic, "scatter {s:?}, trend {t:?}");
        // Within the noise: nothing supported.
        let clean: Vec<Residual> = (1..=10)
            .map(|k| Residual {
                x: k as f64,
                r: if k % 2 == 0 { 0.01 } else { -0.01 },
                var: 1e-4,
            })
            .collect();
        assert!(
            scatter(&clean, "tau").delta_aic > SUPPORT && trend(&clean, "b").delta_aic > SUPPORT
        );
    }

    #[test]
    fn a_ratio_beyond_its_noise_is_supported() {
        assert!(
            ratio(
                Residual {
                    x: 0.0,
                    r: 0.5,
                    var: 0.01
                },
                "k"
            )
            .delta_aic
                < SUPPORT
        );
        assert!(
            ratio(
                Residual {
                    x: 0.0,
                    r: 0.05,
                    var: 0.01
                },
                "k"
            )
            .delta_aic
                > SUPPORT
        );
    }
}
