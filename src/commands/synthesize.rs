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
    /// Curves as a load-stroke machine records them: a pre-load of 15 % of the peak, 80-250
    /// points at irregular displacements, force noise of 0.5 % of the peak, two small drops
    /// before the peak.
    #[arg(long)]
    pub real_like: bool,
    /// These specimens' records travel at a held pre-load (10-25 % of the peak) for 0.3-1.2 mm
    /// before their ramp: a seating, beside whatever CAUSE hides. By number, e.g. `1,2,4`.
    #[arg(long, value_delimiter = ',')]
    pub plateau: Vec<usize>,
    /// This specimen's record is zeroed late: its displacement at peak reads 0.02-0.05 mm.
    #[arg(long)]
    pub late_zero: Option<usize>,
    /// Stroke only, as a lab without gauges gives it: no [material] (E, ν, UCS), one diameter
    /// (the config's) and one loading rate.
    #[arg(long)]
    pub stroke_only: bool,
    /// Hide the effect in these specimens only, by number (1 is s1), e.g. `--only 2,5`.
    #[arg(long, value_delimiter = ',')]
    pub only: Option<Vec<usize>>,
}

/// Runs `synthesize` with its arguments.
pub fn run(a: Args) -> Result<ExitCode> {
    synthesize(&a)?;
    Ok(ExitCode::SUCCESS)
}

fn synthesize(a: &Args) -> Result<()> {
    use bpmcal::diagnose::synthetic::{self, Effect, Machine, Plan};
    let (cause, magnitude, out) = (a.cause.as_str(), a.magnitude, a.out.as_path());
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
    let index = |flag: &str, k: &[usize]| -> Result<Vec<usize>> {
        k.iter()
            .map(|&n| match n {
                1.. if n <= a.specimens => Ok(n - 1),
                _ => Err(bpmcal::Error::invalid(
                    flag,
                    format!("specimens are numbered 1 to {}, got {n}", a.specimens),
                )),
            })
            .collect()
    };
    let carriers = a.only.as_ref().map(|k| index("--only", k)).transpose()?;
    let records = synthetic::Records {
        plateaus: index("--plateau", &a.plateau)?,
        late_zero: index("--late-zero", a.late_zero.as_slice())?
            .first()
            .copied(),
        stroke_only: a.stroke_only,
    };
    let (base, m) = load(&a.config, None)?;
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
            specimens: a.specimens,
            seed: a.seed,
            machine: if a.real_like {
                Machine::REAL_LIKE
            } else {
                Machine::CLEAN
            },
            carriers,
            records,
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
