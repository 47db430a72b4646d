//! The `steps` strategy: a Latin-hypercube design over the bounds screened on the first seed
//! (its best points screened again with their strengths scaled to the target), a warm start
//! from the best design point (or from the template without a design) that moves the
//! strengths, the platen coupling and the bond size toward the targets they carry ([`step`]),
//! then argmin's Nelder-Mead over the normalised free parameters, whose best candidate is
//! stepped so once as well. A candidate met on its seeds is stepped toward the centres and the
//! target mode before its held-out check, and the better of the two goes on (stepped in turn,
//! until a step moves nothing). It also stops when nothing improves beyond the cost's seed
//! noise.

use super::{argmin_err, latin_hypercube, template_point, Gate, Search, Stall, StopReason};
use crate::calibration::campaign::Campaign;
use crate::calibration::free::{coords, Key, STRENGTHS};
use crate::calibration::objective::{score, Evaluation, Objective};
use crate::error::{Error, Result};
use crate::io::config::Config;
use crate::measure::{FailureMode, Measure};
use argmin::core::{IterState, Problem, Solver, State};
use argmin::solver::neldermead::NelderMead;

/// Runs the design, the warm start and the Nelder-Mead loop on `obj`.
pub(super) fn search(
    obj: Objective,
    campaign: &Campaign,
    accept: &dyn Fn(&Evaluation) -> Result<bool>,
) -> Result<Search> {
    let book = obj.book.clone();
    let template = template_point(&obj);
    let mut u0 = match campaign.design_points() {
        0 => template,
        _ => design(&obj, campaign, template)?,
    };
    let probe = obj.clone();
    let stepper = |e: &Evaluation| match step(
        &probe,
        e,
        &coords(&probe.free, &e.params),
        Some(BRANCH_SLOPE),
    ) {
        Some(v) => probe.evaluate(&v).map(Some),
        None => Ok(None),
    };
    let gate = Gate::new(accept, Some(&stepper));
    if campaign.warm_start {
        warm_start(&obj, &mut u0)?;
        if let Some(done) = gate.ended(&book)? {
            return Ok(done);
        }
    }
    let simplex = simplex(&u0, campaign.simplex_step);
    // The vertices are independent: run all their seeds in one batch so every core is busy;
    // Nelder-Mead then reads them back from the ledger. Past the budget, it stops as usual.
    // argmin's `init` cannot take a failed cost, so the vertices are evaluated here first (it
    // then gets them back unchanged); a budget spent on them ends the search.
    let vertices: Vec<Config> = simplex.iter().map(|u| obj.config_at(u)).collect();
    if let Some(done) = gate.spent(&book, obj.batch(&vertices, &obj.seeds, &[]).map(|_| ()))? {
        return Ok(done);
    }
    for u in &simplex {
        if let Some(done) = gate.spent(&book, obj.evaluate(u).map(|_| ()))? {
            return Ok(done);
        }
    }
    let mut solver = NelderMead::new(simplex)
        .with_sd_tolerance(0.0)
        .map_err(|e| Error::invalid("neldermead", e.to_string()))?;
    let mut problem = Problem::new(obj);
    let (mut state, _) = solver
        .init(&mut problem, IterState::new())
        .map_err(argmin_err)?;
    state.update();
    let mut stall = Stall::new(campaign.stall_evaluations);
    let stop = loop {
        if let Some(done) = gate.ended(&book)? {
            return Ok(done);
        }
        let (best, evals) = (gate.best(&book), book.lock().expect("book").history.len());
        stall.see(&best, evals);
        // The best candidate, none met standing, is stepped toward the targets once: a
        // better point is stepped in turn, as in the warm start.
        match gate.polish(&best) {
            Ok(Some(_)) => continue,
            Ok(None) => {}
            Err(Error::BudgetSpent) => break StopReason::Budget,
            Err(e) => return Err(e),
        }
        if stall.stalled(evals) {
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
        best: gate.best(&book),
        stop,
        region: None,
    })
}

/// The design phase: a Latin hypercube over the bounds and the template's point `template`,
/// screened on the first seed; the points ranked best once scaled to the target strength (the
/// cheap axis) screened again so scaled. The start: the best of all.
fn design(obj: &Objective, campaign: &Campaign, template: Vec<f64>) -> Result<Vec<f64>> {
    let mut points = latin_hypercube(campaign.design_points(), obj.free.len(), obj.seeds[0]);
    points.push(template);
    let mut screened = obj.screen(&points, &[])?;
    let mut ranked: Vec<(f64, Vec<f64>)> = screened
        .iter()
        .zip(&points)
        .filter_map(|(e, u)| strength_scaled(obj, e, u))
        .collect();
    ranked.sort_by(|a, b| a.0.total_cmp(&b.0));
    let again: Vec<Vec<f64>> = ranked.into_iter().take(RESCREENED).map(|r| r.1).collect();
    if !again.is_empty() {
        screened.extend(obj.screen(&again, &[])?);
        points.extend(again);
    }
    let best = (0..points.len())
        .min_by(|&a, &b| screened[a].cost.total_cmp(&screened[b].cost))
        .expect("a design point");
    Ok(points.swap_remove(best))
}

/// The initial simplex from the bounds: `u0` plus one step `h` along each axis, turned back
/// inward where it would leave [0, 1].
fn simplex(u0: &[f64], h: f64) -> Vec<Vec<f64>> {
    let mut simplex = vec![u0.to_vec()];
    for k in 0..u0.len() {
        let mut v = u0.to_vec();
        v[k] = if v[k] + h <= 1.0 { v[k] + h } else { v[k] - h };
        simplex.push(v);
    }
    simplex
}

/// Design points screened again with their strengths scaled to the target.
pub const RESCREENED: usize = 4;

/// The strength axis of design point `u`, evaluated as `e`: the bond strengths (PBN_S,
/// PBS_S) scaled by the target strength's centre over the point's strength, within their
/// bounds, and the cost the point would have there if force and displacement scaled alike
/// (a brittle network's curve is self-similar in the bond strengths; the platen contact's
/// toe does not scale, so this only ranks). `None` without a strength target, free strengths,
/// or a measured strength.
fn strength_scaled(obj: &Objective, e: &Evaluation, u: &[f64]) -> Option<(f64, Vec<f64>)> {
    let centre = obj.targets.get(Measure::TensileStrength)?.centre();
    let x = e.strength().0;
    if !(x > 0.0 && x.is_finite() && by_strength(obj)) {
        return None;
    }
    // The ratio the bounds allow, the same for every strength.
    let mut k = centre / x;
    for (f, &v) in obj.free.iter().zip(u) {
        if STRENGTHS.contains(&f.key) {
            k = k.clamp(f.min / f.value(v), f.max / f.value(v));
        }
    }
    let scaled: Vec<_> = e
        .runs
        .iter()
        .map(|r| {
            let mut r = r.clone();
            for m in [
                Measure::TensileStrength,
                Measure::PeakDisplacement,
                Measure::Ucs,
            ] {
                if let Some(v) = r.values.get_mut(&m) {
                    *v *= k;
                }
            }
            r
        })
        .collect();
    let cost = score(&scaled, &obj.targets, &obj.weights).0;
    let v: Vec<f64> = obj
        .free
        .iter()
        .zip(u)
        .map(|(f, &v)| {
            if STRENGTHS.contains(&f.key) {
                f.coord(f.value(v) * k).clamp(0.0, 1.0)
            } else {
                v
            }
        })
        .collect();
    Some((cost, v))
}

/// Warm-start evaluations at most.
const WARM_STEPS: usize = 4;

/// The mode's step toward the target mode, in normalised coordinates: SFA takes it, MAXGAP
/// what SFA's bound leaves.
pub const MODE_STEP: f64 = 0.3;

/// The share of seeds in the target mode below which the mode's step acts: at a share of 3/4
/// the mode is the most frequent on 8 held-out seeds 89 % of the time (binomial, 5 or more of
/// 8), at 3/5 only 59 %.
const MODE_SHARE: f64 = 0.75;

/// The bond strengths times exp(MAXGAP_HOLD ΔMAXGAP) hold the disc strength when MAXGAP
/// moves by ΔMAXGAP [mm]: d ln(strength) / d MAXGAP = −0.585 per mm, the slope of a linear
/// fit over centrally splitting screening runs (docs/calibration.md, "The recovery study").
pub const MAXGAP_HOLD: f64 = 0.585;

/// The first guess of the slope of ln(displacement / strength) over ln SFP: half the travel
/// in the platen contacts.
const BRANCH_SLOPE: f64 = -0.5;

/// One step of candidate `e`, at normalised point `u`, toward every target by the parameter
/// that carries it; `None` when nothing moves by 3 % or more.
/// - Ratio updates (MatDEM style): at fixed geometry the disc strength is proportional to the
///   bond strengths (PBN_S, PBS_S), and E to the bond stiffness PBN; each group is scaled by
///   the target's centre over the measured mean. Without an E target, a records' ramp
///   stiffness is the one PBN (or, with PBN held and no displacement target, SFP) is scaled
///   to: the other compliance in series makes the ramp grow less than either, so the step
///   falls short, never past.
/// - The loading branch by the platen coupling, when `slope` is given: at a given strength
///   the displacement at peak is set by the stiffness in series, rock and platen contacts, so
///   ln(displacement / strength) is stepped to the targets' ratio along ln SFP with `slope`,
///   by a factor of 3 at most. Where the strengths are not free, ln(displacement) is stepped
///   to its centre.
/// - The mode by the bond size at a fixed strength: when fewer than [`MODE_SHARE`] of the
///   seeds split in the target mode `central-multiple` and the others mostly `central` (or the
///   reverse), SFA steps up (down) by [`MODE_STEP`] of its range and the strengths by the
///   square of its inverse ratio, since the disc strength goes with PBN_S SFA² (a bond's force
///   at break is its strength times its area). What SFA's bound leaves of the step, MAXGAP
///   takes, down (up) by the same share of its range, the strengths held by [`MAXGAP_HOLD`]:
///   more bonds at a fixed strength split `central-multiple` more often. The evidence for
///   both steps, and the rocks it was found on, is in docs/calibration.md.
fn step(obj: &Objective, e: &Evaluation, u: &[f64], slope: Option<f64>) -> Option<Vec<f64>> {
    let free = |keys: &[Key]| obj.free.iter().any(|f| keys.contains(&f.key));
    let centre = |m: Measure| obj.targets.get(m).map(|t| t.centre());
    let usable = |x: f64| x > 0.0 && x.is_finite();
    let mut v = u.to_vec();
    let mut moved = false;
    let mut scale = |keys: &[Key], ratio: f64, v: &mut [f64]| {
        for (f, x) in obj.free.iter().zip(v.iter_mut()) {
            if keys.contains(&f.key) {
                *x = f.coord(f.value(*x) * ratio).clamp(0.0, 1.0);
                moved = true;
            }
        }
    };
    // A records' ramp without E: PBN where it is free, else SFP where no displacement
    // target steps it already.
    let stiffness = if obj.targets.get(Measure::YoungsModulus).is_some() {
        (Measure::YoungsModulus, &[Key::Pbn][..])
    } else if free(&[Key::Pbn]) || branch_target(obj).is_some() {
        (Measure::RampModulus, &[Key::Pbn][..])
    } else {
        (Measure::RampModulus, &[Key::Sfp][..])
    };
    for (m, keys) in [(Measure::TensileStrength, STRENGTHS), stiffness] {
        let x = e.stat(m).0;
        let target = centre(m).filter(|_| free(keys));
        if let Some(c) = target.filter(|c| usable(x) && (c / x - 1.0).abs() >= 0.03) {
            scale(keys, c / x, &mut v);
        }
    }
    // The mode's step, in normalised units: SFA takes it, MAXGAP what SFA's bound leaves.
    let mut left = mode_direction(obj, e) * MODE_STEP;
    let at = |key: Key| (obj.free.iter().position(|f| f.key == key)).filter(|_| free(STRENGTHS));
    if let Some(k) = at(Key::Sfa).filter(|_| left != 0.0) {
        let (u0, was) = (v[k], obj.free[k].value(v[k]));
        v[k] = (v[k] + left).clamp(0.0, 1.0);
        left -= v[k] - u0;
        let now = obj.free[k].value(v[k]);
        if (now / was - 1.0).abs() >= 1e-3 {
            scale(STRENGTHS, (was / now).powi(2), &mut v);
        }
    }
    if let Some(k) = at(Key::Maxgap).filter(|_| left.abs() > 1e-9) {
        let was = obj.free[k].value(v[k]);
        v[k] = (v[k] - left).clamp(0.0, 1.0);
        let change = obj.free[k].value(v[k]) - was;
        if change.abs() >= 1e-3 {
            scale(STRENGTHS, (MAXGAP_HOLD * change).exp(), &mut v);
        }
    }
    let sfp = free(&[Key::Sfp]);
    if let (Some(slope), Some(want), Some(q)) = (slope, branch_target(obj), branch(obj, e)) {
        if sfp && (want - q).abs() >= 0.03 {
            let step = ((want - q) / slope).clamp(-3f64.ln(), 3f64.ln());
            scale(&[Key::Sfp], step.exp(), &mut v);
        }
    }
    moved.then_some(v)
}

/// The strength target carries the loading branch: it is given and the strengths are free.
fn by_strength(obj: &Objective) -> bool {
    obj.targets.get(Measure::TensileStrength).is_some()
        && obj.free.iter().any(|f| STRENGTHS.contains(&f.key))
}

/// The loading branch's target: ln(displacement / strength) of the centres, or
/// ln(displacement) where the strength does not carry it ([`by_strength`]).
fn branch_target(obj: &Objective) -> Option<f64> {
    let d = obj.targets.get(Measure::PeakDisplacement)?.centre();
    let s = (obj.targets.get(Measure::TensileStrength))
        .filter(|_| by_strength(obj))
        .map_or(1.0, |t| t.centre());
    Some((d / s).ln())
}

/// The loading branch of `e`, as [`branch_target`] takes it of the centres.
fn branch(obj: &Objective, e: &Evaluation) -> Option<f64> {
    let (d, s) = (e.displacement().0, e.strength().0);
    let s = if by_strength(obj) { s } else { 1.0 };
    (d > 0.0 && d.is_finite() && s > 0.0 && s.is_finite()).then(|| (d / s).ln())
}

/// Which way the mode's step goes: +1 (SFA up, then MAXGAP down) when the target is
/// `central-multiple`, fewer than [`MODE_SHARE`] of `e`'s seeds split so and the others
/// mostly `central`; −1 in the reverse case; else 0.
fn mode_direction(obj: &Objective, e: &Evaluation) -> f64 {
    let Some(target) = obj.targets.failure_mode else {
        return 0.0;
    };
    let modes: Vec<FailureMode> = (e.runs.iter().filter(|r| r.error.is_none()))
        .map(|r| r.failure_mode)
        .collect();
    let share = modes.iter().filter(|&&m| m == target).count() as f64 / modes.len().max(1) as f64;
    let other = FailureMode::most_frequent(modes.into_iter().filter(|&m| m != target));
    match (target, other) {
        _ if share >= MODE_SHARE => 0.0,
        (FailureMode::CentralMultiple, Some(FailureMode::Central)) => 1.0,
        (FailureMode::Central, Some(FailureMode::CentralMultiple)) => -1.0,
        _ => 0.0,
    }
}

/// The warm start from `u0`: [`step`] a few times, the loading branch's slope along ln SFP
/// the secant of the steps so far ([`BRANCH_SLOPE`] first). A step that leaves the branch
/// further from its target is taken back, and SFP stays. It stops when a candidate meets its
/// targets or nothing moves.
fn warm_start(obj: &Objective, u0: &mut Vec<f64>) -> Result<()> {
    let sfp = obj.free.iter().position(|f| f.key == Key::Sfp);
    let want = branch_target(obj);
    let mut slope = Some(BRANCH_SLOPE).filter(|_| sfp.is_some() && want.is_some());
    // ln SFP, the branch and SFP's coordinate at the last evaluation.
    let mut last: Option<(f64, f64, f64)> = None;
    for _ in 0..WARM_STEPS {
        let e = obj.evaluate(u0)?;
        if e.meets {
            break;
        }
        let mut back = None;
        if let (Some(k), Some(want), Some(q), Some(_)) = (sfp, want, branch(obj, &e), slope) {
            let ln_sfp = obj.free[k].value(u0[k]).ln();
            match last {
                // The last step went the wrong way: back to where it was, and no more.
                Some((_, q0, u)) if (want - q).abs() > (want - q0).abs() => {
                    back = Some(u);
                    slope = None;
                }
                _ => {
                    if let Some((l0, q0, _)) = last.filter(|(l0, ..)| (ln_sfp - l0).abs() > 1e-3) {
                        slope = Some(((q - q0) / (ln_sfp - l0)).clamp(-1.0, -0.05));
                    }
                    last = Some((ln_sfp, q, u0[k]));
                }
            }
        }
        let moved = step(obj, &e, u0, slope);
        let done = moved.is_none();
        if let Some(v) = moved {
            *u0 = v;
        }
        if let (Some(k), Some(u)) = (sfp, back) {
            u0[k] = u;
        }
        if done {
            break;
        }
    }
    Ok(())
}
