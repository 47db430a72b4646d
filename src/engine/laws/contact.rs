//! Linear DES contact of `*CONTROL_DISCRETE_ELEMENT` (reference notes ../shared/reference/model.md 1.4), for unbonded or broken
//! pairs and for the platens.
//!
//! With overlap δ > 0, n from A to B and the motion of B relative to A:
//! F_n = max(0, k_n δ - c_n v_n), c_n = 2 NDAMP sqrt(m* k_n), k_n = NORMK (K r_A series K r_B);
//! F_t += k_t Δu_t (carried with the contact plane), k_t = SHEARK k_n, capped at FRIC F_n
//! (Coulomb slip, no dashpot while sliding), plus c_t v_t with c_t = 2 TDAMP sqrt(m* k_t);
//! rolling resistance M_r += k_r Δθ_roll, k_r = k_t r_eff², capped at FRICR F_n r_eff,
//! r_eff = r_A r_B / (r_A + r_B) (an elastic-plastic spring: no chatter at rest).
//! The force on A is -F_n n + F_t, the moment on A is M_r; B receives their opposites
//! (plus the lever-arm torques added by the caller). No tension: δ ≤ 0 clears the state.
//! With IGNORE = 1 the overlap a pair had at the start, δ0, is subtracted: the law sees
//! δ - δ0, and δ0 shrinks to δ whenever the pair separates further.

use super::{follow_plane, Kinematics};
use crate::math::{Real, Vec3};

/// Constants of one contact.
#[derive(Clone, Copy, Debug)]
pub struct Params {
    /// Normal stiffness [N/m].
    pub kn: Real,
    /// Tangential stiffness [N/m].
    pub kt: Real,
    /// Normal dashpot [N s/m].
    pub cn: Real,
    /// Tangential dashpot [N s/m].
    pub ct: Real,
    /// Coulomb friction coefficient.
    pub fric: Real,
    /// Rolling friction coefficient.
    pub fricr: Real,
    /// Effective rolling radius [m].
    pub r_eff: Real,
}

/// History of one contact.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct State {
    /// Tangential spring force on A [N].
    pub ft: Vec3,
    /// Rolling moment on A [N m].
    pub mr: Vec3,
    /// Initial overlap δ0 still ignored (IGNORE = 1) [m].
    pub offset: Real,
}

/// Result of one update.
#[derive(Clone, Copy, Debug)]
pub struct Response {
    /// Normal force, compression positive [N].
    pub fn_: Real,
    /// Force on A [N].
    pub force: Vec3,
    /// Moment on A [N m] (rolling resistance only).
    pub moment: Vec3,
}

/// Elastic energy in the springs of a contact with overlap `delta` [m] [J].
pub fn energy(p: &Params, s: &State, delta: Real) -> Real {
    let d = (delta - s.offset).max(0.0);
    let mut e = 0.5 * p.kn * d * d;
    if p.kt > 0.0 {
        e += 0.5 * s.ft.norm_squared() / p.kt;
        if p.r_eff > 0.0 {
            e += 0.5 * s.mr.norm_squared() / (p.kt * p.r_eff * p.r_eff);
        }
    }
    e
}

/// Advances a contact with overlap `delta` [m] (> 0) by one step.
#[inline(always)]
pub fn update(p: &Params, s: &mut State, delta: Real, k: &Kinematics) -> Response {
    s.offset = s.offset.min(delta);
    let delta = delta - s.offset;
    if delta <= 0.0 {
        s.ft = Vec3::zeros();
        s.mr = Vec3::zeros();
        return Response {
            fn_: 0.0,
            force: Vec3::zeros(),
            moment: Vec3::zeros(),
        };
    }
    let vn = k.v.dot(&k.n);
    let vt = k.v - k.n * vn;
    let fn_ = (p.kn * delta - p.cn * vn).max(0.0);
    let mut ft = follow_plane(s.ft, k.n, k.spin) + vt * (p.kt * k.dt);
    let cap = p.fric * fn_;
    let tangential = if ft.norm() > cap {
        ft = if ft.norm() > 0.0 {
            ft * (cap / ft.norm())
        } else {
            ft
        };
        ft
    } else {
        ft + vt * p.ct
    };
    s.ft = ft;
    let mut moment = Vec3::zeros();
    if p.fricr > 0.0 {
        let w = k.w - k.n * k.w.dot(&k.n);
        let mut mr = follow_plane(s.mr, k.n, k.spin) + w * (p.kt * p.r_eff * p.r_eff * k.dt);
        let mcap = p.fricr * fn_ * p.r_eff;
        if mr.norm() > mcap {
            mr *= mcap / mr.norm();
        }
        s.mr = mr;
        moment = mr;
    }
    Response {
        fn_,
        force: -k.n * fn_ + tangential,
        moment,
    }
}
