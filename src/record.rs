//! A Brazilian machine record read as a lab engineer reads it: the pre-load the record starts
//! at, the seating travel (a plateau at a held force, or a gradual closure), the linear ramp
//! with its stiffness from a robust fit, and the peak with its ramp-based displacement,
//! counted from where the ramp meets the pre-load (ISRM-style practice). A model curve is read
//! the same way, at the lab record's pre-load and over its ramp's forces, so both stand on
//! the same footing.

use serde::Serialize;

/// The share of the rise from the pre-load to the peak over which the ramp is fitted: above
/// the seating, below the damage and the small drops that come before the peak.
pub const RAMP: [f64; 2] = [0.3, 0.7];
/// Fewest record points the ramp's fit needs.
pub const RAMP_POINTS: usize = 4;
/// Huber's tuning constant, in robust standard deviations: 95 % efficiency on Gaussian noise,
/// bounded weight on a drop.
const HUBER: f64 = 1.345;
/// Share of the seating's travel at a held force that makes it a plateau.
const PLATEAU_SHARE: f64 = 0.8;
/// The rise share under which a point counts as held at the pre-load.
const HELD: f64 = 0.05;
/// A zero whose displacement at peak is shorter than this share of the record's own ramp
/// (from the pre-load to the peak at the ramp's stiffness) was set late.
const LATE_ZERO: f64 = 0.8;

/// How the record closes before its ramp.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Seating {
    /// No travel before the ramp beyond the record's noise.
    None,
    /// Travel at a force the machine holds near the pre-load.
    Plateau,
    /// A toe: the force rises while the contact closes.
    Gradual,
}

/// The linear ramp: F = F̄ + k (u − ū), fitted by Huber's M-estimator of force on
/// displacement (the machine drives the stroke; the force carries the noise).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Ramp {
    /// Stiffness k [kN/mm].
    pub stiffness_kn_mm: f64,
    /// Its standard error [kN/mm].
    pub se_kn_mm: f64,
    /// The forces it was fitted over [kN].
    pub force_kn: [f64; 2],
    /// Record points in that range.
    pub points: usize,
    /// A point on the line: (ū [mm], F̄ [kN]), the weighted means.
    pub centre: (f64, f64),
    /// Robust sd of the force about the line [kN].
    pub noise_kn: f64,
}

impl Ramp {
    /// The displacement at which the line carries force `f` [kN].
    pub fn displacement_at(&self, f: f64) -> f64 {
        self.centre.0 + (f - self.centre.1) / self.stiffness_kn_mm
    }

    /// The compliance 1/k [mm/kN] and its standard error.
    pub fn compliance(&self) -> (f64, f64) {
        let k = self.stiffness_kn_mm;
        (1.0 / k, self.se_kn_mm / (k * k))
    }
}

/// What a record shows.
#[derive(Clone, Debug, Serialize)]
pub struct Reading {
    /// The force the record starts at [kN].
    pub preload_kn: f64,
    /// The record's first displacement [mm] (0 where it was zeroed at its start).
    pub start_mm: f64,
    /// Travel from the record's start to where the ramp meets the pre-load [mm].
    pub seating_mm: f64,
    /// The seating's kind.
    pub seating: Seating,
    /// The force by which the seating is done [kN]: the held pre-load for a plateau, the
    /// pre-load plus F_c (63 % closed) for a gradual closure, the pre-load without seating.
    pub closing_kn: f64,
    /// The ramp.
    pub ramp: Ramp,
    /// The largest force [kN].
    pub peak_kn: f64,
    /// Displacement at peak from the record's zero [mm].
    pub peak_mm: f64,
    /// Displacement at peak from where the ramp meets the pre-load [mm].
    pub ramp_peak_mm: f64,
    /// Why the record's zero cannot be read (its `peak_mm`); `None`: it can.
    pub zero_note: Option<String>,
    /// Why its seating cannot be read (`seating_mm`); `None`: it can.
    pub start_note: Option<String>,
}

impl Reading {
    /// The pieces the reading fitted, to draw over the record: the held or closing part from
    /// the start to the ramp's foot at the pre-load, then the ramp to the peak force.
    pub fn pieces(&self) -> Vec<(f64, f64)> {
        let foot = self.ramp.displacement_at(self.preload_kn);
        vec![
            (self.start_mm, self.preload_kn),
            (foot, self.preload_kn),
            (self.ramp.displacement_at(self.peak_kn), self.peak_kn),
        ]
    }
}

/// The index of the largest force.
fn peak(curve: &[(f64, f64)]) -> usize {
    curve
        .iter()
        .enumerate()
        .max_by(|a, b| a.1 .1.total_cmp(&b.1 .1))
        .map_or(0, |(k, _)| k)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    match n {
        0 => 0.0,
        _ if n % 2 == 1 => v[n / 2],
        _ => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

/// Huber's M-estimator of F = a + k u over `pts`, by iteratively reweighted least squares
/// from ordinary least squares, with the scale from the median absolute deviation.
fn huber(pts: &[(f64, f64)], force_kn: [f64; 2]) -> Result<Ramp, String> {
    let n = pts.len();
    if n < RAMP_POINTS {
        return Err(format!(
            "{n} record points between {:.2} and {:.2} kN: its ramp needs {RAMP_POINTS}",
            force_kn[0], force_kn[1]
        ));
    }
    let mut w = vec![1.0; n];
    let (mut line, mut sigma) = ((0.0, 0.0, 0.0), 0.0);
    for _ in 0..30 {
        let sw: f64 = w.iter().sum();
        let um = pts.iter().zip(&w).map(|(p, w)| w * p.0).sum::<f64>() / sw;
        let fm = pts.iter().zip(&w).map(|(p, w)| w * p.1).sum::<f64>() / sw;
        let suu: f64 = pts
            .iter()
            .zip(&w)
            .map(|(p, w)| w * (p.0 - um).powi(2))
            .sum();
        let suf: f64 = pts
            .iter()
            .zip(&w)
            .map(|(p, w)| w * (p.0 - um) * (p.1 - fm))
            .sum();
        if suu <= 0.0 {
            return Err("its ramp points share one displacement".into());
        }
        let k = suf / suu;
        let res: Vec<f64> = pts.iter().map(|p| p.1 - fm - k * (p.0 - um)).collect();
        sigma = (1.4826 * median(res.iter().map(|r| r.abs()).collect())).max(1e-9 * fm.abs());
        let next: Vec<f64> = res
            .iter()
            .map(|r| (HUBER * sigma / r.abs().max(1e-300)).min(1.0))
            .collect();
        let moved = next.iter().zip(&w).any(|(a, b)| (a - b).abs() > 1e-9);
        line = (k, um, fm);
        w = next;
        if !moved {
            break;
        }
    }
    let (k, um, fm) = line;
    if k <= 0.0 {
        return Err(format!(
            "its ramp between {:.2} and {:.2} kN does not rise",
            force_kn[0], force_kn[1]
        ));
    }
    let sw: f64 = w.iter().sum();
    let suu: f64 = pts
        .iter()
        .zip(&w)
        .map(|(p, w)| w * (p.0 - um).powi(2))
        .sum();
    let rss: f64 = pts
        .iter()
        .zip(&w)
        .map(|(p, w)| w * (p.1 - fm - k * (p.0 - um)).powi(2))
        .sum();
    let s2 = (rss / (sw - 2.0).max(1.0)).max(sigma * sigma * 0.25);
    Ok(Ramp {
        stiffness_kn_mm: k,
        se_kn_mm: (s2 / suu).sqrt(),
        force_kn,
        points: n,
        centre: (um, fm),
        noise_kn: sigma,
    })
}

/// Reads the rising part `rising` (up to its peak, in record order) of a record that starts
/// at pre-load `f0`, its ramp fitted over forces `window`.
fn read_from(rising: &[(f64, f64)], f0: f64, window: [f64; 2]) -> Result<Reading, String> {
    let (u_peak, f_peak) = *rising.last().ok_or("an empty record")?;
    let on: Vec<(f64, f64)> = rising
        .iter()
        .copied()
        .filter(|p| p.1 >= window[0] && p.1 <= window[1])
        .collect();
    let ramp = huber(&on, window)?;
    let start = rising[0].0;
    let foot = ramp.displacement_at(f0);
    let seating_mm = foot - start;
    let k = ramp.stiffness_kn_mm;
    let noise_mm = ramp.noise_kn / k;
    let length = (f_peak - f0) / k;
    let rise = f_peak - f0;
    let seating = if seating_mm <= (3.0 * noise_mm).max(0.005) {
        Seating::None
    } else {
        // The travel before the force first leaves the held band.
        let left = rising
            .iter()
            .find(|p| p.1 >= f0 + HELD * rise)
            .map_or(foot, |p| p.0);
        if left - start >= PLATEAU_SHARE * seating_mm {
            Seating::Plateau
        } else {
            Seating::Gradual
        }
    };
    // F_c of a gradual closure: where the record's gap to the ramp's line has fallen to 1/e.
    let closing_kn = match seating {
        Seating::Gradual => rising
            .iter()
            .filter(|p| p.1 > f0)
            .find(|p| ramp.displacement_at(p.1) - p.0 <= seating_mm / std::f64::consts::E)
            .map_or(window[0], |p| p.1),
        _ => f0,
    };
    let zero_note = (u_peak < LATE_ZERO * length).then(|| {
        format!(
            "zeroed late: its displacement at peak, {u_peak:.3} mm, is shorter than its own ramp, {length:.3} mm"
        )
    });
    let start_note = (seating_mm < -(3.0 * noise_mm + 0.01)).then(|| {
        format!(
            "it starts {:.3} mm up its ramp: its seating is not in the record",
            -seating_mm
        )
    });
    Ok(Reading {
        preload_kn: f0,
        start_mm: start,
        seating_mm,
        seating,
        closing_kn,
        ramp,
        peak_kn: f_peak,
        peak_mm: u_peak,
        ramp_peak_mm: u_peak - foot,
        zero_note,
        start_note,
    })
}

/// Reads a lab record (displacement mm, force kN, in record order): its pre-load is the
/// force of its first point, where its travel is counted from, its ramp fitted over `RAMP` of
/// the rise above it.
pub fn read(curve: &[(f64, f64)]) -> Result<Reading, String> {
    if curve.len() < RAMP_POINTS + 2 {
        return Err(format!("{} points: too few to read", curve.len()));
    }
    let rising = &curve[..=peak(curve)];
    let f0 = rising[0].1.max(0.0);
    let f_peak = rising[rising.len() - 1].1;
    if !(f_peak > f0 * 1.05 && f_peak > 0.0) {
        return Err(format!(
            "its force never rises above its pre-load ({f0:.3} kN, peak {f_peak:.3} kN)"
        ));
    }
    let at = |s: f64| f0 + s * (f_peak - f0);
    read_from(rising, f0, [at(RAMP[0]), at(RAMP[1])])
}

/// The shares of its own peak force over which [`peak_ramp`] fits a ramp: above a pre-load of
/// up to a quarter of the peak and the toe after it, below the cracking before the peak.
pub const PEAK_SHARE: [f64; 2] = [0.45, 0.75];

/// The ramp of a record, or of a model curve, over the same shares of its own peak force
/// (`PEAK_SHARE`), up to where it first reaches the top share: a stiffness that does not
/// depend on where the record starts, so a record and a model curve compare as they are.
pub fn peak_ramp(curve: &[(f64, f64)]) -> Result<Ramp, String> {
    if curve.is_empty() {
        return Err("an empty record".into());
    }
    let rising = &curve[..=peak(curve)];
    let f_peak = rising[rising.len() - 1].1;
    let window = [PEAK_SHARE[0] * f_peak, PEAK_SHARE[1] * f_peak];
    if rising[0].1 >= 0.9 * window[0] {
        return Err(format!(
            "its pre-load, {:.3} kN, reaches 90 % of the {:.0} % of its peak where its ramp is read",
            rising[0].1,
            100.0 * PEAK_SHARE[0]
        ));
    }
    // Up to where the force first reaches the window's top: a crack that holds the force
    // there before the peak is not the ramp.
    let top = rising
        .iter()
        .position(|p| p.1 >= window[1])
        .unwrap_or(rising.len());
    let on: Vec<(f64, f64)> = rising[..top]
        .iter()
        .copied()
        .filter(|p| p.1 >= window[0])
        .collect();
    huber(&on, window)
}

/// The displacement at peak along `ramp` (the curve's [`peak_ramp`]): from where its line
/// meets zero force to the curve's peak [mm]. It does not depend on the record's zero, its
/// pre-load or a seating before the ramp, so a record and a model curve compare as they are.
pub fn along_ramp(curve: &[(f64, f64)], ramp: &Ramp) -> f64 {
    curve[peak(curve)].0 - ramp.displacement_at(0.0)
}

/// A curve's ramp stiffness [kN/mm] ([`peak_ramp`]) and its displacement at peak along that
/// ramp [mm] ([`along_ramp`]), read alike on a lab record and on a model curve; `None` where
/// the ramp cannot be read, does not rise, or meets zero force past the peak.
pub fn ramp_reading(curve: &[(f64, f64)]) -> Option<(f64, f64)> {
    let ramp = peak_ramp(curve).ok()?;
    let (k, u) = (ramp.stiffness_kn_mm, along_ramp(curve, &ramp));
    (k > 0.0 && u > 0.0 && k.is_finite() && u.is_finite()).then_some((k, u))
}

/// Reads a model curve (from first contact, rising) as the lab record `lab` was read: from
/// where it first reaches the lab's pre-load, its ramp over the lab ramp's forces, capped at
/// `RAMP`'s top share of its own rise where its peak is the lower.
pub fn read_as(curve: &[(f64, f64)], lab: &Reading) -> Result<Reading, String> {
    let f0 = lab.preload_kn;
    let rising = &curve[..=peak(curve)];
    let k = rising
        .iter()
        .position(|p| p.1 >= f0)
        .ok_or_else(|| format!("the model never reaches the lab's pre-load, {f0:.3} kN"))?;
    let u0 = match k {
        0 => rising[0].0,
        _ => {
            let ((ua, fa), (ub, fb)) = (rising[k - 1], rising[k]);
            ua + (f0 - fa) / (fb - fa) * (ub - ua)
        }
    };
    let record: Vec<(f64, f64)> = std::iter::once((u0, f0))
        .chain(rising[k..].iter().copied().filter(|p| p.1 > f0))
        .collect();
    let f_peak = record[record.len() - 1].1;
    let top = lab.ramp.force_kn[1].min(f0 + RAMP[1] * (f_peak - f0));
    let own = f0 + RAMP[0] * (f_peak - f0);
    let bottom = if lab.ramp.force_kn[0] < top {
        lab.ramp.force_kn[0]
    } else {
        own
    };
    let mut r = read_from(&record, f0, [bottom, top])?;
    // A model curve has no zero of its own: it is counted from the lab's pre-load.
    r.peak_mm -= u0;
    r.start_mm -= u0;
    r.ramp.centre.0 -= u0;
    r.zero_note = None;
    Ok(r)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// A record: a plateau of `travel` mm at `f0` kN, then a ramp of `k` kN/mm to `peak` kN,
    /// `n` points evenly in displacement, force noise of sd `noise` kN.
    fn record(f0: f64, travel: f64, k: f64, peak: f64, n: usize, noise: f64) -> Vec<(f64, f64)> {
        let mut rng = Rng::new(7);
        let end = travel + (peak - f0) / k;
        (0..=n)
            .map(|i| {
                let u = end * i as f64 / n as f64;
                let f = if u < travel {
                    f0
                } else {
                    f0 + k * (u - travel)
                };
                (u, f + noise * rng.normal())
            })
            .collect()
    }

    #[test]
    fn a_plateau_then_a_ramp_is_read_as_its_travel_its_force_and_its_stiffness() {
        // 2 kN held over 0.8 mm, then 30 kN/mm to 12 kN (0.333 mm of ramp).
        let r = read(&record(2.0, 0.8, 30.0, 12.0, 400, 0.0)).unwrap();
        assert_eq!(r.seating, Seating::Plateau);
        assert!((r.preload_kn - 2.0).abs() < 1e-9, "{r:?}");
        assert!((r.ramp.stiffness_kn_mm - 30.0).abs() < 1e-6, "{r:?}");
        assert!((r.seating_mm - 0.8).abs() < 1e-6, "{r:?}");
        assert!((r.ramp_peak_mm - 10.0 / 30.0).abs() < 1e-3, "{r:?}");
        assert!((r.ramp.force_kn[0] - 5.0).abs() < 1e-9 && (r.ramp.force_kn[1] - 9.0).abs() < 1e-9);
        assert!(r.zero_note.is_none() && r.start_note.is_none());
    }

    #[test]
    fn the_peak_ramp_of_a_toe_is_the_same_with_and_without_a_held_preload() {
        // 5 kN/mm to 4 kN, then 20 kN/mm to a 10 kN peak; the same behind 1.5 kN held 0.6 mm.
        let curve: Vec<(f64, f64)> = (0..=400)
            .map(|i| {
                let f = 10.0 * i as f64 / 400.0;
                let u = if f <= 4.0 {
                    f / 5.0
                } else {
                    0.8 + (f - 4.0) / 20.0
                };
                (u, f)
            })
            .collect();
        let u15 = 1.5 / 5.0;
        let held: Vec<(f64, f64)> = [(0.0, 1.5)]
            .into_iter()
            .chain(
                curve
                    .iter()
                    .filter(|p| p.1 >= 1.5)
                    .map(|&(u, f)| (u - u15 + 0.6, f)),
            )
            .collect();
        for c in [&curve, &held] {
            let r = peak_ramp(c).unwrap();
            assert!((r.stiffness_kn_mm - 20.0).abs() < 1e-6, "{r:?}");
            assert!((r.force_kn[0] - 4.5).abs() < 1e-9 && (r.force_kn[1] - 7.5).abs() < 1e-9);
        }
        // The standard reading of the curve from zero spans the toe: softer.
        assert!(read(&curve).unwrap().ramp.stiffness_kn_mm < 19.0);
        // A crack at 7.8 kN that drops to 7.2 kN and holds it for 0.3 mm before the peak is
        // not read into the ramp.
        let cracked: Vec<(f64, f64)> = curve
            .iter()
            .filter(|p| p.1 <= 7.8)
            .copied()
            .chain((1..=30).map(|i| (0.99 + 0.01 * i as f64, 7.2)))
            .chain([(1.4, 10.0)])
            .collect();
        let r = peak_ramp(&cracked).unwrap();
        assert!((r.stiffness_kn_mm - 20.0).abs() < 1e-6, "{r:?}");
        // A pre-load at 45 % of the peak leaves no ramp to read below it.
        assert!(peak_ramp(&[(0.0, 4.4), (0.1, 6.0), (0.2, 10.0)]).is_err());
    }

    #[test]
    fn the_stiffness_error_covers_the_noise_and_a_drop_does_not_move_it() {
        // 0.5 % of a 12 kN peak as force noise, over 100 records: the reported SE is the
        // scatter of the fitted stiffness.
        let fits: Vec<(f64, f64)> = (0..100)
            .map(|s| {
                let mut rng = Rng::new(s);
                let c: Vec<(f64, f64)> = record(2.0, 0.8, 30.0, 12.0, 300, 0.0)
                    .into_iter()
                    .map(|(u, f)| (u, f + 0.06 * rng.normal()))
                    .collect();
                let r = read(&c).unwrap();
                (r.ramp.stiffness_kn_mm, r.ramp.se_kn_mm)
            })
            .collect();
        let (m, sd) = crate::math::mean_sd(&fits.iter().map(|f| f.0).collect::<Vec<_>>());
        let se = fits.iter().map(|f| f.1).sum::<f64>() / fits.len() as f64;
        assert!((m - 30.0).abs() < 3.0 * sd / 10.0, "mean {m}, sd {sd}");
        assert!(
            (se / sd - 1.0).abs() < 0.3,
            "SE {se} against the scatter {sd}"
        );
        // A drop of 5 % on three points of the ramp: Huber's weights hold the stiffness.
        let mut c = record(2.0, 0.8, 30.0, 12.0, 300, 0.0);
        let mid = c.iter().position(|p| p.1 > 7.0).unwrap();
        for p in &mut c[mid..mid + 3] {
            p.1 *= 0.95;
        }
        let r = read(&c).unwrap();
        assert!((r.ramp.stiffness_kn_mm / 30.0 - 1.0).abs() < 0.01, "{r:?}");
    }

    #[test]
    fn a_gradual_closure_is_told_from_a_plateau_with_its_closing_force() {
        // From 0.2 kN: 0.3 mm closing as 1 − e^(−(F − F0)/1 kN), in series with 30 kN/mm.
        let c: Vec<(f64, f64)> = (0..=600)
            .map(|i| {
                let f = 0.2 + 11.8 * i as f64 / 600.0;
                (f / 30.0 + 0.3 * (1.0 - (-(f - 0.2)).exp()), f)
            })
            .collect();
        let c: Vec<(f64, f64)> = c.iter().map(|p| (p.0 - c[0].0, p.1)).collect();
        let r = read(&c).unwrap();
        assert_eq!(r.seating, Seating::Gradual, "{r:?}");
        assert!((r.seating_mm / 0.3 - 1.0).abs() < 0.05, "{r:?}");
        assert!((r.closing_kn - 1.2).abs() < 0.1, "{r:?}");
        assert!((r.ramp.stiffness_kn_mm / 30.0 - 1.0).abs() < 0.05, "{r:?}");
    }

    #[test]
    fn a_late_zero_and_a_late_start_are_named_and_the_ramp_still_read() {
        // Zeroed 0.03 mm before the peak: the earlier points read negative.
        let c: Vec<(f64, f64)> = record(2.0, 0.8, 30.0, 12.0, 300, 0.0)
            .into_iter()
            .map(|(u, f)| (u - (0.8 + 10.0 / 30.0) + 0.03, f))
            .collect();
        let r = read(&c).unwrap();
        assert!(
            r.zero_note.as_deref().unwrap().contains("zeroed late"),
            "{r:?}"
        );
        assert!((r.seating_mm - 0.8).abs() < 1e-6 && r.start_note.is_none());
        assert!((r.ramp.stiffness_kn_mm - 30.0).abs() < 1e-6);
        // A record that starts on its ramp, at 4 kN: no seating to read.
        let c: Vec<(f64, f64)> = (0..=100)
            .map(|i| (0.2 * i as f64 / 100.0, 4.0 + 8.0 * i as f64 / 100.0))
            .collect();
        let r = read(&c).unwrap();
        assert!(r.start_note.is_none(), "its pre-load is its start: {r:?}");
        assert!(read(&[(0.0, 1.0); 8]).is_err(), "a flat record has no ramp");
    }

    #[test]
    fn a_model_curve_is_read_at_the_lab_records_pre_load_and_forces() {
        let lab = read(&record(2.0, 0.8, 30.0, 12.0, 400, 0.0)).unwrap();
        // A model from first contact: a short toe below 1 kN, then 20 kN/mm to 13 kN.
        let model = |peak: f64| -> Vec<(f64, f64)> {
            (0..=500)
                .map(|i| {
                    let f = peak * i as f64 / 500.0;
                    (f / 20.0 + 0.02 * (1.0 - (-f / 0.2).exp()), f)
                })
                .collect()
        };
        let m = read_as(&model(13.0), &lab).unwrap();
        assert!((m.ramp.stiffness_kn_mm - 20.0).abs() < 0.01, "{m:?}");
        assert_eq!(m.ramp.force_kn, lab.ramp.force_kn);
        assert_eq!(m.start_mm, 0.0);
        assert!(
            m.seating_mm.abs() < 1e-3,
            "the toe closed below the pre-load: {m:?}"
        );
        assert!((m.peak_mm - 11.0 / 20.0).abs() < 2e-3, "{m:?}");
        // A model that peaks lower: the same forces, its top capped at 70 % of its own rise.
        let m = read_as(&model(10.0), &lab).unwrap();
        assert_eq!(m.ramp.force_kn[0], 5.0);
        assert!((m.ramp.force_kn[1] - 7.6).abs() < 1e-9, "{m:?}");
    }
}
