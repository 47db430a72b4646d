//! Lab datasets: a folder with `dataset.toml`, optionally `specimens.csv` and curve files.
//! This is the only place lab units are read; everything stays in the lab's units (MPa, mm, kN).
//!
//! `dataset.toml`: `name`, `[material]` (optional `density_g_cm3`, `youngs_modulus_gpa`,
//! `poisson_ratio`, `ucs_mpa`; `targets`, the names of those values a calibration must meet,
//! within `tolerance`, default 0.1 = ±10 %; the others are informative), `[targets]`
//! (optional ranges of any measure: `tensile_strength_mpa`, `peak_displacement_mm`,
//! `ramp_modulus_gpa`, `ramp_peak_displacement_mm`, `youngs_modulus_gpa`, `poisson_ratio`,
//! `ucs_mpa`; and `failure_mode`). `specimens.csv`:
//! columns `id,diameter_mm,thickness_mm,curve` plus optional `loading_rate_kn_s`,
//! `tensile_strength_mpa`, `peak_displacement_mm`, `failure_mode`; `curve` (may be empty) is a
//! path relative to the dataset to a CSV with header `displacement_mm,force_kn` (at least 3
//! points, displacement not decreasing up to the peak force, which is above 0). Ids are unique and non-empty,
//! sizes in (0, 1000] mm, unknown columns refused. Brazilian targets not given in `[targets]`
//! are derived from the specimens (range = min..max): the strength; where two or more curves
//! can be read, their ramp stiffness / thickness and displacement at peak along the ramp
//! (`crate::record`), else the displacement at peak.

use super::curve::{csv_err, read_curve};
use crate::error::{Error, Result};
use crate::measure::{FailureMode, Measure, Test};
use crate::record;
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

/// Lab material properties: informative unless named in `targets`.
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
    /// Names of the values above that a calibration must meet (each needs a compression test).
    #[serde(default)]
    pub targets: Vec<String>,
    /// Relative tolerance of those targets (default 0.1 = ±10 %).
    pub tolerance: Option<f64>,
}

impl Material {
    /// The value of a compression-test measure, if given.
    pub fn value(&self, m: Measure) -> Option<f64> {
        match m {
            Measure::YoungsModulus => self.youngs_modulus_gpa,
            Measure::PoissonRatio => self.poisson_ratio,
            Measure::Ucs => self.ucs_mpa,
            Measure::TensileStrength
            | Measure::PeakDisplacement
            | Measure::RampModulus
            | Measure::RampPeakDisplacement => None,
        }
    }

    /// The relative tolerance of its targets.
    pub fn tolerance(&self) -> f64 {
        self.tolerance.unwrap_or(0.1)
    }
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct TargetsFile {
    tensile_strength_mpa: Option<Vec<f64>>,
    peak_displacement_mm: Option<Vec<f64>>,
    ramp_modulus_gpa: Option<Vec<f64>>,
    ramp_peak_displacement_mm: Option<Vec<f64>>,
    youngs_modulus_gpa: Option<Vec<f64>>,
    poisson_ratio: Option<Vec<f64>>,
    ucs_mpa: Option<Vec<f64>>,
    failure_mode: Option<String>,
}

impl TargetsFile {
    fn range(&self, m: Measure) -> Option<&[f64]> {
        match m {
            Measure::TensileStrength => self.tensile_strength_mpa.as_deref(),
            Measure::PeakDisplacement => self.peak_displacement_mm.as_deref(),
            Measure::RampModulus => self.ramp_modulus_gpa.as_deref(),
            Measure::RampPeakDisplacement => self.ramp_peak_displacement_mm.as_deref(),
            Measure::YoungsModulus => self.youngs_modulus_gpa.as_deref(),
            Measure::PoissonRatio => self.poisson_ratio.as_deref(),
            Measure::Ucs => self.ucs_mpa.as_deref(),
        }
    }
}

/// Where a target range came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Source {
    /// `[targets]`.
    Targets,
    /// A `[material]` value ± its tolerance.
    Material,
    /// min..max over the specimens.
    Specimens,
}

/// A range a measure must fall in.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Target {
    /// What is measured.
    pub measure: Measure,
    /// [low, high], in the measure's unit.
    pub range: [f64; 2],
    /// Where the range came from.
    pub source: Source,
}

impl Target {
    /// Centre of the range.
    pub fn centre(&self) -> f64 {
        0.5 * (self.range[0] + self.range[1])
    }

    /// Half-width of the range.
    pub fn half(&self) -> f64 {
        0.5 * (self.range[1] - self.range[0])
    }
}

/// What a calibration aims at: ranges of named measures, and a failure mode.
#[derive(Clone, Debug, Default)]
pub struct Targets {
    /// Ranges, in `Measure` order.
    pub ranges: Vec<Target>,
    /// Failure mode.
    pub failure_mode: Option<FailureMode>,
}

impl Targets {
    /// The target of `m`, if any.
    pub fn get(&self, m: Measure) -> Option<&Target> {
        self.ranges.iter().find(|t| t.measure == m)
    }

    /// The range of `m`, if any.
    pub fn range(&self, m: Measure) -> Option<[f64; 2]> {
        self.get(m).map(|t| t.range)
    }

    /// The tests a candidate must run: always the Brazilian one, and compression when a
    /// compression measure is a target.
    pub fn tests(&self) -> Vec<Test> {
        let mut t = vec![Test::Brazil];
        if self.ranges.iter().any(|r| r.measure.test() == Test::Ucs) {
            t.push(Test::Ucs);
        }
        t
    }
}

impl Serialize for Targets {
    /// One key per measure (`tensile_strength_mpa: [lo, hi]`, ...), plus `failure_mode`.
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut map = s.serialize_map(None)?;
        for t in &self.ranges {
            map.serialize_entry(t.measure.name(), &t.range)?;
        }
        map.serialize_entry("failure_mode", &self.failure_mode)?;
        map.end()
    }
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
    /// The curve's ramp stiffness (`record::peak_ramp`) over the thickness [GPa], where it
    /// can be read.
    pub ramp_modulus_gpa: Option<f64>,
    /// The curve's displacement at peak along that ramp (`record::along_ramp`) [mm].
    pub ramp_peak_displacement_mm: Option<f64>,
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

/// The columns `specimens.csv` may have.
const COLUMNS: [&str; 8] = [
    "id",
    "diameter_mm",
    "thickness_mm",
    "curve",
    "loading_rate_kn_s",
    "tensile_strength_mpa",
    "peak_displacement_mm",
    "failure_mode",
];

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

fn range(r: &[f64], key: &str, file: &Path) -> Result<[f64; 2]> {
    if let [lo, hi] = *r {
        if lo.is_finite() && hi.is_finite() && lo > 0.0 && lo <= hi {
            return Ok([lo, hi]);
        }
    }
    Err(Error::invalid(
        key,
        format!("must be a range [low, high] with 0 < low <= high, got {r:?}"),
    )
    .in_file(file))
}

impl Dataset {
    /// `[material]` values given but not targets: reported beside the model, not fitted.
    pub fn informative(&self) -> Vec<(Measure, f64)> {
        Measure::ALL
            .into_iter()
            .filter(|m| self.targets.get(*m).is_none())
            .filter_map(|m| self.material.value(m).map(|v| (m, v)))
            .collect()
    }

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
        let sfile = dir.join("specimens.csv");
        let specimens = if sfile.exists() {
            read_specimens(dir, &sfile)?
        } else {
            Vec::new()
        };
        let targets = targets(&d, &specimens, &file)?;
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

/// The rows of `sfile` (in `dir`), each checked: a header of known columns, unique ids.
fn read_specimens(dir: &Path, sfile: &Path) -> Result<Vec<Specimen>> {
    let mut specimens = Vec::new();
    let mut r = csv::Reader::from_path(sfile).map_err(|e| csv_err(sfile, &e))?;
    let header = r.headers().map_err(|e| csv_err(sfile, &e))?.clone();
    let at = |line: u64, message: String| Error::Csv {
        path: sfile.to_path_buf(),
        line: Some(line),
        message,
    };
    if header.iter().all(|h| h.trim().is_empty()) {
        return Err(at(
            1,
            format!("no header: expected the columns {}", COLUMNS.join(",")),
        ));
    }
    if let Some(c) = header.iter().find(|h| !COLUMNS.contains(&h.trim())) {
        return Err(at(
            1,
            format!(
                "unknown column `{c}`; accepted columns: {}",
                COLUMNS.join(", ")
            ),
        ));
    }
    let mut ids = std::collections::HashSet::new();
    for rec in r.records() {
        let rec = rec.map_err(|e| csv_err(sfile, &e))?;
        let line = rec.position().map_or(0, |p| p.line());
        let row: Row = rec.deserialize(Some(&header)).map_err(|e| {
            // Name the column a bad field is in.
            let column = match e.kind() {
                csv::ErrorKind::Deserialize { err, .. } => err
                    .field()
                    .and_then(|i| header.get(i as usize))
                    .map(|c| format!("column `{c}`: "))
                    .unwrap_or_default(),
                _ => String::new(),
            };
            at(line, format!("{column}{e}"))
        })?;
        if row.id.trim().is_empty() {
            return Err(at(
                line,
                "`id` is empty: every specimen needs a name".into(),
            ));
        }
        if !ids.insert(row.id.clone()) {
            return Err(Error::invalid(
                format!("specimens.csv row {}: id", row.id),
                "is given twice: ids must be unique",
            )
            .in_file(sfile));
        }
        specimens.push(specimen(dir, sfile, row)?);
    }
    if specimens.is_empty() {
        return Err(Error::Csv {
            path: sfile.to_path_buf(),
            line: None,
            message: "has a header but no specimen rows (remove the file, or add rows)".into(),
        });
    }
    Ok(specimens)
}

/// One row checked (sizes, measured values, mode) with its curve read and the values it
/// gives where the row leaves them out: the strength at its peak, the displacement there, and
/// its ramp modulus.
fn specimen(dir: &Path, sfile: &Path, row: Row) -> Result<Specimen> {
    let key = |k: &str| format!("specimens.csv row {}: {k}", row.id);
    for (v, k) in [
        (row.diameter_mm, "diameter_mm"),
        (row.thickness_mm, "thickness_mm"),
    ] {
        if !(v > 0.0 && v <= 1000.0) {
            return Err(Error::invalid(
                key(k),
                format!("must be > 0 mm and at most 1000 mm, got {v}"),
            )
            .in_file(sfile));
        }
    }
    // Optional measured values feed logarithms and ratios: positive or absent.
    for (v, k, unit) in [
        (row.loading_rate_kn_s, "loading_rate_kn_s", "kN/s"),
        (row.tensile_strength_mpa, "tensile_strength_mpa", "MPa"),
        (row.peak_displacement_mm, "peak_displacement_mm", "mm"),
    ] {
        if let Some(v) = v.filter(|v| !(*v > 0.0 && v.is_finite())) {
            return Err(
                Error::invalid(key(k), format!("must be > 0 {unit} or empty, got {v}"))
                    .in_file(sfile),
            );
        }
    }
    let curve = match row
        .curve
        .as_deref()
        .map(str::trim)
        .filter(|s| !s.is_empty())
    {
        Some(c) => Some(
            read_curve(&dir.join(c))
                .map_err(|e| Error::invalid(key("curve"), format!("{c:?}: {e}")).in_file(sfile))?,
        ),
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
    let failure_mode = match row.failure_mode.as_deref().filter(|s| !s.trim().is_empty()) {
        Some(s) => Some(mode(s, sfile, &key("failure_mode"))?),
        None => None,
    };
    let ramp = curve.as_deref().and_then(record::ramp_reading);
    Ok(Specimen {
        id: row.id,
        diameter_mm: row.diameter_mm,
        thickness_mm: row.thickness_mm,
        curve,
        loading_rate_kn_s: row.loading_rate_kn_s,
        tensile_strength_mpa: strength,
        peak_displacement_mm: row.peak_displacement_mm.or(peak.map(|p| p.0)),
        ramp_modulus_gpa: ramp.map(|r| r.0 / row.thickness_mm),
        ramp_peak_displacement_mm: ramp.map(|r| r.1),
        failure_mode,
    })
}

/// The range min..max of what `f` gives over `specimens`, where any does.
pub fn span(specimens: &[Specimen], f: impl Fn(&Specimen) -> Option<f64>) -> Option<[f64; 2]> {
    let v: Vec<f64> = specimens.iter().filter_map(f).collect();
    (!v.is_empty()).then(|| {
        [
            v.iter().cloned().fold(f64::INFINITY, f64::min),
            v.iter().cloned().fold(0.0, f64::max),
        ]
    })
}

/// The dataset's targets: `[targets]` ranges, `[material]` values named in its `targets`
/// (± tolerance), and Brazilian ranges from the specimens where `[targets]` gives none.
fn targets(d: &DatasetFile, specimens: &[Specimen], file: &Path) -> Result<Targets> {
    let material = &d.material;
    let tol = material.tolerance();
    if !(tol > 0.0 && tol < 1.0) {
        return Err(Error::invalid(
            "material.tolerance",
            format!("must be in (0, 1) (a fraction: 0.1 = ±10 %), got {tol}"),
        )
        .in_file(file));
    }
    for (k, name) in material.targets.iter().enumerate() {
        let key = format!("material.targets[{k}]");
        let m = Measure::parse(name)
            .filter(|m| m.test() == Test::Ucs)
            .ok_or_else(|| {
                Error::invalid(
                    &key,
                    format!(
                        "must be one of youngs_modulus_gpa, poisson_ratio, ucs_mpa, got {name:?}"
                    ),
                )
                .in_file(file)
            })?;
        if material.value(m).is_none() {
            return Err(Error::invalid(
                &key,
                format!("names {name}, which [material] does not give"),
            )
            .in_file(file));
        }
        if d.targets.range(m).is_some() {
            return Err(Error::invalid(
                &key,
                format!("names {name}, which [targets] already gives as a range"),
            )
            .in_file(file));
        }
        if material.targets[..k].contains(name) {
            return Err(Error::invalid(&key, format!("lists {name} twice")).in_file(file));
        }
    }
    let span = |f: &dyn Fn(&Specimen) -> Option<f64>| span(specimens, f);
    let records = specimens
        .iter()
        .filter(|s| s.ramp_modulus_gpa.is_some())
        .count()
        >= 2;
    let mut ranges = Vec::new();
    for m in Measure::ALL {
        let target = |range, source| Target {
            measure: m,
            range,
            source,
        };
        if let Some(r) = d.targets.range(m) {
            ranges.push(target(
                range(r, &format!("targets.{}", m.name()), file)?,
                Source::Targets,
            ));
        } else if material.targets.iter().any(|n| n == m.name()) {
            let v = material.value(m).expect("checked above");
            if !(v > 0.0 && v.is_finite()) {
                return Err(Error::invalid(
                    format!("material.{}", m.name()),
                    format!("must be > 0 to be a target, got {v}"),
                )
                .in_file(file));
            }
            ranges.push(target([v * (1.0 - tol), v * (1.0 + tol)], Source::Material));
        } else if let Some(r) = match m {
            Measure::TensileStrength => span(&|s| s.tensile_strength_mpa),
            // Where records can be read, the displacement from a record's zero holds what
            // comes before its ramp (a held pre-load's travel, a toe, a late zero): the one
            // along the ramp is the target instead.
            Measure::PeakDisplacement if !records => span(&|s| s.peak_displacement_mm),
            // Read off two or more records: one record's ramp is no range.
            Measure::RampModulus if records => span(&|s| s.ramp_modulus_gpa),
            Measure::RampPeakDisplacement if records => span(&|s| s.ramp_peak_displacement_mm),
            _ => None,
        } {
            ranges.push(target(r, Source::Specimens));
        }
    }
    let targets = Targets {
        ranges,
        failure_mode: match &d.targets.failure_mode {
            Some(s) => Some(mode(s, file, "targets.failure_mode")?),
            None => FailureMode::most_frequent(specimens.iter().filter_map(|s| s.failure_mode)),
        },
    };
    if targets.get(Measure::TensileStrength).is_none() {
        return Err(Error::invalid(
            "targets.tensile_strength_mpa",
            "is needed: give it in [targets] or give specimens with strengths or curves",
        )
        .in_file(file));
    }
    Ok(targets)
}
