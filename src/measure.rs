//! What the lab tests measure, by name: the keys that targets, run summaries, scores and
//! reports share, in the lab's units, and the failure modes a Brazilian disc is read in. The
//! bottom layer's vocabulary: lab files, protocols and calibration all speak it.

use serde::{Deserialize, Serialize};

/// The study's failure modes (Basu et al. 2013), plus `none`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FailureMode {
    /// No crack ran through the disc.
    None,
    /// One extensional crack along the loaded diameter.
    Central,
    /// The main crack is offset, curved or inclined.
    NonCentral,
    /// A central crack plus failure along weak layers.
    CentralLayerActivation,
    /// A central crack plus further cracks.
    CentralMultiple,
}

impl FailureMode {
    /// The kebab-case label used in files and on the command line.
    pub fn label(self) -> &'static str {
        match self {
            FailureMode::None => "none",
            FailureMode::Central => "central",
            FailureMode::NonCentral => "non-central",
            FailureMode::CentralLayerActivation => "central-layer-activation",
            FailureMode::CentralMultiple => "central-multiple",
        }
    }

    /// Parses a label.
    pub fn parse(s: &str) -> Option<FailureMode> {
        [
            FailureMode::None,
            FailureMode::Central,
            FailureMode::NonCentral,
            FailureMode::CentralLayerActivation,
            FailureMode::CentralMultiple,
        ]
        .into_iter()
        .find(|m| m.label() == s)
    }

    /// The most frequent of `modes` (ties go to the label first in alphabetical order).
    pub fn most_frequent(modes: impl IntoIterator<Item = FailureMode>) -> Option<FailureMode> {
        let modes: Vec<FailureMode> = modes.into_iter().collect();
        let count = |m: &FailureMode| modes.iter().filter(|x| *x == m).count();
        // `min_by` keeps the first of equals, so the larger count wins, then the earlier label.
        modes
            .iter()
            .min_by(|a, b| count(b).cmp(&count(a)).then(a.label().cmp(b.label())))
            .copied()
    }

    /// True where `self` is seen on more of `modes` than any other mode: the met rule's test
    /// of a target mode, which a tie does not pass (whichever label [`most_frequent`] gives it).
    ///
    /// [`most_frequent`]: FailureMode::most_frequent
    pub fn leads(self, modes: impl IntoIterator<Item = FailureMode>) -> bool {
        let modes: Vec<FailureMode> = modes.into_iter().collect();
        let count = |m: FailureMode| modes.iter().filter(|x| **x == m).count();
        let own = count(self);
        own > 0 && modes.iter().all(|&m| m == self || count(m) < own)
    }

    /// True for the modes with a central crack.
    pub fn is_central(self) -> bool {
        matches!(
            self,
            FailureMode::Central
                | FailureMode::CentralMultiple
                | FailureMode::CentralLayerActivation
        )
    }
}

/// A lab test the simulator can run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Test {
    /// Brazilian (indirect tensile) disc test.
    Brazil,
    /// Unconfined compression of a cylinder.
    Ucs,
}

/// A scalar result of a lab test.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum Measure {
    /// Brazilian tensile strength 2P/(π D t) [MPa].
    #[serde(rename = "tensile_strength_mpa")]
    TensileStrength,
    /// Platen displacement at the Brazilian peak [mm].
    #[serde(rename = "peak_displacement_mm")]
    PeakDisplacement,
    /// The Brazilian record's ramp stiffness per unit thickness, k / t [kN/mm per mm = GPa]:
    /// the slope over 45-75 % of its peak force (`record::peak_ramp`), which a disc's
    /// thickness scales and its diameter, to first order, does not.
    #[serde(rename = "ramp_modulus_gpa")]
    RampModulus,
    /// The Brazilian record's displacement at peak along its ramp: from where the ramp line
    /// over 45-75 % of its peak force meets zero force (`record::along_ramp`) [mm]. What comes
    /// before the ramp (a held pre-load's travel, a toe, a late zero) is left out.
    #[serde(rename = "ramp_peak_displacement_mm")]
    RampPeakDisplacement,
    /// Tangent Young's modulus at 50 % of the compressive peak [GPa].
    #[serde(rename = "youngs_modulus_gpa")]
    YoungsModulus,
    /// Poisson's ratio over the same window.
    #[serde(rename = "poisson_ratio")]
    PoissonRatio,
    /// Uniaxial compressive strength [MPa].
    #[serde(rename = "ucs_mpa")]
    Ucs,
}

impl Measure {
    /// Every measure, Brazilian first.
    pub const ALL: [Measure; 7] = [
        Measure::TensileStrength,
        Measure::PeakDisplacement,
        Measure::RampModulus,
        Measure::RampPeakDisplacement,
        Measure::YoungsModulus,
        Measure::PoissonRatio,
        Measure::Ucs,
    ];

    /// The key in datasets, summaries and JSON.
    pub fn name(self) -> &'static str {
        match self {
            Measure::TensileStrength => "tensile_strength_mpa",
            Measure::PeakDisplacement => "peak_displacement_mm",
            Measure::RampModulus => "ramp_modulus_gpa",
            Measure::RampPeakDisplacement => "ramp_peak_displacement_mm",
            Measure::YoungsModulus => "youngs_modulus_gpa",
            Measure::PoissonRatio => "poisson_ratio",
            Measure::Ucs => "ucs_mpa",
        }
    }

    /// The measure named `s`, if any.
    pub fn parse(s: &str) -> Option<Measure> {
        Measure::ALL.into_iter().find(|m| m.name() == s)
    }

    /// Words for reports.
    pub fn label(self) -> &'static str {
        match self {
            Measure::TensileStrength => "tensile strength",
            Measure::PeakDisplacement => "displacement at peak",
            Measure::RampModulus => "ramp stiffness / thickness",
            Measure::RampPeakDisplacement => "displacement at peak along the ramp",
            Measure::YoungsModulus => "Young's modulus",
            Measure::PoissonRatio => "Poisson's ratio",
            Measure::Ucs => "UCS",
        }
    }

    /// Unit, as the lab gives it ("" for a ratio).
    pub fn unit(self) -> &'static str {
        match self {
            Measure::TensileStrength | Measure::Ucs => "MPa",
            Measure::PeakDisplacement | Measure::RampPeakDisplacement => "mm",
            Measure::YoungsModulus | Measure::RampModulus => "GPa",
            Measure::PoissonRatio => "",
        }
    }

    /// Decimals shown in reports.
    pub fn digits(self) -> usize {
        match self {
            Measure::PeakDisplacement | Measure::RampPeakDisplacement | Measure::PoissonRatio => 3,
            _ => 2,
        }
    }

    /// The test that measures it.
    pub fn test(self) -> Test {
        match self {
            Measure::TensileStrength
            | Measure::PeakDisplacement
            | Measure::RampModulus
            | Measure::RampPeakDisplacement => Test::Brazil,
            _ => Test::Ucs,
        }
    }

    /// `x` with its unit, at the report precision.
    pub fn show(self, x: f64) -> String {
        let u = self.unit();
        let sep = if u.is_empty() { "" } else { " " };
        format!("{x:.*}{sep}{u}", self.digits())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_parse_back_and_serde_agrees() {
        for m in Measure::ALL {
            assert_eq!(Measure::parse(m.name()), Some(m));
            assert_eq!(
                serde_json::to_string(&m).unwrap(),
                format!("\"{}\"", m.name())
            );
        }
        assert_eq!(Measure::parse("tensile_strength"), None);
        assert_eq!(Measure::Ucs.show(87.956), "87.96 MPa");
        assert_eq!(Measure::PoissonRatio.show(0.25), "0.250");
    }
}
