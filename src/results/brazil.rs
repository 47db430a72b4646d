//! What one Brazilian test writes.

use super::{cracks_csv, vtk, with_record};
use crate::engine::laws::bond::Mode;
use crate::engine::world::World;
use crate::error::Result;
use crate::io::files::{
    curves_svg, draw_legend, svg_err, write_atomic, write_json_atomic, write_svg,
};
use crate::math::{Real, MM};
use crate::protocols::brazil::Measurements;
use plotters::prelude::*;
use serde_json::json;
use std::fmt::Write as _;
use std::path::Path;

/// The public one-line JSON summary of a run (`simulate --json`).
pub fn summary_json(m: &Measurements) -> serde_json::Value {
    let v = json!({
        "tensile_strength_mpa": m.tensile_strength_mpa(),
        "peak_force_kn": m.peak_force_kn(),
        "peak_displacement_mm": m.peak_displacement_mm(),
        "failure_mode": m.failure.mode.label(),
        "crushing": m.failure.crushing,
        "split": m.failure.split,
        "mode_at_cut": m.failure.mode_at_cut,
        "contact_zone_fraction": m.failure.contact_zone_fraction,
        "initiation_height": m.failure.initiation_height,
        "main_crack_cut": m.failure.clusters.first().map(|c| c.cut),
        "central_pieces": m.failure.pieces,
        "thickness_mm": m.run.geometry.1 / MM,
        "bonds": m.bonds,
        "bonds_broken": m.bonds_broken,
        "bonds_broken_at_peak": m.bonds_broken_at_peak,
        "first_break_mm": m.first_break.map(|d| d / MM),
        "slowed_at_mm": m.slowed_at / MM,
        "first_drop_mpa": m.first_drop.map(|d| m.stress_mpa(d.0)),
        "first_drop_mm": m.first_drop.map(|d| d.1 / MM),
        "bonds_broken_tension": m.bonds_broken_tension,
        "coordination": m.coordination,
        "contact_coordination": m.run.packing.contact_coordination,
        "max_overlap_ratio": m.run.packing.max_overlap,
        "force_imbalance_at_peak": m.force_imbalance_at_peak,
        "kinetic_ratio_at_peak": m.kinetic_ratio_at_peak,
        "platen_contacts_at_peak": m.platen_contacts_at_peak,
        "platen_indentation_at_peak_mm": m.platen_indentation_at_peak / MM,
        "contact_width_at_peak_mm": [m.contact_width_at_peak[0] / MM, m.contact_width_at_peak[1] / MM],
    });
    with_record(v, &m.run)
}

/// `curve.csv`: `displacement_mm,force_kn,stress_mpa` (mean platen force), then the top and
/// bottom platen forces and the bonds broken so far.
pub fn curve_csv(m: &Measurements) -> String {
    let mut s =
        String::from("displacement_mm,force_kn,stress_mpa,force_top_kn,force_bottom_kn,broken\n");
    for p in &m.curve {
        let f = p.force();
        let _ = writeln!(
            s,
            "{:.6},{:.6},{:.6},{:.6},{:.6},{}",
            p.displacement / MM,
            f / 1e3,
            m.stress_mpa(f),
            p.force_top / 1e3,
            p.force_bottom / 1e3,
            p.broken
        );
    }
    s
}

/// `summary.md`: the numbers a person reads first.
pub fn summary_md(m: &Measurements, title: &str) -> String {
    let f = &m.failure;
    let mut s = format!("# {title}\n\n| quantity | value |\n|---|---|\n");
    let rows: Vec<(&str, String)> = vec![
        (
            "tensile strength 2P/(pi D t)",
            format!("{:.3} MPa", m.tensile_strength_mpa()),
        ),
        ("peak force", format!("{:.3} kN", m.peak_force_kn())),
        (
            "displacement at peak",
            format!("{:.3} mm", m.peak_displacement_mm()),
        ),
        (
            "first load drop > 5 % (from)",
            m.first_drop.map_or("none".into(), |(f, d)| {
                format!("{:.3} MPa at {:.3} mm", m.stress_mpa(f), d / MM)
            }),
        ),
        (
            "failure mode",
            format!(
                "{}{}",
                f.mode.label(),
                if f.crushing {
                    " (with crushing at a platen)"
                } else {
                    ""
                }
            ),
        ),
        (
            "pieces across the central zone",
            format!("{} (3 or more: a second crack cut one out)", f.pieces),
        ),
        (
            "disc",
            format!(
                "{:.1} mm x {:.1} mm",
                m.run.geometry.0 / MM,
                m.run.geometry.1 / MM
            ),
        ),
        ("particles", format!("{}", m.run.packing.particles)),
        (
            "solid fraction (core)",
            format!(
                "{:.3} ({:.3})",
                m.run.packing.solid_fraction, m.run.packing.core_solid_fraction
            ),
        ),
        (
            "bonds (per particle)",
            format!("{} ({:.2})", m.bonds, m.coordination),
        ),
        (
            "touching neighbours per particle",
            format!("{:.2}", m.run.packing.contact_coordination),
        ),
        (
            "bonds broken at peak / at end",
            format!(
                "{} / {} ({} in tension)",
                m.bonds_broken_at_peak, m.bonds_broken, m.bonds_broken_tension
            ),
        ),
        (
            "broken bonds in platen zones",
            format!("{:.0} %", 100.0 * f.contact_zone_fraction),
        ),
        (
            "crack initiation height |v|/R",
            format!("{:.2}", f.initiation_height),
        ),
        (
            "platen force imbalance at peak",
            format!("{:.2} %", 100.0 * m.force_imbalance_at_peak),
        ),
        (
            "kinetic / strain energy at peak",
            format!("{:.2e}", m.kinetic_ratio_at_peak),
        ),
        (
            "platen contacts at peak (top, bottom)",
            format!(
                "{}, {}",
                m.platen_contacts_at_peak[0], m.platen_contacts_at_peak[1]
            ),
        ),
        (
            "contact width at peak (top, bottom)",
            format!(
                "{:.1} mm, {:.1} mm",
                m.contact_width_at_peak[0] / MM,
                m.contact_width_at_peak[1] / MM
            ),
        ),
        (
            "time step / steps",
            format!("{:.3e} s / {}", m.run.dt, m.run.steps),
        ),
        ("stop", format!("{:?}", m.run.stop)),
        ("wall time", format!("{:.2} s", m.run.wall_s)),
    ];
    for (k, v) in rows {
        let _ = writeln!(s, "| {k} | {v} |");
    }
    if !f.clusters.is_empty() {
        s.push_str("\n## Crack clusters\n\n| points | angle to load (deg) | span (R) | offset (R) | rms (R) | central |\n|---|---|---|---|---|---|\n");
        for c in &f.clusters {
            let _ = writeln!(
                s,
                "| {} | {:.1} | {:.2} | {:.2} | {:.2} | {} |",
                c.points, c.angle_deg, c.span, c.offset, c.rms, c.central
            );
        }
    }
    s
}

/// The curve of one run as plot points (mm, MPa).
pub fn curve_points(m: &Measurements) -> Vec<(Real, Real)> {
    m.curve
        .iter()
        .map(|s| (s.displacement / MM, m.stress_mpa(s.force())))
        .collect()
}

/// Crack pattern on the disc face (x-y): particles in grey, broken bonds red (tension) and
/// blue (shear), platens as bars.
pub fn cracks_svg(path: &Path, w: &World, m: &Measurements, title: &str) -> Result<()> {
    let r = 0.5 * m.run.geometry.0 / MM;
    write_svg(path, (640, 700), |root| {
        let lim = 1.15 * r;
        let mut chart = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(45)
            .build_cartesian_2d(-lim..lim, -lim..lim)
            .map_err(|e| svg_err(path, e))?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("x (mm)")
            .y_desc("y, loading axis (mm)")
            .draw()
            .map_err(|e| svg_err(path, e))?;
        let p = &w.particles;
        chart
            .draw_series((0..p.len()).map(|i| {
                let px = (p.pos[i].x / MM, p.pos[i].y / MM);
                Circle::new(px, 3, RGBColor(190, 190, 190).filled())
            }))
            .map_err(|e| svg_err(path, e))?;
        chart
            .draw_series(std::iter::once(PathElement::new(
                (0..=120)
                    .map(|k| {
                        let a = k as Real / 120.0 * std::f64::consts::TAU;
                        (r * a.cos(), r * a.sin())
                    })
                    .collect::<Vec<_>>(),
                BLACK.stroke_width(1),
            )))
            .map_err(|e| svg_err(path, e))?;
        for pl in &w.platens {
            let y = pl.y / MM;
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(-0.6 * r, y), (0.6 * r, y - pl.side * 0.06 * r)],
                    RGBColor(90, 90, 110).filled(),
                )))
                .map_err(|e| svg_err(path, e))?;
        }
        for (mode, color, label) in [
            (Mode::Tension, RGBColor(210, 30, 30), "broken in tension"),
            (Mode::Shear, RGBColor(30, 60, 210), "broken in shear"),
        ] {
            chart
                .draw_series(w.cracks.iter().filter(|c| c.mode == mode).map(|c| {
                    Circle::new((c.position[0] / MM, c.position[1] / MM), 2, color.filled())
                }))
                .map_err(|e| svg_err(path, e))?
                .label(label)
                .legend(move |(x, y)| Circle::new((x + 8, y), 3, color.filled()));
        }
        draw_legend(&mut chart, path)
    })
}

/// Writes every output of one run into `dir`.
pub fn write_run(dir: &Path, w: &World, m: &Measurements, title: &str) -> Result<()> {
    write_atomic(&dir.join("curve.csv"), curve_csv(m).as_bytes())?;
    write_atomic(&dir.join("cracks.csv"), cracks_csv(w).as_bytes())?;
    write_json_atomic(&dir.join("summary.json"), &summary_json(m))?;
    write_atomic(&dir.join("summary.md"), summary_md(m, title).as_bytes())?;
    curves_svg(
        &dir.join("curve.svg"),
        title,
        &[(title.to_string(), curve_points(m))],
        None,
    )?;
    cracks_svg(
        &dir.join("cracks.svg"),
        w,
        m,
        &format!("{title}: broken bonds ({})", m.failure.mode.label()),
    )?;
    write_atomic(&dir.join("specimen.vtk"), vtk(w).as_bytes())
}
