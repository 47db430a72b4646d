//! The classifier on constructed damage states: lattices cut by given cracks, both ways.
use super::*;
use crate::engine::laws::bond::Mode;

const MM: Real = 1e-3;
const TH: Thresholds = Thresholds {
    link: 5.0 * MM,
    layer_angle: None,
    radius: 25.0 * MM,
    centre_y: 0.0,
    sink: 0.5,
};

/// A constructed damage state: every bond is horizontal, 2 mm long.
#[derive(Default)]
struct Set {
    cracks: Vec<Crack>,
    pos: Vec<Vec3>,
    intact: Vec<(u32, u32)>,
    travel: Real,
}

impl Set {
    fn pair(&mut self, x: Real, y: Real) -> (u32, u32) {
        let k = self.pos.len() as u32;
        self.pos.push(Vec3::new(x - MM, y, 0.0));
        self.pos.push(Vec3::new(x + MM, y, 0.0));
        (k, k + 1)
    }
    /// A broken bond centred at (x, y) [m].
    fn broken(&mut self, x: Real, y: Real) -> &mut Self {
        let (i, j) = self.pair(x, y);
        self.cracks.push(Crack {
            step: 0,
            time: 0.0,
            displacement: self.travel,
            position: [x, y, 0.0],
            mode: Mode::Tension,
            layer: false,
            i,
            j,
        });
        self
    }
    /// An intact bond centred at (x, y) [m].
    fn intact(&mut self, x: Real, y: Real) -> &mut Self {
        let b = self.pair(x, y);
        self.intact.push(b);
        self
    }
    /// `n` broken bonds evenly from (x0, y0) to (x1, y1) [mm].
    fn line(&mut self, (x0, y0): (Real, Real), (x1, y1): (Real, Real), n: usize) -> &mut Self {
        for k in 0..n {
            let t = k as Real / (n - 1) as Real;
            self.broken((x0 + t * (x1 - x0)) * MM, (y0 + t * (y1 - y0)) * MM);
        }
        self
    }
    fn classify(&self, th: Thresholds) -> FailureReport {
        let d = Damage {
            cracks: &self.cracks,
            pos: &self.pos,
            intact: &self.intact,
            travel: self.travel,
        };
        classify(&d, th)
    }
    fn mode(&self) -> FailureMode {
        self.classify(TH).mode
    }
}

/// A segment between two points (mm).
type Segment = ((Real, Real), (Real, Real));

/// A disc of radius 24 mm as a square lattice of particles 1 mm apart, each bonded to its
/// four neighbours; a bond crossing one of the `cuts` is broken.
fn lattice(cuts: &[Segment]) -> Set {
    let cross = |p: (Real, Real), q: (Real, Real), (a, b): Segment| {
        let side = |o: (Real, Real), x: (Real, Real), y: (Real, Real)| {
            ((x.0 - o.0) * (y.1 - o.1) - (x.1 - o.1) * (y.0 - o.0)).signum()
        };
        side(p, q, a) != side(p, q, b) && side(a, b, p) != side(a, b, q)
    };
    let mut s = Set::default();
    let mut at = std::collections::HashMap::new();
    for i in -24..24 {
        for j in -24..24 {
            let (x, y) = (i as Real + 0.5, j as Real + 0.5);
            if x * x + y * y <= 24.0 * 24.0 {
                at.insert((i, j), s.pos.len() as u32);
                s.pos.push(Vec3::new(x * MM, y * MM, 0.0));
            }
        }
    }
    let mut keys: Vec<_> = at.keys().copied().collect();
    keys.sort();
    for (i, j) in keys {
        for (di, dj) in [(1, 0), (0, 1)] {
            let (Some(&a), Some(&b)) = (at.get(&(i, j)), at.get(&(i + di, j + dj))) else {
                continue;
            };
            let (p, q) = (s.pos[a as usize] / MM, s.pos[b as usize] / MM);
            if cuts.iter().any(|&c| cross((p.x, p.y), (q.x, q.y), c)) {
                let m = 0.5 * (s.pos[a as usize] + s.pos[b as usize]);
                s.cracks.push(Crack {
                    step: 0,
                    time: 0.0,
                    displacement: 0.0,
                    position: [m.x, m.y, 0.0],
                    mode: Mode::Tension,
                    layer: false,
                    i: a,
                    j: b,
                });
            } else {
                s.intact.push((a, b));
            }
        }
    }
    s
}

#[test]
fn a_sliver_cut_out_beside_the_central_crack_makes_it_central_multiple() {
    // Two cracks 2 mm apart, platen to platen: closer than the link distance, so one
    // cluster with one trace a slice, yet the strip between them is a piece of its own.
    let s = lattice(&[((0.0, -30.0), (0.0, 30.0)), ((2.0, -30.0), (2.0, 30.0))]);
    let r = s.classify(TH);
    assert_eq!(r.clusters.len(), 1, "{r:?}");
    assert_eq!(r.pieces, 3, "{r:?}");
    assert_eq!(r.mode, FailureMode::CentralMultiple, "{r:?}");
    // The main crack alone leaves the two halves.
    let one = lattice(&[((0.0, -30.0), (0.0, 30.0))]).classify(TH);
    assert_eq!((one.pieces, one.mode), (2, FailureMode::Central), "{one:?}");
}

#[test]
fn a_crack_wandering_across_a_band_splits_the_disc_by_its_pieces() {
    // A zigzag 5 mm either side of the diameter, turning every 6 mm: the slices' median
    // traces cross it, so the broken share across them stays low, yet the disc is in two.
    let zig: Vec<((Real, Real), (Real, Real))> = (0..10)
        .map(|k| {
            let x = |k: i32| if k % 2 == 0 { -5.0 } else { 5.0 };
            let y = |k: i32| -30.0 + 6.0 * k as Real;
            ((x(k), y(k)), (x(k + 1), y(k + 1)))
        })
        .collect();
    let r = lattice(&zig).classify(TH);
    assert!(r.clusters[0].cut < CUT, "{r:?}");
    assert_eq!(r.pieces, 2, "{r:?}");
    assert!(r.split, "{r:?}");
}

#[test]
fn wedges_loosened_under_the_platens_leave_a_central_crack_central() {
    // Fans from the platen edges to the crack 5 mm below each platen cut out wedges.
    let s = lattice(&[
        ((0.0, -30.0), (0.0, 30.0)),
        ((-6.0, 25.0), (0.0, 19.0)),
        ((6.0, 25.0), (0.0, 19.0)),
        ((-6.0, -25.0), (0.0, -19.0)),
        ((6.0, -25.0), (0.0, -19.0)),
    ]);
    let r = s.classify(TH);
    assert_eq!(r.pieces, 2, "{r:?}");
    assert_eq!(r.mode, FailureMode::Central, "{r:?}");
}

fn diameter() -> Set {
    let mut s = Set::default();
    s.line((0.0, -24.0), (0.0, 24.0), 60);
    s
}

#[test]
fn a_mode_leads_only_when_seen_more_often_than_each_other_mode() {
    use FailureMode::*;
    assert!(!Central.leads([]));
    assert!(CentralMultiple.leads([CentralMultiple, Central, CentralMultiple]));
    assert!(!Central.leads([CentralMultiple, Central, CentralMultiple]));
    // A tie leads for neither, though `most_frequent` labels it `central`.
    assert!(!Central.leads([CentralMultiple, Central]));
    assert!(!CentralMultiple.leads([CentralMultiple, Central]));
    // A plurality leads: 2 against 1 and 1.
    assert!(Central.leads([Central, NonCentral, Central, CentralMultiple]));
    assert!(!NonCentral.leads([Central, Central]));
}

#[test]
fn the_most_frequent_mode_wins_and_a_tie_goes_to_the_first_label() {
    use FailureMode::*;
    assert_eq!(FailureMode::most_frequent([]), Option::None);
    assert_eq!(
        FailureMode::most_frequent([CentralMultiple, Central, CentralMultiple]),
        Some(CentralMultiple)
    );
    // "central" < "central-multiple" < "non-central", whatever the order of the seeds.
    assert_eq!(
        FailureMode::most_frequent([CentralMultiple, Central]),
        Some(Central)
    );
    assert_eq!(
        FailureMode::most_frequent([NonCentral, CentralMultiple, CentralMultiple, NonCentral]),
        Some(CentralMultiple)
    );
}

#[test]
fn a_straight_crack_on_the_loaded_diameter_is_central() {
    let r = diameter().classify(TH);
    assert_eq!(r.mode, FailureMode::Central, "{r:?}");
    assert!(r.split);
    assert_eq!(r.clusters[0].cut, 1.0);
}

#[test]
fn a_disc_once_cut_stays_split_with_the_mode_it_was_cut_in() {
    let s = diameter();
    let at_cut = s.classify(TH);
    // Later: as many intact bonds across the crack as broken ones leave it 50 % cut.
    let mut later = diameter();
    for k in 0..60 {
        later.intact(0.0, (-24.0 + 48.0 * k as Real / 59.0) * MM);
    }
    let end = later.classify(TH);
    assert!(!end.split && end.mode == FailureMode::None, "{end:?}");
    let r = settle(end.clone(), Some(&at_cut));
    assert!(r.split && r.mode_at_cut, "{r:?}");
    assert_eq!(r.mode, FailureMode::Central);
    assert_eq!(r.clusters.len(), end.clusters.len());
    // The end state stands when it shows the cut itself, or when there was none in-run.
    let again = settle(at_cut.clone(), Some(&at_cut));
    assert!(again.split && !again.mode_at_cut);
    assert!(!settle(end, None).split);
}

#[test]
fn a_second_sub_parallel_crack_makes_it_central_multiple() {
    let mut s = diameter();
    s.line((12.0, -15.0), (12.0, 15.0), 30);
    assert_eq!(s.mode(), FailureMode::CentralMultiple);
}

#[test]
fn a_branch_joined_to_the_main_crack_makes_it_central_multiple() {
    // One connected cluster: the branch leaves the diameter at 3 mm and runs 59° off it.
    let mut s = diameter();
    s.line((0.0, 3.0), (20.0, 15.0), 20);
    let r = s.classify(TH);
    assert_eq!(r.clusters.len(), 1, "{r:?}");
    assert_eq!(r.mode, FailureMode::CentralMultiple, "{r:?}");
}

#[test]
fn isolated_breaks_beside_a_central_crack_leave_it_central() {
    let mut s = diameter();
    for k in 0..12 {
        let (x, y) = (
            if k % 2 == 0 { 14.0 } else { -14.0 },
            -16.5 + 3.0 * k as Real,
        );
        s.broken(x * MM, y * MM);
    }
    assert_eq!(s.mode(), FailureMode::Central);
}

#[test]
fn an_offset_crack_is_non_central_and_scatter_is_none() {
    let mut off = Set::default();
    off.line((10.0, -20.0), (10.0, 20.0), 40);
    assert_eq!(off.mode(), FailureMode::NonCentral);
    let mut scatter = Set::default();
    for k in 0..30 {
        let x = 20.0 * ((k * 7 % 30) as Real / 30.0 - 0.5);
        let y = 4.0 * ((k * 13 % 30) as Real / 30.0 - 0.5) + if k % 2 == 0 { 20.0 } else { -20.0 };
        scatter.broken(x * MM, y * MM);
    }
    let r = scatter.classify(TH);
    assert_eq!(r.mode, FailureMode::None, "{r:?}");
    assert!(!r.split);
}

#[test]
fn diffuse_damage_spanning_the_disc_with_intact_bonds_across_it_is_no_split() {
    // A 16 mm wide band of breaks from platen to platen; every row keeps an intact bond
    // across the band's middle, beside the one broken there.
    let mut s = Set::default();
    for row in 0..24 {
        let y = (-23.0 + 2.0 * row as Real) * MM;
        for col in -2..=2 {
            s.broken(4.0 * col as Real * MM, y);
        }
        s.intact(0.3 * MM, y + MM);
    }
    let r = s.classify(TH);
    assert!(!r.split, "{r:?}");
    assert!((r.clusters[0].cut - 0.5).abs() < 0.05, "{r:?}");
    assert_eq!(r.mode, FailureMode::None);
}

#[test]
fn positions_are_taken_from_the_centre_where_the_platens_put_it() {
    // At 8 mm of travel the centre is 4 mm down: the crack spans v̂ = -0.68..0.68 from it,
    // but only -0.84..0.52 from where the centre started.
    let mut s = Set {
        travel: 8.0 * MM,
        ..Set::default()
    };
    s.line((0.0, -21.0), (0.0, 13.0), 45);
    assert_eq!(s.mode(), FailureMode::Central);
    let unmoved = Thresholds {
        centre_y: -4.0 * MM,
        ..TH
    };
    assert_eq!(s.classify(unmoved).mode, FailureMode::None);
    // With both platens moving the centre stays where it started.
    let still = Thresholds { sink: 0.0, ..TH };
    assert_eq!(s.classify(still).mode, FailureMode::None);
    let still_low = Thresholds {
        sink: 0.0,
        centre_y: -4.0 * MM,
        ..TH
    };
    assert_eq!(s.classify(still_low).mode, FailureMode::Central);
}

#[test]
fn a_central_crack_plus_a_crack_along_weak_layers_is_layer_activation() {
    // Layers at 30 deg to the loading axis; a second crack 7-19 mm off the centre runs
    // along them.
    let (a, r) = (30f64.to_radians(), 12.0);
    let mut s = diameter();
    let from = s.cracks.len();
    s.line(
        (13.0 - r * a.sin(), -r * a.cos()),
        (13.0 + r * a.sin(), r * a.cos()),
        30,
    );
    let th = Thresholds {
        layer_angle: Some(a),
        ..TH
    };
    assert_eq!(s.classify(th).mode, FailureMode::CentralMultiple);
    s.cracks[from..].iter_mut().for_each(|k| k.layer = true);
    assert_eq!(s.classify(th).mode, FailureMode::CentralLayerActivation);
}

#[test]
fn breaks_under_both_platens_first_flag_crushing() {
    // The first tenth of the breaks alternate between the two platens, inside the
    // contact-zone limit; their signed heights cancel, their distances do not.
    let mut s = Set::default();
    for k in 0..10 {
        s.broken(0.0, if k % 2 == 0 { 20.0 * MM } else { -20.0 * MM });
    }
    s.line((0.0, -21.0), (0.0, 21.0), 90);
    let r = s.classify(TH);
    assert_eq!(r.contact_zone_fraction, 0.0);
    assert!(r.initiation_height > 0.6 && r.crushing, "{r:?}");
}
