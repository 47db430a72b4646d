//! Lab datasets: a folder with `dataset.toml`, optionally `specimens.csv` and curve files.
//! This is the only place lab units are read; everything stays in the lab's units (MPa, mm, kN).
//!
//! `dataset.toml`: `name`, `[material]` (optional `density_g_cm3`, `youngs_modulus_gpa`,
//! `poisson_ratio`, `ucs_mpa`), `[targets]` (optional ranges `tensile_strength_mpa`,
//! `peak_displacement_mm`, and `failure_mode`). `specimens.csv`: columns
//! `id,diameter_mm,thickness_mm,curve` plus optional `loading_rate_kn_s`,
//! `tensile_strength_mpa`, `peak_displacement_mm`, `failure_mode`; `curve` (may be empty) is a
//! path relative to the dataset to a CSV with header `displacement_mm,force_kn`. Targets not
//! given in `[targets]` are derived from the specimens (range = min..max over specimens).

use crate::error::{Error, Result};
use crate::protocols::failure::FailureMode;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

/// `dataset.toml`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct DatasetFile {
    version: Option<u32>,
    name: String,
    #[serde(default)]
    description: Option<String>,
    #[serde(default)]
    material: Material,
    #[serde(default)]
    targets: TargetsFile,
    #[serde(default)]
    tests: Option<Tests>,
}

/// How the lab tests were run (informative when no per-specimen rows are given).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tests {
    /// Number of discs tested.
    pub count: Option<u32>,
    /// Diameter range [mm].
    pub diameter_mm: Option<[f64; 2]>,
    /// Thickness range [mm].
    pub thickness_mm: Option<[f64; 2]>,
    /// Loading rate [kN/s].
    pub loading_rate_kn_s: Option<f64>,
}

/// Lab material properties (informative; the model's own values live in its config).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// Density [g/cm3].
    pub density_g_cm3: Option<f64>,
    /// Young's modulus [GPa].
    pub youngs_modulus_gpa: Option<f64>,
    /// Poisson's ratio.
    pub poisson_ratio: Option<f64>,
    /// Uniaxial compressive strength [MPa].
    pub ucs_mpa: Option<f64>,
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct TargetsFile {
    tensile_strength_mpa: Option<[f64; 2]>,
    peak_displacement_mm: Option<[f64; 2]>,
    failure_mode: Option<String>,
}

/// What a calibration aims at.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Targets {
    /// Tensile strength range [MPa].
    pub tensile_strength_mpa: Option<[f64; 2]>,
    /// Platen displacement at peak range [mm].
    pub peak_displacement_mm: Option<[f64; 2]>,
    /// Failure mode.
    pub failure_mode: Option<FailureMode>,
}

/// One tested disc.
#[derive(Clone, Debug, Serialize)]
pub struct Specimen {
    /// Identifier.
    pub id: String,
    /// Diameter [mm].
    pub diameter_mm: f64,
    /// Thickness [mm].
    pub thickness_mm: f64,
    /// Load curve (displacement mm, force kN), if measured.
    pub curve: Option<Vec<(f64, f64)>>,
    /// Loading rate [kN/s].
    pub loading_rate_kn_s: Option<f64>,
    /// Tensile strength [MPa] (given, or from the curve's peak).
    pub tensile_strength_mpa: Option<f64>,
    /// Displacement at peak [mm] (given, or from the curve).
    pub peak_displacement_mm: Option<f64>,
    /// Observed mode.
    pub failure_mode: Option<FailureMode>,
}

/// A loaded dataset.
#[derive(Clone, Debug, Serialize)]
pub struct Dataset {
    /// Name.
    pub name: String,
    /// Folder.
    pub dir: PathBuf,
    /// Material.
    pub material: Material,
    /// Targets (given or derived).
    pub targets: Targets,
    /// Specimens (may be empty).
    pub specimens: Vec<Specimen>,
    /// Test conditions, if given.
    pub tests: Option<Tests>,
}

#[derive(Deserialize)]
struct Row {
    id: String,
    diameter_mm: f64,
    thickness_mm: f64,
    #[serde(default)]
    curve: Option<String>,
    #[serde(default)]
    loading_rate_kn_s: Option<f64>,
    #[serde(default)]
    tensile_strength_mpa: Option<f64>,
    #[serde(default)]
    peak_displacement_mm: Option<f64>,
    #[serde(default)]
    failure_mode: Option<String>,
}

fn mode(s: &str, file: &Path, key: &str) -> Result<FailureMode> {
    FailureMode::parse(s.trim()).ok_or_else(|| {
        Error::invalid(key, format!("must be one of none, central, non-central, central-layer-activation, central-multiple; got {s:?}")).in_file(file)
    })
}

fn range(r: [f64; 2], key: &str, file: &Path) -> Result<[f64; 2]> {
    if r[0].is_finite() && r[1].is_finite() && r[0] > 0.0 && r[0] <= r[1] {
        Ok(r)
    } else {
        Err(Error::invalid(
            key,
            format!("must be a range [low, high] with 0 < low <= high, got {r:?}"),
        )
        .in_file(file))
    }
}

fn csv_err(path: &Path, e: &csv::Error) -> Error {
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
    let mut out = Vec::new();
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
    }
    if out.len() < 3 {
        return Err(Error::Csv {
            path: path.to_path_buf(),
            line: None,
            message: "a curve needs at least 3 points".into(),
        });
    }
    Ok(out)
}

impl Dataset {
    /// Loads the dataset in folder `dir`.
    pub fn load(dir: &Path) -> Result<Dataset> {
        let file = dir.join("dataset.toml");
        let text = std::fs::read_to_string(&file).map_err(|e| Error::io(&file, e))?;
        let d: DatasetFile = toml::from_str(&text).map_err(|e| Error::Toml {
            path: file.clone(),
            message: e.to_string(),
        })?;
        if d.version.unwrap_or(1) != 1 {
            return Err(Error::invalid("version", "must be 1").in_file(&file));
        }
        let mut specimens = Vec::new();
        let sfile = dir.join("specimens.csv");
        if sfile.exists() {
            let mut r = csv::Reader::from_path(&sfile).map_err(|e| csv_err(&sfile, &e))?;
            for row in r.deserialize::<Row>() {
                let row = row.map_err(|e| csv_err(&sfile, &e))?;
                let key = |k: &str| format!("specimens.csv row {}: {k}", row.id);
                for (v, k) in [
                    (row.diameter_mm, "diameter_mm"),
                    (row.thickness_mm, "thickness_mm"),
                ] {
                    if !(v > 0.0 && v.is_finite()) {
                        return Err(Error::invalid(key(k), format!("must be > 0 mm, got {v}"))
                            .in_file(&sfile));
                    }
                }
                // Optional measured values feed logarithms and ratios: positive or absent.
                for (v, k, unit) in [
                    (row.loading_rate_kn_s, "loading_rate_kn_s", "kN/s"),
                    (row.tensile_strength_mpa, "tensile_strength_mpa", "MPa"),
                    (row.peak_displacement_mm, "peak_displacement_mm", "mm"),
                ] {
                    if let Some(v) = v.filter(|v| !(*v > 0.0 && v.is_finite())) {
                        return Err(Error::invalid(
                            key(k),
                            format!("must be > 0 {unit} or empty, got {v}"),
                        )
                        .in_file(&sfile));
                    }
                }
                let curve = match row
                    .curve
                    .as_deref()
                    .map(str::trim)
                    .filter(|s| !s.is_empty())
                {
                    Some(c) => Some(read_curve(&dir.join(c))?),
                    None => None,
                };
                let peak = curve.as_ref().map(|c| {
                    c.iter()
                        .cloned()
                        .fold((0.0, 0.0), |best, p| if p.1 > best.1 { p } else { best })
                });
                let strength = row
                    .tensile_strength_mpa
                    .or(peak.map(|p| 2.0 * p.1 * 1e3 / (PI * row.diameter_mm * row.thickness_mm)));
                let failure_mode =
                    match row.failure_mode.as_deref().filter(|s| !s.trim().is_empty()) {
                        Some(s) => Some(mode(s, &sfile, &key("failure_mode"))?),
                        None => None,
                    };
                specimens.push(Specimen {
                    id: row.id,
                    diameter_mm: row.diameter_mm,
                    thickness_mm: row.thickness_mm,
                    curve,
                    loading_rate_kn_s: row.loading_rate_kn_s,
                    tensile_strength_mpa: strength,
                    peak_displacement_mm: row.peak_displacement_mm.or(peak.map(|p| p.0)),
                    failure_mode,
                });
            }
        }
        let span = |f: &dyn Fn(&Specimen) -> Option<f64>| {
            let v: Vec<f64> = specimens.iter().filter_map(f).collect();
            (!v.is_empty()).then(|| {
                [
                    v.iter().cloned().fold(f64::INFINITY, f64::min),
                    v.iter().cloned().fold(0.0, f64::max),
                ]
            })
        };
        let t = &d.targets;
        let targets = Targets {
            tensile_strength_mpa: match t.tensile_strength_mpa {
                Some(r) => Some(range(r, "targets.tensile_strength_mpa", &file)?),
                None => span(&|s| s.tensile_strength_mpa),
            },
            peak_displacement_mm: match t.peak_displacement_mm {
                Some(r) => Some(range(r, "targets.peak_displacement_mm", &file)?),
                None => span(&|s| s.peak_displacement_mm),
            },
            failure_mode: match &t.failure_mode {
                Some(s) => Some(mode(s, &file, "targets.failure_mode")?),
                None => FailureMode::most_frequent(specimens.iter().filter_map(|s| s.failure_mode)),
            },
        };
        if targets.tensile_strength_mpa.is_none() {
            return Err(Error::invalid(
                "targets.tensile_strength_mpa",
                "is needed: give it in [targets] or give specimens with strengths or curves",
            )
            .in_file(&file));
        }
        Ok(Dataset {
            name: d.name,
            dir: dir.to_path_buf(),
            material: d.material,
            targets,
            specimens,
            tests: d.tests,
        })
    }
}
