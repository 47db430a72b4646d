//! Write the packed, bonded specimen as text for other DEM codes (packing.txt, bonds.txt)
//! and/or as a complete LS-DYNA deck (bpmcal.k, with the config beside it).

use super::*;

/// Arguments of `export`.
#[derive(clap::Args)]
pub struct Args {
    /// Simulation config (TOML), e.g. a calibration's best.toml.
    pub config: PathBuf,
    /// Packing seed (overrides the config's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Folder for packing.txt and bonds.txt.
    #[arg(long, required_unless_present = "lsdyna")]
    pub out: Option<PathBuf>,
    /// Folder for the LS-DYNA deck bpmcal.k and the config.toml it was written from.
    #[arg(long)]
    pub lsdyna: Option<PathBuf>,
}

/// Runs `export` with its arguments.
pub fn run(a: Args) -> Result<ExitCode> {
    export(&a.config, a.seed, a.out.as_deref(), a.lsdyna.as_deref())?;
    Ok(ExitCode::SUCCESS)
}

fn export(path: &Path, seed: Option<u64>, out: Option<&Path>, lsdyna: Option<&Path>) -> Result<()> {
    let (c, m) = load(path, seed)?;
    if let Some(out) = out {
        let (w, _) = brazil::specimen(&m)?;
        results::write_specimen_text(out, &w)?;
        println!(
            "{} particles, {} bonds, dt {:.4e} s: {}/packing.txt, bonds.txt",
            w.particles.len(),
            w.bonds.len(),
            w.dt,
            out.display()
        );
    }
    if let Some(dir) = lsdyna {
        std::fs::create_dir_all(dir).map_err(|e| bpmcal::Error::io(dir, e))?;
        output::write_atomic(&dir.join("bpmcal.k"), brazil::deck(&c)?.as_bytes())?;
        output::write_atomic(&dir.join("config.toml"), c.to_toml().as_bytes())?;
        println!("LS-DYNA deck (mm, ms, kg, kN): {}/bpmcal.k", dir.display());
    }
    Ok(())
}
