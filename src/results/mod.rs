//! Files a run leaves behind, each written atomically: `curve.csv`, `cracks.csv`,
//! `summary.json`, `summary.md`, `curve.svg`, `cracks.svg`, `specimen.vtk` ([`brazil`]); a
//! compression test the same but `cracks.svg` ([`ucs`]); the stress field's profiles.

pub mod brazil;
pub mod ucs;

use crate::engine::laws::bond::Mode;
use crate::engine::world::World;
use crate::error::Result;
use crate::io::files::{write_atomic, xy_svg};
use crate::math::{Real, MM};
use crate::protocols::field;
use crate::protocols::loading::Record;
use std::fmt::Write as _;
use std::path::Path;

/// A test's `summary.json` fields `v` with how its run went: the specimen's diameter, particles
/// and solid fraction, why the run ended, its steps, time step and wall time.
fn with_record(mut v: serde_json::Value, r: &Record) -> serde_json::Value {
    let record = serde_json::json!({
        "diameter_mm": r.geometry.0 / MM,
        "particles": r.packing.particles,
        "solid_fraction": r.packing.solid_fraction,
        "stop_reason": r.stop,
        "post_peak": r.post_peak,
        "steps": r.steps,
        "dt_s": r.dt,
        "wall_s": r.wall_s,
    });
    if let (Some(v), serde_json::Value::Object(record)) = (v.as_object_mut(), record) {
        v.extend(record);
    }
    v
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
