//! The library's layers: every `crate::` path in src/ points at its own layer or one below.

use std::path::{Path, PathBuf};

/// The layers, bottom first. `io` spans several: its files and curves serve every layer, its
/// lab datasets sit below the model, its configs (checked and turned into the model) above it,
/// and its keyword decks above those.
const LAYERS: &[&[&str]] = &[
    &["math", "error", "rng"],
    &["readings", "measure", "record", "io::files", "io::curve"],
    &["model", "io::lab"],
    &["io::config", "engine"],
    &["io::keyword"],
    &["protocols"],
    &["results"],
    &["paper", "checks", "bench", "calibration"],
    &["diagnose"],
];

/// The layer node of a path below `crate::` (or of a file below src/): its first name, or for
/// `io` its first two.
fn node(path: &str) -> String {
    let mut parts = path.split("::");
    let first = parts.next().unwrap_or_default();
    match (first, parts.next()) {
        ("io", Some(second)) => format!("io::{second}"),
        _ => first.to_string(),
    }
}

fn layer(node: &str) -> Option<usize> {
    LAYERS.iter().position(|l| l.contains(&node))
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let p = entry.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

/// Every `crate::a::b` in `code`, comments left out.
fn crate_paths(code: &str) -> Vec<String> {
    let mut found = Vec::new();
    for line in code.lines() {
        let line = line.split("//").next().unwrap_or_default();
        let mut rest = line;
        while let Some(i) = rest.find("crate::") {
            let tail = &rest[i + "crate::".len()..];
            let end = tail
                .find(|ch: char| !(ch.is_alphanumeric() || ch == '_' || ch == ':'))
                .unwrap_or(tail.len());
            found.push(tail[..end].trim_end_matches(':').to_string());
            rest = &tail[end..];
        }
    }
    found
}

/// The upward or sideways imports in the library's files, as "file: from -> to".
fn violations(src: &Path) -> Vec<String> {
    let mut files = Vec::new();
    rust_files(src, &mut files);
    let mut bad = Vec::new();
    for f in files {
        let rel = f.strip_prefix(src).unwrap().with_extension("");
        let rel = rel.to_string_lossy().replace('/', "::");
        // The binary (main.rs, commands/) and the roots that only list modules sit above every layer.
        if ["main", "lib", "io::mod"].contains(&rel.as_str()) || rel.starts_with("commands") {
            continue;
        }
        let from = node(&rel);
        let Some(from_layer) = layer(&from) else {
            bad.push(format!("{rel}: `{from}` is in no layer; add it to LAYERS"));
            continue;
        };
        for p in crate_paths(&std::fs::read_to_string(&f).unwrap()) {
            let to = node(&p);
            if to == from {
                continue;
            }
            match layer(&to) {
                Some(l) if l < from_layer => {}
                _ => bad.push(format!("{rel}: {from} -> {to}")),
            }
        }
    }
    bad.sort();
    bad.dedup();
    bad
}

#[test]
fn every_module_imports_only_from_layers_below_its_own() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let bad = violations(&src);
    assert!(
        bad.is_empty(),
        "imports against the layers:\n{}",
        bad.join("\n")
    );
}

#[test]
fn an_upward_import_is_caught() {
    let dir = std::env::temp_dir().join(format!("bpmcal-layers-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("model")).unwrap();
    std::fs::write(
        dir.join("model/mod.rs"),
        "use crate::io::config::Config; // a note on crate::diagnose\n",
    )
    .unwrap();
    std::fs::write(dir.join("math.rs"), "use crate::math::Real;\n").unwrap();
    assert_eq!(violations(&dir), ["model::mod: model -> io::config"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The report and its JSON read the verdicts `calibration::met` made once, with their
/// intervals (`Evaluation::judged`, `Validation::judged`): they recompute none.
#[test]
fn the_report_reads_the_verdicts_met_made_once() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("src/calibration/report");
    let mut files = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let code: String = std::fs::read_to_string(&path)
            .unwrap()
            .lines()
            .map(|l| l.split("//").next().unwrap_or_default())
            .collect();
        let calls: Vec<&str> = ["met::verdict", "met::interval", "met::judge", "objective::"]
            .into_iter()
            .filter(|c| code.contains(c))
            .collect();
        assert!(calls.is_empty(), "{path:?} recomputes through {calls:?}");
        files += 1;
    }
    assert!(files >= 2, "the report's files in {dir:?}");
}
