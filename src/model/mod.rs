//! The validated simulation parameters in SI, built once from a checked config by
//! `io::config` (`Model::from_config`): the engine never sees a config unit.

use crate::math::{Real, KN, MM};
use crate::readings::{BondDamping, BondLength, BondRadius, GapRule, Moving, PlatenStiffness};

/// Validated simulation parameters, SI units.
#[derive(Clone, Debug)]
pub struct Model {
    /// Packing seed.
    pub seed: u64,
    /// Disc radius [m].
    pub disc_radius: Real,
    /// Disc thickness [m].
    pub thickness: Real,
    /// Height of the compression cylinder [m] (its diameter is the disc's).
    pub ucs_height: Real,
    /// Particle radius range [m].
    pub r_min: Real,
    /// Particle radius range [m].
    pub r_max: Real,
    /// Target solid fraction.
    pub packing_density: Real,
    /// Weak layers, if any.
    pub layers: Option<Layers>,
    /// Particle density [kg/m3].
    pub density: Real,
    /// Bulk modulus of the DES material [Pa], K = E / (3 (1 - 2 nu)).
    pub bulk_modulus: Real,
    /// Bond parameters.
    pub bond: BondParams,
    /// Contact parameters.
    pub contact: ContactParams,
    /// Platen parameters.
    pub platen: PlatenParams,
    /// Protocol.
    pub loading: LoadingParams,
    /// The lab's test system, added to the platen travel of a reading.
    pub test_system: TestSystem,
    /// Safety factor on the critical time step.
    pub dt_safety: Real,
    /// Verlet skin [m].
    pub skin: Real,
    /// Rotational inertia scaling factor.
    pub inertia_scale: Real,
}

/// Weak layers in SI.
#[derive(Clone, Debug)]
pub struct Layers {
    /// Angle of the planes to the loading axis [rad].
    pub angle: Real,
    /// Plane spacing [m].
    pub spacing: Real,
    /// Strength factor.
    pub strength_factor: Real,
}

/// Bond parameters in SI.
#[derive(Clone, Debug)]
pub struct BondParams {
    /// PBN [Pa].
    pub pbn: Real,
    /// PBS, k̄s / k̄n.
    pub pbs: Real,
    /// PBN_S [Pa]; `None` = unbreakable in tension.
    pub tensile_strength: Option<Real>,
    /// PBS_S [Pa]; `None` = unbreakable in shear.
    pub shear_strength: Option<Real>,
    /// SFA.
    pub sfa: Real,
    /// ALPHA.
    pub alpha: Real,
    /// Reading of ALPHA.
    pub damping: BondDamping,
    /// Weight β of the moment terms in the failure criteria (BENDSF; 0 when BENDSF = -1).
    pub moment_weight: Real,
    /// MAXGAP as given (study units).
    pub maxgap: Real,
    /// MAXGAP reading.
    pub gap_rule: GapRule,
    /// Base length of k̄n.
    pub length: BondLength,
    /// Base of R̄.
    pub radius_rule: BondRadius,
    /// Most bonds per particle (`None` = no cap).
    pub max_bonds: Option<usize>,
    /// Scatter of the per-bond strength factor (IDIST).
    pub scatter: Scatter,
}

/// IDIST: how each bond's strength factor is drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Scatter {
    /// IDIST 0: every bond the same.
    None,
    /// IDIST 1: Gaussian of mean 1 and this coefficient of variation, cut below 0.05.
    Gaussian(Real),
    /// IDIST 2: Weibull of scale 1 and this shape.
    Weibull(Real),
}

/// The seating and compliance of the lab's test system in SI.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TestSystem {
    /// Seating closure u_c [m].
    pub closure: Real,
    /// Force over which it closes F_c [N].
    pub closure_force: Real,
    /// Series compliance 1 / k_m [m/N].
    pub compliance: Real,
    /// Plateau travel [m]: the stroke travels this far at a held pre-load before the ramp.
    pub plateau: Real,
    /// The pre-load it is held at [N].
    pub plateau_force: Real,
}

impl TestSystem {
    /// The displacement the lab would read at platen travel `travel` [m] under force `f` [N].
    pub fn reading(&self, travel: Real, f: Real) -> Real {
        let f = f.max(0.0);
        let seat = if self.closure > 0.0 {
            self.closure * (1.0 - (-f / self.closure_force).exp())
        } else {
            0.0
        };
        let held = if self.plateau > 0.0 && f >= self.plateau_force {
            self.plateau
        } else {
            0.0
        };
        travel + seat + held + self.compliance * f
    }

    /// A rising curve (displacement mm, force kN) as the lab reads it: every point through
    /// [`reading`](Self::reading), with the plateau drawn where the curve crosses its pre-load
    /// (the travel at the held force, both ends of it).
    pub fn read_curve(&self, curve: &[(Real, Real)]) -> Vec<(Real, Real)> {
        let unheld = TestSystem {
            plateau: 0.0,
            ..*self
        };
        let read = |ts: &TestSystem, u: Real, f: Real| ts.reading(u * MM, f * KN) / MM;
        let f0 = self.plateau_force / KN;
        let mut out = Vec::with_capacity(curve.len() + 2);
        for (k, &(u, f)) in curve.iter().enumerate() {
            if self.plateau > 0.0 && k > 0 && curve[k - 1].1 < f0 && f >= f0 {
                let (ua, fa) = curve[k - 1];
                let at = ua + (f0 - fa) / (f - fa) * (u - ua);
                out.push((read(&unheld, at, f0), f0));
                out.push((read(self, at, f0), f0));
            }
            out.push((read(self, u, f), f));
        }
        out
    }
}

impl BondParams {
    /// Largest surface gap [m] that still gets a bond between radii `ra`, `rb` [m].
    pub fn gap_limit(&self, ra: Real, rb: Real) -> Real {
        let r = ra.min(rb);
        match self.gap_rule {
            GapRule::Lsdyna if self.maxgap < 0.0 => -self.maxgap * MM,
            GapRule::Touching => TOUCHING * r,
            _ => self.maxgap.abs() * r,
        }
    }

    /// Bond radius R̄ [m] between radii `ra`, `rb` [m].
    pub fn radius(&self, ra: Real, rb: Real) -> Real {
        self.sfa
            * match self.radius_rule {
                BondRadius::Min => ra.min(rb),
                BondRadius::Harmonic => 2.0 * ra * rb / (ra + rb),
                BondRadius::Mean => 0.5 * (ra + rb),
            }
    }
}

/// LS-DYNA's default MAXGAP, a ratio of the smaller radius: pairs this close count as touching.
pub const TOUCHING: Real = 1e-4;

/// Largest specimen built, in particles (about 2.5 GB; the largest benchmark is 68 000).
pub const MAX_PARTICLES: Real = 5e5;

/// Contact parameters in SI.
#[derive(Clone, Debug)]
pub struct ContactParams {
    /// NDAMP.
    pub ndamp: Real,
    /// TDAMP.
    pub tdamp: Real,
    /// FRIC.
    pub fric: Real,
    /// FRICR.
    pub fricr: Real,
    /// NORMK.
    pub normk: Real,
    /// SHEARK.
    pub sheark: Real,
    /// PARALLEL = 1: contact force between bonded pairs as well.
    pub parallel: bool,
    /// IGNORE = 1: initial overlaps exert no force.
    pub ignore: bool,
    /// Particle rotations are integrated (FRIC != 0).
    pub rotation: bool,
}

/// Platen parameters in SI.
#[derive(Clone, Debug)]
pub struct PlatenParams {
    /// Bulk modulus of the platen [Pa].
    pub bulk_modulus: Real,
    /// Friction.
    pub fric: Real,
    /// Rolling friction.
    pub fricr: Real,
    /// Normal damping ratio.
    pub damp: Real,
    /// SFP.
    pub sfp: Real,
    /// Stiffness rule.
    pub stiffness: PlatenStiffness,
    /// SOFSCL of the soft rule.
    pub sofscl: Real,
}

/// Protocol in SI.
#[derive(Clone, Debug)]
pub struct LoadingParams {
    /// Platen speed [m/s].
    pub velocity: Real,
    /// Platen speed on the elastic branch [m/s], at least `velocity`.
    pub elastic_velocity: Real,
    /// Bond failure ratio at which the elastic branch ends.
    pub slow_at: Real,
    /// Which platens move.
    pub moving: Moving,
    /// Ramp length [m].
    pub ramp: Real,
    /// Post-peak stop fraction.
    pub stop_fraction: Real,
    /// Largest platen travel [m].
    pub max_displacement: Real,
    /// Load until a crack has run through.
    pub until_split: bool,
    /// Travel between samples [m].
    pub sample: Real,
    /// Travel past the through-crack before stopping [m].
    pub post_split: Real,
}

impl Model {
    /// Contact normal stiffness between radii `ra`, `rb` [N/m]: NORMK (K r_A series K r_B).
    pub fn contact_kn(&self, ra: Real, rb: Real) -> Real {
        self.contact.normk * crate::math::series(self.bulk_modulus * ra, self.bulk_modulus * rb)
    }

    /// Platen normal stiffness against a particle of radius `r` and mass `m` [N/m]; `step` is
    /// the reference time step [s] of the soft rule, read by no other.
    pub fn platen_kn(&self, r: Real, m: Real, step: Real) -> Real {
        let rock = self.bulk_modulus * r;
        let base = match self.platen.stiffness {
            PlatenStiffness::Steel => {
                self.contact.normk * crate::math::series(rock, self.platen.bulk_modulus * r)
            }
            PlatenStiffness::Des => self.contact.normk * rock,
            PlatenStiffness::Geometric => {
                self.contact.normk * (rock * self.platen.bulk_modulus * r).sqrt()
            }
            PlatenStiffness::Soft => 0.5 * self.platen.sofscl * m / (step * step),
        };
        self.platen.sfp * base
    }

    /// Disc diameter [m].
    pub fn diameter(&self) -> Real {
        2.0 * self.disc_radius
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_plateau_adds_its_travel_from_its_held_force_on_and_is_drawn_flat() {
        let ts = TestSystem {
            compliance: 0.01 * MM / KN,
            plateau: 0.5 * MM,
            plateau_force: 2.0 * KN,
            ..Default::default()
        };
        // Below the held force: the travel and the spring; at and above: the plateau too.
        assert!((ts.reading(0.1 * MM, 1.0 * KN) / MM - 0.11).abs() < 1e-12);
        assert!((ts.reading(0.2 * MM, 3.0 * KN) / MM - 0.73).abs() < 1e-12);
        let c = ts.read_curve(&[(0.0, 0.0), (0.1, 1.0), (0.3, 3.0)]);
        // The crossing of 2 kN at 0.2 mm travel, drawn at both ends of the plateau.
        assert_eq!(c.len(), 5);
        assert!((c[2].0 - 0.22).abs() < 1e-12 && c[2].1 == 2.0, "{c:?}");
        assert!((c[3].0 - 0.72).abs() < 1e-12 && c[3].1 == 2.0, "{c:?}");
        assert!((c[4].0 - 0.83).abs() < 1e-12, "{c:?}");
    }
}
