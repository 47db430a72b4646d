//! Size: a strength trend with the disc diameter. Its signature is a trend of the strength
//! log-residuals in ln D; the extension scales the bond strengths as (D_ref / D)^n.

use super::{param, Law};
use crate::diagnose::evidence::{distinct, strength_residuals, Evidence};
use crate::diagnose::fit::{self, Fit};
use crate::io::config::Config;

/// The size exponent n.
const EXPONENT: &str = "bond.size_exponent";
/// The reference diameter [mm].
const REFERENCE: &str = "bond.size_reference_mm";

pub(super) struct Size;

impl Law for Size {
    fn test(&self, ev: &Evidence) -> Result<(Fit, String), String> {
        let discs = ev.ctx.discs;
        let sizes: Vec<f64> = discs
            .iter()
            .filter(|d| d.lab.is_some_and(|l| l.tensile_strength_mpa.is_some()))
            .map(|d| d.d)
            .collect();
        if !distinct(&sizes, 1.05) {
            return Err(
                "needs 3 specimens with strengths over at least two diameters (5 % apart)".into(),
            );
        }
        let d_ref = ev.cov.d_ref;
        let d = strength_residuals(discs, ev.sims, |d| Some((d.d / d_ref).ln()));
        let mut f = fit::trend(&d, EXPONENT);
        // Strength ∝ D^(−n): the exponent is the negated trend.
        f.params[0].1 = -f.params[0].1;
        f.params.push((REFERENCE.into(), d_ref));
        let note = format!(
            "strength log-residual against ln D over {} specimens",
            d.len()
        );
        Ok((f, note))
    }

    fn extend(&self, c: &mut Config, params: &[(String, f64)]) {
        c.bond.size_exponent = param(params, EXPONENT).unwrap_or(0.0).clamp(-2.0, 2.0);
        c.bond.size_reference_mm = param(params, REFERENCE).unwrap_or(50.0);
    }

    fn units(&self, _: &Evidence) -> &'static str {
        "ln(strength)"
    }
}
