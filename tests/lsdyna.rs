//! The LS-DYNA deck, checked by a real client: Ansys' keyword library `ansys-dyna-core`
//! (pinned in tests/lsdyna/requirements.txt), in a virtual environment this test makes under
//! the target folder. `tests/lsdyna/check_deck.py` says what it checks.

use std::path::{Path, PathBuf};
use std::process::Command;

fn run(cmd: &mut Command) -> String {
    let out = cmd.output().unwrap_or_else(|e| panic!("{cmd:?}: {e}"));
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "{cmd:?} failed:\n{text}");
    text
}

/// The venv's python, made once with the pinned library.
fn python() -> PathBuf {
    let venv = Path::new(env!("CARGO_TARGET_TMPDIR")).join("lsdyna-venv");
    let py = venv.join("bin").join("python");
    let req = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/lsdyna/requirements.txt");
    let stamp = venv.join("requirements.txt");
    let pinned = std::fs::read_to_string(&req).unwrap();
    if std::fs::read_to_string(&stamp).ok().as_deref() != Some(pinned.as_str()) {
        run(Command::new("python3")
            .args(["-m", "venv", "--clear"])
            .arg(&venv));
        run(Command::new(&py)
            .args(["-m", "pip", "install", "-q", "-r"])
            .arg(&req));
        std::fs::write(&stamp, pinned).unwrap();
    }
    py
}

#[test]
fn the_calibrated_granite_deck_loads_in_ansys_dyna_core_and_import_k_reads_its_decks() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("lsdyna-{}", std::process::id()));
    let bin = env!("CARGO_BIN_EXE_bpmcal");
    run(Command::new(bin)
        .arg("export")
        .arg(root.join("calibration/bench/granite_calibrated.toml"))
        .arg("--lsdyna")
        .arg(&dir));
    let out = run(Command::new(python())
        .arg(root.join("tests/lsdyna/check_deck.py"))
        .arg(bin)
        .arg(dir.join("bpmcal.k"))
        .arg(dir.join("config.toml"))
        .arg(&dir));
    assert!(out.contains("all checks passed"), "{out}");
    std::fs::remove_dir_all(&dir).ok();
}
