//! Compliance: a series spring in the lab's machine. Its signature is a common excess of the
//! lab's ramp compliance 1/k over the model's, read over the same forces (or of the peak
//! displacements, in proportion to the force); a lab-side term, ≥ 0, testable only where E
//! pins the bond modulus.

use super::{param, Gauge, Law};
use crate::diagnose::evidence::Evidence;
use crate::diagnose::fit::{self, Fit, Model, Shape};
use crate::io::config::Config;

/// The series compliance [mm/kN].
pub(super) const COMPLIANCE: &str = "test_system.compliance_mm_per_kn";

pub(super) struct Compliance;

impl Law for Compliance {
    fn test(&self, ev: &Evidence) -> Result<(Fit, String), String> {
        let (slopes, peaks) = (&ev.curves.slopes, &ev.peaks);
        if slopes.len() < 3 && peaks.len() < 3 {
            return Err("needs 3 curves or 3 specimens with peak displacements".into());
        }
        match ev.ctx.modulus {
            None => Err("no E in [material]: a displacement residual proportional to force cannot be told from a wrong bond modulus".into()),
            Some(m) if !m.matched => Err(format!(
                "the model's E ({:.2} GPa) could not be brought to the dataset's ({:.2} GPa)",
                m.model_gpa.1, m.lab_gpa
            )),
            Some(_) if slopes.len() >= 3 => {
                let f = fit::compare(
                    slopes,
                    Model::scattered(Shape::Zero),
                    Model::scattered(Shape::Level { signed: false }),
                    &[COMPLIANCE],
                );
                let note = format!(
                    "ramp compliance 1/k on {} records against the model's over the same forces, E matched: RMS excess {:.2e} mm/kN beside an RMS noise of {:.2e}",
                    slopes.len(),
                    f.rms_before,
                    (slopes.iter().map(|p| p.var).sum::<f64>() / slopes.len() as f64).sqrt()
                );
                Ok((f, note))
            }
            Some(_) => Ok((
                fit::compare(
                    peaks,
                    Model::scattered(Shape::Zero),
                    Model::scattered(Shape::Proportional { signed: false }),
                    &[COMPLIANCE],
                ),
                format!(
                    "peak displacement residual against peak force on {} specimens, E matched",
                    peaks.len()
                ),
            )),
        }
    }

    /// Fitted on top of the base's own test system, so it adds to it.
    fn extend(&self, c: &mut Config, params: &[(String, f64)]) {
        c.test_system.compliance_mm_per_kn += param(params, COMPLIANCE).unwrap_or(0.0);
    }

    fn gauge(&self) -> Gauge {
        Gauge::ReadThrough
    }

    fn units(&self, ev: &Evidence) -> &'static str {
        if ev.curves.slopes.len() >= 3 {
            "mm/kN"
        } else {
            "mm"
        }
    }
}
