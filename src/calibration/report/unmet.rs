//! What a calibration misses, in plain statements: each target the best set's seeds do not
//! meet, the mode, failed or unfinished runs, what the held-out seeds miss, and where the
//! strength pulls against the displacement or the UCS.

use super::short;
use crate::calibration::met::Verdict;
use crate::calibration::{mode_leads, Evaluation, Outcome};
use crate::measure::Measure;

/// Where the strength and displacement ranges pull against each other, what the search saw.
fn pulled_apart(o: &Outcome) -> Option<String> {
    let (Some([slo, _]), Some([_, dhi])) = (
        o.targets.range(Measure::TensileStrength),
        o.targets.range(Measure::PeakDisplacement),
    ) else {
        return None;
    };
    let strong: Vec<f64> = o
        .history
        .iter()
        .filter(|c| c.strength().0 >= slo)
        .map(|c| c.displacement().0)
        .collect();
    let early: Vec<f64> = o
        .history
        .iter()
        .filter(|c| c.displacement().0 <= dhi)
        .map(|c| c.strength().0)
        .collect();
    if !strong.is_empty() && !early.is_empty() && strong.iter().all(|d| *d > dhi) {
        let system: Vec<&str> = o
            .free
            .iter()
            .filter(|f| f.key.test_system())
            .map(|f| f.key.name())
            .collect();
        return Some(format!(
            "strength and displacement pulled against each other on what the search covered ({} candidates after {} design screenings on one seed over the bounds): every candidate reaching {} MPa had its peak at {:.2} mm or more, and every candidate peaking by {} mm reached at most {:.2} MPa; {}",
            o.history.len(),
            o.screened.len(),
            short(slo),
            strong.iter().cloned().fold(f64::INFINITY, f64::min),
            short(dhi),
            early.iter().cloned().fold(0.0, f64::max),
            if system.is_empty() {
                "no test-system parameter (platen.sfp, test_system.compliance_mm_per_kn) was free".to_string()
            } else {
                format!("the test system was free through {}", system.join(", "))
            }
        ));
    }
    None
}

/// Where the UCS and the Brazilian strength pull against each other, what the search saw: the
/// largest UCS among candidates whose mean strength lay in its band, and the least strength
/// among those whose mean UCS reached its band.
fn ratio_bound(o: &Outcome) -> Option<String> {
    let (Some([slo, shi]), Some([ulo, _])) = (
        o.targets.range(Measure::TensileStrength),
        o.targets.range(Measure::Ucs),
    ) else {
        return None;
    };
    let ucs = |c: &Evaluation| c.stat(Measure::Ucs).0;
    let in_band: Vec<&Evaluation> = o
        .history
        .iter()
        .filter(|c| (slo..=shi).contains(&c.strength().0))
        .collect();
    let best = in_band.iter().max_by(|a, b| ucs(a).total_cmp(&ucs(b)))?;
    let (u, s) = (ucs(best), best.strength().0);
    if u >= ulo {
        return None;
    }
    let least = o
        .history
        .iter()
        .filter(|c| ucs(c) >= ulo)
        .map(|c| c.strength().0)
        .reduce(f64::min);
    Some(format!(
        "UCS and strength pulled against each other: of the {} candidates whose mean strength lay in {}-{} MPa, the largest UCS was {u:.1} MPa (UCS/BTS {:.2} at {s:.2} MPa; the bands ask for at least {:.2}), and {}",
        in_band.len(),
        short(slo),
        short(shi),
        u / s,
        ulo / shi,
        match least {
            None => format!("no candidate reached {} MPa", short(ulo)),
            Some(s) => format!(
                "every candidate reaching {} MPa had a strength of {s:.2} MPa or more",
                short(ulo)
            ),
        }
    ))
}

/// The held-out seeds' misses of a set its own seeds met.
fn unmet_held_out(o: &Outcome) -> Vec<String> {
    let (e, v) = (&o.best, &o.validation);
    let mut out = Vec::new();
    for j in &v.judged {
        if j.verdict != Verdict::Met {
            let (m, (a, b)) = (j.measure, j.interval);
            out.push(format!(
                "on the {} held-out seeds, {} {}: its 90 % interval {}-{} is not inside the band its own seeds met (sd {} there, against {} on its seeds)",
                v.seeds.len(),
                m.label(),
                m.show(v.stat(m).0),
                m.show(a),
                m.show(b),
                m.show(v.stat(m).1),
                m.show(e.stat(m).1),
            ));
        }
    }
    if let Some(m) = o.targets.failure_mode {
        let n = v.runs.iter().filter(|r| r.failure_mode == m).count();
        if !mode_leads(&v.runs, m) {
            out.push(format!(
                "on the {} held-out seeds, {} is not seen on more of them than any other mode ({n} of {})",
                v.seeds.len(),
                m.label(),
                v.runs.len()
            ));
        }
    }
    out
}

/// Plain statements of the targets the best set misses.
pub fn unmet(o: &Outcome) -> Vec<String> {
    let mut out = Vec::new();
    let e = &o.best;
    for (t, j) in o.targets.ranges.iter().zip(&e.judged) {
        if j.verdict != Verdict::Met {
            let (m, v) = (t.measure, j.verdict);
            let (a, b) = j.interval;
            out.push(format!(
                "{} {}: its 90 % interval {}-{} over {} seeds is {} {}-{}{}",
                m.label(),
                m.show(e.stat(m).0),
                m.show(a),
                m.show(b),
                j.seeds,
                if v == Verdict::Missed {
                    "outside"
                } else {
                    "not inside"
                },
                short(t.range[0]),
                short(t.range[1]),
                if m.unit().is_empty() {
                    String::new()
                } else {
                    format!(" {}", m.unit())
                }
            ));
        }
    }
    out.extend(pulled_apart(o));
    out.extend(ratio_bound(o));
    if let Some(m) = o.targets.failure_mode {
        if !mode_leads(&e.runs, m) {
            let bad = e.runs.iter().filter(|r| r.failure_mode != m).count();
            let lead = if e.mode == m {
                format!("{} only ties with another mode", m.label())
            } else {
                format!(
                    "the most frequent mode is {}, not {}",
                    e.mode.label(),
                    m.label()
                )
            };
            out.push(format!(
                "{lead}: {bad} of {} seeds failed in another mode",
                e.runs.len(),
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
        out.extend(unmet_held_out(o));
    }
    out
}
