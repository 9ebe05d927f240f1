//! One training run as a state machine: the Rprop warm-up, then SSBroyden2 segment by segment
//! (each one projected onto the data's fit at its start, trained on its own design, and its
//! best iterate put up for selection and for the settled stop), then the answer.

use std::sync::Arc;
use std::time::Instant;

use super::batcher::Evaluator;
use super::objective::RecordingObjective;
use super::record::{Monitor, Phase, Record};
use super::schedule::Schedule;
use crate::check::FieldCheck;
use crate::optim::StopReason;
use crate::optim::rprop::Rprop;
use crate::optim::ssbroyden::{InverseHessianCarry, SsBroyden};
use crate::posterior::{LOG_STEP, Linearisation};
use crate::problem::{Lambdas, Mode, Problem};
use crate::settle::SegmentEnd;

/// How much denser than the training design the design is on which segment-best iterates
/// are compared.
pub const SELECTION_DENSITY: usize = 2;

/// The result of a training run.
#[derive(Debug, Clone)]
pub struct Trained {
    /// Final parameters: the best iterate seen (lowest loss).
    pub x: Vec<f64>,
    /// Its loss.
    pub loss: f64,
    /// Why the run stopped.
    pub reason: StopReason,
    /// Records of this run's iterations.
    pub records: Vec<Record>,
    /// Loss evaluations in this run.
    pub evaluations: usize,
    /// Wall time of this run, s.
    pub wall_s: f64,
    /// The answer at each segment end of this run (none without redraws).
    pub segments: Vec<SegmentEnd>,
    /// The field checks of `x`, when the settled stop made them ([`crate::check::FieldCheck`]:
    /// the assessment reuses them).
    pub field_check: Option<FieldCheck>,
}

/// Trains from `x0`, `done` iterations of the schedule having been run already (0 for a fresh
/// start, the checkpoint's count on resume).
///
/// The SSBroyden2 phase runs in segments between design redraws; the inverse Hessian is
/// carried across segment ends and the line search restarted. With more than one segment, the
/// answer is the segment-best iterate with the lowest loss on an independent dense design
/// (the training losses of different designs are not comparable).
pub fn train(problem: &Problem, x0: Vec<f64>, done: usize, schedule: &Schedule, monitor: &mut dyn Monitor) -> Trained {
    train_with(problem, x0, done, schedule, monitor, &Evaluator::Alone)
}

/// [`train`] with the loss evaluated as `evaluator` says: with a batcher, together with the
/// other trainings that share it (on the CPU backend the same result, to the bit).
pub fn train_with(
    problem: &Problem,
    x0: Vec<f64>,
    done: usize,
    schedule: &Schedule,
    monitor: &mut dyn Monitor,
    evaluator: &Evaluator,
) -> Trained {
    let mut run = Run::new(problem, x0, done, schedule, monitor, evaluator);
    run.warm_up();
    run.start_segments();
    for end in run.segment_ends() {
        run.segment(end);
    }
    run.finish()
}

/// The forward solver's linearisation a projection steps with.
enum Linear {
    /// Clinical mode: the cuff (and more) linearised in the three log multipliers.
    Posterior(Box<Linearisation>),
    /// Validation mode: (dSBP, dDBP) per unit lambda_u, mmHg.
    Cuff((f64, f64)),
}

/// The segment-best iterate with the lowest selection loss so far.
struct Chosen {
    /// Its loss on the selection design.
    selection_loss: f64,
    /// Its parameters.
    x: Vec<f64>,
    /// Whether its field was checked and failed: it is not checked again (a forward solve)
    /// until another iterate is chosen.
    failed: bool,
}

/// Where a training run stands.
struct Run<'a> {
    problem: &'a Problem,
    schedule: &'a Schedule,
    objective: RecordingObjective<'a>,
    /// The current iterate.
    x: Vec<f64>,
    /// Why the run stops (MaxIterations while it goes on).
    reason: StopReason,
    /// The iterations after which a fresh design is drawn.
    redraws: Vec<usize>,
    /// Whether segment starts project the multipliers.
    projecting: bool,
    /// The design segment-best iterates are compared on (with more than one segment).
    selector: Option<Problem>,
    chosen: Option<Chosen>,
    /// The chosen iterate's field checks, when the settled stop made them.
    field_check: Option<FieldCheck>,
    segments: Vec<SegmentEnd>,
    /// The last linearisation and the multipliers it was made at.
    linearised: Option<(Lambdas, Linear)>,
    /// SSBroyden2's inverse Hessian carried from the last segment.
    carried: Option<InverseHessianCarry>,
}

impl<'a> Run<'a> {
    fn new(
        problem: &'a Problem,
        x0: Vec<f64>,
        done: usize,
        schedule: &'a Schedule,
        monitor: &'a mut dyn Monitor,
        evaluator: &Evaluator,
    ) -> Self {
        let redraws = schedule.redraw_points();
        // Selection among segment-best iterates, on a design independent of every training one.
        let selector = (!redraws.is_empty()).then(|| {
            problem
                .variant(u64::MAX, SELECTION_DENSITY, problem.settings.weights.cuff)
                .expect("a problem's own settings build again")
        });
        Self {
            problem,
            schedule,
            objective: RecordingObjective {
                problem,
                segment: None,
                shared: match evaluator {
                    Evaluator::Alone => None,
                    Evaluator::Together(batcher) => Some((batcher.join(), Arc::new(problem.clone()))),
                },
                monitor,
                phase: Phase::Rprop,
                held: 0..0,
                iteration: done,
                evaluations: 0,
                recent: Vec::new(),
                records: Vec::new(),
                best: (f64::INFINITY, x0.clone()),
                start: Instant::now(),
            },
            x: x0,
            reason: StopReason::MaxIterations,
            redraws,
            projecting: schedule.cuff_projection && problem.mode != Mode::Forward,
            selector,
            chosen: None,
            field_check: None,
            segments: Vec::new(),
            linearised: None,
            carried: None,
        }
    }

    /// The Rprop iterations of the schedule not yet done.
    fn warm_up(&mut self) {
        let (rprop, done) = (self.schedule.rprop, self.objective.iteration);
        if done < rprop {
            let out = Rprop::default().run(&mut self.objective, &self.x, rprop - done);
            self.x = out.x;
            if matches!(out.reason, StopReason::Interrupted | StopReason::NonFinite) {
                self.reason = out.reason;
            }
        }
    }

    /// The SSBroyden2 phase begins: with the projection, the projected multipliers are held
    /// (validation mode lambda_u, clinical mode all three).
    fn start_segments(&mut self) {
        self.objective.phase = Phase::Ssbroyden;
        if self.projecting {
            let range = self.problem.physics_range();
            self.objective.held = match self.problem.mode {
                Mode::Clinical => range,
                _ => range.start..range.start + 1,
            };
        }
    }

    /// The iterations at which segments end: each redraw, then the schedule's end.
    fn segment_ends(&self) -> Vec<usize> {
        let mut ends = self.redraws.clone();
        ends.push(self.schedule.total());
        ends
    }

    /// Segment k's design: draw k (draw 0 is the problem's own) with the continuation's cuff
    /// weight; an adaptive draw is made from the iterate `x` at the segment's start. None: the
    /// problem's own design.
    fn design(&self, k: usize, x: &[f64]) -> Option<Problem> {
        let final_weight = self.problem.settings.weights.cuff;
        let weight = final_weight * 10f64.powi(self.schedule.cuff_decades.saturating_sub(k) as i32);
        let built = if k > 0 && self.schedule.adaptive {
            self.problem.adaptive_variant(k as u64, x, weight)
        } else if k > 0 || weight != final_weight {
            self.problem.variant(k as u64, 1, weight)
        } else {
            return None;
        };
        Some(built.expect("a problem's own settings build again"))
    }

    /// Trains the segment that ends at iteration `end` (the part not yet done).
    fn segment(&mut self, end: usize) {
        let from = self.objective.iteration.max(self.schedule.rprop);
        if self.reason != StopReason::MaxIterations || from >= end {
            return;
        }
        let segment_start = from == self.schedule.rprop || self.redraws.contains(&from);
        if self.projecting && segment_start {
            self.project();
        }
        // Row and column i of H zeroed but the diagonal: with the gradient's entry i masked,
        // the steps -H g then never move the held parameter i, and SSBroyden2's rank-two
        // updates (built from H y and s, both zero in entry i) keep them zero. Block-diagonal
        // with positive blocks, H stays positive definite.
        if let Some(carried) = self.carried.as_mut() {
            for i in self.objective.held.clone() {
                carried.h.decouple(i);
            }
        }
        let k = self.redraws.iter().filter(|&&r| r <= from).count();
        self.objective.segment = self.design(k, &self.x).map(Arc::new);
        let (out, carried) =
            SsBroyden::default().run_from(&mut self.objective, &self.x, end - from, self.carried.take());
        self.reason = out.reason;
        self.x = out.x;
        self.carried = Some(carried);
        if self.selector.is_some() && self.select(end) {
            self.reason = StopReason::Settled;
            return;
        }
        let total = self.schedule.total();
        if end < total && matches!(self.reason, StopReason::MaxIterations | StopReason::Converged) {
            // A segment that converged early on its design ends here too: the next design
            // follows.
            self.reason = StopReason::MaxIterations;
            self.objective.best = (f64::INFINITY, self.x.clone());
        }
    }

    /// Moves the multipliers to the data's fit with the field held (a Gauss-Newton step on the
    /// network's cuff misfit, or in clinical mode on the posterior), with the forward solver's
    /// linearisation made again only when the multipliers have moved more than its own step
    /// since it was made (in clinical mode by forward differences, [`Linearisation::at`]).
    fn project(&mut self) {
        let problem = self.problem;
        let l = problem.lambdas(&self.x);
        if self.linearised.as_ref().is_none_or(|(at, _)| !near(*at, l)) {
            let s = match problem.mode {
                Mode::Clinical => Linearisation::at(&problem.tree, l, problem.beat.as_ref())
                    .ok()
                    .map(|s| Linear::Posterior(Box::new(s))),
                _ => crate::classical::cuff_sensitivity(&problem.tree, l).map(Linear::Cuff),
            };
            self.linearised = s.map(|s| (l, s));
        }
        let projected = match self.linearised.as_ref().map(|(_, s)| s) {
            Some(Linear::Posterior(s)) => problem.posterior_projection(&self.x, s),
            Some(Linear::Cuff(j)) => problem.cuff_projection(&self.x, Some(*j)),
            None if problem.mode == Mode::Clinical => None,
            None => problem.cuff_projection(&self.x, None),
        };
        if let Some(projected) = projected {
            self.x = projected;
            self.objective.best = (f64::INFINITY, self.x.clone());
        }
    }

    /// Puts the segment's best iterate up for selection and records the segment's answer;
    /// true when the run has settled. A settled answer ends the run only when its field
    /// passes the checks it will be judged by (fit, mass, re-solve); one that settled on a
    /// field still off its own equations trains on: CO and cSBP settle before a steep wave
    /// front is resolved.
    fn select(&mut self, end: usize) -> bool {
        let Some(selector) = &self.selector else {
            return false;
        };
        let candidate = self.objective.best.1.clone();
        let f = selector.evaluate(&candidate).loss;
        let clinical = self.problem.clinical(&candidate);
        let answer = SegmentEnd {
            iteration: self.objective.iteration,
            wall_s: self.objective.start.elapsed().as_secs_f64(),
            selection_loss: f,
            lambdas: clinical.lambdas,
            co_l_min: clinical.co_l_min,
            csbp_mmhg: clinical.central.sbp_mmhg,
        };
        let better = self
            .chosen
            .as_ref()
            .is_none_or(|c| f < c.selection_loss || c.selection_loss.is_nan());
        if better {
            self.chosen = Some(Chosen {
                selection_loss: f,
                x: candidate,
                failed: false,
            });
        }
        self.segments.push(answer);
        let schedule = self.schedule;
        let settled = schedule.stop_settled
            && end < schedule.total()
            && matches!(self.reason, StopReason::MaxIterations | StopReason::Converged)
            && schedule.settle.settled(&self.segments)
            && self.chosen.as_ref().is_some_and(|c| !c.failed);
        if !settled {
            return false;
        }
        let chosen = self.chosen.as_mut().expect("a segment was chosen");
        let check = FieldCheck::of(self.problem, &chosen.x).ok();
        let passed = check.as_ref().is_some_and(FieldCheck::passed);
        chosen.failed = !passed;
        if passed {
            self.field_check = check;
        }
        passed
    }

    /// The answer: the chosen segment-best iterate, or without selection the best iterate.
    fn finish(self) -> Trained {
        let (loss, x) = match self.chosen {
            Some(c) => (self.problem.evaluate(&c.x).loss, c.x),
            None => self.objective.best,
        };
        Trained {
            x,
            loss,
            reason: self.reason,
            records: self.objective.records,
            evaluations: self.objective.evaluations,
            wall_s: self.objective.start.elapsed().as_secs_f64(),
            segments: self.segments,
            field_check: self.field_check,
        }
    }
}

/// Whether every multiplier of `l` lies within the sensitivity's own step ([`LOG_STEP`], in
/// its log) of `at`: the linearisation there serves at `l` too.
fn near(at: Lambdas, l: Lambdas) -> bool {
    [(at.u, l.u), (at.rt, l.rt), (at.ct, l.ct)]
        .into_iter()
        .all(|(a, b)| (b / a).ln().abs() <= LOG_STEP)
}
