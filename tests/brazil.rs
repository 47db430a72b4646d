//! Whole Brazilian tests on a small disc: central splitting with a strength inside a band
//! derived from the specimen's own bond network, and bit-identical results on 1 and 2 threads.

use crate::util::assert_rel;
use bpmcal::engine::world::World;
use bpmcal::math::{Real, MPA};
use bpmcal::protocols::brazil::{self, Measurements};
use bpmcal::protocols::failure::FailureMode;
use bpmcal::{Config, Model};
use std::f64::consts::PI;
use std::path::Path;

fn small() -> Config {
    Config::load(Path::new("tests/data/small_disc.toml")).expect("fixture")
}

/// Affine (Voigt) estimate of the nominal stress 2P/(πDt) at which the first bond along the
/// tension axis fails at the disc centre.
///
/// C0 = Σ K_n ℓ² / V over the specimen's bonds; E = C0 (2 + 3a) / (3 (4 + a)) and
/// ν = (1 - a) / (4 + a) with a = PBS (model.md 2.6). At the centre of a Brazilian disc the
/// Hondros solution gives σ_xx = σ_t, σ_yy = -3 σ_t, so ε_xx = σ_t (1 + 3ν) / E (plane
/// stress); a bond along x then carries the normal stress k̄n ℓ ε_xx, which reaches PBN_S at
/// σ_t = PBN_S E / ((1 + 3ν) ⟨k̄n ℓ⟩).
fn affine_first_break(w: &World, m: &Model) -> Real {
    let volume = PI * m.disc_radius * m.disc_radius * m.thickness;
    let (mut c0, mut kl) = (0.0, 0.0);
    for b in &w.bonds.info {
        let l = b.l0;
        c0 += b.section.kn * l * l;
        kl += b.section.kn / b.section.area * l;
    }
    c0 /= volume;
    kl /= w.bonds.len() as Real;
    let a = m.bond.pbs;
    let e = c0 * (2.0 + 3.0 * a) / (3.0 * (4.0 + a));
    let nu = (1.0 - a) / (4.0 + a);
    m.bond.tensile_strength.unwrap() * e / ((1.0 + 3.0 * nu) * kl)
}

#[test]
fn a_small_disc_splits_through_the_centre_within_the_derived_band() {
    let m = Model::from_config(&small()).unwrap();
    let (r, w): (Measurements, World) = brazil::run(&m, |_| {}).unwrap();
    let (w0, _) = bpmcal::protocols::brazil::specimen(&m).unwrap();
    let estimate = affine_first_break(&w0, &m);
    // The affine estimate leaves out the network's non-affine relaxation (later breaks) and
    // its force chains (earlier ones), and the peak comes after the first breaks. On seeds
    // 1-8 of this disc the peak was 0.81-1.00 of it (mean 0.90, sd 0.06; seed 3: 0.864):
    // the band is that mean ± 3.5 sd, so a change that moves the strength against the bond
    // network by a fifth fails here.
    let s = r.tensile_strength;
    assert!(
        s > 0.7 * estimate && s < 1.1 * estimate,
        "strength {:.2} MPa outside [0.7, 1.1] x affine {:.2} MPa",
        s / MPA,
        estimate / MPA
    );
    assert!(r.run.post_peak, "the force must drop after the peak");
    assert!(
        r.failure.split,
        "a crack must run through the disc: {:?}",
        r.failure
    );
    assert!(r.failure.mode.is_central(), "failure mode {:?}", r.failure);
    assert!(
        !r.failure.crushing,
        "no crushing at the platens: {:?}",
        r.failure
    );
    assert!(
        r.force_imbalance_at_peak < 0.05,
        "platen forces differ by {:.1} %",
        100.0 * r.force_imbalance_at_peak
    );
    // Most broken bonds cross the loaded diameter: |x| small against the disc radius.
    let central = w
        .cracks
        .iter()
        .filter(|c| c.position[0].abs() < 0.3 * m.disc_radius)
        .count();
    assert!(
        central * 2 > w.cracks.len(),
        "{central} of {} breaks near the loaded diameter",
        w.cracks.len()
    );
}

fn run_seeds(threads: usize) -> Vec<Vec<(u64, u64, u64)>> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let mut c = small();
    c.loading.max_displacement_mm = 0.4;
    pool.install(|| {
        use rayon::prelude::*;
        (1..=3u64)
            .into_par_iter()
            .map(|seed| {
                let mut c = c.clone();
                c.seed = seed;
                let (r, _) = brazil::run(&Model::from_config(&c).unwrap(), |_| {}).unwrap();
                r.curve
                    .iter()
                    .map(|s| {
                        (
                            s.displacement.to_bits(),
                            s.force_top.to_bits(),
                            s.force_bottom.to_bits(),
                        )
                    })
                    .collect()
            })
            .collect()
    })
}

#[test]
fn the_same_seed_gives_bit_identical_curves_on_one_and_two_threads() {
    let a = run_seeds(1);
    let b = run_seeds(2);
    assert_eq!(a, b);
    assert_ne!(a[0], a[1], "different seeds give different packings");
}

/// Curve bits, crack pairs and final position bits of seed 1 on `threads` threads, the bond
/// pass in blocks of 64 particles (`blocks`) or in one.
type Bits = (Vec<[u64; 3]>, Vec<(u32, u32)>, Vec<u64>);

fn one_run(threads: usize, blocks: bool) -> Bits {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let mut c = small();
    c.seed = 1;
    c.loading.max_displacement_mm = 1.2;
    let m = Model::from_config(&c).unwrap();
    pool.install(|| {
        let (mut w, packing) = bpmcal::protocols::brazil::specimen(&m).unwrap();
        if blocks {
            w.parallel_particles = 0;
            w.block_particles = 64;
        }
        let (r, w) = brazil::run_on(&m, w, packing, std::time::Instant::now(), |_| {}).unwrap();
        let curve = r
            .curve
            .iter()
            .map(|s| {
                [
                    s.displacement.to_bits(),
                    s.force_top.to_bits(),
                    s.force_bottom.to_bits(),
                ]
            })
            .collect();
        let cracks = w.cracks.iter().map(|k| (k.i, k.j)).collect();
        let pos = w
            .particles
            .pos
            .iter()
            .flat_map(|x| x.iter().map(|v| v.to_bits()))
            .collect();
        (curve, cracks, pos)
    })
}

#[test]
fn a_step_split_over_two_threads_gives_the_bits_of_one_thread() {
    let sequential = one_run(1, true);
    let parallel = one_run(2, true);
    assert!(
        sequential.1.len() > 10,
        "the run must break bonds to test the blocks after breaks ({} broke)",
        sequential.1.len()
    );
    assert_eq!(
        sequential.1, parallel.1,
        "same bonds broken in the same order"
    );
    assert_eq!(sequential.0, parallel.0, "same curve to the bit");
    assert_eq!(sequential.2, parallel.2, "same final positions to the bit");
}

#[test]
fn the_bond_pass_in_blocks_gives_the_forces_of_one_pass_to_rounding() {
    let m = Model::from_config(&small()).unwrap();
    let (mut w, _) = bpmcal::protocols::brazil::specimen(&m).unwrap();
    // Strain every bond, far below its strength: a stretch along x, a shear of the y-z plane.
    for x in &mut w.particles.pos {
        *x = bpmcal::math::Vec3::new((1.0 + 1e-5) * x.x, x.y + 2e-5 * x.z, x.z);
    }
    w.dt = 1e-12;
    let forces = |block: Option<usize>| {
        let mut w = w.clone();
        if let Some(b) = block {
            w.parallel_particles = 0;
            w.block_particles = b;
        }
        w.step(&m).unwrap();
        (w.particles.force, w.particles.torque)
    };
    let (f1, t1) = forces(None);
    let (fb, tb) = forces(Some(64));
    let scale = f1.iter().map(|f| f.norm()).fold(0.0, f64::max);
    let tscale = t1.iter().map(|t| t.norm()).fold(0.0, f64::max);
    assert!(scale > 0.0 && tscale > 0.0);
    for q in 0..f1.len() {
        assert!((f1[q] - fb[q]).norm() <= 1e-12 * scale, "force on {q}");
        assert!((t1[q] - tb[q]).norm() <= 1e-12 * tscale, "torque on {q}");
    }
    assert!(
        f1 != fb || t1 != tb,
        "blocks of 64 leave shares, which add in another order than one pass"
    );
}

#[test]
fn the_fast_elastic_branch_ends_before_the_first_break_and_saves_steps() {
    let run = |factor: f64| {
        let mut c = small();
        c.loading.elastic_velocity_m_s = Some(factor * c.loading.velocity_m_s);
        brazil::run(&Model::from_config(&c).unwrap(), |_| {})
            .unwrap()
            .0
    };
    let one = run(1.0);
    assert_eq!(one.slowed_at, 0.0, "one speed: no elastic branch");
    let drop = |m: &Measurements| m.first_drop.map_or(m.peak_force, |d| d.0);
    // 4 times the speed is the default's ratio; at 8 times the platen outruns the disc, the
    // force falls when it slows, and that transient must not pass for the first drop.
    for factor in [4.0, 8.0] {
        let fast = run(factor);
        let first_break = fast.first_break.expect("the disc breaks bonds");
        assert!(
            fast.slowed_at > 0.0 && fast.slowed_at < first_break,
            "x{factor}: slowed at {:.4} mm, first break at {:.4} mm",
            fast.slowed_at * 1e3,
            first_break * 1e3
        );
        assert!(
            fast.run.steps < one.run.steps,
            "x{factor}: {} >= {} steps",
            fast.run.steps,
            one.run.steps
        );
        // The first drop is not chaotic (check: paired changes below 1 %), unlike the peak.
        let change = drop(&fast) / drop(&one) - 1.0;
        assert!(
            change.abs() < 0.03,
            "x{factor}: first drop moved {:.2} %",
            100.0 * change
        );
    }
}

#[test]
fn a_run_that_stops_on_the_split_reports_the_disc_split() {
    // Seed 21 of split10 stopped on the in-run cut, and its end state, 0.3 mm later, showed a
    // through-crack only 77 % cut: it was reported `none` before `failure::settle`. Its end
    // state is in two pieces or more, which now shows the split by itself.
    let mut c = Config::load(Path::new("calibration/bench/split10.toml")).unwrap();
    c.seed = 21;
    c.loading.until_split = true;
    let (r, _) = brazil::run(&Model::from_config(&c).unwrap(), |_| {}).unwrap();
    assert_eq!(r.run.stop, bpmcal::protocols::loading::StopReason::Split);
    assert!(r.failure.split && r.failure.pieces >= 2, "{:?}", r.failure);
    assert_ne!(r.failure.mode, FailureMode::None, "{:?}", r.failure);
}

#[test]
fn both_platens_closing_keep_the_centre_still_and_balance_the_reactions() {
    use bpmcal::io::config::Moving;
    // Elastic loading of the small disc: strengths far above what 0.2 mm of travel reaches.
    let run = |moving: Moving| {
        let mut c = small();
        c.loading.moving = moving;
        c.loading.until_split = false;
        c.loading.max_displacement_mm = 0.2;
        c.loading.post_split_mm = 0.1;
        c.bond.pbn_s = 1e4;
        c.bond.pbs_s = 1e4;
        let m = Model::from_config(&c).unwrap();
        let (w0, _) = brazil::specimen(&m).unwrap();
        let start = w0.mid_plane();
        let (r, w) = brazil::run(&m, |_| {}).unwrap();
        assert!(
            w.cracks.is_empty(),
            "{moving:?}: elastic, no bond may break"
        );
        // The reactions over the second half of the travel, where the load is established.
        let late = &r.curve[r.curve.len() / 2..];
        let (top, bottom) = late.iter().fold((0.0, 0.0), |(a, b), s| {
            (a + s.force_top, b + s.force_bottom)
        });
        let imbalance = 2.0 * (top - bottom) / (top + bottom);
        (imbalance, (w.mid_plane() - start) / w.travel, w.travel)
    };
    let (top, top_sink, top_travel) = run(Moving::Top);
    let (both, both_sink, both_travel) = run(Moving::Both);
    assert_rel(
        top_travel,
        both_travel,
        1e-12,
        "travel: the same closing speed",
    );
    assert_rel(
        top_sink,
        -0.5,
        1e-9,
        "top platen alone: the centre sinks by half the travel",
    );
    assert!(
        both_sink.abs() < 1e-9,
        "both platens: the centre stays ({both_sink:e})"
    );
    // Local damping opposes each particle's absolute velocity: on a disc that sinks it is a
    // drag, which the top reaction carries on top of the bottom one's.
    assert!(
        top > 0.03,
        "top platen alone: top exceeds bottom by {:.2} %",
        100.0 * top
    );
    assert!(
        both.abs() < 0.005,
        "both platens: reactions apart by {:.3} %",
        100.0 * both
    );
}
