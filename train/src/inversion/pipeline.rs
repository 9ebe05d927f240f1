//! The one inversion pipeline ([`invert`]): a [`Request`] inverted by the method of a [`Plan`],
//! the answer checked, refined when a PINN's check fails, refitted to a self-consistent tree
//! when asked, and summarised; a [`Sink`] says where training starts and keeps what comes out.
//! The command line (a run folder), the validation study and the Python bindings (memory)
//! all invert through here.

use std::time::Instant;

use hemopinn_models::patient::scaling::Scaling;
use serde::{Deserialize, Serialize};

use super::assessment::{Assessment, assess};
use super::baseline::invert_classical;
use super::outcome::{Answer, Outcome};
use super::pinn::{PinnAnswer, train_on};
use super::request::{Method, Request};
use super::self_consistent::{Settled, classical_fixed_point, pinn_fixed_point};
use super::sink::{Refinement, Sink, Start};
use super::summary::{Summary, TrainingFacts};
use crate::TrainError;
use crate::classical::default_max_iters;
use crate::optim::StopReason;
use crate::pretrained::initial_point;
use crate::problem::{Mode, Problem, Settings};
use crate::trainer::Evaluator;

/// When a PINN whose first network fails its checks is trained again on a denser design.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Refine {
    /// Interior points per vessel of the second training; 0: never.
    pub points: usize,
    /// Whether the second training starts from the first network (its weights and multipliers
    /// do not depend on the design) rather than from the request's initial point.
    pub from_first: bool,
}

impl Refine {
    /// No second training.
    pub const OFF: Self = Self {
        points: 0,
        from_first: false,
    };
    /// The default: 1024 interior points per vessel, from the first network (a network that
    /// fits its collocation points but not the equations between them needs a denser design).
    pub const DEFAULT: Self = Self {
        points: 1024,
        from_first: true,
    };
}

impl Default for Refine {
    /// [`Refine::OFF`]: what runs that predate the rule did.
    fn default() -> Self {
        Self::OFF
    }
}

/// How a request is inverted.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// The method.
    pub method: Method,
    /// The PINN's second training on a failed check.
    pub refine: Refine,
    /// The classical method's iteration budget.
    pub classical_iters: usize,
    /// Refit the tree at each answer and invert again until it settles (none: keep the tree
    /// fitted at the prior).
    pub self_consistent: Option<Settled>,
}

impl Plan {
    /// The PINN with the default refinement, on the tree fitted at the prior.
    pub fn pinn(mode: Mode) -> Self {
        Self {
            method: Method::Pinn,
            refine: Refine::DEFAULT,
            classical_iters: default_max_iters(mode),
            self_consistent: None,
        }
    }

    /// The classical method with its default budget for `mode`, refitting the tree at each
    /// answer until it settles.
    pub fn classical(mode: Mode) -> Self {
        Self {
            method: Method::Classical,
            refine: Refine::OFF,
            classical_iters: default_max_iters(mode),
            self_consistent: Some(Settled::default()),
        }
    }
}

/// Inverts `request` as `plan` says, starting and keeping through `sink`. A training stopped
/// by the sink is [`TrainError::Interrupted`], one whose loss became non-finite
/// [`TrainError::NonFinite`]; in both the sink has seen the training end.
pub fn invert<S: Sink>(request: &Request, plan: &Plan, sink: &mut S) -> Result<Outcome, TrainError> {
    invert_with(request, plan, sink, &Evaluator::Alone)
}

/// [`invert`] with every PINN training's loss evaluated as `evaluator` says (with a batcher,
/// together with the other inversions that share it; on the CPU backend the same outcome, to
/// the bit).
pub fn invert_with<S: Sink>(
    request: &Request,
    plan: &Plan,
    sink: &mut S,
    evaluator: &Evaluator,
) -> Result<Outcome, TrainError> {
    let outcome = match plan.method {
        Method::Pinn => pinn(request, plan, sink, evaluator)?,
        Method::Classical => classical(request, plan)?,
    };
    sink.finished(&outcome)?;
    Ok(outcome)
}

/// The classical method, refitted to a self-consistent tree when the plan asks.
fn classical(request: &Request, plan: &Plan) -> Result<Outcome, TrainError> {
    let fit = invert_classical(request, plan.classical_iters)?;
    let (fit, consistency) = match &plan.self_consistent {
        Some(settled) => {
            let (fit, c) = classical_fixed_point(fit, plan.classical_iters, settled)?;
            (fit, Some(c))
        }
        None => (fit, None),
    };
    Ok(Outcome {
        summary: Summary {
            self_consistency: consistency,
            ..Summary::of_classical(request, &fit.tree, &fit.scaling, &fit.result)
        },
        answer: Answer::Classical(Box::new(fit)),
    })
}

/// A trained and assessed network, with what its summary needs.
struct Stage {
    answer: PinnAnswer,
    facts: TrainingFacts,
}

/// The PINN: trained from the sink's start, trained again on a denser design when its first
/// network fails a check (once), refitted when the plan asks.
fn pinn<S: Sink>(request: &Request, plan: &Plan, sink: &mut S, evaluator: &Evaluator) -> Result<Outcome, TrainError> {
    if plan.self_consistent.is_some() && !sink.keeps_refitted_trees() {
        return Err(TrainError::setting(
            "self-consistent tree",
            "a PINN kept in a run folder",
            "a run folder keeps the network on the tree fitted at the prior; refit the PINN in memory (the validation study)",
        ));
    }
    let (problem, scaling) = request.problem()?;
    let start = sink.start(&problem)?;
    let refined_already = start.refinement.is_some();
    let first = stage(request, problem, scaling, start, sink, evaluator)?;
    let (request, stage) = if first.answer.assessment.trusted() || plan.refine.points == 0 || refined_already {
        (request.clone(), first)
    } else {
        let denser = Request {
            settings: Settings {
                interior_points: plan.refine.points,
                ..request.settings
            },
            ..request.clone()
        };
        // The first network's seconds: its earlier invocations', this one's training and its
        // assessment.
        let earlier_s = first.facts.total_wall_s - first.facts.wall_s;
        let refinement = Refinement {
            rejected: first.answer.assessment.rejected(),
            wall_s: earlier_s + first.answer.wall_s,
        };
        let x0 = plan.refine.from_first.then(|| first.answer.fit.trained.x.clone());
        sink.refining(&denser, x0.as_deref(), &refinement)?;
        let (problem, scaling) = denser.problem()?;
        let start = Start {
            x: x0,
            earlier_wall_s: refinement.wall_s,
            run_id: first.facts.run_id.clone(),
            refinement: Some(refinement),
            ..Start::default()
        };
        let second = stage(&denser, problem, scaling, start, sink, evaluator)?;
        (denser, second)
    };
    let Stage { answer, facts } = stage;
    let (answer, consistency) = match &plan.self_consistent {
        Some(settled) => {
            let (a, c) = pinn_fixed_point(answer, &request.schedule, settled, evaluator)?;
            (a, Some(c))
        }
        None => (answer, None),
    };
    let summary = Summary {
        self_consistency: consistency,
        ..Summary::of_pinn(
            &request,
            &answer.fit.problem.tree.id,
            &answer.fit.scaling,
            &answer.assessment,
            answer.rejected.clone(),
            facts,
        )
    };
    Ok(Outcome {
        summary,
        answer: Answer::Pinn(Box::new(answer)),
    })
}

/// Trains `problem` from `start` and assesses the network.
fn stage<S: Sink>(
    request: &Request,
    problem: Problem,
    scaling: Scaling,
    start: Start,
    sink: &mut S,
    evaluator: &Evaluator,
) -> Result<Stage, TrainError> {
    let x0 = match start.x.clone() {
        Some(x) if x.len() == problem.parameters() => x,
        Some(x) => {
            return Err(TrainError::Parameters {
                item: "the parameters training starts from".into(),
                expected: problem.parameters(),
                found: x.len(),
            });
        }
        None => initial_point(&problem)?,
    };
    sink.started(&problem, &x0, start.done);
    let schedule = start.schedule(&request.schedule);
    let mut fit = train_on(problem, scaling, x0, start.done, &schedule, sink, evaluator);
    sink.trained(&fit.trained)?;
    let trained = &fit.trained;
    // Iterations done: the last finite record's (a non-finite iterate is not kept).
    let done = trained
        .records
        .iter()
        .rev()
        .find(|r| r.loss.is_finite())
        .map_or(start.done, |r| r.iteration);
    match trained.reason {
        StopReason::Interrupted => return Err(TrainError::Interrupted { iterations: done }),
        StopReason::NonFinite => {
            return Err(TrainError::NonFinite {
                item: format!("patient {}: training", request.patient.id),
                loss: trained.records.last().map_or(f64::NAN, |r| r.loss),
                hint: format!(
                    "; the best iterate before it (loss {:.4e}, after {done} iterations) is kept",
                    trained.loss
                ),
            });
        }
        _ => {}
    }
    let facts = TrainingFacts {
        stop_reason: if start.settled {
            StopReason::Settled
        } else {
            trained.reason
        },
        iterations: start.records_before + trained.records.len(),
        evaluations: trained.evaluations,
        wall_s: trained.wall_s,
        total_wall_s: start.earlier_wall_s + trained.wall_s,
        run_id: start.run_id.clone(),
        parameters: fit.problem.parameters(),
        segments: trained.segments.clone(),
    };
    let assessed = Instant::now();
    let field = fit.trained.field_check.take();
    let assessment: Assessment = assess(&fit.problem, &fit.trained.x, field)?;
    fit.wall_s += assessed.elapsed().as_secs_f64();
    let first_s = start.refinement.as_ref().map_or(0.0, |r| r.wall_s);
    Ok(Stage {
        answer: PinnAnswer {
            interior_points: request.settings.interior_points,
            rejected: start.refinement.map(|r| r.rejected),
            wall_s: first_s + fit.wall_s,
            fit,
            assessment,
        },
        facts,
    })
}
