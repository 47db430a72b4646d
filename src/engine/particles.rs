//! `Particles`: the spheres, as a struct of equal-length vectors (the hot loops want SoA).

use crate::math::{Real, Vec3};
use std::f64::consts::PI;

/// All spheres of a specimen. Index `i` is the particle id; particles are never deleted.
#[derive(Clone, Debug, Default)]
pub struct Particles {
    /// Centre [m].
    pub pos: Vec<Vec3>,
    /// Velocity [m/s].
    pub vel: Vec<Vec3>,
    /// Angular velocity [rad/s].
    pub ang_vel: Vec<Vec3>,
    /// Force accumulated this step [N].
    pub force: Vec<Vec3>,
    /// Torque accumulated this step [N m].
    pub torque: Vec<Vec3>,
    /// Radius [m].
    pub radius: Vec<Real>,
    /// Mass [kg].
    pub mass: Vec<Real>,
    /// 1 / mass [1/kg].
    pub inv_mass: Vec<Real>,
    /// 1 / moment of inertia, solid sphere I = 2/5 m r² [1/(kg m²)].
    pub inv_inertia: Vec<Real>,
    /// Intact bonds of each particle (local damping acts on bonded particles only).
    pub bonds: Vec<u32>,
}

impl Particles {
    /// Resting spheres of density `rho` [kg/m3] at `pos` with `radius`.
    pub fn new(pos: Vec<Vec3>, radius: Vec<Real>, rho: Real) -> Self {
        let n = pos.len();
        assert_eq!(n, radius.len());
        let mass: Vec<Real> = radius
            .iter()
            .map(|r| rho * 4.0 / 3.0 * PI * r * r * r)
            .collect();
        let inv_mass = mass.iter().map(|m| 1.0 / m).collect();
        let inv_inertia = mass
            .iter()
            .zip(&radius)
            .map(|(m, r)| 1.0 / (0.4 * m * r * r))
            .collect();
        Particles {
            pos,
            vel: vec![Vec3::zeros(); n],
            ang_vel: vec![Vec3::zeros(); n],
            force: vec![Vec3::zeros(); n],
            torque: vec![Vec3::zeros(); n],
            radius,
            mass,
            inv_mass,
            inv_inertia,
            bonds: vec![0; n],
        }
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Moment of inertia of particle `i` [kg m²].
    pub fn inertia(&self, i: usize) -> Real {
        1.0 / self.inv_inertia[i]
    }

    /// Translational plus rotational kinetic energy [J].
    pub fn kinetic_energy(&self) -> Real {
        (0..self.len())
            .map(|i| {
                0.5 * self.mass[i] * self.vel[i].norm_squared()
                    + 0.5 * self.inertia(i) * self.ang_vel[i].norm_squared()
            })
            .sum()
    }
}
