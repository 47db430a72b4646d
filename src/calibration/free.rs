//! The free parameters of a calibration: which config key, within which bounds, on which
//! scale, and the defaults the campaign starts from.

use crate::io::config::Config;
use serde::{Deserialize, Serialize};

/// A parameter the calibration may change, addressed by its config key.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Key {
    /// `bond.pbn` [GPa].
    #[serde(rename = "bond.pbn")]
    Pbn,
    /// `bond.pbn_s` [MPa].
    #[serde(rename = "bond.pbn_s")]
    PbnS,
    /// `bond.pbs_s` [MPa].
    #[serde(rename = "bond.pbs_s")]
    PbsS,
    /// `bond.sfa`.
    #[serde(rename = "bond.sfa")]
    Sfa,
    /// `bond.maxgap` (study units).
    #[serde(rename = "bond.maxgap")]
    Maxgap,
    /// `bond.pbs`.
    #[serde(rename = "bond.pbs")]
    Pbs,
    /// `bond.bendsf`: BENDSF, the weight of the moment terms in the bond's failure.
    #[serde(rename = "bond.bendsf")]
    Bendsf,
    /// `contact.normk`.
    #[serde(rename = "contact.normk")]
    Normk,
    /// `bond.strengths`: PBN_S [MPa], with PBS_S moved in proportion (their ratio held).
    #[serde(rename = "bond.strengths")]
    Strengths,
    /// `platen.sfp`: the platen coupling's stiffness factor SFP (test system).
    #[serde(rename = "platen.sfp")]
    Sfp,
    /// `test_system.compliance_mm_per_kn`: the machine's series compliance (test system).
    #[serde(rename = "test_system.compliance_mm_per_kn")]
    Compliance,
}

impl Key {
    /// The config key.
    pub fn name(self) -> &'static str {
        match self {
            Key::Pbn => "bond.pbn",
            Key::PbnS => "bond.pbn_s",
            Key::PbsS => "bond.pbs_s",
            Key::Sfa => "bond.sfa",
            Key::Maxgap => "bond.maxgap",
            Key::Pbs => "bond.pbs",
            Key::Bendsf => "bond.bendsf",
            Key::Normk => "contact.normk",
            Key::Strengths => "bond.strengths",
            Key::Sfp => "platen.sfp",
            Key::Compliance => "test_system.compliance_mm_per_kn",
        }
    }

    /// The LS-DYNA field name.
    pub fn field(self) -> &'static str {
        match self {
            Key::Pbn => "PBN",
            Key::PbnS => "PBN_S",
            Key::PbsS => "PBS_S",
            Key::Sfa => "SFA",
            Key::Maxgap => "MAXGAP",
            Key::Pbs => "PBS",
            Key::Bendsf => "BENDSF",
            Key::Normk => "NORMK",
            Key::Strengths => "PBN_S (PBS_S / PBN_S held)",
            Key::Sfp => "SFP",
            Key::Compliance => "machine compliance (mm/kN)",
        }
    }

    /// Reads the value from a config.
    pub fn get(self, c: &Config) -> f64 {
        match self {
            Key::Pbn => c.bond.pbn,
            Key::PbnS => c.bond.pbn_s,
            Key::PbsS => c.bond.pbs_s,
            Key::Sfa => c.bond.sfa,
            Key::Maxgap => c.bond.maxgap,
            Key::Pbs => c.bond.pbs,
            Key::Bendsf => c.bond.bendsf,
            Key::Normk => c.contact.normk,
            Key::Strengths => c.bond.pbn_s,
            Key::Sfp => c.platen.sfp,
            Key::Compliance => c.test_system.compliance_mm_per_kn,
        }
    }

    /// Sets the value in a config.
    pub fn set(self, c: &mut Config, v: f64) {
        match self {
            Key::Pbn => c.bond.pbn = v,
            Key::PbnS => c.bond.pbn_s = v,
            Key::PbsS => c.bond.pbs_s = v,
            Key::Sfa => c.bond.sfa = v,
            Key::Maxgap => c.bond.maxgap = v,
            Key::Pbs => c.bond.pbs = v,
            Key::Bendsf => c.bond.bendsf = v,
            Key::Normk => c.contact.normk = v,
            Key::Strengths => {
                if c.bond.pbn_s > 0.0 {
                    c.bond.pbs_s *= v / c.bond.pbn_s;
                }
                c.bond.pbn_s = v;
            }
            Key::Sfp => c.platen.sfp = v,
            Key::Compliance => c.test_system.compliance_mm_per_kn = v,
        }
    }

    /// A parameter of the test system (platen coupling, machine), not of the rock's bonds.
    pub fn test_system(self) -> bool {
        matches!(self, Key::Sfp | Key::Compliance)
    }
}

/// How a parameter maps onto [0, 1].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Scale {
    /// Linear between the bounds.
    Linear,
    /// Logarithmic between the bounds (same sign, non-zero).
    Log,
}

/// A free parameter with its bounds.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FreeParam {
    /// Config key.
    pub key: Key,
    /// Lower bound (study units).
    pub min: f64,
    /// Upper bound (study units).
    pub max: f64,
    /// Scale (default: linear).
    #[serde(default = "linear")]
    pub scale: Scale,
}

fn linear() -> Scale {
    Scale::Linear
}

impl FreeParam {
    /// `key` free from `min` to `max`, searched on a log scale.
    pub fn log(key: Key, min: f64, max: f64) -> FreeParam {
        FreeParam {
            key,
            min,
            max,
            scale: Scale::Log,
        }
    }

    /// `key` free from `min` to `max`, searched on a linear scale.
    pub fn linear(key: Key, min: f64, max: f64) -> FreeParam {
        FreeParam {
            key,
            min,
            max,
            scale: Scale::Linear,
        }
    }

    /// Physical value of normalised coordinate `u` (clamped to [0, 1]).
    pub fn value(&self, u: f64) -> f64 {
        let u = u.clamp(0.0, 1.0);
        match self.scale {
            Scale::Linear => self.min + u * (self.max - self.min),
            Scale::Log => self.min * (self.max / self.min).powf(u),
        }
    }

    /// Normalised coordinate of `v` (not clamped).
    pub fn coord(&self, v: f64) -> f64 {
        match self.scale {
            Scale::Linear => (v - self.min) / (self.max - self.min),
            Scale::Log => (v / self.min).ln() / (self.max / self.min).ln(),
        }
    }
}

/// The normalised coordinates of the physical `values` of the parameters `free`, in order.
pub fn coords(free: &[FreeParam], values: &[f64]) -> Vec<f64> {
    free.iter().zip(values).map(|(f, &v)| f.coord(v)).collect()
}

/// The keys that carry the bond strengths.
pub const STRENGTHS: &[Key] = &[Key::PbnS, Key::PbsS, Key::Strengths];

/// PBS's bounds where Poisson's ratio is a target: from near 0, where the affine ν reaches
/// its 1/4, to 0.5, twice the study's 0.25.
pub const PBS_FREE: FreeParam = FreeParam {
    key: Key::Pbs,
    min: 0.02,
    max: 0.5,
    scale: Scale::Log,
};

/// BENDSF's bounds where the UCS is a target: from the manual's 1 down to a tenth. Like PFC's
/// moment-contribution factor, it weighs the bond's moments in its failure test, and it
/// moves the UCS more than the Brazilian strength (docs/calibration.md, "Why BENDSF").
pub const BENDSF_FREE: FreeParam = FreeParam {
    key: Key::Bendsf,
    min: 0.1,
    max: 1.0,
    scale: Scale::Log,
};

/// The five study parameters with bounds around the study's trials, and the platen coupling's
/// SFP as the test system's freedom (README documents them).
pub fn default_free() -> Vec<FreeParam> {
    vec![
        FreeParam::log(Key::Pbn, 5.0, 60.0),
        FreeParam::log(Key::PbnS, 1.0, 60.0),
        FreeParam::log(Key::PbsS, 1.0, 60.0),
        FreeParam::linear(Key::Sfa, 0.8, 1.6),
        FreeParam::linear(Key::Maxgap, -1.6, -0.05),
        FreeParam::log(Key::Sfp, 1.0, 8.0),
    ]
}
