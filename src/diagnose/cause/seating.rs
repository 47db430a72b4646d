//! Seating: the platens close a gap before the specimen takes the load (a toe). Its signature is
//! a common offset of the intercepts of the curves' lines, lab minus model; the closure is a
//! lab-side term, ≥ 0, and its closing force comes from the toe.

use super::{param, Gauge, Law};
use crate::diagnose::evidence::{Evidence, LINE};
use crate::diagnose::fit::{self, Fit};
use crate::io::config::Config;

/// The closure [mm].
pub(super) const CLOSURE: &str = "test_system.closure_mm";
/// The force over which it closes [kN].
pub(super) const CLOSING_FORCE: &str = "test_system.closure_kn";

pub(super) struct Seating;

impl Law for Seating {
    fn test(&self, ev: &Evidence) -> Result<(Fit, String), String> {
        let c = &ev.curves;
        if c.intercepts.is_empty() {
            return Err("no measured curves: a toe lives in the start of a curve".into());
        }
        let mut f = fit::level(&c.intercepts, CLOSURE, 2);
        f.params = fit::seating(&c.toe, [CLOSURE, CLOSING_FORCE]).params;
        let note = format!(
            "intercept of the {:.0}-{:.0} % line on {} curves, RMS {:.4} mm beside a seed noise of {:.4} mm",
            100.0 * LINE[0],
            100.0 * LINE[LINE.len() - 1],
            c.intercepts.len(),
            f.rms_before,
            c.intercepts[0].var.sqrt()
        );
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
