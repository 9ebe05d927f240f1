//! The model card of a PINN run (`hemopinn_export::Card`), from its typed summary: what the
//! frozen model carries so that whoever deploys it sees what its answer is worth.

use hemopinn_export::card::{Card, Check, CuffFit, Estimate, RadialFit};

use super::Summary;
use crate::check::{
    CUFF_SAMPLING_TOLERANCE_MMHG, MASS_TOLERANCE, OPTIMALITY_TOLERANCE_MMHG, PDE_RATIO_TOLERANCE,
    RESOLVE_TOLERANCE_MMHG, cuff_misfit_mmhg, cuff_sampling_passes, pde_ratio_passes,
};
use crate::posterior::Interval;
use crate::problem::Mode;

impl Summary {
    /// The card of this PINN run (none for a classical run: it has no network to freeze).
    pub fn card(&self) -> Option<Card> {
        let pinn = self.pinn.as_ref()?;
        let (c, u) = (&self.clinical, self.uncertainty.as_ref());
        let (learn_u, learn_wk) = match self.mode {
            Mode::Forward => (false, false),
            Mode::Validation => (true, false),
            Mode::Clinical => (true, true),
        };
        let est = |value: f64, interval: Option<&Interval>, learned: bool| Estimate {
            value,
            interval_90: interval.map(|i| [i.low, i.high]),
            learned,
        };
        let (physics, fit) = (&pinn.physics_check, &pinn.fit_check);
        let (mass, resolve, optimality) = (&physics.mass, &physics.resolve, &physics.optimality);
        let check = |name: &str, passed: bool, figure: f64, limit: f64, unit: &str, detail: String| Check {
            name: name.into(),
            passed,
            figure,
            limit,
            unit: unit.into(),
            detail,
        };
        let p = &self.patient;
        let reading = (p.cuff_sbp_mmhg, p.cuff_dbp_mmhg);
        Some(Card {
            mode: self.mode.name().into(),
            trusted: pinn.trusted,
            cardiac_output_l_min: est(c.co_l_min, u.map(|u| &u.co_l_min), learn_u),
            central_sbp_mmhg: est(
                u.map_or(c.central.sbp_mmhg, |u| u.central_sbp_mmhg.estimate),
                u.map(|u| &u.central_sbp_mmhg),
                learn_u,
            ),
            lambda_u: est(c.lambdas.u, u.map(|u| &u.lambda_u), learn_u),
            lambda_rt: est(c.lambdas.rt, u.map(|u| &u.lambda_rt), learn_wk),
            lambda_ct: est(c.lambdas.ct, u.map(|u| &u.lambda_ct), learn_wk),
            cuff: CuffFit {
                reading_mmhg: [reading.0, reading.1],
                model_mmhg: [c.cuff.sbp_mmhg, c.cuff.dbp_mmhg],
                misfit_mmhg: self
                    .cuff_misfit_mmhg
                    .unwrap_or_else(|| cuff_misfit_mmhg(&c.cuff, reading)),
                limit_mmhg: self.cuff_misfit_limit_mmhg(),
            },
            radial: c.radial.map(|r| RadialFit {
                rms_mmhg: r.rms_mmhg,
                sd_mmhg: self.prior.unwrap_or_default().radial_sd_mmhg,
                delay_s: r.delay_s,
            }),
            checks: vec![
                check(
                    "mass conservation",
                    mass.passed,
                    mass.worst,
                    MASS_TOLERANCE,
                    "fraction",
                    format!("worst mean-flow defect, at {}", mass.worst_at),
                ),
                check(
                    "forward re-solve",
                    resolve.passed,
                    resolve.worst_rms_mmhg,
                    RESOLVE_TOLERANCE_MMHG,
                    "mmHg",
                    format!(
                        "worst RMS pressure difference (by site: {}); network - re-solve: cSBP {:+.2} mmHg, CO {:+.3} L/min",
                        resolve.rms_by_site(),
                        resolve.csbp_difference_mmhg,
                        resolve.co_difference_l_min
                    ),
                ),
                check(
                    "optimality",
                    optimality.passed,
                    optimality.misfit_rms_mmhg - optimality.best_neighbour_rms_mmhg,
                    OPTIMALITY_TOLERANCE_MMHG,
                    "mmHg",
                    format!(
                        "how much the best neighbouring multipliers ({}) lower the RMS misfit of {:.2} mmHg (clinical mode: the posterior in cuff mmHg)",
                        optimality.best_neighbour, optimality.misfit_rms_mmhg
                    ),
                ),
                check(
                    "held-out PDE residual",
                    pde_ratio_passes(fit.pde_ratio),
                    fit.pde_ratio,
                    PDE_RATIO_TOLERANCE,
                    "ratio",
                    "held-out over training momentum + continuity residual".into(),
                ),
                check(
                    "cuff sampling",
                    cuff_sampling_passes(fit.cuff_sampling_mmhg),
                    fit.cuff_sampling_mmhg,
                    CUFF_SAMPLING_TOLERANCE_MMHG,
                    "mmHg",
                    "cuff SBP/DBP on the dense trace against the training times".into(),
                ),
            ],
            warnings: self.cuff_misfit_warning().into_iter().collect(),
        })
    }
}
