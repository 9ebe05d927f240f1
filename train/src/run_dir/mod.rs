//! The run folder of one inversion: `checkpoint.json` (written during training; a run resumes
//! from it), `summary.json` (the typed [`Summary`]), `history.csv` (every iteration's loss
//! terms), `waveforms.csv` (pressure and velocity at the aortic root, the cuff and the radial
//! site), `resolve.csv` (the forward re-solve's pressures there, against the network's) and
//! the frozen model (`model.safetensors`, `model.onnx`, `model.f64.onnx`,
//! `model.json`), exported from memory at the end of training. Every file is written
//! atomically (temporary name, then rename).

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use hemopinn_export::write_json;
use hemopinn_models::patient::scaling::Scaling;
use serde::de::DeserializeOwned;

use crate::check::ResolveTraces;
use crate::inversion::assess;
use crate::optim::StopReason;
use crate::problem::Problem;
use crate::trainer::{Record, train};
use crate::{RunState, TrainError};

mod card;
mod checkpoint;
mod folder;
mod summary;
mod waveforms;

pub use checkpoint::{CHECKPOINT_VERSION, Checkpoint};
use checkpoint::{Checkpointing, new_run_id};
pub use summary::{CLINICAL_MISFIT_SDS, ClassicalRun, LossReport, PinnRun, SUMMARY_VERSION, Summary, TrainingFacts};
pub use waveforms::{WAVEFORM_SAMPLES, WAVEFORM_SITES, Waveforms};

/// A run folder.
#[derive(Debug, Clone)]
pub struct RunDir {
    path: PathBuf,
}

/// A run ready to train: its problem, starting point and checkpoint.
pub struct Prepared {
    /// The problem of the checkpoint's request.
    pub problem: Problem,
    /// The scaling that made its tree.
    pub scaling: Scaling,
    /// Where training starts (the checkpoint's parameters, or the initial point).
    pub x0: Vec<f64>,
    /// The checkpoint training continues.
    pub checkpoint: Checkpoint,
}

/// How a call of [`RunDir::train`] ended.
pub enum RunEnd {
    /// Stopped by the stop flag; the checkpoint holds `iteration` iterations.
    Interrupted {
        /// Iterations done.
        iteration: usize,
    },
    /// Finished: every file is written.
    Finished(Box<Finished>),
}

/// A finished run.
pub struct Finished {
    /// What `summary.json` holds.
    pub summary: Summary,
    /// Every iteration's record (`history.csv`).
    pub records: Vec<Record>,
    /// What `waveforms.csv` holds.
    pub waveforms: Waveforms,
    /// What `resolve.csv` holds: the forward re-solve's pressures against the network's.
    pub resolve: ResolveTraces,
}

/// Reads a versioned JSON file of a run folder: its `schema_version` is checked before the
/// rest is parsed, so a file of another version is named as such, not as malformed.
fn read_versioned<T: DeserializeOwned>(path: &Path, what: &'static str, expected: u32) -> Result<T, TrainError> {
    let text = std::fs::read_to_string(path).map_err(|e| TrainError::io(path, e))?;
    let malformed = |message: String| TrainError::Format {
        path: path.into(),
        what,
        message,
    };
    let value: serde_json::Value = serde_json::from_str(&text).map_err(|e| malformed(e.to_string()))?;
    let found = value
        .get("schema_version")
        .and_then(serde_json::Value::as_u64)
        .ok_or_else(|| malformed("no schema_version".into()))?;
    if found != u64::from(expected) {
        return Err(TrainError::Version {
            path: path.into(),
            what,
            found: u32::try_from(found).unwrap_or(u32::MAX),
            expected,
        });
    }
    serde_json::from_value(value).map_err(|e| malformed(e.to_string()))
}

/// Builds the problem of `checkpoint` and its starting point, checking that the checkpoint
/// fits the problem. One with no iterations left trains no more: [`RunDir::train`] then
/// finishes the run from its parameters.
pub fn prepare(checkpoint: Checkpoint) -> Result<Prepared, TrainError> {
    let (problem, scaling) = checkpoint.request().problem()?;
    let x0 = if checkpoint.x.is_empty() {
        crate::pretrained::initial_point(&problem)?
    } else if checkpoint.x.len() == problem.parameters() {
        checkpoint.x.clone()
    } else {
        return Err(TrainError::Parameters {
            item: "the checkpoint".into(),
            expected: problem.parameters(),
            found: checkpoint.x.len(),
        });
    };
    Ok(Prepared {
        problem,
        scaling,
        x0,
        checkpoint,
    })
}

impl RunDir {
    /// The run folder at `path` (created when files are first written).
    pub fn new(path: impl Into<PathBuf>) -> Self {
        Self { path: path.into() }
    }

    /// Its path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn file(&self, name: &str) -> PathBuf {
        self.path.join(name)
    }

    /// Reads `checkpoint.json`, checking its version.
    pub fn load_checkpoint(&self) -> Result<Checkpoint, TrainError> {
        let path = self.file("checkpoint.json");
        read_versioned(&path, "checkpoint", CHECKPOINT_VERSION)
    }

    /// The checkpoint to continue: its own schedule, or `ssbroyden` SSBroyden2 iterations in
    /// all when given (not fewer than are done). A checkpoint whose training is complete but
    /// whose summary was never written (a kill between the two) is returned as it is, so that
    /// the run is finished without more training; one whose summary is there is refused
    /// unless more iterations are asked for, and then its summary is removed (it no longer
    /// describes the checkpoint).
    pub fn resume(&self, ssbroyden: Option<usize>) -> Result<Checkpoint, TrainError> {
        let mut c = self.load_checkpoint()?;
        if c.run_id.is_empty() {
            c.run_id = new_run_id();
        }
        let done = c.iteration.saturating_sub(c.schedule.rprop);
        if let Some(s) = ssbroyden {
            if s < done {
                return Err(TrainError::RunState {
                    path: self.path.clone(),
                    state: RunState::FewerIterations { asked: s, done },
                });
            }
            c.schedule.ssbroyden = s;
            // More iterations asked for: training goes on from the settled answer.
            c.settled = false;
        }
        let summary = self.file("summary.json");
        if summary.exists() {
            if c.training_done() {
                return Err(TrainError::RunState {
                    path: self.path.clone(),
                    state: RunState::Finished {
                        done: c.iteration,
                        total: c.schedule.total(),
                    },
                });
            }
            // The run goes on: its old summary no longer describes the checkpoint.
            std::fs::remove_file(&summary).map_err(|e| TrainError::io(&summary, e))?;
        }
        Ok(c)
    }

    /// Writes `checkpoint.json`.
    pub fn save_checkpoint(&self, c: &Checkpoint) -> Result<(), TrainError> {
        self.create()?;
        Ok(write_json(&self.file("checkpoint.json"), c)?)
    }

    /// Reads `summary.json`; a missing one means the run has not finished.
    pub fn load_summary(&self) -> Result<Summary, TrainError> {
        let path = self.file("summary.json");
        if !path.exists() {
            return Err(TrainError::RunState {
                path: self.path.clone(),
                state: RunState::Unfinished,
            });
        }
        read_versioned(&path, "summary", SUMMARY_VERSION)
    }

    /// Writes `summary.json`.
    pub fn save_summary(&self, s: &Summary) -> Result<(), TrainError> {
        self.create()?;
        Ok(write_json(&self.file("summary.json"), s)?)
    }

    fn create(&self) -> Result<(), TrainError> {
        std::fs::create_dir_all(&self.path).map_err(|e| TrainError::io(&self.path, e))
    }

    /// Trains a prepared run, checkpointing every `every` iterations and when `stop` is set
    /// (then it returns [`RunEnd::Interrupted`]); `on_record` sees every iteration (a progress
    /// bar). A finished run writes its summary, history, waveforms and frozen model.
    pub fn train(
        &self,
        prepared: Prepared,
        every: usize,
        stop: &AtomicBool,
        on_record: &mut dyn FnMut(&Record),
    ) -> Result<RunEnd, TrainError> {
        let Prepared {
            problem,
            scaling,
            x0,
            mut checkpoint,
        } = prepared;
        self.create()?;
        self.remove_temporaries()?;
        let done = checkpoint.iteration;
        let schedule = checkpoint.remaining_schedule();
        let was_settled = checkpoint.settled;
        checkpoint.x = x0.clone();
        // Wall time of the invocations before this one (the records' times run on from it).
        let earlier_wall_s = checkpoint.records.last().map_or(0.0, |r| r.wall_s);
        let mut monitor = Checkpointing {
            dir: self,
            earlier_wall_s,
            every: every.max(1),
            stop,
            checkpoint,
            on_record,
            error: None,
        };
        let mut trained = train(&problem, x0, done, &schedule, &mut monitor);
        // The final checkpoint holds the best iterate.
        monitor.checkpoint.x = trained.x.clone();
        if trained.reason == StopReason::Settled {
            monitor.checkpoint.settled = true;
        }
        monitor.save();
        if let Some(e) = monitor.error.take() {
            return Err(e);
        }
        let checkpoint = monitor.checkpoint;
        let stop_reason = if was_settled {
            StopReason::Settled
        } else {
            trained.reason
        };
        match trained.reason {
            StopReason::Interrupted => {
                return Ok(RunEnd::Interrupted {
                    iteration: checkpoint.iteration,
                });
            }
            StopReason::NonFinite => {
                return Err(TrainError::Run {
                    path: self.file("checkpoint.json"),
                    reason: format!(
                        "the loss became non-finite after {} iterations; the best iterate (loss {:.4e}) is kept here",
                        checkpoint.records.len(),
                        trained.loss
                    ),
                });
            }
            _ => {}
        }
        let field = trained.field_check.take();
        let assessment = assess(&problem, &trained.x, field)?;
        let facts = TrainingFacts {
            stop_reason,
            iterations: checkpoint.records.len(),
            evaluations: trained.evaluations,
            wall_s: trained.wall_s,
            total_wall_s: earlier_wall_s + trained.wall_s,
            run_id: Some(checkpoint.run_id.clone()),
            parameters: problem.parameters(),
            segments: trained.segments.clone(),
        };
        let summary = Summary::of_pinn(&checkpoint.request(), &problem.tree.id, &scaling, &assessment, facts);
        self.save_summary(&summary)?;
        self.write_history(&checkpoint.records)?;
        let waveforms = self.write_waveforms(&problem, &trained.x)?;
        self.write_resolve(&assessment.resolve_traces)?;
        // The model is exported from the parameters and summary as read back from their files,
        // as `hemopinn export` of this folder does, so that both give the same bytes: serde_json
        // parses a float to within one ulp of the value written, not always to it exactly.
        self.export(&problem, &self.load_checkpoint()?.x, &self.load_summary()?, &self.path)?;
        Ok(RunEnd::Finished(Box::new(Finished {
            summary,
            records: checkpoint.records,
            waveforms,
            resolve: assessment.resolve_traces,
        })))
    }

    /// Writes `history.csv`: one row per record.
    pub fn write_history(&self, records: &[Record]) -> Result<(), TrainError> {
        let mut s = Record::csv_header();
        s.push('\n');
        for r in records {
            s.push_str(&r.csv_row());
            s.push('\n');
        }
        Ok(hemopinn_export::write_atomic(&self.file("history.csv"), s.as_bytes())?)
    }

    /// Writes the frozen network of `problem` at `x`, with `summary` and its card in its
    /// metadata, into
    /// `out` (`model.safetensors`, `model.onnx`, `model.f64.onnx`, `model.json`).
    pub fn export(&self, problem: &Problem, x: &[f64], summary: &Summary, out: &Path) -> Result<(), TrainError> {
        let meta = serde_json::to_value(summary).expect("a summary serialises to JSON");
        let mut model = problem.freeze(x, meta);
        model.card = summary.card();
        Ok(hemopinn_export::write_all(out, &model)?)
    }

    /// Exports this finished run's frozen model into `out` again (the problem rebuilt from the
    /// checkpoint).
    pub fn export_to(&self, out: &Path) -> Result<(), TrainError> {
        if !self.path.is_dir() {
            return Err(TrainError::Run {
                path: self.path.clone(),
                reason: "no such folder".into(),
            });
        }
        let checkpoint = self.load_checkpoint()?;
        let summary = self.load_summary()?;
        if let Some(id) = &summary.run_id
            && !checkpoint.run_id.is_empty()
            && *id != checkpoint.run_id
        {
            return Err(TrainError::RunState {
                path: self.path.clone(),
                state: RunState::MixedRuns {
                    summary: id.clone(),
                    checkpoint: checkpoint.run_id.clone(),
                },
            });
        }
        let (problem, _) = checkpoint.request().problem()?;
        if checkpoint.x.len() != problem.parameters() {
            return Err(TrainError::Parameters {
                item: format!("{}: the checkpoint", self.path.display()),
                expected: problem.parameters(),
                found: checkpoint.x.len(),
            });
        }
        self.export(&problem, &checkpoint.x, &summary, out)
    }
}
