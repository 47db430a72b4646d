//! `Bonds`: the parallel bonds of a specimen, their creation by the MAXGAP rule, and the
//! `Crack` log of broken bonds.

use crate::engine::grid::Grid;
use crate::engine::laws::bond::{self, Core, CoreGroup, Mode, Section, State, StateGroup, LANES};
use crate::engine::particles::Particles;
use crate::io::config::{BondDamping, BondLength};
use crate::math::{Real, Vec3};
use crate::model::{Model, Scatter};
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

    /// Drops the bonds at the increasing indices `gone`, keeping the order of the rest.
    pub fn remove(&mut self, gone: &[usize]) {
        let mut next = gone.iter().peekable();
        let kept: Vec<(Core, State, Info)> = (0..self.len())
            .filter(|k| next.next_if_eq(&k).is_none())
            .map(|k| (self.core(k), self.state(k), self.info[k].clone()))
            .collect();
        *self = Bonds::default();
        for (c, s, i) in kept {
            self.append(c, s, i);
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

/// The bonds of each particle, for gathering bond forces in a fixed order: particle `p`'s
/// entries are `2k` (p is bond k's `i`) or `2k + 1` (its `j`), k increasing, which is the
/// order in which a sequential pass over the bonds adds them.
#[derive(Clone, Debug, Default)]
pub struct Incidence {
    start: Vec<u32>,
    entries: Vec<u32>,
}

impl Incidence {
    /// The incidence of `bonds` over `n` particles.
    pub fn new(n: usize, bonds: &Bonds) -> Incidence {
        let mut start = vec![0u32; n + 1];
        for (i, j) in bonds.pairs() {
            start[i as usize + 1] += 1;
            start[j as usize + 1] += 1;
        }
        for p in 0..n {
            start[p + 1] += start[p];
        }
        let mut fill = start[..n].to_vec();
        let mut entries = vec![0u32; 2 * bonds.len()];
        for (k, (i, j)) in bonds.pairs().enumerate() {
            for (end, side) in [(i, 0), (j, 1)] {
                entries[fill[end as usize] as usize] = 2 * k as u32 + side;
                fill[end as usize] += 1;
            }
        }
        Incidence { start, entries }
    }

    /// The entries of particle `p`.
    pub fn of(&self, p: usize) -> &[u32] {
        &self.entries[self.start[p] as usize..self.start[p + 1] as usize]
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
