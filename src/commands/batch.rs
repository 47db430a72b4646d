//! Calibrate every dataset folder under LAB_ROOT (each with its campaign
//! CAMPAIGNS/<folder>.toml, or the default), or merge shard outputs; summary in
//! batch.{json,csv,md}. Exit 0: all targets met; 1: some not met or a regression; 2: error.

use super::*;

/// Arguments of `batch`.
#[derive(clap::Args)]
pub struct Args {
    /// Folder of dataset folders (each with dataset.toml).
    #[arg(required_unless_present = "merge")]
    pub lab_root: Option<PathBuf>,
    /// Folder of the campaigns paired by name: CAMPAIGNS/<dataset folder>.toml.
    #[arg(long, default_value = "calibration")]
    pub campaigns: PathBuf,
    /// Run only shard K of N (e.g. 2/4): a dataset's shard is a hash of its folder name.
    #[arg(long)]
    pub shard: Option<String>,
    /// Merge the batch.json of these shard output folders instead of calibrating.
    #[arg(long, num_args = 1.., conflicts_with = "lab_root")]
    pub merge: Vec<PathBuf>,
    /// Output folder (default: out/batch); each dataset's outputs in OUT/<folder>/.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// A stored batch.json: fail (exit 1) when a status, parameter or measure moved.
    #[arg(long)]
    pub baseline: Option<PathBuf>,
    /// Relative change of a parameter or measure allowed against the baseline.
    #[arg(long, default_value_t = 0.02)]
    pub tolerance: f64,
    /// Continue interrupted calibrations from their ledgers.
    #[arg(long)]
    pub resume: bool,
    /// Print the summary as one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Runs `batch` with its arguments.
pub fn run(a: Args) -> Result<ExitCode> {
    batch(
        a.lab_root.as_deref(),
        &a.campaigns,
        a.shard.as_deref(),
        &a.merge,
        a.out,
        a.baseline.as_deref(),
        a.tolerance,
        a.resume,
        a.json,
    )
    .map(ExitCode::from)
}

#[allow(clippy::too_many_arguments)]
fn batch(
    root: Option<&Path>,
    campaigns: &Path,
    shard: Option<&str>,
    merge: &[PathBuf],
    out: Option<PathBuf>,
    baseline: Option<&Path>,
    tolerance: f64,
    resume: bool,
    json: bool,
) -> Result<u8> {
    use bpmcal::calibration::{batch, job::Hooks};
    if !(tolerance.is_finite() && tolerance >= 0.0) {
        return Err(bpmcal::Error::invalid(
            "--tolerance",
            format!("must be a relative change >= 0, got {tolerance}"),
        ));
    }
    let dir = out.unwrap_or_else(|| PathBuf::from("out/batch"));
    let summary = if merge.is_empty() {
        let root = root.expect("clap requires LAB_ROOT without --merge");
        let shard = shard.map_or(Ok(batch::Shard::ALL), batch::Shard::parse)?;
        let entries = batch::discover(root, campaigns)?;
        let mine = entries.iter().filter(|e| shard.holds(&e.name)).count();
        eprintln!(
            "batch {}: shard {shard}, {mine} of {} datasets",
            root.display(),
            entries.len()
        );
        let hooks = |name: &str| {
            let name = name.to_string();
            eprintln!("{name}: calibrating");
            Hooks {
                watch: Arc::new(|_, _| {}),
                on_eval: Arc::new(move |e: &bpmcal::calibration::Evaluation| {
                    eprintln!("{name}: {}", candidate_line(e))
                }),
            }
        };
        let done = |r: &batch::Row| {
            eprintln!(
                "{}: {:?} after {} simulations, {:.0} s{}",
                r.dataset,
                r.status,
                r.simulations,
                r.wall_s,
                r.error.as_ref().map_or(String::new(), |e| format!(": {e}"))
            )
        };
        batch::run(&entries, shard, &dir, resume, &hooks, &done)
    } else {
        if shard.is_some() {
            return Err(bpmcal::Error::invalid(
                "--shard",
                "cannot be given with --merge (a merge covers every shard)",
            ));
        }
        let parts = merge
            .iter()
            .map(|d| Ok((d.clone(), batch::read(&batch::summary_path(d))?)))
            .collect::<Result<Vec<_>>>()?;
        batch::merge(&parts)?
    };
    let regressions = match baseline {
        Some(b) => Some(batch::compare(&summary, &batch::read(b)?, tolerance)),
        None => None,
    };
    batch::write(&dir, &summary, regressions.as_deref())?;
    if json {
        println!(
            "{}",
            serde_json::json!({ "summary": summary, "regressions": regressions })
        );
    } else {
        println!("{}", batch::markdown(&summary, regressions.as_deref()));
        println!("outputs in {}", dir.display());
    }
    Ok(batch::exit_code(
        &summary,
        regressions.as_deref().unwrap_or(&[]),
    ))
}
