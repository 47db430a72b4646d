//! The surrogate's sequential design: the template on every search seed and a Latin hypercube
//! on the first, then one candidate at a time where the surrogate ([`Surrogate`]), refitted
//! on every run so far, gives the met rule its highest probability, or its highest were each
//! prediction one of its own standard deviations nearer the target (the campaign's
//! [`Acquisition`](crate::calibration::campaign::Acquisition)). That point is found on the
//! surrogate: a seeded cloud of points ranked by it, the best few polished by argmin's
//! Nelder-Mead. A candidate met on its seeds goes on to the held-out seeds only where the
//! surrogate, fitted on its runs too, puts it in the region (p ≥ [`ACCEPT`]); at the stall the
//! best such candidate goes on regardless. The search ends through the [`Gate`], or after
//! `stall_evaluations` candidates without a cost better beyond its seed noise, and reports the
//! [`Region`] of the sets the last surrogate accepts.

use super::{latin_hypercube, template_point, Gate, Search, Stall, StopReason};
use crate::calibration::campaign::{Campaign, SeedScatter};
use crate::calibration::free::coords;
use crate::calibration::objective::{Book, Evaluation, Objective};
use crate::calibration::region::{Region, ACCEPT};
use crate::calibration::surrogate::Surrogate;
use crate::error::Result;
use crate::io::config::Config;
use argmin::core::{CostFunction, Executor};
use argmin::solver::neldermead::NelderMead;
use std::sync::{Arc, Mutex};

/// Points of the cloud the surrogate ranks for each candidate.
const CLOUD: usize = 2048;
/// Points of the cloud that finds the region.
const REGION_CLOUD: usize = 8192;
/// Of the ranked cloud, the best this many are polished by Nelder-Mead on the surrogate.
const STARTS: usize = 4;
/// Nelder-Mead's first step on the surrogate (normalised units) and its iterations: the
/// surrogate is smooth and cheap, so a small simplex run to convergence.
const POLISH_STEP: f64 = 0.05;
const POLISH_ITERS: u64 = 300;
/// A point within this (largest normalised coordinate) of a candidate run on every search
/// seed is that candidate again: the next start is taken instead.
const SAME: f64 = 1e-3;

/// Runs the sequential design on `obj`; `accept` as in [`super::search`].
pub fn search(
    obj: Objective,
    campaign: &Campaign,
    accept: &dyn Fn(&Evaluation) -> Result<bool>,
) -> Result<Search> {
    let book = obj.book.clone();
    let gate = Gate::new(accept, None);
    let held = campaign.validation_seeds.len();
    let d = obj.free.len();
    let template = template_point(&obj);
    let mut design = latin_hypercube(campaign.design_points(), d, obj.seeds[0]);
    design.push(template.clone());
    let ended = |done: Search| finish(done, &obj, &book, campaign.scatter(), held);
    // The design on the first seed, in one batch; the template on the others, so the
    // surrogate starts with the seeds' scatter (run beside the design, used next).
    let others: Vec<_> = (obj.seeds[1..].iter())
        .map(|&seed| Config {
            seed,
            ..obj.config_at(&template)
        })
        .collect();
    if let Some(done) = gate.spent(&book, obj.screen(&design, &others).map(|_| ()))? {
        return ended(done);
    }
    if let Some(done) = gate.spent(&book, obj.evaluate(&template).map(|_| ()))? {
        return ended(done);
    }
    let mut stall = Stall::new(campaign.stall_evaluations);
    let lift = campaign.acquisition().lift();
    for round in 1u64.. {
        let s = Surrogate::fit(
            &obj.free,
            &obj.targets,
            &samples(&book),
            campaign.scatter(),
            held,
        )?;
        // A candidate met on its seeds is held out where this surrogate, fitted on its runs
        // too, puts it in the region: the held-out seeds more likely meet than not.
        let worth = |e: &Evaluation| -> Result<bool> {
            Ok(s.log_p(&[coords(&obj.free, &e.params)])?[0] >= ACCEPT.ln())
        };
        if let Some(done) = gate.ended_where(&book, &worth)? {
            return ended(done);
        }
        let (best, evals) = (gate.best(&book), book.lock().expect("book").history.len());
        stall.see(&best, evals);
        if stall.stalled(evals) {
            // Stalled: the best candidate met on its seeds is tried whatever the surrogate says.
            if let Some(done) = gate.ended(&book)? {
                return ended(done);
            }
            return ended(Search {
                best: gate.best(&book),
                stop: StopReason::NoImprovement,
                region: None,
            });
        }
        let cloud = latin_hypercube(CLOUD, d, obj.seeds[0].wrapping_add(round));
        let u = next(&s, &cloud, &candidates(&obj, &book), lift)?;
        if let Some(done) = gate.spent(&book, obj.evaluate(&u).map(|_| ()))? {
            return ended(done);
        }
    }
    unreachable!("the rounds end through the gate, the stall or the budget")
}

/// `done` with the region of the surrogate fitted on every run, found from a cloud over the
/// bounds, the candidates and the cloud's best point polished.
fn finish(
    mut done: Search,
    obj: &Objective,
    book: &Arc<Mutex<Book>>,
    scatter: SeedScatter,
    held: usize,
) -> Result<Search> {
    let s = Surrogate::fit(&obj.free, &obj.targets, &samples(book), scatter, held)?;
    let seed = obj.seeds[0].wrapping_add(u64::MAX / 2);
    let mut ranked = latin_hypercube(REGION_CLOUD, obj.free.len(), seed);
    ranked.push(next(&s, &ranked, &[], 0.0)?);
    ranked.extend(candidates(obj, book));
    done.region = Some(Region::of(&s, &obj.free, &ranked, seed)?);
    Ok(done)
}

/// Every evaluation so far: the candidates, then the design points no candidate repeats.
fn samples(book: &Arc<Mutex<Book>>) -> Vec<Evaluation> {
    let b = book.lock().expect("book");
    let mut all = b.history.clone();
    all.extend(
        (b.screened.iter())
            .filter(|s| !b.history.iter().any(|e| e.params == s.params))
            .cloned(),
    );
    all
}

/// The normalised points of the candidates run on every search seed.
fn candidates(obj: &Objective, book: &Arc<Mutex<Book>>) -> Vec<Vec<f64>> {
    let b = book.lock().expect("book");
    (b.history.iter())
        .map(|e| coords(&obj.free, &e.params))
        .collect()
}

/// The point of `cloud`, polished on the surrogate, where the met rule most probably holds,
/// each prediction moved `lift` sd toward its target, other than the candidates `run`.
fn next(s: &Surrogate, cloud: &[Vec<f64>], run: &[Vec<f64>], lift: f64) -> Result<Vec<f64>> {
    let lp = s.log_p_lifted(cloud, lift)?;
    let mut order: Vec<usize> = (0..cloud.len()).collect();
    order.sort_by(|&a, &b| lp[b].total_cmp(&lp[a]));
    let fresh = |u: &[f64]| {
        !run.iter()
            .any(|r| r.iter().zip(u).all(|(a, b)| (a - b).abs() < SAME))
    };
    let mut best: Option<(f64, Vec<f64>)> = None;
    for &i in order.iter().take(STARTS) {
        let (u, v) = polish(s, &cloud[i], lift)?;
        if fresh(&u) && best.as_ref().is_none_or(|b| v > b.0) {
            best = Some((v, u));
        }
    }
    Ok(match best {
        Some((_, u)) => u,
        None => (order.iter().map(|&i| &cloud[i]))
            .find(|u| fresh(u))
            .unwrap_or(&cloud[order[0]])
            .clone(),
    })
}

/// Nelder-Mead from `u0` on −ln P(met) (lifted by `lift`), inside the unit box: the point and
/// its ln P.
fn polish(s: &Surrogate, u0: &[f64], lift: f64) -> Result<(Vec<f64>, f64)> {
    let mut simplex = vec![u0.to_vec()];
    for k in 0..u0.len() {
        let mut v = u0.to_vec();
        v[k] += if v[k] + POLISH_STEP <= 1.0 {
            POLISH_STEP
        } else {
            -POLISH_STEP
        };
        simplex.push(v);
    }
    let solver = NelderMead::new(simplex)
        .with_sd_tolerance(1e-9)
        .map_err(super::argmin_err)?;
    let r = Executor::new(OnSurrogate(s, lift), solver)
        .configure(|st| st.max_iters(POLISH_ITERS))
        .run()
        .map_err(super::argmin_err)?;
    let u: Vec<f64> = (r.state.best_param.clone())
        .unwrap_or_else(|| u0.to_vec())
        .iter()
        .map(|x| x.clamp(0.0, 1.0))
        .collect();
    let v = s.log_p_lifted(std::slice::from_ref(&u), lift)?[0];
    Ok((u, v))
}

/// −ln P(met) on the surrogate, lifted by the second field, the point clamped into the box
/// and its distance outside added, so the simplex turns back.
struct OnSurrogate<'a>(&'a Surrogate, f64);

impl CostFunction for OnSurrogate<'_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, u: &Vec<f64>) -> std::result::Result<f64, argmin::core::Error> {
        let inside: Vec<f64> = u.iter().map(|x| x.clamp(0.0, 1.0)).collect();
        let outside: f64 = u.iter().zip(&inside).map(|(a, b)| (a - b).powi(2)).sum();
        let lp = self.0.log_p_lifted(&[inside], self.1)?[0];
        Ok(-lp.max(-1e300) + 1e3 * outside)
    }
}
