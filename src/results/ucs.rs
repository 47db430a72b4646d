//! What one compression test writes.

use super::{cracks_csv, vtk, with_record};
use crate::engine::world::World;
use crate::error::Result;
use crate::io::files::{write_atomic, write_json_atomic, xy_svg};
use crate::math::{GPA, MM};
use crate::protocols::ucs::Compression;
use serde_json::json;
use std::fmt::Write as _;
use std::path::Path;

/// The public one-line JSON summary of a compression test (`simulate --test ucs --json`).
pub fn summary_json(m: &Compression) -> serde_json::Value {
    let v = json!({
        "test": "ucs",
        "ucs_mpa": m.ucs_mpa(),
        "youngs_modulus_gpa": m.youngs_modulus_gpa(),
        "youngs_modulus_secant_gpa": m.youngs_modulus_secant / GPA,
        "youngs_modulus_platen_gpa": m.youngs_modulus_platen / GPA,
        "poisson_ratio": m.poisson_ratio,
        "axial_strain_at_peak": m.axial_strain_at_peak,
        "peak_displacement_mm": m.peak_displacement_mm(),
        "height_mm": m.run.geometry.1 / MM,
        "bonds": m.bonds,
        "bonds_broken": m.bonds_broken,
        "bonds_broken_at_peak": m.bonds_broken_at_peak,
        "force_imbalance_at_peak": m.force_imbalance_at_peak,
        "kinetic_ratio_at_peak": m.kinetic_ratio_at_peak,
    });
    with_record(v, &m.run)
}

/// `curve.csv` of a compression test: gauge strains, stress and platen readings.
pub fn curve_csv(m: &Compression) -> String {
    let mut s = String::from(
        "axial_strain,stress_mpa,lateral_strain,displacement_mm,force_kn,force_top_kn,force_bottom_kn,broken\n",
    );
    for ((p, g), stress) in m.curve.iter().zip(&m.gauges).zip(m.stress_mpa()) {
        let _ = writeln!(
            s,
            "{:.8},{:.6},{:.8},{:.6},{:.6},{:.6},{:.6},{}",
            g.axial,
            stress,
            g.lateral,
            p.displacement / MM,
            p.force() / 1e3,
            p.force_top / 1e3,
            p.force_bottom / 1e3,
            p.broken
        );
    }
    s
}

/// `summary.md` of a compression test.
pub fn summary_md(m: &Compression, title: &str) -> String {
    let rows = [
        ("UCS", format!("{:.2} MPa", m.ucs_mpa())),
        (
            "Young's modulus, tangent at 50 % (gauges)",
            format!("{:.2} GPa", m.youngs_modulus_gpa()),
        ),
        (
            "Young's modulus, secant at 50 % (gauges)",
            format!("{:.2} GPa", m.youngs_modulus_secant / GPA),
        ),
        (
            "Young's modulus, secant at 50 % (platen travel)",
            format!("{:.2} GPa", m.youngs_modulus_platen / GPA),
        ),
        ("Poisson's ratio at 50 %", format!("{:.3}", m.poisson_ratio)),
        (
            "axial strain at peak",
            format!("{:.5}", m.axial_strain_at_peak),
        ),
        (
            "cylinder",
            format!(
                "{:.1} mm x {:.1} mm, {} particles, {} bonds",
                m.run.geometry.0 / MM,
                m.run.geometry.1 / MM,
                m.run.packing.particles,
                m.bonds
            ),
        ),
        (
            "bonds broken",
            format!(
                "{} by the peak, {} in all",
                m.bonds_broken_at_peak, m.bonds_broken
            ),
        ),
        (
            "kinetic / strain energy at peak",
            format!("{:.4}", m.kinetic_ratio_at_peak),
        ),
        (
            "stop",
            format!(
                "{:?} after {} steps, {:.1} s",
                m.run.stop, m.run.steps, m.run.wall_s
            ),
        ),
    ];
    let mut s = format!("# {title}\n\n| quantity | value |\n|---|---|\n");
    for (k, v) in rows {
        let _ = writeln!(s, "| {k} | {v} |");
    }
    s
}

/// Writes every output of one compression test into `dir`.
pub fn write_run(dir: &Path, w: &World, m: &Compression, title: &str) -> Result<()> {
    write_atomic(&dir.join("curve.csv"), curve_csv(m).as_bytes())?;
    write_atomic(&dir.join("cracks.csv"), cracks_csv(w).as_bytes())?;
    write_json_atomic(&dir.join("summary.json"), &summary_json(m))?;
    write_atomic(&dir.join("summary.md"), summary_md(m, title).as_bytes())?;
    let stress = m.stress_mpa();
    let axial = m
        .gauges
        .iter()
        .zip(&stress)
        .map(|(g, &s)| (g.axial * 1e3, s));
    let lateral = m
        .gauges
        .iter()
        .zip(&stress)
        .map(|(g, &s)| (g.lateral * 1e3, s));
    xy_svg(
        &dir.join("curve.svg"),
        title,
        (
            "strain (1e-3; axial > 0, lateral < 0)",
            "axial stress (MPa)",
        ),
        &[
            ("axial".to_string(), axial.collect()),
            ("lateral".to_string(), lateral.collect()),
        ],
        false,
    )?;
    write_atomic(&dir.join("specimen.vtk"), vtk(w).as_bytes())
}
