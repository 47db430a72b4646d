//! The persistent contact list: candidate pairs from a cell grid with a Verlet skin, each with
//! its own constants and shear/rolling history.
//!
//! Bonded pairs are left out while their bond is intact (LS-DYNA PARALLEL = 0); a broken
//! bond's pair is added at once. The list is rebuilt when some particle has moved more than
//! half the skin since the last build; histories survive rebuilds (sorted merge).

use crate::engine::grid::Grid;
use crate::engine::laws::contact::{Params, State};
use crate::engine::particles::Particles;
use crate::math::{Real, Vec3};
use crate::model::Model;

/// A candidate contact between particles `i < j`.
#[derive(Clone, Debug)]
pub struct Pair {
    /// First particle.
    pub i: u32,
    /// Second particle.
    pub j: u32,
    /// Law constants.
    pub params: Params,
    /// History.
    pub state: State,
}

/// All candidate contacts.
#[derive(Clone, Debug, Default)]
pub struct Contacts {
    /// Pairs, sorted by (i, j) after each rebuild; released bond pairs are appended.
    pub pairs: Vec<Pair>,
    /// For each particle, the partners it is bonded to (excluded from contact).
    excluded: Vec<Vec<u32>>,
    /// Positions at the last build.
    pub reference: Vec<Vec3>,
    grid: Grid,
    skin: Real,
    /// Number of rebuilds so far.
    pub rebuilds: u64,
}

/// Contact constants between particles `i` and `j`.
pub fn pair_params(model: &Model, p: &Particles, i: usize, j: usize) -> Params {
    let c = &model.contact;
    let kn = model.contact_kn(p.radius[i], p.radius[j]);
    let kt = c.sheark * kn;
    let m = crate::math::series(p.mass[i], p.mass[j]);
    Params {
        kn,
        kt,
        cn: 2.0 * c.ndamp * (m * kn).sqrt(),
        ct: 2.0 * c.tdamp * (m * kt).sqrt(),
        fric: c.fric,
        fricr: c.fricr,
        r_eff: crate::math::series(p.radius[i], p.radius[j]),
    }
}

impl Contacts {
    /// An empty list; `bonded` pairs are excluded unless PARALLEL = 1.
    pub fn new(model: &Model, p: &Particles, bonded: impl Iterator<Item = (u32, u32)>) -> Contacts {
        let mut excluded = vec![Vec::new(); p.len()];
        if !model.contact.parallel {
            for (i, j) in bonded {
                excluded[i as usize].push(j);
                excluded[j as usize].push(i);
            }
        }
        let mut c = Contacts {
            excluded,
            skin: model.skin,
            ..Default::default()
        };
        c.rebuild(model, p);
        if model.contact.ignore {
            for q in &mut c.pairs {
                let (i, j) = (q.i as usize, q.j as usize);
                let gap = (p.pos[j] - p.pos[i]).norm() - p.radius[i] - p.radius[j];
                q.state.offset = (-gap).max(0.0);
            }
        }
        c
    }

    /// Square of half the skin: a particle that has moved farther since the last build
    /// makes the list stale.
    pub fn half_skin_sq(&self) -> Real {
        0.25 * self.skin * self.skin
    }

    /// Rebuilds the candidate list from the current positions, keeping histories.
    pub fn rebuild(&mut self, model: &Model, p: &Particles) {
        let rmax = p.radius.iter().cloned().fold(0.0, Real::max);
        self.grid.rebuild(&p.pos, 2.0 * rmax + self.skin);
        let mut fresh = Vec::with_capacity(self.pairs.len().max(64));
        let excluded = &self.excluded;
        let skin = self.skin;
        self.grid.for_each_candidate(|i, j| {
            let reach = p.radius[i] + p.radius[j] + skin;
            if (p.pos[j] - p.pos[i]).norm_squared() < reach * reach
                && !excluded[i].contains(&(j as u32))
            {
                fresh.push(Pair {
                    i: i as u32,
                    j: j as u32,
                    params: pair_params(model, p, i, j),
                    state: State::default(),
                });
            }
        });
        fresh.sort_unstable_by_key(|c| (c.i, c.j));
        self.pairs.sort_unstable_by_key(|c| (c.i, c.j));
        let mut old = self.pairs.iter().peekable();
        for c in fresh.iter_mut() {
            while old.peek().is_some_and(|o| (o.i, o.j) < (c.i, c.j)) {
                old.next();
            }
            if let Some(o) = old.peek() {
                if (o.i, o.j) == (c.i, c.j) {
                    c.state = o.state;
                }
            }
        }
        self.pairs = fresh;
        self.reference.clear();
        self.reference.extend_from_slice(&p.pos);
        self.rebuilds += 1;
    }

    /// A bond between `i < j` of initial length `l0` broke: the pair becomes an ordinary
    /// contact candidate now; with IGNORE = 1 it ignores the overlap it had at bonding.
    pub fn release(&mut self, model: &Model, p: &Particles, (i, j): (u32, u32), l0: Real) {
        let was_excluded = self.excluded[i as usize].contains(&j);
        self.excluded[i as usize].retain(|&x| x != j);
        self.excluded[j as usize].retain(|&x| x != i);
        if was_excluded {
            let params = pair_params(model, p, i as usize, j as usize);
            self.pairs.push(Pair {
                i,
                j,
                params,
                state: State {
                    offset: if model.contact.ignore {
                        (p.radius[i as usize] + p.radius[j as usize] - l0).max(0.0)
                    } else {
                        0.0
                    },
                    ..State::default()
                },
            });
        }
    }
}
