//! Builders for tiny worlds and a tolerance assert.

use bpmcal::engine::particles::Particles;
use bpmcal::engine::world::World;
use bpmcal::math::{Real, Vec3};
use bpmcal::{Config, Model};

/// Trial-3 bond parameters (no damping, no friction) as TOML, changed by `edit`.
pub fn config(edit: impl FnOnce(&mut Config)) -> Config {
    let text = "version = 1\n[bond]\npbn = 20.76\npbs = 0.25\npbn_s = 30.0\npbs_s = 20.0\nsfa = 1.35\nmaxgap = -1.35\n";
    let mut c =
        Config::from_toml(text, std::path::Path::new("test.toml")).expect("test config parses");
    edit(&mut c);
    c
}

/// A model from `config`.
pub fn model(c: &Config) -> Model {
    Model::from_config(c).expect("test config is valid")
}

/// Two spheres of radii `ra`, `rb` [m] on the x axis with surface gap `gap` [m].
pub fn pair(m: &Model, ra: Real, rb: Real, gap: Real) -> World {
    let pos = vec![Vec3::zeros(), Vec3::new(ra + rb + gap, 0.0, 0.0)];
    World::free(m, Particles::new(pos, vec![ra, rb], m.density))
}

/// Makes particle `i` kinematic: it keeps the velocities it is given.
pub fn pin(w: &mut World, i: usize) {
    w.particles.inv_mass[i] = 0.0;
    w.particles.inv_inertia[i] = 0.0;
}

/// `|a - b| <= tol |b|`, with both printed on failure.
#[track_caller]
pub fn assert_rel(a: Real, b: Real, tol: Real, what: &str) {
    assert!(
        (a - b).abs() <= tol * b.abs(),
        "{what}: got {a:.9e}, expected {b:.9e} (tolerance {tol:.1e} relative)"
    );
}
