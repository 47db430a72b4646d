//! The met rule: when a candidate's seeds show a target range met.
//!
//! A range holds when the 90 % interval of the seed mean, x̄ ± t₀.₉₅(n − 1) s / √n over n
//! seeds (Student's t), lies inside it. These are the two one-sided tests of equivalence
//! testing at 5 % each: the model's expected value is in the band at 95 % confidence against
//! either edge. More seeds narrow the interval, so a candidate whose interval straddles an
//! edge is [`Verdict::Open`] and worth more seeds; one whose interval misses the band is
//! [`Verdict::Missed`]. The seed spread s itself is the model's scatter from one specimen to
//! the next: it is no part of the rule, and the report sets it beside the lab's scatter.

use crate::io::lab::{Dataset, Source, Target};
use crate::math::mean_sd;
use crate::measure::Measure;
use serde::Serialize;

/// What n seeds say of one range.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// The interval of the mean lies inside the band.
    Met,
    /// The interval straddles an edge of the band (or one seed lies inside it).
    Open,
    /// The interval lies outside the band.
    Missed,
}

/// The one-sided 95 % quantile of Student's t with `df` degrees of freedom.
pub fn t95(df: usize) -> f64 {
    const T: [f64; 30] = [
        6.314, 2.920, 2.353, 2.132, 2.015, 1.943, 1.895, 1.860, 1.833, 1.812, 1.796, 1.782, 1.771,
        1.761, 1.753, 1.746, 1.740, 1.734, 1.729, 1.725, 1.721, 1.717, 1.714, 1.711, 1.708, 1.706,
        1.703, 1.701, 1.699, 1.697,
    ];
    match df {
        0 => f64::INFINITY,
        1..=30 => T[df - 1],
        _ => 1.645 + 2.4 / df as f64,
    }
}

/// The 90 % interval of the mean of `values` (unbounded below two values).
pub fn interval(values: &[f64]) -> (f64, f64) {
    let (m, sd) = mean_sd(values);
    if values.len() < 2 {
        return (f64::NEG_INFINITY, f64::INFINITY);
    }
    let w = t95(values.len() - 1) * sd / (values.len() as f64).sqrt();
    (m - w, m + w)
}

/// The verdict of `values` on `t`.
pub fn verdict(t: &Target, values: &[f64]) -> Verdict {
    let [lo, hi] = t.range;
    if values.is_empty() {
        return Verdict::Missed;
    }
    if values.len() < 2 {
        let x = values[0];
        return if (lo..=hi).contains(&x) {
            Verdict::Open
        } else {
            Verdict::Missed
        };
    }
    let (a, b) = interval(values);
    if a >= lo && b <= hi {
        Verdict::Met
    } else if b < lo || a > hi {
        Verdict::Missed
    } else {
        Verdict::Open
    }
}

/// One target range judged on a set of seeds, once: the 90 % interval of their mean, the
/// seeds it rests on, and the verdict. The search, the report and the JSON read it.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Judged {
    /// The measure.
    pub measure: Measure,
    /// The 90 % interval of the seed mean (unbounded below two seeds).
    pub interval: (f64, f64),
    /// The seeds it rests on.
    pub seeds: usize,
    /// The verdict.
    pub verdict: Verdict,
}

/// Judges `values`, one per seed, on `t`.
pub fn judge(t: &Target, values: &[f64]) -> Judged {
    Judged {
        measure: t.measure,
        interval: interval(values),
        seeds: values.len(),
        verdict: verdict(t, values),
    }
}

/// d₂, the mean range of n normal samples in units of their sd (n = 2..=10): the lab's sd
/// from a range over n specimens is range / d₂(n).
pub fn d2(n: usize) -> Option<f64> {
    const D2: [f64; 9] = [
        1.128, 1.693, 2.059, 2.326, 2.534, 2.704, 2.847, 2.970, 3.078,
    ];
    (2..=10).contains(&n).then(|| D2[n - 2])
}

/// The lab's own specimen-to-specimen sd of a targeted measure, and how it was had.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Scatter {
    /// The measure.
    pub measure: Measure,
    /// Its sd over the lab's specimens.
    pub sd: f64,
    /// Where it comes from.
    pub from: String,
}

/// The lab scatter of each target of `d`: the sd over `specimens.csv` where two or more
/// specimens give the measure, else the target range over `[tests] count` tests / d₂.
pub fn lab_scatter(d: &Dataset) -> Vec<Scatter> {
    let count = d.tests.as_ref().and_then(|t| t.count).unwrap_or(0) as usize;
    d.targets
        .ranges
        .iter()
        .filter_map(|t| {
            let m = t.measure;
            let v: Vec<f64> = d
                .specimens
                .iter()
                .filter_map(|s| match m {
                    Measure::TensileStrength => s.tensile_strength_mpa,
                    Measure::PeakDisplacement => s.peak_displacement_mm,
                    Measure::RampModulus => s.ramp_modulus_gpa,
                    Measure::RampPeakDisplacement => s.ramp_peak_displacement_mm,
                    _ => None,
                })
                .collect();
            if v.len() >= 2 {
                return Some(Scatter {
                    measure: m,
                    sd: mean_sd(&v).1,
                    from: format!("sd over {} specimens", v.len()),
                });
            }
            (t.source != Source::Material).then_some(())?;
            Some(Scatter {
                measure: m,
                sd: (t.range[1] - t.range[0]) / d2(count)?,
                from: format!("range over {count} tests / d2 = {}", d2(count)?),
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn band(lo: f64, hi: f64) -> Target {
        Target {
            measure: Measure::PeakDisplacement,
            range: [lo, hi],
            source: Source::Targets,
        }
    }

    #[test]
    fn the_interval_of_the_mean_is_t_times_the_standard_error() {
        // 1, 2, 3: mean 2, sd 1, SE 1/sqrt(3), t(2) = 2.920.
        let (a, b) = interval(&[1.0, 2.0, 3.0]);
        let w = 2.920 / 3f64.sqrt();
        assert!((a - (2.0 - w)).abs() < 1e-12 && (b - (2.0 + w)).abs() < 1e-12);
        assert_eq!(interval(&[5.0]), (f64::NEG_INFINITY, f64::INFINITY));
        assert!(t95(1000) > 1.645 && t95(1000) < t95(30));
    }

    #[test]
    fn a_spread_wider_than_the_band_is_met_once_enough_seeds_pin_the_mean() {
        // The granite's displacement band, 0.95-1.18 mm, and a seed sd of 0.14 mm: more than
        // the half-width, so the old rule |mean - centre| + sd <= half never held.
        let t = band(0.95, 1.18);
        let spread = [-1.0, 1.0, -0.5, 0.5, 0.0, -1.5, 1.5, 0.0];
        let seeds =
            |n: usize| -> Vec<f64> { spread[..n].iter().map(|d| 1.065 + 0.14 * d).collect() };
        assert_eq!(verdict(&t, &seeds(2)), Verdict::Open);
        assert_eq!(verdict(&t, &seeds(8)), Verdict::Met);
        let sd = mean_sd(&seeds(8)).1;
        assert!(sd > t.half(), "sd {sd} half {}", t.half());
    }

    #[test]
    fn a_mean_near_an_edge_stays_open_and_a_far_one_is_missed() {
        let t = band(0.95, 1.18);
        let near: Vec<f64> = [1.15, 1.17, 1.19, 1.16, 1.18, 1.14, 1.20, 1.17].to_vec();
        assert_eq!(verdict(&t, &near), Verdict::Open);
        assert_eq!(verdict(&t, &[1.5, 1.6, 1.4]), Verdict::Missed);
        assert_eq!(verdict(&t, &[1.0]), Verdict::Open);
        assert_eq!(verdict(&t, &[1.3]), Verdict::Missed);
        assert_eq!(verdict(&t, &[]), Verdict::Missed);
        // Every value inside, all alike: the interval is the point.
        assert_eq!(verdict(&t, &[1.0, 1.0, 1.0]), Verdict::Met);
    }

    #[test]
    fn d2_turns_a_range_over_four_specimens_into_an_sd() {
        // The granite's strength range 8.71-10.42 MPa over 4 tests: sd about 0.83 MPa.
        let sd = (10.42 - 8.71) / d2(4).unwrap();
        assert!((sd - 0.8305).abs() < 1e-3, "{sd}");
        assert_eq!(d2(1), None);
        assert_eq!(d2(11), None);
    }
}
