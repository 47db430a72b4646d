//! One block's pass over its bonds: forces on the block's own particles added in bond
//! order, the rest left as shares for the blocks that hold them (see
//! [`Blocks`](crate::engine::bonds::Blocks)).

use crate::engine::bonds::Share;
use crate::engine::laws::bond;
use crate::math::{Real, Vec3};

/// One block's part of the bond pass (see [`Blocks`](crate::engine::bonds::Blocks)).
pub struct BlockWork<'a> {
    /// Index of its first bond group.
    pub g0: usize,
    /// Its bond groups' constants.
    pub groups: &'a [bond::CoreGroup],
    /// Its bond groups' states.
    pub states: &'a mut [bond::StateGroup],
    /// Per group: its particles all lie in the block.
    pub inner: &'a [bool],
    /// Its particles.
    pub sink: Sink<'a>,
    /// Its share slots.
    pub shares: &'a mut [Share],
}

/// Runs the bond groups of one block (of `total` bonds in all): forces on the block's
/// particles added in bond order, the rest left as shares; returns the broken bonds.
#[inline(never)]
pub fn block_pass(
    w: BlockWork,
    motion: &bond::Motion,
    dt: Real,
    total: usize,
) -> Vec<(usize, bond::Mode, Vec3)> {
    let mut slot = w.shares.iter_mut();
    let mut share = |to: usize, force: Vec3, torque: Vec3| {
        *slot.next().expect("a slot per share") = Share {
            to: to as u32,
            force,
            torque,
        }
    };
    let mut gone = Vec::new();
    let mut res = [bond::Forces::default(); bond::LANES];
    let mut at = w.sink;
    let groups = w.groups.iter().zip(w.states.iter_mut()).zip(w.inner);
    for (g, ((c, s), &inner)) in groups.enumerate() {
        let g = w.g0 + g;
        let res = &mut res[..(total - g * bond::LANES).min(bond::LANES)];
        let breaks = bond::update(c, s, motion, dt, res);
        // Most groups lie inside their block: their lanes take no test of where they add.
        if inner {
            at.add::<true>(c, g, res, &breaks, (motion.pos, &mut gone), &mut share);
        } else {
            at.add::<false>(c, g, res, &breaks, (motion.pos, &mut gone), &mut share);
        }
    }
    gone
}

/// Where one block's bond forces go: its particles from `first` on.
pub struct Sink<'a> {
    /// The first particle of the block.
    pub first: usize,
    /// Force on the block's particles [N].
    pub force: &'a mut [Vec3],
    /// Torque on the block's particles [N m].
    pub torque: &'a mut [Vec3],
}

impl Sink<'_> {
    /// The block's index of particle `q`, if it holds it (`INNER`: it does).
    #[inline(always)]
    fn local<const INNER: bool>(&self, q: usize) -> Option<usize> {
        if INNER {
            Some(q - self.first)
        } else {
            q.checked_sub(self.first).filter(|&x| x < self.force.len())
        }
    }

    /// Adds a share addressed to this block.
    #[inline(always)]
    pub fn take(&mut self, r: &Share) {
        let x = r.to as usize - self.first;
        self.force[x] += r.force;
        self.torque[x] += r.torque;
    }

    /// Adds the forces `res` of group `c` (number `g`) to its particles in the block, the
    /// others to shares; logs its broken bonds (bond, mode, bond point from `pos`) in `gone`.
    /// A broken bond adds nothing here, and its (zero) shares change no bit of a non-zero sum.
    #[inline(always)]
    fn add<const INNER: bool>(
        &mut self,
        c: &bond::CoreGroup,
        g: usize,
        res: &[bond::Forces],
        breaks: &[bond::Break; bond::LANES],
        (pos, gone): (&[Vec3], &mut Vec<(usize, bond::Mode, Vec3)>),
        share: &mut impl FnMut(usize, Vec3, Vec3),
    ) {
        for (l, r) in res.iter().enumerate() {
            let (i, j) = (c.i[l] as usize, c.j[l] as usize);
            if let Some((mode, arm)) = breaks[l] {
                gone.push((g * bond::LANES + l, mode, pos[i] + arm));
                if !INNER {
                    if self.local::<false>(i).is_none() {
                        share(i, r.force, r.torque[0]);
                    }
                    if self.local::<false>(j).is_none() {
                        share(j, -r.force, -r.torque[1]);
                    }
                }
                continue;
            }
            match self.local::<INNER>(i) {
                Some(x) => {
                    self.force[x] += r.force;
                    self.torque[x] += r.torque[0];
                }
                None => share(i, r.force, r.torque[0]),
            }
            match self.local::<INNER>(j) {
                Some(x) => {
                    self.force[x] -= r.force;
                    self.torque[x] -= r.torque[1];
                }
                None => share(j, -r.force, -r.torque[1]),
            }
        }
    }
}
