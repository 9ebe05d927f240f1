//! The classical inverse baseline (issue 9): the multipliers that make repeated forward 1-D
//! solves of the case's own tree reproduce the cuff SBP/DBP. Validation mode fits lambda_u
//! alone with Brent's method on its bounds (least squares); clinical mode finds the posterior
//! mode of (ln lambda_u, ln lambda_RT, ln lambda_CT) under the case's prior
//! (`docs/posterior.md`) by damped Gauss-Newton from the prior's centre
//! ([`crate::posterior::posterior_mode`]). Each cost evaluation is one periodic forward solve
//! (0.4-2 s for reymond8, by patient and machine). The budget is in optimiser iterations: one
//! forward solve each for Brent, seven (one sensitivity, two solves at a time) for each
//! Gauss-Newton step. With a radial waveform (clinical mode), the posterior has the radial
//! beat's rows too, from the same solves: the objective the PINN's posterior step uses.

use std::cell::Cell;
use std::time::Instant;

use argmin::core::{CostFunction, Executor, State, TerminationReason};
use argmin::solver::brent::BrentOpt;
use hemopinn_models::Tree;
use hemopinn_models::metrics::ClinicalMetrics;
use serde::{Deserialize, Serialize};

use crate::InverseError;
use crate::case::Case;
use crate::clinical::{Clinical, RadialFit, outlet_totals};
use crate::lambdas::{LAMBDA_U_BOUNDS, Lambdas};
use crate::mode::Mode;
use crate::posterior::{
    Identifiability, Prior, SOLVES as SENSITIVITY_SOLVES, Uncertainty, posterior_mode, sensitivity, solve_with_radial,
    uncertainty,
};

/// Default iteration budget of the baseline's optimiser in validation mode: Brent meets its
/// tolerance in about 9.
pub const DEFAULT_MAX_ITERS: usize = 60;

/// Default iteration budget in clinical mode: Gauss-Newton steps on the three log
/// multipliers' posterior (3-5 reach its tolerance on the cohort's patients).
pub const DEFAULT_CLINICAL_MAX_ITERS: usize = 20;

/// The default iteration budget of `mode`.
pub fn default_max_iters(mode: Mode) -> usize {
    match mode {
        Mode::Clinical => DEFAULT_CLINICAL_MAX_ITERS,
        _ => DEFAULT_MAX_ITERS,
    }
}

/// The baseline's answer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Classical {
    /// CO, SV, central and cuff pressures of the final forward solve at the fitted
    /// multipliers.
    pub clinical: Clinical,
    /// Forward solves used.
    pub forward_solves: usize,
    /// Whether the optimiser met its tolerance (false: it stopped at the iteration budget).
    pub converged: bool,
    /// 90% credible intervals at the answer (Laplace approximation, `docs/posterior.md`).
    /// None in records that predate them.
    #[serde(default)]
    pub uncertainty: Option<Uncertainty>,
    /// What the cuff identifies at the answer. None in records that predate it.
    #[serde(default)]
    pub identifiability: Option<Identifiability>,
    /// Wall time, s.
    pub wall_s: f64,
}

/// Relative step of [`cuff_sensitivity`]'s central differences.
const SENSITIVITY_STEP: f64 = 0.01;

/// How the forward solver's cuff SBP and DBP on `tree` change with lambda_u at `l`, mmHg per
/// unit lambda_u (central differences at lambda_u x (1 -/+ 1%), two forward solves); None if a
/// solve fails. The PINN's projection of lambda_u (`Problem::cuff_projection` in hemopinn-train) needs it: one
/// trained field solves the equations at one lambda_u and cannot say how its own shape would
/// change with it.
pub fn cuff_sensitivity(tree: &Tree, l: Lambdas) -> Option<(f64, f64)> {
    let at = |f: f64| solve(tree, Lambdas { u: l.u * f, ..l }).and_then(|m| m.cuff);
    let (lo, hi) = (at(1.0 - SENSITIVITY_STEP)?, at(1.0 + SENSITIVITY_STEP)?);
    let h = 2.0 * SENSITIVITY_STEP * l.u;
    Some(((hi.sbp_mmhg - lo.sbp_mmhg) / h, (hi.dbp_mmhg - lo.dbp_mmhg) / h))
}

/// One periodic forward solve of `tree` at the multipliers `l` and its clinical metrics; None if
/// the solve fails.
pub fn solve(tree: &Tree, l: Lambdas) -> Option<ClinicalMetrics> {
    solve_with_radial(tree, l, crate::solver_settings::settings()).map(|(m, _)| m)
}

/// Validation mode's cost: lambda_u alone, the cuff misfit.
struct Misfit<'a> {
    tree: &'a Tree,
    target: (f64, f64),
    prior: Prior,
    solves: &'a Cell<usize>,
}

/// Cost of a failed forward solve.
const FAILED_SOLVE_COST: f64 = 1e6;

impl Misfit<'_> {
    /// The cuff misfit at lambda_u `u` in units of the cuff's SD; a failed solve costs
    /// [`FAILED_SOLVE_COST`].
    fn misfit(&self, u: f64) -> f64 {
        self.solves.set(self.solves.get() + 1);
        solve(self.tree, Lambdas { u, rt: 1.0, ct: 1.0 })
            .and_then(|m| m.cuff)
            .map_or(FAILED_SOLVE_COST, |c| {
                self.prior.data_cost((c.sbp_mmhg, c.dbp_mmhg), self.target)
            })
    }
}

impl CostFunction for Misfit<'_> {
    type Param = f64;
    type Output = f64;
    fn cost(&self, u: &f64) -> Result<f64, argmin::core::Error> {
        Ok(self.misfit(*u))
    }
}

/// Fits the case's multipliers to its cuff reading by forward solves of its tree. Forward
/// mode has nothing to fit and is an error.
pub fn classical_inverse(case: &Case, max_iters: usize) -> Result<Classical, InverseError> {
    classical_inverse_from(
        case,
        max_iters,
        Lambdas {
            u: 1.0,
            rt: 1.0,
            ct: 1.0,
        },
    )
}

/// [`classical_inverse`] with clinical mode's iteration started at `from` (an earlier
/// answer) instead of the prior's centre; validation mode's bracketing search of lambda_u
/// has no start and ignores it.
pub fn classical_inverse_from(case: &Case, max_iters: usize, from: Lambdas) -> Result<Classical, InverseError> {
    let start = Instant::now();
    let solves = Cell::new(0);
    let met_tolerance = |reason: Option<&TerminationReason>| reason == Some(&TerminationReason::SolverConverged);
    let prior = case.prior;
    let (lambdas, converged, at_answer) = match case.mode {
        Mode::Forward => {
            return Err(InverseError::Mode {
                mode: "forward",
                reason: "the classical baseline is an inverse method: use validation or clinical mode",
            });
        }
        Mode::Validation => {
            let misfit = Misfit {
                tree: &case.tree,
                target: case.cuff_mmhg,
                prior,
                solves: &solves,
            };
            let solver = BrentOpt::new(LAMBDA_U_BOUNDS.0, LAMBDA_U_BOUNDS.1).set_tolerance(1e-4, 1e-5);
            let res = Executor::new(misfit, solver)
                .configure(|s| s.max_iters(max_iters as u64))
                .run()
                .map_err(|e| optimiser("Brent", e))?;
            let u = *res
                .state()
                .get_best_param()
                .ok_or_else(|| optimiser("Brent", "found no point"))?;
            (
                Lambdas { u, rt: 1.0, ct: 1.0 },
                met_tolerance(res.state().get_termination_reason()),
                None,
            )
        }
        Mode::Clinical => {
            let mode = posterior_mode(&case.tree, &prior, case.cuff_mmhg, case.beat.as_ref(), max_iters, from)?;
            solves.set(solves.get() + mode.solves);
            (mode.at.lambdas, mode.converged, Some(mode.at))
        }
    };
    let (m, radial_trace) = solve_with_radial(&case.tree, lambdas, crate::solver_settings::settings())
        .ok_or_else(|| optimiser("classical", "the final forward solve failed"))?;
    solves.set(solves.get() + 1);
    let (rt_total_pa_s_m3, ct_total_m3_pa) = outlet_totals(&case.tree, lambdas);
    // Clinical mode's iteration ends with the sensitivity at its answer.
    let s = match at_answer {
        Some(s) => s,
        None => {
            solves.set(solves.get() + SENSITIVITY_SOLVES);
            sensitivity(&case.tree, lambdas, case.beat.as_ref())?
        }
    };
    let uncertainty = uncertainty(&s, &prior, case.mode == Mode::Clinical, case.cuff_mmhg)?;
    let cuff = m
        .cuff
        .ok_or_else(|| optimiser("classical", "the tree has no cuff site"))?;
    Ok(Classical {
        clinical: Clinical {
            co_l_min: m.co_l_min,
            sv_ml: m.sv_ml,
            hr_bpm: m.hr_bpm,
            central: m.central,
            cuff,
            lambdas,
            rt_total_pa_s_m3,
            ct_total_m3_pa,
            radial: case.beat.as_ref().and_then(|b| RadialFit::of(b, &radial_trace)),
        },
        forward_solves: solves.get(),
        converged,
        uncertainty: Some(uncertainty),
        identifiability: Some(Identifiability::of(&s, &prior, case.mode == Mode::Clinical)),
        wall_s: start.elapsed().as_secs_f64(),
    })
}

fn optimiser(optimiser: &'static str, message: impl std::fmt::Display) -> InverseError {
    InverseError::Optimiser {
        optimiser,
        message: message.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use hemopinn_models::patient::Patient;
    use hemopinn_models::units::pa_to_mmhg;

    use super::*;

    #[test]
    fn the_cuff_pulse_pressure_rises_faster_than_the_flow_as_the_wall_stiffens() {
        let p = Case::for_patient(&Patient::default_patient(), Mode::Validation, Prior::default())
            .unwrap()
            .0;
        let l = Lambdas {
            u: 0.95,
            rt: 1.0,
            ct: 1.0,
        };
        let (js, jd) = cuff_sensitivity(&p.tree, l).unwrap();
        let c = solve(&p.tree, l).unwrap().cuff.unwrap();
        let pv = pa_to_mmhg(p.tree.venous_pressure_pa);
        // Both rise with the flow, the pulse pressure more than in proportion and the DBP less
        // (a linear tree would give (P - P_v) / lambda_u for both; measured J (138.1, 65.4)
        // against (138.7, 76.8)).
        let (gs, gd) = ((c.sbp_mmhg - pv) / l.u, (c.dbp_mmhg - pv) / l.u);
        assert!(
            js > 0.0 && jd > 0.0 && jd < 0.95 * gd,
            "J ({js:.1}, {jd:.1}) against scaling ({gs:.1}, {gd:.1})"
        );
        assert!(
            js - jd > 1.1 * (gs - gd),
            "pulse pressure slope {:.1} vs {:.1}",
            js - jd,
            gs - gd
        );
    }
}
