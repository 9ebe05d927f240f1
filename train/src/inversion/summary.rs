//! `summary.json`: the typed summary of one inversion, the same for the PINN and the
//! classical baseline (the patient, the tree and scaling, the clinical outputs, the wall
//! time) with each method's own details.

use hemopinn_models::patient::Patient;
use hemopinn_models::patient::scaling::Scaling;
use hemopinn_models::solver::SolverConfig;
use serde::{Deserialize, Serialize};

use super::assessment::{Assessment, Rejected};
use super::request::{Method, Request};
use super::self_consistent::SelfConsistency;
use crate::check::{CUFF_MISFIT_TOLERANCE_MMHG, FitCheck, PhysicsCheck, cuff_misfit_mmhg};
use crate::classical::Classical;
use crate::optim::StopReason;
use crate::posterior::{Identifiability, Prior, Uncertainty, cuff_misfit_sds};
use crate::problem::{Clinical, Mode, Settings, Terms};
use crate::trainer::{Schedule, SegmentEnd};

/// Version of `summary.json`.
pub const SUMMARY_VERSION: u32 = 3;

/// In clinical mode an answer whose cuff residual lies further than this many SDs of the
/// cuff's error covariance (the device error and the model-form term, `docs/posterior.md`) is
/// flagged: the 95% radius of a two-dimensional normal, sqrt(chi-square(2) at 0.95), so the
/// posterior mode then sits in the 5% tail of what the reading's error allows.
pub const CLINICAL_MISFIT_SDS: f64 = 2.447_746_830_680_816;

/// The summary of one inversion.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Format version ([`SUMMARY_VERSION`]).
    pub schema_version: u32,
    /// The hemopinn version that made it (absent in summaries written before it was kept).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub version: Option<String>,
    /// The run's id (a PINN run's is its checkpoint's); absent in summaries written before
    /// it was kept.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub run_id: Option<String>,
    /// Largest |model - reading| of the cuff SBP and DBP at the answer, mmHg: what the
    /// physical solution nearest to the reading leaves of it (absent in older summaries).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cuff_misfit_mmhg: Option<f64>,
    /// The patient.
    pub patient: Patient,
    /// Id of the tree inverted on.
    pub tree: String,
    /// What was learned.
    pub mode: Mode,
    /// The inverse method.
    pub method: Method,
    /// The patient scaling that made the tree.
    pub scaling: Scaling,
    /// CO, SV, central and cuff pressures, multipliers, totals.
    pub clinical: Clinical,
    /// Wall time of the inversion (this invocation's, for a resumed PINN), s.
    pub wall_time_s: f64,
    /// Wall time of the inversion over all its invocations (a resumed PINN's included), s;
    /// absent in summaries written before it was kept.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub total_wall_time_s: Option<f64>,
    /// The PINN's training and check (PINN runs only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pinn: Option<PinnRun>,
    /// The classical baseline's optimisation (classical runs only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub classical: Option<ClassicalRun>,
    /// 90% credible intervals of the answer (`docs/posterior.md`); absent in summaries
    /// written before they were kept.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub uncertainty: Option<Uncertainty>,
    /// What the cuff identifies at the answer; absent in older summaries.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub identifiability: Option<Identifiability>,
    /// The prior and the cuff's error the answer was estimated under; absent in older
    /// summaries.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prior: Option<Prior>,
    /// The settings of every forward solve the run made (the classical inverse's, the
    /// projections', the physics check's re-solve: [`crate::solver_settings::settings`]);
    /// summaries written before they were kept read as the uniform 1 mm grid they used.
    #[serde(default)]
    pub forward_solver: SolverConfig,
    /// The refits of the self-consistent tree and the full tree at the answer; absent when
    /// the tree fitted at the prior was kept, and in older summaries.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub self_consistency: Option<SelfConsistency>,
}

/// Final loss: the unweighted terms by name and the weighted total.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LossReport {
    /// Unweighted terms.
    #[serde(flatten)]
    pub terms: Terms<f64>,
    /// Weighted total.
    pub total: f64,
}

/// What a PINN run did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PinnRun {
    /// Final loss.
    pub loss: LossReport,
    /// Why training stopped.
    pub stop_reason: StopReason,
    /// Iterations over all invocations of the run.
    pub iterations: usize,
    /// Loss evaluations of this invocation.
    pub evaluations: usize,
    /// Collocation design and precision.
    pub settings: Settings,
    /// The schedule.
    pub schedule: Schedule,
    /// Length of the parameter vector.
    pub parameters: usize,
    /// The a posteriori check: held-out residuals and the dense cuff misfit.
    pub fit_check: FitCheck,
    /// Is the answer a solution of its own equations: mass conservation on a dense grid and
    /// the forward re-solve at the inferred multipliers.
    pub physics_check: PhysicsCheck,
    /// Whether both checks passed: only a trusted answer should be used.
    pub trusted: bool,
    /// The answer at each segment end of the last invocation (time to accuracy; none in
    /// summaries that predate it).
    #[serde(default)]
    pub segments: Vec<SegmentEnd>,
    /// The checks of a first network that failed them, when the answer is a second training
    /// on a denser design (`settings` is then the second's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rejected: Option<Rejected>,
}

/// What a classical run did.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ClassicalRun {
    /// Forward solves used.
    pub forward_solves: usize,
    /// Whether the optimiser met its tolerance (false: it stopped at the iteration budget).
    pub converged: bool,
}

/// What [`Summary::of_pinn`] needs of a training run.
#[derive(Debug, Clone)]
pub struct TrainingFacts {
    /// Why training stopped.
    pub stop_reason: StopReason,
    /// Iterations over all invocations.
    pub iterations: usize,
    /// Loss evaluations of this invocation.
    pub evaluations: usize,
    /// Wall time of this invocation, s.
    pub wall_s: f64,
    /// Wall time over all invocations, s.
    pub total_wall_s: f64,
    /// The run's id (a run folder's; none for a run that has no folder).
    pub run_id: Option<String>,
    /// Length of the parameter vector.
    pub parameters: usize,
    /// The answer at each segment end of this invocation.
    pub segments: Vec<SegmentEnd>,
}

impl Summary {
    /// The summary of a PINN inversion of `request` on `tree` (`rejected`: the checks of a
    /// first network trained again).
    pub fn of_pinn(
        request: &Request,
        tree: &str,
        scaling: &Scaling,
        assessment: &Assessment,
        rejected: Option<Rejected>,
        facts: TrainingFacts,
    ) -> Self {
        Self {
            schema_version: SUMMARY_VERSION,
            version: Some(env!("CARGO_PKG_VERSION").into()),
            run_id: facts.run_id,
            cuff_misfit_mmhg: Some(assessment.fit_check.cuff_misfit_mmhg),
            patient: request.patient.clone(),
            tree: tree.into(),
            mode: request.mode,
            method: Method::Pinn,
            scaling: scaling.clone(),
            clinical: assessment.clinical.clone(),
            wall_time_s: facts.wall_s,
            total_wall_time_s: Some(facts.total_wall_s),
            pinn: Some(PinnRun {
                loss: LossReport {
                    terms: assessment.terms,
                    total: assessment.loss,
                },
                stop_reason: facts.stop_reason,
                iterations: facts.iterations,
                evaluations: facts.evaluations,
                settings: request.settings,
                schedule: request.schedule,
                parameters: facts.parameters,
                fit_check: assessment.fit_check,
                physics_check: assessment.physics_check.clone(),
                trusted: assessment.trusted(),
                segments: facts.segments,
                rejected,
            }),
            classical: None,
            uncertainty: Some(assessment.uncertainty.clone()),
            identifiability: Some(assessment.identifiability.clone()),
            prior: Some(request.settings.prior),
            forward_solver: crate::solver_settings::settings().clone(),
            self_consistency: None,
        }
    }

    /// The warning for a cuff misfit the answer should not leave. Validation mode: above
    /// [`CUFF_MISFIT_TOLERANCE_MMHG`] (lambda_u alone often cannot meet a reading). Clinical
    /// mode: a residual beyond [`CLINICAL_MISFIT_SDS`] SDs of the cuff's error covariance
    /// (model-form term included), where the reading lies outside what the model reaches with
    /// plausible multipliers.
    pub fn cuff_misfit_warning(&self) -> Option<String> {
        let m = self.cuff_misfit_mmhg?;
        let limit = self.cuff_misfit_limit_mmhg();
        let c = &self.clinical.cuff;
        let (p, mode) = (&self.patient, self.mode);
        let cuff = format!(
            "the model's cuff {:.1}/{:.1} against {:.1}/{:.1}",
            c.sbp_mmhg, c.dbp_mmhg, p.cuff_sbp_mmhg, p.cuff_dbp_mmhg
        );
        match (mode, self.prior) {
            (Mode::Clinical, Some(prior)) => {
                let l = self.clinical.lambdas;
                let [zu, zrt, zct] = prior.prior_sds([l.u.ln(), l.rt.ln(), l.ct.ln()]);
                (m > limit).then(|| {
                    format!(
                        "the reading cannot be reached within the prior: the posterior mode leaves the cuff {m:.1} mmHg away ({cuff}; \
                         {:.1} SDs of the cuff's error (device {} mmHg, model-form pulse gain {} in ln PP), limit {:.2}: \
                         {limit:.1} mmHg in this direction) with lambda_u, lambda_RT, lambda_CT already \
                         {:+.1}, {:+.1}, {:+.1} prior SDs from the population's. Check the reading; if the patient is known to \
                         be atypical, widen the prior (its SDs of ln lambda_u, ln lambda_RT and ln lambda_CT)",
                        m / limit * CLINICAL_MISFIT_SDS,
                        prior.cuff_sd_mmhg,
                        prior.pulse_log_sd,
                        CLINICAL_MISFIT_SDS,
                        zu,
                        zrt,
                        zct
                    )
                })
            }
            _ => (m > limit).then(|| {
                format!(
                    "the answer leaves the cuff reading {m:.1} mmHg away ({cuff}; limit {limit}): in \
                     {mode:?} mode the model cannot meet this reading, and the answer is the physical solution nearest to it"
                )
            }),
        }
    }

    /// The cuff misfit above which [`Self::cuff_misfit_warning`] warns, mmHg. Clinical mode:
    /// the largest |model - reading| of SBP or DBP at which a residual in the direction the
    /// answer leaves reaches [`CLINICAL_MISFIT_SDS`] SDs of the cuff's error covariance (a
    /// wide pulse pressure allows more along the pulse, the model-form term); otherwise
    /// [`CUFF_MISFIT_TOLERANCE_MMHG`].
    pub fn cuff_misfit_limit_mmhg(&self) -> f64 {
        match (self.mode, self.prior) {
            (Mode::Clinical, Some(prior)) => {
                let reading = (self.patient.cuff_sbp_mmhg, self.patient.cuff_dbp_mmhg);
                let r = (
                    self.clinical.cuff.sbp_mmhg - reading.0,
                    self.clinical.cuff.dbp_mmhg - reading.1,
                );
                let largest = r.0.abs().max(r.1.abs());
                // A unit step (largest component 1 mmHg) in the residual's direction; SBP alone
                // when there is no residual to give one.
                let unit = if largest > 0.0 {
                    (r.0 / largest, r.1 / largest)
                } else {
                    (1.0, 0.0)
                };
                let sds = cuff_misfit_sds(&prior, (reading.0 + unit.0, reading.1 + unit.1), reading);
                CLINICAL_MISFIT_SDS / sds
            }
            _ => CUFF_MISFIT_TOLERANCE_MMHG,
        }
    }

    /// The summary of a classical inversion of `request` on `tree`.
    pub fn of_classical(request: &Request, tree: &str, scaling: &Scaling, c: &Classical) -> Self {
        let p = &request.patient;
        Self {
            schema_version: SUMMARY_VERSION,
            version: Some(env!("CARGO_PKG_VERSION").into()),
            run_id: None,
            cuff_misfit_mmhg: Some(cuff_misfit_mmhg(&c.clinical.cuff, (p.cuff_sbp_mmhg, p.cuff_dbp_mmhg))),
            patient: request.patient.clone(),
            tree: tree.into(),
            mode: request.mode,
            method: Method::Classical,
            scaling: scaling.clone(),
            clinical: c.clinical.clone(),
            wall_time_s: c.wall_s,
            total_wall_time_s: Some(c.wall_s),
            pinn: None,
            classical: Some(ClassicalRun {
                forward_solves: c.forward_solves,
                converged: c.converged,
            }),
            uncertainty: c.uncertainty.clone(),
            identifiability: c.identifiability.clone(),
            prior: Some(request.settings.prior),
            forward_solver: crate::solver_settings::settings().clone(),
            self_consistency: None,
        }
    }
}
