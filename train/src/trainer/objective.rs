//! The problem as an optimiser objective: the loss and its gradient on the current design, the
//! held parameters masked, and a [`Record`] of every accepted iterate for the [`Monitor`].

use std::sync::Arc;
use std::time::Instant;

use super::batcher::Member;
use super::record::{Monitor, Phase, Record};
use crate::optim::Objective;
use crate::problem::{Problem, Terms};

/// The problem as an optimiser objective, recording every accepted iterate.
pub(super) struct RecordingObjective<'a> {
    pub(super) problem: &'a Problem,
    /// The current segment's design when it is not the problem's own.
    pub(super) segment: Option<Arc<Problem>>,
    /// With a batcher: this training's place in it and the problem shared with it.
    pub(super) shared: Option<(Member, Arc<Problem>)>,
    pub(super) monitor: &'a mut dyn Monitor,
    pub(super) phase: Phase,
    /// Parameters held fixed (gradient masked): the projected multipliers' thetas.
    pub(super) held: std::ops::Range<usize>,
    pub(super) iteration: usize,
    pub(super) evaluations: usize,
    pub(super) recent: Vec<(u64, Terms<f64>)>,
    pub(super) records: Vec<Record>,
    pub(super) best: (f64, Vec<f64>),
    pub(super) start: Instant,
}

impl RecordingObjective<'_> {
    /// The design being trained on.
    pub(super) fn design(&self) -> &Problem {
        self.segment.as_deref().unwrap_or(self.problem)
    }
}

impl Objective for RecordingObjective<'_> {
    fn value_and_gradient(&mut self, x: &[f64], g: &mut [f64]) -> f64 {
        let e = match &self.shared {
            Some((member, problem)) => member.evaluate(self.segment.as_ref().unwrap_or(problem), x),
            None => self.design().evaluate(x),
        };
        g.copy_from_slice(&e.gradient);
        if self.phase == Phase::Rprop {
            // The warm-up fits the fields at the prior lambdas: Rprop's sign steps would drive
            // a bounded lambda into its saturated tail (zero gradient) within a few steps.
            g[self.problem.physics_range()].fill(0.0);
        } else {
            g[self.held.clone()].fill(0.0);
        }
        self.evaluations += 1;
        self.recent.push((e.loss.to_bits(), e.terms));
        e.loss
    }

    fn accept(&mut self, x: &[f64], f: f64) -> bool {
        self.iteration += 1;
        let terms = self
            .recent
            .iter()
            .rev()
            .find(|(bits, _)| *bits == f.to_bits())
            .map_or(Terms::splat(f64::NAN), |(_, t)| *t);
        self.recent.clear();
        if f < self.best.0 {
            self.best = (f, x.to_vec());
        }
        let lambdas = self.problem.lambdas(x);
        let record = Record {
            iteration: self.iteration,
            phase: self.phase,
            loss: f,
            terms,
            lambdas,
            co_l_min: self.problem.cardiac_output_l_min(lambdas.u),
            evaluations: self.evaluations,
            wall_s: self.start.elapsed().as_secs_f64(),
        };
        let go_on = self.monitor.iteration(&record, x);
        self.records.push(record);
        go_on
    }
}
