//! The critical time step of explicit (velocity Verlet) integration: Δt_crit = 2 / ω_max, with
//! ω_max² the largest eigenvalue of M⁻¹K over all translational and rotational degrees of
//! freedom.
//!
//! ω_max² is bounded by λ(bonds + platens) + λ(contacts):
//! - λ(bonds + platens) by power iteration on M^-1/2 K M^-1/2, K the bond stiffness
//!   linearised at the current state (normal, shear, bending and twisting springs at their
//!   lever arms) plus a platen spring (normal and tangential) on *every* particle, since any
//!   particle may touch a platen later;
//! - λ(contacts) by the sound edge bound λ_max(Σ_e K_e) ≤ max_i Σ_{e∋i} λ(K_e) for twelve
//!   contacts of the largest contact stiffness on the lightest particle, since contacts form
//!   and break as the test runs (Weyl: λ_max(A + B) ≤ λ_max(A) + λ_max(B)).
//!
//! Viscous damping shortens the limit to (2 / ω) (sqrt(1 + ζ²) - ζ) for a mode of damping
//! ratio ζ. For the bond dashpots (ALPHA read as a dashpot) ζ = max(ALPHA, λ_max(M⁻¹C) /
//! (2 ω_max)), λ_max(M⁻¹C) by the same power iteration on the dashpot matrix C: the bond
//! dashpots act on the light rotational degrees of freedom through their lever arms, where
//! the damping rate can exceed 2 ALPHA ω_max (the bound takes the largest frequency and the
//! largest damping rate together, so it is conservative). For the contact and platen
//! dashpots ζ is their ratio times ω_soft / ω_max, ω_soft² being the contact and platen share.
//!
//! Bonds only break, so the bonded stiffness only falls: the step found at the start stays
//! stable. Power iteration approaches ω_max from below; [`ITERATIONS`] and the caller's
//! safety factor cover the remainder.

use crate::engine::bonds::Bonds;
use crate::engine::particles::Particles;
use crate::math::{Real, Vec3};

/// Power iterations (each costs about one bond pass).
pub const ITERATIONS: usize = 300;

/// Stiffness that every particle may meet besides its bonds.
#[derive(Clone, Copy, Debug, Default)]
pub struct Extra {
    /// Platen normal and tangential stiffness [N/m] (0 without platens).
    pub platen: (Real, Real),
    /// Contact normal and tangential stiffness [N/m].
    pub contact: (Real, Real),
    /// Contacts a particle may have at once.
    pub contacts: Real,
    /// Critical damping ratio of the bond dashpots (ALPHA as a dashpot; else 0).
    pub bond_damping: Real,
    /// Largest critical damping ratio of the contact and platen dashpots.
    pub soft_damping: Real,
}

/// The largest eigenfrequency and the damping that shortens its stability limit.
#[derive(Clone, Copy, Debug)]
pub struct Limit {
    /// ω_max² [1/s²].
    pub omega_sq: Real,
    /// Damping ratio ζ assumed for that mode.
    pub zeta: Real,
}

impl Limit {
    /// Critical step of velocity Verlet, (2 / ω_max) (sqrt(1 + ζ²) - ζ) [s].
    pub fn critical_step(&self) -> Real {
        2.0 / self.omega_sq.sqrt() * ((1.0 + self.zeta * self.zeta).sqrt() - self.zeta)
    }
}

/// The stability limit of the specimen (see the module doc).
pub fn limit(p: &Particles, bonds: &Bonds, extra: Extra, rotation: bool) -> Limit {
    let bonded = max_frequency_sq(
        p,
        bonds,
        Extra {
            contacts: 0.0,
            platen: (0.0, 0.0),
            ..extra
        },
        rotation,
    );
    let all = max_frequency_sq(p, bonds, extra, rotation);
    let soft = (all - bonded).max(0.0);
    let bond_zeta = if extra.bond_damping > 0.0 {
        let rate = largest_eigenvalue(p, bonds, Extra::default(), rotation, Matrix::Damping);
        extra.bond_damping.max(rate / (2.0 * all.sqrt()))
    } else {
        0.0
    };
    Limit {
        omega_sq: all,
        zeta: bond_zeta.max(extra.soft_damping * (soft / all).sqrt()),
    }
}

/// The bond matrix that a power iteration runs on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Matrix {
    /// Springs (bonds, and the platen spring on every particle).
    Stiffness,
    /// Bond dashpots.
    Damping,
}

/// ω_max² [1/s²] of the specimen (see the module doc); `rotation` false freezes rotations.
pub fn max_frequency_sq(p: &Particles, bonds: &Bonds, extra: Extra, rotation: bool) -> Real {
    let lambda = largest_eigenvalue(p, bonds, extra, rotation, Matrix::Stiffness);
    let m_min = p.mass.iter().cloned().fold(Real::INFINITY, Real::min);
    let (kn, kt) = extra.contact;
    // Per contact: a normal spring (1/m_i + 1/m_j), two tangential springs at lever arm r
    // (3.5 (1/m_i + 1/m_j), I = 2/5 m r²) and two rolling springs k_t r_eff² (1.25 (...)).
    let per_contact = if rotation {
        kn + 2.0 * 3.5 * kt + 2.0 * 1.25 * kt
    } else {
        kn + 2.0 * kt
    };
    lambda + extra.contacts * per_contact * 2.0 / m_min
}

/// λ_max of M^-1/2 A M^-1/2 by power iteration, A the bond stiffness (with the platen spring
/// of `extra`) or the bond dashpots.
fn largest_eigenvalue(
    p: &Particles,
    bonds: &Bonds,
    extra: Extra,
    rotation: bool,
    matrix: Matrix,
) -> Real {
    let n = p.len();
    // Square roots of the inverse masses and inertias (0 for pinned particles).
    let sm: Vec<Real> = p.inv_mass.iter().map(|m| m.sqrt()).collect();
    let si: Vec<Real> = if rotation {
        p.inv_inertia.iter().map(|m| m.sqrt()).collect()
    } else {
        vec![0.0; n]
    };
    let mut z: Vec<[Vec3; 2]> = (0..n)
        .map(|i| {
            let h = |k: u64| {
                let x = (i as u64 * 6 + k + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15);
                ((x >> 11) as Real / (1u64 << 53) as Real) - 0.5
            };
            [Vec3::new(h(0), h(1), h(2)), Vec3::new(h(3), h(4), h(5))]
        })
        .collect();
    let mut y = vec![[Vec3::zeros(); 2]; n];
    let mut lambda = 0.0;
    for _ in 0..ITERATIONS {
        let norm = z
            .iter()
            .map(|d| d[0].norm_squared() + d[1].norm_squared())
            .sum::<Real>()
            .sqrt();
        if norm == 0.0 {
            break;
        }
        for d in z.iter_mut() {
            d[0] /= norm;
            d[1] /= norm;
        }
        apply(p, bonds, (extra, matrix), (&sm, &si), &z, &mut y);
        lambda = z
            .iter()
            .zip(&y)
            .map(|(a, b)| a[0].dot(&b[0]) + a[1].dot(&b[1]))
            .sum::<Real>();
        std::mem::swap(&mut z, &mut y);
    }
    lambda
}

/// y = M^-1/2 A M^-1/2 z, with z and y per particle as (translation, rotation).
fn apply(
    p: &Particles,
    bonds: &Bonds,
    (extra, matrix): (Extra, Matrix),
    (sm, si): (&[Real], &[Real]),
    z: &[[Vec3; 2]],
    y: &mut [[Vec3; 2]],
) {
    let (kpn, kpt) = extra.platen;
    for i in 0..p.len() {
        // Platen spring on every particle: normal along y, tangential in x and z at arm r.
        let u = z[i][0] * sm[i];
        let th = z[i][1] * si[i];
        let r = p.radius[i];
        let arm = Vec3::new(0.0, -r, 0.0);
        let slip = u + th.cross(&arm);
        let f = Vec3::new(kpt * slip.x, kpn * u.y, kpt * slip.z);
        let ft = Vec3::new(f.x, 0.0, f.z);
        y[i] = [f * sm[i], arm.cross(&ft) * si[i]];
    }
    for c in (0..bonds.len()).map(|k| bonds.core(k)) {
        let k = match matrix {
            Matrix::Stiffness => c.k,
            Matrix::Damping => [c.c[0], c.c[1], 0.0, 0.0],
        };
        let (i, j) = (c.i as usize, c.j as usize);
        let d = p.pos[j] - p.pos[i];
        let len = d.norm();
        let n = d / len;
        let arm_i = n * (0.5 * len + c.offset);
        let arm_j = n * (c.offset - 0.5 * len);
        let (ui, ti) = (z[i][0] * sm[i], z[i][1] * si[i]);
        let (uj, tj) = (z[j][0] * sm[j], z[j][1] * si[j]);
        let du = (uj + tj.cross(&arm_j)) - (ui + ti.cross(&arm_i));
        let dn = du.dot(&n);
        let f = n * (k[0] * dn) + (du - n * dn) * k[1];
        let dt = tj - ti;
        let tn = dt.dot(&n);
        let m = (dt - n * tn) * k[2] + n * (k[3] * tn);
        // K z: the restoring force is -f on j and +f on i, so K z gets -f at i and +f at j.
        y[i][0] -= f * sm[i];
        y[i][1] -= (arm_i.cross(&f) + m) * si[i];
        y[j][0] += f * sm[j];
        y[j][1] += (arm_j.cross(&f) + m) * si[j];
    }
}
