//! Coupling: the model's own platen coupling off the lab's. Its signature is a common level of
//! the lab's slopes against the model's (or of the peak displacements, in proportion to the
//! force), of either sign: a lab stiffer than the model (level < 0) takes a stiffer SFP, one
//! softer a softer SFP. A softer lab fits a lab-side compliance alike; where E is matched the
//! tie goes to the compliance (`Cause::ALL`'s order), and the coupling's SFP is the reading
//! beside it.

use super::{param, Law};
use crate::diagnose::evidence::{peak_force, Evidence, Sims};
use crate::diagnose::fit::{self, Fit, Residual};
use crate::io::config::Config;
use crate::math::mean_sd;

/// LS-DYNA's SFP of the platen coupling.
pub(super) const SFP: &str = "platen.sfp";

pub(super) struct Coupling;

/// The residuals the coupling is judged on: the curves' slopes when 3 or more, else the peak
/// displacements (`true`: per force) when 3 or more.
fn data<'e>(ev: &'e Evidence) -> Option<(&'e [Residual], bool)> {
    if ev.curves.slopes.len() >= 3 {
        Some((&ev.curves.slopes, false))
    } else if ev.peaks.len() >= 3 {
        Some((&ev.peaks, true))
    } else {
        None
    }
}

/// The model's platen coupling compliance [mm/kN]: its indentation at the peak over the peak
/// force, the mean over every disc and seed.
fn compliance(sims: &[Sims]) -> f64 {
    let v: Vec<f64> = sims
        .iter()
        .flat_map(|s| {
            s.curves
                .iter()
                .zip(&s.indentation)
                .map(|(c, i)| i / peak_force(c).max(1e-9))
        })
        .collect();
    mean_sd(&v).0
}

impl Law for Coupling {
    fn test(&self, ev: &Evidence) -> Result<(Fit, String), String> {
        let (d, per_force) =
            data(ev).ok_or("needs 3 curves or 3 specimens with peak displacements")?;
        let c_p = compliance(ev.sims);
        let e_note = match ev.ctx.modulus {
            Some(m) if m.matched => "E matched",
            _ => "E not matched or not given: a bond modulus too soft would show the same",
        };
        let f = fit::coupling(d, c_p, ev.sfp, per_force, SFP);
        let side = if fit::signed_level(d, per_force) < 0.0 {
            "the lab is the stiffer"
        } else {
            "the lab is the softer (a lab compliance fits it alike)"
        };
        let note = if per_force {
            format!(
                "peak displacement residual against peak force on {} specimens, coupling {:.2e} mm/kN; {side}; {e_note}",
                d.len(),
                c_p
            )
        } else {
            format!(
                "slope of the line on {} curves against the model's, whose coupling gives {:.2e} mm/kN of it; {side}; {e_note}",
                d.len(),
                c_p
            )
        };
        Ok((f, note))
    }

    fn extend(&self, c: &mut Config, params: &[(String, f64)]) {
        c.platen.sfp = param(params, SFP).unwrap_or(c.platen.sfp);
    }

    fn units(&self, ev: &Evidence) -> &'static str {
        match data(ev) {
            Some((_, false)) => "mm/kN",
            _ => "mm",
        }
    }

    /// The first SFP rests on the compliance read at the peak, a secant where the slope is a
    /// tangent. One secant step in ln SFP, through the level before and after the first rerun,
    /// to a level of zero, on the first step's side of the base's SFP and within 10 times it.
    fn second(
        &self,
        before: (&Config, &Evidence),
        after: (&Config, &Evidence),
    ) -> Option<Vec<(String, f64)>> {
        let level = |ev: &Evidence| data(ev).map_or(0.0, |(d, pf)| fit::signed_level(d, pf));
        let (s0, s1) = (before.0.platen.sfp, after.0.platen.sfp);
        let (a0, a1) = (level(before.1), level(after.1));
        (s1 != s0 && a1 != a0).then(|| {
            let t = a0 / (a0 - a1);
            let (lo, hi) = if s1 > s0 {
                (s0, 10.0 * s0)
            } else {
                (0.1 * s0, s0)
            };
            let s2 = (s0.ln() + t * (s1 / s0).ln()).exp().clamp(lo, hi);
            vec![(SFP.to_string(), s2)]
        })
    }
}
