//! How the forward solver's answer changes with the log multipliers: central differences of
//! the cuff SBP and DBP, the central SBP and the CO in theta = (ln lambda_u, ln lambda_RT,
//! ln lambda_CT), six periodic forward solves of the problem's tree (run two at a time with
//! rayon) and one at the point itself, unless the caller has solved it already
//! ([`sensitivity_around`]: the physics check's re-solve). The six moved points' outputs are
//! kept: the optimality check compares the answer with them without solving again.

use hemopinn_models::Tree;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::TrainError;
use crate::classical::solve;
use crate::problem::Lambdas;

/// Forward solves of one [`sensitivity()`].
pub const SOLVES: usize = 7;

/// Step in each ln lambda of the central differences.
pub const LOG_STEP: f64 = 0.01;

/// The outputs that the posterior and its intervals need, in this order.
pub const OUTPUTS: [&str; 4] = ["cuff_sbp_mmhg", "cuff_dbp_mmhg", "central_sbp_mmhg", "co_l_min"];

/// The forward solver's outputs at one point and their derivatives there.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sensitivity {
    /// Where: the multipliers.
    pub lambdas: Lambdas,
    /// Cuff SBP, cuff DBP, central SBP (mmHg) and CO (L/min) at `lambdas` ([`OUTPUTS`]).
    pub values: [f64; 4],
    /// d output / d ln lambda: row per output ([`OUTPUTS`]), column per multiplier (u, RT,
    /// CT).
    pub jacobian: [[f64; 3]; 4],
    /// The outputs at the moved points: per multiplier (u, RT, CT), at lambda x e^-step and x
    /// e^+step ([`LOG_STEP`]; zeros in records that predate it).
    #[serde(default)]
    pub moved: [[[f64; 4]; 2]; 3],
}

/// The multipliers `l` with multiplier `k` (u, RT, CT) moved by `sign` [`LOG_STEP`] in its log.
pub fn moved(l: Lambdas, k: usize, sign: f64) -> Lambdas {
    let f = (sign * LOG_STEP).exp();
    match k {
        0 => Lambdas { u: l.u * f, ..l },
        1 => Lambdas { rt: l.rt * f, ..l },
        _ => Lambdas { ct: l.ct * f, ..l },
    }
}

fn outputs(tree: &Tree, l: Lambdas) -> Option<[f64; 4]> {
    let m = solve(tree, l)?;
    let cuff = m.cuff?;
    Some([cuff.sbp_mmhg, cuff.dbp_mmhg, m.central.sbp_mmhg, m.co_l_min])
}

/// The sensitivity of the forward solver on `tree` at `l` (seven solves).
pub fn sensitivity(tree: &Tree, l: Lambdas) -> Result<Sensitivity, TrainError> {
    sensitivity_around(tree, l, None)
}

/// [`sensitivity()`] with the outputs at `l` itself given when the caller has solved there
/// ([`OUTPUTS`]; six solves then).
pub fn sensitivity_around(tree: &Tree, l: Lambdas, centre: Option<[f64; 4]>) -> Result<Sensitivity, TrainError> {
    let points: Vec<Lambdas> = std::iter::once(l)
        .chain((0..3).flat_map(|k| [moved(l, k, -1.0), moved(l, k, 1.0)]))
        .collect();
    let solved: Vec<Option<[f64; 4]>> = points
        .par_iter()
        .enumerate()
        .map(|(i, &p)| match (i, centre) {
            (0, Some(c)) => Some(c),
            _ => outputs(tree, p),
        })
        .collect();
    let failed = |p: &Lambdas| TrainError::Optimiser {
        optimiser: "sensitivity",
        message: format!(
            "the forward solve at lambda_u {:.4}, lambda_RT {:.4}, lambda_CT {:.4} failed",
            p.u, p.rt, p.ct
        ),
    };
    let mut at = Vec::with_capacity(7);
    for (p, s) in points.iter().zip(solved) {
        at.push(s.ok_or_else(|| failed(p))?);
    }
    let mut jacobian = [[0.0; 3]; 4];
    let mut moved_out = [[[0.0; 4]; 2]; 3];
    for (k, pair) in at[1..].chunks(2).enumerate() {
        for (i, row) in jacobian.iter_mut().enumerate() {
            row[k] = (pair[1][i] - pair[0][i]) / (2.0 * LOG_STEP);
        }
        moved_out[k] = [pair[0], pair[1]];
    }
    Ok(Sensitivity {
        lambdas: l,
        values: at[0],
        jacobian,
        moved: moved_out,
    })
}
