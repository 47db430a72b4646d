//! The search's surrogate: one Gaussian process per target over the normalised free
//! parameters, fitted on every run so far (each seed a sample less its packing's own effect,
//! the pooled seed scatter its noise), and from it the probability that the met rule holds at
//! a point.
//!
//! The processes are egobox-gp's kriging with a linear mean and a squared-exponential kernel.
//! The measures are taken in logarithms and the strengths and moduli lie on log axes, so the
//! scaling laws a bonded network follows (disc strength proportional to the bond strengths,
//! E to PBN) are the linear trend, and the kernel carries what they leave.
//!
//! A seed is a packing, and its effect carries over from one parameter set to the next
//! ([`SeedEffects`]): a band's runs are taken less their seeds' effects, so a point run on the
//! first seed only reads as if on all, and the held-out mean's spread adds the variance of the
//! search seeds' mean effect, which more candidates on those seeds do not remove.
//!
//! The seed scatter of a band's measure differs over the parameters (a disc that peaks at its
//! first crack on one seed and at a later one on the next scatters its displacement at peak
//! far more than one that always peaks at the first). So where enough points were run on
//! two or more seeds, a second process, with a constant mean, carries ln of the scatter's
//! variance, and the met rule is judged with the scatter it predicts at each point.

use super::campaign::SeedScatter;
use super::free::{coords, FreeParam};
use super::met::t95;
use super::objective::Evaluation;
use super::seed_effects::SeedEffects;
use super::simulator::RunSummary;
use crate::error::{Error, Result};
use crate::io::lab::Targets;
use crate::measure::Measure;
use crate::protocols::failure::FailureMode;
use egobox_gp::correlation_models::SquaredExponentialCorr;
use egobox_gp::mean_models::{ConstantMean, LinearMean, RegressionModel};
use egobox_gp::GaussianProcess;
use linfa::prelude::{Dataset, Fit};
use ndarray::{Array1, Array2};

type Gp<M = LinearMean> = GaussianProcess<f64, M, SquaredExponentialCorr>;

/// What one feature must do for the met rule to hold.
#[derive(Clone, Copy, Debug)]
enum Goal {
    /// ln of a measure: the 90 % interval of its mean inside [ln lo, ln hi].
    Band(Measure, f64, f64),
    /// The share of runs that fail in the mode: above one half.
    Mode(FailureMode),
}

impl Goal {
    /// This feature of one run, where it measured one.
    fn of(&self, r: &RunSummary) -> Option<f64> {
        if r.error.is_some() {
            return None;
        }
        match *self {
            Goal::Band(m, ..) => r.get(m).filter(|v| *v > 0.0 && v.is_finite()).map(f64::ln),
            Goal::Mode(m) => Some(if r.failure_mode == m { 1.0 } else { 0.0 }),
        }
    }
}

/// One feature's process and its seed scatter.
struct Feature {
    goal: Goal,
    gp: Gp,
    /// The seed scatter's variance, pooled over the points run on more than one seed.
    noise: f64,
    /// ln of the seed scatter's variance over the parameters, where enough points were run
    /// on more than one seed (bands only).
    scatter: Option<Gp<ConstantMean>>,
    /// The variance of the search seeds' mean effect ([`SeedEffects::anchor`]).
    anchor: f64,
}

/// The processes of every target, fitted on the runs of the candidates so far.
pub struct Surrogate {
    features: Vec<Feature>,
    /// Held-out seeds the met rule is judged on.
    held: usize,
}

/// A point's prediction: per feature the latent mean and its standard deviation.
pub type Prediction = Vec<(f64, f64)>;

impl Surrogate {
    /// Fits one process per target on the runs of `evaluated` (points of `free`), the seed
    /// scatter read as `scatter`, the met rule to be judged on `held` seeds. An error where
    /// the runs are too few to fit.
    pub fn fit(
        free: &[FreeParam],
        targets: &Targets,
        evaluated: &[Evaluation],
        scatter: SeedScatter,
        held: usize,
    ) -> Result<Surrogate> {
        let mut goals: Vec<Goal> = (targets.ranges.iter())
            .map(|t| Goal::Band(t.measure, t.range[0].ln(), t.range[1].ln()))
            .collect();
        goals.extend(targets.failure_mode.map(Goal::Mode));
        let features = goals
            .into_iter()
            .map(|g| fit_one(g, free, evaluated, scatter))
            .collect::<Result<_>>()?;
        Ok(Surrogate {
            features,
            held: held.max(2),
        })
    }

    /// The latent means and standard deviations at `points`.
    pub fn predict(&self, points: &[Vec<f64>]) -> Result<Vec<Prediction>> {
        let x = matrix(points);
        let mut out = vec![Vec::with_capacity(self.features.len()); points.len()];
        for f in &self.features {
            let (m, v) = f.gp.predict_valvar(&x).map_err(gp_err)?;
            for (i, o) in out.iter_mut().enumerate() {
                o.push((m[i], v[i].max(0.0).sqrt()));
            }
        }
        Ok(out)
    }

    /// ln of the probability that the met rule holds at each of `points`: per band, that the
    /// mean of the held-out seeds lies inside the band less its own 90 % interval; for the
    /// mode, that its share on them is above one half; the features taken as independent.
    pub fn log_p(&self, points: &[Vec<f64>]) -> Result<Vec<f64>> {
        self.log_p_lifted(points, 0.0)
    }

    /// [`Surrogate::log_p`] with each latent mean first moved toward its target by `lift` of
    /// its own standard deviation (no further than the band's centre): the optimistic
    /// ranking of [`Acquisition::Optimistic`](super::campaign::Acquisition::Optimistic).
    pub fn log_p_lifted(&self, points: &[Vec<f64>], lift: f64) -> Result<Vec<f64>> {
        let noise = self.noise(points)?;
        Ok(self
            .predict(points)?
            .iter()
            .enumerate()
            .map(|(i, p)| {
                (self.features.iter().zip(p).zip(&noise))
                    .map(|((f, &x), v)| f.log_p(x, v[i], self.held, lift))
                    .sum()
            })
            .collect())
    }

    /// Per feature, the seed scatter's variance at each of `points`.
    pub fn noise(&self, points: &[Vec<f64>]) -> Result<Vec<Vec<f64>>> {
        let x = matrix(points);
        (self.features.iter())
            .map(|f| match &f.scatter {
                Some(gp) => Ok(gp.predict(&x).map_err(gp_err)?.mapv(f64::exp).to_vec()),
                None => Ok(vec![f.noise; points.len()]),
            })
            .collect()
    }

    /// The targets' labels, in the order of a prediction.
    pub fn labels(&self) -> Vec<String> {
        self.features
            .iter()
            .map(|f| match f.goal {
                Goal::Band(m, ..) => format!("ln {}", m.name()),
                Goal::Mode(m) => format!("share {}", m.label()),
            })
            .collect()
    }
}

impl Feature {
    /// ln P(met) of this feature at a latent mean and sd and a seed scatter's variance
    /// `noise`, on `n` held-out seeds, the mean first moved `lift` sd toward the target.
    fn log_p(&self, (mu, sd): (f64, f64), noise: f64, n: usize, lift: f64) -> f64 {
        // The held-out mean scatters about the latent one by the seeds' standard error, and
        // the latent one, read off the search's seeds, may sit off by their mean effect.
        let s = (sd * sd + self.anchor + noise / n as f64).sqrt().max(1e-12);
        match self.goal {
            Goal::Band(_, lo, hi) => {
                let mu = toward(mu, 0.5 * (lo + hi), lift * sd);
                let h = t95(n - 1) * (noise / n as f64).sqrt();
                if hi - lo > 2.0 * h {
                    ln_between((lo + h - mu) / s, (hi - h - mu) / s)
                } else {
                    // A band narrower than the interval: the nearer its centre, the better.
                    let z = (0.5 * (lo + hi) - mu) / s;
                    -0.5 * z * z - 0.5 * (2.0 * std::f64::consts::PI).ln()
                }
            }
            Goal::Mode(_) => ln_phi((mu + lift * sd - 0.5) / s),
        }
    }
}

/// `mu` moved toward `target` by `by`, no further than `target`.
fn toward(mu: f64, target: f64, by: f64) -> f64 {
    mu + (target - mu).clamp(-by, by)
}

/// One feature's process on every run of `evaluated`, and its scatter's.
fn fit_one(
    goal: Goal,
    free: &[FreeParam],
    evaluated: &[Evaluation],
    scatter: SeedScatter,
) -> Result<Feature> {
    // Per point its runs' values by seed place; a band's values less their seeds' effects.
    let table: Vec<Vec<Option<f64>>> = (evaluated.iter())
        .map(|e| e.runs.iter().map(|r| goal.of(r)).collect())
        .collect();
    let effects = match goal {
        Goal::Band(..) => SeedEffects::fit(&table),
        Goal::Mode(_) => SeedEffects::none(),
    };
    let mut points = Vec::new();
    let mut ys = Vec::new();
    // Per point run on two or more seeds: the point, its sum of squares about its mean, and
    // its degrees of freedom (of the runs as they are: a fresh seed brings its own effect).
    let mut replicated = Vec::new();
    for (e, row) in evaluated.iter().zip(&table) {
        let u = coords(free, &e.params);
        let y: Vec<f64> = row.iter().flatten().copied().collect();
        if y.len() > 1 {
            let m = y.iter().sum::<f64>() / y.len() as f64;
            let ss = y.iter().map(|v| (v - m).powi(2)).sum::<f64>();
            replicated.push((u.clone(), ss, y.len() - 1));
        }
        for (k, v) in row.iter().enumerate() {
            if let Some(v) = v {
                points.push(u.clone());
                ys.push(v - effects.of(k));
            }
        }
    }
    if ys.len() < free.len() + 2 {
        return Err(Error::invalid(
            "search",
            format!(
                "the surrogate needs at least {} runs that measured every target, got {}",
                free.len() + 2,
                ys.len()
            ),
        ));
    }
    let dof: usize = replicated.iter().map(|r| r.2).sum();
    // Without replicates the scatter is unknown: a small share of the spread keeps the
    // correlation matrix of repeated points regular.
    let noise = if dof > 0 {
        replicated.iter().map(|r| r.1).sum::<f64>() / dof as f64
    } else {
        1e-4 * spread(&ys)
    };
    let gp = fit_gp(LinearMean(), &points, ys, noise)?;
    let local = matches!(goal, Goal::Band(..)) && scatter == SeedScatter::Local;
    // From three such points on (fewer give no spread over the parameters).
    let scatter = if local && replicated.len() >= 3 {
        Some(fit_scatter(&replicated, noise)?)
    } else {
        None
    };
    Ok(Feature {
        goal,
        gp,
        noise,
        scatter,
        anchor: effects.anchor,
    })
}

/// A process on `ys` at `points` whose observations carry the variance `noise`.
fn fit_gp<M: RegressionModel<f64>>(
    mean: M,
    points: &[Vec<f64>],
    ys: Vec<f64>,
    noise: f64,
) -> Result<Gp<M>> {
    let total = spread(&ys);
    let data = Dataset::new(matrix(points), Array1::from(ys));
    // egobox's nugget is the noise over the process variance, which the fit estimates: fit
    // once on the data's spread, then again on the fitted variance.
    let mut nugget = (noise / total.max(1e-300)).clamp(1e-10, 10.0);
    let mut gp = None;
    for _ in 0..2 {
        let g = Gp::<M>::params(mean, SquaredExponentialCorr())
            .nugget(nugget)
            .fit(&data)
            .map_err(gp_err)?;
        nugget = (noise / g.variance().max(1e-300)).clamp(1e-10, 10.0);
        gp = Some(g);
    }
    Ok(gp.expect("fitted"))
}

/// The variance of `ys` about their mean (over n).
fn spread(ys: &[f64]) -> f64 {
    let n = ys.len() as f64;
    let mean = ys.iter().sum::<f64>() / n;
    ys.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n
}

/// The process of ln σ² over the points `replicated` (point, sum of squares, dof k). For
/// normal runs the sample variance s² scatters as ln s² = ln σ² + ψ(k/2) + ln(2/k) + e, e of
/// mean 0 and variance ψ'(k/2): the offset is taken off each point and the mean of the
/// variances is the process's noise. s² is floored at 1e-4 of the pooled variance `pooled`
/// (identical runs).
fn fit_scatter(replicated: &[(Vec<f64>, f64, usize)], pooled: f64) -> Result<Gp<ConstantMean>> {
    let points: Vec<Vec<f64>> = replicated.iter().map(|r| r.0.clone()).collect();
    let zs = (replicated.iter())
        .map(|&(_, ss, k)| {
            let h = 0.5 * k as f64;
            (ss / k as f64).max(1e-4 * pooled).ln() - digamma(h) + h.ln()
        })
        .collect();
    let noise = (replicated.iter())
        .map(|r| trigamma(0.5 * r.2 as f64))
        .sum::<f64>()
        / replicated.len() as f64;
    fit_gp(ConstantMean(), &points, zs, noise)
}

/// ψ(x) for x a positive multiple of 1/2: ψ(1) = −γ, ψ(1/2) = −γ − 2 ln 2, ψ(x + 1) = ψ(x) + 1/x.
fn digamma(x: f64) -> f64 {
    const GAMMA: f64 = 0.577_215_664_901_532_9;
    let (mut at, mut v) = if (x - x.round()).abs() < 1e-9 {
        (1.0, -GAMMA)
    } else {
        (0.5, -GAMMA - 2.0 * std::f64::consts::LN_2)
    };
    while at < x - 1e-9 {
        v += 1.0 / at;
        at += 1.0;
    }
    v
}

/// ψ'(x) for x a positive multiple of 1/2: ψ'(1) = π²/6, ψ'(1/2) = π²/2, ψ'(x + 1) = ψ'(x) − 1/x².
fn trigamma(x: f64) -> f64 {
    let pi2 = std::f64::consts::PI.powi(2);
    let (mut at, mut v) = if (x - x.round()).abs() < 1e-9 {
        (1.0, pi2 / 6.0)
    } else {
        (0.5, pi2 / 2.0)
    };
    while at < x - 1e-9 {
        v -= 1.0 / (at * at);
        at += 1.0;
    }
    v
}

fn matrix(points: &[Vec<f64>]) -> Array2<f64> {
    let d = points.first().map_or(0, Vec::len);
    Array2::from_shape_fn((points.len(), d), |(i, j)| points[i][j])
}

fn gp_err(e: impl std::fmt::Display) -> Error {
    Error::invalid("search", format!("the surrogate's Gaussian process: {e}"))
}

/// ln Φ(z), the standard normal's distribution function, accurate far into either tail
/// (the complementary error function of Numerical Recipes, relative error below 1.2e-7).
pub fn ln_phi(z: f64) -> f64 {
    // Φ(z) = erfc(−z/√2) / 2.
    let x = -z / std::f64::consts::SQRT_2;
    let t = 1.0 / (1.0 + 0.5 * x.abs());
    let ln_erfc_abs = t.ln() - x * x - 1.265_512_23
        + t * (1.000_023_68
            + t * (0.374_091_96
                + t * (0.096_784_18
                    + t * (-0.186_288_06
                        + t * (0.278_868_07
                            + t * (-1.135_203_98
                                + t * (1.488_515_87 + t * (-0.822_152_23 + t * 0.170_872_77))))))));
    if x >= 0.0 {
        ln_erfc_abs - std::f64::consts::LN_2
    } else {
        // erfc(x) = 2 − erfc(|x|).
        (1.0 - 0.5 * ln_erfc_abs.exp()).ln()
    }
}

/// ln(Φ(b) − Φ(a)) for a ≤ b, without cancellation in either tail.
pub fn ln_between(a: f64, b: f64) -> f64 {
    if b <= a {
        return f64::NEG_INFINITY;
    }
    if a >= 0.0 {
        return ln_between(-b, -a);
    }
    let (la, lb) = (ln_phi(a), ln_phi(b));
    if b <= 0.0 {
        lb + (-(la - lb).exp()).ln_1p()
    } else {
        // 1 − Φ(a) − (1 − Φ(b)), both tails small.
        (-(la.exp() + ln_phi(-b).exp())).ln_1p()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_normal_tails_match_their_known_values() {
        // Φ(0) = 1/2, Φ(1.6449) = 0.95, Φ(−1.6449) = 0.05, Φ(−10) = 7.6199e-24.
        assert!((ln_phi(0.0) - 0.5f64.ln()).abs() < 1e-6);
        assert!((ln_phi(1.644_854) - 0.95f64.ln()).abs() < 1e-6);
        assert!((ln_phi(-1.644_854) - 0.05f64.ln()).abs() < 1e-6);
        assert!((ln_phi(-10.0) - 7.619_853e-24f64.ln()).abs() < 1e-5);
        // Φ(1) − Φ(−1) = 0.682689; far in the upper tail Φ(11) − Φ(10) = 7.6199e-24.
        assert!((ln_between(-1.0, 1.0) - 0.682_689f64.ln()).abs() < 1e-6);
        assert!((ln_between(10.0, 11.0) - 7.619_853e-24f64.ln()).abs() < 1e-4);
        assert_eq!(ln_between(1.0, 1.0), f64::NEG_INFINITY);
    }

    #[test]
    fn the_optimistic_ranking_moves_a_prediction_one_sd_toward_its_target_and_not_past_it() {
        // A prediction 3 sd below the centre rises by 1 sd; one 0.4 sd above it falls onto it.
        assert_eq!(toward(1.0, 4.0, 1.0), 2.0);
        assert_eq!(toward(4.4, 4.0, 1.0), 4.0);
        assert_eq!(toward(4.4, 4.0, 0.0), 4.4);
    }

    #[test]
    fn the_polygammas_match_their_known_values() {
        // ψ(1) = −γ, ψ(3/2) = 2 − γ − 2 ln 2, ψ(4) = 11/6 − γ; ψ'(1) = π²/6, ψ'(3/2) = π²/2 − 4.
        let g = 0.577_215_664_901_532_9;
        assert!((digamma(1.0) + g).abs() < 1e-12);
        assert!((digamma(1.5) - (2.0 - g - 2.0 * 2f64.ln())).abs() < 1e-12);
        assert!((digamma(4.0) - (11.0 / 6.0 - g)).abs() < 1e-12);
        let pi2 = std::f64::consts::PI.powi(2);
        assert!((trigamma(1.0) - pi2 / 6.0).abs() < 1e-12);
        assert!((trigamma(1.5) - (pi2 / 2.0 - 4.0)).abs() < 1e-12);
    }
}
