//! Rate: a strength trend with the loading rate. Its signature is a trend of the strength
//! log-residuals in ln rate; the extension scales the bond strengths as 1 + C ln(rate / ref).

use super::{param, Law};
use crate::diagnose::evidence::{distinct, strength_residuals, Evidence};
use crate::diagnose::fit::{self, Fit};
use crate::io::config::Config;

/// The rate coefficient C.
const COEFFICIENT: &str = "bond.rate_coefficient";
/// The reference rate [kN/s].
const REFERENCE: &str = "bond.rate_reference_kn_s";

pub(super) struct Rate;

impl Law for Rate {
    fn test(&self, ev: &Evidence) -> Result<(Fit, String), String> {
        let discs = ev.ctx.discs;
        let rates: Vec<f64> = discs
            .iter()
            .filter(|d| d.lab.is_some_and(|l| l.tensile_strength_mpa.is_some()))
            .filter_map(|d| d.rate)
            .collect();
        let Some(r0) = ev.cov.rate_ref.filter(|_| distinct(&rates, 2.0)) else {
            return Err(
                "needs 3 specimens with strengths and loading rates at least a factor 2 apart"
                    .into(),
            );
        };
        let d = strength_residuals(discs, ev.sims, |d| d.rate.map(|r| (r / r0).ln()));
        let mut f = fit::trend(&d, COEFFICIENT);
        f.params.push((REFERENCE.into(), r0));
        let note = format!(
            "strength log-residual against ln rate over {} specimens",
            d.len()
        );
        Ok((f, note))
    }

    fn extend(&self, c: &mut Config, params: &[(String, f64)]) {
        c.bond.rate_coefficient = param(params, COEFFICIENT).unwrap_or(0.0).clamp(-1.0, 1.0);
        c.bond.rate_reference_kn_s = param(params, REFERENCE).unwrap_or(0.0067);
    }

    fn units(&self, _: &Evidence) -> &'static str {
        "ln(strength)"
    }
}
