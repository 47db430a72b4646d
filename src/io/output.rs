//! Files a run leaves behind, each written atomically (temporary file, then rename):
//! `curve.csv`, `cracks.csv`, `summary.json`, `summary.md`, `curve.svg`, `cracks.svg`,
//! `specimen.vtk`; a compression test the same but `cracks.svg`.

use crate::engine::laws::bond::Mode;
use crate::engine::world::World;
use crate::error::{Error, Result};
use crate::math::{Real, GPA, MM};
use crate::protocols::brazil::Measurements;
use crate::protocols::field;
use crate::protocols::ucs::Compression;
use plotters::prelude::*;
use serde_json::json;
use std::fmt::Write as _;
use std::path::Path;

/// Writes `bytes` to `path` through a temporary sibling and a rename, so a reader never sees
/// half a file and an interrupted write leaves the old file intact.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    let written = std::fs::File::create(&tmp).and_then(|mut f| {
        use std::io::Write;
        f.write_all(bytes)?;
        f.sync_all()
    });
    // A failed write (disk full, ...) leaves neither a torn file nor its temporary behind.
    if let Err(e) = written {
        let _ = std::fs::remove_file(&tmp);
        return Err(Error::io(&tmp, e));
    }
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        Error::io(path, e)
    })
}

/// The specimen as plain text for other DEM codes: `packing.txt` (one sphere a line,
/// `x y z r` in m, the loading axis y, the disc axis z) and `bonds.txt` (`i j`, 0-based, one
/// bond a line).
pub fn write_specimen_text(dir: &Path, w: &World) -> Result<()> {
    let p = &w.particles;
    let mut pack = String::new();
    for (x, r) in p.pos.iter().zip(&p.radius) {
        let _ = writeln!(pack, "{:.9e} {:.9e} {:.9e} {:.9e}", x.x, x.y, x.z, r);
    }
    let mut bonds = String::new();
    for (i, j) in w.bonds.pairs() {
        let _ = writeln!(bonds, "{i} {j}");
    }
    write_atomic(&dir.join("packing.txt"), pack.as_bytes())?;
    write_atomic(&dir.join("bonds.txt"), bonds.as_bytes())
}

/// The public one-line JSON summary of a run (`simulate --json`).
pub fn summary_json(m: &Measurements) -> serde_json::Value {
    json!({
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
        "diameter_mm": m.geometry.0 / MM,
        "thickness_mm": m.geometry.1 / MM,
        "particles": m.packing.particles,
        "bonds": m.bonds,
        "bonds_broken": m.bonds_broken,
        "bonds_broken_at_peak": m.bonds_broken_at_peak,
        "first_break_mm": m.first_break.map(|d| d / MM),
        "slowed_at_mm": m.slowed_at / MM,
        "first_drop_mpa": m.first_drop.map(|d| m.stress_mpa(d.0)),
        "first_drop_mm": m.first_drop.map(|d| d.1 / MM),
        "bonds_broken_tension": m.bonds_broken_tension,
        "coordination": m.coordination,
        "contact_coordination": m.packing.contact_coordination,
        "solid_fraction": m.packing.solid_fraction,
        "max_overlap_ratio": m.packing.max_overlap,
        "force_imbalance_at_peak": m.force_imbalance_at_peak,
        "kinetic_ratio_at_peak": m.kinetic_ratio_at_peak,
        "platen_contacts_at_peak": m.platen_contacts_at_peak,
        "platen_indentation_at_peak_mm": m.platen_indentation_at_peak / MM,
        "contact_width_at_peak_mm": [m.contact_width_at_peak[0] / MM, m.contact_width_at_peak[1] / MM],
        "stop_reason": m.stop,
        "post_peak": m.post_peak,
        "steps": m.steps,
        "dt_s": m.dt,
        "wall_s": m.wall_s,
    })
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
            format!("{:.1} mm x {:.1} mm", m.geometry.0 / MM, m.geometry.1 / MM),
        ),
        ("particles", format!("{}", m.packing.particles)),
        (
            "solid fraction (core)",
            format!(
                "{:.3} ({:.3})",
                m.packing.solid_fraction, m.packing.core_solid_fraction
            ),
        ),
        (
            "bonds (per particle)",
            format!("{} ({:.2})", m.bonds, m.coordination),
        ),
        (
            "touching neighbours per particle",
            format!("{:.2}", m.packing.contact_coordination),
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
        ("time step / steps", format!("{:.3e} s / {}", m.dt, m.steps)),
        ("stop", format!("{:?}", m.stop)),
        ("wall time", format!("{:.2} s", m.wall_s)),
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

fn svg_err(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::io(path, std::io::Error::other(e.to_string()))
}

/// A lab band to draw on the curve plot: (strength range [MPa], displacement range [mm]).
pub type Band = ([Real; 2], [Real; 2]);

/// Stress-displacement curves as SVG: `(label, points (mm, MPa))`, with an optional lab band.
pub fn curves_svg(
    path: &Path,
    title: &str,
    curves: &[(String, Vec<(Real, Real)>)],
    band: Option<Band>,
) -> Result<()> {
    let desc = (
        "platen displacement (mm)",
        "nominal stress 2P/(pi D t) (MPa)",
    );
    line_chart(path, title, desc, curves, band, true)
}

/// A generic x-y line plot; axes from zero when `from_zero`, else fitted to the data.
pub fn xy_svg(
    path: &Path,
    title: &str,
    (x_desc, y_desc): (&str, &str),
    series: &[(String, Vec<(Real, Real)>)],
    from_zero: bool,
) -> Result<()> {
    line_chart(path, title, (x_desc, y_desc), series, None, from_zero)
}

/// Line series with a legend; `band` (strength, displacement ranges) drawn as a box; axes from
/// zero when `from_zero`, else fitted to the data.
fn line_chart(
    path: &Path,
    title: &str,
    desc: (&str, &str),
    series: &[(String, Vec<(Real, Real)>)],
    band: Option<Band>,
    from_zero: bool,
) -> Result<()> {
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, (800, 560)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| svg_err(path, e))?;
        let pts = series.iter().flat_map(|s| s.1.iter());
        let inf = Real::INFINITY;
        let (mut x0, mut x1, mut y0, mut y1) = pts
            .fold((inf, -inf, inf, -inf), |(a, b, c, d), p| {
                (a.min(p.0), b.max(p.0), c.min(p.1), d.max(p.1))
            });
        if let Some((s, d)) = band {
            x1 = x1.max(1.1 * d[1]);
            y1 = y1.max(1.1 * s[1]);
        }
        if from_zero {
            (x0, y0) = (0.0, 0.0);
        }
        if !(x0.is_finite() && x1 > x0) {
            (x0, x1) = (0.0, 1.0);
        }
        if !(y0.is_finite() && y1 > y0) {
            (y0, y1) = (0.0, 1.0);
        }
        let pad = 0.05 * (y1 - y0);
        let ylo = if from_zero { y0 } else { y0 - pad };
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 20))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, ylo..(y1 + pad))
            .map_err(|e| svg_err(path, e))?;
        chart
            .configure_mesh()
            .x_desc(desc.0)
            .y_desc(desc.1)
            .draw()
            .map_err(|e| svg_err(path, e))?;
        if let Some((s, d)) = band {
            let fill = RGBColor(255, 200, 120);
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(d[0], s[0]), (d[1], s[1])],
                    fill.mix(0.5).filled(),
                )))
                .map_err(|e| svg_err(path, e))?
                .label("lab range (peak)")
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 15, y + 5)], fill.filled()));
        }
        for (k, (label, p)) in series.iter().enumerate() {
            let color = Palette99::pick(k).to_rgba();
            chart
                .draw_series(LineSeries::new(p.iter().cloned(), color.stroke_width(2)))
                .map_err(|e| svg_err(path, e))?
                .label(label.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(|e| svg_err(path, e))?;
        root.present().map_err(|e| svg_err(path, e))?;
    }
    write_atomic(path, buf.as_bytes())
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
    let r = 0.5 * m.geometry.0 / MM;
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, (640, 700)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| svg_err(path, e))?;
        let lim = 1.15 * r;
        let mut chart = ChartBuilder::on(&root)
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
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(|e| svg_err(path, e))?;
        root.present().map_err(|e| svg_err(path, e))?;
    }
    write_atomic(path, buf.as_bytes())
}

/// Legacy-VTK polydata ParaView opens: particles as vertices (point data `radius`, `bonds`),
/// bonds as lines (cell data `state`: 0 particle, 1 intact bond, 2 broken in tension, 3 broken in shear).
pub fn vtk(w: &World) -> String {
    let p = &w.particles;
    let n = p.len();
    let mut s = format!(
        "# vtk DataFile Version 3.0\nbpmcal specimen\nASCII\nDATASET POLYDATA\nPOINTS {n} double\n"
    );
    for x in &p.pos {
        let _ = writeln!(s, "{:.6e} {:.6e} {:.6e}", x.x / MM, x.y / MM, x.z / MM);
    }
    let _ = writeln!(s, "VERTICES {n} {}", 2 * n);
    for i in 0..n {
        let _ = writeln!(s, "1 {i}");
    }
    let lines = w.bonds.len() + w.cracks.len();
    let _ = writeln!(s, "LINES {lines} {}", 3 * lines);
    for (i, j) in w.bonds.pairs() {
        let _ = writeln!(s, "2 {i} {j}");
    }
    for c in &w.cracks {
        let _ = writeln!(s, "2 {} {}", c.i, c.j);
    }
    let _ = writeln!(
        s,
        "POINT_DATA {n}\nSCALARS radius_mm double 1\nLOOKUP_TABLE default"
    );
    for r in &p.radius {
        let _ = writeln!(s, "{:.6e}", r / MM);
    }
    let _ = writeln!(s, "SCALARS intact_bonds int 1\nLOOKUP_TABLE default");
    for b in &p.bonds {
        let _ = writeln!(s, "{b}");
    }
    let _ = writeln!(
        s,
        "CELL_DATA {}\nSCALARS state int 1\nLOOKUP_TABLE default",
        n + lines
    );
    for _ in 0..n {
        s.push_str("0\n");
    }
    for _ in w.bonds.pairs() {
        s.push_str("1\n");
    }
    for c in &w.cracks {
        s.push_str(if c.mode == Mode::Tension {
            "2\n"
        } else {
            "3\n"
        });
    }
    s
}

/// `cracks.csv`: every broken bond in order of breaking, with the platen travel, the bond
/// centre and the failure mode.
pub fn cracks_csv(w: &World) -> String {
    let mut s = String::from("step,displacement_mm,x_mm,y_mm,z_mm,mode\n");
    for c in &w.cracks {
        let [x, y, z] = c.position;
        let mode = if c.mode == Mode::Tension {
            "tension"
        } else {
            "shear"
        };
        let _ = writeln!(
            s,
            "{},{:.6},{:.4},{:.4},{:.4},{mode}",
            c.step,
            c.displacement / MM,
            x / MM,
            y / MM,
            z / MM
        );
    }
    s
}

/// Writes every output of one run into `dir`.
pub fn write_run(dir: &Path, w: &World, m: &Measurements, title: &str) -> Result<()> {
    write_atomic(&dir.join("curve.csv"), curve_csv(m).as_bytes())?;
    write_atomic(&dir.join("cracks.csv"), cracks_csv(w).as_bytes())?;
    let json = serde_json::to_string_pretty(&summary_json(m)).expect("json");
    write_atomic(&dir.join("summary.json"), json.as_bytes())?;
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

/// The public one-line JSON summary of a compression test (`simulate --test ucs --json`).
pub fn ucs_summary_json(m: &Compression) -> serde_json::Value {
    json!({
        "test": "ucs",
        "ucs_mpa": m.ucs_mpa(),
        "youngs_modulus_gpa": m.youngs_modulus_gpa(),
        "youngs_modulus_secant_gpa": m.youngs_modulus_secant / GPA,
        "youngs_modulus_platen_gpa": m.youngs_modulus_platen / GPA,
        "poisson_ratio": m.poisson_ratio,
        "axial_strain_at_peak": m.axial_strain_at_peak,
        "peak_displacement_mm": m.peak_displacement_mm(),
        "diameter_mm": m.geometry.0 / MM,
        "height_mm": m.geometry.1 / MM,
        "particles": m.packing.particles,
        "bonds": m.bonds,
        "bonds_broken": m.bonds_broken,
        "bonds_broken_at_peak": m.bonds_broken_at_peak,
        "solid_fraction": m.packing.solid_fraction,
        "force_imbalance_at_peak": m.force_imbalance_at_peak,
        "kinetic_ratio_at_peak": m.kinetic_ratio_at_peak,
        "stop_reason": m.stop,
        "post_peak": m.post_peak,
        "steps": m.steps,
        "dt_s": m.dt,
        "wall_s": m.wall_s,
    })
}

/// `curve.csv` of a compression test: gauge strains, stress and platen readings.
pub fn ucs_curve_csv(m: &Compression) -> String {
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
pub fn ucs_summary_md(m: &Compression, title: &str) -> String {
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
                m.geometry.0 / MM,
                m.geometry.1 / MM,
                m.packing.particles,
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
            format!("{:?} after {} steps, {:.1} s", m.stop, m.steps, m.wall_s),
        ),
    ];
    let mut s = format!("# {title}\n\n| quantity | value |\n|---|---|\n");
    for (k, v) in rows {
        let _ = writeln!(s, "| {k} | {v} |");
    }
    s
}

/// Writes every output of one compression test into `dir`.
pub fn write_ucs_run(dir: &Path, w: &World, m: &Compression, title: &str) -> Result<()> {
    write_atomic(&dir.join("curve.csv"), ucs_curve_csv(m).as_bytes())?;
    write_atomic(&dir.join("cracks.csv"), cracks_csv(w).as_bytes())?;
    let json = serde_json::to_string_pretty(&ucs_summary_json(m)).expect("json");
    write_atomic(&dir.join("summary.json"), json.as_bytes())?;
    write_atomic(&dir.join("summary.md"), ucs_summary_md(m, title).as_bytes())?;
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

/// Plots the profiles of each line, measured (points joined) against Hondros (a fine curve),
/// into `path` (SVG).
pub fn field_svg(path: &Path, title: &str, rows: &[field::Row]) -> Result<()> {
    use field::{hondros, Line};
    let alpha = rows.first().map_or(0.0, |r| r.alpha);
    let fine: Vec<Real> = (0..=80).map(|k| -0.8 + 0.02 * k as Real).collect();
    let mut series = Vec::new();
    for line in [Line::Loaded, Line::Across] {
        let on: Vec<&field::Row> = rows.iter().filter(|r| r.line == line).collect();
        let name = line.label();
        series.push((
            format!("σ_xx, {name} line"),
            on.iter().map(|r| (r.position, r.sxx.0)).collect(),
        ));
        series.push((
            format!("σ_yy, {name} line"),
            on.iter().map(|r| (r.position, r.syy.0)).collect(),
        ));
        let h: Vec<(Real, (Real, Real))> = fine
            .iter()
            .map(|&x| (x, hondros(line, x.abs(), alpha)))
            .collect();
        series.push((
            format!("Hondros σ_xx, {name}"),
            h.iter().map(|&(x, v)| (x, v.0)).collect(),
        ));
        series.push((
            format!("Hondros σ_yy, {name}"),
            h.iter().map(|&(x, v)| (x, v.1)).collect(),
        ));
    }
    xy_svg(
        path,
        title,
        ("position / R", "stress / (2P / (π D t))"),
        &series,
        false,
    )
}
