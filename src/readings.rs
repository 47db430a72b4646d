//! The open readings of LS-DYNA's fields: where the manual leaves a field's meaning open, each
//! reading is a named variant, chosen in a config and read by the engine. The bottom layer:
//! `io::config` parses them, `model` and `engine` act on them.

use serde::{Deserialize, Serialize};

/// How the bond normal stiffness per area is derived from PBN (reference notes ../shared/reference/model.md Q2).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BondLength {
    /// k̄n = PBN / (r_A + r_B), Potyondy & Cundall 2004.
    Radii,
    /// k̄n = PBN / L0, the centre distance at bonding (Kratos).
    InitialLength,
}

/// What ALPHA means (reference notes ../shared/reference/model.md 1.3.6, Q3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BondDamping {
    /// Cundall local (non-viscous) damping on bonded particles: F_d = -ALPHA |F| sign(v).
    Local,
    /// A dashpot on each bond with critical ratio ALPHA.
    Dashpot,
}

/// How MAXGAP is read (reference notes ../shared/reference/model.md 1.2, Q1).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum GapRule {
    /// LS-DYNA's rule: MAXGAP > 0 is a ratio of min(r_A, r_B), MAXGAP < 0 an absolute gap in mm.
    Lsdyna,
    /// |MAXGAP| is always a ratio of min(r_A, r_B).
    Ratio,
    /// MAXGAP is not used: only pairs within LS-DYNA's default gap, 1e-4 min(r_A, r_B), bond.
    Touching,
}

/// How the bond radius R̄ is taken from the two particle radii (SFA is its multiplier).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BondRadius {
    /// R̄ = SFA min(r_A, r_B), Potyondy & Cundall 2004.
    Min,
    /// R̄ = SFA 2 r_A r_B / (r_A + r_B).
    Harmonic,
    /// R̄ = SFA (r_A + r_B) / 2.
    Mean,
}

/// Stiffness rule of the platen-rock contact.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PlatenStiffness {
    /// NORMK SFP (K_rock r series K_steel r): rock and steel bulk moduli in series.
    Steel,
    /// NORMK SFP K_rock r: from the DES material only (LS-DYNA ISOFT = 0).
    Des,
    /// NORMK SFP sqrt(K_rock K_steel) r: the geometric mean of both (LS-DYNA ISOFT = 1).
    Geometric,
    /// SFP 0.5 SOFSCL m / Δt²: "soft", from the sphere's mass and the time step (LS-DYNA
    /// ISOFT = 2, read as the soft-constraint penalty of `*CONTACT` SOFT = 1). Δt is
    /// TSSFAC 0.9 times the critical step of the bonded disc at the start, fixed for the run.
    Soft,
}

/// Which platens move.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Moving {
    /// The top platen at the test speed, the bottom one fixed: the study's setup.
    Top,
    /// A numerical device: both platens at half the speed toward each other. The disc's centre
    /// stays put, so local damping, which opposes absolute velocities, does not drag on the
    /// disc as a whole (README, "Platen balance").
    Both,
}

impl Moving {
    /// How far the disc centre sinks per unit of platen travel.
    pub fn sink(self) -> f64 {
        match self {
            Moving::Top => 0.5,
            Moving::Both => 0.0,
        }
    }
}
