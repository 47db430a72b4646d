//! The fits of the causes' compact extensions to the residuals, each scored by Akaike's
//! criterion against the model alone and by its gain on specimens held out from the fit
//! (reference notes ../shared/reference/calibration.md §3.3).
//!
//! Every residual carries its noise: the model's own seed variance (of one specimen around
//! the seed mean, plus the mean's own variance), the lab reading's, and a measurement floor.
//! Real specimens scatter beyond that, one from the next: the likelihood carries that lab
//! scatter τ², fitted, beside each residual's noise, in the model alone and in its extension
//! alike, so that an extension is charged for what the specimens' own scatter explains. With
//! −2 ln L = Σ (r − μ)² / (σ² + τ²) + ln(σ² + τ²), an extension of k parameters scores
//! ΔAIC = Δ(−2 ln L) + 2k, supported below −5: for one parameter a chance of 0.8 % on clean
//! data, about 6 % over the seven causes (Bonferroni).
//!
//! A supported extension is named only if it predicts specimens held out from its fit better
//! than the model alone does: leave-one-out over the specimens, the gain in held-out deviance
//! −2 ln p (the density that accounts for a mixture or a scatter, not only a mean), with its
//! standard error. One that fits in-sample only is never named.

use serde::Serialize;

mod held_out;
use held_out::held_out;
pub use held_out::HeldOut;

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
    /// Degrees of freedom of that variance, where it is estimated from the model's seeds
    /// (the residual then follows Student's t); infinite where it is known.
    pub df: f64,
}

impl Residual {
    /// A residual whose noise variance is known.
    pub fn known(x: f64, r: f64, var: f64) -> Residual {
        Residual {
            x,
            r,
            var,
            df: f64::INFINITY,
        }
    }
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
    /// The lab's specimen scatter τ fitted beside the noise, in the model alone and with the
    /// extension, in the residuals' units.
    pub scatter: (f64, f64),
    /// The gain on held-out specimens; `None` where fewer than 3 residuals allow none.
    pub held_out: Option<HeldOut>,
    /// The residuals that carry the extension, when only some do (a mixture); `None`: all.
    /// A cause maps them to its discs.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub carriers: Option<Vec<usize>>,
    /// Each residual's own fitted effect, where the extension gives one per residual (a
    /// mixture's carriers); empty otherwise.
    #[serde(skip)]
    pub effects: Vec<f64>,
}

impl Fit {
    /// Whether the held-out specimens allow the extension: a gain > 0, or no held-out test.
    pub fn holds_out(&self) -> bool {
        self.held_out.is_none_or(|h| h.gain > 0.0)
    }
}

fn rms(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x * x, n + 1));
    if n == 0 {
        0.0
    } else {
        (s / n as f64).sqrt()
    }
}

/// The mean a shape gives a residual at covariate x.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    /// r = 0: the model alone.
    Zero,
    /// r = a, a ≥ 0 unless `signed`.
    Level {
        /// a may take either sign.
        signed: bool,
    },
    /// r = c x, c ≥ 0 unless `signed`.
    Proportional {
        /// c may take either sign.
        signed: bool,
    },
    /// r = a + b x.
    Trend,
    /// Some residuals carry an effect and the rest none: with probability π, r = δ with
    /// δ ~ N(μ, ω²), μ ≥ 0; else r = 0 (3 parameters: π, μ, ω).
    Mixture,
}

/// A shape, with the lab's specimen scatter τ² fitted (`scatter`) or held at 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Model {
    /// The mean.
    pub shape: Shape,
    /// τ² fitted beside the noise.
    pub scatter: bool,
}

impl Model {
    /// `shape` with the lab's specimen scatter fitted.
    pub const fn scattered(shape: Shape) -> Model {
        Model {
            shape,
            scatter: true,
        }
    }
}

/// A shape fitted at its best τ²: its parameters (Level [a], Proportional [c], Trend [a, b],
/// Mixture [π, μ, ω²]), τ², −2 ln L, and each residual's share in the mixture's effect.
#[derive(Clone, Debug)]
struct Fitted {
    theta: Vec<f64>,
    tau2: f64,
    m2l: f64,
    resp: Vec<f64>,
    /// Caps on the degrees of freedom of a prediction for a residual it has not seen: the
    /// values that informed its main part and its carriers' (∞ in-sample).
    df_cap: (f64, f64),
}

/// The log density of Student's t with `df` degrees of freedom and scale² `var` at `r`
/// (Gaussian for infinite `df`).
fn t_ln(r: f64, var: f64, df: f64) -> f64 {
    if !df.is_finite() {
        return -0.5 * (r * r / var + var.ln() + (2.0 * std::f64::consts::PI).ln());
    }
    let df = df.max(1.0);
    ln_gamma(0.5 * (df + 1.0))
        - ln_gamma(0.5 * df)
        - 0.5 * (df * std::f64::consts::PI * var).ln()
        - 0.5 * (df + 1.0) * (r * r / (df * var)).ln_1p()
}

/// ln Γ(x) for x > 0 (Lanczos, g = 7, 9 terms: about 15 digits).
fn ln_gamma(x: f64) -> f64 {
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let t = x + 7.5;
    let a = C[1..]
        .iter()
        .enumerate()
        .fold(C[0], |a, (k, c)| a + c / (x + 1.0 + k as f64));
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// ln(e^x + e^y), without overflow.
fn ln_add(x: f64, y: f64) -> f64 {
    let m = x.max(y);
    m + ((x - m).exp() + (y - m).exp()).ln()
}

/// The variance grid of τ² or ω²: 0 and 24 steps from 1 % to 3 times the data's scale.
fn grid(d: &[Residual]) -> Vec<f64> {
    let scale = rms(d.iter().map(|p| p.r))
        .max(d.iter().map(|p| p.var.sqrt()).fold(0.0, f64::max))
        .max(1e-12);
    std::iter::once(0.0)
        .chain((0..24).map(|k| (scale * 10f64.powf(-2.0 + 2.5 * k as f64 / 23.0)).powi(2)))
        .collect()
}

impl Fitted {
    /// The mean it predicts at covariate x.
    fn mean(&self, shape: Shape, x: f64) -> f64 {
        match shape {
            Shape::Zero => 0.0,
            Shape::Level { .. } => self.theta[0],
            Shape::Proportional { .. } => self.theta[0] * x,
            Shape::Trend => self.theta[0] + self.theta[1] * x,
            Shape::Mixture => self.theta[0] * self.theta[1],
        }
    }

    /// The log density it gives residual `p`.
    fn ln_p(&self, shape: Shape, p: &Residual) -> f64 {
        let v = p.var + self.tau2;
        let df = p.df.min(self.df_cap.0);
        match shape {
            Shape::Mixture => {
                let (pi, mu, w2) = (self.theta[0], self.theta[1], self.theta[2]);
                ln_add(
                    pi.ln() + t_ln(p.r - mu, v + w2, p.df.min(self.df_cap.1)),
                    (1.0 - pi).ln() + t_ln(p.r, v, df),
                )
            }
            _ => t_ln(p.r - self.mean(shape, p.x), v, df),
        }
    }
}

/// Weighted least squares of `shape` on `d` at lab scatter `tau2`.
fn wls(d: &[Residual], shape: Shape, tau2: f64) -> Vec<f64> {
    let w = |p: &Residual| 1.0 / (p.var + tau2);
    let sum = |f: &dyn Fn(&Residual) -> f64| d.iter().map(|p| w(p) * f(p)).sum::<f64>();
    let clamp = |v: f64, signed: bool| if signed { v } else { v.max(0.0) };
    match shape {
        Shape::Zero | Shape::Mixture => vec![],
        Shape::Level { signed } => vec![clamp(sum(&|p| p.r) / sum(&|_| 1.0), signed)],
        Shape::Proportional { signed } => {
            let den = sum(&|p| p.x * p.x);
            vec![if den > 0.0 {
                clamp(sum(&|p| p.r * p.x) / den, signed)
            } else {
                0.0
            }]
        }
        Shape::Trend => {
            let sw = sum(&|_| 1.0);
            let (xm, rm) = (sum(&|p| p.x) / sw, sum(&|p| p.r) / sw);
            let sxx = sum(&|p| (p.x - xm).powi(2));
            let b = if sxx > 0.0 {
                sum(&|p| (p.x - xm) * (p.r - rm)) / sxx
            } else {
                0.0
            };
            vec![rm - b * xm, b]
        }
    }
}

/// The mixture at lab scatter `tau2` and carrier spread `w2`, by expectation-maximisation
/// from two starts (the largest residual alone carries it, or all do).
fn mixture(d: &[Residual], tau2: f64, w2: f64) -> Fitted {
    let n = d.len();
    let mu_of = |resp: &[f64]| {
        let (mut num, mut den) = (0.0, 0.0);
        for (p, q) in d.iter().zip(resp) {
            let v = p.var + tau2 + w2;
            num += q * p.r / v;
            den += q / v;
        }
        if den > 0.0 {
            (num / den).max(0.0)
        } else {
            0.0
        }
    };
    let lone = d.iter().map(|p| p.r).fold(0.0, f64::max);
    let mut best: Option<Fitted> = None;
    for mu0 in [lone, mu_of(&vec![1.0; n])] {
        let (mut pi, mut mu) = (0.5f64, mu0);
        let mut resp = vec![0.5; n];
        let mut value = f64::INFINITY;
        for _ in 0..200 {
            let mut total = 0.0;
            for (p, q) in d.iter().zip(resp.iter_mut()) {
                let v = p.var + tau2;
                let la = pi.ln() + t_ln(p.r - mu, v + w2, p.df);
                let l = ln_add(la, (1.0 - pi).ln() + t_ln(p.r, v, p.df));
                total -= 2.0 * l;
                *q = (la - l).exp();
            }
            let step = value - total;
            value = total;
            mu = mu_of(&resp);
            pi = (resp.iter().sum::<f64>() / n as f64).clamp(1e-6, 1.0 - 1e-6);
            if step.abs() < 1e-10 {
                break;
            }
        }
        if best.as_ref().is_none_or(|b| value < b.m2l) {
            best = Some(Fitted {
                theta: vec![pi, mu, w2],
                tau2,
                m2l: value,
                resp,
                df_cap: (f64::INFINITY, f64::INFINITY),
            });
        }
    }
    best.expect("two starts")
}

/// `model` fitted to `d`: its parameters at the τ² of largest likelihood.
fn fit(d: &[Residual], model: Model) -> Fitted {
    let taus = if model.scatter { grid(d) } else { vec![0.0] };
    let mut best: Option<Fitted> = None;
    for &tau2 in &taus {
        let candidates: Vec<Fitted> = match model.shape {
            Shape::Mixture => grid(d).into_iter().map(|w2| mixture(d, tau2, w2)).collect(),
            shape => {
                let theta = wls(d, shape, tau2);
                let mut f = Fitted {
                    theta,
                    tau2,
                    m2l: 0.0,
                    resp: vec![],
                    df_cap: (f64::INFINITY, f64::INFINITY),
                };
                f.m2l = -2.0 * d.iter().map(|p| f.ln_p(shape, p)).sum::<f64>();
                vec![f]
            }
        };
        for f in candidates {
            if best.as_ref().is_none_or(|b| f.m2l < b.m2l) {
                best = Some(f);
            }
        }
    }
    best.expect("a grid of at least one")
}

/// The parameters an extension is charged beyond the model alone.
fn charge(shape: Shape) -> f64 {
    match shape {
        Shape::Zero => 0.0,
        Shape::Level { .. } | Shape::Proportional { .. } => 1.0,
        Shape::Trend => 2.0,
        Shape::Mixture => 3.0,
    }
}

/// Extension `alt` against the model alone `null` on residuals `d`: ΔAIC, the in-sample and
/// held-out gains, and the fitted parameters as `Fit::params` in the shape's order (Level
/// [a], Proportional [c], Trend [b], Mixture [μ]), named by `keys`.
pub fn compare(d: &[Residual], null: Model, alt: Model, keys: &[&str]) -> Fit {
    let (f0, f1) = (fit(d, null), fit(d, alt));
    let theta: Vec<f64> = match alt.shape {
        Shape::Trend => vec![f1.theta[1]],
        Shape::Mixture => vec![f1.theta[1]],
        _ => f1.theta.clone(),
    };
    let carriers = (alt.shape == Shape::Mixture).then(|| {
        (0..d.len())
            .filter(|&i| f1.resp[i] > 0.5)
            .collect::<Vec<_>>()
    });
    let effects = match alt.shape {
        // A carrier's own effect: its posterior mean given its residual.
        Shape::Mixture => {
            let (mu, w2) = (f1.theta[1], f1.theta[2]);
            d.iter()
                .map(|p| mu + w2 / (p.var + f1.tau2 + w2) * (p.r - mu))
                .collect()
        }
        _ => vec![],
    };
    let after = d.iter().enumerate().map(|(i, p)| match &carriers {
        Some(k) if k.contains(&i) => p.r - effects[i],
        Some(_) => p.r,
        None => p.r - f1.mean(alt.shape, p.x),
    });
    let null_k = charge(null.shape) + if null.scatter { 1.0 } else { 0.0 };
    let alt_k = charge(alt.shape) + if alt.scatter { 1.0 } else { 0.0 };
    Fit {
        params: keys.iter().map(|k| k.to_string()).zip(theta).collect(),
        delta_aic: f1.m2l - f0.m2l + 2.0 * (alt_k - null_k),
        rms_before: rms(d.iter().map(|p| p.r - f0.mean(null.shape, p.x))),
        rms_after: rms(after),
        scatter: (f0.tau2.sqrt(), f1.tau2.sqrt()),
        held_out: held_out(d, null, alt),
        carriers,
        effects,
    }
}

/// The weighted level a of the residuals, of either sign, at the lab scatter the model alone
/// fits them with: r = a, or r = a x with `per_force`.
pub fn signed_level(d: &[Residual], per_force: bool) -> f64 {
    let shape = if per_force {
        Shape::Proportional { signed: true }
    } else {
        Shape::Level { signed: true }
    };
    let tau2 = fit(d, Model::scattered(Shape::Zero)).tau2;
    wls(d, shape, tau2).first().copied().unwrap_or(0.0)
}

/// The signed level of `d` (a common level, as [`signed_level`] takes it) and its standard
/// error, with the lab scatter fitted about that level.
pub fn signed_level_se(d: &[Residual]) -> (f64, f64) {
    let tau2 = fit(d, Model::scattered(Shape::Level { signed: true })).tau2;
    let info: f64 = d.iter().map(|p| 1.0 / (p.var + tau2)).sum();
    (signed_level(d, false), info.sqrt().recip())
}

/// The model's own platen coupling off the lab's: the residuals (lab − model ramp
/// compliances [mm/kN], or peak displacements over their force) share a level a of either
/// sign, which the coupling takes up. Its compliance `c_p` [mm/kN] scales as 1 / SFP, so
/// SFP' = SFP c_p / (c_p + a): stiffer for a lab stiffer than the model (a < 0), softer for
/// one softer (a > 0), within a tenth and ten times SFP (1 param). `per_force`: the residuals
/// are peak displacements, r = a F. The second value says whether SFP' stopped at a bound.
pub fn coupling(d: &[Residual], c_p: f64, sfp: f64, per_force: bool, key: &str) -> (Fit, bool) {
    let shape = if per_force {
        Shape::Proportional { signed: true }
    } else {
        Shape::Level { signed: true }
    };
    let mut f = compare(
        d,
        Model::scattered(Shape::Zero),
        Model::scattered(shape),
        &[key],
    );
    let a = f.params[0].1;
    let bound = refit_sfp(&mut f, c_p, a, sfp);
    (f, bound)
}

/// Sets `f`'s parameter to the SFP whose coupling, taking `share` of the model's compliance
/// (and scaling as 1 / SFP), takes up `excess` beside it: SFP' = SFP share / (share + excess),
/// within a tenth and ten times SFP. Whether SFP' stopped at a bound.
fn refit_sfp(f: &mut Fit, share: f64, excess: f64, sfp: f64) -> bool {
    let left = share + excess;
    let (sfp_new, bound) = if excess == 0.0 || share <= 0.0 {
        (sfp, false)
    } else if left > 0.1 * share {
        let s = sfp * share / left;
        (s.max(0.1 * sfp), s < 0.1 * sfp)
    } else {
        (10.0 * sfp, true)
    };
    f.params[0].1 = sfp_new;
    bound
}

/// The model's own platen coupling off the lab's, read in the ramps: the residuals
/// r = ln(C_lab / C_model) of the ramp compliances share a level a of either sign, which the
/// coupling takes up. Where the coupling carries a share φ of the model's compliance and its
/// compliance scales as 1 / SFP, SFP' = SFP φ / (φ + e^a − 1): stiffer for a lab stiffer than
/// the model (a < 0), softer for one softer, within a tenth and ten times SFP (1 param). The
/// second value says whether SFP' stopped at a bound.
pub fn coupling_ratio(d: &[Residual], phi: f64, sfp: f64, key: &str) -> (Fit, bool) {
    let level = Shape::Level { signed: true };
    let mut f = compare(
        d,
        Model::scattered(Shape::Zero),
        Model::scattered(level),
        &[key],
    );
    let a = f.params[0].1;
    let bound = refit_sfp(&mut f, phi, a.exp() - 1.0, sfp);
    (f, bound)
}

/// The heterogeneity fit from a summary: n lab values of sample variance `s2` against noise `var`.
pub fn scatter_summary(n: usize, s2: f64, var: f64, key: &str) -> Fit {
    let nf = n as f64;
    let m2l = |v: f64| nf * v.ln() + (nf - 1.0) * s2 / v;
    let fitted = ((nf - 1.0) * s2 / nf).max(var);
    Fit {
        params: vec![(key.into(), (fitted - var).sqrt())],
        delta_aic: m2l(fitted) - m2l(var) + 2.0,
        rms_before: (s2 / var).sqrt(),
        rms_after: (s2 / fitted).sqrt(),
        scatter: (0.0, (fitted - var).sqrt()),
        held_out: None,
        carriers: None,
        effects: vec![],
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
        scatter: (0.0, 0.0),
        held_out: None,
        carriers: None,
        effects: vec![],
    }
}

/// The strength causes' common null: the model's strengths off the lab's by one factor, the
/// specimens scattering by the model's seed noise alone. Heterogeneity adds a lab scatter to
/// it, a trend adds its slope and that scatter, so the three are ranked on one footing: a
/// trend is named over heterogeneity only if it explains more than a scatter would.
const STRENGTH_NULL: Model = Model {
    shape: Shape::Level { signed: true },
    scatter: false,
};

/// Strength log-residuals with a trend in the covariate and a lab scatter, r = a + b x with
/// τ², against `STRENGTH_NULL` (2 params; `key` names b, negated for a size exponent by the
/// caller), so that it compares with heterogeneity's scatter. A trend must also explain more
/// than that scatter: where it does not beat it by `SUPPORT`, its ΔAIC is the one beside the
/// scatter; and it is held out against the scatter.
pub fn trend(d: &[Residual], key: &str) -> Fit {
    let alt = Model::scattered(Shape::Trend);
    let mut f = compare(d, STRENGTH_NULL, alt, &[key]);
    let beside = compare(d, Model::scattered(STRENGTH_NULL.shape), alt, &[key]);
    if beside.delta_aic >= SUPPORT {
        f.delta_aic = beside.delta_aic;
    }
    f.held_out = beside.held_out;
    f
}

/// Strength log-residuals scattered beyond their noise: r ~ N(a, σ² + τ²) against
/// `STRENGTH_NULL`, N(a, σ²) (1 param, τ, named `key`). The RMS figures are the spread in units of the noise.
pub fn scatter(d: &[Residual], key: &str) -> Fit {
    let mut f = compare(d, STRENGTH_NULL, Model::scattered(STRENGTH_NULL.shape), &[]);
    let noise = rms(d.iter().map(|p| p.var.sqrt())).max(1e-12);
    let spread = f.rms_before;
    f.params = vec![(key.into(), f.scatter.1)];
    f.rms_before = spread / noise;
    f.rms_after = spread / (noise * noise + f.scatter.1.powi(2)).sqrt();
    f
}

#[cfg(test)]
mod tests;
