//! A measured load-displacement curve: `displacement_mm,force_kn`, as the lab's machine wrote it.

use crate::error::{Error, Result};
use std::path::Path;

/// A CSV reader's error at `path`, with its line.
pub(crate) fn csv_err(path: &Path, e: &csv::Error) -> Error {
    Error::Csv {
        path: path.to_path_buf(),
        line: e.position().map(|p| p.line()),
        message: e.to_string(),
    }
}

/// Reads a `displacement_mm,force_kn` curve.
pub fn read_curve(path: &Path) -> Result<Vec<(f64, f64)>> {
    let mut r = csv::Reader::from_path(path).map_err(|e| csv_err(path, &e))?;
    let headers = r.headers().map_err(|e| csv_err(path, &e))?.clone();
    let col = |name: &str| {
        headers
            .iter()
            .position(|h| h.trim() == name)
            .ok_or_else(|| Error::Csv {
                path: path.to_path_buf(),
                line: Some(1),
                message: format!(
                    "missing column `{name}` (header must include displacement_mm,force_kn)"
                ),
            })
    };
    let (cd, cf) = (col("displacement_mm")?, col("force_kn")?);
    let (mut out, mut lines) = (Vec::new(), Vec::new());
    for rec in r.records() {
        let rec = rec.map_err(|e| csv_err(path, &e))?;
        let line = rec.position().map(|p| p.line());
        let num = |k: usize, name: &str| -> Result<f64> {
            rec.get(k)
                .and_then(|s| s.trim().parse::<f64>().ok())
                .filter(|x| x.is_finite())
                .ok_or_else(|| Error::Csv {
                    path: path.to_path_buf(),
                    line,
                    message: format!(
                        "`{name}` is not a finite number: {:?}",
                        rec.get(k).unwrap_or("")
                    ),
                })
        };
        out.push((num(cd, "displacement_mm")?, num(cf, "force_kn")?));
        lines.push(line);
    }
    // Up to the peak force the platen advances; a reading may fall back by at most 10 % of the
    // travel to the peak (jitter, or the spring-back of a compliant machine at a load drop
    // before the peak), counted from the record's first reading, since a record zeroed late
    // reads negative before its zero; after the peak it may spring back as the load falls.
    let peak = (0..out.len()).fold(0, |b, i| if out[i].1 > out[b].1 { i } else { b });
    let fall_back = 0.1 * out.get(peak).map_or(0.0, |p| (p.0 - out[0].0).abs());
    let mut reached = f64::NEG_INFINITY;
    for i in 0..out.len().min(peak + 1) {
        if out[i].0 < reached - fall_back {
            return Err(Error::Csv {
                path: path.to_path_buf(),
                line: lines[i],
                message: format!(
                    "`displacement_mm` must not decrease before the peak force by more than 10 % of its travel to the peak: {} after {}",
                    out[i].0, reached
                ),
            });
        }
        reached = reached.max(out[i].0);
    }
    if out.len() < 3 {
        return Err(Error::Csv {
            path: path.to_path_buf(),
            line: None,
            message: "a curve needs at least 3 points".into(),
        });
    }
    if !out.iter().any(|p| p.1 > 0.0) {
        return Err(Error::Csv {
            path: path.to_path_buf(),
            line: None,
            message: "the force never rises above 0 kN: the peak force must be > 0".into(),
        });
    }
    Ok(out)
}
