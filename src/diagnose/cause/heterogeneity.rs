//! Heterogeneity: specimen-to-specimen strength scatter beyond the model's packing scatter.
//! Its signature is the spread of the strength log-residuals over their seed noise; the
//! extension spreads the bond strengths (IDIST 1 with `bond.strength_cov`).

use super::{param, Law};
use crate::calibration::met::d2;
use crate::diagnose::evidence::{simulate, strength_residuals, Evidence, Sims, STRENGTH_FLOOR};
use crate::diagnose::fit::{self, Fit};
use crate::error::Result;
use crate::io::config::Config;
use crate::math::mean_sd;
use crate::measure::Measure;

/// The CoV of the bond strengths.
const COV: &str = "bond.strength_cov";
/// The fitted specimen scatter τ of ln strength (a fit value, not a model field).
const SCATTER: &str = "specimen_scatter";

pub(super) struct Heterogeneity;

/// The variance of ln strength over the seeds of `s`.
fn var(s: &Sims) -> f64 {
    mean_sd(&s.strength.iter().map(|x| x.ln()).collect::<Vec<_>>())
        .1
        .powi(2)
}

impl Law for Heterogeneity {
    fn test(&self, ev: &Evidence) -> std::result::Result<(Fit, String), String> {
        let plain = strength_residuals(ev.ctx.discs, ev.sims, |_| Some(0.0));
        if plain.len() >= 3 {
            let f = fit::scatter(&plain, SCATTER);
            let note = format!(
                "{} specimens: strength spread {:.2} times the model's seed noise",
                plain.len(),
                f.rms_before
            );
            return Ok((f, note));
        }
        let ds = ev.ctx.ds;
        let count = ds.tests.as_ref().and_then(|t| t.count).map(|n| n as usize);
        match (ds.targets.range(Measure::TensileStrength), count) {
            (Some([lo, hi]), Some(n)) if hi > lo => {
                let k = d2(n).ok_or(
                    "needs 3 specimens with strengths, or a range and a test count of 2-10",
                )?;
                let s = (hi - lo) / k / (0.5 * (lo + hi));
                let v = var(&ev.sims[0]) + STRENGTH_FLOOR.powi(2);
                let f = fit::scatter_summary(n, s * s, v, SCATTER);
                let note = format!(
                    "lab CoV {:.1} % estimated from the range of {n} tests (d2), model seed CoV {:.1} %",
                    100.0 * s,
                    100.0 * v.sqrt()
                );
                Ok((f, note))
            }
            _ => Err("needs 3 specimens with strengths, or a range and a test count".into()),
        }
    }

    /// The IDIST spread that adds the specimen scatter τ: one probe at CoV 0.5 gives the seed
    /// variance it adds (ln strength), taken as growing with CoV²; the CoV follows, in (0, 1].
    fn extension(
        &self,
        fit: &Fit,
        ev: &Evidence,
        base: &Config,
        seeds: &[u64],
    ) -> Result<Vec<(String, f64)>> {
        const PROBE: f64 = 0.5;
        let tau = param(&fit.params, SCATTER).unwrap_or(0.0);
        let mut probe = base.clone();
        probe.bond.idist = 1;
        probe.bond.strength_cov = PROBE;
        let p = simulate(ev.ctx.sim, &probe, &ev.ctx.discs[..1], seeds)?;
        let added = (var(&p[0]) - var(&ev.sims[0])) / (PROBE * PROBE);
        let cov = if added > 0.0 {
            (tau * tau / added).sqrt().clamp(0.01, 1.0)
        } else {
            1.0
        };
        Ok(vec![(COV.into(), cov)])
    }

    fn extend(&self, c: &mut Config, params: &[(String, f64)]) {
        if let Some(cov) = param(params, COV) {
            c.bond.idist = 1;
            c.bond.strength_cov = cov;
        }
    }

    fn units(&self, _: &Evidence) -> &'static str {
        "strength spread / model noise"
    }
}
