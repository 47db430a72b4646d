//! UCS/BTS ratio: the lab's ratio of compressive to tensile strength against the model's. Its
//! signature is one log-residual. Nothing enters the model here, so the gain is the fit's; the
//! model's own lever is BENDSF, which `calibrate` frees where the UCS is a target.

use super::{Gauge, Law};
use crate::diagnose::evidence::Evidence;
use crate::diagnose::fit::{self, Fit, Residual};
use crate::io::config::Config;
use crate::math::mean_sd;

/// The factor the model's ratio misses (a fit value, not a model field).
const FACTOR: &str = "ucs_bts_ratio_factor";

pub(super) struct UcsBtsRatio;

impl Law for UcsBtsRatio {
    fn test(&self, ev: &Evidence) -> Result<(Fit, String), String> {
        let (c, lab) = match ev.ctx.compression {
            Some(c) => (c, c.lab_ratio.ok_or("no UCS in [material]")?),
            None => return Err("no UCS in [material]".into()),
        };
        let bts_logs: Vec<f64> = ev
            .sims
            .iter()
            .flat_map(|s| s.strength.iter().map(|x| x.ln()))
            .collect();
        let bts_var = mean_sd(&bts_logs).1.powi(2) / bts_logs.len() as f64;
        let d = Residual::known(
            0.0,
            (lab / c.model_ratio).ln(),
            ev.ctx.ucs_spread + bts_var + ev.ctx.ds.material.tolerance().powi(2),
        );
        let note = format!(
            "UCS/BTS {:.2} in the lab, {:.2} in the model; nothing enters the model, so the gain is the fit's (BENDSF moves the ratio: name the UCS as a target and `calibrate` frees it)",
            lab, c.model_ratio
        );
        Ok((fit::ratio(d, FACTOR), note))
    }

    /// Nothing enters the model.
    fn extension(
        &self,
        _: &Fit,
        _: &Evidence,
        _: &Config,
        _: &[u64],
    ) -> crate::error::Result<Vec<(String, f64)>> {
        Ok(Vec::new())
    }

    fn extend(&self, _: &mut Config, _: &[(String, f64)]) {}

    fn gauge(&self) -> Gauge {
        Gauge::Fit
    }

    fn units(&self, _: &Evidence) -> &'static str {
        "ln(UCS/BTS)"
    }
}
