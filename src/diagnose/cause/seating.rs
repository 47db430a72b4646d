//! Seating: the stroke travels before the specimen takes the load, at a pre-load the machine
//! holds (a plateau) or while the contact closes (a gradual toe). Its signature is the travel
//! from the record's start to where its ramp meets the pre-load, lab minus the model's curve
//! read the same way: common to the specimens, or carried by some of them (a mixture). A
//! lab-side term, ≥ 0, read per specimen: each carrier's own travel, at its own pre-load for a
//! plateau or over its own closing force for a toe.

use super::{param, Gauge, Law};
use crate::diagnose::evidence::Evidence;
use crate::diagnose::fit::{self, Fit, Model, Shape};
use crate::io::config::Config;
use crate::math::mean_sd;
use crate::record::Seating as Kind;

/// The closure of a gradual seating [mm].
pub(super) const CLOSURE: &str = "test_system.closure_mm";
/// The force over which it closes [kN].
pub(super) const CLOSING_FORCE: &str = "test_system.closure_kn";
/// The travel of a plateau [mm].
pub(super) const PLATEAU: &str = "test_system.plateau_mm";
/// The pre-load it is held at [kN].
pub(super) const PLATEAU_FORCE: &str = "test_system.plateau_kn";
/// The seating travel of the fit, before it is told a plateau or a closure [mm].
const TRAVEL: &str = "seating_travel_mm";

pub(super) struct Seating;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(0.0)
}

/// The test-system terms of a seating of `travel` mm read off a record with pre-load `f0`
/// and closing force `fc` [kN], of `kind`. A closure u_c (1 − e^(−F/F_c)) has closed all but
/// e^(−F0/F_c) of itself by the record's pre-load, so u_c is its travel over what is left;
/// where that is more than twice the travel (a toe that closes fast above a high pre-load),
/// it is read as a plateau at the pre-load instead.
fn terms(kind: Kind, travel: f64, f0: f64, fc: f64) -> Vec<(String, f64)> {
    let fc = fc - f0;
    match kind {
        Kind::Gradual if fc > 0.0 && f0 / fc < std::f64::consts::LN_2 => vec![
            (CLOSURE.into(), (travel * (f0 / fc).exp()).min(10.0)),
            (CLOSING_FORCE.into(), fc),
        ],
        _ => vec![
            (PLATEAU.into(), travel.min(10.0)),
            (PLATEAU_FORCE.into(), f0),
        ],
    }
}

impl Law for Seating {
    fn test(&self, ev: &Evidence) -> Result<(Fit, String), String> {
        let c = &ev.curves;
        if c.seating.is_empty() {
            return Err(
                "no record whose start can be read: a seating lives in a record's start".into(),
            );
        }
        let n = c.seating.len();
        let zero = Model::scattered(Shape::Zero);
        let common = fit::compare(
            &c.seating,
            zero,
            Model::scattered(Shape::Level { signed: false }),
            &[TRAVEL],
        );
        // Some specimens seated and the rest not: the mixture, charged its share besides.
        let mixed = (n >= 3)
            .then(|| {
                fit::compare(
                    &c.seating,
                    zero,
                    Model::scattered(Shape::Mixture),
                    &[TRAVEL],
                )
            })
            .filter(|m| {
                m.delta_aic < common.delta_aic
                    && m.carriers
                        .as_ref()
                        .is_some_and(|k| !k.is_empty() && k.len() < n)
            });
        let mut f = match mixed {
            Some(mut m) => {
                m.carriers = m
                    .carriers
                    .map(|k| k.iter().map(|&i| c.seating_discs[i]).collect());
                m
            }
            None => common,
        };
        // The force of the carriers' seating: their pre-load for a plateau, their closing force
        // for a toe; the kind most of them show.
        let carriers: Vec<usize> = f.carriers.clone().unwrap_or(c.seating_discs.clone());
        let labs: Vec<_> = carriers
            .iter()
            .filter_map(|&i| c.readings[i].as_ref().map(|r| &r.lab))
            .collect();
        let plateaus = labs.iter().filter(|r| r.seating == Kind::Plateau).count();
        let gradual = labs.iter().filter(|r| r.seating == Kind::Gradual).count();
        let kind = if gradual > plateaus {
            Kind::Gradual
        } else {
            Kind::Plateau
        };
        let f0 = median(labs.iter().map(|r| r.preload_kn).collect());
        let fc = median(labs.iter().map(|r| r.closing_kn).collect());
        let travel = f.params[0].1;
        f.params = std::iter::once((TRAVEL.to_string(), travel))
            .chain(terms(kind, travel, f0, fc))
            .collect();
        let (noise, _) = mean_sd(&c.seating.iter().map(|p| p.var.sqrt()).collect::<Vec<_>>());
        let mut note = format!(
            "travel from each record's start to where its ramp meets its pre-load, lab minus model, on {n} records: RMS {:.3} mm beside a noise of {noise:.3} mm and a lab scatter of {:.3} mm",
            f.rms_before, f.scatter.0
        );
        if let Some(k) = &f.carriers {
            note += &format!(
                "; carried by {} of the {n} ({plateaus} plateaus, {gradual} gradual)",
                k.len()
            );
        }
        Ok((f, note))
    }

    /// Each carrier's own seating: its residual travel, read as the plateau or the closure its
    /// record shows, at its own force. Without carriers, every record with the common travel.
    fn per_disc(&self, fit: &Fit, ev: &Evidence) -> Vec<(usize, Vec<(String, f64)>)> {
        let c = &ev.curves;
        let common = param(&fit.params, TRAVEL).unwrap_or(0.0);
        c.seating_discs
            .iter()
            .enumerate()
            .filter_map(|(j, &i)| {
                let own = match &fit.carriers {
                    Some(k) if !k.contains(&i) => return None,
                    Some(_) => *fit.effects.get(j)?,
                    None => common,
                };
                let lab = &c.readings[i].as_ref()?.lab;
                let kind = match lab.seating {
                    Kind::None => Kind::Plateau,
                    k => k,
                };
                Some((i, terms(kind, own.max(0.0), lab.preload_kn, lab.closing_kn)))
            })
            .collect()
    }

    /// The test-system terms, without the travel they were read from.
    fn extension(
        &self,
        fit: &Fit,
        _: &Evidence,
        _: &Config,
        _: &[u64],
    ) -> crate::error::Result<Vec<(String, f64)>> {
        Ok(fit
            .params
            .iter()
            .filter(|p| p.0 != TRAVEL)
            .cloned()
            .collect())
    }

    /// Fitted to the residual on top of the base's own test system, so the travel adds to it.
    fn extend(&self, c: &mut Config, params: &[(String, f64)]) {
        let ts = &mut c.test_system;
        if let Some(u) = param(params, CLOSURE) {
            ts.closure_mm += u;
            ts.closure_kn = param(params, CLOSING_FORCE).unwrap_or(1.0);
        }
        if let Some(u) = param(params, PLATEAU) {
            ts.plateau_mm += u;
            ts.plateau_kn = param(params, PLATEAU_FORCE).unwrap_or(0.0);
        }
    }

    fn gauge(&self) -> Gauge {
        Gauge::ReadThrough
    }

    fn units(&self, _: &Evidence) -> &'static str {
        "mm"
    }
}
