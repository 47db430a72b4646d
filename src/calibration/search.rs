//! The search: a Latin-hypercube design over the bounds screened on the first seed (the
//! global phase), a ratio warm start of the strengths from the best design point (or from
//! the template without a design), then argmin's Nelder-Mead over the normalised free
//! parameters. It stops when a candidate meets the targets on its seeds and then on the
//! held-out seeds (`accept`), when nothing improves beyond the cost's seed noise, or at the
//! simulation budget. A candidate met on its seeds but not on the held-out ones ranks
//! with the others by its cost.

use super::campaign::{Campaign, Key};
use super::objective::{Book, Evaluation, Objective};
use crate::error::{Error, Result};
use crate::io::config::Config;
use crate::protocols::measure::Measure;
use crate::rng::Rng;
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

/// `n` points of a Latin hypercube in [0, 1]^dim: each axis cut into `n` strata, each
/// stratum holding one point, the strata paired at random (seeded).
pub fn latin_hypercube(n: usize, dim: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = Rng::new(seed);
    let mut pts = vec![vec![0.0; dim]; n];
    for d in 0..dim {
        let mut strata: Vec<usize> = (0..n).collect();
        for i in (1..n).rev() {
            strata.swap(i, (rng.next_u64() % (i as u64 + 1)) as usize);
        }
        for (p, k) in pts.iter_mut().zip(strata) {
            p[d] = (k as f64 + rng.uniform()) / n as f64;
        }
    }
    pts
}

/// Runs the design, the warm start and the Nelder-Mead loop on `obj`; `accept` runs a
/// candidate met on its seeds on the held-out ones and says whether it holds there too.
pub fn search(
    obj: Objective,
    campaign: &Campaign,
    accept: &dyn Fn(&Evaluation) -> Result<bool>,
) -> Result<Search> {
    let n = obj.free.len();
    let book = obj.book.clone();
    let mut u0: Vec<f64> = obj
        .free
        .iter()
        .map(|f| f.coord(f.key.get(&obj.template)).clamp(0.0, 1.0))
        .collect();
    if campaign.design_points > 0 {
        // The template is a point of the design too: the search starts from the best.
        let mut points = latin_hypercube(campaign.design_points, n, obj.seeds[0]);
        points.push(u0.clone());
        let screened = obj.screen(&points)?;
        let best = (0..points.len())
            .min_by(|&a, &b| screened[a].cost.total_cmp(&screened[b].cost))
            .expect("a design point");
        u0 = points[best].clone();
    }
    let rejected = std::cell::RefCell::new(Vec::<usize>::new());
    // The best-ranked candidate met on its seeds and not yet tried on the held-out ones.
    let held = |book: &Arc<Mutex<Book>>| -> Result<Option<Evaluation>> {
        loop {
            let pending = {
                let b = book.lock().expect("book");
                let r = rejected.borrow();
                b.history
                    .iter()
                    .filter(|e| standing(e, &r))
                    .min_by(|a, c| a.cost.total_cmp(&c.cost))
                    .cloned()
            };
            match pending {
                None => return Ok(None),
                Some(e) if accept(&e)? => return Ok(Some(e)),
                Some(e) => rejected.borrow_mut().push(e.index),
            }
        }
    };
    // The search's end once a candidate holds on the held-out seeds too, or once trying
    // one has spent the budget.
    let ended = |book: &Arc<Mutex<Book>>| -> Result<Option<Search>> {
        match held(book) {
            Ok(Some(best)) => Ok(Some(Search {
                best,
                stop: StopReason::TargetsMet,
            })),
            Ok(None) => Ok(None),
            Err(Error::BudgetSpent) => Ok(Some(Search {
                best: best_of(book, &rejected.borrow()),
                stop: StopReason::Budget,
            })),
            Err(e) => Err(e),
        }
    };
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
        if let Some(done) = ended(&book)? {
            return Ok(done);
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
        if let Some(done) = ended(&book)? {
            return Ok(done);
        }
        let (best, evals) = (
            best_of(&book, &rejected.borrow()),
            book.lock().expect("book").history.len(),
        );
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
    let best = best_of(&book, &rejected.borrow());
    Ok(Search { best, stop })
}

/// Met on its seeds and not `rejected` on the held-out ones.
fn standing(e: &Evaluation, rejected: &[usize]) -> bool {
    e.meets && !rejected.contains(&e.index)
}

/// The best candidate evaluated so far (at least one has been): the [`standing`] ones first,
/// then by cost.
fn best_of(book: &Arc<Mutex<Book>>, rejected: &[usize]) -> Evaluation {
    let b = book.lock().expect("book");
    let met = |e: &Evaluation| standing(e, rejected);
    b.history
        .iter()
        .min_by(|a, c| met(c).cmp(&met(a)).then(a.cost.total_cmp(&c.cost)))
        .cloned()
        .expect("at least one evaluation")
}

fn argmin_err(e: argmin::core::Error) -> Error {
    match e.downcast::<Error>() {
        Ok(err) => err,
        Err(other) => Error::invalid("calibration", other.to_string()),
    }
}
