//! Parallel bond (`*DEFINE_DE_BOND`, BDFORM = 1), read as Potyondy & Cundall (2004).
//!
//! Geometry, with R̄ = SFA min(r_A, r_B): area Ā = π R̄², bending inertia Ī = π R̄⁴/4,
//! polar inertia J̄ = π R̄⁴/2. Stiffness per area k̄n = PBN / (r_A + r_B) (or PBN / L0),
//! k̄s = PBS k̄n; whole-bond stiffnesses K_n = k̄n Ā, K_s = k̄s Ā, K_b = k̄n Ī, K_t = k̄s J̄.
//!
//! Law (tension positive, n from A to B, motion of B relative to A):
//! F_n = K_n (L - L0) (absolute, drift-free); F_s += K_s ΔU_s; M_t += K_t Δθ_n; M_b += K_b Δθ_s,
//! with the stored shear force and bending moment carried along with the turning bond plane.
//! F_n n + F_s acts on A at the bond centre, its opposite on B; the moments act on A, their
//! opposite on B.
//!
//! Failure (every step): σ = F_n / Ā + β |M_b| R̄ / Ī ≥ PBN_S (tension), or
//! τ = |F_s| / Ā + β |M_t| R̄ / J̄ ≥ PBS_S (shear); β = BENDSF (0 when BENDSF = -1).
//! A broken bond is gone for good (reference notes ../shared/reference/model.md 1.3.4-1.3.5).

use crate::math::{Real, Vec3};
use serde::Serialize;

/// Constants of one bond, derived once at creation.
#[derive(Clone, Debug)]
pub struct Section {
    /// Bond radius R̄ [m].
    pub radius: Real,
    /// Area Ā [m²].
    pub area: Real,
    /// Bending second moment Ī [m⁴].
    pub inertia: Real,
    /// Polar moment J̄ [m⁴].
    pub polar: Real,
    /// Normal stiffness K_n [N/m].
    pub kn: Real,
    /// Shear stiffness K_s [N/m].
    pub ks: Real,
    /// Bending stiffness K_b [N m/rad].
    pub kb: Real,
    /// Twisting stiffness K_t [N m/rad].
    pub kt: Real,
    /// Tensile strength PBN_S [Pa]; `None` = unbreakable in tension.
    pub tensile: Option<Real>,
    /// Shear strength PBS_S [Pa]; `None` = unbreakable in shear.
    pub shear: Option<Real>,
    /// Weight β of the moment terms in the failure test.
    pub beta: Real,
    /// σ / PBN_S = a F_n + b |M_b|: (1 / (Ā PBN_S), β R̄ / (Ī PBN_S)); zeros if unbreakable.
    pub tension_ratio: [Real; 2],
    /// τ / PBS_S = a |F_s| + b |M_t|: (1 / (Ā PBS_S), β R̄ / (J̄ PBS_S)); zeros if unbreakable.
    pub shear_ratio: [Real; 2],
}

/// Forces carried by a bond (its state).
#[derive(Clone, Debug, Default)]
pub struct State {
    /// Shear force on A [N], in the bond plane.
    pub fs: Vec3,
    /// Bending moment on A [N m], in the bond plane.
    pub mb: Vec3,
    /// Twisting moment on A about n [N m].
    pub mt: Real,
}

/// How a bond failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// σ reached PBN_S.
    Tension,
    /// τ reached PBS_S.
    Shear,
}

/// σ/PBN_S and τ/PBS_S of a bond with failure coefficients `fail` carrying F_n, |M_b|,
/// |F_s| and M_t; it breaks when either reaches 1.
pub fn ratios(fail: [Real; 4], fn_: Real, mb: Real, fs: Real, mt: Real) -> (Real, Real) {
    (
        fail[0] * fn_ + fail[1] * mb,
        fail[2] * fs + fail[3] * mt.abs(),
    )
}

/// Forces of one bond on its particles after an update (zero if it broke).
#[derive(Clone, Copy, Debug, Default)]
pub struct Forces {
    /// Force on i [N] (j receives the opposite).
    pub force: Vec3,
    /// Torque to add to i and torque to subtract from j [N m]: lever arm x force + moment.
    pub torque: [Vec3; 2],
}

/// A bond that broke in this update: how, and from the centre of i to the bond point [m].
pub type Break = Option<(Mode, Vec3)>;

impl Section {
    /// Fills the failure coefficients from the strengths; call after setting them.
    pub fn with_failure_coefficients(mut self) -> Section {
        self.tension_ratio = self.tensile.map_or([0.0; 2], |c| {
            [
                1.0 / (self.area * c),
                self.beta * self.radius / (self.inertia * c),
            ]
        });
        self.shear_ratio = self.shear.map_or([0.0; 2], |c| {
            [
                1.0 / (self.area * c),
                self.beta * self.radius / (self.polar * c),
            ]
        });
        self
    }

    /// Elastic energy stored in the bond [J].
    pub fn energy(&self, fn_: Real, s: &State) -> Real {
        0.5 * (fn_ * fn_ / self.kn
            + s.fs.norm_squared() / self.ks
            + s.mb.norm_squared() / self.kb
            + s.mt * s.mt / self.kt)
    }
}

/// What the step reads of one bond, packed together (the hot part of a bond).
#[derive(Clone, Copy, Debug)]
pub struct Core {
    /// First particle.
    pub i: u32,
    /// Second particle (`i < j`).
    pub j: u32,
    /// (r_i - r_j) / 2 [m]: the bond point sits at n (L/2 + offset) from the centre of i.
    pub offset: Real,
    /// Centre distance at creation [m].
    pub l0: Real,
    /// K_n [N/m], K_s [N/m], K_b [N m/rad], K_t [N m/rad].
    pub k: [Real; 4],
    /// Dashpot coefficients (normal, shear) [N s/m]; zero unless ALPHA is read as a dashpot.
    pub c: [Real; 2],
    /// Failure coefficients: σ/PBN_S = f0 F_n + f1 |M_b|, τ/PBS_S = f2 |F_s| + f3 |M_t|.
    pub fail: [Real; 4],
}

/// The constants of [`LANES`] bonds, one per lane (see `bonds::Bonds`).
#[derive(Clone, Copy, Debug)]
pub struct CoreGroup {
    /// First particles.
    pub i: [u32; LANES],
    /// Second particles.
    pub j: [u32; LANES],
    /// Offsets of the bond points.
    pub offset: Lanes,
    /// Lengths at creation.
    pub l0: Lanes,
    /// K_n, K_s, K_b, K_t.
    pub k: [Lanes; 4],
    /// Dashpot coefficients.
    pub c: [Lanes; 2],
    /// Failure coefficients.
    pub fail: [Lanes; 4],
}

impl CoreGroup {
    /// A group whose every lane holds `c`.
    pub fn filled(c: &Core) -> CoreGroup {
        CoreGroup {
            i: [c.i; LANES],
            j: [c.j; LANES],
            offset: [c.offset; LANES],
            l0: [c.l0; LANES],
            k: c.k.map(|x| [x; LANES]),
            c: c.c.map(|x| [x; LANES]),
            fail: c.fail.map(|x| [x; LANES]),
        }
    }

    /// Puts `c` in lane `l`.
    pub fn set(&mut self, l: usize, c: &Core) {
        self.i[l] = c.i;
        self.j[l] = c.j;
        self.offset[l] = c.offset;
        self.l0[l] = c.l0;
        for q in 0..4 {
            self.k[q][l] = c.k[q];
            self.fail[q][l] = c.fail[q];
        }
        for q in 0..2 {
            self.c[q][l] = c.c[q];
        }
    }

    /// The bond in lane `l`.
    pub fn get(&self, l: usize) -> Core {
        Core {
            i: self.i[l],
            j: self.j[l],
            offset: self.offset[l],
            l0: self.l0[l],
            k: self.k.map(|x| x[l]),
            c: self.c.map(|x| x[l]),
            fail: self.fail.map(|x| x[l]),
        }
    }
}

/// The states of [`LANES`] bonds, one per lane.
#[derive(Clone, Copy, Debug)]
pub struct StateGroup {
    /// Shear forces (x, y, z lanes).
    pub fs: [Lanes; 3],
    /// Bending moments.
    pub mb: [Lanes; 3],
    /// Twisting moments.
    pub mt: Lanes,
}

impl StateGroup {
    /// A group whose every lane holds `s`.
    pub fn filled(s: &State) -> StateGroup {
        let mut g = StateGroup {
            fs: [[0.0; LANES]; 3],
            mb: [[0.0; LANES]; 3],
            mt: [0.0; LANES],
        };
        for l in 0..LANES {
            g.set(l, s);
        }
        g
    }

    /// Puts `s` in lane `l`.
    pub fn set(&mut self, l: usize, s: &State) {
        for q in 0..3 {
            self.fs[q][l] = s.fs[q];
            self.mb[q][l] = s.mb[q];
        }
        self.mt[l] = s.mt;
    }

    /// The state in lane `l`.
    pub fn get(&self, l: usize) -> State {
        State {
            fs: Vec3::new(self.fs[0][l], self.fs[1][l], self.fs[2][l]),
            mb: Vec3::new(self.mb[0][l], self.mb[1][l], self.mb[2][l]),
            mt: self.mt[l],
        }
    }
}

/// Positions and velocities of all particles, as the bond law reads them.
#[derive(Clone, Copy, Debug)]
pub struct Motion<'a> {
    /// Centres [m].
    pub pos: &'a [Vec3],
    /// Velocities [m/s].
    pub vel: &'a [Vec3],
    /// Angular velocities [rad/s].
    pub ang_vel: &'a [Vec3],
}

/// Bonds advanced together by [`update`], one per SIMD lane.
pub const LANES: usize = 4;

/// One value per lane.
pub type Lanes = [Real; LANES];

#[inline(always)]
fn lanes(mut f: impl FnMut(usize) -> Real) -> Lanes {
    let mut a = [0.0; LANES];
    for (l, x) in a.iter_mut().enumerate() {
        *x = f(l);
    }
    a
}

/// A 3-vector per lane (structure of arrays, so the arithmetic vectorises).
#[derive(Clone, Copy)]
struct V {
    x: Lanes,
    y: Lanes,
    z: Lanes,
}

impl V {
    #[inline(always)]
    fn gather(f: impl Fn(usize) -> Vec3) -> V {
        V {
            x: lanes(|l| f(l).x),
            y: lanes(|l| f(l).y),
            z: lanes(|l| f(l).z),
        }
    }
    #[inline(always)]
    fn get(&self, l: usize) -> Vec3 {
        Vec3::new(self.x[l], self.y[l], self.z[l])
    }
    #[inline(always)]
    fn dot(&self, o: &V) -> Lanes {
        lanes(|l| self.x[l] * o.x[l] + self.y[l] * o.y[l] + self.z[l] * o.z[l])
    }
    #[inline(always)]
    fn cross(&self, o: &V) -> V {
        V {
            x: lanes(|l| self.y[l] * o.z[l] - self.z[l] * o.y[l]),
            y: lanes(|l| self.z[l] * o.x[l] - self.x[l] * o.z[l]),
            z: lanes(|l| self.x[l] * o.y[l] - self.y[l] * o.x[l]),
        }
    }
    #[inline(always)]
    fn map2(&self, o: &V, f: impl Fn(Real, Real) -> Real) -> V {
        V {
            x: lanes(|l| f(self.x[l], o.x[l])),
            y: lanes(|l| f(self.y[l], o.y[l])),
            z: lanes(|l| f(self.z[l], o.z[l])),
        }
    }
    #[inline(always)]
    fn add(&self, o: &V) -> V {
        self.map2(o, |a, b| a + b)
    }
    #[inline(always)]
    fn sub(&self, o: &V) -> V {
        self.map2(o, |a, b| a - b)
    }
    #[inline(always)]
    fn scale(&self, s: &Lanes) -> V {
        V {
            x: lanes(|l| self.x[l] * s[l]),
            y: lanes(|l| self.y[l] * s[l]),
            z: lanes(|l| self.z[l] * s[l]),
        }
    }
    /// Carries a stored in-plane vector along with the plane of `n` (see `follow_plane`).
    #[inline(always)]
    fn follow(&self, n: &V, spin: &Lanes) -> V {
        let p = self.sub(&n.scale(&self.dot(n)));
        p.add(&n.cross(&p).scale(spin))
    }
}

/// Advances the bond group `c` with states `s` by one step of `dt`, the particles moving as
/// `p` (velocities at mid-step); the forces of its first `out.len()` lanes into `out`, and
/// which of them broke.
///
/// Per bond, n the unit vector from i to j at length L, lever arms a_i n and a_j n with
/// a_i = L/2 + offset, a_j = offset - L/2:
/// - relative velocity at the bond point v = v_j - v_i + (a_j ω_j - a_i ω_i) × n, split into
///   v_n and v_s; relative spin ω = ω_j - ω_i, split into ω_n and ω_s;
/// - F_s and M_b carried with the plane, then F_s += K_s v_s dt, M_b += K_b ω_s dt,
///   M_t += K_t ω_n dt; F_n = K_n (L - L0);
/// - breaks when σ/PBN_S = f0 F_n + f1 |M_b| ≥ 1 or τ/PBS_S = f2 |F_s| + f3 |M_t| ≥ 1,
///   compared in squares (no square root while intact), the mode the larger ratio;
/// - force on i: n (F_n + c_n v_n) + F_s + c_s v_s; moment M_b + M_t n; torques
///   a (n × F) + moment.
#[inline(always)]
pub fn update(
    c: &CoreGroup,
    s: &mut StateGroup,
    p: &Motion,
    dt: Real,
    out: &mut [Forces],
) -> [Break; LANES] {
    let m = out.len();
    debug_assert!((1..=LANES).contains(&m));
    let (offset, l0) = (&c.offset, &c.l0);
    let [kn, ks, kb, kt] = &c.k;
    let [cn, cs] = &c.c;
    let [f0, f1, f2, f3] = &c.fail;
    let fs0 = V {
        x: s.fs[0],
        y: s.fs[1],
        z: s.fs[2],
    };
    let mb0 = V {
        x: s.mb[0],
        y: s.mb[1],
        z: s.mb[2],
    };
    let mt0 = s.mt;
    let (i, j) = (|l: usize| c.i[l] as usize, |l: usize| c.j[l] as usize);
    let xi = V::gather(|l| p.pos[i(l)]);
    let xj = V::gather(|l| p.pos[j(l)]);
    let vi = V::gather(|l| p.vel[i(l)]);
    let vj = V::gather(|l| p.vel[j(l)]);
    let wi = V::gather(|l| p.ang_vel[i(l)]);
    let wj = V::gather(|l| p.ang_vel[j(l)]);

    let d = xj.sub(&xi);
    let len2 = d.dot(&d);
    let inv = lanes(|l| 1.0 / len2[l].sqrt());
    let len = lanes(|l| len2[l] * inv[l]);
    let n = d.scale(&inv);
    let a_i = lanes(|l| 0.5 * len[l] + offset[l]);
    let a_j = lanes(|l| offset[l] - 0.5 * len[l]);
    let v = vj
        .sub(&vi)
        .add(&wj.scale(&a_j).sub(&wi.scale(&a_i)).cross(&n));
    let w = wj.sub(&wi);
    let turn = wi.add(&wj).dot(&n);
    let spin = lanes(|l| 0.5 * turn[l] * dt);
    let vn = v.dot(&n);
    let vs = v.sub(&n.scale(&vn));
    let wn = w.dot(&n);
    let ws = w.sub(&n.scale(&wn));
    let fs = fs0.follow(&n, &spin).add(&vs.scale(&lanes(|l| ks[l] * dt)));
    let mb = mb0.follow(&n, &spin).add(&ws.scale(&lanes(|l| kb[l] * dt)));
    let mt = lanes(|l| mt0[l] + kt[l] * wn[l] * dt);
    let fn_ = lanes(|l| kn[l] * (len[l] - l0[l]));
    let (mb2, fs2) = (mb.dot(&mb), fs.dot(&fs));
    let rest_t = lanes(|l| 1.0 - f0[l] * fn_[l]);
    let rest_s = lanes(|l| 1.0 - f3[l] * mt[l].abs());
    let broken = |l: usize| {
        let tension = rest_t[l] <= 0.0 || f1[l] * f1[l] * mb2[l] >= rest_t[l] * rest_t[l];
        let shear = rest_s[l] <= 0.0 || f2[l] * f2[l] * fs2[l] >= rest_s[l] * rest_s[l];
        tension || shear
    };
    let force = n
        .scale(&lanes(|l| fn_[l] + cn[l] * vn[l]))
        .add(&fs)
        .add(&vs.scale(cs));
    let moment = mb.add(&n.scale(&mt));
    let nf = n.cross(&force);
    let ti = nf.scale(&a_i).add(&moment);
    let tj = nf.scale(&a_j).add(&moment);
    s.fs = [fs.x, fs.y, fs.z];
    s.mb = [mb.x, mb.y, mb.z];
    s.mt = mt;
    let mut breaks = [None; LANES];
    for (l, out) in out.iter_mut().enumerate() {
        if broken(l) {
            let (sigma, tau) = ratios(
                [f0[l], f1[l], f2[l], f3[l]],
                fn_[l],
                mb2[l].sqrt(),
                fs2[l].sqrt(),
                mt[l],
            );
            s.set(l, &State::default());
            *out = Forces::default();
            let mode = if sigma >= tau {
                Mode::Tension
            } else {
                Mode::Shear
            };
            breaks[l] = Some((mode, n.get(l) * a_i[l]));
        } else {
            *out = Forces {
                force: force.get(l),
                torque: [ti.get(l), tj.get(l)],
            };
        }
    }
    breaks
}
