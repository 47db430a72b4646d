//! Write a synthetic lab dataset built by the simulator, with one hidden effect
//! (none, seating, compliance, coupling, heterogeneity, size, rate, ucs_bts_ratio).

use super::*;

/// Arguments of `synthesize`.
#[derive(clap::Args)]
pub struct Args {
    /// The hidden cause.
    pub cause: String,
    /// True model config (its diameter is the middle specimen's).
    #[arg(long)]
    pub config: PathBuf,
    /// Magnitude in [0, 1] of the cause's range (README, diagnose section).
    #[arg(long, default_value_t = 0.5)]
    pub magnitude: f64,
    /// Number of specimens (at least 3).
    #[arg(long, default_value_t = 6)]
    pub specimens: usize,
    /// Seed of the packings and the noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output dataset folder.
    #[arg(long)]
    pub out: PathBuf,
    /// Curves as a load-stroke machine records them: a pre-load of 15 % of the peak, 30-130
    /// points at irregular displacements, force noise of 0.5 % of the peak.
    #[arg(long)]
    pub real_like: bool,
}

/// Runs `synthesize` with its arguments.
pub fn run(a: Args) -> Result<ExitCode> {
    synthesize(
        &a.cause,
        &a.config,
        a.magnitude,
        a.specimens,
        a.seed,
        &a.out,
        a.real_like,
    )?;
    Ok(ExitCode::SUCCESS)
}

fn synthesize(
    cause: &str,
    config: &Path,
    magnitude: f64,
    specimens: usize,
    seed: u64,
    out: &Path,
    real_like: bool,
) -> Result<()> {
    use bpmcal::diagnose::synthetic::{self, Effect, Machine, Plan};
    if !(0.0..=1.0).contains(&magnitude) {
        return Err(bpmcal::Error::invalid(
            "--magnitude",
            format!("must be in [0, 1], got {magnitude}"),
        ));
    }
    let hidden = synthetic::parse_hidden(cause).ok_or_else(|| {
        let names: Vec<&str> = synthetic::hidden()
            .map(|c| c.map_or("none", bpmcal::diagnose::Cause::name))
            .collect();
        bpmcal::Error::invalid(
            "cause",
            format!("must be one of {}, got {cause:?}", names.join(", ")),
        )
    })?;
    let (base, m) = load(config, None)?;
    // The effect's scale: the true model's own peak on its first specimen seed.
    let (r, _) = brazil::run(&m, |_| {})?;
    let effect = Effect::at(
        hidden,
        magnitude,
        r.peak_force_kn(),
        r.peak_displacement_mm(),
    );
    let ds = synthetic::write(
        &Plan {
            base,
            effect,
            specimens,
            seed,
            machine: if real_like {
                Machine::REAL_LIKE
            } else {
                Machine::CLEAN
            },
        },
        out,
    )?;
    println!(
        "{}: {} specimens, hidden {:?}, in {}",
        ds.name,
        ds.specimens.len(),
        effect,
        out.display()
    );
    Ok(())
}
