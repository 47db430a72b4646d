//! Seating: the platens close a gap before the specimen takes the load (a toe). Its signature
//! is what a closure u_c (1 − e^(−F/F_c)) does to each curve's line, lab minus model: most of
//! it in the intercept, the rest in the slope where F_c reaches into the line, common to the
//! specimens or carried by some of them (a mixture). The closure is a lab-side term, ≥ 0.

use super::{param, Gauge, Law};
use crate::diagnose::evidence::{line_of, Evidence, LINE};
use crate::diagnose::fit::{self, Fit};
use crate::io::config::Config;

/// The closure [mm].
pub(super) const CLOSURE: &str = "test_system.closure_mm";
/// The force over which it closes [kN].
pub(super) const CLOSING_FORCE: &str = "test_system.closure_kn";

pub(super) struct Seating;

/// The line read off 1 − e^(−F/F_c) at the levels of reference force `f_ref`.
fn shape(fc: f64, f_ref: f64) -> (f64, f64) {
    line_of(|f| 1.0 - (-f / fc).exp(), f_ref)
}

impl Law for Seating {
    fn test(&self, ev: &Evidence) -> Result<(Fit, String), String> {
        let c = &ev.curves;
        if c.intercepts.is_empty() {
            return Err("no measured curves: a toe lives in the start of a curve".into());
        }
        let n = c.intercepts.len();
        // The intercepts' noise: its RMS sd, and the SE of their mean.
        let var: f64 = c.intercepts.iter().map(|p| p.var).sum();
        let (noise, se) = ((var / n as f64).sqrt(), var.sqrt() / n as f64);
        let keys = [CLOSURE, CLOSING_FORCE];
        let common = fit::seating(&c.intercepts, &c.slopes, &shape, keys, false);
        // Some specimens seated and the rest not: the mixture, charged its share besides.
        let mixed = (n >= 3)
            .then(|| fit::seating(&c.intercepts, &c.slopes, &shape, keys, true))
            .filter(|m| {
                m.delta_aic < common.delta_aic && m.carriers.as_ref().is_some_and(|k| k.len() < n)
            });
        let f = match mixed {
            Some(mut m) => {
                m.carriers = m.carriers.map(|k| k.iter().map(|&i| c.discs[i]).collect());
                m
            }
            None => common,
        };
        let mut note = format!(
            "intercept and slope of the {:.0}-{:.0} % line on {n} curves, intercept RMS {:.4} mm beside an RMS seed noise of {:.4} mm",
            100.0 * LINE[0],
            100.0 * LINE[LINE.len() - 1],
            f.rms_before,
            noise
        );
        match &f.carriers {
            Some(k) => note += &format!("; carried by {} of the {n} curves", k.len()),
            None => {
                let a = fit::signed_level(&c.intercepts, false);
                if a < -2.0 * se {
                    note += &format!("; the model's own toe is the longer, by {:.4} mm on average: a closure ≥ 0 cannot take that up (see coupling), and a seating would hide behind it", -a);
                }
            }
        }
        Ok((f, note))
    }

    /// Fitted to the residual on top of the base's own test system, so the closure adds to it
    /// (a closure on top of a closure keeps the fitted closing force).
    fn extend(&self, c: &mut Config, params: &[(String, f64)]) {
        c.test_system.closure_mm += param(params, CLOSURE).unwrap_or(0.0);
        c.test_system.closure_kn = param(params, CLOSING_FORCE).unwrap_or(1.0);
    }

    fn gauge(&self) -> Gauge {
        Gauge::ReadThrough
    }

    fn units(&self, _: &Evidence) -> &'static str {
        "mm"
    }
}
