//! Malformed input, corpus and generated: configs, campaigns, dataset.toml, specimens.csv and
//! curves. Every case must exit with code 2 and an error that names the file, the key or line,
//! and what is accepted; none may panic. Plus: a torn ledger line, an unwritable output folder,
//! and parameter sets that cannot run in reasonable time.

use std::path::{Path, PathBuf};
use std::process::Command;
use toml::Value;

/// One malformed input: files to write into a fresh folder, the command, and what the error
/// must contain besides the file name.
struct Case {
    name: String,
    files: Vec<(String, Vec<u8>)>,
    args: Vec<String>,
    /// The file the error must name.
    names: String,
    needles: Vec<String>,
}

const BASE: &str = include_str!("data/tiny_disc.toml");

fn base() -> Value {
    toml::from_str(BASE).unwrap()
}

/// The base config with `key` (a dotted path) set to `v`.
fn with(key: &str, v: Value) -> String {
    let mut t = base();
    let mut table = t.as_table_mut().unwrap();
    let parts: Vec<&str> = key.split('.').collect();
    for p in &parts[..parts.len() - 1] {
        table = table
            .entry(p.to_string())
            .or_insert(Value::Table(Default::default()))
            .as_table_mut()
            .unwrap();
    }
    table.insert(parts[parts.len() - 1].to_string(), v);
    toml::to_string(&t).unwrap()
}

fn config_case(name: &str, text: impl Into<Vec<u8>>, needles: &[&str]) -> Case {
    Case {
        name: name.into(),
        files: vec![("config.toml".into(), text.into())],
        args: vec![
            "simulate".into(),
            "config.toml".into(),
            "--out".into(),
            "o".into(),
        ],
        names: "config.toml".into(),
        needles: needles.iter().map(|s| s.to_string()).collect(),
    }
}

/// Every range check of the model, violated: (key, a bad value, the accepted range's words).
const RANGES: &[(&str, f64, &str)] = &[
    ("specimen.diameter_mm", -21.0, "> 0 mm"),
    ("specimen.thickness_mm", 0.0, "> 0 mm"),
    ("specimen.r_min_mm", -1.4, "> 0 mm"),
    ("specimen.r_max_mm", 1.0, ">= specimen.r_min_mm"),
    ("specimen.packing_density", 0.7, "in [0.3, 0.64]"),
    ("specimen.packing_density", 0.1, "in [0.3, 0.64]"),
    ("specimen.ucs_height_ratio", 0.2, "in [0.5, 4]"),
    ("material.density_g_cm3", 0.0, "> 0 g/cm3"),
    ("material.youngs_modulus_gpa", -20.0, "> 0 GPa"),
    ("material.poisson_ratio", 0.5, "in (-1, 0.5)"),
    ("material.poisson_ratio", -1.5, "in (-1, 0.5)"),
    ("bond.pbn", 0.0, "> 0 GPa"),
    ("bond.pbs", -0.25, "> 0"),
    ("bond.pbn_s", -10.0, ">= 0 MPa"),
    ("bond.pbs_s", -1.0, ">= 0 MPa"),
    ("bond.sfa", 3.5, "in (0, 3]"),
    ("bond.sfa", 0.0, "in (0, 3]"),
    ("bond.alpha", 1.5, "in [0, 1]"),
    ("bond.bendsf", -0.5, "-1 or >= 0"),
    ("bond.maxgap", 0.0, "non-zero"),
    ("bond.maxgap", -7.0, "at most 4 r_max"),
    ("bond.size_exponent", 3.0, "in [-2, 2]"),
    ("bond.size_reference_mm", 0.0, "> 0 mm"),
    ("bond.rate_reference_kn_s", -1.0, "> 0 kN/s"),
    ("bond.rate_coefficient", 1.5, "in [-1, 1]"),
    ("contact.ndamp", 1.2, "in [0, 1]"),
    ("contact.tdamp", -0.1, "in [0, 1]"),
    ("contact.fric", -0.5, ">= 0"),
    ("contact.fricr", -0.5, ">= 0"),
    ("contact.normk", 0.0, "> 0"),
    ("contact.sheark", -0.4, ">= 0"),
    ("platen.youngs_modulus_gpa", 0.0, "> 0 GPa"),
    ("platen.poisson_ratio", 0.6, "in (-1, 0.5)"),
    ("platen.density_g_cm3", -7.8, "> 0 g/cm3"),
    ("platen.fric", -1.0, ">= 0"),
    ("platen.fricr", -1.0, ">= 0"),
    ("platen.damp", 2.0, "in [0, 1]"),
    ("platen.sfp", 0.0, "> 0"),
    ("loading.velocity_m_s", 0.0, "in (0, 20] m/s"),
    ("loading.velocity_m_s", 50.0, "in (0, 20] m/s"),
    ("loading.ramp_mm", -0.1, ">= 0 mm"),
    ("loading.stop_fraction", 1.0, "in (0, 1)"),
    ("loading.max_displacement_mm", 11.0, "in (0, D/2"),
    ("loading.max_displacement_mm", -2.0, "in (0, D/2"),
    ("loading.sample_mm", 0.5, "in (0, max_displacement_mm / 20]"),
    ("loading.post_split_mm", 3.0, "in [0, max_displacement_mm"),
    ("loading.lab_rate_kn_s", -0.01, "> 0 kN/s"),
    ("numerics.dt_safety", 1.5, "in (0, 1]"),
    ("numerics.skin", 0.0, "in (0, 1]"),
    ("test_system.closure_mm", 11.0, "in [0, 10] mm"),
    ("test_system.compliance_mm_per_kn", -0.01, "in [0, 1] mm/kN"),
    ("test_system.compliance_mm_per_kn", 2.0, "in [0, 1] mm/kN"),
];

/// Keys of integer type, with a bad value and the accepted words.
const INTEGERS: &[(&str, i64, &str)] = &[
    ("version", 2, "must be 1"),
    ("bond.idist", 3, "0 (none), 1 (Gaussian) or 2 (Weibull)"),
    ("bond.idist", -1, "0 (none), 1 (Gaussian) or 2 (Weibull)"),
    ("contact.parallel", 2, "0 or 1"),
    ("contact.ignore", 5, "0 or 1"),
];

/// Values that no setting can make useful: each must be refused before it runs for hours or
/// fills the memory.
const ABSURD: &[(&str, f64, &str)] = &[
    ("specimen.diameter_mm", 1.0e5, "particles"),
    ("specimen.thickness_mm", 1.0e6, "particles"),
    ("bond.pbn", 1.0e12, "steps"),
    ("contact.normk", 1.0e9, "steps"),
    ("platen.sfp", 1.0e12, "steps"),
    ("material.density_g_cm3", 1.0e-15, "steps"),
];

fn config_cases() -> Vec<Case> {
    let mut out = Vec::new();
    for (k, (key, v, accepted)) in RANGES.iter().enumerate() {
        let mut text = with(key, Value::Float(*v));
        // A second range needs its partner: r_max below r_min, a maxgap beyond reach.
        if *key == "specimen.r_max_mm" {
            text = with(key, Value::Float(1.0));
        }
        if key.starts_with("bond.rate") {
            text = format!("{text}\n").replace("[loading]\n", "[loading]\nlab_rate_kn_s = 0.5\n");
        }
        out.push(config_case(
            &format!("range-{k}-{key}"),
            text,
            &[key, accepted],
        ));
    }
    for (key, v, accepted) in INTEGERS {
        out.push(config_case(
            &format!("int-{key}-{v}"),
            with(key, Value::Integer(*v)),
            &[key, accepted],
        ));
    }
    // Every float key: NaN and infinity are refused by name; a string or a table is a type
    // error that shows the line.
    let mut floats: Vec<&str> = RANGES.iter().map(|r| r.0).collect();
    floats.dedup();
    for key in floats {
        let leaf = key.rsplit('.').next().unwrap();
        out.push(config_case(
            &format!("nan-{key}"),
            with(key, Value::Float(f64::NAN)),
            &[key, "NaN"],
        ));
        out.push(config_case(
            &format!("inf-{key}"),
            with(key, Value::Float(f64::INFINITY)),
            &[key],
        ));
        out.push(config_case(
            &format!("string-{key}"),
            with(key, Value::String("1.0 mm".into())),
            &["line", leaf, "invalid type: string", "expected"],
        ));
        out.push(config_case(
            &format!("array-{key}"),
            with(key, Value::Array(vec![Value::Float(1.0)])),
            &["line", leaf, "invalid type", "expected"],
        ));
    }
    for (key, v, needle) in ABSURD {
        out.push(config_case(
            &format!("absurd-{key}"),
            with(key, Value::Float(*v)),
            &[needle],
        ));
    }
    // Unknown keys in every section, and an unknown section.
    for section in [
        "specimen",
        "material",
        "bond",
        "contact",
        "platen",
        "loading",
        "numerics",
        "test_system",
    ] {
        out.push(config_case(
            &format!("unknown-{section}"),
            with(&format!("{section}.typo_mm"), Value::Float(1.0)),
            &["unknown field", "typo_mm", "expected"],
        ));
    }
    let raw: &[(&str, &str, &[&str])] = &[
        (
            "section-not-table",
            "version = 1\nbond = 3\n",
            &["bond", "invalid type", "line"],
        ),
        (
            "unknown-section",
            "version = 1\n[bonds]\npbn = 1.0\n",
            &["unknown field", "bonds"],
        ),
        (
            "unterminated-string",
            "version = 1\n[bond]\nidist = \"1\n",
            &["line 3"],
        ),
        (
            "missing-equals",
            "version = 1\n[bond]\npbn 20.0\n",
            &["line 3"],
        ),
        (
            "duplicate-key",
            "version = 1\n[bond]\npbn = 20.0\npbn = 21.0\n",
            &["line 4", "duplicate key"],
        ),
        (
            "duplicate-section",
            "[bond]\npbn = 20.0\n[bond]\npbs = 0.2\n",
            &["line 3", "bond"],
        ),
        (
            "enum-unknown",
            "[bond]\nradius_rule = \"widest\"\n",
            &["radius_rule", "unknown variant", "expected"],
        ),
        ("seed-negative", "seed = -3\n", &["seed", "line 1"]),
        ("seed-float", "seed = 1.5\n", &["seed", "line 1"]),
        (
            "bool-as-number",
            "[loading]\nuntil_split = 1\n",
            &["until_split", "invalid type", "expected a boolean"],
        ),
    ];
    for (name, text, needles) in raw {
        out.push(config_case(name, text.to_string(), needles));
    }
    // Keys whose range depends on another key, set over the tiny disc.
    let layers = |a: f64, s: f64, f: f64| {
        let mut t = toml::map::Map::new();
        t.insert("angle_deg".into(), Value::Float(a));
        t.insert("spacing_mm".into(), Value::Float(s));
        t.insert("strength_factor".into(), Value::Float(f));
        Value::Table(t)
    };
    let set = |pairs: &[(&str, Value)]| {
        let mut t = base();
        for (k, v) in pairs {
            let (sec, leaf) = k.split_once('.').unwrap();
            t[sec]
                .as_table_mut()
                .unwrap()
                .insert(leaf.into(), v.clone());
        }
        toml::to_string(&t).unwrap()
    };
    let dependent: Vec<(&str, String, &[&str])> = vec![
        (
            "idist-no-cov",
            with("bond.idist", Value::Integer(1)),
            &["bond.strength_cov", "(0, 1]"],
        ),
        (
            "weibull-low",
            set(&[
                ("bond.idist", Value::Integer(2)),
                ("bond.weibull_modulus", Value::Float(0.5)),
            ]),
            &["bond.weibull_modulus", "[1, 100]"],
        ),
        (
            "closure-no-force",
            with("test_system.closure_mm", Value::Float(0.1)),
            &["test_system.closure_kn", "> 0 kN"],
        ),
        (
            "layers-spacing",
            with("specimen.layers", layers(0.0, 0.5, 0.5)),
            &["specimen.layers.spacing_mm", ">= 2 r_max"],
        ),
        (
            "layers-angle",
            with("specimen.layers", layers(120.0, 5.0, 0.5)),
            &["specimen.layers.angle_deg", "[-90, 90]"],
        ),
        (
            "layers-factor",
            with("specimen.layers", layers(0.0, 5.0, 1.5)),
            &["specimen.layers.strength_factor", "(0, 1]"],
        ),
        (
            "layers-missing",
            with("specimen.layers.angle_deg", Value::Float(0.0)),
            &["missing field", "spacing_mm"],
        ),
        (
            "rate-factor",
            set(&[
                ("bond.rate_coefficient", Value::Float(-1.0)),
                ("loading.lab_rate_kn_s", Value::Float(100.0)),
            ]),
            &["bond.rate_coefficient", "above 0.1"],
        ),
    ];
    for (name, text, needles) in dependent {
        out.push(config_case(name, text, needles));
    }
    out.push(config_case(
        "non-utf8",
        b"version = 1\n[bond]\npbn = 2\xff0.0\n".to_vec(),
        &["UTF-8"],
    ));
    out.push(config_case(
        "binary",
        vec![0u8, 159, 146, 150, 0, 1],
        &["UTF-8"],
    ));
    out
}

const DATASET: &str = "version = 1\nname = \"d\"\n[targets]\ntensile_strength_mpa = [8.0, 10.0]\n";
const SPECIMENS: &str = "id,diameter_mm,thickness_mm,curve\nA,42,21,curves/a.csv\nB,50,25,\n";
const CURVE: &str = "displacement_mm,force_kn\n0.0,0.0\n0.5,10.0\n1.0,20.0\n1.1,12.0\n";

/// A dataset folder `ds/` with these files over a valid one; `calibrate ds` must refuse it.
fn dataset_case(name: &str, files: &[(&str, &[u8])], names: &str, needles: &[&str]) -> Case {
    let mut all: Vec<(String, Vec<u8>)> = vec![
        ("ds/dataset.toml".into(), DATASET.into()),
        ("ds/specimens.csv".into(), SPECIMENS.into()),
        ("ds/curves/a.csv".into(), CURVE.into()),
    ];
    for (p, b) in files {
        let p = format!("ds/{p}");
        all.retain(|f| f.0 != p);
        all.push((p, b.to_vec()));
    }
    // A fast campaign: a case that is wrongly accepted costs seconds, not a calibration.
    all.push(("camp.toml".into(), CAMPAIGN.into()));
    all.push(("tiny.toml".into(), BASE.into()));
    Case {
        name: name.into(),
        files: all,
        args: ["calibrate", "ds", "--config", "camp.toml", "--out", "o"]
            .map(String::from)
            .to_vec(),
        names: names.into(),
        needles: needles.iter().map(|s| s.to_string()).collect(),
    }
}

fn dataset_cases() -> Vec<Case> {
    let d = |extra: &str| format!("{DATASET}{extra}");
    let t = |targets: &str| format!("version = 1\nname = \"d\"\n[targets]\n{targets}\n");
    let toml_cases: Vec<(&str, String, Vec<&str>)> = vec![
        ("ds-missing-name", "version = 1\n[targets]\ntensile_strength_mpa = [8.0, 10.0]\n".into(), vec!["missing field", "name"]),
        ("ds-version", DATASET.replace("version = 1", "version = 3"), vec!["version", "must be 1"]),
        ("ds-unknown-top", d("colour = \"grey\"\n"), vec!["unknown field", "colour"]),
        ("ds-unknown-material", format!("{DATASET}[material]\nyoung_modulus = 3.0\n"), vec!["unknown field", "young_modulus", "expected one of"]),
        ("ds-unknown-target", t("tensile_strength_mpa = [8.0, 10.0]\nstrain = [0.1, 0.2]\n"), vec!["unknown field", "strain"]),
        ("ds-unknown-tests", format!("{DATASET}[tests]\ncounts = 4\n"), vec!["unknown field", "counts"]),
        ("ds-range-reversed", t("tensile_strength_mpa = [10.0, 8.0]"), vec!["targets.tensile_strength_mpa", "0 < low <= high"]),
        ("ds-range-negative", t("tensile_strength_mpa = [-1.0, 8.0]"), vec!["targets.tensile_strength_mpa", "0 < low <= high"]),
        ("ds-range-nan", t("tensile_strength_mpa = [nan, 8.0]"), vec!["targets.tensile_strength_mpa", "0 < low <= high"]),
        ("ds-range-inf", t("tensile_strength_mpa = [8.0, inf]"), vec!["targets.tensile_strength_mpa", "0 < low <= high"]),
        ("ds-range-one", t("tensile_strength_mpa = [8.0]"), vec!["targets.tensile_strength_mpa", "[low, high]"]),
        ("ds-range-three", t("tensile_strength_mpa = [8.0, 9.0, 10.0]"), vec!["targets.tensile_strength_mpa", "[low, high]"]),
        ("ds-range-scalar", t("tensile_strength_mpa = 9.0"), vec!["tensile_strength_mpa", "invalid type"]),
        ("ds-range-string", t("tensile_strength_mpa = \"8-10\""), vec!["tensile_strength_mpa", "invalid type"]),
        ("ds-disp-reversed", t("tensile_strength_mpa = [8.0, 10.0]\npeak_displacement_mm = [1.2, 0.9]"), vec!["targets.peak_displacement_mm", "0 < low <= high"]),
        ("ds-e-range", t("tensile_strength_mpa = [8.0, 10.0]\nyoungs_modulus_gpa = [0.0, 3.0]"), vec!["targets.youngs_modulus_gpa", "0 < low <= high"]),
        ("ds-mode", t("tensile_strength_mpa = [8.0, 10.0]\nfailure_mode = \"shattered\""), vec!["targets.failure_mode", "must be one of"]),
        ("ds-material-target-unknown", format!("{DATASET}[material]\nucs_mpa = 80.0\ntargets = [\"ucs\"]\n"), vec!["material.targets[0]", "youngs_modulus_gpa, poisson_ratio, ucs_mpa"]),
        ("ds-material-target-missing", format!("{DATASET}[material]\ntargets = [\"ucs_mpa\"]\n"), vec!["material.targets[0]", "does not give"]),
        ("ds-material-tolerance", format!("{DATASET}[material]\nucs_mpa = 80.0\ntargets = [\"ucs_mpa\"]\ntolerance = 0.0\n"), vec!["material.tolerance", "(0, 1)"]),
        ("ds-material-tolerance-nan", format!("{DATASET}[material]\nucs_mpa = 80.0\ntargets = [\"ucs_mpa\"]\ntolerance = nan\n"), vec!["material.tolerance", "(0, 1)"]),
        ("ds-material-negative", format!("{DATASET}[material]\nucs_mpa = -80.0\ntargets = [\"ucs_mpa\"]\n"), vec!["material.ucs_mpa", "> 0"]),
        ("ds-material-twice", format!("{DATASET}[material]\nucs_mpa = 80.0\ntargets = [\"ucs_mpa\", \"ucs_mpa\"]\n"), vec!["material.targets[1]", "twice"]),
        ("ds-material-both", "version = 1\nname = \"d\"\n[material]\nucs_mpa = 80.0\ntargets = [\"ucs_mpa\"]\n[targets]\ntensile_strength_mpa = [8.0, 10.0]\nucs_mpa = [70.0, 90.0]\n".to_string(), vec!["material.targets[0]", "already gives"]),
        ("ds-syntax", "version = 1\nname = d\n".into(), vec!["line 2"]),
        ("ds-empty", String::new(), vec!["missing field", "name"]),
    ];
    let mut out: Vec<Case> = toml_cases
        .into_iter()
        .map(|(name, text, needles)| {
            dataset_case(
                name,
                &[("dataset.toml", text.as_bytes())],
                "dataset.toml",
                &needles,
            )
        })
        .collect();
    out.push(dataset_case(
        "ds-no-targets",
        &[
            ("dataset.toml", b"version = 1\nname = \"d\"\n"),
            (
                "specimens.csv",
                b"id,diameter_mm,thickness_mm,curve\nA,42,21,\n",
            ),
        ],
        "dataset.toml",
        &["targets.tensile_strength_mpa", "is needed"],
    ));
    out.push(dataset_case(
        "ds-non-utf8",
        &[("dataset.toml", b"version = 1\nname = \"d\xe9\"\n")],
        "dataset.toml",
        &["UTF-8"],
    ));
    let csv_cases: &[(&str, &str, &[&str])] = &[
        ("csv-empty", "", &["specimens.csv", "header"]),
        (
            "csv-header-only",
            "id,diameter_mm,thickness_mm,curve\n",
            &["specimens.csv", "no specimen rows"],
        ),
        (
            "csv-ragged",
            "id,diameter_mm,thickness_mm,curve\nA,42,21\n",
            &["specimens.csv:2", "fields"],
        ),
        (
            "csv-ragged-long",
            "id,diameter_mm,thickness_mm,curve\nA,42,21,,7,8\n",
            &["specimens.csv:2", "fields"],
        ),
        (
            "csv-missing-column",
            "id,diameter_mm,curve\nA,42,\n",
            &["missing field", "thickness_mm"],
        ),
        (
            "csv-no-id",
            "diameter_mm,thickness_mm,curve\n42,21,\n",
            &["missing field", "id"],
        ),
        (
            "csv-unknown-column",
            "id,diameter_mm,thickness_mm,curve,tensile_strenght_mpa\nA,42,21,,9\n",
            &["tensile_strenght_mpa", "accepted columns"],
        ),
        (
            "csv-text-diameter",
            "id,diameter_mm,thickness_mm,curve\nA,forty,21,\n",
            &["specimens.csv:2", "column `diameter_mm`", "float"],
        ),
        (
            "csv-negative-diameter",
            "id,diameter_mm,thickness_mm,curve\nA,-42,21,\n",
            &["row A", "diameter_mm", "> 0 mm"],
        ),
        (
            "csv-zero-thickness",
            "id,diameter_mm,thickness_mm,curve\nA,42,0,\n",
            &["row A", "thickness_mm", "> 0 mm"],
        ),
        (
            "csv-nan-diameter",
            "id,diameter_mm,thickness_mm,curve\nA,NaN,21,\n",
            &["row A", "diameter_mm", "> 0 mm"],
        ),
        (
            "csv-inf-thickness",
            "id,diameter_mm,thickness_mm,curve\nA,42,inf,\n",
            &["row A", "thickness_mm", "> 0 mm"],
        ),
        (
            "csv-huge-diameter",
            "id,diameter_mm,thickness_mm,curve\nA,1e9,21,\n",
            &["row A", "diameter_mm", "at most"],
        ),
        (
            "csv-negative-rate",
            "id,diameter_mm,thickness_mm,curve,loading_rate_kn_s\nA,42,21,,-0.1\n",
            &["row A", "loading_rate_kn_s", "> 0 kN/s"],
        ),
        (
            "csv-zero-strength",
            "id,diameter_mm,thickness_mm,curve,tensile_strength_mpa\nA,42,21,,0\n",
            &["row A", "tensile_strength_mpa", "> 0 MPa"],
        ),
        (
            "csv-nan-displacement",
            "id,diameter_mm,thickness_mm,curve,peak_displacement_mm\nA,42,21,,nan\n",
            &["row A", "peak_displacement_mm", "> 0 mm"],
        ),
        (
            "csv-bad-mode",
            "id,diameter_mm,thickness_mm,curve,failure_mode\nA,42,21,,exploded\n",
            &["row A", "failure_mode", "must be one of"],
        ),
        (
            "csv-duplicate-id",
            "id,diameter_mm,thickness_mm,curve\nA,42,21,\nA,50,25,\n",
            &["row A", "id", "twice"],
        ),
        (
            "csv-empty-id",
            "id,diameter_mm,thickness_mm,curve\n,42,21,\n",
            &["specimens.csv:2", "id", "empty"],
        ),
        (
            "csv-missing-curve",
            "id,diameter_mm,thickness_mm,curve\nA,42,21,curves/none.csv\n",
            &["row A: curve", "curves/none.csv", "No such file"],
        ),
        (
            "csv-curve-is-dir",
            "id,diameter_mm,thickness_mm,curve\nA,42,21,curves\n",
            &["row A: curve", "curves"],
        ),
    ];
    for (name, text, needles) in csv_cases {
        out.push(dataset_case(
            name,
            &[("specimens.csv", text.as_bytes())],
            "specimens.csv",
            needles,
        ));
    }
    out.push(dataset_case(
        "csv-latin1",
        &[(
            "specimens.csv",
            b"id,diameter_mm,thickness_mm,curve\n\xe9,42,21,\n",
        )],
        "specimens.csv",
        &["specimens.csv:2", "UTF-8"],
    ));
    out.push(dataset_case(
        "csv-latin1-header",
        &[(
            "specimens.csv",
            b"id,diam\xe8tre_mm,thickness_mm,curve\nA,42,21,\n",
        )],
        "specimens.csv",
        &["specimens.csv", "UTF-8"],
    ));
    let curve_cases: &[(&str, &str, &[&str])] = &[
        ("curve-empty", "", &["a.csv", "displacement_mm,force_kn"]),
        (
            "curve-header-only",
            "displacement_mm,force_kn\n",
            &["a.csv", "at least 3 points"],
        ),
        (
            "curve-two-points",
            "displacement_mm,force_kn\n0,0\n1,5\n",
            &["a.csv", "at least 3 points"],
        ),
        (
            "curve-no-force",
            "displacement_mm,load\n0,0\n1,5\n2,3\n",
            &["a.csv", "missing column `force_kn`"],
        ),
        (
            "curve-no-disp",
            "disp,force_kn\n0,0\n1,5\n2,3\n",
            &["a.csv", "missing column `displacement_mm`"],
        ),
        (
            "curve-text",
            "displacement_mm,force_kn\n0,0\n0.5,ten\n1,3\n",
            &["a.csv:3", "force_kn", "finite number"],
        ),
        (
            "curve-nan",
            "displacement_mm,force_kn\n0,0\nnan,5\n1,3\n",
            &["a.csv:3", "displacement_mm", "finite number"],
        ),
        (
            "curve-inf",
            "displacement_mm,force_kn\n0,0\n0.5,inf\n1,3\n",
            &["a.csv:3", "force_kn", "finite number"],
        ),
        (
            "curve-ragged",
            "displacement_mm,force_kn\n0,0\n0.5\n1,3\n",
            &["a.csv:3", "fields"],
        ),
        (
            "curve-non-monotone",
            "displacement_mm,force_kn\n0,0\n0.5,10\n0.3,12\n1.0,5\n",
            &[
                "a.csv:4",
                "displacement_mm",
                "must not decrease before the peak",
            ],
        ),
        (
            "curve-no-load",
            "displacement_mm,force_kn\n0,0\n0.5,0\n1.0,0\n",
            &["a.csv", "force", "> 0"],
        ),
    ];
    for (name, text, needles) in curve_cases {
        out.push(dataset_case(
            name,
            &[("curves/a.csv", text.as_bytes())],
            "a.csv",
            needles,
        ));
    }
    out.push(dataset_case(
        "curve-latin1",
        &[(
            "curves/a.csv",
            b"displacement_mm,force_kn\n0,0\n0.5,\xe91\n1,3\n",
        )],
        "a.csv",
        &["UTF-8"],
    ));
    out
}

const CAMPAIGN: &str = "version = 1\ntemplate = \"tiny.toml\"\nseeds = [1]\nvalidation_seeds = [2, 3]\nmax_simulations = 8\nstrategy = \"steps\"\ndesign_points = 0\n[[free]]\nkey = \"bond.pbn_s\"\nmin = 3.0\nmax = 30.0\nscale = \"log\"\n";

/// A campaign `camp.toml` over the tiny disc; `calibrate ds --config camp.toml` must refuse it.
fn campaign_case(name: &str, text: &str, names: &str, needles: &[&str]) -> Case {
    Case {
        name: name.into(),
        files: vec![
            ("camp.toml".into(), text.into()),
            ("tiny.toml".into(), BASE.into()),
            ("ds/dataset.toml".into(), DATASET.into()),
        ],
        args: ["calibrate", "ds", "--config", "camp.toml", "--out", "o"]
            .map(String::from)
            .to_vec(),
        names: names.into(),
        needles: needles.iter().map(|s| s.to_string()).collect(),
    }
}

fn campaign_cases() -> Vec<Case> {
    let free = |body: &str| {
        CAMPAIGN.replace(
            "[[free]]\nkey = \"bond.pbn_s\"\nmin = 3.0\nmax = 30.0\nscale = \"log\"\n",
            body,
        )
    };
    let cases: Vec<(&str, String, &str, Vec<&str>)> = vec![
        ("camp-version", CAMPAIGN.replace("version = 1", "version = 2"), "camp.toml", vec!["version", "must be 1"]),
        ("camp-no-template", CAMPAIGN.replace("template = \"tiny.toml\"\n", ""), "camp.toml", vec!["missing field", "template"]),
        ("camp-template-missing", CAMPAIGN.replace("tiny.toml", "nowhere.toml"), "nowhere.toml", vec!["nowhere.toml"]),
        ("camp-no-free", free(""), "camp.toml", vec!["missing field", "free"]),
        ("camp-free-empty", free("free = []\n"), "camp.toml", vec!["free", "at least one"]),
        ("camp-unknown", format!("{CAMPAIGN}budget = 9\n"), "camp.toml", vec!["unknown field", "budget"]),
        ("camp-free-key", free("[[free]]\nkey = \"bond.pbnn\"\nmin = 1.0\nmax = 2.0\n"), "camp.toml", vec!["unknown variant", "bond.pbnn", "expected one of"]),
        ("camp-free-unknown", free("[[free]]\nkey = \"bond.pbn\"\nmin = 1.0\nmax = 2.0\nstep = 0.1\n"), "camp.toml", vec!["unknown field", "step"]),
        ("camp-free-no-min", free("[[free]]\nkey = \"bond.pbn\"\nmax = 2.0\n"), "camp.toml", vec!["missing field", "min"]),
        ("camp-bounds-reversed", free("[[free]]\nkey = \"bond.pbn\"\nmin = 30.0\nmax = 2.0\n"), "camp.toml", vec!["free[0] (bond.pbn)", "min < max"]),
        ("camp-bounds-nan", free("[[free]]\nkey = \"bond.pbn\"\nmin = nan\nmax = 2.0\n"), "camp.toml", vec!["free[0] (bond.pbn)", "min < max"]),
        ("camp-bounds-inf", free("[[free]]\nkey = \"bond.pbn\"\nmin = 1.0\nmax = inf\n"), "camp.toml", vec!["free[0] (bond.pbn)", "min < max"]),
        ("camp-log-zero", free("[[free]]\nkey = \"bond.maxgap\"\nmin = -1.0\nmax = 1.0\nscale = \"log\"\n"), "camp.toml", vec!["free[0] (bond.maxgap)", "log scale"]),
        ("camp-scale", free("[[free]]\nkey = \"bond.pbn\"\nmin = 1.0\nmax = 2.0\nscale = \"exp\"\n"), "camp.toml", vec!["unknown variant", "exp", "linear"]),
        ("camp-twice", free("[[free]]\nkey = \"bond.pbn\"\nmin = 1.0\nmax = 2.0\n[[free]]\nkey = \"bond.pbn\"\nmin = 1.0\nmax = 3.0\n"), "camp.toml", vec!["free[1] (bond.pbn)", "twice"]),
        ("camp-strengths-and-pbn-s", free("[[free]]\nkey = \"bond.strengths\"\nmin = 1.0\nmax = 20.0\n[[free]]\nkey = \"bond.pbn_s\"\nmin = 1.0\nmax = 3.0\n"), "camp.toml", vec!["free[1] (bond.pbn_s)", "bond.strengths"]),
        ("camp-seeds-empty", CAMPAIGN.replace("seeds = [1]", "seeds = []"), "camp.toml", vec!["seeds", "at least one seed"]),
        ("camp-seeds-negative", CAMPAIGN.replace("seeds = [1]", "seeds = [-1]"), "camp.toml", vec!["seeds", "line"]),
        ("camp-validation-overlap", CAMPAIGN.replace("validation_seeds = [2, 3]", "validation_seeds = [1, 2]"),
        "camp.toml", vec!["validation_seeds", "held out"]),
        ("camp-validation-one", CAMPAIGN.replace("validation_seeds = [2, 3]", "validation_seeds = [2]"), "camp.toml", vec!["validation_seeds", "at least 2"]),
        ("camp-budget", CAMPAIGN.replace("max_simulations = 8", "max_simulations = 2"), "camp.toml", vec!["max_simulations", "at least"]),
        ("camp-budget-design", CAMPAIGN.replace("design_points = 0", "design_points = 16"), "camp.toml", vec!["max_simulations", "design_points"]),
        ("camp-max-seeds", CAMPAIGN.replace("design_points = 0", "design_points = 0\nmax_seeds = 0"), "camp.toml", vec!["max_seeds", "at least"]),
        ("camp-free-sfp", free("[[free]]\nkey = \"platen.sfpp\"\nmin = 1.0\nmax = 2.0\n"), "camp.toml", vec!["unknown variant", "platen.sfpp", "platen.sfp"]),
        ("camp-step-zero", CAMPAIGN.replace("[[free]]", "simplex_step = 0.0\n[[free]]"), "camp.toml", vec!["simplex_step", "(0, 0.5]"]),
        ("camp-scatter-steps", CAMPAIGN.replace("[[free]]", "scatter = \"local\"\n[[free]]"), "camp.toml", vec!["scatter", "surrogate", "pooled"]),
        ("camp-acquisition-steps", CAMPAIGN.replace("[[free]]", "acquisition = \"optimistic\"\n[[free]]"), "camp.toml", vec!["acquisition", "surrogate", "steps"]),
        ("camp-acquisition-unknown", CAMPAIGN.replace("strategy = \"steps\"\n", "").replace("[[free]]", "acquisition = \"greedy\"\n[[free]]"), "camp.toml", vec!["acquisition", "met-probability", "optimistic"]),
        ("camp-scatter-unknown", CAMPAIGN.replace("[[free]]", "scatter = \"wide\"\n[[free]]"), "camp.toml", vec!["unknown variant", "wide", "local"]),
        ("camp-weight-negative", format!("{CAMPAIGN}[weights]\ntensile_strength_mpa = -1.0\n"), "camp.toml", vec!["weights.tensile_strength_mpa", ">= 0"]),
        ("camp-weight-nan", format!("{CAMPAIGN}[weights]\nfailure_mode = nan\n"), "camp.toml", vec!["weights.failure_mode", ">= 0"]),
        ("camp-weight-unknown", format!("{CAMPAIGN}[weights]\nstrength = 1.0\n"), "camp.toml", vec!["unknown field", "strength"]),
        ("camp-template-bad", CAMPAIGN.replace("tiny.toml", "camp.toml"), "camp.toml", vec!["unknown field"]),
        ("camp-template-dir", CAMPAIGN.replace("tiny.toml", "ds"), "ds", vec!["ds"]),
    ];
    let mut out: Vec<Case> = cases
        .into_iter()
        .map(|(name, text, names, needles)| campaign_case(name, &text, names, &needles))
        .collect();
    let mut bad = campaign_case("camp-non-utf8", "", "camp.toml", &["UTF-8"]);
    bad.files[0].1 = b"version = 1\ntemplate = \"t\xff.toml\"\n".to_vec();
    out.push(bad);
    out
}

fn run(case: &Case, root: &Path) -> Result<(), String> {
    let dir = root.join(&case.name);
    let _ = std::fs::remove_dir_all(&dir);
    for (p, bytes) in &case.files {
        let path = dir.join(p);
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, bytes).unwrap();
    }
    let out = Command::new(env!("CARGO_BIN_EXE_bpmcal"))
        .args(&case.args)
        .current_dir(&dir)
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&out.stderr);
    let code = out.status.code().unwrap_or(-1);
    let mut missing: Vec<&str> = case
        .needles
        .iter()
        .map(String::as_str)
        .chain([case.names.as_str()])
        .filter(|n| !err.contains(n))
        .collect();
    if code != 2 {
        missing.push("exit code 2");
    }
    if err.contains("panicked") {
        missing.push("no panic");
    }
    if missing.is_empty() {
        Ok(())
    } else {
        Err(format!(
            "{} (exit {code}): lacks {missing:?} in: {}",
            case.name,
            err.trim()
        ))
    }
}

/// Shard summaries a merge must refuse.
fn summary_cases() -> Vec<Case> {
    let ok = r#"{"version":1,"shard":{"k":1,"n":2},"datasets":["a"],"rows":[]}"#;
    [
        (
            "merge-not-json",
            "{rows: none".to_string(),
            vec!["batch summary"],
        ),
        (
            "merge-version",
            ok.replace(r#""version":1"#, r#""version":2"#),
            vec!["version", "must be 1"],
        ),
        (
            "merge-shard-zero",
            ok.replace(r#""k":1"#, r#""k":0"#),
            vec!["shard", "1 <= k <= n"],
        ),
        (
            "merge-missing-field",
            ok.replace(r#","datasets":["a"]"#, ""),
            vec!["missing field", "datasets"],
        ),
    ]
    .into_iter()
    .map(|(name, text, needles)| Case {
        name: name.into(),
        files: vec![("s/batch.json".into(), text.into_bytes())],
        args: ["batch", "--merge", "s", "--out", "o"]
            .map(String::from)
            .to_vec(),
        names: "batch.json".into(),
        needles: needles.iter().map(|n| n.to_string()).collect(),
    })
    .collect()
}

#[test]
fn every_malformed_input_is_refused_with_file_key_and_accepted_range() {
    let root = std::env::temp_dir().join(format!("bpmcal-bad-{}", std::process::id()));
    let cases: Vec<Case> = config_cases()
        .into_iter()
        .chain(dataset_cases())
        .chain(campaign_cases())
        .chain(summary_cases())
        .collect();
    assert!(cases.len() >= 200, "only {} cases", cases.len());
    let failures: Vec<String> = cases.iter().filter_map(|c| run(c, &root).err()).collect();
    assert!(
        failures.is_empty(),
        "{} of {} cases fail:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}

#[test]
fn a_torn_last_ledger_line_is_read_up_to_that_line() {
    use bpmcal::calibration::ledger::{key, Ledger};
    use bpmcal::calibration::RunSummary;
    use bpmcal::measure::Test;
    let dir = std::env::temp_dir().join(format!("bpmcal-torn-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let path: PathBuf = dir.join("ledger.jsonl");
    let mut l = Ledger::open(&path, false).unwrap();
    let run = |s: f64| {
        let mut r = RunSummary::failed(String::new(), 1.0);
        r.error = None;
        r.values
            .insert(bpmcal::measure::Measure::TensileStrength, s);
        r
    };
    for k in 0..3 {
        l.record(
            &key(&format!("c{k}"), &[Test::Brazil]),
            k,
            &[],
            &run(k as f64),
        )
        .unwrap();
    }
    drop(l);
    // Tear the last line as a killed process would: half of it, no newline.
    let text = std::fs::read_to_string(&path).unwrap();
    let cut = text.len() - text.lines().last().unwrap().len() / 2 - 1;
    std::fs::write(&path, &text[..cut]).unwrap();
    let l = Ledger::open(&path, true).unwrap();
    assert_eq!(l.len(), 2);
    assert!(l.get(&key("c1", &[Test::Brazil])).is_some());
    assert!(l.get(&key("c2", &[Test::Brazil])).is_none());
    // Appending after a torn line starts a fresh line: the next record is read back.
    let mut l = l;
    l.record(&key("c3", &[Test::Brazil]), 3, &[], &run(3.0))
        .unwrap();
    let again = Ledger::open(&path, true).unwrap();
    assert_eq!(again.len(), 3);
    assert!(again.get(&key("c3", &[Test::Brazil])).is_some());
}

#[test]
fn an_unwritable_output_folder_is_a_clear_error_and_writes_nothing_half() {
    let dir = std::env::temp_dir().join(format!("bpmcal-ro-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    // A file where the output folder should be: no OS permission games needed.
    let blocker = dir.join("out");
    std::fs::write(&blocker, "not a folder").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_bpmcal"))
        .args(["simulate", "tests/data/tiny_disc.toml", "--out"])
        .arg(blocker.join("run"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("out/run") && !err.contains("panicked"),
        "{err}"
    );
    let out = Command::new(env!("CARGO_BIN_EXE_bpmcal"))
        .args([
            "calibrate",
            "tests/data/batch/lab/tiny_marble",
            "--config",
            "tests/data/batch/campaigns/tiny_marble.toml",
            "--out",
        ])
        .arg(blocker.join("cal"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("out/cal") && !err.contains("panicked"),
        "{err}"
    );
    assert_eq!(std::fs::read_to_string(&blocker).unwrap(), "not a folder");
}

/// The public outcome without what differs between an interrupted and a straight run.
fn outcome(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("outcome.json")).unwrap();
    let mut j: serde_json::Value = serde_json::from_str(&text).unwrap();
    // The times, and what this process replayed or ran ahead, depend on the run, not the result.
    for k in [
        "wall_s",
        "phases_s",
        "replayed_simulations",
        "ahead_unused_simulations",
    ] {
        j.as_object_mut().unwrap().remove(k);
    }
    j
}

#[test]
fn a_calibration_killed_by_sigint_or_sigkill_resumes_to_the_same_result() {
    use std::time::Instant;
    let root = std::env::temp_dir().join(format!("bpmcal-kill-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    std::fs::create_dir_all(&root).unwrap();
    let template = std::fs::canonicalize("tests/data/tiny_disc.toml").unwrap();
    // Long enough to be killed twice: no warm start, the budget spent.
    let campaign = root.join("camp.toml");
    std::fs::write(
        &campaign,
        format!(
            "version = 1\ntemplate = {:?}\nseeds = [1, 2]\nvalidation_seeds = [3, 4]\nmax_simulations = 32\nmax_seeds = 2\nstrategy = \"steps\"\ndesign_points = 0\nstall_evaluations = 100\nwarm_start = false\n[[free]]\nkey = \"bond.strengths\"\nmin = 3.0\nmax = 30.0\nscale = \"log\"\n[[free]]\nkey = \"bond.sfa\"\nmin = 1.0\nmax = 1.6\n",
            template.to_str().unwrap()
        ),
    )
    .unwrap();
    // A band narrower than the seed spread: never met, so the search spends its budget.
    let lab = root.join("lab");
    std::fs::create_dir_all(&lab).unwrap();
    std::fs::write(
        lab.join("dataset.toml"),
        "version = 1\nname = \"narrow\"\n[targets]\ntensile_strength_mpa = [9.0, 9.2]\n",
    )
    .unwrap();
    let lab = lab.to_str().unwrap();
    let calibrate = |out: &Path, resume: bool| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_bpmcal"));
        c.args([
            "calibrate",
            lab,
            "--config",
            campaign.to_str().unwrap(),
            "--out",
        ])
        .arg(out)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null());
        if resume {
            c.arg("--resume");
        }
        c
    };
    let straight = root.join("straight");
    let t = Instant::now();
    assert!(calibrate(&straight, false).status().unwrap().success());
    let full = t.elapsed();
    let expected = outcome(&straight);
    let sims = expected["simulations"].as_u64().unwrap() as usize;
    assert!(sims >= 20, "{expected}");

    // Kill points drawn from a seeded generator within the straight run: once the ledger holds
    // that many simulations (polled, so the point does not hang on the machine's speed).
    let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut draw = || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        0.15 + 0.6 * (x % 1000) as f64 / 1000.0
    };
    let mut points: Vec<usize> = (0..3).map(|_| (draw() * sims as f64) as usize).collect();
    points.sort();
    let killed = root.join("killed");
    let done =
        |d: &Path| std::fs::read_to_string(d.join("ledger.jsonl")).map_or(0, |t| t.lines().count());
    // A shell that starts a job in the background without job control (`.ci/run &`) has it
    // ignore SIGINT, and so do its children: then ctrl-C cannot reach the run either, and
    // SIGTERM stands in for it.
    let sigint_ignored = std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            let mask = s.lines().find_map(|l| l.strip_prefix("SigIgn:"))?;
            u64::from_str_radix(mask.trim(), 16).ok()
        })
        // Bit n - 1 of the mask stands for signal n, and SIGINT is 2.
        .is_some_and(|mask| mask & 0b10 != 0);
    let first = if sigint_ignored { "-TERM" } else { "-INT" };
    for (k, signal) in [first, "-KILL", "-KILL"].iter().enumerate() {
        let mut child = calibrate(&killed, k > 0).spawn().unwrap();
        let start = Instant::now();
        let target = points[k].max(done(&killed) + 1);
        while done(&killed) < target
            && child.try_wait().unwrap().is_none()
            && start.elapsed() < full.mul_f64(10.0)
        {
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        let _ = Command::new("kill")
            .args([signal.to_string(), child.id().to_string()])
            .status();
        let status = child.wait().unwrap();
        assert!(
            !status.success() || k > 0,
            "the first run should have been interrupted"
        );
        // Whatever was killed, no output file is half-written: each is absent or parses.
        if let Ok(text) = std::fs::read_to_string(killed.join("outcome.json")) {
            serde_json::from_str::<serde_json::Value>(&text).expect("whole outcome.json");
        }
    }
    assert!(calibrate(&killed, true).status().unwrap().success());
    assert_eq!(outcome(&killed), expected);
    // No finished simulation was run twice: every ledger line has its own key.
    let ledger = std::fs::read_to_string(killed.join("ledger.jsonl")).unwrap();
    let keys: Vec<String> = ledger
        .lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .map(|j| j["key"].as_str().unwrap().to_string())
        .collect();
    let mut unique = keys.clone();
    unique.sort();
    unique.dedup();
    assert_eq!(keys.len(), unique.len(), "a simulation was redone");
    assert_eq!(
        std::fs::read_to_string(killed.join("history.csv")).unwrap(),
        std::fs::read_to_string(straight.join("history.csv")).unwrap()
    );
}

#[test]
fn a_curve_may_spring_back_after_its_peak_but_not_before() {
    let dir = std::env::temp_dir().join(format!("bpmcal-curve-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("c.csv");
    // The machine reading recovers 0.05 mm as the load falls after the peak.
    std::fs::write(
        &p,
        "displacement_mm,force_kn\n0,0\n0.5,10\n1.0,20\n0.95,8\n",
    )
    .unwrap();
    assert_eq!(bpmcal::io::curve::read_curve(&p).unwrap().len(), 4);
    // Before the peak it may fall back by up to 10 % of the displacement at the peak (a load
    // drop seen through a compliant machine), not more.
    std::fs::write(
        &p,
        "displacement_mm,force_kn\n0,0\n0.5,10\n0.45,9\n1.0,20\n",
    )
    .unwrap();
    assert_eq!(bpmcal::io::curve::read_curve(&p).unwrap().len(), 4);
    std::fs::write(
        &p,
        "displacement_mm,force_kn\n0,0\n0.5,10\n0.35,9\n1.0,20\n",
    )
    .unwrap();
    let e = bpmcal::io::curve::read_curve(&p).unwrap_err().to_string();
    assert!(
        e.contains("c.csv:4") && e.contains("before the peak"),
        "{e}"
    );
}
