//! Inverting one patient: the problem of a [`Request`] on the patient-scaled `reymond8` tree,
//! its training schedule, the clinical outputs and the a posteriori fit check of the trained
//! network ([`Assessment`]), the rule that trains a network again with more points when its
//! check fails ([`invert_refined`]), and the classical baseline on the same tree
//! ([`invert_classical`]). The command line, the validation study and the Python bindings
//! all invert through here; [`crate::run_dir`] adds the run folder (checkpoints, resume,
//! files).

use std::time::Instant;

use hemopinn_models::patient::Patient;
use hemopinn_models::patient::scaling::Scaling;
use serde::{Deserialize, Serialize};

use crate::TrainError;
use crate::check::{FieldCheck, FitCheck, PhysicsCheck, ResolveTraces, trusted};
use crate::classical::{Classical, classical_inverse};
use crate::posterior::{Identifiability, Uncertainty, uncertainty};
use crate::pretrained::initial_point;
use crate::problem::{Clinical, Mode, Problem, Settings, Terms};
use crate::trainer::{Monitor, Schedule, Trained, train};

/// The inverse method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// The physics-informed neural network.
    Pinn,
    /// Repeated forward solves of the same tree ([`crate::classical`]).
    Classical,
}

impl Method {
    /// The method's name (as on the command line and in files).
    pub fn name(self) -> &'static str {
        match self {
            Self::Pinn => "pinn",
            Self::Classical => "classical",
        }
    }
}

impl std::str::FromStr for Method {
    type Err = TrainError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "pinn" => Ok(Self::Pinn),
            "classical" => Ok(Self::Classical),
            other => Err(hemopinn_inverse::InverseError::Unknown {
                what: "method",
                value: other.into(),
                expected: "'pinn' or 'classical'",
            }
            .into()),
        }
    }
}

/// What to invert: a patient, what is learned, the PINN's collocation design and schedule.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Request {
    /// The patient (characteristics and cuff reading).
    pub patient: Patient,
    /// What is learned.
    pub mode: Mode,
    /// Collocation design, weights, seed, precision, backend.
    pub settings: Settings,
    /// Optimiser iterations.
    pub schedule: Schedule,
}

impl Request {
    /// The default design and schedule for `patient` in `mode`; in clinical mode the patient
    /// is kept without its `[known]` values (what clinical mode estimates stays out of the
    /// request, and so out of its run folder).
    pub fn new(patient: Patient, mode: Mode) -> Self {
        Self {
            patient: match mode {
                Mode::Clinical => patient.without_known(),
                Mode::Validation | Mode::Forward => patient,
            },
            mode,
            settings: Settings::default(),
            schedule: Schedule::default_for(Settings::default().init),
        }
    }

    /// The problem of the request (the patient-scaled `reymond8`, [`Problem::for_patient`])
    /// and the scaling that made its tree.
    pub fn problem(&self) -> Result<(Problem, Scaling), TrainError> {
        self.settings.validate()?;
        self.schedule.validate()?;
        Problem::for_patient(&self.patient, self.mode, self.settings)
    }
}

/// What a trained network gives, checked: its clinical outputs, its loss and terms on the
/// training design, its fit check on an independent denser one and its physics check (mass
/// conservation, forward re-solve).
#[derive(Debug, Clone, PartialEq)]
pub struct Assessment {
    /// CO, SV, central and cuff pressures, multipliers, totals.
    pub clinical: Clinical,
    /// Weighted loss at the network's parameters.
    pub loss: f64,
    /// Unweighted loss terms there.
    pub terms: Terms<f64>,
    /// Held-out residuals and the dense cuff misfit.
    pub fit_check: FitCheck,
    /// Mass conservation and the forward re-solve.
    pub physics_check: PhysicsCheck,
    /// The re-solve's and the network's pressure traces at the compared sites.
    pub resolve_traces: ResolveTraces,
    /// 90% credible intervals at the answer (Laplace approximation from the forward solver's
    /// sensitivity at the inferred multipliers, `docs/posterior.md`), central SBP's centred
    /// on the network's.
    pub uncertainty: Uncertainty,
    /// What the cuff identifies at the answer.
    pub identifiability: Identifiability,
}

impl Assessment {
    /// Whether the answer is trusted ([`crate::check::trusted`]).
    pub fn trusted(&self) -> bool {
        trusted(&self.fit_check, &self.physics_check)
    }

    /// The checks of a rejected first fit.
    pub fn rejected(&self) -> Rejected {
        Rejected {
            fit_check: self.fit_check,
            physics_check: self.physics_check.clone(),
        }
    }
}

/// The checks of a first network that was not trusted and trained again.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Rejected {
    /// Its fit check.
    pub fit_check: FitCheck,
    /// Its physics check.
    pub physics_check: PhysicsCheck,
}

/// Assesses the network of `problem` at `x`, with the field checks of `x` when they were made
/// already (by the settled stop, [`Trained::field_check`]: the re-solve is then not solved
/// again).
pub fn assess(problem: &Problem, x: &[f64], field: Option<FieldCheck>) -> Result<Assessment, TrainError> {
    let clinical = problem.clinical(x);
    let e = problem.evaluate(x);
    let (fit_check, (physics_check, resolve_traces, s)) = match field {
        Some(f) => (f.fit, PhysicsCheck::with(problem, x, f.mass, f.resolve, f.traces)?),
        None => (
            FitCheck::of(problem, x, &clinical, &e.terms)?,
            PhysicsCheck::of(problem, x)?,
        ),
    };
    let uncertainty = uncertainty(
        &s,
        &problem.settings.prior,
        problem.mode == Mode::Clinical,
        problem.cuff_mmhg,
    )?
    .with_central_sbp(clinical.central.sbp_mmhg);
    Ok(Assessment {
        clinical,
        loss: e.loss,
        terms: e.terms,
        fit_check,
        physics_check,
        resolve_traces,
        uncertainty,
        identifiability: Identifiability::of(&s, &problem.settings.prior, problem.mode == Mode::Clinical),
    })
}

/// A network trained for a request from its initial point.
pub struct PinnFit {
    /// The problem it was trained on.
    pub problem: Problem,
    /// The scaling that made the problem's tree.
    pub scaling: Scaling,
    /// The training run (best iterate, stop reason, records).
    pub trained: Trained,
    /// Seconds from the start of training to the end of the assessment.
    pub wall_s: f64,
}

/// Trains the PINN of `request` from scratch (no checkpoints; `monitor` sees every
/// iteration and may stop the run, which then reports [`crate::optim::StopReason::Interrupted`]).
pub fn train_pinn(request: &Request, monitor: &mut dyn Monitor) -> Result<PinnFit, TrainError> {
    train_pinn_from(request, None, monitor)
}

/// Trains the PINN of `request` from `start` (a parameter vector of its problem, e.g. another
/// design's trained network), or from its initial point when `start` is `None`.
fn train_pinn_from(
    request: &Request,
    start: Option<Vec<f64>>,
    monitor: &mut dyn Monitor,
) -> Result<PinnFit, TrainError> {
    let (problem, scaling) = request.problem()?;
    let x0 = match start {
        Some(x) if x.len() == problem.parameters() => x,
        Some(x) => {
            return Err(TrainError::Parameters {
                item: "the network a refinement starts from".into(),
                expected: problem.parameters(),
                found: x.len(),
            });
        }
        None => initial_point(&problem)?,
    };
    Ok(train_on(problem, scaling, x0, &request.schedule, monitor))
}

/// Trains `problem`'s PINN from `x0` on `schedule`.
pub fn train_on(
    problem: Problem,
    scaling: Scaling,
    x0: Vec<f64>,
    schedule: &Schedule,
    monitor: &mut dyn Monitor,
) -> PinnFit {
    let start = Instant::now();
    let trained = train(&problem, x0, 0, schedule, monitor);
    PinnFit {
        problem,
        scaling,
        trained,
        wall_s: start.elapsed().as_secs_f64(),
    }
}

/// A checked PINN answer, possibly from a second, refined training.
pub struct PinnAnswer {
    /// The network that gives the answer.
    pub fit: PinnFit,
    /// Its assessment.
    pub assessment: Assessment,
    /// Interior points per vessel of that network.
    pub interior_points: usize,
    /// The first network's checks, when it was not trusted and the request was trained again.
    pub rejected: Option<Rejected>,
    /// Seconds of training and assessment, both trainings counted.
    pub wall_s: f64,
}

/// Trains and assesses the PINN of `request`; when it is not trusted (a check failed) and
/// `refine_points` is not 0, trains it again with `refine_points` interior points per vessel
/// (a network that fits its collocation points but not the equations between them needs a
/// denser design), starting from the first network when `from_first` (its weights and
/// multipliers do not depend on the design) or from the request's initial point, and answers
/// with the second network, keeping the first one's checks.
pub fn invert_refined(request: &Request, refine_points: usize, from_first: bool) -> Result<PinnAnswer, TrainError> {
    let once = |request: &Request, start: Option<Vec<f64>>| -> Result<(PinnFit, Assessment, f64), TrainError> {
        let mut fit = train_pinn_from(request, start, &mut crate::trainer::Unmonitored)?;
        let start = Instant::now();
        let field = fit.trained.field_check.take();
        let assessment = assess(&fit.problem, &fit.trained.x, field)?;
        fit.wall_s += start.elapsed().as_secs_f64();
        let wall_s = fit.wall_s;
        Ok((fit, assessment, wall_s))
    };
    let (fit, assessment, wall_s) = once(request, None)?;
    if assessment.trusted() || refine_points == 0 {
        return Ok(PinnAnswer {
            fit,
            assessment,
            interior_points: request.settings.interior_points,
            rejected: None,
            wall_s,
        });
    }
    let denser = Request {
        settings: Settings {
            interior_points: refine_points,
            ..request.settings
        },
        ..request.clone()
    };
    let first = assessment.rejected();
    let (fit, assessment, again_s) = once(&denser, from_first.then_some(fit.trained.x))?;
    Ok(PinnAnswer {
        fit,
        assessment,
        interior_points: refine_points,
        rejected: Some(first),
        wall_s: wall_s + again_s,
    })
}

/// The classical baseline's answer for a request.
pub struct ClassicalFit {
    /// The problem whose tree was fitted.
    pub problem: Problem,
    /// The fitted multipliers' outputs and the optimisation's facts.
    pub result: Classical,
    /// The scaling that made the tree.
    pub scaling: Scaling,
    /// Id of the tree fitted.
    pub tree: String,
}

/// The classical baseline for `request` (its problem's tree, at most `max_iters` optimiser
/// iterations).
pub fn invert_classical(request: &Request, max_iters: usize) -> Result<ClassicalFit, TrainError> {
    if max_iters == 0 {
        return Err(TrainError::setting("classical iterations", 0, "must be at least 1"));
    }
    let (problem, scaling) = request.problem()?;
    Ok(ClassicalFit {
        result: classical_inverse(&problem.case(), max_iters)?,
        scaling,
        tree: problem.tree.id.clone(),
        problem,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::network::{Backend, Precision};

    #[test]
    fn names_on_the_command_line_are_parsed_or_named_in_the_error() {
        assert_eq!("classical".parse::<Method>().unwrap(), Method::Classical);
        assert_eq!("f32".parse::<Precision>().unwrap(), Precision::F32);
        assert_eq!("wgpu".parse::<Backend>().unwrap(), Backend::Wgpu);
        for (e, needle) in [
            ("sideways".parse::<Method>().unwrap_err(), "unknown method 'sideways'"),
            ("f16".parse::<Precision>().unwrap_err(), "unknown precision 'f16'"),
            ("cuda".parse::<Backend>().unwrap_err(), "unknown backend 'cuda'"),
        ] {
            assert!(e.to_string().contains(needle), "{e}");
        }
    }

    #[test]
    fn a_request_without_iterations_or_classical_budget_is_refused() {
        let mut request = Request::new(Patient::default_patient(), Mode::Validation);
        request.schedule.ssbroyden = 0;
        assert!(request.problem().err().unwrap().to_string().contains("iters"));
        let request = Request::new(Patient::default_patient(), Mode::Validation);
        let e = invert_classical(&request, 0).err().unwrap();
        assert!(e.to_string().contains("classical iterations"), "{e}");
    }
}
