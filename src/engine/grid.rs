//! A uniform cell grid over a point set: O(N) search for all pairs closer than a cutoff.

use crate::math::{Real, Vec3};

/// Points binned into cubic cells (counting sort, compressed rows).
#[derive(Clone, Debug, Default)]
pub struct Grid {
    origin: Vec3,
    inv_cell: Real,
    dims: [usize; 3],
    start: Vec<u32>,
    items: Vec<u32>,
    cell_of: Vec<u32>,
}

impl Grid {
    /// Bins `pos` into cells of edge `cell` (at least the largest pair cutoff).
    pub fn build(pos: &[Vec3], cell: Real) -> Grid {
        let mut g = Grid::default();
        g.rebuild(pos, cell);
        g
    }

    /// Rebuilds in place, reusing the buffers.
    pub fn rebuild(&mut self, pos: &[Vec3], cell: Real) {
        let mut lo = Vec3::repeat(Real::INFINITY);
        let mut hi = Vec3::repeat(Real::NEG_INFINITY);
        for p in pos {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        if pos.is_empty() {
            lo = Vec3::zeros();
            hi = Vec3::zeros();
        }
        self.origin = lo;
        self.inv_cell = 1.0 / cell;
        for k in 0..3 {
            self.dims[k] = (((hi[k] - lo[k]) * self.inv_cell).floor() as usize + 1).min(1 << 10);
        }
        let ncell = self.dims[0] * self.dims[1] * self.dims[2];
        self.start.clear();
        self.start.resize(ncell + 1, 0);
        self.cell_of.clear();
        for p in pos {
            let c = self.cell_index(self.coords(p));
            self.cell_of.push(c as u32);
            self.start[c + 1] += 1;
        }
        for c in 0..ncell {
            self.start[c + 1] += self.start[c];
        }
        self.items.clear();
        self.items.resize(pos.len(), 0);
        let mut fill: Vec<u32> = self.start[..ncell].to_vec();
        for (i, &c) in self.cell_of.iter().enumerate() {
            self.items[fill[c as usize] as usize] = i as u32;
            fill[c as usize] += 1;
        }
    }

    fn coords(&self, p: &Vec3) -> [usize; 3] {
        let mut c = [0; 3];
        for k in 0..3 {
            let x = ((p[k] - self.origin[k]) * self.inv_cell).floor();
            c[k] = (x.max(0.0) as usize).min(self.dims[k] - 1);
        }
        c
    }

    fn cell_index(&self, c: [usize; 3]) -> usize {
        (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]
    }

    /// Calls `f(i)` for every point in the cells around `q` (the caller tests the distance).
    pub fn for_each_near(&self, q: &Vec3, mut f: impl FnMut(usize)) {
        let c = self.coords(q);
        for dz in -1i64..=1 {
            for dy in -1i64..=1 {
                for dx in -1i64..=1 {
                    let (x, y, z) = (c[0] as i64 + dx, c[1] as i64 + dy, c[2] as i64 + dz);
                    if x < 0
                        || y < 0
                        || z < 0
                        || x >= self.dims[0] as i64
                        || y >= self.dims[1] as i64
                        || z >= self.dims[2] as i64
                    {
                        continue;
                    }
                    let d = self.cell_index([x as usize, y as usize, z as usize]);
                    for &i in &self.items[self.start[d] as usize..self.start[d + 1] as usize] {
                        f(i as usize);
                    }
                }
            }
        }
    }

    /// Calls `f(i, j)` once for every pair i < j whose cells are neighbours, in a fixed order.
    ///
    /// The caller tests the actual distance; the cell edge bounds the reach.
    pub fn for_each_candidate(&self, mut f: impl FnMut(usize, usize)) {
        let [nx, ny, nz] = self.dims;
        for cz in 0..nz {
            for cy in 0..ny {
                for cx in 0..nx {
                    let c = self.cell_index([cx, cy, cz]);
                    let own = &self.items[self.start[c] as usize..self.start[c + 1] as usize];
                    for dz in -1i64..=1 {
                        for dy in -1i64..=1 {
                            for dx in -1i64..=1 {
                                let (x, y, z) = (cx as i64 + dx, cy as i64 + dy, cz as i64 + dz);
                                if x < 0
                                    || y < 0
                                    || z < 0
                                    || x >= nx as i64
                                    || y >= ny as i64
                                    || z >= nz as i64
                                {
                                    continue;
                                }
                                let d = self.cell_index([x as usize, y as usize, z as usize]);
                                if d < c {
                                    continue;
                                }
                                let other =
                                    &self.items[self.start[d] as usize..self.start[d + 1] as usize];
                                for &i in own {
                                    for &j in other {
                                        if d > c || j > i {
                                            let (a, b) = if i < j { (i, j) } else { (j, i) };
                                            f(a as usize, b as usize);
                                        }
                                    }
                                }
                            }
                        }
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn finds_exactly_the_brute_force_pairs() {
        let mut rng = Rng::new(3);
        let pos: Vec<Vec3> = (0..400)
            .map(|_| Vec3::new(rng.uniform(), rng.uniform(), 0.3 * rng.uniform()))
            .collect();
        let cut = 0.08;
        let grid = Grid::build(&pos, cut);
        let mut found = Vec::new();
        grid.for_each_candidate(|i, j| {
            if (pos[i] - pos[j]).norm() < cut {
                found.push((i, j));
            }
        });
        found.sort();
        let mut brute = Vec::new();
        for i in 0..pos.len() {
            for j in i + 1..pos.len() {
                if (pos[i] - pos[j]).norm() < cut {
                    brute.push((i, j));
                }
            }
        }
        assert!(!brute.is_empty());
        assert_eq!(found, brute);
    }
}
