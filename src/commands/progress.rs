//! Progress on the terminal, in one place: bars over simulations and platen travel, and the
//! calibration's live line and candidate log.

use super::*;
use bpmcal::measure::Measure;
use indicatif::{ProgressBar, ProgressStyle};

pub fn bar(len: u64, what: &str) -> ProgressBar {
    let pb = ProgressBar::new(len);
    pb.set_style(
        ProgressStyle::with_template(&format!(
            "{what} {{bar:40}} {{pos}}/{{len}} {{msg}} [{{elapsed}}<{{eta}}]"
        ))
        .expect("template")
        .progress_chars("=> "),
    );
    pb
}
/// Runs one test of `m` (`brazil::run` or `ucs::run`) with a progress bar of its platen travel.
pub fn with_bar<T>(
    m: &Model,
    label: &str,
    run: impl FnOnce(&Model, &mut dyn FnMut(brazil::Progress)) -> Result<T>,
) -> Result<T> {
    let pb = bar(
        (m.loading.max_displacement * 1e6) as u64,
        &format!("{label} travel um"),
    );
    let r = run(m, &mut |p| {
        pb.set_position((p.displacement * 1e6) as u64);
        pb.set_message(format!(
            "F {:.2} kN, peak {:.2} kN",
            p.force / 1e3,
            p.peak / 1e3
        ));
    });
    pb.finish_and_clear();
    r
}
/// Runs `job` on every config, in parallel, with one progress bar over them all.
pub fn run_all<'a, T: Send>(
    configs: impl Iterator<Item = &'a Config>,
    what: &str,
    job: impl Fn(&Config) -> T + Sync,
) -> Vec<T> {
    use rayon::prelude::*;
    let configs: Vec<&Config> = configs.collect();
    let pb = bar(configs.len() as u64, what);
    let results = configs
        .par_iter()
        .map(|c| {
            let r = job(c);
            pb.inc(1);
            r
        })
        .collect();
    pb.finish_and_clear();
    results
}
/// One line per candidate for the log: its targeted measures, mode and cost.
pub fn candidate_line(e: &bpmcal::calibration::Evaluation) -> String {
    let values: Vec<String> = e
        .stats
        .iter()
        .filter(|(m, _)| e.judged.iter().any(|j| j.measure == **m))
        .map(|(m, (x, _))| match m {
            // A modulus that is not E: named.
            Measure::RampModulus => format!("ramp k/t {}", m.show(*x)),
            Measure::RampPeakDisplacement => format!("u_ramp {}", m.show(*x)),
            _ => m.show(*x),
        })
        .collect();
    format!(
        "candidate {:>3}: {}, {:<16} cost {:.3} ({} seeds{})",
        e.index,
        values.join(", "),
        e.mode.label(),
        e.cost,
        e.runs.len(),
        if e.meets { ", met" } else { "" }
    )
}
/// What the calibration's progress line shows.
struct Live {
    best: f64,
    meet: usize,
    /// Platen travel of each simulation in flight [mm].
    travel: std::collections::BTreeMap<u64, f64>,
}

impl Live {
    /// At most about 50 columns: best cost, sets meeting the targets, runs in flight.
    fn line(&self) -> String {
        let mut s = if self.best.is_finite() {
            format!("best {:.3}, {} meet", self.best, self.meet)
        } else {
            "first candidate".to_string()
        };
        if !self.travel.is_empty() {
            let t: Vec<String> = self
                .travel
                .values()
                .take(4)
                .map(|x| format!("{x:.2}"))
                .collect();
            s.push_str(&format!("; running at {} mm", t.join(", ")));
        }
        s
    }
}

/// The calibration's bar over its simulation budget, with the live line, and the hooks that
/// drive it: each run's platen travel, and one log line per candidate.
pub fn calibration(budget: u64) -> (ProgressBar, bpmcal::calibration::job::Hooks) {
    use bpmcal::calibration::{Evaluation, Watch};
    let pb = ProgressBar::new(budget);
    pb.set_style(
        ProgressStyle::with_template("{elapsed:>4} {bar:20} {pos}/{len} runs {msg}")
            .expect("template")
            .progress_chars("=> "),
    );
    pb.enable_steady_tick(std::time::Duration::from_millis(250));
    let state = Arc::new(Mutex::new(Live {
        best: f64::INFINITY,
        meet: 0,
        travel: std::collections::BTreeMap::new(),
    }));
    let (pb_run, state_run) = (pb.clone(), state.clone());
    let watch: Watch = Arc::new(move |id, travel| {
        let mut s = state_run.lock().expect("progress");
        match travel {
            Some(mm) => {
                s.travel.insert(id, mm);
            }
            None => {
                s.travel.remove(&id);
                pb_run.inc(1);
            }
        };
        pb_run.set_message(s.line());
    });
    let (pb_eval, state_eval) = (pb.clone(), state);
    let on_eval = Arc::new(move |e: &Evaluation| {
        let mut s = state_eval.lock().expect("progress");
        s.best = s.best.min(e.cost);
        s.meet += e.meets as usize;
        let line = candidate_line(e);
        // Without a terminal the bar is hidden; the candidate lines still go to the log.
        if pb_eval.is_hidden() {
            eprintln!("{line}");
        } else {
            pb_eval.println(line);
        }
        pb_eval.set_message(s.line());
    });
    (pb, bpmcal::calibration::job::Hooks { watch, on_eval })
}

/// A spinner for work of unknown length.
pub fn spinner(message: String) -> ProgressBar {
    let s = ProgressBar::new_spinner().with_message(message);
    s.enable_steady_tick(std::time::Duration::from_millis(200));
    s
}
