//! The region of parameter sets that meet the lab with probability one half or more, as the
//! search's surrogate sees it: their spread per parameter, the combinations the data leave
//! free (the principal axes of the accepted sets), and a pair plot of them.

use super::free::FreeParam;
use super::surrogate::Surrogate;
use crate::error::Result;
use crate::io::files::{svg_err, write_svg};
use crate::rng::Rng;
use nalgebra::{DMatrix, SymmetricEigen};
use plotters::prelude::*;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;

/// The probability of meeting from which a set is accepted.
pub const ACCEPT: f64 = 0.5;

/// The accepted sets, drawn uniformly over the region.
#[derive(Clone, Debug, Serialize)]
pub struct Region {
    /// The free parameters' names, in the order of a set.
    pub names: Vec<String>,
    /// Points ranked to find the region (a cloud over the bounds and the candidates).
    pub ranked: usize,
    /// Of them, those inside it: where the random walks start.
    pub inside: usize,
    /// The highest probability of meeting among the ranked points.
    pub best_p: f64,
    /// The sets drawn: parameter values and their probability of meeting.
    pub accepted: Vec<(Vec<f64>, f64)>,
    /// The same sets in normalised coordinates.
    #[serde(skip)]
    coords: Vec<Vec<f64>>,
}

/// Random walks over the region, each this many steps; the second half kept, every
/// [`THIN`]th step.
const CHAINS: usize = 8;
const STEPS: usize = 1600;
const THIN: usize = 4;

/// A principal axis of the accepted sets, in normalised coordinates.
#[derive(Clone, Debug, Serialize)]
pub struct Axis {
    /// Its standard deviation over that of a uniform spread on the whole range (1/√12): near
    /// 1 the data leave the combination free, near 0 they pin it.
    pub freedom: f64,
    /// Its direction, one weight per parameter (unit length).
    pub weights: Vec<f64>,
}

impl Region {
    /// The region where `s` gives a probability of meeting of [`ACCEPT`] or more, over the
    /// normalised points of `free`: `ranked` points find it, and random walks from those
    /// inside, that keep to it (a uniform density on it), draw its sets (seeded by `seed`).
    pub fn of(s: &Surrogate, free: &[FreeParam], ranked: &[Vec<f64>], seed: u64) -> Result<Region> {
        let lp = s.log_p(ranked)?;
        let floor = ACCEPT.ln();
        let inside: Vec<usize> = (0..ranked.len()).filter(|&i| lp[i] >= floor).collect();
        let best_p = lp.iter().copied().fold(f64::NEG_INFINITY, f64::max).exp();
        // The chains start at points spread over those inside, and walk in lockstep so that
        // each step is one prediction of all of them.
        let mut at: Vec<(Vec<f64>, f64)> = (0..CHAINS.min(inside.len()))
            .map(|c| inside[c * inside.len() / CHAINS.min(inside.len())])
            .map(|i| (ranked[i].clone(), lp[i]))
            .collect();
        let mut rng = Rng::new(seed);
        let mut step = vec![0.05; at.len()];
        let (mut tried, mut taken) = (vec![0usize; at.len()], vec![0usize; at.len()]);
        let mut coords = Vec::new();
        let mut accepted = Vec::new();
        for t in 0..if at.is_empty() { 0 } else { STEPS } {
            let proposals: Vec<Vec<f64>> = (at.iter().zip(&step))
                .map(|((u, _), h)| u.iter().map(|x| x + h * rng.normal()).collect())
                .collect();
            let inside_box: Vec<bool> = (proposals.iter())
                .map(|u| u.iter().all(|x| (0.0..=1.0).contains(x)))
                .collect();
            let lq = s.log_p(&proposals)?;
            for c in 0..at.len() {
                tried[c] += 1;
                if inside_box[c] && lq[c] >= floor {
                    at[c] = (proposals[c].clone(), lq[c]);
                    taken[c] += 1;
                }
                // In the first half the step is scaled toward a quarter to a half taken.
                if t < STEPS / 2 && tried[c] == 100 {
                    let rate = taken[c] as f64 / 100.0;
                    step[c] *= if rate > 0.5 {
                        1.5
                    } else if rate < 0.25 {
                        0.6
                    } else {
                        1.0
                    };
                    (tried[c], taken[c]) = (0, 0);
                }
                if t >= STEPS / 2 && t % THIN == 0 {
                    let (u, l) = &at[c];
                    accepted.push((
                        free.iter().zip(u).map(|(f, &x)| f.value(x)).collect(),
                        l.exp(),
                    ));
                    coords.push(u.clone());
                }
            }
        }
        Ok(Region {
            names: free.iter().map(|f| f.key.name().to_string()).collect(),
            ranked: ranked.len(),
            inside: inside.len(),
            best_p,
            accepted,
            coords,
        })
    }

    /// [`Region::spread`], or none where no set is accepted.
    pub fn spread_or_none(&self) -> Option<Vec<[f64; 3]>> {
        (!self.accepted.is_empty()).then(|| self.spread())
    }

    /// Per parameter: the 5 %, 50 % and 95 % quantiles of the accepted values (at least one).
    pub fn spread(&self) -> Vec<[f64; 3]> {
        (0..self.names.len())
            .map(|k| {
                let mut v: Vec<f64> = self.accepted.iter().map(|a| a.0[k]).collect();
                v.sort_by(f64::total_cmp);
                let q = |p: f64| v[((v.len() - 1) as f64 * p).round() as usize];
                [q(0.05), q(0.5), q(0.95)]
            })
            .collect()
    }

    /// Whether `set` lies within the 5-95 % spread of every parameter ([`Region::spread`]);
    /// none where no set is accepted.
    pub fn spans(&self, set: &[f64]) -> Option<bool> {
        self.spread_or_none()
            .map(|q| q.iter().zip(set).all(|(q, x)| (q[0]..=q[2]).contains(x)))
    }

    /// The principal axes of the accepted sets, freest first (none below two sets).
    pub fn axes(&self) -> Vec<Axis> {
        let (n, d) = (self.coords.len(), self.names.len());
        if n < 2 {
            return Vec::new();
        }
        let mean: Vec<f64> = (0..d)
            .map(|k| self.coords.iter().map(|u| u[k]).sum::<f64>() / n as f64)
            .collect();
        let cov = DMatrix::from_fn(d, d, |i, j| {
            (self.coords.iter())
                .map(|u| (u[i] - mean[i]) * (u[j] - mean[j]))
                .sum::<f64>()
                / (n - 1) as f64
        });
        let e = SymmetricEigen::new(cov);
        let mut axes: Vec<Axis> = (0..d)
            .map(|k| Axis {
                freedom: e.eigenvalues[k].max(0.0).sqrt() * 12f64.sqrt(),
                weights: e.eigenvectors.column(k).iter().copied().collect(),
            })
            .collect();
        axes.sort_by(|a, b| b.freedom.total_cmp(&a.freedom));
        axes
    }

    /// The report's section.
    pub fn markdown(&self) -> String {
        let mut s = String::from("## Region of accepted sets\n\n");
        let _ = writeln!(
            s,
            "The sets to which the search's last surrogate gives a probability of {ACCEPT} or more of meeting every target on the held-out seeds. Of {} points ranked (a Latin hypercube over the bounds and the candidates), {} lie inside; the highest probability is {:.3}. The surrogate is confident only near what was run: far from the candidates its spread keeps the probability below {ACCEPT}, so sets that meet may lie outside this region, and more candidates there would show them.",
            self.ranked, self.inside, self.best_p
        );
        if self.accepted.is_empty() {
            s.push_str("\nNo set is accepted: the surrogate does not yet place the targets anywhere with that confidence.\n\n");
            return s;
        }
        let _ = writeln!(
            s,
            "{} sets drawn uniformly over the region by {CHAINS} random walks that keep to it (`region.csv`, pair plot `region.svg`, the best set as a red cross):\n",
            self.accepted.len()
        );
        s.push_str("| parameter | 5 % | median | 95 % |\n|---|---|---|---|\n");
        for (name, q) in self.names.iter().zip(self.spread()) {
            let _ = writeln!(s, "| {name} | {:.4} | {:.4} | {:.4} |", q[0], q[1], q[2]);
        }
        s.push_str("\nPrincipal axes of the accepted sets in normalised coordinates (log axes for log-scaled parameters); freedom is the axis's spread over that of the whole range, near 1 left free by the data, near 0 pinned:\n\n| freedom | combination |\n|---|---|\n");
        for a in self.axes() {
            let mut terms: Vec<(f64, &String)> =
                a.weights.iter().copied().zip(&self.names).collect();
            terms.sort_by(|x, y| y.0.abs().total_cmp(&x.0.abs()));
            let combo: Vec<String> = (terms.iter())
                .filter(|t| t.0.abs() >= 0.2)
                .map(|(w, n)| format!("{w:+.2} {n}"))
                .collect();
            let _ = writeln!(s, "| {:.2} | {} |", a.freedom, combo.join(" "));
        }
        s.push('\n');
        s
    }

    /// `region.csv`: one row per accepted set.
    pub fn csv(&self) -> String {
        let mut s = self.names.join(",") + ",p_met\n";
        for (v, p) in &self.accepted {
            let row: Vec<String> = v.iter().map(|x| format!("{x}")).collect();
            let _ = writeln!(s, "{},{p:.4}", row.join(","));
        }
        s
    }

    /// The pair plot of the accepted sets in normalised coordinates, `best` (normalised)
    /// marked: one panel per pair of parameters, the names on the diagonal.
    pub fn svg(&self, path: &Path, best: &[f64]) -> Result<()> {
        let d = self.names.len();
        let side = 170 * d as u32;
        write_svg(path, (side, side), |root| {
            let panels = root.split_evenly((d, d));
            for (k, panel) in panels.iter().enumerate() {
                let (i, j) = (k / d, k % d);
                if i == j {
                    panel
                        .draw(&Text::new(
                            self.names[i].clone(),
                            (10, 75),
                            ("sans-serif", 15).into_font(),
                        ))
                        .map_err(|e| svg_err(path, e))?;
                    continue;
                }
                let mut chart = ChartBuilder::on(panel)
                    .margin(4)
                    .x_label_area_size(18)
                    .y_label_area_size(26)
                    .build_cartesian_2d(0.0..1.0, 0.0..1.0)
                    .map_err(|e| svg_err(path, e))?;
                chart
                    .configure_mesh()
                    .x_labels(3)
                    .y_labels(3)
                    .disable_mesh()
                    .draw()
                    .map_err(|e| svg_err(path, e))?;
                chart
                    .draw_series(
                        (self.coords.iter())
                            .map(|u| Circle::new((u[j], u[i]), 1, BLUE.mix(0.4).filled())),
                    )
                    .map_err(|e| svg_err(path, e))?;
                chart
                    .draw_series(std::iter::once(Cross::new((best[j], best[i]), 5, RED)))
                    .map_err(|e| svg_err(path, e))?;
            }
            Ok(())
        })
    }
}
