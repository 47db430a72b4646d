//! The search, by the campaign's [`Strategy`], each in a file of its own: the surrogate's
//! sequential design ([`sequential`]) or the steps ([`steps`]). Both end through one [`Gate`]:
//! when a candidate meets the targets on its seeds and then on the held-out seeds (`accept`),
//! or at the simulation budget; a candidate met on its seeds but not on the held-out ones
//! ranks with the others by its cost. A new strategy is a file here, a [`Strategy`] variant
//! and its arm in [`search`].

mod sequential;
mod steps;

pub use steps::{MAXGAP_HOLD, MODE_STEP, RESCREENED};

use super::campaign::{Campaign, Strategy};
use super::objective::{Book, Evaluation, Objective};
use crate::error::{Error, Result};
use crate::rng::Rng;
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
    /// The sets that meet the lab with probability one half or more, where a surrogate says.
    pub region: Option<super::region::Region>,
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

/// Searches `obj` by the campaign's strategy; `accept` runs a candidate met on its seeds on
/// the held-out ones and says whether it holds there too.
pub fn search(
    obj: Objective,
    campaign: &Campaign,
    accept: &dyn Fn(&Evaluation) -> Result<bool>,
) -> Result<Search> {
    match campaign.strategy {
        Strategy::Steps => steps::search(obj, campaign, accept),
        Strategy::Surrogate => sequential::search(obj, campaign, accept),
    }
}

/// The template's normalised point, clamped into the bounds.
fn template_point(obj: &Objective) -> Vec<f64> {
    (obj.free.iter())
        .map(|f| f.coord(f.key.get(&obj.template)).clamp(0.0, 1.0))
        .collect()
}

/// The stop after `limit` candidates without a cost better beyond its seed noise.
struct Stall {
    cost: f64,
    at: usize,
    limit: usize,
}

impl Stall {
    fn new(limit: usize) -> Stall {
        Stall {
            cost: f64::INFINITY,
            at: 0,
            limit,
        }
    }

    /// Takes note of `best`, the best candidate after `evals` candidates.
    fn see(&mut self, best: &Evaluation, evals: usize) {
        if best.cost < self.cost - best.cost_noise.max(1e-3) {
            (self.cost, self.at) = (best.cost, evals);
        }
    }

    /// No better candidate for `limit` candidates, `evals` after the start.
    fn stalled(&self, evals: usize) -> bool {
        evals - self.at >= self.limit
    }
}

/// A strategy's step of a candidate toward the targets: the moved point's evaluation, or
/// `None` where it does not move.
type Stepper<'a> = &'a dyn Fn(&Evaluation) -> Result<Option<Evaluation>>;

/// The validation phase's gate, shared by the strategies: which candidates were stepped
/// toward the targets, which failed on the held-out seeds, and the check that ends the search.
struct Gate<'a> {
    accept: &'a dyn Fn(&Evaluation) -> Result<bool>,
    /// The strategy's step before a candidate is held out; `None`: the strategy has none.
    stepper: Option<Stepper<'a>>,
    rejected: std::cell::RefCell<Vec<usize>>,
    polished: std::cell::RefCell<Vec<usize>>,
}

impl<'a> Gate<'a> {
    fn new(accept: &'a dyn Fn(&Evaluation) -> Result<bool>, stepper: Option<Stepper<'a>>) -> Self {
        Gate {
            accept,
            stepper,
            rejected: Default::default(),
            polished: Default::default(),
        }
    }

    /// A candidate stepped toward the targets, once per candidate: the moved point's
    /// evaluation, or `None` when it does not move (or was stepped before).
    fn polish(&self, e: &Evaluation) -> Result<Option<Evaluation>> {
        let Some(step) = self.stepper else {
            return Ok(None);
        };
        if self.polished.borrow().contains(&e.index) {
            return Ok(None);
        }
        self.polished.borrow_mut().push(e.index);
        step(e)
    }

    /// The best-ranked candidate met on its seeds, not yet tried on the held-out ones and
    /// `worth` trying there. It is first stepped toward the centres and the target mode, and
    /// the moved point evaluated: of the two, the better one met goes on, stepped in turn
    /// until a step moves nothing or the budget is spent.
    fn held(
        &self,
        book: &Arc<Mutex<Book>>,
        worth: &dyn Fn(&Evaluation) -> Result<bool>,
    ) -> Result<Option<Evaluation>> {
        loop {
            let mut pending: Vec<Evaluation> = {
                let b = book.lock().expect("book");
                let r = self.rejected.borrow();
                b.history
                    .iter()
                    .filter(|e| standing(e, &r))
                    .cloned()
                    .collect()
            };
            pending.sort_by(|a, c| a.cost.total_cmp(&c.cost));
            let mut next = None;
            for e in pending {
                if worth(&e)? {
                    next = Some(e);
                    break;
                }
            }
            let Some(e) = next else {
                return Ok(None);
            };
            if self.polish(&e)?.is_some() {
                continue;
            }
            if (self.accept)(&e)? {
                return Ok(Some(e));
            }
            self.rejected.borrow_mut().push(e.index);
        }
    }

    /// The search's end once a candidate holds on the held-out seeds too, or once trying
    /// one has spent the budget; every candidate met on its seeds is worth trying.
    fn ended(&self, book: &Arc<Mutex<Book>>) -> Result<Option<Search>> {
        self.ended_where(book, &|_| Ok(true))
    }

    /// [`Gate::ended`], trying only the candidates `worth` it.
    fn ended_where(
        &self,
        book: &Arc<Mutex<Book>>,
        worth: &dyn Fn(&Evaluation) -> Result<bool>,
    ) -> Result<Option<Search>> {
        match self.held(book, worth) {
            Ok(Some(best)) => Ok(Some(Search {
                best,
                stop: StopReason::TargetsMet,
                region: None,
            })),
            Ok(None) => Ok(None),
            Err(e) => self.spent(book, Err(e)),
        }
    }

    /// The search's end where `r` spent the budget.
    fn spent(&self, book: &Arc<Mutex<Book>>, r: Result<()>) -> Result<Option<Search>> {
        match r {
            Ok(()) => Ok(None),
            Err(Error::BudgetSpent) => Ok(Some(Search {
                best: self.best(book),
                stop: StopReason::Budget,
                region: None,
            })),
            Err(e) => Err(e),
        }
    }

    /// The best candidate not rejected on the held-out seeds.
    fn best(&self, book: &Arc<Mutex<Book>>) -> Evaluation {
        best_of(book, &self.rejected.borrow())
    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibration::ledger::Ledger;
    use crate::protocols::failure::FailureMode;
    use std::cell::RefCell;

    /// A candidate met on its seeds, ranked by `cost`.
    fn met(index: usize, cost: f64) -> Evaluation {
        Evaluation {
            index,
            params: vec![index as f64],
            runs: Vec::new(),
            stats: Default::default(),
            mode: FailureMode::CentralMultiple,
            cost,
            cost_noise: 0.0,
            meets: true,
            judged: Vec::new(),
        }
    }

    /// The gate holds out the best-ranked candidate worth it, passing over a better-ranked
    /// one that is not, and holds out none that fails; asked to try every one (the stall), it
    /// tries the best of those still standing.
    #[test]
    fn the_gate_holds_out_only_the_candidates_worth_it() {
        let book = Arc::new(Mutex::new(Book {
            history: vec![met(0, 0.1), met(1, 0.2), met(2, 0.3)],
            ..Book::new(Ledger::memory(), None, 0)
        }));
        let tried = RefCell::new(Vec::new());
        let accept = |e: &Evaluation| {
            tried.borrow_mut().push(e.index);
            Ok(e.index == 0)
        };
        let gate = Gate::new(&accept, None);
        let worth = |e: &Evaluation| Ok(e.index == 1);
        assert!(gate.ended_where(&book, &worth).unwrap().is_none());
        assert_eq!(*tried.borrow(), vec![1]);
        let done = gate.ended(&book).unwrap().expect("held out");
        assert_eq!(done.best.index, 0);
        assert_eq!(*tried.borrow(), vec![1, 0]);
    }
}
