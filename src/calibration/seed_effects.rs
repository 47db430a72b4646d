//! The seeds' own effects: a seed is a packing, and a packing that reads high at one
//! parameter set tends to read high at the next (over the recovery studies' screening runs
//! about 0.4 of the seed scatter's sd goes with the packing, `docs/recovery/seed_effects.py`).
//! The search runs every candidate on the same few seeds, so their mean effect is an offset
//! that more candidates on them do not average away, and a point run on the first seed only
//! reads that seed's effect.
//!
//! Per measure, a two-way fit y = μ_point + b_seed on the points run on two or more seeds,
//! Σ b = 0 over the seeds seen on two or more such points; each b shrunk toward zero by
//! its own noise (empirical Bayes, τ² / (τ² + ω² / m) for a seed seen on m points, τ² the
//! effects' variance, ω² the residual's). A seed is its place in a candidate's runs: the
//! campaign's seeds, then the added ones, the same seed at each place.

/// One measure's seed effects.
#[derive(Clone, Debug, PartialEq)]
pub struct SeedEffects {
    /// Per seed place, the (shrunk) effect to take off its runs.
    pub shift: Vec<f64>,
    /// The variance of the seen seeds' mean effect, τ² over their number: how far the
    /// search's seeds, taken together, may sit off a fresh seed's population.
    pub anchor: f64,
}

impl SeedEffects {
    /// No effects known.
    pub fn none() -> SeedEffects {
        SeedEffects {
            shift: Vec::new(),
            anchor: 0.0,
        }
    }

    /// The effect of the seed at place `k`.
    pub fn of(&self, k: usize) -> f64 {
        self.shift.get(k).copied().unwrap_or(0.0)
    }

    /// The effects in `table`: per point, each seed place's value (`None`: not run or failed).
    /// None known where fewer than two seeds are seen on two or more replicated points, or
    /// the fit leaves no degree of freedom for its residual.
    pub fn fit(table: &[Vec<Option<f64>>]) -> SeedEffects {
        let rep: Vec<&Vec<Option<f64>>> = (table.iter())
            .filter(|r| r.iter().flatten().count() > 1)
            .collect();
        let places = rep.iter().map(|r| r.len()).max().unwrap_or(0);
        let at = |r: &Vec<Option<f64>>, k: usize| r.get(k).copied().flatten();
        let m: Vec<usize> = (0..places)
            .map(|k| rep.iter().filter(|r| at(r, k).is_some()).count())
            .collect();
        let seen: Vec<usize> = (0..places).filter(|&k| m[k] >= 2).collect();
        if seen.len() < 2 {
            return SeedEffects::none();
        }
        let mut b = vec![0.0; places];
        let mut mu = vec![0.0; rep.len()];
        // Alternating least squares: point means, then seed effects, centred on the seen seeds.
        for _ in 0..200 {
            for (p, r) in rep.iter().enumerate() {
                let ys: Vec<f64> = (0..r.len())
                    .filter_map(|k| at(r, k).map(|y| y - b[k]))
                    .collect();
                mu[p] = ys.iter().sum::<f64>() / ys.len() as f64;
            }
            for &k in &seen {
                let rs: Vec<f64> = (rep.iter().zip(&mu))
                    .filter_map(|(r, mu)| at(r, k).map(|y| y - mu))
                    .collect();
                b[k] = rs.iter().sum::<f64>() / rs.len() as f64;
            }
            let c = seen.iter().map(|&k| b[k]).sum::<f64>() / seen.len() as f64;
            seen.iter().for_each(|&k| b[k] -= c);
        }
        let (mut ss, mut n) = (0.0, 0usize);
        for (r, mu) in rep.iter().zip(&mu) {
            for (y, b) in r.iter().zip(&b) {
                if let Some(y) = y {
                    ss += (y - mu - b).powi(2);
                    n += 1;
                }
            }
        }
        let Some(dof) = n.checked_sub(rep.len() + seen.len() - 1).filter(|&d| d > 0) else {
            return SeedEffects::none();
        };
        let w2 = ss / dof as f64;
        let spread = seen.iter().map(|&k| b[k] * b[k]).sum::<f64>() / (seen.len() - 1) as f64;
        let own = seen.iter().map(|&k| w2 / m[k] as f64).sum::<f64>() / seen.len() as f64;
        let tau2 = (spread - own).max(0.0);
        let mut shift = vec![0.0; places];
        for &k in &seen {
            shift[k] = b[k] * tau2 / (tau2 + w2 / m[k] as f64).max(f64::MIN_POSITIVE);
        }
        SeedEffects {
            shift,
            anchor: tau2 / seen.len() as f64,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// Points on three seed places whose effects are +0.3, -0.1, -0.2 and whose residuals are
    /// small: the fit finds the effects, barely shrunk, and τ² near their variance.
    #[test]
    fn persistent_seed_effects_are_found_and_a_lone_point_is_left_alone() {
        let effects = [0.3, -0.1, -0.2];
        let mut rng = Rng::new(7);
        let mut table: Vec<Vec<Option<f64>>> = (0..12)
            .map(|p| {
                (0..3)
                    .map(|k| Some(0.1 * p as f64 + effects[k] + 0.01 * (rng.uniform() - 0.5)))
                    .collect()
            })
            .collect();
        // A point on the first seed only takes no part in the fit.
        table.push(vec![Some(5.0)]);
        let e = SeedEffects::fit(&table);
        for (k, want) in effects.iter().enumerate() {
            assert!(
                (e.of(k) - want).abs() < 0.01,
                "seed {k}: {} for {want}",
                e.of(k)
            );
        }
        // τ² = Σ b² / (3 - 1) = 0.07, less the effects' own noise; over 3 seeds.
        assert!((e.anchor - 0.07 / 3.0).abs() < 0.002, "anchor {}", e.anchor);
        assert_eq!(e.of(5), 0.0);
    }

    /// Seeds without a persistent effect: over 200 tables of 40 points the shrunk effects are
    /// under half the raw ones (each seed's mean residual), and the anchor under half a raw
    /// effect's variance ω² / m (τ² is then a positive part of noise about zero; with three
    /// seeds it is positive in about e⁻¹ of the tables). A table with one replicated point
    /// knows none.
    #[test]
    fn seed_noise_without_a_persistent_effect_is_shrunk_away() {
        let mut rng = Rng::new(11);
        let (mut shrunk, mut raw, mut anchor) = (0.0, 0.0, 0.0);
        for _ in 0..200 {
            let table: Vec<Vec<Option<f64>>> = (0..40)
                .map(|p| {
                    (0..3)
                        .map(|_| Some(p as f64 + rng.uniform() - 0.5))
                        .collect()
                })
                .collect();
            let e = SeedEffects::fit(&table);
            for k in 0..3 {
                let b: f64 = (table.iter())
                    .map(|r| r[k].unwrap() - r.iter().flatten().sum::<f64>() / 3.0)
                    .sum::<f64>()
                    / 40.0;
                raw += b.abs();
                shrunk += e.of(k).abs();
            }
            anchor += e.anchor / 200.0;
        }
        assert!(shrunk < 0.5 * raw, "shrunk {shrunk} of raw {raw}");
        // ω² = 1/12 (uniform residuals), m = 40.
        assert!(anchor < 0.5 / 12.0 / 40.0, "mean anchor {anchor}");
        assert_eq!(
            SeedEffects::fit(&[vec![Some(1.0), Some(2.0), Some(3.0)]]),
            SeedEffects::none()
        );
    }
}
