//! Coupling: the model's own platen coupling off the lab's. Its signature is a common level of
//! the lab's ramp compliance 1/k against the model's, read over the same forces (or of the
//! peak displacements, in proportion to the force), of either sign: a lab stiffer than the model (level < 0) takes a stiffer SFP, one
//! softer a softer SFP. A softer lab fits a lab-side compliance alike; where E is matched the
//! tie goes to the compliance (`Cause::ALL`'s order), and the coupling's SFP is the reading
//! beside it.

use super::{param, Law};
use crate::diagnose::evidence::{peak_force, Evidence, Readings, Sims};
use crate::diagnose::fit::{self, Fit, Residual};
use crate::diagnose::Resolution;
use crate::io::config::Config;
use crate::math::mean_sd;
use crate::record::Reading;

/// The standard normal's 95 % quantile: a two-sided 90 % interval.
const Z90: f64 = 1.645;

/// LS-DYNA's SFP of the platen coupling.
pub(super) const SFP: &str = "platen.sfp";

pub(super) struct Coupling;

/// The residuals the coupling is judged on: the records' ramp compliances as log ratios when 3
/// or more (the coupling's share of a disc's compliance does not change with its size, its
/// compliance does), else the peak
/// displacements (`true`: per force) when 3 or more.
fn data<'e>(ev: &'e Evidence) -> Option<(&'e [Residual], bool)> {
    if ev.curves.ratios.len() >= 3 {
        Some((&ev.curves.ratios, false))
    } else if ev.peaks.len() >= 3 {
        Some((&ev.peaks, true))
    } else {
        None
    }
}

/// The share of the model's ramp compliance its platen contacts take: the mean of the ramp
/// ratios' covariate over `d`.
fn platen_share(d: &[Residual]) -> f64 {
    mean_sd(&d.iter().map(|p| p.x).collect::<Vec<_>>()).0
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

/// The geometric mean of the ramp stiffnesses [kN/mm] that `pick` takes from each record's
/// readings, and how many.
fn ramps(ev: &Evidence, pick: impl Fn(&Readings) -> &Reading) -> (f64, usize) {
    let v: Vec<f64> = ev
        .curves
        .readings
        .iter()
        .flatten()
        .map(|r| pick(r).ramp.stiffness_kn_mm.ln())
        .collect();
    (mean_sd(&v).0.exp(), v.len())
}

impl Law for Coupling {
    fn test(&self, ev: &Evidence) -> Result<(Fit, String), String> {
        let (d, per_force) =
            data(ev).ok_or("needs 3 curves or 3 specimens with peak displacements")?;
        let c_p = compliance(ev.sims);
        let stiffer = fit::signed_level(d, per_force) < 0.0;
        let phi = platen_share(d);
        let (f, bound) = if per_force {
            fit::coupling(d, c_p, ev.sfp, true, SFP)
        } else {
            fit::coupling_ratio(d, phi, ev.sfp, SFP)
        };
        let e_note = match ev.ctx.modulus {
            Some(m) if m.matched => "E matched".to_string(),
            _ => format!(
                "no E matched: a bond modulus (PBN) {} would look the same; this cause moves SFP, not PBN",
                if stiffer { "too soft" } else { "too stiff" }
            ),
        };
        let side = if stiffer {
            "the lab is the stiffer: SFP up"
        } else {
            "the lab is the softer (a lab compliance fits it alike): SFP down"
        };
        let mut note = if per_force {
            format!(
                "peak displacement residual against peak force on {} specimens, coupling {:.2e} mm/kN; {side}; {e_note}",
                d.len(),
                c_p
            )
        } else {
            format!(
                "lab ramp {:.1} kN/mm against the model's {:.1} over the same forces (geometric means, {} records), the model's platen contacts taking {:.0} % of its ramp compliance; {side}; {e_note}",
                ramps(ev, |r| &r.lab).0,
                ramps(ev, |r| &r.model[0]).0,
                d.len(),
                100.0 * phi
            )
        };
        if bound {
            note += &format!(
                "; SFP stopped at its bound ({:.3}, {} the model's {:.3}): the rest would have to come from the bond modulus PBN or the lab's machine",
                f.params[0].1,
                if stiffer { "10 times" } else { "a tenth of" },
                ev.sfp
            );
        }
        Ok((f, note))
    }

    fn extend(&self, c: &mut Config, params: &[(String, f64)]) {
        c.platen.sfp = param(params, SFP).unwrap_or(c.platen.sfp);
    }

    fn moves_strength(&self) -> bool {
        true
    }

    fn units(&self, ev: &Evidence) -> &'static str {
        match data(ev) {
            Some((_, false)) => "ln(lab / model ramp compliance)",
            _ => "mm",
        }
    }

    /// The first SFP rests on the compliance read at the peak, a secant where the ramp is a
    /// tangent. A secant step in ln SFP through the levels of the last two runs to a level of
    /// zero: between their SFPs where the levels take opposite signs (the first step went
    /// past), else on past the last within a factor of 10.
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
            let (lo, hi) = if a0 * a1 < 0.0 {
                (s0.min(s1), s0.max(s1))
            } else {
                (s1 / 10.0, s1 * 10.0)
            };
            let s2 = (s0.ln() + t * (s1 / s0).ln()).exp().clamp(lo, hi);
            vec![(SFP.to_string(), s2)]
        })
    }

    /// Where the ramps' level would be zero in ln SFP, and its 90 % interval: the model's ramp
    /// compliance is its bonds' plus its platen contacts' c_p / SFP, so the level moves with
    /// ln SFP at the platen contacts' share φ of it (read on the latest runs), and the level's
    /// standard error over φ is that of ln SFP. Where φ is small, the ramp hardly moves with
    /// SFP and the interval is wide; without ramps the law cannot tell.
    fn resolution(&self, (config, ev): (&Config, &Evidence)) -> Option<Resolution> {
        let (d, false) = data(ev)? else { return None };
        let (a, se) = fit::signed_level_se(d);
        let phi = platen_share(d);
        let s = config.platen.sfp;
        let interval = (phi > 0.0).then(|| {
            let (at, half) = (s.ln() - a / phi, Z90 * se / phi);
            [(at - half).exp(), (at + half).exp()]
        });
        Some(Resolution {
            param: SFP.to_string(),
            value: s,
            interval: interval.filter(|[lo, hi]| lo.is_finite() && hi.is_finite()),
        })
    }
}
