//! The run folder as the pipeline's sink ([`Folder`]): training starts from its checkpoint,
//! every iteration is appended to it (written every few iterations and when the run is
//! stopped), and the finished answer's files are written.

use std::sync::atomic::{AtomicBool, Ordering};

use super::{Checkpoint, Finished, RunDir};
use crate::TrainError;
use crate::inversion::{Answer, Outcome, Refinement, Request, Sink, Start};
use crate::optim::StopReason;
use crate::problem::Problem;
use crate::trainer::{Monitor, Record, Trained};

/// What the command line sees of a run in a folder.
pub trait Progress {
    /// Training begins at `x0` of `problem` after `done` iterations.
    fn started(&mut self, problem: &Problem, x0: &[f64], done: usize);
    /// An iteration's record (its wall time counted from the run's first invocation).
    fn record(&mut self, record: &Record);
}

/// A run folder's sink: the checkpoint kept current during training (every record appended,
/// the parameters of every finite iterate kept, the file written every `every` iterations
/// and when `stop` is set, e.g. by Ctrl-C), and the finished run's files.
pub struct Folder<'a> {
    dir: &'a RunDir,
    checkpoint: Checkpoint,
    /// Wall time of the run's earlier invocations (and of a rejected first network), s.
    earlier_wall_s: f64,
    every: usize,
    stop: &'a AtomicBool,
    progress: &'a mut dyn Progress,
    /// The first failure to write the checkpoint (training stops at it).
    error: Option<TrainError>,
    finished: Option<Finished>,
}

impl<'a> Folder<'a> {
    /// The sink of `dir` for the run of `checkpoint` (a new one, or one to resume), written
    /// every `every` iterations and when `stop` is set.
    pub fn new(
        dir: &'a RunDir,
        checkpoint: Checkpoint,
        every: usize,
        stop: &'a AtomicBool,
        progress: &'a mut dyn Progress,
    ) -> Self {
        Self {
            dir,
            checkpoint,
            earlier_wall_s: 0.0,
            every: every.max(1),
            stop,
            progress,
            error: None,
            finished: None,
        }
    }

    /// The finished run's files, once the pipeline has handed over its answer.
    pub fn into_finished(self) -> Option<Finished> {
        self.finished
    }

    /// Writes the checkpoint, keeping the first failure.
    fn save(&mut self) {
        if let Err(e) = self.dir.save_checkpoint(&self.checkpoint) {
            self.error.get_or_insert(e);
        }
    }
}

impl Monitor for Folder<'_> {
    fn iteration(&mut self, record: &Record, x: &[f64]) -> bool {
        let record = Record {
            wall_s: self.earlier_wall_s + record.wall_s,
            ..record.clone()
        };
        self.progress.record(&record);
        self.checkpoint.records.push(record.clone());
        let finite = record.loss.is_finite();
        if finite {
            self.checkpoint.iteration = record.iteration;
            self.checkpoint.x = x.to_vec();
        }
        let stop = self.stop.load(Ordering::SeqCst);
        if stop || (finite && record.iteration.is_multiple_of(self.every)) {
            self.save();
        }
        !stop && self.error.is_none()
    }
}

impl Sink for Folder<'_> {
    fn start(&mut self, problem: &Problem) -> Result<Start, TrainError> {
        self.dir.create()?;
        self.dir.remove_temporaries()?;
        let start = self.checkpoint.start();
        if let Some(x) = &start.x
            && x.len() != problem.parameters()
        {
            return Err(TrainError::Parameters {
                item: format!("{}: the checkpoint", self.dir.path().display()),
                expected: problem.parameters(),
                found: x.len(),
            });
        }
        self.earlier_wall_s = start.earlier_wall_s;
        Ok(start)
    }

    fn keeps_refitted_trees(&self) -> bool {
        false
    }

    fn started(&mut self, problem: &Problem, x0: &[f64], done: usize) {
        self.checkpoint.x = x0.to_vec();
        self.progress.started(problem, x0, done);
    }

    fn trained(&mut self, trained: &Trained) -> Result<(), TrainError> {
        // The final checkpoint holds the best iterate.
        self.checkpoint.x = trained.x.clone();
        if trained.reason == StopReason::Settled {
            self.checkpoint.settled = true;
        }
        self.save();
        self.error.take().map_or(Ok(()), Err)
    }

    fn refining(&mut self, denser: &Request, x0: Option<&[f64]>, first: &Refinement) -> Result<(), TrainError> {
        // The run goes on as the denser design's, its clock from the first network's seconds.
        let refine = self.checkpoint.refine;
        self.earlier_wall_s = first.wall_s;
        self.checkpoint = Checkpoint {
            run_id: self.checkpoint.run_id.clone(),
            x: x0.map(<[f64]>::to_vec).unwrap_or_default(),
            refinement: Some(first.clone()),
            ..Checkpoint::new(denser.clone(), refine)
        };
        self.dir.save_checkpoint(&self.checkpoint)
    }

    fn finished(&mut self, outcome: &Outcome) -> Result<(), TrainError> {
        let summary = &outcome.summary;
        self.dir.save_summary(summary)?;
        let Answer::Pinn(answer) = &outcome.answer else {
            // A classical run keeps its summary only.
            return Ok(());
        };
        let (problem, x) = (&answer.fit.problem, &answer.fit.trained.x);
        self.dir.write_history(&self.checkpoint.records)?;
        let waveforms = self.dir.write_waveforms(problem, x)?;
        let resolve = answer.assessment.resolve_traces.clone();
        self.dir.write_resolve(&resolve)?;
        // The model is exported from the parameters and summary as read back from their files,
        // as `hemopinn export` of this folder does, so that both give the same bytes: serde_json
        // parses a float to within one ulp of the value written, not always to it exactly.
        let (checkpoint, stored) = self.dir.load_finished()?;
        self.dir.export(problem, &checkpoint.x, &stored, self.dir.path())?;
        self.finished = Some(Finished {
            summary: summary.clone(),
            records: self.checkpoint.records.clone(),
            waveforms,
            resolve,
        });
        Ok(())
    }
}
