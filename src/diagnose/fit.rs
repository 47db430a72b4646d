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
    /// The residuals that carry the extension, when only some do (a mixture); `None`: all.
    /// A cause maps them to its discs.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub carriers: Option<Vec<usize>>,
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
        carriers: None,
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
        carriers: None,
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

/// The model's own platen coupling off the lab's: the residuals (lab − model slopes [mm/kN],
/// or peak displacements over their force) share a level a of either sign, which the
/// coupling takes up. Its compliance `c_p` [mm/kN] scales as 1 / SFP, so
/// SFP' = SFP c_p / (c_p + a): stiffer for a lab stiffer than the model (a < 0), softer for
/// one softer (a > 0), within a tenth and ten times SFP (1 param). `per_force`: the residuals
/// are peak displacements, r = a F.
pub fn coupling(d: &[Residual], c_p: f64, sfp: f64, per_force: bool, key: &str) -> Fit {
    let g = |x: f64| if per_force { x } else { 1.0 };
    let a = signed_level(d, per_force);
    let left = c_p + a;
    let sfp_new = if a == 0.0 || c_p <= 0.0 {
        sfp
    } else if left > 0.1 * c_p {
        (sfp * c_p / left).max(0.1 * sfp)
    } else {
        10.0 * sfp
    };
    Fit {
        params: vec![(key.into(), sfp_new)],
        delta_aic: chi2(d, |x| a * g(x)) - chi2(d, |_| 0.0) + 2.0,
        rms_before: rms(d.iter().map(|p| p.r)),
        rms_after: rms(d.iter().map(|p| p.r - a * g(p.x))),
        carriers: None,
    }
}

/// ln(e^x + e^y), without overflow.
fn ln_add(x: f64, y: f64) -> f64 {
    let m = x.max(y);
    m + ((x - m).exp() + (y - m).exp()).ln()
}

/// Seating seen through the curves' lines: a closure u_c (1 − e^(−F/F_c)) adds u_c h_i to
/// curve i's intercept residual and u_c s_i to its slope residual, where (h_i, s_i) =
/// `shape(F_c, x_i)` is the line read off 1 − e^(−F/F_c) at that curve's levels (x_i its
/// reference force). u_c ≥ 0 is fitted on both residuals, F_c on a log grid from 1 % to 100 %
/// of the largest reference force (2 params, named `keys`).
///
/// `mixed`: only some curves carry it. The two-part mixture, each curve carrying the closure
/// with probability π or nothing, is fitted by expectation-maximisation and charged π besides
/// (3 params); the carriers are the curves more likely in the closure's part.
pub fn seating(
    intercepts: &[Residual],
    slopes: &[Residual],
    shape: &dyn Fn(f64, f64) -> (f64, f64),
    keys: [&str; 2],
    mixed: bool,
) -> Fit {
    let d: Vec<(&Residual, &Residual)> = intercepts.iter().zip(slopes).collect();
    let null: f64 = d
        .iter()
        .map(|(a, b)| a.r * a.r / a.var + b.r * b.r / b.var)
        .sum();
    let f_max = d.iter().map(|p| p.0.x).fold(0.0, f64::max).max(1e-12);
    // The best (−2 ln L less what the parts share, u_c, F_c, posteriors) over the grid.
    let mut best = (null, 0.0, f_max, vec![1.0; d.len()]);
    for k in 0..=40 {
        let fc = f_max * 10f64.powf(-2.0 + 2.0 * k as f64 / 40.0);
        let hs: Vec<(f64, f64)> = d.iter().map(|p| shape(fc, p.0.x)).collect();
        // Each curve's −χ²/2 with the closure u and without, and u's weighted estimate.
        let with = |u: f64, i: usize| {
            let ((a, b), (h, s)) = (d[i], hs[i]);
            -0.5 * ((a.r - u * h).powi(2) / a.var + (b.r - u * s).powi(2) / b.var)
        };
        let without =
            |i: usize| -0.5 * (d[i].0.r.powi(2) / d[i].0.var + d[i].1.r.powi(2) / d[i].1.var);
        let estimate = |w: &[f64]| {
            let (mut num, mut den) = (0.0, 0.0);
            for (i, ((a, b), (h, s))) in d.iter().zip(&hs).enumerate() {
                num += w[i] * (a.r * h / a.var + b.r * s / b.var);
                den += w[i] * (h * h / a.var + s * s / b.var);
            }
            if den > 0.0 {
                (num / den).max(0.0)
            } else {
                0.0
            }
        };
        let (value, u, post) = if !mixed {
            let u = estimate(&vec![1.0; d.len()]);
            let v = -2.0 * (0..d.len()).map(|i| with(u, i)).sum::<f64>();
            (v, u, vec![1.0; d.len()])
        } else {
            // Two starts: one curve carries it (the largest closure alone), or all do.
            let lone = (0..d.len())
                .map(|i| {
                    let mut w = vec![0.0; d.len()];
                    w[i] = 1.0;
                    estimate(&w)
                })
                .fold(0.0, f64::max);
            let mut found = (f64::INFINITY, 0.0, vec![]);
            for u0 in [lone, estimate(&vec![1.0; d.len()])] {
                let (mut u, mut pi) = (u0, 0.5f64);
                let mut post = vec![0.5; d.len()];
                let mut value = f64::INFINITY;
                for _ in 0..300 {
                    let mut total = 0.0;
                    for (i, w) in post.iter_mut().enumerate() {
                        let (la, l0) = (pi.ln() + with(u, i), (1.0 - pi).ln() + without(i));
                        let l = ln_add(la, l0);
                        total -= 2.0 * l;
                        *w = (la - l).exp();
                    }
                    let step = value - total;
                    value = total;
                    u = estimate(&post);
                    pi = (post.iter().sum::<f64>() / d.len() as f64).clamp(1e-6, 1.0 - 1e-6);
                    if step.abs() < 1e-10 {
                        break;
                    }
                }
                if value < found.0 {
                    found = (value, u, post);
                }
            }
            found
        };
        if value < best.0 {
            best = (value, u, fc, post);
        }
    }
    let (value, u, fc, post) = best;
    let carries: Vec<bool> = post.iter().map(|&w| w > 0.5).collect();
    let after = d.iter().zip(&carries).map(|(p, &c)| {
        let h = shape(fc, p.0.x).0;
        p.0.r - if c { u * h } else { 0.0 }
    });
    Fit {
        params: vec![(keys[0].into(), u), (keys[1].into(), fc)],
        delta_aic: value - null + 2.0 * if mixed { 3.0 } else { 2.0 },
        rms_before: rms(d.iter().map(|p| p.0.r)),
        rms_after: rms(after),
        carriers: mixed.then(|| (0..d.len()).filter(|&i| carries[i]).collect()),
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
        carriers: None,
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
        carriers: None,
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
        carriers: None,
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
        carriers: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnose::evidence::line_of;

    fn data(f: impl Fn(f64) -> f64, var: f64) -> Vec<Residual> {
        (1..=10)
            .map(|k| {
                let x = k as f64;
                Residual { x, r: f(x), var }
            })
            .collect()
    }

    #[test]
    fn the_coupling_takes_a_level_of_either_sign_into_its_sfp() {
        let at = |r: f64| Residual {
            x: 5.0,
            r,
            var: 1e-4,
        };
        // The lab's slope is 0.05 mm/kN below the model's, whose coupling gives 0.1 of it.
        let f = coupling(&[at(-0.05), at(-0.048), at(-0.052)], 0.1, 1.0, false, "sfp");
        assert!(f.delta_aic < SUPPORT, "{f:?}");
        assert!((f.params[0].1 - 2.0).abs() < 1e-9, "{f:?}");
        // A lab 0.05 mm/kN softer: a coupling of 0.15 mm/kN, SFP 0.1 / 0.15 of the model's.
        let g = coupling(&[at(0.05), at(0.048), at(0.052)], 0.1, 1.0, false, "sfp");
        assert!(g.delta_aic < SUPPORT, "{g:?}");
        assert!((g.params[0].1 - 2.0 / 3.0).abs() < 1e-9, "{g:?}");
        // More than the coupling holds: SFP stops at ten times, or at a tenth.
        let h = coupling(&[at(-0.2)], 0.1, 1.5, false, "sfp");
        assert_eq!(h.params[0].1, 15.0);
        let i = coupling(&[at(5.0)], 0.1, 1.5, false, "sfp");
        assert!((i.params[0].1 - 0.15).abs() < 1e-12, "{i:?}");
        // Nothing to take up: SFP kept, the parameter charged.
        let j = coupling(&[at(0.0), at(0.0)], 0.1, 1.5, false, "sfp");
        assert_eq!(j.params[0].1, 1.5);
        assert!((j.delta_aic - 2.0).abs() < 1e-12, "{j:?}");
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

    /// Curves of reference forces 1-8 kN, with (intercept, slope) residuals `f(i, f_ref)`.
    fn lines(f: impl Fn(usize, f64) -> (f64, f64)) -> (Vec<Residual>, Vec<Residual>) {
        (1..=8)
            .map(|i| {
                let x = i as f64;
                let (r, q) = f(i, x);
                (
                    Residual { x, r, var: 1e-6 },
                    Residual { x, r: q, var: 1e-6 },
                )
            })
            .unzip()
    }

    fn closure(fc: f64, f_ref: f64) -> (f64, f64) {
        line_of(|f| 1.0 - (-f / fc).exp(), f_ref)
    }

    #[test]
    fn seating_closes_at_its_force_through_the_lines_it_bends() {
        // 0.1 mm closing over 0.5 kN: on the 1 kN curve the line's intercept takes only part of
        // it, the slope the rest.
        let (a, b) = lines(|_, x| {
            let (h, s) = closure(0.5, x);
            (0.1 * h, 0.1 * s)
        });
        assert!(a[0].r < 0.08 && b[0].r > 0.0, "{a:?} {b:?}");
        let fit = seating(&a, &b, &closure, ["u", "f"], false);
        assert!((fit.params[0].1 - 0.1).abs() < 0.002, "{fit:?}");
        assert!((fit.params[1].1 / 0.5 - 1.0).abs() < 0.15, "{fit:?}");
        assert!(fit.delta_aic < -100.0 && fit.rms_after < 0.1 * fit.rms_before);
        assert_eq!(fit.carriers, None);
        // A pure spring (slopes 0.01 mm/kN softer, intercepts alike) is told by a level in the
        // slopes, as the compliance cause fits it: a closure that never closes mimics it at
        // one parameter more.
        let (a, b) = lines(|_, _| (0.0, 0.01));
        assert!(
            level(&b, "c", 1).delta_aic < seating(&a, &b, &closure, ["u", "f"], false).delta_aic
        );
    }

    #[test]
    fn a_closure_on_some_curves_is_a_mixture_that_names_them() {
        // Curves 2, 5 and 6 close 0.2 mm over 1 kN; their intercepts differ with their size.
        let carried = [1, 4, 5];
        let (a, b) = lines(|i, x| {
            let (h, s) = closure(1.0, x);
            let noise = 0.0005 * (i as f64 - 4.5) / 3.5;
            if carried.contains(&(i - 1)) {
                (0.2 * h + noise, 0.2 * s)
            } else {
                (noise, 0.0)
            }
        });
        let m = seating(&a, &b, &closure, ["u", "f"], true);
        assert_eq!(m.carriers.as_deref(), Some(&carried[..]), "{m:?}");
        assert!((m.params[0].1 - 0.2).abs() < 0.005, "{m:?}");
        let c = seating(&a, &b, &closure, ["u", "f"], false);
        assert!(
            m.delta_aic < c.delta_aic - 100.0,
            "mixture {m:?}, common {c:?}"
        );
        // On every curve: the common closure, one parameter cheaper, is the better.
        let (a, b) = lines(|_, x| {
            let (h, s) = closure(1.0, x);
            (0.2 * h, 0.2 * s)
        });
        let (m, c) = (
            seating(&a, &b, &closure, ["u", "f"], true),
            seating(&a, &b, &closure, ["u", "f"], false),
        );
        assert!(c.delta_aic < m.delta_aic, "mixture {m:?}, common {c:?}");
        // Nothing: no support.
        let (a, b) = lines(|_, _| (0.0, 0.0));
        assert!(seating(&a, &b, &closure, ["u", "f"], true).delta_aic > SUPPORT);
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
