//! What a diagnosis leaves behind: `summary.md`, `diagnosis.json`, `calibrated.toml` (the
//! base calibration with the winning extension), `lsdyna.k`, and the plots `strengths.svg`
//! (lab and model strength against diameter) and `curves.svg` (up to three lab curves beside
//! the base and extended model's, to their peaks, where curves exist).

use super::{Diagnosis, Status};
use crate::error::Result;
use crate::io::files::{write_atomic, xy_svg};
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
        "gain": d.gain.as_ref().map(|g| json!({
            "error_before": g.error_before,
            "error_after": g.error_after,
            "criterion_delta": g.criterion_delta,
            "measured_by": g.measured_by,
            "units": g.units,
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
    let _ = writeln!(
        s,
        "**Cause: {}.** {}\n",
        d.cause_name(),
        match &d.gain {
            Some(g) => format!(
                "Its extension takes the error from {:.4} to {:.4} ({}, {}); ΔAIC {:.1}.",
                g.error_before, g.error_after, g.units, g.measured_by, g.criterion_delta
            ),
            None => "No cause beats the model's own seed noise.".into(),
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
    let _ = writeln!(s, "\nWall time {:.0} s.", d.wall_s);
    s
}

/// Writes every output into `dir`.
pub fn write(dir: &Path, d: &Diagnosis) -> Result<()> {
    write_atomic(&dir.join("summary.md"), summary_md(d).as_bytes())?;
    write_atomic(
        &dir.join("diagnosis.json"),
        serde_json::to_string_pretty(&json(d))
            .expect("json")
            .as_bytes(),
    )?;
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
