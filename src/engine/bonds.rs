//! `Bonds`: the parallel bonds of a specimen, their creation by the MAXGAP rule, and the
//! `Crack` log of broken bonds.

use crate::engine::grid::Grid;
use crate::engine::laws::bond::{self, Core, CoreGroup, Mode, Section, State, StateGroup, LANES};
use crate::engine::particles::Particles;
use crate::math::{Real, Vec3};
use crate::model::{Model, Scatter};
use crate::readings::{BondDamping, BondLength};
use crate::rng::Rng;
use serde::Serialize;
use std::f64::consts::PI;

/// What the step does not read of one bond (the cold part).
#[derive(Clone, Debug)]
pub struct Info {
    /// Centre distance at creation [m].
    pub l0: Real,
    /// The bond crosses a weak layer plane.
    pub layer: bool,
    /// Derived constants.
    pub section: Section,
}

/// The intact bonds of a specimen, in (i, j) order. What the step reads is stored in groups
/// of `LANES` bonds, one per SIMD lane (bond `k` is lane `k % LANES` of group `k / LANES`;
/// the lanes past the last bond repeat the group's first one); `info[k]` holds the rest.
#[derive(Clone, Debug, Default)]
pub struct Bonds {
    /// Hot constants, by group.
    pub groups: Vec<CoreGroup>,
    /// Carried shear force, bending and twisting moments, by group.
    pub states: Vec<StateGroup>,
    /// Cold constants, by bond.
    pub info: Vec<Info>,
}

impl Bonds {
    /// Intact bonds.
    pub fn len(&self) -> usize {
        self.info.len()
    }

    /// True when no bond is left.
    pub fn is_empty(&self) -> bool {
        self.info.is_empty()
    }

    /// The constants of bond `k`.
    pub fn core(&self, k: usize) -> Core {
        self.groups[k / LANES].get(k % LANES)
    }

    /// The state of bond `k`.
    pub fn state(&self, k: usize) -> State {
        self.states[k / LANES].get(k % LANES)
    }

    /// The bonded pairs (i, j), in bond order.
    pub fn pairs(&self) -> impl Iterator<Item = (u32, u32)> + '_ {
        (0..self.len()).map(|k| {
            let g = &self.groups[k / LANES];
            (g.i[k % LANES], g.j[k % LANES])
        })
    }

    /// The largest failure ratio over the intact bonds, max(σ/PBN_S, τ/PBS_S) with the
    /// stresses of the bond law at the current positions and carried moments (0 for bonds that
    /// cannot break); a bond breaks at 1.
    pub fn utilisation(&self, p: &Particles) -> Real {
        (0..self.len())
            .map(|k| {
                let (c, s) = (self.core(k), self.state(k));
                let len = (p.pos[c.j as usize] - p.pos[c.i as usize]).norm();
                let (sigma, tau) = bond::ratios(
                    c.fail,
                    c.k[0] * (len - c.l0),
                    s.mb.norm(),
                    s.fs.norm(),
                    s.mt,
                );
                sigma.max(tau)
            })
            .fold(0.0, Real::max)
    }

    /// Drops the bonds at the increasing indices `gone`, keeping the order of the rest: the
    /// bonds after the first one gone move down in place, and the lanes past the new last
    /// bond repeat its group's first one, as `append` leaves them.
    pub fn remove(&mut self, gone: &[usize]) {
        let Some(&first) = gone.first() else {
            return;
        };
        let n = self.len();
        let mut next = gone.iter().peekable();
        let mut to = first;
        for k in first..n {
            if next.next_if_eq(&&k).is_some() {
                continue;
            }
            let (c, s) = (self.core(k), self.state(k));
            self.groups[to / LANES].set(to % LANES, &c);
            self.states[to / LANES].set(to % LANES, &s);
            to += 1;
        }
        let (mut next, mut k) = (gone.iter().peekable(), 0);
        self.info.retain(|_| {
            k += 1;
            next.next_if_eq(&&(k - 1)).is_none()
        });
        self.groups.truncate(to.div_ceil(LANES));
        self.states.truncate(to.div_ceil(LANES));
        if to % LANES != 0 {
            let g = to / LANES;
            let (c, s) = (self.groups[g].get(0), self.states[g].get(0));
            for l in to % LANES..LANES {
                self.groups[g].set(l, &c);
                self.states[g].set(l, &s);
            }
        }
    }

    /// Adds a bond at the end.
    fn append(&mut self, c: Core, s: State, info: Info) {
        let l = self.len() % LANES;
        if l == 0 {
            self.groups.push(CoreGroup::filled(&c));
            self.states.push(StateGroup::filled(&s));
        } else {
            let g = self.groups.len() - 1;
            self.groups[g].set(l, &c);
            self.states[g].set(l, &s);
        }
        self.info.push(info);
    }

    fn push(
        &mut self,
        model: &Model,
        p: &Particles,
        (i, j, l0): (usize, usize, Real),
        layer: bool,
        factor: Real,
    ) {
        let section = section(model, p.radius[i], p.radius[j], l0, factor);
        let (cn, cs) = if model.bond.damping == BondDamping::Dashpot && model.bond.alpha > 0.0 {
            let m = crate::math::series(p.mass[i], p.mass[j]);
            let c = 2.0 * model.bond.alpha;
            (c * (m * section.kn).sqrt(), c * (m * section.ks).sqrt())
        } else {
            (0.0, 0.0)
        };
        let core = Core {
            i: i as u32,
            j: j as u32,
            offset: 0.5 * (p.radius[i] - p.radius[j]),
            l0,
            k: [section.kn, section.ks, section.kb, section.kt],
            c: [cn, cs],
            fail: [
                section.tension_ratio[0],
                section.tension_ratio[1],
                section.shear_ratio[0],
                section.shear_ratio[1],
            ],
        };
        self.append(core, State::default(), Info { l0, layer, section });
    }
}

/// A bond force left by a group for a particle outside its block: added to `to` after every
/// group has run (the signs of the side applied).
#[derive(Clone, Copy, Debug, Default)]
pub struct Share {
    /// Particle.
    pub to: u32,
    /// Force to add [N].
    pub force: Vec3,
    /// Torque to add [N m].
    pub torque: Vec3,
}

/// The bond pass's partition of the particles into blocks of `size` consecutive indices. A
/// bond group belongs to the block of its first particle and adds its forces straight to the
/// particles of that block; for any other particle it leaves a [`Share`], and each block adds
/// the shares addressed to it once every group has run, in bond order. So the order of every
/// sum is fixed by the partition, whatever the threads; one block is the plain pass in bond
/// order.
#[derive(Clone, Debug)]
pub struct Blocks {
    /// Particles per block (the last may hold fewer).
    pub size: usize,
    /// Block `b` runs groups `groups[b]..groups[b + 1]`.
    pub groups: Vec<usize>,
    /// ... and writes shares `slots[b]..slots[b + 1]`, in lane order (i before j).
    pub slots: Vec<usize>,
    /// Per group: its particles all lie in its block (it leaves no share).
    pub inner: Vec<bool>,
    /// The shares addressed to block `b`: `inbox[inbox_start[b]..inbox_start[b + 1]]`.
    inbox_start: Vec<usize>,
    inbox: Vec<u32>,
}

impl Blocks {
    /// The partition of `n` particles into blocks of `size` for `bonds`.
    pub fn new(n: usize, size: usize, bonds: &Bonds) -> Blocks {
        let size = size.max(1);
        let count = n.div_ceil(size).max(1);
        let block = |q: u32| q as usize / size;
        let (mut groups, mut slots) = (vec![0usize; count + 1], vec![0usize; count + 1]);
        let mut inbox_of: Vec<Vec<u32>> = vec![Vec::new(); count];
        let mut slot = 0u32;
        let mut inner = Vec::with_capacity(bonds.groups.len());
        for (g, c) in bonds.groups.iter().enumerate() {
            // Bonds are in (i, j) order, so the owners of the groups never decrease.
            let owner = block(c.i[0]);
            groups[owner + 1] += 1;
            let before = slot;
            for l in 0..(bonds.len() - g * LANES).min(LANES) {
                for q in [c.i[l], c.j[l]] {
                    if block(q) != owner {
                        inbox_of[block(q)].push(slot);
                        slots[owner + 1] += 1;
                        slot += 1;
                    }
                }
            }
            inner.push(slot == before);
        }
        for b in 0..count {
            groups[b + 1] += groups[b];
            slots[b + 1] += slots[b];
        }
        let mut inbox_start = vec![0];
        for list in &inbox_of {
            inbox_start.push(inbox_start.last().copied().unwrap_or(0) + list.len());
        }
        Blocks {
            size,
            groups,
            slots,
            inner,
            inbox_start,
            inbox: inbox_of.concat(),
        }
    }

    /// Number of blocks.
    pub fn count(&self) -> usize {
        self.groups.len() - 1
    }

    /// The share slots addressed to block `b`, in increasing order.
    pub fn inbox(&self, b: usize) -> &[u32] {
        &self.inbox[self.inbox_start[b]..self.inbox_start[b + 1]]
    }

    /// Shares in all.
    pub fn shares(&self) -> usize {
        self.slots[self.count()]
    }
}

/// A broken bond, as `*DATABASE_DEBOND` would report it.
#[derive(Clone, Debug, Serialize)]
pub struct Crack {
    /// Step of the break.
    pub step: u64,
    /// Time of the break [s].
    pub time: Real,
    /// Top-platen travel at the break [m].
    pub displacement: Real,
    /// Bond centre at the break [m].
    pub position: [Real; 3],
    /// Tension or shear.
    pub mode: Mode,
    /// The bond crossed a weak layer.
    pub layer: bool,
    /// Particles.
    pub i: u32,
    /// Particles.
    pub j: u32,
}

/// The candidate `pairs` (i, j, L0) that are among the `cap` smallest surface gaps of both
/// of their particles (ties go to the lower partner index).
fn nearest(
    pairs: Vec<(usize, usize, Real)>,
    p: &Particles,
    cap: usize,
) -> Vec<(usize, usize, Real)> {
    let gap = |&(i, j, l0): &(usize, usize, Real)| l0 - p.radius[i] - p.radius[j];
    let mut of: Vec<Vec<(Real, usize)>> = vec![Vec::new(); p.len()];
    for q in &pairs {
        of[q.0].push((gap(q), q.1));
        of[q.1].push((gap(q), q.0));
    }
    for list in &mut of {
        list.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        list.truncate(cap);
    }
    let kept = |a: usize, b: usize| of[a].iter().any(|&(_, x)| x == b);
    pairs
        .into_iter()
        .filter(|&(i, j, _)| kept(i, j) && kept(j, i))
        .collect()
}

/// Bond constants for radii `ra`, `rb` at centre distance `l0`.
pub fn section(model: &Model, ra: Real, rb: Real, l0: Real, strength_factor: Real) -> Section {
    let b = &model.bond;
    let radius = b.radius(ra, rb);
    let area = PI * radius * radius;
    let inertia = 0.25 * PI * radius.powi(4);
    let polar = 2.0 * inertia;
    let length = match b.length {
        BondLength::Radii => ra + rb,
        BondLength::InitialLength => l0,
    };
    let kn_area = b.pbn / length;
    let ks_area = b.pbs * kn_area;
    Section {
        radius,
        area,
        inertia,
        polar,
        kn: kn_area * area,
        ks: ks_area * area,
        kb: kn_area * inertia,
        kt: ks_area * polar,
        tensile: b.tensile_strength.map(|s| s * strength_factor),
        shear: b.shear_strength.map(|s| s * strength_factor),
        beta: b.moment_weight,
        tension_ratio: [0.0; 2],
        shear_ratio: [0.0; 2],
    }
    .with_failure_coefficients()
}

const SCATTER_STREAM: u64 = 0x5ca7_7e12_b04d_0001;

/// One bond's strength factor under IDIST `s`.
pub fn scatter(s: Scatter, rng: &mut Rng) -> Real {
    match s {
        Scatter::None => 1.0,
        Scatter::Gaussian(cov) => loop {
            let f = 1.0 + cov * rng.normal();
            if f > 0.05 {
                break f;
            }
        },
        Scatter::Weibull(m) => (-(1.0 - rng.uniform()).ln()).powf(1.0 / m),
    }
}

/// Bonds every pair whose surface gap is at most the MAXGAP limit, stress-free, in pair order.
pub fn create(model: &Model, p: &mut Particles) -> Bonds {
    let reach = model
        .bond
        .gap_limit(model.r_max, model.r_max)
        .max(model.bond.gap_limit(model.r_min, model.r_min));
    let grid = Grid::build(&p.pos, 2.0 * model.r_max + reach.max(0.0));
    let mut pairs = Vec::new();
    grid.for_each_candidate(|i, j| {
        let l0 = (p.pos[j] - p.pos[i]).norm();
        let gap = l0 - p.radius[i] - p.radius[j];
        if gap <= model.bond.gap_limit(p.radius[i], p.radius[j]) {
            pairs.push((i, j, l0));
        }
    });
    if let Some(cap) = model.bond.max_bonds {
        pairs = nearest(pairs, p, cap);
    }
    pairs.sort_by_key(|&(i, j, _)| (i, j));
    let mut bonds = Bonds::default();
    // Its own stream, so that the scatter leaves the packing of a seed unchanged.
    let mut rng = Rng::new(model.seed ^ SCATTER_STREAM);
    for (i, j, l0) in pairs {
        let layer = model.layers.as_ref().is_some_and(|l| {
            let m = Vec3::new(l.angle.cos(), -l.angle.sin(), 0.0);
            (p.pos[i].dot(&m) / l.spacing).floor() != (p.pos[j].dot(&m) / l.spacing).floor()
        });
        let factor = if layer {
            model.layers.as_ref().map_or(1.0, |l| l.strength_factor)
        } else {
            1.0
        } * scatter(model.bond.scatter, &mut rng);
        p.bonds[i] += 1;
        p.bonds[j] += 1;
        bonds.push(model, p, (i, j, l0), layer, factor);
    }
    bonds
}
