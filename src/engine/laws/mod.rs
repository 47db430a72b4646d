//! The interaction laws, each a pure function of parameters, state and relative motion.
//!
//! - [`bond`]: the parallel bond of `*DEFINE_DE_BOND` (Potyondy & Cundall 2004 reading).
//! - [`contact`]: the linear spring, dashpot, Coulomb and rolling-resistance contact of
//!   `*CONTROL_DISCRETE_ELEMENT`, used between unbonded pairs and against the platens.

pub mod bond;
pub mod contact;

use crate::math::Vec3;

/// Relative motion of body B with respect to body A at their contact (or bond) point.
#[derive(Clone, Copy, Debug)]
pub struct Kinematics {
    /// Unit normal from A to B.
    pub n: Vec3,
    /// Relative translational velocity of B's material point over A's, at the contact point [m/s].
    pub v: Vec3,
    /// Relative angular velocity ω_B - ω_A [rad/s].
    pub w: Vec3,
    /// Rigid rotation of the pair about `n` in this step [rad]: the mean spin times dt.
    pub spin: f64,
    /// Time step [s].
    pub dt: f64,
}

/// Carries a stored in-plane vector (shear force, bending moment) along with the contact plane:
/// projection onto the new plane, then the rigid spin of the pair about `n`.
#[inline(always)]
pub fn follow_plane(v: Vec3, n: Vec3, spin: f64) -> Vec3 {
    let p = crate::math::into_plane(v, n);
    p + n.cross(&p) * spin
}
