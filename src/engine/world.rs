//! `World` and `World::step`: one explicit time step of the bonded-particle specimen.
//!
//! The stages of [`World::step`], in order:
//! 1. platens move;
//! 2. one pass over the particles: half-kick (v, ω by dt/2 with last step's forces), drift,
//!    clear forces, largest move since the contact list was built;
//! 3. rebuild the contact list and the platens' candidate lists if some particle or platen
//!    has moved half the skin;
//! 4. bond forces and moments; bonds past their strength break, are logged as `Crack`s and
//!    their pairs become contact candidates;
//! 5. contact forces between unbonded pairs;
//! 6. platen forces;
//! 7. one pass over the particles: local (Cundall) damping on bonded particles, half-kick
//!    with the new forces, and the check that the state is finite and bounded, else
//!    `Error::Unstable`.

use crate::engine::block_pass::{block_pass, BlockWork, Sink};
use crate::engine::bonds::{self, Blocks, Bonds, Crack, Share};
use crate::engine::contacts::Contacts;
use crate::engine::integrate;
use crate::engine::laws::{bond, contact, Kinematics};
use crate::engine::particles::Particles;
use crate::engine::platens::Platen;
use crate::engine::stability;
use crate::error::Result;
use crate::math::{Real, Vec3};
use crate::model::Model;
use crate::readings::{BondDamping, Moving, PlatenStiffness};
use std::time::Instant;

/// The whole simulated state.
#[derive(Clone, Debug)]
pub struct World {
    /// The spheres.
    pub particles: Particles,
    /// Intact bonds.
    pub bonds: Bonds,
    /// Bonds at the start.
    pub bonds_created: usize,
    /// Candidate contacts.
    pub contacts: Contacts,
    /// Loading platens (empty for a free specimen): `[bottom, top]`.
    pub platens: Vec<Platen>,
    /// Broken bonds, in order of breaking.
    pub cracks: Vec<Crack>,
    /// Time step [s].
    pub dt: Real,
    /// Steps taken.
    pub step: u64,
    /// How far the platens have closed [m].
    pub travel: Real,
    /// Wall time spent in each [`Stage`] [s], when timing is on (`Some`).
    pub stage_times: Option<[Real; STAGES.len()]>,
    /// Particles from which a step runs on all threads (default [`PARALLEL_PARTICLES`]), its
    /// bond pass in blocks of `block_particles`; the result is the same to the bit on any
    /// number of threads.
    pub parallel_particles: usize,
    /// Particles per block of the bond pass from `parallel_particles` on (default
    /// [`BLOCK_PARTICLES`]); it fixes the order of the force sums.
    pub block_particles: usize,
    /// The bond pass's blocks; rebuilt after breaks.
    blocks: Option<Blocks>,
    /// The bond pass's shares, one slot each.
    shares: Vec<Share>,
}

/// The stages of a step, as timed by `stage_times`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// Kicks, drift, damping and the stability check.
    Integrate,
    /// Contact-list and platen-candidate rebuilds.
    Neighbours,
    /// Bond forces and breaks.
    Bonds,
    /// Particle-particle contact forces.
    Contacts,
    /// Platen contact forces.
    Platens,
}

/// Every stage, in the order of `stage_times`.
pub const STAGES: [(Stage, &str); 5] = [
    (Stage::Integrate, "integrate"),
    (Stage::Neighbours, "neighbours"),
    (Stage::Bonds, "bonds"),
    (Stage::Contacts, "contacts"),
    (Stage::Platens, "platens"),
];

/// Particles from which a step runs on all threads (see `World::parallel_particles`).
pub const PARALLEL_PARTICLES: usize = 4096;

/// Particles per block of the bond pass from `PARALLEL_PARTICLES` on.
pub const BLOCK_PARTICLES: usize = 2048;

/// LS-DYNA's default TSSFAC (`*CONTROL_TIMESTEP`): its step over the critical one.
pub const TSSFAC: Real = 0.9;

/// Relative motion of `j` over `i` at the point `pos[i] + arm_i` (= `pos[j] + arm_j`).
#[inline(always)]
fn kinematics(
    p: &Particles,
    i: usize,
    j: usize,
    n: Vec3,
    arm_i: Vec3,
    arm_j: Vec3,
    dt: Real,
) -> Kinematics {
    Kinematics {
        n,
        v: (p.vel[j] + p.ang_vel[j].cross(&arm_j)) - (p.vel[i] + p.ang_vel[i].cross(&arm_i)),
        w: p.ang_vel[j] - p.ang_vel[i],
        spin: 0.5 * (p.ang_vel[i] + p.ang_vel[j]).dot(&n) * dt,
        dt,
    }
}

impl World {
    /// Bonds `particles` by the MAXGAP rule and sets them between two platens normal to y
    /// that touch them, the bottom one fixed: the loading frame of every protocol.
    pub fn loaded(model: &Model, particles: Particles) -> World {
        let mut w = World::bonded(model, particles);
        let p = &w.particles;
        let bottom = (0..p.len())
            .map(|i| p.pos[i].y - p.radius[i])
            .fold(Real::INFINITY, Real::min);
        let top = (0..p.len())
            .map(|i| p.pos[i].y + p.radius[i])
            .fold(Real::NEG_INFINITY, Real::max);
        // The soft platen rule's step: LS-DYNA's TSSFAC times the bonded disc's critical step.
        let step = if model.platen.stiffness == PlatenStiffness::Soft {
            TSSFAC * World::critical_step(model, p, &w.bonds, &[])
        } else {
            0.0
        };
        w.platens = vec![
            Platen::new(model, p, bottom, 1.0, step),
            Platen::new(model, p, top, -1.0, step),
        ];
        for pl in &mut w.platens {
            pl.gather(&w.particles, model.skin);
        }
        w.dt = World::time_step(model, &w.particles, &w.bonds, &w.platens);
        w
    }

    /// Bonds `particles` by the MAXGAP rule, with no platens.
    pub fn free(model: &Model, particles: Particles) -> World {
        let mut w = World::bonded(model, particles);
        w.dt = World::time_step(model, &w.particles, &w.bonds, &[]);
        w
    }

    /// Bonds `particles` by the MAXGAP rule; no platens, no time step yet.
    fn bonded(model: &Model, mut particles: Particles) -> World {
        for x in &mut particles.inv_inertia {
            *x /= model.inertia_scale;
        }
        let bonds = bonds::create(model, &mut particles);
        let contacts = Contacts::new(model, &particles, bonds.pairs());
        World {
            bonds_created: bonds.len(),
            particles,
            bonds,
            contacts,
            platens: Vec::new(),
            cracks: Vec::new(),
            dt: 0.0,
            step: 0,
            travel: 0.0,
            stage_times: None,
            parallel_particles: PARALLEL_PARTICLES,
            block_particles: BLOCK_PARTICLES,
            blocks: None,
            shares: Vec::new(),
        }
    }

    /// Safety factor times the Verlet limit (`stability`), the platen spring, twelve
    /// contacts and the dashpots included.
    pub fn time_step(model: &Model, p: &Particles, bonds: &Bonds, platens: &[Platen]) -> Real {
        model.dt_safety * World::critical_step(model, p, bonds, platens)
    }

    /// The Verlet limit (`stability`) of the bonds, `platens`, twelve contacts and the
    /// dashpots [s].
    pub fn critical_step(model: &Model, p: &Particles, bonds: &Bonds, platens: &[Platen]) -> Real {
        let kn = model
            .contact_kn(model.r_min, model.r_min)
            .max(model.contact_kn(model.r_max, model.r_max));
        let extra = stability::Extra {
            platen: platens
                .iter()
                .map(Platen::max_k)
                .fold((0.0, 0.0), |a, b| (a.0.max(b.0), a.1.max(b.1))),
            contact: (kn, model.contact.sheark * kn),
            contacts: 12.0,
            bond_damping: if model.bond.damping == BondDamping::Dashpot {
                model.bond.alpha
            } else {
                0.0
            },
            soft_damping: model.contact.ndamp.max(if platens.is_empty() {
                0.0
            } else {
                model.platen.damp
            }),
        };
        stability::limit(p, bonds, extra, model.contact.rotation).critical_step()
    }

    /// Closes the platens at `speed` [m/s]: the top one alone, or each at half of it.
    pub fn close_platens(&mut self, speed: Real, moving: Moving) {
        if let [bottom, top] = &mut self.platens[..] {
            let (down, up) = match moving {
                Moving::Top => (speed, 0.0),
                Moving::Both => (0.5 * speed, 0.5 * speed),
            };
            top.velocity = -down;
            bottom.velocity = up;
        }
    }

    /// The loading platens, (bottom, top); `None` for a free specimen.
    pub fn platen_pair(&self) -> Option<(&Platen, &Platen)> {
        match &self.platens[..] {
            [bottom, top] => Some((bottom, top)),
            _ => None,
        }
    }

    /// y midway between the platens [m]: the disc centre, wherever the platens move.
    pub fn mid_plane(&self) -> Real {
        0.5 * self.platens.iter().map(|pl| pl.y).sum::<Real>()
    }

    /// Advances one step (see the module doc for the stages).
    pub fn step(&mut self, model: &Model) -> Result<()> {
        let dt = self.dt;
        let rotation = model.contact.rotation;
        let mut clock = self.stage_times.is_some().then(Instant::now);
        for pl in &mut self.platens {
            pl.y += pl.velocity * dt;
        }
        if let [bottom, top] = &self.platens[..] {
            self.travel += (bottom.velocity - top.velocity) * dt;
        }
        let parallel = self.parallel();
        let chunk = integrate::chunk(self.particles.len(), parallel);
        let moved = integrate::kick_drift(
            &mut self.particles,
            dt,
            rotation,
            &self.contacts.reference,
            chunk,
        );
        self.lap(&mut clock, Stage::Integrate);
        if moved > self.contacts.half_skin_sq() || self.platens.iter().any(Platen::stale) {
            self.contacts.rebuild(model, &self.particles);
            for pl in &mut self.platens {
                pl.gather(&self.particles, model.skin);
            }
        }
        self.lap(&mut clock, Stage::Neighbours);
        self.apply_bond_forces(model);
        self.lap(&mut clock, Stage::Bonds);
        self.apply_contact_forces();
        self.lap(&mut clock, Stage::Contacts);
        for pl in &mut self.platens {
            pl.apply(&mut self.particles, dt);
        }
        self.lap(&mut clock, Stage::Platens);
        self.step += 1;
        let alpha = if model.bond.damping == BondDamping::Local {
            model.bond.alpha
        } else {
            0.0
        };
        let r = integrate::damp_kick(
            &mut self.particles,
            dt,
            rotation,
            alpha,
            (self.step, model.r_min),
            chunk,
        );
        self.lap(&mut clock, Stage::Integrate);
        r
    }

    /// Adds the time since `clock` to `stage` and restarts the clock (when timing).
    fn lap(&mut self, clock: &mut Option<Instant>, stage: Stage) {
        if let (Some(t), Some(times)) = (clock.as_mut(), self.stage_times.as_mut()) {
            let now = Instant::now();
            times[stage as usize] += (now - *t).as_secs_f64();
            *t = now;
        }
    }

    /// True when the passes run on several threads: there are several, and at least
    /// `parallel_particles` particles.
    fn parallel(&self) -> bool {
        self.particles.len() >= self.parallel_particles && rayon::current_num_threads() > 1
    }

    /// Bond forces, by the blocks of [`Blocks`] (one block below `parallel_particles`
    /// particles), the blocks on several threads when [`World::parallel`].
    fn apply_bond_forces(&mut self, model: &Model) {
        let gone = self.bond_forces();
        if gone.is_empty() {
            return;
        }
        let p = &mut self.particles;
        for &(k, mode, at) in &gone {
            let c = self.bonds.core(k);
            self.cracks.push(Crack {
                step: self.step,
                time: self.step as Real * self.dt,
                displacement: self.travel,
                position: [at.x, at.y, at.z],
                mode,
                layer: self.bonds.info[k].layer,
                i: c.i,
                j: c.j,
            });
            p.bonds[c.i as usize] -= 1;
            p.bonds[c.j as usize] -= 1;
            self.contacts
                .release(model, p, (c.i, c.j), self.bonds.info[k].l0);
        }
        let ks: Vec<usize> = gone.iter().map(|g| g.0).collect();
        self.bonds.remove(&ks);
        self.blocks = None;
    }

    /// One pass over the bonds, block by block, then the shares; returns the broken bonds
    /// (index, mode, bond point).
    fn bond_forces(&mut self) -> Vec<(usize, bond::Mode, Vec3)> {
        use rayon::prelude::*;
        let (dt, parallel) = (self.dt, self.parallel());
        let n = self.particles.len();
        let size = if n >= self.parallel_particles {
            self.block_particles
        } else {
            n
        }
        .max(1);
        // Built again after breaks, and when the partition's settings have changed.
        if self.blocks.as_ref().is_none_or(|b| b.size != size) {
            self.blocks = Some(Blocks::new(n, size, &self.bonds));
        }
        let blocks = self.blocks.as_ref().expect("built above");
        self.shares.resize(blocks.shares(), Share::default());
        let p = &mut self.particles;
        let motion = bond::Motion {
            pos: &p.pos,
            vel: &p.vel,
            ang_vel: &p.ang_vel,
        };
        let b = &mut self.bonds;
        let total = b.info.len();
        // Each block's groups, states, particles and share slots, split apart.
        let mut work = Vec::with_capacity(blocks.count());
        let (mut states, mut shares) = (&mut b.states[..], &mut self.shares[..]);
        let mut forces = p
            .force
            .chunks_mut(blocks.size)
            .zip(p.torque.chunks_mut(blocks.size));
        for k in 0..blocks.count() {
            let g = blocks.groups[k]..blocks.groups[k + 1];
            let (s, rest) = states.split_at_mut(g.len());
            states = rest;
            let (out, rest) = shares.split_at_mut(blocks.slots[k + 1] - blocks.slots[k]);
            shares = rest;
            let (f, t) = forces.next().unwrap_or_default();
            work.push(BlockWork {
                g0: g.start,
                groups: &b.groups[g.clone()],
                states: s,
                inner: &blocks.inner[g],
                sink: Sink {
                    first: k * blocks.size,
                    force: f,
                    torque: t,
                },
                shares: out,
            });
        }
        if work.len() == 1 {
            let w = work.pop().expect("one block");
            return block_pass(w, &motion, dt, total);
        }
        // On one thread the blocks run here, in order: a rayon pass would run them on a
        // pool thread, and the forces would move between cores every step.
        let pass = |w| block_pass(w, &motion, dt, total);
        let gone: Vec<Vec<(usize, bond::Mode, Vec3)>> = if parallel {
            work.into_par_iter().map(pass).collect()
        } else {
            work.into_iter().map(pass).collect()
        };
        let (shares, size) = (&self.shares, blocks.size);
        let take = |(k, (force, torque)): (usize, (&mut [Vec3], &mut [Vec3]))| {
            let mut sink = Sink {
                first: k * size,
                force,
                torque,
            };
            for &slot in blocks.inbox(k) {
                sink.take(&shares[slot as usize]);
            }
        };
        if parallel {
            p.force
                .par_chunks_mut(size)
                .zip(p.torque.par_chunks_mut(size))
                .enumerate()
                .for_each(take);
        } else {
            p.force
                .chunks_mut(size)
                .zip(p.torque.chunks_mut(size))
                .enumerate()
                .for_each(take);
        }
        gone.into_iter().flatten().collect()
    }

    fn apply_contact_forces(&mut self) {
        let dt = self.dt;
        let p = &mut self.particles;
        for c in self.contacts.pairs.iter_mut() {
            let (i, j) = (c.i as usize, c.j as usize);
            let d = p.pos[j] - p.pos[i];
            let dist2 = d.norm_squared();
            let reach = p.radius[i] + p.radius[j];
            if dist2 >= reach * reach {
                c.state = Default::default();
                continue;
            }
            let len = dist2.sqrt();
            let n = d / len;
            let delta = reach - len;
            let arm_i = n * (p.radius[i] - 0.5 * delta);
            let arm_j = -n * (p.radius[j] - 0.5 * delta);
            let k = kinematics(p, i, j, n, arm_i, arm_j, dt);
            let r = contact::update(&c.params, &mut c.state, delta, &k);
            p.force[i] += r.force;
            p.force[j] -= r.force;
            p.torque[i] += arm_i.cross(&r.force) + r.moment;
            p.torque[j] -= arm_j.cross(&r.force) + r.moment;
        }
    }

    /// Elastic energy stored in the intact bonds, the contact springs and the platen
    /// springs [J].
    pub fn strain_energy(&self) -> Real {
        let p = &self.particles;
        let b = &self.bonds;
        let bonds: Real = (0..b.len())
            .map(|k| {
                let (c, s) = (b.core(k), b.state(k));
                let len = (p.pos[c.j as usize] - p.pos[c.i as usize]).norm();
                b.info[k].section.energy(c.k[0] * (len - c.l0), &s)
            })
            .sum();
        let contacts: Real = self
            .contacts
            .pairs
            .iter()
            .map(|c| {
                let (i, j) = (c.i as usize, c.j as usize);
                let delta = p.radius[i] + p.radius[j] - (p.pos[j] - p.pos[i]).norm();
                if delta > 0.0 {
                    contact::energy(&c.params, &c.state, delta)
                } else {
                    0.0
                }
            })
            .sum();
        let platens: Real = self.platens.iter().map(|pl| pl.energy(p)).sum();
        bonds + contacts + platens
    }
    /// Net force on the whole specimen from bonds and contacts alone (zero by action = reaction).
    pub fn internal_force_sum(&self) -> Vec3 {
        self.particles.force.iter().sum()
    }
}
