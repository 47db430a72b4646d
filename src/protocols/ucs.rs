//! The unconfined (uniaxial) compression test (ISRM 1979): a bonded cylinder of the disc's
//! diameter and `ucs_height_ratio` times its height, axis along y, between the same platens
//! and loaded by the same driver (`loading`) as the Brazilian disc.
//!
//! Compression is positive. Stress σ = F / (π R²) with F the mean platen force. Like the
//! lab's strain gauges, the strains are read on the specimen, away from the platens:
//! - axial: the shortening of the distance between two bands of particles at y = ±H/4,
//!   over its initial value;
//! - lateral: minus the mean radial expansion Δρ/ρ₀ of the particles of the outer shell
//!   (ρ₀ > R − 2.5 r_max) between the two bands.
//!
//! E is the tangent modulus at 50 % of the peak (least-squares slope of σ against ε_axial
//! over 40-60 % of the peak, on the rising curve) and the secant modulus σ₅₀ / ε₅₀; ν is
//! minus the slope of ε_lateral against ε_axial over the same points. The platen modulus is
//! the secant modulus with the platen travel over H as strain: what a crosshead reading
//! would give, the platen contacts included.

use crate::engine::bonds;
use crate::engine::packing::{self, PackingStats};
use crate::engine::particles::Particles;
use crate::engine::world::World;
use crate::error::{Error, Result};
use crate::math::{Real, GPA, MM, MPA};
use crate::model::Model;
use crate::protocols::loading::{self, Progress, Protocol, Record, Sample};
use serde::Serialize;
use std::f64::consts::PI;
use std::time::Instant;

/// The gauges at one sample.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct Gauges {
    /// Axial strain between the gauge bands (shortening positive).
    pub axial: Real,
    /// Lateral strain of the outer shell (expansion negative).
    pub lateral: Real,
}

/// Everything measured in one compression test.
#[derive(Clone, Debug, Serialize)]
pub struct Compression {
    /// The load curve.
    pub curve: Vec<Sample>,
    /// The gauges, one per sample.
    pub gauges: Vec<Gauges>,
    /// Index of the peak sample.
    pub peak_index: usize,
    /// Uniaxial compressive strength [Pa].
    pub ucs: Real,
    /// Tangent Young's modulus at 50 % of the peak [Pa].
    pub youngs_modulus_tangent: Real,
    /// Secant Young's modulus at 50 % of the peak [Pa].
    pub youngs_modulus_secant: Real,
    /// Secant modulus from the platen travel [Pa] (platen contacts included).
    pub youngs_modulus_platen: Real,
    /// Poisson's ratio at 50 % of the peak.
    pub poisson_ratio: Real,
    /// Axial gauge strain at the peak.
    pub axial_strain_at_peak: Real,
    /// |F_top - F_bottom| / mean at the peak.
    pub force_imbalance_at_peak: Real,
    /// Kinetic over strain energy at the peak.
    pub kinetic_ratio_at_peak: Real,
    /// Bonds at the start.
    pub bonds: usize,
    /// Bonds broken by the peak.
    pub bonds_broken_at_peak: usize,
    /// Bonds broken by the end.
    pub bonds_broken: usize,
    /// How the run went; its geometry is the cylinder's diameter and height [m].
    #[serde(flatten)]
    pub run: Record,
}

/// The cylinder's part of the protocol: its gauges; it is never cut, the run stops on the
/// post-peak drop to [`UCS_STOP`] of the peak.
struct Cylinder {
    upper: Vec<usize>,
    lower: Vec<usize>,
    length: Real,
    shell: Vec<(usize, Real)>,
}

impl Cylinder {
    fn new(w: &World, radius: Real, height: Real, r_max: Real) -> Result<Cylinder> {
        let p = &w.particles;
        let band = |y0: Real| -> Vec<usize> {
            (0..p.len())
                .filter(|&i| (p.pos[i].y - y0).abs() < 1.5 * r_max)
                .collect()
        };
        let (upper, lower) = (band(0.25 * height), band(-0.25 * height));
        let shell: Vec<(usize, Real)> = (0..p.len())
            .filter_map(|i| {
                let rho = p.pos[i].x.hypot(p.pos[i].z);
                (rho > radius - 2.5 * r_max && p.pos[i].y.abs() < 0.25 * height).then_some((i, rho))
            })
            .collect();
        if upper.is_empty() || lower.is_empty() || shell.is_empty() {
            return Err(Error::invalid(
                "specimen.ucs_height_ratio",
                "leaves no particles for the strain gauges; the cylinder must be at least 4 r_max high and wide",
            ));
        }
        let mut c = Cylinder {
            upper,
            lower,
            length: 1.0,
            shell,
        };
        c.length = c.gauge_length(w);
        Ok(c)
    }

    fn gauge_length(&self, w: &World) -> Real {
        let mean =
            |s: &[usize]| s.iter().map(|&i| w.particles.pos[i].y).sum::<Real>() / s.len() as Real;
        mean(&self.upper) - mean(&self.lower)
    }
}

impl Protocol for Cylinder {
    type Probe = Gauges;
    fn probe(&mut self, w: &World) -> Gauges {
        let p = &w.particles;
        let expansion = self
            .shell
            .iter()
            .map(|&(i, rho0)| p.pos[i].x.hypot(p.pos[i].z) / rho0 - 1.0)
            .sum::<Real>()
            / self.shell.len() as Real;
        Gauges {
            axial: 1.0 - self.gauge_length(w) / self.length,
            lateral: -expansion,
        }
    }
    fn cut(&mut self, _: &World) -> bool {
        false
    }
    fn can_cut(&self) -> bool {
        false
    }
    fn stop_fraction(&self, model_stop: Real) -> Real {
        model_stop.max(UCS_STOP)
    }
}

/// A compression test ends once the force has fallen to this share of its peak (or the
/// model's `stop_fraction`, if higher): all it measures (UCS, and E and ν at 50 % of the
/// peak) lies before that fall, and a sheared cylinder's friction holds a residual force
/// that a lower share would wait for to the end of the stroke.
pub const UCS_STOP: Real = 0.5;

/// The compression cylinder of `model`: its radius is the disc's, its height `ucs_height` [m].
fn shape(model: &Model) -> (Real, Real) {
    (model.disc_radius, model.ucs_height)
}

/// The number of particles of the compression cylinder of `model` (drawn, not packed).
pub fn particles(model: &Model) -> usize {
    let (radius, height) = shape(model);
    packing::count(model, radius, height)
}

/// Packs and bonds the compression cylinder of `model` between two platens touching it.
pub fn specimen(model: &Model) -> Result<(World, PackingStats)> {
    let (radius, height) = shape(model);
    let (particles, stats) = packing::column(model, radius, height)?;
    Ok((World::loaded(model, particles), stats))
}

/// The bond network's affine (Voigt) Young's modulus [Pa]: the isotropic network's
/// C₀ = Σ k_n L₀² / V (V = π R² H) over the bonds the MAXGAP rule of `model` makes on the
/// unbonded cylinder `particles` (`cylinder`), and E = C₀ (2 + 3a) / (3 (4 + a)) with a = PBS.
/// It is proportional to PBN and follows SFA, the bond length reading and MAXGAP's
/// coordination; it leaves out bending, twisting, the contacts and the non-affine relaxation,
/// so it gives E's shape, not its level: over six granite sets the compression test's E
/// over it was 0.96-1.04 (docs/calibration.md, "E").
pub fn affine_modulus(model: &Model, particles: &Particles) -> Real {
    let mut p = particles.clone();
    let bonds = bonds::create(model, &mut p);
    let (radius, height) = shape(model);
    let volume = PI * radius * radius * height;
    let c0: Real = (bonds.info.iter())
        .map(|b| b.section.kn * b.l0 * b.l0)
        .sum::<Real>()
        / volume;
    let a = model.bond.pbs;
    c0 * (2.0 + 3.0 * a) / (3.0 * (4.0 + a))
}

/// The bond network's affine (Voigt) Poisson's ratio, (1 − a) / (4 + a) for a = PBS, the bond's
/// shear-to-normal stiffness ratio: the ν of [`affine_modulus`]'s isotropic network. It falls
/// with PBS, from 1/4 at PBS → 0.
pub fn affine_poisson(pbs: Real) -> Real {
    (1.0 - pbs) / (4.0 + pbs)
}

/// The unbonded compression cylinder of `model` (its seed).
pub fn cylinder(model: &Model) -> Result<Particles> {
    let (radius, height) = shape(model);
    Ok(packing::column(model, radius, height)?.0)
}

/// Runs the compression test of `model`, reporting progress at every sample.
pub fn run(model: &Model, progress: impl FnMut(Progress)) -> Result<(Compression, World)> {
    let start = Instant::now();
    let (w, packing) = specimen(model)?;
    run_on(model, w, packing, start, progress)
}

/// Runs the compression test on a cylinder `w` already built from `model` (`specimen`);
/// `wall_s` counts from `start`.
pub fn run_on(
    model: &Model,
    mut w: World,
    packing: PackingStats,
    start: Instant,
    progress: impl FnMut(Progress),
) -> Result<(Compression, World)> {
    let (radius, height) = shape(model);
    let mut cylinder = Cylinder::new(&w, radius, height, model.r_max)?;
    let run = loading::drive(model, &mut w, &mut cylinder, progress)?;
    let area = PI * radius * radius;
    let stress: Vec<Real> = run.curve.iter().map(|s| s.force() / area).collect();
    let ucs = run.peak_force / area;
    let moduli = Moduli::fit(
        &stress,
        &run.probes,
        &run.curve,
        run.peak_index,
        ucs,
        height,
    );
    let m = Compression {
        peak_index: run.peak_index,
        ucs,
        youngs_modulus_tangent: moduli.tangent,
        youngs_modulus_secant: moduli.secant,
        youngs_modulus_platen: moduli.platen,
        poisson_ratio: moduli.poisson,
        axial_strain_at_peak: run.probes.get(run.peak_index).map_or(0.0, |g| g.axial),
        force_imbalance_at_peak: run.force_imbalance_at_peak,
        kinetic_ratio_at_peak: run.at_peak.kinetic_ratio,
        bonds: w.bonds_created,
        bonds_broken_at_peak: run.bonds_broken_at_peak,
        bonds_broken: w.cracks.len(),
        run: Record::of(&run, &w, packing, start, (2.0 * radius, height)),
        curve: run.curve,
        gauges: run.probes,
    };
    Ok((m, w))
}

/// Elastic constants read off the rising curve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Moduli {
    /// Tangent modulus at 50 % of the peak [Pa].
    pub tangent: Real,
    /// Secant modulus at 50 % of the peak [Pa].
    pub secant: Real,
    /// Secant modulus with the platen travel over the height as strain [Pa].
    pub platen: Real,
    /// Poisson's ratio at 50 % of the peak.
    pub poisson: Real,
}

impl Moduli {
    /// Fits the moduli to `stress` [Pa] and `gauges` on samples up to `peak` of a curve
    /// whose peak stress is `ucs`, on a specimen of `height` [m]. Zero where the curve has
    /// too few points between 40 and 60 % of the peak.
    pub fn fit(
        stress: &[Real],
        gauges: &[Gauges],
        curve: &[Sample],
        peak: usize,
        ucs: Real,
        height: Real,
    ) -> Moduli {
        let rising = 0..=peak.min(stress.len().saturating_sub(1));
        let window: Vec<usize> = rising
            .clone()
            .filter(|&k| (0.4 * ucs..=0.6 * ucs).contains(&stress[k]))
            .collect();
        let slope = |x: &dyn Fn(usize) -> Real, y: &dyn Fn(usize) -> Real| -> Real {
            let n = window.len() as Real;
            if window.len() < 2 {
                return 0.0;
            }
            let (mx, my) = (
                window.iter().map(|&k| x(k)).sum::<Real>() / n,
                window.iter().map(|&k| y(k)).sum::<Real>() / n,
            );
            let sxx: Real = window.iter().map(|&k| (x(k) - mx).powi(2)).sum();
            let sxy: Real = window.iter().map(|&k| (x(k) - mx) * (y(k) - my)).sum();
            if sxx > 0.0 {
                sxy / sxx
            } else {
                0.0
            }
        };
        let axial = |k: usize| gauges[k].axial;
        let tangent = slope(&axial, &|k| stress[k]);
        let poisson = -slope(&axial, &|k| gauges[k].lateral);
        // The first crossing of half the peak, interpolated.
        let half = 0.5 * ucs;
        let cross = rising.clone().skip(1).find(|&k| stress[k] >= half);
        let (secant, platen) = cross.map_or((0.0, 0.0), |k| {
            let f = (half - stress[k - 1]) / (stress[k] - stress[k - 1]).max(Real::MIN_POSITIVE);
            let at = |a: Real, b: Real| a + f * (b - a);
            let eps = at(gauges[k - 1].axial, gauges[k].axial);
            let travel = at(curve[k - 1].displacement, curve[k].displacement) / height;
            (
                if eps > 0.0 { half / eps } else { 0.0 },
                if travel > 0.0 { half / travel } else { 0.0 },
            )
        });
        Moduli {
            tangent,
            secant,
            platen,
            poisson,
        }
    }
}

impl Compression {
    /// UCS [MPa].
    pub fn ucs_mpa(&self) -> Real {
        self.ucs / MPA
    }
    /// Tangent Young's modulus [GPa].
    pub fn youngs_modulus_gpa(&self) -> Real {
        self.youngs_modulus_tangent / GPA
    }
    /// Platen travel at the peak [mm].
    pub fn peak_displacement_mm(&self) -> Real {
        self.curve
            .get(self.peak_index)
            .map_or(0.0, |s| s.displacement)
            / MM
    }
    /// Axial stress of every sample [MPa].
    pub fn stress_mpa(&self) -> Vec<Real> {
        let r = 0.5 * self.run.geometry.0;
        self.curve
            .iter()
            .map(|s| s.force() / (PI * r * r) / MPA)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_affine_poisson_ratio_is_a_quarter_without_shear_stiffness_and_falls_with_pbs() {
        // (1 - a) / (4 + a): 1/4 at a = 0, 0.75 / 4.25 at the study's PBS 0.25, 0 at a = 1.
        assert_eq!(affine_poisson(0.0), 0.25);
        assert!((affine_poisson(0.25) - 0.75 / 4.25).abs() < 1e-15);
        assert_eq!(affine_poisson(1.0), 0.0);
        assert!(affine_poisson(0.1) > affine_poisson(0.2));
    }

    #[test]
    fn moduli_of_a_linear_curve_are_its_slopes() {
        // σ = 20 GPa ε up to ε = 5e-3 (100 MPa), lateral = -0.25 ε, platen travel 1.5 ε H.
        let (e, nu, h) = (20e9, 0.25, 0.1);
        let eps: Vec<Real> = (0..=50).map(|k| k as Real * 1e-4).collect();
        let stress: Vec<Real> = eps.iter().map(|x| e * x).collect();
        let gauges: Vec<Gauges> = eps
            .iter()
            .map(|&x| Gauges {
                axial: x,
                lateral: -nu * x,
            })
            .collect();
        let curve: Vec<Sample> = eps
            .iter()
            .map(|&x| Sample {
                displacement: 1.5 * x * h,
                force_top: 0.0,
                force_bottom: 0.0,
                broken: 0,
            })
            .collect();
        let m = Moduli::fit(&stress, &gauges, &curve, 50, 100e6, h);
        assert!((m.tangent / e - 1.0).abs() < 1e-9, "{m:?}");
        assert!((m.secant / e - 1.0).abs() < 1e-9, "{m:?}");
        assert!((m.platen / (e / 1.5) - 1.0).abs() < 1e-9, "{m:?}");
        assert!((m.poisson - nu).abs() < 1e-9, "{m:?}");
    }

    #[test]
    fn a_toe_lowers_the_secant_modulus_below_the_tangent() {
        // ε = σ / E + a toe of 1e-3 closed by 10 MPa.
        let e = 20e9;
        let stress: Vec<Real> = (0..=100).map(|k| k as Real * 1e6).collect();
        let gauges: Vec<Gauges> = stress
            .iter()
            .map(|&s| Gauges {
                axial: s / e + 1e-3 * (1.0 - (-s / 10e6).exp()),
                lateral: 0.0,
            })
            .collect();
        let curve: Vec<Sample> = gauges
            .iter()
            .map(|g| Sample {
                displacement: g.axial * 0.1,
                force_top: 0.0,
                force_bottom: 0.0,
                broken: 0,
            })
            .collect();
        let m = Moduli::fit(&stress, &gauges, &curve, 100, 100e6, 0.1);
        // The toe's tail, 1e-3 / 10 MPa e^(-σ / 10 MPa), still softens 40-60 MPa by 0.3-4 %.
        assert!(m.tangent < e && (m.tangent / e - 1.0).abs() < 0.03, "{m:?}");
        // secant: 50 MPa / (2.5e-3 + 1e-3 (1 - e^-5)) = 14.3 GPa
        assert!((m.secant / 14.3e9 - 1.0).abs() < 0.01, "{m:?}");
    }
}
