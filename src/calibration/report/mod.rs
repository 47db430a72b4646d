//! Calibration reports: the best config, history CSV, markdown summary, plots, LS-DYNA cards
//! and the public JSON object of `calibrate --json`.

use crate::calibration::free::coords;
use crate::calibration::{Acquisition, Key, Outcome, Strategy};
use crate::error::Result;
use crate::io::files::{self, write_atomic, write_json_atomic};
use crate::io::lab::Source;
use crate::measure::Measure;
use crate::protocols::brazil::Measurements;
use serde_json::json;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

mod unmet;
pub use unmet::unmet;

/// The measures a calibration's runs report: those of every test its targets need, the
/// ramp's only where they are targets (a dataset of records).
fn measured(o: &Outcome) -> Vec<Measure> {
    let tests = o.targets.tests();
    Measure::ALL
        .into_iter()
        .filter(|m| tests.contains(&m.test()))
        .filter(|&m| {
            let ramp = [Measure::RampModulus, Measure::RampPeakDisplacement];
            !ramp.contains(&m) || o.targets.get(m).is_some()
        })
        .collect()
}

/// Which free parameter carries the records' ramp, where it is a target and no E is: PBN (the
/// rock's bonds) or SFP (the platen contacts in series), both stiffening it alike.
fn ramp_carrier(o: &Outcome) -> Option<String> {
    o.targets.get(Measure::RampModulus)?;
    if o.targets.get(Measure::YoungsModulus).is_some() || o.tie.is_some() {
        return None;
    }
    let free = |k: Key| o.free.iter().any(|f| f.key == k);
    Some(match (free(Key::Pbn), free(Key::Sfp)) {
        (true, true) => "The records' ramp is carried by PBN and SFP together: without an E, a stiffer bond network and stiffer platen contacts steepen it alike, and these data cannot tell them apart.".into(),
        (true, false) => "The records' ramp is carried by PBN (SFP held at the template's): without an E, a stiffer platen contact (SFP) would steepen it alike.".into(),
        (false, true) => "The records' ramp is carried by SFP (PBN held at the template's): without an E, a stiffer bond network (PBN) would steepen it alike.".into(),
        (false, false) => "The records' ramp is a target, but neither PBN nor SFP is free: nothing in this campaign can move it.".into(),
    })
}

/// A range bound at 4 significant digits, as a lab writes it (8.71, 0.95, 16.07), without the
/// float noise of a computed tolerance or a band made from seed means.
fn short(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let scale = 10f64.powi(3 - x.abs().log10().floor() as i32);
    format!("{}", (x * scale).round() / scale)
}

/// The public JSON object of `calibrate --json`: each measure's mean and sd under its name
/// (`tensile_strength_mpa`, `tensile_strength_mpa_sd`, ...), on the search and held-out seeds.
pub fn outcome_json(o: &Outcome) -> serde_json::Value {
    let p = |k: Key| {
        o.free
            .iter()
            .position(|f| f.key == k)
            .map_or_else(|| k.get(&o.best_config), |i| o.best.params[i])
    };
    let v = &o.validation;
    let mut j = json!({
        "dataset": o.dataset,
        "meets_targets": o.meets(),
        "meets_targets_search": o.best.meets,
        "params": {"pbn": p(Key::Pbn), "pbn_s": p(Key::PbnS), "pbs_s": p(Key::PbsS), "sfa": p(Key::Sfa), "maxgap": p(Key::Maxgap), "sfp": p(Key::Sfp), "compliance_mm_per_kn": p(Key::Compliance)},
        "compression": o.compression.as_ref().map(|r| r.values.iter().map(|(m, x)| (m.name(), *x)).collect::<BTreeMap<_, _>>()),
        "lab_scatter": o.lab_scatter,
        "design_points": o.screened.len(),
        "pbn_from_e": o.tie,
        "failure_mode": o.best.mode.label(),
        "cost": o.best.cost,
        "evaluations": o.history.len(),
        "simulations": o.simulations,
        "replayed_simulations": o.replayed,
        "ahead_unused_simulations": o.ahead,
        "wall_s": o.wall_s,
        "phases_s": o.phases,
        "stop_reason": o.stop,
        "strategy": o.strategy,
        "acquisition": o.acquisition,
        "region": o.region.as_ref().map(|r| json!({"ranked": r.ranked, "inside": r.inside, "best_p": r.best_p, "names": r.names, "accepted": r.accepted.len(), "spread_5_50_95": r.spread_or_none(), "axes": r.axes()})),
        "targets": o.targets,
        "informative": o.informative.iter().map(|(m, x)| (m.name(), *x)).collect::<BTreeMap<_, _>>(),
        "validation": {
            "seeds": v.seeds,
            "modes": v.runs.iter().map(|r| r.failure_mode.label()).collect::<Vec<_>>(),
            "meets_targets": v.meets_targets,
            "judged": v.judged,
        },
        "judged": o.best.judged,
        "in_band_sets": o.history.iter().filter(|e| e.meets).map(|e| &e.params).collect::<Vec<_>>(),
        "sensitivity": o.sensitivity,
    });
    for m in measured(o) {
        let (b, h) = (o.best.stat(m), v.stat(m));
        j[m.name()] = json!(b.0);
        j[format!("{}_sd", m.name())] = json!(b.1);
        j["validation"][format!("{}_mean", m.name())] = json!(h.0);
        j["validation"][format!("{}_sd", m.name())] = json!(h.1);
    }
    j
}

/// `history.csv`: one row per candidate.
pub fn history_csv(o: &Outcome) -> String {
    let mut s = String::from("evaluation,");
    for f in &o.free {
        let _ = write!(s, "{},", f.key.name());
    }
    for m in measured(o) {
        let _ = write!(s, "{0},{0}_sd,", m.name());
    }
    s.push_str("failure_mode,failed_runs,cost,meets_targets\n");
    let measured = measured(o);
    for e in &o.history {
        let _ = write!(s, "{},", e.index);
        for v in &e.params {
            let _ = write!(s, "{v},");
        }
        for &m in &measured {
            let (x, sd) = e.stat(m);
            let _ = write!(s, "{x:.4},{sd:.4},");
        }
        let failed = e.runs.iter().filter(|r| r.error.is_some()).count();
        let _ = writeln!(s, "{},{},{:.6},{}", e.mode.label(), failed, e.cost, e.meets);
    }
    s
}

/// Where the wall time went, and the simulations' time on one core.
fn phases_md(o: &Outcome) -> String {
    let p = &o.phases;
    let tie = if o.tie.is_some() {
        format!(
            "{:.0} s for PBN's tie to E (the template's compression test), ",
            p.tie_s
        )
    } else {
        String::new()
    };
    format!("Wall time: {tie}{:.0} s for the search (its held-out runs and region included), {:.0} s after it (the best set's compression test, and its held-out runs if still due); the simulations run took {:.0} s of one core.\n\n",
        p.search_s, p.after_s, p.run_s)
}

/// `summary.md`.
pub fn summary_md(o: &Outcome) -> String {
    let v = &o.validation;
    let met = o.meets();
    let mut s = format!("# Calibration of {}\n\n", o.dataset);
    let ahead = match o.ahead {
        0 => String::new(),
        n => format!("; {n} more run ahead on an idle thread and not needed"),
    };
    let _ = writeln!(s, "**{}** after {} candidates, {} simulations ({} replayed from the ledger{ahead}), {:.0} s; stop: {:?}.\n",
        if met { "Targets met, also on held-out seeds" } else if o.best.meets { "Targets met on the search seeds but not on the held-out seeds" } else { "Targets not met" },
        o.history.len(), o.simulations, o.replayed, o.wall_s, o.stop);
    s.push_str(&phases_md(o));
    let _ = writeln!(s, "Met means: for each range, the 90 % interval of the seed mean, mean ± t(0.95, n - 1) sd / sqrt(n), lies inside the band, on the candidate's {} seeds and on the {} held-out seeds; the target mode is seen on more seeds than any other mode (a tie does not meet). The seed sd is the model's scatter from one specimen to the next, set beside the lab's below.\n",
        o.best.runs.len(), v.seeds.len());
    s.push_str(&targets_md(o));
    s.push_str(&parameters_md(o));
    if !met {
        s.push_str("\n## What is not met, and why\n\n");
        for line in unmet(o) {
            let _ = writeln!(s, "- {line}");
        }
    }
    s.push_str(&in_band_md(o));
    if let Some(r) = &o.region {
        s.push('\n');
        s.push_str(&r.markdown());
    }
    if let Some(sens) = &o.sensitivity {
        s.push_str(&sensitivity_md(o, sens));
    }
    s
}

/// The targets' table: lab, best on its seeds, held out, and the scatter beside the lab's; the
/// mode; the informative lab values.
fn targets_md(o: &Outcome) -> String {
    let v = &o.validation;
    let mut s = String::new();
    s.push_str("| target | lab | best (its seeds: mean ± sd, 90 % interval) | held-out seeds (mean ± sd, 90 % interval) | seed sd / lab sd |\n|---|---|---|---|---|\n");
    for (t, (jb, jh)) in o
        .targets
        .ranges
        .iter()
        .zip(o.best.judged.iter().zip(&v.judged))
    {
        let m = t.measure;
        let ((b, bs), (h, hs)) = (o.best.stat(m), v.stat(m));
        let d = m.digits();
        let ((ba, bb), (ha, hb)) = (jb.interval, jh.interval);
        let ratio = o
            .lab_scatter
            .iter()
            .find(|x| x.measure == m)
            .map_or("-".to_string(), |x| {
                format!("{:.2} (lab sd {:.d$}, {})", hs / x.sd, x.sd, x.from)
            });
        let unit = if m.unit().is_empty() {
            String::new()
        } else {
            format!(" ({})", m.unit())
        };
        let from = match t.source {
            Source::Targets => "",
            Source::Material => " (material ± tolerance)",
            Source::Specimens => " (specimen range)",
        };
        let _ = writeln!(
            s,
            "| {}{unit} | {}-{}{from} | {b:.d$} ± {bs:.d$}, {ba:.d$}-{bb:.d$} | {h:.d$} ± {hs:.d$}, {ha:.d$}-{hb:.d$} | {ratio} |",
            m.label(),
            short(t.range[0]),
            short(t.range[1])
        );
    }
    let modes: Vec<&str> = v.runs.iter().map(|r| r.failure_mode.label()).collect();
    let _ = writeln!(
        s,
        "| failure mode | {} | {} | {} | |\n",
        o.targets.failure_mode.map_or("-", |m| m.label()),
        o.best.mode.label(),
        modes.join(", ")
    );
    if !o.informative.is_empty() {
        s.push_str("Informative lab values (not targets; name them in `[material] targets` to calibrate to them):\n\n");
        for (m, x) in &o.informative {
            let tested = o.compression.as_ref().and_then(|r| r.get(*m));
            let model = match (o.best.stats.get(m), tested) {
                (Some((b, _)), _) => format!("model {}", m.show(*b)),
                (None, Some(b)) => format!(
                    "model {} (compression test of the best set, first search seed), {:+.0} %",
                    m.show(b),
                    100.0 * (b / x - 1.0)
                ),
                (None, None) => "not simulated".to_string(),
            };
            let _ = writeln!(s, "- {}: lab {}; {model}", m.label(), m.show(*x));
        }
        s.push('\n');
    }
    if let Some(line) = poisson_bound(o) {
        let _ = writeln!(s, "{line}\n");
    }
    s
}

/// Where the lab gives ν: the bond network's affine estimate of it at the best set's PBS
/// ([`crate::protocols::ucs::affine_poisson`]) against the lab's. A lab ν above it asks for a smaller PBS, one
/// at 1/4 or above for more than the affine network gives at any PBS (its non-affine
/// relaxation may add some).
fn poisson_bound(o: &Outcome) -> Option<String> {
    let lab = o
        .targets
        .get(Measure::PoissonRatio)
        .map(|t| t.centre())
        .or_else(|| {
            o.informative
                .iter()
                .find(|(m, _)| *m == Measure::PoissonRatio)
                .map(|x| x.1)
        })?;
    let a = o.best_config.bond.pbs;
    let bound = crate::protocols::ucs::affine_poisson(a);
    let reach = if lab >= 0.25 {
        "at or above the most the affine estimate reaches; a network that relaxes non-affinely can go above its estimate at a small PBS, so only runs tell"
    } else if lab > bound {
        "above it: a smaller PBS raises it (free `bond.pbs`)"
    } else {
        "below it: a larger PBS lowers it"
    };
    Some(format!(
        "Poisson's ratio: the bond network's affine estimate (1 − PBS) / (4 + PBS) is {bound:.3} at PBS {a:.3}, and at most 0.250 as PBS → 0; the lab's {lab:.3} is {reach}."
    ))
}

/// The best parameters with their bounds, what carries the ramp, PBN's tie to E, the search.
fn parameters_md(o: &Outcome) -> String {
    let mut s = String::new();
    s.push_str("## Best parameters\n\n| field | value | bounds | of |\n|---|---|---|---|\n");
    for (f, p) in o.free.iter().zip(&o.best.params) {
        let _ = writeln!(
            s,
            "| {} (`{}`) | {:.4} | {} .. {} ({:?}) | {} |",
            f.key.field(),
            f.key.name(),
            p,
            f.min,
            f.max,
            f.scale,
            if f.key.test_system() {
                "the test system"
            } else {
                "the rock's bonds"
            }
        );
    }
    if let Some(w) = ramp_carrier(o) {
        let _ = writeln!(s, "\n{w}");
    }
    if let Some(t) = &o.tie {
        let _ = writeln!(s, "\nPBN is held to the lab's E {:.2} GPa (not searched): each candidate's PBN is scaled until its bond network's affine modulus, times {:.3} (the template's compression test on seed {}, {:.2} GPa, over its affine modulus {:.2} GPa), is the lab's E; the best set's PBN is {:.3} GPa.",
            t.lab_gpa, t.template_gpa / t.template_affine_gpa, t.seed, t.template_gpa, t.template_affine_gpa, o.best_config.bond.pbn);
        if let Some(e) = (o.compression.as_ref()).and_then(|r| r.get(Measure::YoungsModulus)) {
            let _ = writeln!(s, "The best set's own compression test gives E {e:.2} GPa, {:+.1} % from the lab's: the ratio is the template's network's, and a network unlike it (another MAXGAP or SFA) relaxes otherwise; with E among `[material] targets` the search holds E itself, on the held-out seeds.",
                100.0 * (e / t.lab_gpa - 1.0));
        }
    }
    let _ = match o.strategy {
        Strategy::Steps => writeln!(s, "\nThe search: {} screenings on the first search seed (a Latin hypercube over the bounds and the template, then the best {} of them again with their strengths scaled to the target strength), then {} candidates.",
            o.screened.len(), super::search::RESCREENED, o.history.len()),
        Strategy::Surrogate => writeln!(s, "\nThe search: {} screenings on the first search seed (a Latin hypercube over the bounds and the template), the template on every search seed (candidate 0), then {} each placed where a Gaussian-process surrogate of every target, refitted on every run so far (each less its seed's own effect), gives the met rule its highest probability{}; a candidate met on its seeds went on to the held-out seeds where that surrogate gave it a probability of {} or more (at the stall, the best one regardless).",
            o.screened.len(), match o.history.len().saturating_sub(1) { 1 => "1 candidate".to_string(), n => format!("{n} candidates") },
            if o.acquisition == Some(Acquisition::Optimistic) { " with each target's prediction first moved one of its own standard deviations toward the target (the optimistic acquisition)" } else { "" },
            crate::calibration::region::ACCEPT),
    };
    s
}

/// The targets' labels or values of `f`, joined as table cells.
fn cells(o: &Outcome, f: &dyn Fn(Measure) -> String) -> String {
    o.targets
        .ranges
        .iter()
        .map(|t| f(t.measure))
        .collect::<Vec<_>>()
        .join(" | ")
}

/// The in-band parameter sets met during the search.
fn in_band_md(o: &Outcome) -> String {
    let mut s = String::new();
    let targeted = o.targets.ranges.len();
    let names = |f: &dyn Fn(Measure) -> String| cells(o, f);
    let inband: Vec<_> = o.history.iter().filter(|e| e.meets).collect();
    let _ = writeln!(
        s,
        "\n## In-band parameter sets met during the search ({})\n",
        inband.len()
    );
    if !inband.is_empty() {
        let _ = writeln!(
            s,
            "| # | {} | {} |",
            o.free
                .iter()
                .map(|f| f.key.field())
                .collect::<Vec<_>>()
                .join(" | "),
            names(&|m| m.label().to_string())
        );
        let _ = writeln!(
            s,
            "|---|{}{}",
            "---|".repeat(o.free.len()),
            "---|".repeat(targeted)
        );
        for e in inband {
            let _ = writeln!(
                s,
                "| {} | {} | {} |",
                e.index,
                e.params
                    .iter()
                    .map(|p| format!("{p:.4}"))
                    .collect::<Vec<_>>()
                    .join(" | "),
                names(&|m| format!("{:.*}", m.digits(), e.stat(m).0))
            );
        }
    }
    s
}

/// The sensitivity of each target to each free parameter, what carries each, and how many
/// combinations the data leave free.
fn sensitivity_md(o: &Outcome, sens: &[crate::calibration::Sensitivity]) -> String {
    let mut s = String::new();
    let targeted: Vec<Measure> = o.targets.ranges.iter().map(|t| t.measure).collect();
    let names = |f: &dyn Fn(Measure) -> String| cells(o, f);
    let _ = writeln!(
        s,
        "\n## Sensitivity (change of each target over the parameter's whole range, least squares over all candidates)\n\n| field | {} | pinned down by the data |\n|---|{}---|",
        names(&|m| if m.unit().is_empty() { m.label().to_string() } else { format!("{} ({})", m.label(), m.unit()) }),
        "---|".repeat(targeted.len())
    );
    for x in sens {
        let _ = writeln!(
            s,
            "| {} | {} | {} |",
            x.key,
            names(&|m| format!(
                "{:+.*}",
                m.digits(),
                x.effects.get(&m).copied().unwrap_or(0.0)
            )),
            if x.unidentified {
                "no (effect below seed spread)"
            } else {
                "yes"
            }
        );
    }
    let carriers: Vec<String> = targeted
        .iter()
        .filter_map(|&m| {
            let k = sens.iter().max_by(|a, b| {
                let e = |x: &crate::calibration::Sensitivity| {
                    x.effects.get(&m).map_or(0.0, |v| v.abs())
                };
                e(a).total_cmp(&e(b))
            })?;
            Some(format!("{} by {}", m.label(), k.key))
        })
        .collect();
    let _ = writeln!(
        s,
        "\nCarried most (largest change over its range): {}.",
        carriers.join("; ")
    );
    let _ = writeln!(s, "\n{} free parameters against {} scalar targets and a mode: at least {} combinations of them are left free by these data.",
        o.free.len(), targeted.len(), o.free.len().saturating_sub(targeted.len()));
    s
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
        crate::protocols::brazil::deck(&o.best_config)?.as_bytes(),
    )?;
    write_json_atomic(&dir.join("outcome.json"), &outcome_json(o))?;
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
    files::xy_svg(
        &dir.join("convergence.svg"),
        "Calibration convergence",
        ("candidate", "log10 cost"),
        &[("best so far".into(), conv), ("candidate".into(), raw)],
        false,
    )?;
    if let Some(r) = &o.region {
        write_atomic(&dir.join("region.csv"), r.csv().as_bytes())?;
        r.svg(&dir.join("region.svg"), &coords(&o.free, &o.best.params))?;
    }
    if let Some(m) = best_run {
        let band = o
            .targets
            .range(Measure::TensileStrength)
            .zip(o.targets.range(Measure::PeakDisplacement));
        files::curves_svg(
            &dir.join("best_curve.svg"),
            &format!("{}: best set against the lab ranges", o.dataset),
            &[(
                "best set, seed 1".into(),
                crate::results::brazil::curve_points(m),
            )],
            band,
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::short;

    #[test]
    fn a_band_edge_is_written_at_four_significant_digits_as_a_lab_writes_it() {
        assert_eq!(short(8.71), "8.71");
        assert_eq!(short(10.42), "10.42");
        assert_eq!(short(0.95), "0.95");
        // The granite's E × 0.9, and the edges of a band made from seed means.
        assert_eq!(short(20.76 * 0.9), "18.68");
        assert_eq!(short(16.066669767564026), "16.07");
        assert_eq!(short(1.2514005647522464), "1.251");
        assert_eq!(short(-0.05), "-0.05");
        assert_eq!(short(0.0), "0");
    }
}
