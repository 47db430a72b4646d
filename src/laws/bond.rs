//! Parallel bond (`*DEFINE_DE_BOND`, BDFORM = 1), read as Potyondy & Cundall (2004).
//!
//! Geometry, with R̄ = SFA min(r_A, r_B): area Ā = π R̄², bending inertia Ī = π R̄⁴/4,
//! polar inertia J̄ = π R̄⁴/2. Stiffness per area k̄n = PBN / (r_A + r_B) (or PBN / L0),
//! k̄s = PBS k̄n; whole-bond stiffnesses K_n = k̄n Ā, K_s = k̄s Ā, K_b = k̄n Ī, K_t = k̄s J̄.
//!
//! Law (tension positive, n from A to B, motion of B relative to A):
//! F_n = K_n (L - L0) (absolute, drift-free); F_s += K_s ΔU_s; M_t += K_t Δθ_n; M_b += K_b Δθ_s,
//! with the stored shear force and bending moment carried along with the turning bond plane.
//! F_n n + F_s acts on A at the bond centre, its opposite on B; the moments act on A, their
//! opposite on B.
//!
//! Failure (every step): σ = F_n / Ā + β |M_b| R̄ / Ī ≥ PBN_S (tension), or
//! τ = |F_s| / Ā + β |M_t| R̄ / J̄ ≥ PBS_S (shear); β = BENDSF (0 when BENDSF = -1).
//! A broken bond is gone for good (model.md 1.3.4-1.3.5).

use super::follow_plane;
use crate::math::{Real, Vec3};
use serde::Serialize;

/// Constants of one bond, derived once at creation.
#[derive(Clone, Debug)]
pub struct Section {
    /// Bond radius R̄ [m].
    pub radius: Real,
    /// Area Ā [m²].
    pub area: Real,
    /// Bending second moment Ī [m⁴].
    pub inertia: Real,
    /// Polar moment J̄ [m⁴].
    pub polar: Real,
    /// Normal stiffness K_n [N/m].
    pub kn: Real,
    /// Shear stiffness K_s [N/m].
    pub ks: Real,
    /// Bending stiffness K_b [N m/rad].
    pub kb: Real,
    /// Twisting stiffness K_t [N m/rad].
    pub kt: Real,
    /// Tensile strength PBN_S [Pa]; `None` = unbreakable in tension.
    pub tensile: Option<Real>,
    /// Shear strength PBS_S [Pa]; `None` = unbreakable in shear.
    pub shear: Option<Real>,
    /// Weight β of the moment terms in the failure test.
    pub beta: Real,
    /// σ / PBN_S = a F_n + b |M_b|: (1 / (Ā PBN_S), β R̄ / (Ī PBN_S)); zeros if unbreakable.
    pub tension_ratio: [Real; 2],
    /// τ / PBS_S = a |F_s| + b |M_t|: (1 / (Ā PBS_S), β R̄ / (J̄ PBS_S)); zeros if unbreakable.
    pub shear_ratio: [Real; 2],
}

/// Forces carried by a bond (its state).
#[derive(Clone, Debug, Default)]
pub struct State {
    /// Shear force on A [N], in the bond plane.
    pub fs: Vec3,
    /// Bending moment on A [N m], in the bond plane.
    pub mb: Vec3,
    /// Twisting moment on A about n [N m].
    pub mt: Real,
}

/// How a bond failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// σ reached PBN_S.
    Tension,
    /// τ reached PBS_S.
    Shear,
}

/// Result of one update.
#[derive(Clone, Copy, Debug, Default)]
pub struct Response {
    /// Normal force, tension positive [N].
    pub fn_: Real,
    /// Force on i [N] (j receives the opposite).
    pub force: Vec3,
    /// Torque to add to i and torque to subtract from j [N m]: lever arm x force + moment.
    pub torque: [Vec3; 2],
    /// From the centre of i to the bond point [m].
    pub arm_i: Vec3,
    /// `Some(mode)` if the bond broke this step; forces and torques are then zero.
    pub broken: Option<Mode>,
}

impl Section {
    /// Fills the failure coefficients from the strengths; call after setting them.
    pub fn with_failure_coefficients(mut self) -> Section {
        self.tension_ratio = self.tensile.map_or([0.0; 2], |c| {
            [
                1.0 / (self.area * c),
                self.beta * self.radius / (self.inertia * c),
            ]
        });
        self.shear_ratio = self.shear.map_or([0.0; 2], |c| {
            [
                1.0 / (self.area * c),
                self.beta * self.radius / (self.polar * c),
            ]
        });
        self
    }

    /// Elastic energy stored in the bond [J].
    pub fn energy(&self, fn_: Real, s: &State) -> Real {
        0.5 * (fn_ * fn_ / self.kn
            + s.fs.norm_squared() / self.ks
            + s.mb.norm_squared() / self.kb
            + s.mt * s.mt / self.kt)
    }
}

/// What the step reads of one bond, packed together (the hot part of a bond).
#[derive(Clone, Copy, Debug)]
pub struct Core {
    /// First particle.
    pub i: u32,
    /// Second particle (`i < j`).
    pub j: u32,
    /// (r_i - r_j) / 2 [m]: the bond point sits at n (L/2 + offset) from the centre of i.
    pub offset: Real,
    /// Centre distance at creation [m].
    pub l0: Real,
    /// K_n [N/m], K_s [N/m], K_b [N m/rad], K_t [N m/rad].
    pub k: [Real; 4],
    /// Dashpot coefficients (normal, shear) [N s/m]; zero unless ALPHA is read as a dashpot.
    pub c: [Real; 2],
    /// Failure coefficients: σ/PBN_S = f0 F_n + f1 |M_b|, τ/PBS_S = f2 |F_s| + f3 |M_t|.
    pub fail: [Real; 4],
}

/// Positions and velocities of the two bonded particles.
#[derive(Clone, Copy, Debug)]
pub struct Ends {
    /// Centres of i and j [m].
    pub x: [Vec3; 2],
    /// Velocities of i and j [m/s].
    pub v: [Vec3; 2],
    /// Angular velocities of i and j [rad/s].
    pub w: [Vec3; 2],
}

/// Advances bond `c` with state `s` by one step of `dt` (velocities at mid-step).
#[inline(always)]
pub fn update(c: &Core, s: &mut State, e: &Ends, dt: Real) -> Response {
    let d = e.x[1] - e.x[0];
    let len2 = d.norm_squared();
    let inv = 1.0 / len2.sqrt();
    let len = len2 * inv;
    let n = d * inv;
    // Lever arms along n: arm_i = a_i n, arm_j = a_j n.
    let (a_i, a_j) = (0.5 * len + c.offset, c.offset - 0.5 * len);
    let v = (e.v[1] - e.v[0]) + (e.w[1] * a_j - e.w[0] * a_i).cross(&n);
    let w = e.w[1] - e.w[0];
    let spin = 0.5 * (e.w[0] + e.w[1]).dot(&n) * dt;
    let vn = v.dot(&n);
    let vs = v - n * vn;
    let wn = w.dot(&n);
    let ws = w - n * wn;
    s.fs = follow_plane(s.fs, n, spin) + vs * (c.k[1] * dt);
    s.mb = follow_plane(s.mb, n, spin) + ws * (c.k[2] * dt);
    s.mt += c.k[3] * wn * dt;
    let fn_ = c.k[0] * (len - c.l0);
    // σ/PBN_S = f0 F_n + f1 |M_b| >= 1, compared in squares: no square root while intact.
    let rest_t = 1.0 - c.fail[0] * fn_;
    let rest_s = 1.0 - c.fail[3] * s.mt.abs();
    let mb2 = c.fail[1] * c.fail[1] * s.mb.norm_squared();
    let fs2 = c.fail[2] * c.fail[2] * s.fs.norm_squared();
    let tension = rest_t <= 0.0 || mb2 >= rest_t * rest_t;
    let shear = rest_s <= 0.0 || fs2 >= rest_s * rest_s;
    if tension || shear {
        let sigma = c.fail[0] * fn_ + c.fail[1] * s.mb.norm();
        let tau = c.fail[2] * s.fs.norm() + c.fail[3] * s.mt.abs();
        *s = State::default();
        return Response {
            fn_: 0.0,
            force: Vec3::zeros(),
            torque: [Vec3::zeros(); 2],
            arm_i: n * a_i,
            broken: Some(if sigma >= tau {
                Mode::Tension
            } else {
                Mode::Shear
            }),
        };
    }
    let force = n * (fn_ + c.c[0] * vn) + s.fs + vs * c.c[1];
    let moment = s.mb + n * s.mt;
    let nf = n.cross(&force);
    Response {
        fn_,
        force,
        torque: [nf * a_i + moment, nf * a_j + moment],
        arm_i: n * a_i,
        broken: None,
    }
}
