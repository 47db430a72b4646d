//! What a diagnosis leaves behind: `summary.md`, `diagnosis.json`, `calibrated.toml` (the
//! base calibration with the winning extension), `lsdyna.k`, and the plots `strengths.svg`
//! (lab and model strength against diameter) and `curves.svg` (up to three lab curves beside
//! the base and extended model's, to their peaks, where curves exist).

use super::{Diagnosis, Status};
use crate::error::Result;
use crate::io::files::{svg_err, write_atomic, write_json_atomic, write_svg, xy_svg};
use plotters::prelude::*;
use serde_json::json;
use std::fmt::Write as _;
use std::path::Path;

/// Each finding as `name, score, status, params, note`.
fn findings(f: &[super::Finding]) -> Vec<serde_json::Value> {
    f.iter()
        .map(|c| {
            json!({
                "name": c.cause.name(),
                "score": c.score,
                "status": c.status,
                "params": c.fit.as_ref().map(|f| &f.params),
                "note": c.note,
            })
        })
        .collect()
}

/// The public JSON of a diagnosis (`diagnose --json`).
pub fn json(d: &Diagnosis) -> serde_json::Value {
    let params: serde_json::Map<String, serde_json::Value> = d
        .extension_params
        .iter()
        .map(|(k, v)| (k.clone(), json!(v)))
        .collect();
    json!({
        "dataset": d.dataset,
        "cause": d.cause_name(),
        "causes_tested": findings(&d.causes),
        "causes_after_extension": findings(&d.causes_after),
        "extension_params": params,
        "carriers": d.carriers,
        "per_specimen": d.per_specimen,
        "also": d.also,
        "left_out": d.left_out,
        "gain": d.gain.as_ref().map(|g| json!({
            "error_before": g.error_before,
            "error_after": g.error_after,
            "criterion_delta": g.criterion_delta,
            "measured_by": g.measured_by,
            "units": g.units,
            "held_out": g.held_out,
            "resolution": g.resolution,
        })),
        "modulus": d.modulus,
        "compression": d.compression,
        "base_params": d.base_params,
        "base_meets_targets": d.base_meets,
        "base_simulations": d.base_simulations,
        "strength_scale": d.strength_scale,
        "specimens": d.rows,
        "unexplained": d.unexplained,
        "wall_s": d.wall_s,
    })
}

fn pm(x: (f64, f64), digits: usize) -> String {
    format!("{:.*} ± {:.*}", digits, x.0, digits, x.1)
}

fn opt(x: Option<f64>, digits: usize) -> String {
    x.map_or("–".into(), |v| format!("{v:.digits$}"))
}

/// `summary.md`.
pub fn summary_md(d: &Diagnosis) -> String {
    let mut s = format!("# Diagnosis of {}\n\n", d.dataset);
    s.push_str(&named_md(d));
    s.push_str(&base_md(d));
    s.push_str(&specimens_md(d));
    s.push_str(&causes_md(d));
    let _ = writeln!(s, "\nWall time {:.0} s.", d.wall_s);
    s
}

/// A gain in a sentence: the error before and after, ΔAIC, and the held-out gain.
fn gain(g: &super::Gain) -> String {
    let held = g.held_out.map_or(
        "too few values to hold any out".to_string(),
        |h| {
            format!(
                "held out one specimen at a time: deviance gain {:+.2} ± {:.2} a specimen, RMS {:.4} → {:.4}",
                h.gain, h.se, h.rms_before, h.rms_after
            )
        },
    );
    let pinned = g.resolution.as_ref().map_or(String::new(), |r| match r.interval {
        Some([lo, hi]) if r.resolved() => format!(
            " `{}` {:.3}, its 90 % interval {lo:.3}-{hi:.3} from the last rerun: resolved within {:.0} %.",
            r.param, r.value, 100.0 * super::Resolution::WITHIN
        ),
        Some([lo, hi]) => format!(
            " `{}` {:.3}, its 90 % interval {lo:.3}-{hi:.3} from the last rerun: not resolved within {:.0} %; the data move too little with it there.",
            r.param, r.value, 100.0 * super::Resolution::WITHIN
        ),
        None => format!(
            " `{}` {:.3} is not resolved: the data do not move with it there.",
            r.param, r.value
        ),
    });
    format!(
        "Its extension takes the error from {:.4} to {:.4} ({}, {}); ΔAIC {:.1}; {held}.{pinned}",
        g.error_before, g.error_after, g.units, g.measured_by, g.criterion_delta
    )
}

/// The named causes, their extensions and gains.
fn named_md(d: &Diagnosis) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "**Cause: {}.** {}\n",
        d.cause_name(),
        match &d.gain {
            Some(g) => gain(g),
            None => "No cause beats both the model's seed noise and the specimens' own scatter, in-sample and held out.".into(),
        }
    );
    if !d.extension_params.is_empty() {
        s.push_str("Fitted extension (in `calibrated.toml`):\n\n");
        for (k, v) in &d.extension_params {
            let _ = writeln!(s, "- `{k}` = {v:.5}");
        }
        if !d.carriers.is_empty() {
            let _ = writeln!(
                s,
                "- carried by specimens {} only (the config holds it for all: apply it to these)",
                d.carriers.join(", ")
            );
        }
        s.push('\n');
    }
    for a in &d.also {
        let _ = writeln!(
            s,
            "**And: {}**, fitted on the runs with the extension before it. {}\n",
            a.cause.name(),
            a.gain.as_ref().map_or(String::new(), gain)
        );
        for (k, v) in &a.extension_params {
            let _ = writeln!(s, "- `{k}` = {v:.5}");
        }
        if !a.carriers.is_empty() {
            let _ = writeln!(s, "- carried by specimens {} only", a.carriers.join(", "));
        }
        s.push('\n');
    }
    s
}

/// The base calibration, E and PBN, the compression test.
fn base_md(d: &Diagnosis) -> String {
    let mut s = String::new();
    s.push_str("## Base calibration\n\n");
    for (k, v) in &d.base_params {
        let _ = writeln!(s, "- `{k}` = {v:.4}");
    }
    let _ = writeln!(
        s,
        "- targets met beyond noise: {}; {} simulations",
        d.base_meets, d.base_simulations
    );
    if let Some(k) = d.strength_scale {
        let _ = writeln!(
            s,
            "- then PBN_S and PBS_S × {k:.4}: the specimens' common strength offset, beyond twice the seed noise of its mean"
        );
    }
    s.push('\n');
    if let Some(m) = &d.modulus {
        let _ = writeln!(
            s,
            "Young's modulus: lab {:.2} GPa; the template's gauge E {:.2} GPa, so PBN went from {:.3} to {:.3} GPa, giving {:.2} GPa ({}). Poisson's ratio: model {:.3}, lab {}. The platen-travel modulus is {:.2} GPa: the platen contacts are a series spring.\n",
            m.lab_gpa,
            m.model_gpa.0,
            m.pbn_gpa.0,
            m.pbn_gpa.1,
            m.model_gpa.1,
            if m.matched { "matched" } else { "not matched" },
            m.poisson.0,
            opt(m.poisson.1, 3),
            m.platen_gpa
        );
    }
    if let Some(c) = &d.compression {
        let _ = writeln!(
            s,
            "Compression: model UCS {} MPa, lab {} MPa; UCS/BTS model {:.2}, lab {}.\n",
            pm(c.ucs_mpa, 2),
            opt(c.lab_ucs_mpa, 2),
            c.model_ratio,
            opt(c.lab_ratio, 2)
        );
    }
    s
}

/// Each specimen measured beside simulated, its record read, what is left out, and the
/// extension per specimen.
fn specimens_md(d: &Diagnosis) -> String {
    let mut s = String::new();
    s.push_str("## Measured beside simulated (model: mean ± sd over the noise seeds)\n\n");
    s.push_str("| specimen | D x t (mm) | rate (kN/s) | lab BTS (MPa) | model BTS (MPa) | lab u at peak (mm) | model u at peak (mm) | of which platen contacts (mm) |\n|---|---|---|---|---|---|---|---|\n");
    for r in &d.rows {
        let _ = writeln!(
            s,
            "| {} | {:.1} x {:.1} | {} | {} | {} | {} | {} | {:.3} |",
            r.id,
            r.size_mm.0,
            r.size_mm.1,
            opt(r.rate_kn_s, 4),
            opt(r.lab_strength_mpa, 2),
            pm(r.model_strength_mpa, 2),
            opt(r.lab_displacement_mm, 3),
            pm(r.model_displacement_mm, 3),
            r.model_indentation_mm
        );
    }
    if d.rows.iter().any(|r| r.lab_reading.is_some()) {
        s.push_str("\n## The records, read as a lab engineer reads them\n\nEach record's pre-load (its first force), its seating (the travel from its start to where its ramp meets the pre-load: a plateau at the held force, or a gradual closure with the force by which 63 % of it has closed), its ramp (Huber's fit of force on displacement over 30-70 % of the rise above the pre-load, ± its standard error) and its displacement at peak from its zero and from its ramp's foot. The model's curve (first noise seed) is read at the record's pre-load and over the same forces. `records.svg` draws the fitted pieces over each record.\n\n| specimen | pre-load (kN) | seating (mm) | kind, closed by (kN) | ramp (kN/mm) | ramp forces (kN) | model ramp (kN/mm) | model seating (mm) | peak (kN) | u at peak from zero / from ramp foot (mm) | model, from ramp foot (mm) |\n|---|---|---|---|---|---|---|---|---|---|---|\n");
        for r in &d.rows {
            let Some(l) = &r.lab_reading else { continue };
            let m = r.model_reading.as_ref();
            let _ = writeln!(
                s,
                "| {} | {:.3} | {:.3} | {:?}, {:.3} | {:.2} ± {:.2} | {:.2}-{:.2} | {} | {} | {:.3} | {:.3} / {:.3} | {} |",
                r.id,
                l.preload_kn,
                l.seating_mm,
                l.seating,
                l.closing_kn,
                l.ramp.stiffness_kn_mm,
                l.ramp.se_kn_mm,
                l.ramp.force_kn[0],
                l.ramp.force_kn[1],
                opt(m.map(|m| m.ramp.stiffness_kn_mm), 2),
                opt(m.map(|m| m.seating_mm), 3),
                l.peak_kn,
                l.peak_mm,
                l.ramp_peak_mm,
                opt(m.map(|m| m.ramp_peak_mm), 3),
            );
        }
    }
    if !d.left_out.is_empty() {
        s.push_str("\nLeft out of the causes that need them:\n\n");
        for l in &d.left_out {
            let _ = writeln!(s, "- {l}");
        }
    }
    if !d.per_specimen.is_empty() {
        s.push_str("\nThe extension per specimen (each carrier's own, read off its record):\n\n");
        for (id, p) in &d.per_specimen {
            let terms: Vec<String> = p.iter().map(|(k, v)| format!("`{k}` = {v:.4}")).collect();
            let _ = writeln!(s, "- {id}: {}", terms.join(", "));
        }
    }
    s
}

/// Every cause tested, and what remains unexplained.
fn causes_md(d: &Diagnosis) -> String {
    let mut s = String::new();
    let _ = write!(
        s,
        "\n## Causes tested (supported when ΔAIC < {})\n\n| cause | status | ΔAIC | fitted | what the data showed |\n|---|---|---|---|---|\n",
        super::fit::SUPPORT
    );
    for c in &d.causes {
        let fitted = c.fit.as_ref().map_or("–".into(), |f| {
            f.params
                .iter()
                .map(|(k, v)| format!("{k} = {v:.4}"))
                .collect::<Vec<_>>()
                .join(", ")
        });
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} |",
            c.cause.name(),
            match c.status {
                Status::Supported => "supported",
                Status::Rejected => "rejected",
                Status::InSampleOnly => "fits in-sample only",
                Status::Untestable => "untestable",
            },
            opt(c.score, 1),
            fitted,
            c.note
        );
    }
    if !d.unexplained.is_empty() {
        s.push_str("\n## What remains unexplained\n\n");
        for u in &d.unexplained {
            let _ = writeln!(s, "- {u}");
        }
    }
    s
}

/// Writes every output into `dir`.
pub fn write(dir: &Path, d: &Diagnosis) -> Result<()> {
    write_atomic(&dir.join("summary.md"), summary_md(d).as_bytes())?;
    write_json_atomic(&dir.join("diagnosis.json"), &json(d))?;
    write_atomic(
        &dir.join("calibrated.toml"),
        format!(
            "# bpmcal diagnose {}: base calibration with the {} extension\n{}",
            d.dataset,
            d.cause_name(),
            d.config.to_toml()
        )
        .as_bytes(),
    )?;
    write_atomic(
        &dir.join("lsdyna.k"),
        crate::protocols::brazil::deck(&d.config)?.as_bytes(),
    )?;
    let mut rows: Vec<_> = d.rows.iter().collect();
    rows.sort_by(|a, b| a.size_mm.0.total_cmp(&b.size_mm.0));
    let lab: Vec<(f64, f64)> = rows
        .iter()
        .filter_map(|r| Some((r.size_mm.0, r.lab_strength_mpa?)))
        .collect();
    let model: Vec<(f64, f64)> = rows
        .iter()
        .map(|r| (r.size_mm.0, r.model_strength_mpa.0))
        .collect();
    let mut series = vec![("model (base)".to_string(), model)];
    if !lab.is_empty() {
        series.insert(0, ("lab".to_string(), lab));
    }
    xy_svg(
        &dir.join("strengths.svg"),
        &format!("{}: tensile strength by specimen", d.dataset),
        ("disc diameter (mm)", "2P/(pi D t) (MPa)"),
        &series,
        false,
    )?;
    let mut curves = Vec::new();
    // Three specimens stay readable; the lab curves up to their peak, like the model's.
    for r in d.rows.iter().filter(|r| r.lab_curve.is_some()).take(3) {
        if let Some(c) = &r.lab_curve {
            curves.push((format!("{} lab", r.id), super::evidence::rising(c).to_vec()));
            curves.push((format!("{} base", r.id), r.model_curve.clone()));
            if let Some(e) = &r.extended_curve {
                curves.push((format!("{} {}", r.id, d.cause_name()), e.clone()));
            }
        }
    }
    let read: Vec<&super::Row> = d.rows.iter().filter(|r| r.lab_reading.is_some()).collect();
    if !read.is_empty() {
        records_svg(&dir.join("records.svg"), &d.dataset, &read)?;
    }
    if !curves.is_empty() {
        xy_svg(
            &dir.join("curves.svg"),
            &format!(
                "{}: lab, base and extended curves (first noise seed)",
                d.dataset
            ),
            ("displacement (mm)", "force (kN)"),
            &curves,
            true,
        )?;
    }
    Ok(())
}

/// `records.svg`: each record (grey points) with the pieces its reading fitted (red: the
/// pre-load held or closing to the ramp's foot, then the ramp to the peak force), and the base
/// model's curve (blue, first noise seed) read the same way, its ramp's foot on the record's.
fn records_svg(path: &Path, dataset: &str, rows: &[&super::Row]) -> Result<()> {
    let cols = rows.len().clamp(1, 4);
    let lines = rows.len().div_ceil(cols);
    write_svg(path, (300 * cols as u32, 40 + 260 * lines as u32), |root| {
        let (top, body) = root.split_vertically(40);
        top.titled(
            &format!("{dataset}: records (grey), fitted pieces (red), model read alike (blue)"),
            ("sans-serif", 18),
        )
        .map_err(|e| svg_err(path, e))?;
        for (area, r) in body.split_evenly((lines, cols)).iter().zip(rows) {
            let (Some(l), Some(c)) = (&r.lab_reading, &r.lab_curve) else {
                continue;
            };
            let foot = |x: &crate::record::Reading| x.ramp.displacement_at(x.preload_kn);
            let model: Vec<(f64, f64)> = match &r.model_reading {
                Some(m) => {
                    let shift = foot(l) - foot(m);
                    let u0 = crate::diagnose::displacement_at(&r.model_curve, l.preload_kn)
                        .unwrap_or(0.0);
                    r.model_curve
                        .iter()
                        .filter(|p| p.1 >= l.preload_kn)
                        .map(|&(u, f)| (u - u0 + shift, f))
                        .collect()
                }
                None => vec![],
            };
            let pts = c.iter().chain(&model);
            let (x0, x1, y1) = pts.fold((f64::INFINITY, f64::NEG_INFINITY, 0.0f64), |a, p| {
                (a.0.min(p.0), a.1.max(p.0), a.2.max(p.1))
            });
            let mut chart = ChartBuilder::on(area)
                .caption(&r.id, ("sans-serif", 14))
                .margin(8)
                .x_label_area_size(30)
                .y_label_area_size(40)
                .build_cartesian_2d(x0..x1.max(x0 + 1e-6), 0.0..1.05 * y1.max(1e-6))
                .map_err(|e| svg_err(path, e))?;
            chart
                .configure_mesh()
                .x_desc("mm")
                .y_desc("kN")
                .x_labels(4)
                .y_labels(4)
                .draw()
                .map_err(|e| svg_err(path, e))?;
            chart
                .draw_series(
                    c.iter()
                        .map(|&p| Circle::new(p, 1, RGBColor(120, 120, 120).filled())),
                )
                .map_err(|e| svg_err(path, e))?;
            chart
                .draw_series(LineSeries::new(model, BLUE.stroke_width(1)))
                .map_err(|e| svg_err(path, e))?;
            chart
                .draw_series(LineSeries::new(l.pieces(), RED.stroke_width(2)))
                .map_err(|e| svg_err(path, e))?;
        }
        Ok(())
    })
}
