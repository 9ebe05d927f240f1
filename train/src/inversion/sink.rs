//! Where an inversion's training starts and where its answer goes ([`Sink`]): a run folder
//! (`crate::run_dir::Folder`: checkpoints, resume, files) or memory ([`Memory`]: the study,
//! the Python bindings). The pipeline (`super::pipeline::invert`) trains, checks and
//! summarises; a sink only starts, watches and keeps.

use serde::{Deserialize, Serialize};

use super::assessment::Rejected;
use super::outcome::Outcome;
use super::request::Request;
use crate::TrainError;
use crate::problem::Problem;
use crate::trainer::{Monitor, Record, Schedule, Trained, Unmonitored};

/// The first network of a refined answer: its checks and the seconds it took; training goes
/// on with the denser design.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Refinement {
    /// The first network's checks.
    pub rejected: Rejected,
    /// Seconds its training and assessment took.
    pub wall_s: f64,
}

/// Where a PINN training starts: fresh, or where an earlier invocation stopped.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Start {
    /// The parameters to continue from (none: the request's initial point).
    pub x: Option<Vec<f64>>,
    /// Iterations done.
    pub done: usize,
    /// Whether the training had already settled (the answer stopped moving) when it stopped.
    pub settled: bool,
    /// Records of the earlier invocations.
    pub records_before: usize,
    /// Seconds of the earlier invocations.
    pub earlier_wall_s: f64,
    /// The run's id (a run folder's; none in memory).
    pub run_id: Option<String>,
    /// The first network, when this training is the refined second one.
    pub refinement: Option<Refinement>,
}

impl Start {
    /// The schedule still to run of `asked`: none more once the training has settled.
    pub fn schedule(&self, asked: &Schedule) -> Schedule {
        if self.settled {
            Schedule {
                ssbroyden: self.done.saturating_sub(asked.rprop).max(1),
                ..*asked
            }
        } else {
            *asked
        }
    }
}

/// Where an inversion starts, what sees its iterations, and what keeps its answer.
pub trait Sink: Monitor {
    /// Where the training of `problem` starts (fresh by default).
    fn start(&mut self, _problem: &Problem) -> Result<Start, TrainError> {
        Ok(Start::default())
    }

    /// Whether the sink can keep a PINN answer on a refitted tree (a run folder cannot: it
    /// rebuilds its problem from the request, on the tree fitted at the prior).
    fn keeps_refitted_trees(&self) -> bool {
        true
    }

    /// Training begins at `x0` after `done` iterations.
    fn started(&mut self, _problem: &Problem, _x0: &[f64], _done: usize) {}

    /// A training run ended (it may go on to be checked, or have been stopped).
    fn trained(&mut self, _trained: &Trained) -> Result<(), TrainError> {
        Ok(())
    }

    /// The first network failed its checks: `denser` is trained next, from `x0` (none: from
    /// its initial point).
    fn refining(&mut self, _denser: &Request, _x0: Option<&[f64]>, _first: &Refinement) -> Result<(), TrainError> {
        Ok(())
    }

    /// The answer, checked and summarised.
    fn finished(&mut self, _outcome: &Outcome) -> Result<(), TrainError> {
        Ok(())
    }
}

/// The in-memory sink: a fresh start, `M` sees every iteration, nothing is kept.
#[derive(Debug, Default)]
pub struct Memory<M = Unmonitored>(pub M);

impl<M: Monitor> Monitor for Memory<M> {
    fn iteration(&mut self, record: &Record, x: &[f64]) -> bool {
        self.0.iteration(record, x)
    }
}

impl<M: Monitor> Sink for Memory<M> {}
