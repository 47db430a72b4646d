//! The search: a ratio warm start of the strengths, then argmin's Nelder-Mead over the
//! normalised free parameters, stopped when a candidate meets the targets, when nothing
//! improves beyond the cost's seed noise, or at the simulation budget.

use super::campaign::{Campaign, Key};
use super::objective::{Book, Evaluation, Objective};
use crate::error::{Error, Result};
use crate::io::config::Config;
use crate::protocols::measure::Measure;
use argmin::core::{IterState, Problem, Solver, State};
use argmin::solver::neldermead::NelderMead;
use serde::Serialize;
use std::sync::{Arc, Mutex};

/// Why the search stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum StopReason {
    /// A candidate met every target beyond the seed spread.
    TargetsMet,
    /// No improvement beyond noise for `stall_evaluations` candidates.
    NoImprovement,
    /// The simulation budget is spent.
    Budget,
}

/// A search's result.
pub struct Search {
    /// Best candidate.
    pub best: Evaluation,
    /// Why it stopped.
    pub stop: StopReason,
}

/// Runs the warm start and the Nelder-Mead loop on `obj`.
pub fn search(obj: Objective, campaign: &Campaign) -> Result<Search> {
    let n = obj.free.len();
    let book = obj.book.clone();
    let mut u0: Vec<f64> = obj
        .free
        .iter()
        .map(|f| f.coord(f.key.get(&obj.template)).clamp(0.0, 1.0))
        .collect();
    if campaign.warm_start {
        // Ratio updates (MatDEM style): at fixed geometry the disc strength is proportional
        // to the bond strengths (PBN_S, PBS_S) and Young's modulus to the bond stiffness
        // PBN, so each free group with a target is scaled by target centre / measured mean.
        const GROUPS: [(Measure, &[Key]); 2] = [
            (
                Measure::TensileStrength,
                &[Key::PbnS, Key::PbsS, Key::Strengths],
            ),
            (Measure::YoungsModulus, &[Key::Pbn]),
        ];
        let groups: Vec<(Measure, f64, &[Key])> = GROUPS
            .iter()
            .filter(|(_, keys)| obj.free.iter().any(|f| keys.contains(&f.key)))
            .filter_map(|(m, keys)| Some((*m, obj.targets.get(*m)?.centre(), *keys)))
            .collect();
        for _ in 0..2 {
            if groups.is_empty() {
                break;
            }
            let e = obj.evaluate(&u0)?;
            let mut moved = false;
            for (m, centre, keys) in &groups {
                let x = e.stat(*m).0;
                let ratio = centre / x;
                if e.meets || x <= 0.0 || !x.is_finite() || (ratio - 1.0).abs() < 0.03 {
                    continue;
                }
                for (f, u) in obj.free.iter().zip(u0.iter_mut()) {
                    if keys.contains(&f.key) {
                        *u = f.coord(f.value(*u) * ratio).clamp(0.0, 1.0);
                        moved = true;
                    }
                }
            }
            if !moved {
                break;
            }
        }
        if best_of(&book).meets {
            return Ok(Search {
                best: best_of(&book),
                stop: StopReason::TargetsMet,
            });
        }
    }
    // Initial simplex from the bounds: the start plus one step along each axis, turned back
    // inward where it would leave [0, 1].
    let h = campaign.simplex_step;
    let mut simplex = vec![u0.clone()];
    for k in 0..n {
        let mut v = u0.clone();
        v[k] = if v[k] + h <= 1.0 { v[k] + h } else { v[k] - h };
        simplex.push(v);
    }
    // The vertices are independent: run all their seeds in one batch so every core is busy;
    // Nelder-Mead then reads them back from the ledger. Past the budget, it stops as usual.
    let vertices: Vec<Config> = simplex.iter().map(|u| obj.config_at(u)).collect();
    match obj.batch(&vertices, &obj.seeds) {
        Ok(_) | Err(Error::BudgetSpent) => {}
        Err(e) => return Err(e),
    }
    let mut solver = NelderMead::new(simplex)
        .with_sd_tolerance(0.0)
        .map_err(|e| Error::invalid("neldermead", e.to_string()))?;
    let mut problem = Problem::new(obj);
    let (mut state, _) = solver
        .init(&mut problem, IterState::new())
        .map_err(argmin_err)?;
    state.update();
    let mut best_cost = f64::INFINITY;
    let mut best_at = 0usize;
    let stop = loop {
        let (best, evals) = (best_of(&book), book.lock().expect("book").history.len());
        if best.meets {
            break StopReason::TargetsMet;
        }
        if best.cost < best_cost - best.cost_noise.max(1e-3) {
            best_cost = best.cost;
            best_at = evals;
        }
        if evals - best_at >= campaign.stall_evaluations {
            break StopReason::NoImprovement;
        }
        let (s, _) = match solver.next_iter(&mut problem, state) {
            Ok(next) => next,
            Err(e) => match argmin_err(e) {
                Error::BudgetSpent => break StopReason::Budget,
                other => return Err(other),
            },
        };
        state = s;
        state.update();
        state.increment_iter();
    };
    Ok(Search {
        best: best_of(&book),
        stop,
    })
}

/// The best candidate evaluated so far (at least one has been).
fn best_of(book: &Arc<Mutex<Book>>) -> Evaluation {
    let b = book.lock().expect("book");
    b.history
        .iter()
        .min_by(|a, c| rank(a).total_cmp(&rank(c)))
        .cloned()
        .expect("at least one evaluation")
}

/// Orders candidates: those meeting the targets first (closest to the centres), then by cost.
fn rank(e: &Evaluation) -> f64 {
    if e.meets {
        e.cost - 1.0
    } else {
        e.cost
    }
}

fn argmin_err(e: argmin::core::Error) -> Error {
    match e.downcast::<Error>() {
        Ok(err) => err,
        Err(other) => Error::invalid("calibration", other.to_string()),
    }
}
