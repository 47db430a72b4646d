//! Failure-mode classification from broken-bond positions (reference notes ../shared/reference/model.md 3.6).
//!
//! Points are broken-bond centres in disc units: û = x / R across the loaded diameter,
//! v̂ = y / R along it, both from the disc centre at the time of the break (it sinks by half
//! the platen travel when the top platen alone moves). Points with |v̂| > 0.85 lie in the
//! platen contact zones: they count toward crushing but are left out of the crack fit. The
//! others are joined into clusters (connected components of the graph linking points closer
//! than `link`, 3D distance), and each cluster with at least 5 points and 5 % of the
//! non-contact points is fitted by PCA in the (û, v̂) plane: angle θ of its main axis to the
//! loading axis, span along v̂, mean offset ū, lateral RMS about the axis.
//!
//! The central zone |v̂| < 0.7 is cut into 7 slices across the load. In each slice a
//! cluster's points, sorted by û and split at gaps wider than `link`, form its crack traces
//! (3 points or more). A cluster is a through-crack when it has a trace in every slice and
//! at least 80 % of the bonds whose particles lie on either side of a trace are broken, or
//! when the disc has come apart into two central pieces or more (below): the disc is cut,
//! not merely damaged. It is a central crack when it is a through-crack
//! with |θ| ≤ 15°, |ū| ≤ 0.15, a point in the central box |û|, |v̂| < 0.2 and a span ≥ 1.2.
//!
//! The cracks cut the disc into pieces: connected components of the intact-bond graph, at
//! their positions now (counted only where all bonds, broken or not, make one piece). A piece of at least 5 particles whose centroid lies in the central
//! zone and which reaches ≥ 0.6 R along v̂ is a central piece; two halves make two, and a
//! sliver cut out between two sub-parallel cracks a third. A wedge loosened under a platen
//! is no central piece.
//!
//! Labels, after the rock-mechanics usage (Basu et al. 2013): `central-multiple` = a
//! central crack plus sub-parallel cracks or branches in the central zone, i.e. two
//! neighbouring slices that each hold two or more traces, another cluster spanning ≥ 0.6,
//! or three central pieces or more;
//! `central-layer-activation` = a central crack plus a cluster within 10° of the layer
//! direction made of ≥ 60 % layer bonds; `central` = a central crack alone; `non-central` =
//! a through-crack that is not central (offset, curved or inclined); `none` otherwise (the
//! disc did not split). `crushing` is flagged when > 25 % of broken bonds lie in the
//! contact zones or the first 10 % of breaks lie at a mean |v̂| > 0.6.
//!
//! A disc the run found cut through stays split ([`settle`]): if the end state no longer
//! shows the cut, the report keeps the split and the mode of the moment it was cut.

use crate::engine::bonds::Crack;
use crate::engine::grid::Grid;
use crate::math::{Real, Vec3};
use serde::Serialize;

pub use crate::measure::FailureMode;

/// Fit of one crack cluster.
#[derive(Clone, Debug, Serialize)]
pub struct Cluster {
    /// Broken bonds in it.
    pub points: usize,
    /// Angle of the main axis to the loading axis [deg], in (-90, 90].
    pub angle_deg: Real,
    /// Extent along the loading axis, in disc radii.
    pub span: Real,
    /// Mean û.
    pub offset: Real,
    /// Lateral RMS about the main axis, in disc radii.
    pub rms: Real,
    /// It is a central crack.
    pub central: bool,
    /// Fraction of its bonds that crossed a weak layer.
    pub layer_fraction: Real,
    /// Broken share of the bonds across its traces (a through-crack cuts ≥ 80 %).
    pub cut: Real,
}

/// The classification and what it rests on.
#[derive(Clone, Debug, Serialize)]
pub struct FailureReport {
    /// The label.
    pub mode: FailureMode,
    /// Significant clusters, largest first.
    pub clusters: Vec<Cluster>,
    /// Local crushing at the platens.
    pub crushing: bool,
    /// Fraction of broken bonds in the platen contact zones.
    pub contact_zone_fraction: Real,
    /// |v̂| of the centroid of the first 10 % of breaks (0 = centre, 1 = platen).
    pub initiation_height: Real,
    /// A crack cuts through the central zone: some cluster has a trace in every slice and
    /// ≥ 80 % of the bonds across its traces are broken.
    pub split: bool,
    /// `split` and `mode` are those of the moment the disc was first cut through, because
    /// the end state no longer shows the cut ([`settle`]).
    pub mode_at_cut: bool,
    /// Central pieces: the disc's pieces that reach across the central zone (module doc).
    pub pieces: usize,
}

/// The final report of a disc: `end`, the classification of the end state, unless the
/// in-run test found the disc cut through (`at_cut`, its classification then) and `end` no
/// longer shows it; then `end` with the split and the mode of `at_cut`. A disc once cut stays
/// cut (broken bonds do not heal), yet 0.3 mm later the bonds across its traces can be less
/// than 80 % broken (most likely as later cracks join the cluster and move its traces).
pub fn settle(end: FailureReport, at_cut: Option<&FailureReport>) -> FailureReport {
    match at_cut {
        Some(c) if !end.split => FailureReport {
            mode: c.mode,
            split: true,
            mode_at_cut: true,
            ..end
        },
        _ => end,
    }
}

/// Classification thresholds and the disc frame.
#[derive(Clone, Copy, Debug)]
pub struct Thresholds {
    /// Link distance of the cluster graph [m].
    pub link: Real,
    /// Direction of weak layers to the loading axis [rad], if any.
    pub layer_angle: Option<Real>,
    /// Disc radius R [m].
    pub radius: Real,
    /// y of the disc centre before loading [m].
    pub centre_y: Real,
    /// How far the centre sinks per unit of platen travel
    /// ([`Moving::sink`](crate::readings::Moving::sink)).
    pub sink: Real,
}

impl Thresholds {
    /// (û, v̂) of a point at `at` when the platens have closed by `travel`.
    fn uv(&self, at: Vec3, travel: Real) -> (Real, Real) {
        (
            at.x / self.radius,
            (at.y - self.centre_y + self.sink * travel) / self.radius,
        )
    }
}

/// The damage state to classify.
#[derive(Clone, Copy, Debug)]
pub struct Damage<'a> {
    /// Broken bonds, in order of breaking.
    pub cracks: &'a [Crack],
    /// Particle centres now [m].
    pub pos: &'a [Vec3],
    /// Intact bonds (particle pairs).
    pub intact: &'a [(u32, u32)],
    /// Platen travel now [m].
    pub travel: Real,
}

/// Disjoint sets over `0..n` (union-find): each set's root is its smallest member.
struct Forest(Vec<usize>);

impl Forest {
    fn new(n: usize) -> Forest {
        Forest((0..n).collect())
    }

    /// The root of `i`'s set.
    fn root(&mut self, mut i: usize) -> usize {
        let p = &mut self.0;
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }

    /// Joins the sets of `i` and `j`.
    fn join(&mut self, i: usize, j: usize) {
        let (a, b) = (self.root(i), self.root(j));
        if a != b {
            self.0[a.max(b)] = a.min(b);
        }
    }
}

/// Groups points into connected components of the `link`-distance graph; returns member lists.
fn components(pts: &[Vec3], link: Real) -> Vec<Vec<usize>> {
    let mut forest = Forest::new(pts.len());
    let grid = Grid::build(pts, link);
    grid.for_each_candidate(|i, j| {
        if (pts[i] - pts[j]).norm() < link {
            forest.join(i, j);
        }
    });
    let mut groups: Vec<Vec<usize>> = vec![Vec::new(); pts.len()];
    for i in 0..pts.len() {
        groups[forest.root(i)].push(i);
    }
    groups.retain(|g| !g.is_empty());
    groups.sort_by_key(|g| std::cmp::Reverse(g.len()));
    groups
}

fn fit(uv: &[(Real, Real)], layer: &[bool], members: &[usize]) -> Cluster {
    let n = members.len() as Real;
    let (mu, mv) = members
        .iter()
        .fold((0.0, 0.0), |(a, b), &k| (a + uv[k].0, b + uv[k].1));
    let (mu, mv) = (mu / n, mv / n);
    let (mut suu, mut svv, mut suv) = (0.0, 0.0, 0.0);
    for &k in members {
        let (du, dv) = (uv[k].0 - mu, uv[k].1 - mv);
        suu += du * du;
        svv += dv * dv;
        suv += du * dv;
    }
    // Main axis of the 2x2 covariance; angle measured from the v̂ (loading) axis.
    let phi = 0.5 * (2.0 * suv).atan2(suu - svv);
    let (au, av) = (phi.cos(), phi.sin());
    let mut angle = (au.atan2(av)).to_degrees();
    if angle > 90.0 {
        angle -= 180.0;
    } else if angle <= -90.0 {
        angle += 180.0;
    }
    let rms = (members
        .iter()
        .map(|&k| {
            let (du, dv) = (uv[k].0 - mu, uv[k].1 - mv);
            let lateral = -du * av + dv * au;
            lateral * lateral
        })
        .sum::<Real>()
        / n)
        .sqrt();
    let (lo, hi) = members
        .iter()
        .fold((Real::INFINITY, Real::NEG_INFINITY), |(a, b), &k| {
            (a.min(uv[k].1), b.max(uv[k].1))
        });
    let in_box = members
        .iter()
        .any(|&k| uv[k].0.abs() < 0.2 && uv[k].1.abs() < 0.2);
    let span = hi - lo;
    Cluster {
        points: members.len(),
        angle_deg: angle,
        span,
        offset: mu,
        rms,
        central: angle.abs() <= 15.0 && mu.abs() <= 0.15 && in_box && span >= 1.2,
        layer_fraction: members.iter().filter(|&&k| layer[k]).count() as Real / n,
        cut: 0.0,
    }
}

/// Half-height of the central zone, in R: sub-parallel cracks and branches are counted
/// there, and a through-crack has to cross all of it.
const ZONE: Real = 0.7;
/// Slices across the loading axis in the central zone, each 0.2 R high.
const SLICES: usize = 7;
/// Fewest points of a crack trace in one slice.
const TRACE_POINTS: usize = 3;
/// Broken share of the bonds across a crack's traces that makes it a through-crack.
const CUT: Real = 0.8;

/// Fewest particles of a central piece.
const PIECE: usize = 5;
/// Extent along v̂ of a second crack or a central piece, in R (reference notes ../shared/reference/model.md §3.6).
const SECOND_SPAN: Real = 0.6;

/// Central pieces of `d` held together by `bonds`: components of their graph of at least
/// [`PIECE`] particles, centroid within the central zone, reaching [`SECOND_SPAN`] along v̂.
fn pieces(d: &Damage, th: &Thresholds, bonds: impl Iterator<Item = (u32, u32)>) -> usize {
    let n = d.pos.len();
    let mut forest = Forest::new(n);
    for (i, j) in bonds {
        forest.join(i as usize, j as usize);
    }
    // Per root: particle count, sum of v̂, lowest and highest v̂.
    let mut acc = vec![(0usize, 0.0, Real::INFINITY, Real::NEG_INFINITY); n];
    for k in 0..n {
        let v = th.uv(d.pos[k], d.travel).1;
        let a = &mut acc[forest.root(k)];
        *a = (a.0 + 1, a.1 + v, a.2.min(v), a.3.max(v));
    }
    acc.iter()
        .filter(|&&(m, sum, lo, hi)| {
            m >= PIECE && (sum / m as Real).abs() < ZONE && hi - lo >= SECOND_SPAN
        })
        .count()
}

/// The slice of the central zone holding v̂, if any.
fn slice(v: Real) -> Option<usize> {
    (v.abs() < ZONE)
        .then(|| (((v + ZONE) / (2.0 * ZONE) * SLICES as Real) as usize).min(SLICES - 1))
}

/// Crack traces of `members` in each slice: the points' û sorted and split wherever two
/// neighbours lie more than `gap` apart; each trace of `TRACE_POINTS` or more is given by
/// its median û.
fn traces(uv: &[(Real, Real)], members: &[usize], gap: Real) -> Vec<Vec<Real>> {
    let mut by_slice = vec![Vec::new(); SLICES];
    for &k in members {
        if let Some(s) = slice(uv[k].1) {
            by_slice[s].push(uv[k].0);
        }
    }
    by_slice
        .into_iter()
        .map(|mut us| {
            us.sort_by(Real::total_cmp);
            let mut out = Vec::new();
            let mut from = 0;
            for k in 1..=us.len() {
                if k == us.len() || us[k] - us[k - 1] > gap {
                    if k - from >= TRACE_POINTS {
                        out.push(us[from + (k - from) / 2]);
                    }
                    from = k;
                }
            }
            out
        })
        .collect()
}

/// Broken share of the bonds, intact or broken, whose two particles lie on either side of
/// one of the `traces` in the slice of their midpoint (0 when some slice has no trace).
fn cut(d: &Damage, th: &Thresholds, traces: &[Vec<Real>]) -> Real {
    if traces.iter().any(Vec::is_empty) {
        return 0.0;
    }
    let across = |(i, j): (u32, u32)| {
        let (a, b) = (
            th.uv(d.pos[i as usize], d.travel),
            th.uv(d.pos[j as usize], d.travel),
        );
        slice(0.5 * (a.1 + b.1))
            .is_some_and(|s| traces[s].iter().any(|&u| (a.0 - u) * (b.0 - u) < 0.0))
    };
    let broken = d.cracks.iter().filter(|c| across((c.i, c.j))).count();
    let intact = d.intact.iter().filter(|&&b| across(b)).count();
    if broken == 0 {
        0.0
    } else {
        broken as Real / (broken + intact) as Real
    }
}

/// Classifies the failure of a disc from its damage (the module doc gives the rules).
pub fn classify(d: &Damage, th: Thresholds) -> FailureReport {
    let pts: Vec<Vec3> = d
        .cracks
        .iter()
        .map(|c| Vec3::new(c.position[0], c.position[1], c.position[2]))
        .collect();
    let uv: Vec<(Real, Real)> = d
        .cracks
        .iter()
        .zip(&pts)
        .map(|(c, &p)| th.uv(p, c.displacement))
        .collect();
    let layer: Vec<bool> = d.cracks.iter().map(|c| c.layer).collect();
    let inner: Vec<usize> = (0..pts.len()).filter(|&k| uv[k].1.abs() <= 0.85).collect();
    let contact_zone_fraction = if pts.is_empty() {
        0.0
    } else {
        1.0 - inner.len() as Real / pts.len() as Real
    };
    let first = (pts.len() / 10).max(1).min(pts.len());
    let initiation_height = if pts.is_empty() {
        0.0
    } else {
        uv[..first].iter().map(|p| p.1.abs()).sum::<Real>() / first as Real
    };
    let gap = th.link / th.radius;
    let inner_pts: Vec<Vec3> = inner.iter().map(|&k| pts[k]).collect();
    let min_points = 5.max((0.05 * inner.len() as Real).ceil() as usize);
    // Two central pieces or more: the intact bonds no longer hold together a disc that its
    // bonds, broken or not, held as one piece.
    let pieces = pieces(d, &th, d.intact.iter().copied());
    let whole = self::pieces(
        d,
        &th,
        d.intact
            .iter()
            .copied()
            .chain(d.cracks.iter().map(|c| (c.i, c.j))),
    );
    let apart = pieces >= 2 && whole <= 1;
    let clusters: Vec<Cluster> = components(&inner_pts, th.link)
        .into_iter()
        .filter(|g| g.len() >= min_points)
        .map(|g| {
            let g: Vec<usize> = g.into_iter().map(|k| inner[k]).collect();
            let mut c = fit(&uv, &layer, &g);
            c.cut = cut(d, &th, &traces(&uv, &g, gap));
            c.central &= c.cut >= CUT || apart;
            c
        })
        .collect();
    let split = apart || clusters.iter().any(|c| c.cut >= CUT);
    // Slices where the central zone holds two or more crack traces, in runs of neighbours.
    let doubled = traces(&uv, &inner, gap)
        .iter()
        .map(|t| t.len() >= 2)
        .collect::<Vec<bool>>();
    let branched = doubled.windows(2).any(|w| w[0] && w[1]);
    let central = clusters.iter().position(|c| c.central);
    let layered = |c: &Cluster| {
        th.layer_angle.is_some_and(|a| {
            let d = (c.angle_deg - a.to_degrees()).rem_euclid(180.0);
            d.min(180.0 - d) <= 10.0 && c.layer_fraction >= 0.6
        })
    };
    let mode = match central {
        Some(k) => {
            let mut others = clusters.iter().enumerate().filter(|&(m, _)| m != k);
            if others.clone().any(|(_, c)| layered(c)) {
                FailureMode::CentralLayerActivation
            } else if branched
                || (apart && pieces >= 3)
                || others.any(|(_, c)| c.span >= SECOND_SPAN)
            {
                FailureMode::CentralMultiple
            } else {
                FailureMode::Central
            }
        }
        None if split => FailureMode::NonCentral,
        None => FailureMode::None,
    };
    FailureReport {
        mode,
        clusters,
        crushing: contact_zone_fraction > 0.25 || initiation_height > 0.6,
        contact_zone_fraction,
        initiation_height,
        split,
        mode_at_cut: false,
        pieces,
    }
}

#[cfg(test)]
mod tests;
