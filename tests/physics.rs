//! Every law against a hand calculation: bond breaking in tension, shear and bending, contact
//! stiffness, an undamped oscillator, action = reaction, rotation invariance.

use crate::util::{assert_rel, config, model, pair, pin};
use bpmcal::engine::laws::bond::Mode;
use bpmcal::engine::particles::Particles;
use bpmcal::engine::stability::{self, Extra};
use bpmcal::engine::world::{World, TSSFAC};
use bpmcal::io::config::{BondDamping, PlatenStiffness};
use bpmcal::math::{Real, Vec3, GPA, MM, MPA};
use bpmcal::rng::Rng;
use bpmcal::Config;
use std::f64::consts::PI;

const R: Real = 1.875 * MM;

fn unbreakable(c: &mut Config) {
    c.bond.pbn_s = 0.0;
    c.bond.pbs_s = 0.0;
}

fn frictional(c: &mut Config) {
    c.contact.fric = 0.5;
    c.contact.fricr = 0.3;
    c.contact.ndamp = 0.3;
    c.contact.normk = 0.1;
}

/// Largest loads a bond carried before it broke: normal force, shear force, bending moment.
struct Peak {
    fn_: Real,
    fs: Real,
    mb: Real,
    mode: Option<Mode>,
}

/// Moves and spins particle 1 at fixed rates while particle 0 is pinned, until the bond breaks.
fn pull(w: &mut World, m: &bpmcal::Model, v: Vec3, spin: Vec3) -> Peak {
    pin(w, 0);
    pin(w, 1);
    w.particles.vel[1] = v;
    w.particles.ang_vel[1] = spin;
    let mut peak = Peak {
        fn_: 0.0,
        fs: 0.0,
        mb: 0.0,
        mode: None,
    };
    for _ in 0..2_000_000 {
        w.step(m).unwrap();
        if let Some(c) = w.cracks.first() {
            peak.mode = Some(c.mode);
            return peak;
        }
        let (c, s) = (w.bonds.core(0), w.bonds.state(0));
        let len = (w.particles.pos[1] - w.particles.pos[0]).norm();
        peak.fn_ = peak.fn_.max(c.k[0] * (len - c.l0));
        peak.fs = peak.fs.max(s.fs.norm());
        peak.mb = peak.mb.max(s.mb.norm());
    }
    peak
}

#[test]
fn a_bond_pulled_apart_breaks_at_strength_times_area() {
    let m = model(&config(|_| {}));
    let mut w = pair(&m, R, R, 0.0);
    assert_eq!(w.bonds.len(), 1);
    let area = PI * (1.35 * R).powi(2);
    let kn = 20.76 * GPA / (2.0 * R) * area;
    // By hand: 20.76e9 Pa / 3.75e-3 m x pi (2.53125e-3 m)^2 = 1.1143e8 N/m.
    assert_rel(
        w.bonds.info[0].section.kn,
        1.1143e8,
        1e-4,
        "K_n = PBN / (2 r) x pi (SFA r)^2",
    );
    let v = 1e-3;
    let p = pull(&mut w, &m, Vec3::new(v, 0.0, 0.0), Vec3::zeros());
    assert_eq!(p.mode, Some(Mode::Tension));
    // The last intact step carries at most PBN_S A and at least that minus one increment.
    let limit = 30.0 * MPA * area;
    assert!(
        p.fn_ <= limit && p.fn_ >= limit - kn * v * w.dt * 1.0001,
        "bond force {} N vs PBN_S A = {limit} N",
        p.fn_
    );
    assert_rel(limit, 603.9, 1e-3, "PBN_S A by hand: 30 MPa x 20.13 mm^2");
}

#[test]
fn a_stretched_bond_is_used_to_its_force_over_strength_times_area() {
    let m = model(&config(|_| {}));
    let mut w = pair(&m, R, R, 0.0);
    let area = PI * (1.35 * R).powi(2);
    let kn = w.bonds.info[0].section.kn;
    let stretch = 1e-6;
    w.particles.pos[1].x += stretch;
    // No shear or moment carried: sigma / PBN_S = K_n stretch / (A PBN_S).
    assert_rel(
        w.bonds.utilisation(&w.particles),
        kn * stretch / (30.0 * MPA * area),
        1e-9,
        "failure ratio by hand",
    );
    w.particles.pos[1].x -= 2.0 * stretch;
    assert!(
        w.bonds.utilisation(&w.particles) <= 0.0,
        "a compressed bond is not used in tension"
    );
}

#[test]
fn inertia_scaling_multiplies_every_moment_of_inertia() {
    let m = model(&config(|c| c.numerics.inertia_scale = 3.0));
    let w = pair(&m, R, 0.9 * R, 0.0);
    for i in 0..2 {
        let r = w.particles.radius[i];
        assert_rel(
            w.particles.inertia(i),
            3.0 * 0.4 * w.particles.mass[i] * r * r,
            1e-12,
            "I = 3 x 2/5 m r^2",
        );
    }
}

#[test]
fn a_bond_sheared_breaks_at_shear_strength_times_area() {
    let m = model(&config(|_| {}));
    let mut w = pair(&m, R, R, 0.0);
    let area = PI * (1.35 * R).powi(2);
    let v = 1e-3;
    let p = pull(&mut w, &m, Vec3::new(0.0, v, 0.0), Vec3::zeros());
    assert_eq!(p.mode, Some(Mode::Shear));
    let ks = 0.25 * 20.76 * GPA / (2.0 * R) * area;
    let limit = 20.0 * MPA * area;
    assert!(
        p.fs <= limit && p.fs >= limit - ks * v * w.dt * 1.01,
        "shear force {} N vs PBS_S A = {limit} N",
        p.fs
    );
}

#[test]
fn bending_breaks_a_bond_where_bendsf_weights_the_moment() {
    let rb = 1.35 * R;
    let inertia = PI * rb.powi(4) / 4.0;
    for bendsf in [1.0, 0.5] {
        let m = model(&config(|c| {
            c.bond.bendsf = bendsf;
            c.contact.fric = 0.5;
        }));
        let mut w = pair(&m, R, R, 0.0);
        let p = pull(&mut w, &m, Vec3::zeros(), Vec3::new(0.0, 0.0, 0.2));
        assert_eq!(p.mode, Some(Mode::Tension), "BENDSF {bendsf}");
        let mb = p.mb;
        // σ = β |M_b| R̄ / Ī reaches PBN_S (F_n stays zero: spinning keeps the distance).
        let expected = 30.0 * MPA * inertia / (bendsf * rb);
        let kb = 20.76 * GPA / (2.0 * R) * inertia;
        assert!(
            mb <= expected && mb >= expected - kb * 0.2 * w.dt * 1.01,
            "BENDSF {bendsf}: M_b {mb} vs {expected}"
        );
    }
    // BENDSF = -1 leaves bending out: the same spin then breaks the bond in shear, later.
    let m = model(&config(|c| {
        c.bond.bendsf = -1.0;
        c.contact.fric = 0.5;
    }));
    let mut w = pair(&m, R, R, 0.0);
    assert_eq!(
        pull(&mut w, &m, Vec3::zeros(), Vec3::new(0.0, 0.0, 0.2)).mode,
        Some(Mode::Shear)
    );
}

#[test]
fn touching_spheres_have_the_stiffness_normk_and_sheark_imply() {
    // MAXGAP as a tiny ratio and a small gap: no bond, only contact.
    let m = model(&config(|c| {
        c.bond.maxgap = 1e-6;
        c.contact.normk = 0.1;
        c.contact.sheark = 0.4;
        c.contact.fric = 0.5;
    }));
    let mut w = pair(&m, R, R, 1e-6);
    assert!(w.bonds.is_empty());
    pin(&mut w, 0);
    pin(&mut w, 1);
    // K = E / (3 (1 - 2ν)) = 13.84 GPa; k_n = NORMK (K r series K r) = 0.1 K r / 2.
    let k_bulk = 20.76 * GPA / (3.0 * 0.5);
    let kn = 0.1 * k_bulk * R / 2.0;
    assert_rel(kn, 1.3e6, 0.01, "k_n is the model.md 1.4 hand value");
    let v = -0.01;
    w.particles.vel[1] = Vec3::new(v, 0.0, 0.0);
    let steps = (4e-6 / (-v * w.dt)) as usize;
    for _ in 0..steps {
        w.step(&m).unwrap();
    }
    let overlap = 2.0 * R - (w.particles.pos[1] - w.particles.pos[0]).norm();
    assert!(overlap > 2e-6);
    assert_rel(
        -w.particles.force[0].x,
        kn * overlap,
        1e-9,
        "normal force = k_n overlap",
    );
    // Slide sideways by u < μ F_n / k_t: tangential force k_t u.
    w.particles.vel[1] = Vec3::new(0.0, 1e-3, 0.0);
    let fn_ = kn * overlap;
    let slide_steps = 200;
    for _ in 0..slide_steps {
        w.step(&m).unwrap();
    }
    let u = 1e-3 * w.dt * slide_steps as Real;
    let kt = 0.4 * kn;
    assert!(kt * u < 0.5 * fn_, "still sticking");
    let d = w.particles.pos[1] - w.particles.pos[0];
    let (overlap, n) = (2.0 * R - d.norm(), d.normalize());
    let f = w.particles.force[0];
    assert_rel(
        (f - n * f.dot(&n)).norm(),
        kt * u,
        1e-6,
        "tangential force = k_t u",
    );
    assert_rel(
        -f.dot(&n),
        kn * overlap,
        1e-9,
        "normal force unchanged by sliding",
    );
}

#[test]
fn an_undamped_bonded_pair_oscillates_at_its_frequency_and_keeps_its_energy() {
    let m = model(&config(unbreakable));
    let mut w = pair(&m, R, 1.2 * R, 0.0);
    let p = &w.particles;
    let mstar = p.mass[0] * p.mass[1] / (p.mass[0] + p.mass[1]);
    let kn = w.bonds.info[0].section.kn;
    w.particles.vel[1] = Vec3::new(0.01, 0.0, 0.0);
    let e0 = w.particles.kinetic_energy();
    let l0 = w.bonds.info[0].l0;
    let period = 2.0 * PI * (mstar / kn).sqrt();
    // 200 steps a period: Verlet's energy then wobbles by about (ω dt)²/8 = 1.2e-4, without drift.
    w.dt = period / 200.0;
    let steps = (10.0 * period / w.dt) as usize;
    let (mut crossings, mut last, mut worst) = (Vec::new(), 0.0, 0.0 as Real);
    for k in 0..steps {
        w.step(&m).unwrap();
        let s = (w.particles.pos[1] - w.particles.pos[0]).norm() - l0;
        if last < 0.0 && s >= 0.0 {
            crossings.push(k as Real - s / (s - last));
        }
        last = s;
        let e = w.particles.kinetic_energy() + w.strain_energy();
        worst = worst.max((e - e0).abs() / e0);
    }
    let measured =
        (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as Real * w.dt;
    // Velocity Verlet oscillates at ω_d = (2/dt) asin(ω dt / 2), a little above ω.
    let omega = 2.0 * PI / period;
    let verlet = 2.0 * PI / (2.0 / w.dt * (0.5 * omega * w.dt).asin());
    assert_rel(
        measured,
        verlet,
        2e-4,
        "oscillation period of Verlet at 2π sqrt(m*/K_n)",
    );
    assert_rel(
        measured,
        period,
        0.02,
        "period near the continuous 2π sqrt(m*/K_n)",
    );
    assert!(worst < 3e-4, "energy error {worst}");
}

fn cluster(seed: u64, n: usize) -> Particles {
    let mut rng = Rng::new(seed);
    let mut pos: Vec<Vec3> = Vec::new();
    while pos.len() < n {
        let p = Vec3::new(
            rng.range(-6.0, 6.0),
            rng.range(-6.0, 6.0),
            rng.range(-6.0, 6.0),
        ) * MM;
        if pos.iter().all(|q| (q - p).norm() > 3.6 * MM) {
            pos.push(p);
        }
    }
    let mut p = Particles::new(
        pos,
        (0..n).map(|_| rng.range(1.75, 2.0) * MM).collect(),
        2750.0,
    );
    for i in 0..n {
        p.vel[i] = Vec3::new(
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
        );
        p.ang_vel[i] = Vec3::new(
            rng.range(-300.0, 300.0),
            rng.range(-300.0, 300.0),
            rng.range(-300.0, 300.0),
        );
    }
    p
}

#[test]
fn broken_bonds_leave_the_rest_in_order_with_their_states_and_padded_lanes() {
    use bpmcal::engine::laws::bond::{State, LANES};
    let m = model(&config(|_| {}));
    let mut w = World::free(&m, cluster(3, 40));
    let n = w.bonds.len();
    assert!(n > 20, "{n} bonds");
    // A distinct carried state per bond, so a bond moved with another's state would show.
    for k in 0..n {
        let x = k as Real + 1.0;
        let s = State {
            fs: Vec3::new(x, 2.0 * x, 3.0 * x),
            mb: Vec3::new(-x, 0.5 * x, x * x),
            mt: 7.0 * x,
        };
        w.bonds.states[k / LANES].set(k % LANES, &s);
    }
    let before = w.bonds.clone();
    let picks: [fn(usize) -> Vec<usize>; 3] =
        [|_| vec![1, 2, 5], |_| vec![0], |len| vec![len - 3, len - 1]];
    for pick in picks {
        let gone = pick(w.bonds.len());
        let kept_before: Vec<usize> = (0..w.bonds.len()).filter(|k| !gone.contains(k)).collect();
        let old = w.bonds.clone();
        w.bonds.remove(&gone);
        assert_eq!(w.bonds.len(), kept_before.len());
        assert_eq!(w.bonds.groups.len(), w.bonds.len().div_ceil(LANES));
        assert_eq!(w.bonds.states.len(), w.bonds.groups.len());
        for (to, &k) in kept_before.iter().enumerate() {
            let (a, b) = (w.bonds.core(to), old.core(k));
            assert_eq!((a.i, a.j, a.l0, a.k, a.fail), (b.i, b.j, b.l0, b.k, b.fail));
            let (a, b) = (w.bonds.state(to), old.state(k));
            assert_eq!((a.fs, a.mb, a.mt), (b.fs, b.mb, b.mt));
            assert_eq!(w.bonds.info[to].l0, old.info[k].l0);
        }
        // The lanes past the last bond repeat its group's first one.
        let last = w.bonds.groups.len() - 1;
        let (g, s) = (&w.bonds.groups[last], &w.bonds.states[last]);
        for l in w.bonds.len() - last * LANES..LANES {
            assert_eq!((g.i[l], g.j[l], g.l0[l]), (g.i[0], g.j[0], g.l0[0]));
            assert_eq!(s.get(l).fs, s.get(0).fs);
            assert_eq!(s.get(l).mt, s.get(0).mt);
        }
    }
    assert_eq!(w.bonds.len(), before.len() - 6);
    // Nothing gone, nothing moved.
    let old = w.bonds.clone();
    w.bonds.remove(&[]);
    assert_eq!(w.bonds.len(), old.len());
}

#[test]
fn action_equals_reaction_in_forces_and_angular_momentum() {
    let m = model(&config(|c| {
        frictional(c);
        c.contact.tdamp = 0.1;
        c.bond.pbn_s = 3.0;
        c.bond.pbs_s = 2.0;
    }));
    let mut w = World::free(&m, cluster(5, 40));
    assert!(w.bonds.len() > 20);
    let mut broke = 0;
    for _ in 0..3000 {
        w.step(&m).unwrap();
        let p = &w.particles;
        let f: Vec3 = w.internal_force_sum();
        let scale: Real = p.force.iter().map(|f| f.norm()).sum::<Real>().max(1e-30);
        assert!(
            f.norm() <= 1e-12 * scale,
            "net internal force {f:?} vs {scale}"
        );
        let t: Vec3 = (0..p.len())
            .map(|i| p.pos[i].cross(&p.force[i]) + p.torque[i])
            .sum();
        let tscale: Real = (0..p.len())
            .map(|i| p.pos[i].norm() * p.force[i].norm() + p.torque[i].norm())
            .sum::<Real>()
            .max(1e-30);
        assert!(
            t.norm() <= 1e-11 * tscale,
            "net internal torque {t:?} vs {tscale}"
        );
        broke = w.cracks.len();
    }
    assert!(
        broke > 0,
        "the test should exercise contacts after breakage too"
    );
}

#[test]
fn a_rigidly_rotated_specimen_gives_the_rotated_result() {
    let m = model(&config(frictional));
    let p = cluster(9, 30);
    let rot = nalgebra::Rotation3::from_euler_angles(0.3, -1.1, 2.0);
    let mut q = p.clone();
    for i in 0..q.len() {
        q.pos[i] = rot * q.pos[i];
        q.vel[i] = rot * q.vel[i];
        q.ang_vel[i] = rot * q.ang_vel[i];
    }
    let (mut a, mut b) = (World::free(&m, p), World::free(&m, q));
    assert_eq!(a.bonds.len(), b.bonds.len());
    let dt = a.dt.min(b.dt);
    a.dt = dt;
    b.dt = dt;
    for _ in 0..2000 {
        a.step(&m).unwrap();
        b.step(&m).unwrap();
    }
    assert_eq!(a.cracks.len(), b.cracks.len());
    for i in 0..a.particles.len() {
        let d = rot * a.particles.pos[i] - b.particles.pos[i];
        assert!(
            d.norm() < 1e-9 * MM,
            "particle {i} differs by {} m",
            d.norm()
        );
    }
    assert_rel(
        a.strain_energy() + a.particles.kinetic_energy(),
        b.strain_energy() + b.particles.kinetic_energy(),
        1e-8,
        "energy",
    );
}

#[test]
fn local_damping_removes_energy_and_the_bond_dashpot_reading_does_too() {
    for reading in [BondDamping::Local, BondDamping::Dashpot] {
        let m = model(&config(|c| {
            unbreakable(c);
            c.bond.alpha = 0.5;
            c.bond.damping = reading;
        }));
        let mut w = pair(&m, R, R, 0.0);
        // Opposite velocities: the centre of mass rests, so all the energy is vibration.
        w.particles.vel[0] = Vec3::new(-0.01, 0.0, 0.0);
        w.particles.vel[1] = Vec3::new(0.01, 0.0, 0.0);
        let e0 = w.particles.kinetic_energy();
        for _ in 0..2000 {
            w.step(&m).unwrap();
        }
        let e = w.particles.kinetic_energy() + w.strain_energy();
        assert!(
            e < 0.05 * e0,
            "{reading:?}: energy {e} of {e0} left after ~10 periods"
        );
    }
}

#[test]
fn an_unstable_step_is_reported_with_its_step_not_written_out() {
    let c = config(|c| {
        unbreakable(c);
        c.numerics.dt_safety = 1.0;
    });
    let m = model(&c);
    let mut w = pair(&m, R, R, 0.0);
    // Five times the critical step: Verlet diverges exponentially.
    w.dt *= 5.0;
    w.particles.vel[1] = Vec3::new(0.01, 0.0, 0.0);
    let err = (0..10_000)
        .find_map(|_| w.step(&m).err())
        .expect("must blow up");
    let text = err.to_string();
    assert!(
        text.contains("numerically unstable") && text.contains("at step"),
        "{text}"
    );
}

#[test]
fn a_platen_presses_a_sphere_with_the_steel_rock_spring_and_holds_it_by_friction() {
    let m = model(&config(|c| {
        c.contact.normk = 0.1;
        c.contact.sheark = 0.4;
        c.contact.fric = 0.5;
    }));
    let mut w = sphere_on_a_platen(&m);
    // K_rock = 20.76 / 1.5 = 13.84 GPa, K_steel = 200 / 1.2 = 166.7 GPa; k = NORMK (K_r r series K_s r).
    let (kr, ks) = (20.76e9 / 1.5 * R, 200e9 / 1.2 * R);
    let kp = 0.1 * kr * ks / (kr + ks);
    assert_rel(kp, 2.396e6, 1e-3, "platen spring by hand");
    w.particles.vel[0] = Vec3::new(0.0, -0.01, 0.0);
    for _ in 0..200 {
        w.step(&m).unwrap();
    }
    w.particles.vel[0] = Vec3::zeros();
    w.step(&m).unwrap();
    let delta = R - (w.particles.pos[0].y + R);
    assert!(delta > 0.0);
    let fy = w.particles.force[0].y;
    assert_rel(
        fy,
        kp * delta,
        1e-9,
        "platen force = k delta (no damping at rest)",
    );
    assert_rel(
        w.platens[0].force,
        fy,
        1e-12,
        "the platen feels the reaction",
    );
    // Slide far: the tangential force sits on the Coulomb cap 0.39 F_n.
    w.particles.vel[0] = Vec3::new(0.05, 0.0, 0.0);
    for _ in 0..20_000 {
        w.step(&m).unwrap();
    }
    let f = w.particles.force[0];
    assert_rel(-f.x, 0.39 * f.y, 1e-9, "platen friction cap");
}

#[test]
fn a_damped_collision_rebounds_with_the_restitution_ndamp_implies() {
    // Linear spring-dashpot with the no-tension clamp: contact force k x + c x' vanishes at
    // tan(w_d t) = -2z sqrt(1 - z^2) / (1 - 2 z^2); the rebound speed is x'(t) there.
    let z: Real = 0.3;
    let m = model(&config(|c| {
        c.bond.maxgap = 1e-6;
        c.contact.ndamp = z;
        c.contact.normk = 0.1;
    }));
    let mut w = pair(&m, R, R, 1e-5);
    w.dt /= 10.0;
    let v0 = 0.1;
    w.particles.vel[0] = Vec3::new(0.5 * v0, 0.0, 0.0);
    w.particles.vel[1] = Vec3::new(-0.5 * v0, 0.0, 0.0);
    for _ in 0..400_000 {
        w.step(&m).unwrap();
        let rel = w.particles.vel[1].x - w.particles.vel[0].x;
        let gap = (w.particles.pos[1] - w.particles.pos[0]).norm() - 2.0 * R;
        if rel > 0.0 && gap > 1e-6 {
            break;
        }
    }
    let rebound = w.particles.vel[1].x - w.particles.vel[0].x;
    let wd = (1.0 - z * z).sqrt();
    let t = (PI - (2.0 * z * wd / (1.0 - 2.0 * z * z)).atan()) / wd; // in units of 1/w
    let speed = (-z * t).exp() * ((wd * t).cos() - z / wd * (wd * t).sin());
    // The dashpot sees the half-step velocity: an error of first order in dt, 0.4 % here.
    assert_rel(
        rebound / v0,
        -speed,
        1e-2,
        "restitution of the clamped dashpot",
    );
    assert!(
        rebound / v0 > (-PI * z / wd).exp(),
        "the clamp gives more than the unclamped exp(-pi z / sqrt(1 - z^2))"
    );
}

#[test]
fn a_bond_across_a_weak_layer_breaks_at_the_reduced_strength() {
    let m = model(&config(|c| {
        c.specimen.layers = Some(bpmcal::io::config::LayersConfig {
            angle_deg: 0.0,
            spacing_mm: 10.0,
            strength_factor: 0.5,
        });
    }));
    // The plane x = 0 lies between the two centres.
    let p = Particles::new(
        vec![Vec3::new(-R, 0.0, 0.0), Vec3::new(R, 0.0, 0.0)],
        vec![R, R],
        m.density,
    );
    let mut w = World::free(&m, p);
    assert!(w.bonds.info[0].layer);
    let peak = pull(&mut w, &m, Vec3::new(1e-3, 0.0, 0.0), Vec3::zeros());
    let limit = 0.5 * 30.0 * MPA * PI * (1.35 * R).powi(2);
    assert_eq!(peak.mode, Some(Mode::Tension));
    assert!(
        peak.fn_ <= limit && peak.fn_ > 0.99 * limit,
        "{} vs {limit}",
        peak.fn_
    );
    assert!(w.cracks[0].layer);
}

#[test]
fn the_stability_limit_of_a_bonded_pair_is_its_axial_frequency() {
    // Rotations off (FRIC = 0): the pair has an axial mode ω² = K_n / m* = 2 K_n / m and two
    // shear modes 2 K_s / m with K_s = PBS K_n; the largest is the axial one.
    let m = model(&config(unbreakable));
    let w = pair(&m, R, R, 0.0);
    let kn = w.bonds.info[0].section.kn;
    let by_hand = 2.0 * kn / w.particles.mass[0];
    let found = stability::max_frequency_sq(&w.particles, &w.bonds, Extra::default(), false);
    assert_rel(found, by_hand, 1e-9, "ω_max² of a bonded pair");
    // The world's step adds the platen-free contact bound, so it is a little shorter.
    assert!(w.dt < m.dt_safety * 2.0 / by_hand.sqrt());
}

/// Largest kinetic energy over `steps` of `w` at time step `dt`, or the error that stopped it.
fn run_at(w: &mut World, m: &bpmcal::Model, dt: Real, steps: usize) -> Result<Real, String> {
    w.dt = dt;
    let mut most: Real = 0.0;
    for _ in 0..steps {
        w.step(m).map_err(|e| e.to_string())?;
        most = most.max(w.particles.kinetic_energy());
    }
    Ok(most)
}

#[test]
fn verlet_is_stable_just_below_the_limit_found_and_diverges_just_above_it() {
    let m = model(&config(|c| {
        unbreakable(c);
        c.contact.fric = 0.5;
    }));
    let w0 = World::free(&m, cluster(7, 40));
    assert!(w0.bonds.len() > 20);
    let w2 = stability::max_frequency_sq(&w0.particles, &w0.bonds, Extra::default(), true);
    let limit = 2.0 / w2.sqrt();
    let e0 = w0.particles.kinetic_energy();
    let below = run_at(&mut w0.clone(), &m, 0.97 * limit, 3000).expect("stable below the limit");
    assert!(
        below < 10.0 * e0,
        "energy grew from {e0} to {below} below the limit"
    );
    let above = run_at(&mut w0.clone(), &m, 1.05 * limit, 3000);
    assert!(
        above.as_ref().map_or(true, |e| *e > 1e3 * e0),
        "no divergence 5 % above the limit: {above:?} (E0 {e0})"
    );
}

/// An overlapping bonded pair, pulled until its weak bond breaks, then held still.
fn broken_overlapping_pair(ignore: u8) -> (World, bpmcal::Model) {
    let m = model(&config(|c| {
        c.bond.pbn_s = 0.01;
        c.bond.pbs_s = 0.0;
        c.contact.normk = 0.1;
        c.contact.ignore = ignore;
    }));
    let mut w = pair(&m, R, R, -0.1 * R);
    assert_eq!(w.bonds.len(), 1);
    pin(&mut w, 0);
    pin(&mut w, 1);
    w.particles.vel[1] = Vec3::new(1e-4, 0.0, 0.0);
    while w.cracks.is_empty() {
        w.step(&m).unwrap();
    }
    w.particles.vel[1] = Vec3::zeros();
    w.step(&m).unwrap();
    (w, m)
}

#[test]
fn ignore_1_subtracts_the_initial_overlap_and_ignore_0_pushes_at_once() {
    let (w, m) = broken_overlapping_pair(0);
    let delta = 2.0 * R - (w.particles.pos[1] - w.particles.pos[0]).norm();
    let kn = m.contact_kn(R, R);
    assert_rel(
        -w.particles.force[0].x,
        kn * delta,
        1e-9,
        "IGNORE 0: k_n δ at the break",
    );
    // With IGNORE = 1 the released pair carries nothing, then only the overlap beyond it.
    let (mut w, m) = broken_overlapping_pair(1);
    assert_eq!(
        w.particles.force[0].x, 0.0,
        "IGNORE 1: no force at the break"
    );
    let at_break = 2.0 * R - (w.particles.pos[1] - w.particles.pos[0]).norm();
    w.particles.vel[1] = Vec3::new(-1e-3, 0.0, 0.0);
    for _ in 0..100 {
        w.step(&m).unwrap();
    }
    w.particles.vel[1] = Vec3::zeros();
    w.step(&m).unwrap();
    let delta = 2.0 * R - (w.particles.pos[1] - w.particles.pos[0]).norm();
    assert!(delta > at_break);
    assert_rel(
        -w.particles.force[0].x,
        kn * (delta - at_break),
        1e-9,
        "IGNORE 1: k_n times the new overlap",
    );
}

#[test]
fn a_sphere_spinning_on_a_platen_leaves_the_friction_force_in_the_wall_frame() {
    let m = model(&config(|c| {
        c.contact.normk = 0.1;
        c.contact.fric = 0.5;
    }));
    let mut w = sphere_on_a_platen(&m);
    w.particles.vel[0] = Vec3::new(0.0, -0.01, 0.0);
    for _ in 0..200 {
        w.step(&m).unwrap();
    }
    // Stick a little along x, then spin a quarter turn about the platen normal: the contact
    // point does not move, so the stored friction force must not turn.
    w.particles.vel[0] = Vec3::new(1e-3, 0.0, 0.0);
    for _ in 0..50 {
        w.step(&m).unwrap();
    }
    let before = w.particles.force[0];
    w.particles.vel[0] = Vec3::zeros();
    let steps = 2000;
    w.particles.ang_vel[0] = Vec3::new(0.0, 0.5 * PI / (steps as Real * w.dt), 0.0);
    for _ in 0..steps {
        w.step(&m).unwrap();
    }
    let after = w.particles.force[0];
    assert!(before.x < 0.0);
    assert_rel(after.x, before.x, 1e-9, "friction force along x");
    assert!(
        after.z.abs() <= 1e-12 * before.x.abs(),
        "no force turned to z: {after:?}"
    );
    // Its spring energy is ½ k δ² plus ½ F_t² / k_t.
    let delta = R - (w.particles.pos[0].y + R);
    let (kn, kt) = w.platens[0].max_k();
    let e = 0.5 * kn * delta * delta + 0.5 * after.x * after.x / kt;
    assert_rel(w.strain_energy(), e, 1e-9, "platen spring energy");
}

#[test]
fn the_bond_radius_readings_take_min_harmonic_or_mean_of_the_radii() {
    use bpmcal::io::config::BondRadius;
    let (ra, rb) = (1.75 * MM, 2.0 * MM);
    for (rule, base) in [
        (BondRadius::Min, ra),
        (BondRadius::Harmonic, 2.0 * ra * rb / (ra + rb)),
        (BondRadius::Mean, 0.5 * (ra + rb)),
    ] {
        let m = model(&config(|c| c.bond.radius_rule = rule));
        let s = bpmcal::engine::bonds::section(&m, ra, rb, ra + rb, 1.0);
        assert_rel(s.radius, 1.35 * base, 1e-12, "R̄ = SFA × base");
        assert_rel(s.area, PI * (1.35 * base).powi(2), 1e-12, "Ā = π R̄²");
    }
}

#[test]
fn the_touching_reading_bonds_only_pairs_within_the_default_gap() {
    let m = model(&config(|c| {
        c.bond.maxgap_rule = bpmcal::io::config::GapRule::Touching
    }));
    assert_eq!(
        pair(&m, R, R, 0.5e-4 * R).bonds.len(),
        1,
        "gap 0.5e-4 r: bonded"
    );
    assert_eq!(
        pair(&m, R, R, 2e-4 * R).bonds.len(),
        0,
        "gap 2e-4 r: not bonded"
    );
    // The LS-DYNA rule bonds the same pair across the 1.35 mm MAXGAP.
    assert_eq!(pair(&model(&config(|_| {})), R, R, 1.0 * MM).bonds.len(), 1);
}

#[test]
fn a_bond_cap_keeps_each_particles_nearest_partners_mutually() {
    let p = cluster(3, 40);
    let all = World::free(&model(&config(|_| {})), p.clone());
    let capped = World::free(&model(&config(|c| c.bond.max_bonds = 4)), p);
    assert!(capped.bonds.len() < all.bonds.len());
    let mut count = vec![0usize; capped.particles.len()];
    for (i, j) in capped.bonds.pairs() {
        count[i as usize] += 1;
        count[j as usize] += 1;
    }
    assert!(count.iter().all(|&c| c <= 4), "{count:?}");
    // Each kept bond is among the 4 smallest gaps of both of its particles.
    let gaps = |w: &World, q: usize| {
        let mut g: Vec<Real> = w
            .bonds
            .pairs()
            .filter(|&(i, j)| i as usize == q || j as usize == q)
            .map(|(i, j)| {
                let (i, j) = (i as usize, j as usize);
                (w.particles.pos[j] - w.particles.pos[i]).norm()
                    - w.particles.radius[i]
                    - w.particles.radius[j]
            })
            .collect();
        g.sort_by(Real::total_cmp);
        g
    };
    for (i, j) in capped.bonds.pairs() {
        let (i, j) = (i as usize, j as usize);
        let p = &capped.particles;
        let gap = (p.pos[j] - p.pos[i]).norm() - p.radius[i] - p.radius[j];
        for q in [i, j] {
            let fourth = gaps(&all, q).get(3).copied().unwrap_or(Real::INFINITY);
            assert!(gap <= fourth, "bond {i}-{j} is not among {q}'s 4 nearest");
        }
    }
}

#[test]
fn the_geometric_platen_reading_is_normk_times_the_geometric_mean() {
    let m = model(&config(|c| {
        c.contact.normk = 0.1;
        c.platen.stiffness = bpmcal::io::config::PlatenStiffness::Geometric;
    }));
    let (kr, ks) = (20.76e9 / 1.5 * R, 200e9 / 1.2 * R);
    assert_rel(
        m.platen_kn(R, 1.0, 1.0),
        0.1 * (kr * ks).sqrt(),
        1e-12,
        "ISOFT 1",
    );
}

#[test]
fn the_soft_platen_reading_is_half_sofscl_mass_over_the_lsdyna_step_squared() {
    let soft = |c: &mut Config| {
        c.contact.normk = 0.1;
        c.platen.stiffness = PlatenStiffness::Soft;
        c.platen.sfp = 2.0;
    };
    // One sphere pressed on the platen: force = SFP 0.5 SOFSCL m / step² times the overlap.
    let m = model(&config(soft));
    let p = Particles::new(vec![Vec3::zeros()], vec![R], m.density);
    let mass = p.mass[0];
    let mut w = World::free(&m, p);
    let step = 1e-7;
    w.platens = vec![bpmcal::engine::platens::Platen::new(
        &m,
        &w.particles,
        -R,
        1.0,
        step,
    )];
    let kp = 2.0 * 0.5 * 0.1 * mass / (step * step);
    pin(&mut w, 0);
    w.particles.vel[0] = Vec3::new(0.0, -0.01, 0.0);
    for _ in 0..50 {
        w.step(&m).unwrap();
    }
    w.particles.vel[0] = Vec3::zeros();
    w.step(&m).unwrap();
    let delta = -w.particles.pos[0].y;
    assert!(delta > 0.0);
    assert_rel(
        w.particles.force[0].y,
        kp * delta,
        1e-9,
        "soft platen force = k delta",
    );
    // A loaded disc takes the step as TSSFAC times the bonded disc's critical step, whatever
    // dt_safety is: halving the run's step leaves the physics alone.
    let at = |safety: Real| {
        let m = model(&config(|c| {
            soft(c);
            c.numerics.dt_safety = safety;
        }));
        let w = World::loaded(&m, cluster(3, 12));
        let step = TSSFAC * World::critical_step(&m, &w.particles, &w.bonds, &[]);
        let heaviest = w.particles.mass.iter().copied().fold(0.0, Real::max);
        assert_rel(
            w.platens[1].max_k().0,
            2.0 * 0.5 * 0.1 * heaviest / (step * step),
            1e-12,
            "soft platen of a loaded disc",
        );
        (w.platens[1].max_k().0, w.dt)
    };
    let (k8, dt8) = at(0.8);
    let (k4, dt4) = at(0.4);
    assert_eq!(k8, k4, "the soft stiffness does not follow dt_safety");
    assert_rel(dt4, 0.5 * dt8, 1e-12, "the run's step does");
}

#[test]
fn bond_dashpots_on_spinning_spheres_are_stable_at_the_damping_aware_limit_and_not_at_alpha_alone()
{
    let m = model(&config(|c| {
        unbreakable(c);
        c.contact.fric = 0.5;
        c.bond.alpha = 0.5;
        c.bond.damping = BondDamping::Dashpot;
    }));
    let w0 = World::free(&m, cluster(7, 40));
    let extra = Extra {
        bond_damping: 0.5,
        ..Extra::default()
    };
    let limit = stability::limit(&w0.particles, &w0.bonds, extra, true);
    assert!(
        limit.zeta > 0.5,
        "the dashpots' rate sets ζ: {}",
        limit.zeta
    );
    let e0 = w0.particles.kinetic_energy();
    let stable = run_at(&mut w0.clone(), &m, 0.97 * limit.critical_step(), 3000)
        .expect("stable below the damping-aware limit");
    assert!(stable < 10.0 * e0, "energy grew from {e0} to {stable}");
    // ζ = ALPHA alone allows a step that diverges.
    let alone = stability::Limit { zeta: 0.5, ..limit };
    let above = run_at(&mut w0.clone(), &m, 0.97 * alone.critical_step(), 3000);
    assert!(
        above.as_ref().map_or(true, |e| *e > 1e3 * e0),
        "ζ = ALPHA was enough after all: {above:?} (E0 {e0}, ζ found {})",
        limit.zeta
    );
}

/// One pinned sphere of radius R at the origin, touching a platen below it.
fn sphere_on_a_platen(m: &bpmcal::Model) -> World {
    let p = Particles::new(vec![Vec3::zeros()], vec![R], m.density);
    let mut w = World::free(m, p);
    w.platens = vec![bpmcal::engine::platens::Platen::new(
        m,
        &w.particles,
        -R,
        1.0,
        w.dt,
    )];
    pin(&mut w, 0);
    w
}
