//! The named causes of a model-lab mismatch: one type, [`Cause`], and per cause a file with its
//! [`Law`]: where its signature lives in the residuals, its fit, and how its extension enters
//! the model.

mod compliance;
mod coupling;
mod heterogeneity;
mod rate;
mod seating;
mod size;
mod ucs_bts_ratio;

use super::evidence::Evidence;
use super::fit::{Fit, SUPPORT};
use crate::error::Result;
use crate::io::config::Config;
use serde::{Serialize, Serializer};

/// A named cause.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cause {
    /// A toe: the platens close a gap before the specimen takes load (lab side, ≥ 0).
    Seating,
    /// A series spring in the lab's machine (lab side, ≥ 0).
    Compliance,
    /// The model's own platen coupling softer than the lab's (model side).
    Coupling,
    /// Specimen-to-specimen strength scatter beyond the model's packing scatter.
    Heterogeneity,
    /// A strength trend with the disc diameter.
    Size,
    /// A strength trend with the loading rate.
    Rate,
    /// A UCS/BTS ratio the parallel-bond model misses.
    UcsBtsRatio,
}

impl Cause {
    /// Every cause, in the report's order.
    pub const ALL: [Cause; 7] = [
        Cause::Seating,
        Cause::Compliance,
        Cause::Coupling,
        Cause::Heterogeneity,
        Cause::Size,
        Cause::Rate,
        Cause::UcsBtsRatio,
    ];

    /// The name used in files, reports and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Cause::Seating => "seating",
            Cause::Compliance => "compliance",
            Cause::Coupling => "coupling",
            Cause::Heterogeneity => "heterogeneity",
            Cause::Size => "size",
            Cause::Rate => "rate",
            Cause::UcsBtsRatio => "ucs_bts_ratio",
        }
    }

    /// Parses a name.
    pub fn parse(s: &str) -> Option<Cause> {
        Cause::ALL.into_iter().find(|c| c.name() == s)
    }

    /// What the cause does.
    pub(crate) fn law(self) -> &'static dyn Law {
        match self {
            Cause::Seating => &seating::Seating,
            Cause::Compliance => &compliance::Compliance,
            Cause::Coupling => &coupling::Coupling,
            Cause::Heterogeneity => &heterogeneity::Heterogeneity,
            Cause::Size => &size::Size,
            Cause::Rate => &rate::Rate,
            Cause::UcsBtsRatio => &ucs_bts_ratio::UcsBtsRatio,
        }
    }

    /// The cause tested on `ev`.
    pub(crate) fn test(self, ev: &Evidence) -> Finding {
        match self.law().test(ev) {
            Ok((fit, mut note)) => {
                let status = match (fit.delta_aic < SUPPORT, fit.holds_out()) {
                    (true, true) => Status::Supported,
                    (true, false) => Status::InSampleOnly,
                    _ => Status::Rejected,
                };
                match &fit.held_out {
                    Some(h) => note += &format!(
                        "; held out (leave-one-out over {}): deviance gain {:+.2} ± {:.2} a specimen, RMS {:.4} → {:.4}",
                        h.n, h.gain, h.se, h.rms_before, h.rms_after
                    ),
                    None => note += "; too few values to hold any out",
                }
                if status == Status::InSampleOnly {
                    note += ": fits in-sample only, not named";
                }
                Finding {
                    cause: self,
                    score: Some(fit.delta_aic),
                    status,
                    fit: Some(fit),
                    note,
                }
            }
            Err(why) => Finding {
                cause: self,
                score: None,
                status: Status::Untestable,
                fit: None,
                note: why,
            },
        }
    }
}

impl Serialize for Cause {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

/// Whether a cause is borne out.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Status {
    /// Its extension beats the noise floor and the lab's scatter, pays for its parameters
    /// (ΔAIC < `fit::SUPPORT`, −5), and predicts held-out specimens better.
    Supported,
    /// Tested; the extension does not pay.
    Rejected,
    /// Its extension pays in-sample but does not predict held-out specimens better: never
    /// named.
    InSampleOnly,
    /// The dataset cannot show it.
    Untestable,
}

/// One cause tested.
#[derive(Clone, Debug, Serialize)]
pub struct Finding {
    /// The cause.
    pub cause: Cause,
    /// ΔAIC of its extension (`None` when untestable).
    pub score: Option<f64>,
    /// Supported, rejected or untestable.
    pub status: Status,
    /// The fit, when tested.
    pub fit: Option<Fit>,
    /// What the data showed, or why it cannot be tested.
    pub note: String,
}

/// How the gain of a cause's extension is measured.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Gauge {
    /// From the fit: the model has no such extension to rerun.
    Fit,
    /// The same runs read through the fitted test system: it changes what is read, not the
    /// dynamics.
    ReadThrough,
    /// The specimens rerun with the extension.
    Rerun,
}

impl Gauge {
    /// How the report says it.
    pub fn label(self) -> &'static str {
        match self {
            Gauge::Fit => "fit",
            Gauge::ReadThrough => "the same runs read through the fitted test system",
            Gauge::Rerun => "rerun",
        }
    }
}

/// What a cause does.
pub(crate) trait Law: Sync {
    /// Its fit to the residuals its signature lives in, and what the data showed; or why the
    /// data cannot show it.
    fn test(&self, ev: &Evidence) -> std::result::Result<(Fit, String), String>;

    /// The extension's parameters from `fit`; `base` and `seeds` for a cause that must probe
    /// the model to turn its fit into a parameter.
    fn extension(
        &self,
        fit: &Fit,
        _ev: &Evidence,
        _base: &Config,
        _seeds: &[u64],
    ) -> Result<Vec<(String, f64)>> {
        Ok(fit.params.clone())
    }

    /// The extension's parameters per disc, where each carrier has its own (a seating read
    /// per record); empty: `extension` for every disc, or for the carriers.
    fn per_disc(&self, _fit: &Fit, _ev: &Evidence) -> Vec<(usize, Vec<(String, f64)>)> {
        Vec::new()
    }

    /// Writes the extension's `params` into `c`.
    fn extend(&self, c: &mut Config, params: &[(String, f64)]);

    /// The extension moves the model's stiffness and with it the strength that the base
    /// calibration set: its reruns re-set the free bond strengths to the specimens'.
    fn moves_strength(&self) -> bool {
        false
    }

    /// How the gain is measured.
    fn gauge(&self) -> Gauge {
        Gauge::Rerun
    }

    /// Units of its residuals on `ev`.
    fn units(&self, ev: &Evidence) -> &'static str;

    /// A second extension after the first rerun, from the evidence of the base (`before`) and
    /// of the first rerun (`after`); `None`: the first stands.
    fn second(
        &self,
        _before: (&Config, &Evidence),
        _after: (&Config, &Evidence),
    ) -> Option<Vec<(String, f64)>> {
        None
    }

    /// How closely the runs of `config` with the extension, read as `ev`, pin its size;
    /// `None`: the law cannot tell.
    fn resolution(&self, _run: (&Config, &Evidence)) -> Option<super::Resolution> {
        None
    }
}

/// The value of parameter `key` in `params`.
fn param(params: &[(String, f64)], key: &str) -> Option<f64> {
    params.iter().find(|p| p.0 == key).map(|p| p.1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_cause_parses_back_from_its_name() {
        for c in Cause::ALL {
            assert_eq!(Cause::parse(c.name()), Some(c));
        }
        assert_eq!(Cause::parse("none"), None);
    }

    #[test]
    fn a_fitted_test_system_adds_to_the_one_the_base_runs_already_read_through() {
        let mut c = crate::calibration::job::trial3().unwrap();
        c.test_system.compliance_mm_per_kn = 0.01;
        c.test_system.closure_mm = 0.1;
        c.test_system.closure_kn = 2.0;
        let fit = |k: &str, v: f64| vec![(k.to_string(), v)];
        Cause::Compliance
            .law()
            .extend(&mut c, &fit(compliance::COMPLIANCE, 0.02));
        assert!((c.test_system.compliance_mm_per_kn - 0.03).abs() < 1e-12);
        assert_eq!(
            c.test_system.closure_mm, 0.1,
            "compliance leaves the closure alone"
        );
        let seat = [
            (seating::CLOSURE.to_string(), 0.2),
            (seating::CLOSING_FORCE.to_string(), 1.5),
        ];
        Cause::Seating.law().extend(&mut c, &seat);
        assert!((c.test_system.closure_mm - 0.3).abs() < 1e-12);
        assert_eq!(c.test_system.closure_kn, 1.5);
        Cause::Coupling
            .law()
            .extend(&mut c, &fit(coupling::SFP, 2.5));
        assert_eq!(c.platen.sfp, 2.5);
    }
}
