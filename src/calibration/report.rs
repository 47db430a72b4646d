//! Calibration reports: the best config, history CSV, markdown summary, plots, LS-DYNA cards
//! and the public JSON object of `calibrate --json`.

use crate::calibration::Outcome;
use crate::error::Result;
use crate::io::keyword;
use crate::io::output::{self, write_atomic};
use crate::protocols::brazil::Measurements;
use serde_json::json;
use std::fmt::Write as _;
use std::path::Path;

/// The public JSON object of `calibrate --json`.
pub fn outcome_json(o: &Outcome) -> serde_json::Value {
    let p = |k: &str| {
        o.free
            .iter()
            .position(|f| f.key.name() == k)
            .map(|i| o.best.params[i])
            .unwrap_or_else(|| match k {
                "bond.pbn" => o.best_config.bond.pbn,
                "bond.pbn_s" => o.best_config.bond.pbn_s,
                "bond.pbs_s" => o.best_config.bond.pbs_s,
                "bond.sfa" => o.best_config.bond.sfa,
                _ => o.best_config.bond.maxgap,
            })
    };
    let v = &o.validation;
    json!({
        "dataset": o.dataset,
        "meets_targets": o.best.meets && v.meets_targets,
        "meets_targets_search": o.best.meets,
        "params": {"pbn": p("bond.pbn"), "pbn_s": p("bond.pbn_s"), "pbs_s": p("bond.pbs_s"), "sfa": p("bond.sfa"), "maxgap": p("bond.maxgap")},
        "tensile_strength_mpa": o.best.strength.0,
        "tensile_strength_mpa_sd": o.best.strength.1,
        "peak_displacement_mm": o.best.displacement.0,
        "peak_displacement_mm_sd": o.best.displacement.1,
        "failure_mode": o.best.mode.label(),
        "cost": o.best.cost,
        "evaluations": o.history.len(),
        "simulations": o.simulations,
        "replayed_simulations": o.replayed,
        "wall_s": o.wall_s,
        "stop_reason": o.stop,
        "targets": o.targets,
        "validation": {
            "seeds": v.seeds,
            "tensile_strength_mpa_mean": v.tensile_strength_mpa_mean,
            "tensile_strength_mpa_sd": v.tensile_strength_mpa_sd,
            "peak_displacement_mm_mean": v.peak_displacement_mm_mean,
            "peak_displacement_mm_sd": v.peak_displacement_mm_sd,
            "modes": v.runs.iter().map(|r| r.failure_mode.label()).collect::<Vec<_>>(),
            "meets_targets": v.meets_targets,
        },
        "in_band_sets": o.history.iter().filter(|e| e.meets).map(|e| &e.params).collect::<Vec<_>>(),
        "sensitivity": o.sensitivity,
    })
}

/// `history.csv`: one row per candidate.
pub fn history_csv(o: &Outcome) -> String {
    let mut s = String::from("evaluation,");
    for f in &o.free {
        let _ = write!(s, "{},", f.key.name());
    }
    s.push_str("tensile_strength_mpa,tensile_strength_sd,peak_displacement_mm,peak_displacement_sd,failure_mode,failed_runs,cost,meets_targets\n");
    for e in &o.history {
        let _ = write!(s, "{},", e.index);
        for v in &e.params {
            let _ = write!(s, "{v},");
        }
        let failed = e.runs.iter().filter(|r| r.error.is_some()).count();
        let _ = writeln!(
            s,
            "{:.4},{:.4},{:.4},{:.4},{},{},{:.6},{}",
            e.strength.0,
            e.strength.1,
            e.displacement.0,
            e.displacement.1,
            e.mode.label(),
            failed,
            e.cost,
            e.meets
        );
    }
    s
}

fn range(r: Option<[f64; 2]>) -> String {
    r.map_or("-".into(), |[a, b]| format!("{a}-{b}"))
}

/// `summary.md`.
pub fn summary_md(o: &Outcome) -> String {
    let v = &o.validation;
    let met = o.best.meets && v.meets_targets;
    let mut s = format!("# Calibration of {}\n\n", o.dataset);
    let _ = writeln!(s, "**{}** after {} candidates, {} simulations ({} replayed from the ledger), {:.0} s; stop: {:?}.\n",
        if met { "Targets met, also on held-out seeds" } else if o.best.meets { "Targets met on the search seeds but not on the held-out seeds" } else { "Targets not met" },
        o.history.len(), o.simulations, o.replayed, o.wall_s, o.stop);
    s.push_str("| target | lab | best (search seeds, mean ± sd) | held-out seeds (mean ± sd) |\n|---|---|---|---|\n");
    let _ = writeln!(
        s,
        "| tensile strength (MPa) | {} | {:.2} ± {:.2} | {:.2} ± {:.2} |",
        range(o.targets.tensile_strength_mpa),
        o.best.strength.0,
        o.best.strength.1,
        v.tensile_strength_mpa_mean,
        v.tensile_strength_mpa_sd
    );
    let _ = writeln!(
        s,
        "| displacement at peak (mm) | {} | {:.3} ± {:.3} | {:.3} ± {:.3} |",
        range(o.targets.peak_displacement_mm),
        o.best.displacement.0,
        o.best.displacement.1,
        v.peak_displacement_mm_mean,
        v.peak_displacement_mm_sd
    );
    let modes: Vec<&str> = v.runs.iter().map(|r| r.failure_mode.label()).collect();
    let _ = writeln!(
        s,
        "| failure mode | {} | {} | {} |\n",
        o.targets.failure_mode.map_or("-", |m| m.label()),
        o.best.mode.label(),
        modes.join(", ")
    );
    s.push_str("## Best parameters\n\n| field | value | bounds |\n|---|---|---|\n");
    for (f, p) in o.free.iter().zip(&o.best.params) {
        let _ = writeln!(
            s,
            "| {} (`{}`) | {:.4} | {} .. {} ({:?}) |",
            f.key.field(),
            f.key.name(),
            p,
            f.min,
            f.max,
            f.scale
        );
    }
    if !met {
        s.push_str("\n## What is not met, and why\n\n");
        for line in unmet(o) {
            let _ = writeln!(s, "- {line}");
        }
    }
    let inband: Vec<_> = o.history.iter().filter(|e| e.meets).collect();
    let _ = writeln!(
        s,
        "\n## In-band parameter sets met during the search ({})\n",
        inband.len()
    );
    if !inband.is_empty() {
        let _ = writeln!(
            s,
            "| # | {} | strength | displacement |",
            o.free
                .iter()
                .map(|f| f.key.field())
                .collect::<Vec<_>>()
                .join(" | ")
        );
        let _ = writeln!(s, "|---|{}---|---|", "---|".repeat(o.free.len()));
        for e in inband {
            let _ = writeln!(
                s,
                "| {} | {} | {:.2} | {:.3} |",
                e.index,
                e.params
                    .iter()
                    .map(|p| format!("{p:.4}"))
                    .collect::<Vec<_>>()
                    .join(" | "),
                e.strength.0,
                e.displacement.0
            );
        }
    }
    if let Some(sens) = &o.sensitivity {
        s.push_str("\n## Sensitivity (change of each target over the parameter's whole range, least squares over all candidates)\n\n| field | strength (MPa) | displacement (mm) | pinned down by the data |\n|---|---|---|---|\n");
        for x in sens {
            let _ = writeln!(
                s,
                "| {} | {:+.2} | {:+.3} | {} |",
                x.key,
                x.strength_mpa,
                x.displacement_mm,
                if x.unidentified {
                    "no (effect below seed spread)"
                } else {
                    "yes"
                }
            );
        }
        let _ = writeln!(s, "\n{} free parameters against {} scalar targets and a mode: at least {} combinations of them are left free by these data.",
            o.free.len(), [o.targets.tensile_strength_mpa.is_some(), o.targets.peak_displacement_mm.is_some()].iter().filter(|b| **b).count(),
            o.free.len().saturating_sub(2));
    }
    s
}

/// Plain statements of the targets the best set misses.
pub fn unmet(o: &Outcome) -> Vec<String> {
    let mut out = Vec::new();
    let e = &o.best;
    if let Some([lo, hi]) = o.targets.tensile_strength_mpa {
        if (e.strength.0 - 0.5 * (lo + hi)).abs() + e.strength.1 > 0.5 * (hi - lo) {
            out.push(format!("tensile strength {:.2} ± {:.2} MPa is not inside {lo}-{hi} MPa beyond the seed spread", e.strength.0, e.strength.1));
        }
    }
    if let Some([lo, hi]) = o.targets.peak_displacement_mm {
        if (e.displacement.0 - 0.5 * (lo + hi)).abs() + e.displacement.1 > 0.5 * (hi - lo) {
            out.push(format!("displacement at peak {:.3} ± {:.3} mm is not inside {lo}-{hi} mm beyond the seed spread", e.displacement.0, e.displacement.1));
        }
    }
    if let (Some([slo, _]), Some([_, dhi])) = (
        o.targets.tensile_strength_mpa,
        o.targets.peak_displacement_mm,
    ) {
        // Where the two ranges pull against each other, say what the search saw.
        let strong: Vec<f64> = o
            .history
            .iter()
            .filter(|c| c.strength.0 >= slo)
            .map(|c| c.displacement.0)
            .collect();
        let short: Vec<f64> = o
            .history
            .iter()
            .filter(|c| c.displacement.0 <= dhi)
            .map(|c| c.strength.0)
            .collect();
        if !strong.is_empty() && !short.is_empty() && strong.iter().all(|d| *d > dhi) {
            out.push(format!(
                "strength and displacement pull against each other with these free parameters: every candidate reaching {slo} MPa had its peak at {:.2} mm or more, and every candidate peaking by {dhi} mm reached at most {:.2} MPa (the loading branch is set mostly by the NORMK platen contact, which is not free here)",
                strong.iter().cloned().fold(f64::INFINITY, f64::min),
                short.iter().cloned().fold(0.0, f64::max)
            ));
        }
    }
    if let Some(m) = o.targets.failure_mode {
        let bad = e.runs.iter().filter(|r| r.failure_mode != m).count();
        if bad > 0 {
            out.push(format!(
                "{bad} of {} seeds failed in another mode than {}",
                e.runs.len(),
                m.label()
            ));
        }
    }
    for r in e.runs.iter().filter_map(|r| r.error.as_ref()) {
        out.push(format!("a run failed: {r}"));
    }
    let unfinished = e
        .runs
        .iter()
        .filter(|r| r.error.is_none() && !r.post_peak)
        .count();
    if unfinished > 0 {
        out.push(format!(
            "{unfinished} of {} seeds never passed their peak within the displacement limit",
            e.runs.len()
        ));
    }
    if !o.validation.meets_targets && e.meets {
        out.push("the held-out seeds fall outside a band the search seeds met: the packing noise is comparable to the band".into());
    }
    out
}

/// Writes every calibration output into `dir`; `best_run` is the best set rerun on its first seed.
pub fn write(dir: &Path, o: &Outcome, best_run: Option<&Measurements>) -> Result<()> {
    write_atomic(
        &dir.join("best.toml"),
        format!(
            "# bpmcal calibration of {}: best set (bpmcal simulate reproduces it)\n{}",
            o.dataset,
            o.best_config.to_toml()
        )
        .as_bytes(),
    )?;
    write_atomic(&dir.join("history.csv"), history_csv(o).as_bytes())?;
    write_atomic(&dir.join("summary.md"), summary_md(o).as_bytes())?;
    write_atomic(
        &dir.join("lsdyna.k"),
        keyword::cards(&o.best_config, 1).as_bytes(),
    )?;
    write_atomic(
        &dir.join("outcome.json"),
        serde_json::to_string_pretty(&outcome_json(o))
            .expect("json")
            .as_bytes(),
    )?;
    let conv: Vec<(f64, f64)> = {
        let mut best = f64::INFINITY;
        o.history
            .iter()
            .map(|e| {
                best = best.min(e.cost);
                (e.index as f64, best.max(1e-4).log10())
            })
            .collect()
    };
    let raw: Vec<(f64, f64)> = o
        .history
        .iter()
        .map(|e| (e.index as f64, e.cost.max(1e-4).log10()))
        .collect();
    output::xy_svg(
        &dir.join("convergence.svg"),
        "Calibration convergence",
        ("candidate", "log10 cost"),
        &[("best so far".into(), conv), ("candidate".into(), raw)],
        false,
    )?;
    if let Some(m) = best_run {
        let band = o
            .targets
            .tensile_strength_mpa
            .zip(o.targets.peak_displacement_mm);
        output::curves_svg(
            &dir.join("best_curve.svg"),
            &format!("{}: best set against the lab ranges", o.dataset),
            &[("best set, seed 1".into(), output::curve_points(m))],
            band,
        )?;
    }
    Ok(())
}
