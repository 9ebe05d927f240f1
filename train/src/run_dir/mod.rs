//! The run folder of one inversion: `checkpoint.json` (written during training; a run resumes
//! from it), `summary.json` (the typed [`Summary`]), `history.csv` (every iteration's loss
//! terms), `waveforms.csv` (pressure and velocity at the aortic root, the cuff and the radial
//! site), `resolve.csv` (the forward re-solve's pressures there, against the network's) and
//! the frozen model (`model.safetensors`, `model.onnx`, `model.f64.onnx`,
//! `model.json`). The folder stores, it does not train: the pipeline
//! (`crate::inversion::invert`) hands [`Folder`], the run folder's sink, what to keep. Every
//! file is written atomically (temporary name, then rename).

use std::path::{Path, PathBuf};

use hemopinn_export::{FrozenModel, write_json};
use serde::de::DeserializeOwned;

use crate::check::ResolveTraces;
use crate::inversion::{SUMMARY_VERSION, Summary};
use crate::problem::Problem;
use crate::trainer::Record;
use crate::{RunState, TrainError};

mod checkpoint;
mod folder;
mod pretrain;
mod sink;
mod waveforms;

use checkpoint::new_run_id;
pub use checkpoint::{CHECKPOINT_VERSION, Checkpoint};
pub use sink::{Folder, Progress};
pub use waveforms::{WAVEFORM_SAMPLES, WAVEFORM_SITES, Waveforms};

/// A run folder.
#[derive(Debug, Clone)]
pub struct RunDir {
    path: PathBuf,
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

    /// Reads the checkpoint and summary of a finished run, refusing a folder whose two files
    /// belong to different runs.
    pub fn load_finished(&self) -> Result<(Checkpoint, Summary), TrainError> {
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
        Ok((checkpoint, summary))
    }

    fn create(&self) -> Result<(), TrainError> {
        std::fs::create_dir_all(&self.path).map_err(|e| TrainError::io(&self.path, e))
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
    /// metadata, into `out` (`model.safetensors`, `model.onnx`, `model.f64.onnx`, `model.json`).
    pub fn export(&self, problem: &Problem, x: &[f64], summary: &Summary, out: &Path) -> Result<(), TrainError> {
        Ok(hemopinn_export::write_all(out, &freeze(problem, x, summary))?)
    }

    /// This finished run's frozen model (the problem rebuilt from the checkpoint), as
    /// [`RunDir::export`] writes it.
    pub fn frozen(&self) -> Result<FrozenModel, TrainError> {
        let (checkpoint, summary) = self.load_finished()?;
        let (problem, _) = checkpoint.request().problem()?;
        if checkpoint.x.len() != problem.parameters() {
            return Err(TrainError::Parameters {
                item: format!("{}: the checkpoint", self.path.display()),
                expected: problem.parameters(),
                found: checkpoint.x.len(),
            });
        }
        Ok(freeze(&problem, &checkpoint.x, &summary))
    }
}

/// The frozen network of `problem` at `x`, with `summary` and its card in its metadata.
fn freeze(problem: &Problem, x: &[f64], summary: &Summary) -> FrozenModel {
    let meta = serde_json::to_value(summary).expect("a summary serialises to JSON");
    let mut model = problem.freeze(x, meta);
    model.card = summary.card();
    model
}
