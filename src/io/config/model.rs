//! The config checked range by range, section by section in the file's order, and turned into
//! the SI model: the only place config units are converted.

use super::{
    BondConfig, Config, ContactConfig, LoadingConfig, MaterialConfig, NumericsConfig, PlatenConfig,
    SpecimenConfig, TestSystemConfig,
};
use crate::error::{Error, Result};
use crate::math::{Real, GPA, G_CM3, KN, MM, MPA};
use crate::model::{
    BondParams, ContactParams, Layers, LoadingParams, Model, PlatenParams, Scatter, TestSystem,
    MAX_PARTICLES, TOUCHING,
};
use crate::readings::GapRule;
use std::f64::consts::PI;

fn check(ok: bool, key: &str, value: f64, accepted: &str) -> Result<()> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(Error::invalid(
            key,
            format!("must be {accepted}, got {value}"),
        ))
    }
}

/// K = E / (3 (1 - 2 nu)) [Pa] from E [GPa].
fn bulk(e: f64, nu: f64) -> Real {
    e * GPA / (3.0 * (1.0 - 2.0 * nu))
}

impl Model {
    /// Checks every range and derives the SI model.
    pub fn from_config(c: &Config) -> Result<Model> {
        if c.version != 1 {
            return Err(Error::invalid(
                "version",
                format!("must be 1, got {}", c.version),
            ));
        }
        let s = &c.specimen;
        let layers = specimen(s)?;
        let (density, bulk_modulus) = material(&c.material)?;
        let bond = bond(&c.bond, s, &c.loading)?;
        let contact = contact(&c.contact)?;
        let platen = platen(&c.platen)?;
        let loading = loading(&c.loading, s)?;
        let n = numerics(&c.numerics)?;
        let test_system = test_system(&c.test_system)?;
        Ok(Model {
            seed: c.seed,
            disc_radius: 0.5 * s.diameter_mm * MM,
            thickness: s.thickness_mm * MM,
            ucs_height: s.ucs_height_ratio * s.diameter_mm * MM,
            r_min: s.r_min_mm * MM,
            r_max: s.r_max_mm * MM,
            packing_density: s.packing_density,
            layers,
            density,
            bulk_modulus,
            bond,
            contact,
            platen,
            loading,
            test_system,
            dt_safety: n.dt_safety,
            inertia_scale: n.inertia_scale,
            skin: n.skin * s.r_min_mm * MM,
        })
    }
}

/// The specimen: sizes, packing and the particle count they imply; its weak layers in SI.
fn specimen(s: &SpecimenConfig) -> Result<Option<Layers>> {
    check(
        s.diameter_mm > 0.0,
        "specimen.diameter_mm",
        s.diameter_mm,
        "> 0 mm",
    )?;
    check(
        s.thickness_mm > 0.0,
        "specimen.thickness_mm",
        s.thickness_mm,
        "> 0 mm",
    )?;
    check(s.r_min_mm > 0.0, "specimen.r_min_mm", s.r_min_mm, "> 0 mm")?;
    check(
        s.r_max_mm >= s.r_min_mm,
        "specimen.r_max_mm",
        s.r_max_mm,
        &format!(">= specimen.r_min_mm ({})", s.r_min_mm),
    )?;
    check(
        (0.3..=0.64).contains(&s.packing_density),
        "specimen.packing_density",
        s.packing_density,
        "in [0.3, 0.64]",
    )?;
    let min_extent = s.diameter_mm.min(s.thickness_mm);
    check(
        min_extent >= 4.0 * s.r_max_mm,
        "specimen.thickness_mm",
        min_extent,
        &format!(
            "(with the diameter) at least 4 r_max = {} mm so the disc holds two particles across",
            4.0 * s.r_max_mm
        ),
    )?;
    check(
        (0.5..=4.0).contains(&s.ucs_height_ratio),
        "specimen.ucs_height_ratio",
        s.ucs_height_ratio,
        "in [0.5, 4] (ISRM: 2-3)",
    )?;
    // The larger specimen of the two tests, the compression cylinder or the disc.
    let r_mean = 0.5 * (s.r_min_mm + s.r_max_mm);
    let length = s.thickness_mm.max(s.ucs_height_ratio * s.diameter_mm);
    let particles = s.packing_density * 0.25 * PI * s.diameter_mm.powi(2) * length
        / (4.0 / 3.0 * PI * r_mean.powi(3));
    if particles > MAX_PARTICLES {
        return Err(Error::invalid(
            "specimen",
            format!(
                "would hold about {particles:.1e} particles (D {} mm, length {length} mm, radii {}-{} mm); at most {MAX_PARTICLES:.0e}: use larger particles or a smaller specimen",
                s.diameter_mm, s.r_min_mm, s.r_max_mm
            ),
        ));
    }
    let layers = match &s.layers {
        None => None,
        Some(l) => {
            check(
                (-90.0..=90.0).contains(&l.angle_deg),
                "specimen.layers.angle_deg",
                l.angle_deg,
                "in [-90, 90] deg",
            )?;
            check(
                l.spacing_mm >= 2.0 * s.r_max_mm,
                "specimen.layers.spacing_mm",
                l.spacing_mm,
                &format!(">= 2 r_max = {} mm", 2.0 * s.r_max_mm),
            )?;
            check(
                l.strength_factor > 0.0 && l.strength_factor <= 1.0,
                "specimen.layers.strength_factor",
                l.strength_factor,
                "in (0, 1]",
            )?;
            Some(Layers {
                angle: l.angle_deg.to_radians(),
                spacing: l.spacing_mm * MM,
                strength_factor: l.strength_factor,
            })
        }
    };
    Ok(layers)
}

/// The DES material: density [kg/m3] and bulk modulus [Pa].
fn material(m: &MaterialConfig) -> Result<(Real, Real)> {
    check(
        m.density_g_cm3 > 0.0,
        "material.density_g_cm3",
        m.density_g_cm3,
        "> 0 g/cm3",
    )?;
    check(
        m.youngs_modulus_gpa > 0.0,
        "material.youngs_modulus_gpa",
        m.youngs_modulus_gpa,
        "> 0 GPa",
    )?;
    check(
        m.poisson_ratio > -1.0 && m.poisson_ratio < 0.5,
        "material.poisson_ratio",
        m.poisson_ratio,
        "in (-1, 0.5)",
    )?;
    Ok((
        m.density_g_cm3 * G_CM3,
        bulk(m.youngs_modulus_gpa, m.poisson_ratio),
    ))
}

/// The bond, its strengths scaled by the size and rate laws to this disc and the lab's rate.
fn bond(b: &BondConfig, s: &SpecimenConfig, l: &LoadingConfig) -> Result<BondParams> {
    check(b.pbn > 0.0, "bond.pbn", b.pbn, "> 0 GPa")?;
    check(b.pbs > 0.0, "bond.pbs", b.pbs, "> 0")?;
    check(
        b.pbn_s >= 0.0,
        "bond.pbn_s",
        b.pbn_s,
        ">= 0 MPa (0 = unbreakable)",
    )?;
    check(
        b.pbs_s >= 0.0,
        "bond.pbs_s",
        b.pbs_s,
        ">= 0 MPa (0 = unbreakable)",
    )?;
    check(b.sfa > 0.0 && b.sfa <= 3.0, "bond.sfa", b.sfa, "in (0, 3]")?;
    check(
        (0.0..=1.0).contains(&b.alpha),
        "bond.alpha",
        b.alpha,
        "in [0, 1]",
    )?;
    check(
        b.bendsf == -1.0 || b.bendsf >= 0.0,
        "bond.bendsf",
        b.bendsf,
        "-1 or >= 0",
    )?;
    check(
        b.maxgap != 0.0,
        "bond.maxgap",
        b.maxgap,
        "non-zero (> 0 ratio of min radius, < 0 absolute gap in mm)",
    )?;
    let scatter = scatter(b)?;
    let strength_factor = strength_factor(b, s, l)?;
    let reach = match b.maxgap_rule {
        GapRule::Lsdyna if b.maxgap < 0.0 => -b.maxgap,
        GapRule::Touching => TOUCHING * s.r_min_mm,
        _ => b.maxgap.abs() * s.r_min_mm,
    };
    check(
        reach <= 4.0 * s.r_max_mm,
        "bond.maxgap",
        b.maxgap,
        &format!("a gap of at most 4 r_max = {} mm", 4.0 * s.r_max_mm),
    )?;
    Ok(BondParams {
        pbn: b.pbn * GPA,
        pbs: b.pbs,
        tensile_strength: (b.pbn_s > 0.0).then_some(b.pbn_s * MPA * strength_factor),
        shear_strength: (b.pbs_s > 0.0).then_some(b.pbs_s * MPA * strength_factor),
        sfa: b.sfa,
        alpha: b.alpha,
        damping: b.damping,
        moment_weight: if b.bendsf == -1.0 {
            0.0
        } else if b.bendsf == 0.0 {
            1.0
        } else {
            b.bendsf
        },
        maxgap: b.maxgap,
        gap_rule: b.maxgap_rule,
        length: b.stiffness_length,
        radius_rule: b.radius_rule,
        max_bonds: (b.max_bonds > 0).then_some(b.max_bonds as usize),
        scatter,
    })
}

/// The bonds' strength scatter (LS-DYNA's IDIST).
fn scatter(b: &BondConfig) -> Result<Scatter> {
    Ok(match b.idist {
        0 => Scatter::None,
        1 => {
            check(
                b.strength_cov > 0.0 && b.strength_cov <= 1.0,
                "bond.strength_cov",
                b.strength_cov,
                "in (0, 1] with idist = 1",
            )?;
            Scatter::Gaussian(b.strength_cov)
        }
        2 => {
            check(
                (1.0..=100.0).contains(&b.weibull_modulus),
                "bond.weibull_modulus",
                b.weibull_modulus,
                "in [1, 100] with idist = 2",
            )?;
            Scatter::Weibull(b.weibull_modulus)
        }
        v => {
            return Err(Error::invalid(
                "bond.idist",
                format!("must be 0 (none), 1 (Gaussian) or 2 (Weibull), got {v}; LS-DYNA's non-deterministic -1 and -2 are not offered, runs must repeat by seed"),
            ))
        }
    })
}

/// The factor on the bond strengths of the size law, (reference / D)^k, times the rate law,
/// 1 + C ln(rate / reference).
fn strength_factor(b: &BondConfig, s: &SpecimenConfig, l: &LoadingConfig) -> Result<Real> {
    check(
        b.size_exponent.abs() <= 2.0,
        "bond.size_exponent",
        b.size_exponent,
        "in [-2, 2]",
    )?;
    check(
        b.size_reference_mm > 0.0,
        "bond.size_reference_mm",
        b.size_reference_mm,
        "> 0 mm",
    )?;
    check(
        b.rate_reference_kn_s > 0.0,
        "bond.rate_reference_kn_s",
        b.rate_reference_kn_s,
        "> 0 kN/s",
    )?;
    let lab_rate = l.lab_rate_kn_s.unwrap_or(b.rate_reference_kn_s);
    check(
        lab_rate > 0.0,
        "loading.lab_rate_kn_s",
        lab_rate,
        "> 0 kN/s",
    )?;
    let rate_factor = 1.0 + b.rate_coefficient * (lab_rate / b.rate_reference_kn_s).ln();
    check(
        rate_factor > 0.1 && b.rate_coefficient.abs() <= 1.0,
        "bond.rate_coefficient",
        b.rate_coefficient,
        &format!("in [-1, 1], with a strength factor 1 + C ln(rate / reference) above 0.1 (here {rate_factor:.3})"),
    )?;
    Ok((b.size_reference_mm / s.diameter_mm).powf(b.size_exponent) * rate_factor)
}

/// The particle contact.
fn contact(k: &ContactConfig) -> Result<ContactParams> {
    check(
        k.ndamp >= 0.0 && k.ndamp <= 1.0,
        "contact.ndamp",
        k.ndamp,
        "in [0, 1]",
    )?;
    check(
        k.tdamp >= 0.0 && k.tdamp <= 1.0,
        "contact.tdamp",
        k.tdamp,
        "in [0, 1]",
    )?;
    check(k.fric >= 0.0, "contact.fric", k.fric, ">= 0")?;
    check(k.fricr >= 0.0, "contact.fricr", k.fricr, ">= 0")?;
    check(k.normk > 0.0, "contact.normk", k.normk, "> 0")?;
    check(k.sheark >= 0.0, "contact.sheark", k.sheark, ">= 0")?;
    check(
        k.parallel <= 1,
        "contact.parallel",
        k.parallel as f64,
        "0 or 1",
    )?;
    check(k.ignore <= 1, "contact.ignore", k.ignore as f64, "0 or 1")?;
    Ok(ContactParams {
        ndamp: k.ndamp,
        tdamp: k.tdamp,
        fric: k.fric,
        fricr: k.fricr,
        normk: k.normk,
        sheark: k.sheark,
        parallel: k.parallel == 1,
        ignore: k.ignore == 1,
        rotation: k.fric != 0.0,
    })
}

/// The steel platens.
fn platen(p: &PlatenConfig) -> Result<PlatenParams> {
    check(
        p.youngs_modulus_gpa > 0.0,
        "platen.youngs_modulus_gpa",
        p.youngs_modulus_gpa,
        "> 0 GPa",
    )?;
    check(
        p.poisson_ratio > -1.0 && p.poisson_ratio < 0.5,
        "platen.poisson_ratio",
        p.poisson_ratio,
        "in (-1, 0.5)",
    )?;
    check(
        p.density_g_cm3 > 0.0,
        "platen.density_g_cm3",
        p.density_g_cm3,
        "> 0 g/cm3",
    )?;
    check(p.fric >= 0.0, "platen.fric", p.fric, ">= 0")?;
    check(p.fricr >= 0.0, "platen.fricr", p.fricr, ">= 0")?;
    check(
        (0.0..=1.0).contains(&p.damp),
        "platen.damp",
        p.damp,
        "in [0, 1]",
    )?;
    check(p.sfp > 0.0, "platen.sfp", p.sfp, "> 0")?;
    check(
        p.sofscl > 0.0 && p.sofscl <= 1.0,
        "platen.sofscl",
        p.sofscl,
        "in (0, 1]",
    )?;
    Ok(PlatenParams {
        bulk_modulus: bulk(p.youngs_modulus_gpa, p.poisson_ratio),
        fric: p.fric,
        fricr: p.fricr,
        damp: p.damp,
        sfp: p.sfp,
        stiffness: p.stiffness,
        sofscl: p.sofscl,
    })
}

/// The loading protocol.
fn loading(l: &LoadingConfig, s: &SpecimenConfig) -> Result<LoadingParams> {
    check(
        l.velocity_m_s > 0.0 && l.velocity_m_s <= 20.0,
        "loading.velocity_m_s",
        l.velocity_m_s,
        "in (0, 20] m/s",
    )?;
    if let Some(v) = l.elastic_velocity_m_s {
        check(
            v > 0.0 && v <= 20.0,
            "loading.elastic_velocity_m_s",
            v,
            "in (0, 20] m/s",
        )?;
    }
    check(
        l.slow_at > 0.0 && l.slow_at <= 1.0,
        "loading.slow_at",
        l.slow_at,
        "in (0, 1]",
    )?;
    check(l.ramp_mm >= 0.0, "loading.ramp_mm", l.ramp_mm, ">= 0 mm")?;
    check(
        l.stop_fraction > 0.0 && l.stop_fraction < 1.0,
        "loading.stop_fraction",
        l.stop_fraction,
        "in (0, 1)",
    )?;
    check(
        l.max_displacement_mm > 0.0 && l.max_displacement_mm < 0.5 * s.diameter_mm,
        "loading.max_displacement_mm",
        l.max_displacement_mm,
        &format!("in (0, D/2 = {} mm)", 0.5 * s.diameter_mm),
    )?;
    check(
        l.sample_mm > 0.0 && l.sample_mm <= 0.05 * l.max_displacement_mm,
        "loading.sample_mm",
        l.sample_mm,
        "in (0, max_displacement_mm / 20]",
    )?;
    check(
        l.post_split_mm >= 0.0 && l.post_split_mm < l.max_displacement_mm,
        "loading.post_split_mm",
        l.post_split_mm,
        &format!("in [0, max_displacement_mm = {})", l.max_displacement_mm),
    )?;
    Ok(LoadingParams {
        velocity: l.velocity_m_s,
        elastic_velocity: l
            .elastic_velocity_m_s
            .map_or(l.velocity_m_s, |v| v.max(l.velocity_m_s)),
        slow_at: l.slow_at,
        moving: l.moving,
        ramp: l.ramp_mm * MM,
        stop_fraction: l.stop_fraction,
        max_displacement: l.max_displacement_mm * MM,
        until_split: l.until_split,
        sample: l.sample_mm * MM,
        post_split: l.post_split_mm * MM,
    })
}

/// The numerics, checked.
fn numerics(n: &NumericsConfig) -> Result<&NumericsConfig> {
    check(
        n.dt_safety > 0.0 && n.dt_safety <= 1.0,
        "numerics.dt_safety",
        n.dt_safety,
        "in (0, 1]",
    )?;
    check(
        (1.0..=100.0).contains(&n.inertia_scale),
        "numerics.inertia_scale",
        n.inertia_scale,
        "in [1, 100]",
    )?;
    check(
        n.skin > 0.0 && n.skin <= 1.0,
        "numerics.skin",
        n.skin,
        "in (0, 1] (fraction of r_min)",
    )?;
    Ok(n)
}

/// The lab's test system: seating and a series spring.
fn test_system(ts: &TestSystemConfig) -> Result<TestSystem> {
    check(
        ts.closure_mm >= 0.0 && ts.closure_mm <= 10.0,
        "test_system.closure_mm",
        ts.closure_mm,
        "in [0, 10] mm",
    )?;
    check(
        ts.closure_mm == 0.0 || ts.closure_kn > 0.0,
        "test_system.closure_kn",
        ts.closure_kn,
        "> 0 kN when closure_mm > 0",
    )?;
    check(
        ts.plateau_mm >= 0.0 && ts.plateau_mm <= 10.0,
        "test_system.plateau_mm",
        ts.plateau_mm,
        "in [0, 10] mm",
    )?;
    check(
        ts.plateau_mm == 0.0 || ts.plateau_kn > 0.0,
        "test_system.plateau_kn",
        ts.plateau_kn,
        "> 0 kN when plateau_mm > 0",
    )?;
    check(
        (0.0..=1.0).contains(&ts.compliance_mm_per_kn),
        "test_system.compliance_mm_per_kn",
        ts.compliance_mm_per_kn,
        "in [0, 1] mm/kN",
    )?;
    Ok(TestSystem {
        closure: ts.closure_mm * MM,
        closure_force: ts.closure_kn * KN,
        plateau: ts.plateau_mm * MM,
        plateau_force: ts.plateau_kn * KN,
        compliance: ts.compliance_mm_per_kn * MM / KN,
    })
}
