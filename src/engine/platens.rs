//! The two loading platens: rigid, flat, kinematic walls normal to the loading axis y.
//!
//! The bottom platen is fixed; the top one is driven down. Each particle touching a platen
//! gets the linear DES contact law (`laws::contact`) with the platen stiffness of
//! `Model::platen_kn` (by default steel and rock bulk moduli in series, times NORMK and SFP), the
//! platen friction and damping, and its own tangential history.

use crate::engine::laws::contact::{self, Params, State};
use crate::engine::laws::Kinematics;
use crate::engine::particles::Particles;
use crate::math::{Real, Vec3};
use crate::model::Model;

/// One platen.
#[derive(Clone, Debug)]
pub struct Platen {
    /// Position of the loading face along y [m].
    pub y: Real,
    /// +1 for the bottom platen (rock above it), -1 for the top one.
    pub side: Real,
    /// Velocity along y [m/s].
    pub velocity: Real,
    /// Compressive normal force the rock exerts on it this step [N].
    pub force: Real,
    /// Particles touching it this step.
    pub touching: usize,
    /// Smallest and largest x of touching particles this step [m] (the contact width).
    pub span: (Real, Real),
    params: Vec<Params>,
    states: Vec<State>,
    /// Particles within the skin of the face at the last gather, in index order.
    candidates: Vec<u32>,
    /// Face position at the last gather [m], and half the skin [m].
    gathered_at: Real,
    half_skin: Real,
}

impl Platen {
    /// A platen whose face is at `y`, `side` = +1 (bottom) or -1 (top); `step` is the
    /// reference step of the soft stiffness rule (`Model::platen_kn`).
    pub fn new(model: &Model, p: &Particles, y: Real, side: Real, step: Real) -> Platen {
        let params = (0..p.len())
            .map(|i| {
                let r = p.radius[i];
                let kn = model.platen_kn(r, p.mass[i], step);
                let kt = model.contact.sheark * kn;
                Params {
                    kn,
                    kt,
                    cn: 2.0 * model.platen.damp * (p.mass[i] * kn).sqrt(),
                    ct: 2.0 * model.contact.tdamp * (p.mass[i] * kt).sqrt(),
                    fric: model.platen.fric,
                    fricr: model.platen.fricr,
                    r_eff: r,
                }
            })
            .collect();
        Platen {
            y,
            side,
            velocity: 0.0,
            force: 0.0,
            touching: 0,
            span: (0.0, 0.0),
            params,
            states: vec![State::default(); p.len()],
            candidates: (0..p.len() as u32).collect(),
            gathered_at: y,
            half_skin: 0.0,
        }
    }

    /// Keeps as candidates the particles within `skin` of touching the face. Valid until
    /// the face or a particle has moved half the skin (see [`Platen::stale`]).
    pub fn gather(&mut self, p: &Particles, skin: Real) {
        self.candidates.clear();
        for i in 0..p.len() {
            if p.radius[i] - self.side * (p.pos[i].y - self.y) > -skin {
                self.candidates.push(i as u32);
            } else {
                self.states[i] = State::default();
            }
        }
        self.gathered_at = self.y;
        self.half_skin = 0.5 * skin;
    }

    /// True when the face has moved half the skin since the last gather.
    pub fn stale(&self) -> bool {
        (self.y - self.gathered_at).abs() > self.half_skin
    }

    /// Adds the platen contact forces to the particles and totals the reaction.
    pub fn apply(&mut self, p: &mut Particles, dt: Real) {
        let n = Vec3::new(0.0, -self.side, 0.0);
        let wall_v = Vec3::new(0.0, self.velocity, 0.0);
        self.force = 0.0;
        self.touching = 0;
        let (mut lo, mut hi) = (Real::INFINITY, Real::NEG_INFINITY);
        for &i in &self.candidates {
            let i = i as usize;
            let delta = p.radius[i] - self.side * (p.pos[i].y - self.y);
            if delta <= 0.0 {
                self.states[i] = State::default();
                continue;
            }
            let arm = n * (p.radius[i] - 0.5 * delta);
            let k = Kinematics {
                n,
                v: wall_v - (p.vel[i] + p.ang_vel[i].cross(&arm)),
                w: -p.ang_vel[i],
                // The face does not turn: the history stays in the wall's frame.
                spin: 0.0,
                dt,
            };
            let r = contact::update(&self.params[i], &mut self.states[i], delta, &k);
            p.force[i] += r.force;
            p.torque[i] += arm.cross(&r.force) + r.moment;
            self.force += r.fn_;
            self.touching += 1;
            lo = lo.min(p.pos[i].x);
            hi = hi.max(p.pos[i].x);
        }
        self.span = if self.touching > 0 {
            (lo, hi)
        } else {
            (0.0, 0.0)
        };
    }

    /// Elastic energy in the springs of the particles touching it [J].
    pub fn energy(&self, p: &Particles) -> Real {
        self.candidates
            .iter()
            .map(|&i| {
                let i = i as usize;
                let delta = p.radius[i] - self.side * (p.pos[i].y - self.y);
                if delta > 0.0 {
                    contact::energy(&self.params[i], &self.states[i], delta)
                } else {
                    0.0
                }
            })
            .sum()
    }

    /// Force-weighted mean overlap of the particles touching it [m]: how far the platen has
    /// sunk into its contact springs.
    pub fn indentation(&self, p: &Particles) -> Real {
        let (mut fd, mut f) = (0.0, 0.0);
        for &i in &self.candidates {
            let i = i as usize;
            let delta = p.radius[i] - self.side * (p.pos[i].y - self.y);
            if delta > 0.0 {
                let fi = self.params[i].kn * delta;
                fd += fi * delta;
                f += fi;
            }
        }
        if f > 0.0 {
            fd / f
        } else {
            0.0
        }
    }

    /// Largest normal and largest tangential stiffness over particles [N/m].
    pub fn max_k(&self) -> (Real, Real) {
        self.params
            .iter()
            .fold((0.0, 0.0), |a, q| (a.0.max(q.kn), a.1.max(q.kt)))
    }
}
