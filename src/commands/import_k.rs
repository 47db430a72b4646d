//! Read an LS-DYNA deck into a config: *DEFINE_DE_BOND, *CONTROL_DISCRETE_ELEMENT,
//! *DEFINE_DE_TO_SURFACE_COUPLING, the DES part's *MAT_ELASTIC and sphere radii; names the
//! keywords it ignores.

use super::*;

/// Arguments of `import-k`.
#[derive(clap::Args)]
pub struct Args {
    /// The deck (.k).
    pub deck: PathBuf,
    /// Config supplying everything the cards do not (default: trial 3).
    #[arg(long)]
    pub base: Option<PathBuf>,
}

/// Runs `import-k` with its arguments.
pub fn run(a: Args) -> Result<ExitCode> {
    import_k(&a.deck, a.base)?;
    Ok(ExitCode::SUCCESS)
}

fn import_k(deck: &Path, base: Option<PathBuf>) -> Result<()> {
    let base = match &base {
        Some(p) => Config::load(p)?,
        None => bpmcal::calibration::job::trial3()?,
    };
    let k = bpmcal::io::keyword::read(deck, &base)?;
    for r in &k.read {
        eprintln!("read {r}");
    }
    for (kw, n) in &k.ignored {
        eprintln!("ignored {kw} ({n}x): bpmcal takes nothing from it");
    }
    print!("{}", k.config.to_toml());
    Ok(())
}
