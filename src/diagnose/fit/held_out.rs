//! The held-out gain: each specimen's residual predicted by the model alone and by its
//! extension, each fitted to the other specimens (leave-one-out), scored by its predictive
//! density.

use super::{fit, rms, Fitted, Model, Residual, Shape};
use serde::Serialize;

/// The gain of an extension on specimens held out from its fit (leave-one-out).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct HeldOut {
    /// Mean held-out deviance gain per specimen, 2 (ln p_extension − ln p_model): > 0 when
    /// the extension predicts a specimen it has not seen the better.
    pub gain: f64,
    /// Its standard error over the specimens.
    pub se: f64,
    /// RMS held-out error of the model alone's mean prediction, in the residuals' units.
    pub rms_before: f64,
    /// RMS held-out error of the extension's mean prediction.
    pub rms_after: f64,
    /// Specimens held out, one at a time.
    pub n: usize,
}

/// The most degrees of freedom a mixture's carriers' part predicts with: a carrier's effect
/// (a record's own seating travel, set by its ends and its machine's pre-load, not by the
/// rock) is told by the others in its scale, not in its value, so the prediction keeps a
/// heavy tail however many carriers there are.
const CARRIER_DF: f64 = 2.0;

/// `model` fitted to `rest` to predict a residual it has not seen: Student's t with as many
/// degrees of freedom as values informed each part, less its mean's parameters (the
/// predictive of a Gaussian whose variance is estimated; a mixture's carriers are the values
/// in its carriers' part).
fn predictive(rest: &[Residual], model: Model) -> Fitted {
    let mut f = fit(rest, model);
    let n = rest.len() as f64;
    let own = match model.shape {
        Shape::Zero | Shape::Mixture => 0.0,
        Shape::Trend => 2.0,
        _ => 1.0,
    };
    let tau = if model.scatter { 1.0 } else { 0.0 };
    let carriers = f.resp.iter().sum::<f64>();
    f.df_cap = if model.scatter || model.shape == Shape::Mixture {
        (
            (n - own - tau).max(1.0),
            (carriers - 1.0).clamp(1.0, CARRIER_DF),
        )
    } else {
        (f64::INFINITY, f64::INFINITY)
    };
    f
}

/// Leave-one-out over the residuals: each predicted by `null` and by `alt` fitted to the
/// others (at least 3 in all).
pub(super) fn held_out(d: &[Residual], null: Model, alt: Model) -> Option<HeldOut> {
    if d.len() < 3 {
        return None;
    }
    let (mut gains, mut e0, mut e1) = (vec![], vec![], vec![]);
    for i in 0..d.len() {
        let rest: Vec<Residual> = d
            .iter()
            .enumerate()
            .filter(|&(j, _)| j != i)
            .map(|(_, p)| *p)
            .collect();
        let (f0, f1) = (predictive(&rest, null), predictive(&rest, alt));
        let p = &d[i];
        gains.push(2.0 * (f1.ln_p(alt.shape, p) - f0.ln_p(null.shape, p)));
        e0.push(p.r - f0.mean(null.shape, p.x));
        e1.push(p.r - f1.mean(alt.shape, p.x));
    }
    let (gain, sd) = crate::math::mean_sd(&gains);
    Some(HeldOut {
        gain,
        se: sd / (gains.len() as f64).sqrt(),
        rms_before: rms(e0.into_iter()),
        rms_after: rms(e1.into_iter()),
        n: d.len(),
    })
}
