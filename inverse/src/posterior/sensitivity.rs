//! How the forward solver's answer changes with the log multipliers: central differences of
//! the cuff SBP and DBP, the central SBP and the CO in theta = (ln lambda_u, ln lambda_RT,
//! ln lambda_CT), six periodic forward solves of the problem's tree (run two at a time with
//! rayon) and one at the point itself, unless the caller has solved it already
//! ([`sensitivity_around`]: the physics check's re-solve). The six moved points' outputs are
//! kept: the optimality check compares the answer with them without solving again.
//!
//! With a measured radial beat ([`Beat`], issue 25), each solve's radial trace is aligned with
//! it too, and the aligned model beat gets its own Jacobian rows ([`RadialSensitivity`]).

use hemopinn_models::Tree;
use hemopinn_models::metrics::ClinicalMetrics;
use hemopinn_models::patient::beat::{Aligned, Beat};
use hemopinn_models::solver::{Solver, SolverConfig};
use hemopinn_models::units::pa_to_mmhg;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::InverseError;
use crate::lambdas::Lambdas;
use crate::lambdas::scaled_tree;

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
    /// The radial beat's rows, when a measured beat was given (None otherwise, and in records
    /// that predate it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radial: Option<RadialSensitivity>,
}

/// How the model's radial beat, aligned with the measured one, changes with the log
/// multipliers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RadialSensitivity {
    /// The model's calibrated, aligned beat at the point, mmHg (one value per compared phase).
    pub values: Vec<f64>,
    /// Its delay, s.
    pub delay_s: f64,
    /// RMS of model minus measured beat at the point, mmHg.
    pub rms_mmhg: f64,
    /// d value / d ln lambda (u, RT, CT), one row per compared phase, mmHg.
    pub jacobian: Vec<[f64; 3]>,
    /// RMS misfit at the moved points: per multiplier (u, RT, CT), at x e^-step and x e^+step,
    /// mmHg.
    pub moved_rms_mmhg: [[f64; 2]; 3],
}

/// One forward solve's outputs: [`OUTPUTS`] and the radial trace (mmHg, uniform over the
/// period from t = 0).
#[derive(Debug, Clone, PartialEq)]
pub struct Solved {
    /// Cuff SBP, cuff DBP, central SBP (mmHg) and CO (L/min).
    pub values: [f64; 4],
    /// The radial site's pressure, mmHg (empty if the tree has no radial site).
    pub radial_mmhg: Vec<f64>,
}

/// One periodic forward solve of `tree` at `l` with `cfg` and its metrics and radial trace
/// (mmHg); None if the solve fails.
pub(crate) fn solve_with_radial(tree: &Tree, l: Lambdas, cfg: &SolverConfig) -> Option<(ClinicalMetrics, Vec<f64>)> {
    let t = scaled_tree(tree, l);
    let sol = Solver::new(&t, cfg).ok()?.run_periodic(&mut |_| true).ok()?;
    let radial = sol
        .trace_labelled("radial")
        .map(|tr| tr.p_pa.iter().map(|&p| pa_to_mmhg(p)).collect())
        .unwrap_or_default();
    Some((ClinicalMetrics::of(&t, &sol), radial))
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

/// One forward solve's outputs at `l` with `cfg` (None if the solve fails).
pub(crate) fn solve_outputs(tree: &Tree, l: Lambdas, cfg: &SolverConfig) -> Option<Solved> {
    let (m, radial_mmhg) = solve_with_radial(tree, l, cfg)?;
    let cuff = m.cuff?;
    Some(Solved {
        values: [cuff.sbp_mmhg, cuff.dbp_mmhg, m.central.sbp_mmhg, m.co_l_min],
        radial_mmhg,
    })
}

/// The outputs of forward solves of `tree` at `points` (two at a time; the first point's
/// taken from `centre` when the caller has solved it) and, with a measured `beat`, each solve's
/// radial trace aligned with it, the later points near the first's delay (a neighbouring
/// model keeps the trough of the alignment cost its centre chose). Errors name `caller`.
pub(crate) fn solve_points(
    tree: &Tree,
    points: &[Lambdas],
    centre: Option<Solved>,
    beat: Option<&Beat>,
    cfg: &SolverConfig,
    caller: &'static str,
) -> Result<(Vec<[f64; 4]>, Vec<Aligned>), InverseError> {
    let solved: Vec<Option<Solved>> = points
        .par_iter()
        .enumerate()
        .map(|(i, &p)| match (i, &centre) {
            (0, Some(c)) => Some(c.clone()),
            _ => solve_outputs(tree, p, cfg),
        })
        .collect();
    let failed = |p: &Lambdas, what: &str| InverseError::Optimiser {
        optimiser: caller,
        message: format!(
            "the forward solve at lambda_u {:.4}, lambda_RT {:.4}, lambda_CT {:.4} {what}",
            p.u, p.rt, p.ct
        ),
    };
    let mut at = Vec::with_capacity(points.len());
    let mut aligned: Vec<Aligned> = Vec::with_capacity(points.len());
    for (p, s) in points.iter().zip(solved) {
        let s = s.ok_or_else(|| failed(p, "failed"))?;
        if let Some(beat) = beat {
            let around = aligned.first().map(|c| c.delay_s);
            aligned.push(beat.align_near(&s.radial_mmhg, around).ok_or_else(|| {
                failed(
                    p,
                    "has a radial trace that cannot be aligned with the measured beat \
                     (the tree has no radial site, or its trace is flat)",
                )
            })?);
        }
        at.push(s.values);
    }
    Ok((at, aligned))
}

/// The sensitivity of the forward solver on `tree` at `l` (seven solves), with the radial
/// rows when a measured `beat` is given.
pub fn sensitivity(tree: &Tree, l: Lambdas, beat: Option<&Beat>) -> Result<Sensitivity, InverseError> {
    sensitivity_around(tree, l, None, beat)
}

/// [`sensitivity()`] with the outputs at `l` itself given when the caller has solved there
/// (six solves then).
pub fn sensitivity_around(
    tree: &Tree,
    l: Lambdas,
    centre: Option<Solved>,
    beat: Option<&Beat>,
) -> Result<Sensitivity, InverseError> {
    let points: Vec<Lambdas> = std::iter::once(l)
        .chain((0..3).flat_map(|k| [moved(l, k, -1.0), moved(l, k, 1.0)]))
        .collect();
    let (at, radial) = solve_points(
        tree,
        &points,
        centre,
        beat,
        crate::solver_settings::settings(),
        "sensitivity",
    )?;
    let mut jacobian = [[0.0; 3]; 4];
    let mut moved_out = [[[0.0; 4]; 2]; 3];
    for (k, pair) in at[1..].chunks(2).enumerate() {
        for (i, row) in jacobian.iter_mut().enumerate() {
            row[k] = (pair[1][i] - pair[0][i]) / (2.0 * LOG_STEP);
        }
        moved_out[k] = [pair[0], pair[1]];
    }
    let radial = (!radial.is_empty()).then(|| {
        let mut jac = vec![[0.0; 3]; radial[0].mmhg.len()];
        let mut moved_rms_mmhg = [[0.0; 2]; 3];
        for (k, pair) in radial[1..].chunks(2).enumerate() {
            for (i, row) in jac.iter_mut().enumerate() {
                row[k] = (pair[1].mmhg[i] - pair[0].mmhg[i]) / (2.0 * LOG_STEP);
            }
            moved_rms_mmhg[k] = [pair[0].rms_mmhg, pair[1].rms_mmhg];
        }
        RadialSensitivity {
            values: radial[0].mmhg.clone(),
            delay_s: radial[0].delay_s,
            rms_mmhg: radial[0].rms_mmhg,
            jacobian: jac,
            moved_rms_mmhg,
        }
    });
    Ok(Sensitivity {
        lambdas: l,
        values: at[0],
        jacobian,
        moved: moved_out,
        radial,
    })
}
