//! The study's report: agreement of each method with the truth ([`Report`], written as
//! `validation.json`) and its markdown page (`VALIDATION.md`, written by `markdown.rs`).

use std::path::Path;

use serde::Serialize;

use super::consistency::ConsistencySummary;
use super::coverage::Coverage;
use super::widths::Widths;
use super::{Agreement, Estimate, StudyConfig, StudyMethods, SubjectResult};
use crate::TrainError;
use crate::problem::Mode;
use crate::trainer::{BatchCounts, Schedule};
use hemopinn_export::write_json;

/// The truth of a virtual cohort made by `hemopinn cohort generate`.
pub const REYMOND_TRUTH: &str = "forward 1-D solver on the full patient-scaled reymond96";

/// One method's agreement with the truth.
#[derive(Debug, Clone, Serialize)]
pub struct MethodReport {
    /// Cardiac output.
    pub co: Agreement,
    /// Central SBP.
    pub csbp: Agreement,
    /// Mean compute time per subject, s.
    pub mean_wall_s: f64,
    /// Mean forward solves per subject (classical baseline only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mean_forward_solves: Option<f64>,
    /// lambda_RT against the cohort's truth (clinical mode, when every subject has it).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lambda_rt: Option<Agreement>,
    /// lambda_CT against the cohort's truth.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lambda_ct: Option<Agreement>,
    /// How often the 90% credible intervals cover the truth; answers at a bound.
    pub coverage: Coverage,
    /// How wide the intervals are, what the data identify, the radial beat's fit.
    pub widths: Widths,
    /// The refits of the self-consistent tree and the full tree at the answers (none when
    /// the study kept the prior's tree).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub self_consistency: Option<ConsistencySummary>,
}

/// The PINN's estimate against the classical baseline's (the same estimate by two solvers).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Between {
    /// CO, PINN - classical, L/min.
    pub co: Agreement,
    /// Central SBP, PINN - classical, mmHg.
    pub csbp: Agreement,
}

/// The study's report (`validation.json`).
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// Where the cohort's truth comes from (a sentence).
    pub truth: String,
    /// What was learned.
    pub mode: Mode,
    /// The methods run.
    pub methods: StudyMethods,
    /// Subjects.
    pub subjects: usize,
    /// The PINN's schedule.
    pub schedule: Schedule,
    /// Clinical mode: whether the patients' radial waveforms were used.
    pub use_radial: bool,
    /// The PINN's interior points per vessel.
    pub interior_points: usize,
    /// Interior points of a refined second training (0: off).
    pub refine_points: usize,
    /// Whether that training started from the first network (false: from scratch).
    #[serde(default)]
    pub refine_from_first: bool,
    /// Classical optimiser iteration budget.
    pub classical_iters: usize,
    /// Subjects whose first PINN was not trusted and was trained again.
    pub refined_subjects: usize,
    /// Subjects whose final PINN is not trusted (a fit or physics check fails).
    pub failing_final_check: usize,
    /// Subjects whose first PINN passed every check (no refinement).
    #[serde(default)]
    pub first_fit_trusted: usize,
    /// The PINN's agreement (none in a classical-only study).
    pub pinn: Option<MethodReport>,
    /// The PINN against the classical baseline (none in a classical-only study).
    pub pinn_minus_classical: Option<Between>,
    /// The classical baseline's agreement.
    pub classical: MethodReport,
    /// Subjects whose classical optimiser stopped at its budget unconverged.
    pub classical_unconverged: usize,
    /// Subjects whose classical outcome is recorded.
    #[serde(skip)]
    pub classical_recorded: usize,
    /// Wall time of this invocation, s.
    pub total_wall_s: f64,
    /// Threads of this invocation.
    pub jobs: usize,
    /// How this invocation's PINN trainings were batched (none: each on its own).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub batched: Option<BatchCounts>,
    /// Every subject.
    pub per_subject: Vec<SubjectResult>,
}

impl Report {
    /// The report of `results`, made with `config` on `jobs` threads in `total_wall_s`.
    pub fn new(results: Vec<SubjectResult>, config: &StudyConfig, jobs: usize, total_wall_s: f64) -> Self {
        let pick = |f: &dyn Fn(&SubjectResult) -> f64| results.iter().map(f).collect::<Vec<f64>>();
        let (tco, tcs) = (pick(&|r| r.true_co_l_min), pick(&|r| r.true_csbp_mmhg));
        let n = results.len() as f64;
        // Clinical mode learns the Windkessel multipliers: their recovery against the cohort's
        // truth, when every subject has it.
        let truth = |f: fn(&SubjectResult) -> Option<f64>| {
            let t: Option<Vec<f64>> = results.iter().map(f).collect();
            t.filter(|_| config.mode == Mode::Clinical)
        };
        let (true_rt, true_ct) = (truth(|r| r.true_lambda_rt), truth(|r| r.true_lambda_ct));
        let clinical = config.mode == Mode::Clinical;
        let method = |get: fn(&SubjectResult) -> &Estimate, solves: Option<f64>| MethodReport {
            co: Agreement::of(&pick(&|r| get(r).co_l_min), &tco),
            csbp: Agreement::of(&pick(&|r| get(r).csbp_mmhg), &tcs),
            mean_wall_s: pick(&|r| get(r).wall_s).iter().sum::<f64>() / n,
            mean_forward_solves: solves,
            lambda_rt: true_rt.as_ref().map(|t| Agreement::of(&pick(&|r| get(r).lambda_rt), t)),
            lambda_ct: true_ct.as_ref().map(|t| Agreement::of(&pick(&|r| get(r).lambda_ct), t)),
            coverage: Coverage::of(&results, get, clinical),
            widths: Widths::of(&results, get),
            self_consistency: ConsistencySummary::of(&results, get),
        };
        // Every record of a study has a PINN estimate or none (the study's settings are one).
        let with_pinn = !results.is_empty() && results.iter().all(|r| r.pinn.is_some());
        let pinn_of = |r: &SubjectResult, f: fn(&Estimate) -> f64| r.pinn.as_ref().map_or(f64::NAN, f);
        let between = with_pinn.then(|| Between {
            co: Agreement::of(&pick(&|r| pinn_of(r, |e| e.co_l_min)), &pick(&|r| r.classical.co_l_min)),
            csbp: Agreement::of(
                &pick(&|r| pinn_of(r, |e| e.csbp_mmhg)),
                &pick(&|r| r.classical.csbp_mmhg),
            ),
        });
        let solves = pick(&|r| r.forward_solves as f64).iter().sum::<f64>() / n;
        Self {
            truth: REYMOND_TRUTH.into(),
            mode: config.mode,
            methods: config.methods,
            subjects: results.len(),
            schedule: config.schedule,
            use_radial: config.use_radial,
            interior_points: config.interior_points,
            refine_points: config.refine_points,
            refine_from_first: config.refine_from_first,
            classical_iters: config.classical_iters,
            refined_subjects: results
                .iter()
                .filter(|r| r.pinn.as_ref().is_some_and(|p| p.rejected.is_some()))
                .count(),
            failing_final_check: results
                .iter()
                .filter(|r| r.pinn.as_ref().is_some_and(|p| !p.trusted()))
                .count(),
            first_fit_trusted: results
                .iter()
                .filter(|r| r.pinn.as_ref().is_some_and(|p| p.rejected.is_none() && p.trusted()))
                .count(),
            pinn: with_pinn.then(|| method(|r| r.pinn.as_ref().expect("checked above"), None)),
            pinn_minus_classical: between,
            classical: method(|r| &r.classical, Some(solves)),
            classical_unconverged: results.iter().filter(|r| r.classical_converged == Some(false)).count(),
            classical_recorded: results.iter().filter(|r| r.classical_converged.is_some()).count(),
            total_wall_s,
            jobs,
            batched: None,
            per_subject: results,
        }
    }

    /// The report with the batcher's counts of this invocation's trainings.
    pub fn with_batches(self, counts: BatchCounts) -> Self {
        Self {
            batched: Some(counts),
            ..self
        }
    }

    /// The report with the cohort's truth described by `truth` (a sentence; the default is
    /// the virtual cohort's, [`REYMOND_TRUTH`]).
    pub fn with_truth(self, truth: &str) -> Self {
        Self {
            truth: truth.into(),
            ..self
        }
    }

    /// Writes `validation.json` and `VALIDATION.md` into `out`, each atomically (the figures,
    /// `correlation.png` and `bland_altman.png`, are hemopinn-report's `study_figures`).
    pub fn write(&self, out: &Path) -> Result<(), TrainError> {
        write_json(&out.join("validation.json"), self)?;
        Ok(hemopinn_export::write_atomic(
            &out.join("VALIDATION.md"),
            self.markdown().as_bytes(),
        )?)
    }
}
