//! The run folder of one inversion: `checkpoint.json` (written during training; a run resumes
//! from it), `summary.json` (the typed [`Summary`]), `history.csv` (every iteration's loss
//! terms), `waveforms.csv` (pressure and velocity at the aortic root, the cuff and the radial
//! site) and the frozen model (`model.safetensors`, `model.onnx`, `model.f64.onnx`,
//! `model.json`), exported from memory at the end of training. Every file is written
//! atomically (temporary name, then rename).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use hemopinn_models::patient::scaling::Scaling;
use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::TrainError;
use crate::inversion::assess;
use crate::optim::StopReason;
use crate::problem::Problem;
use crate::trainer::{Record, train};

mod checkpoint;
mod summary;

use checkpoint::Checkpointing;
pub use checkpoint::{CHECKPOINT_VERSION, Checkpoint};
pub use summary::{ClassicalRun, LossReport, PinnRun, SUMMARY_VERSION, Summary, TrainingFacts};

/// The sites of `waveforms.csv`.
pub const WAVEFORM_SITES: [&str; 3] = ["aortic_root", "cuff", "radial"];

/// Samples per cycle of `waveforms.csv`.
pub const WAVEFORM_SAMPLES: usize = 256;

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
}

/// Fields over one cycle at the [`WAVEFORM_SITES`].
pub struct Waveforms {
    /// Sample times, s.
    pub times: Vec<f64>,
    /// Per site: its name and the fields u (m/s), P (Pa), A (m^2), Q (m^3/s) at each time.
    pub sites: Vec<(&'static str, Vec<[f64; 4]>)>,
}

/// Reads a JSON file of a run folder.
fn read_json<T: DeserializeOwned>(path: &Path, what: &'static str) -> Result<T, TrainError> {
    let text = std::fs::read_to_string(path).map_err(|e| TrainError::io(path, e))?;
    serde_json::from_str(&text).map_err(|e| TrainError::Format {
        path: path.into(),
        what,
        message: e.to_string(),
    })
}

/// An error unless the file at `path` holding a `what` has the version this build reads.
fn check_version(path: PathBuf, what: &'static str, found: u32, expected: u32) -> Result<(), TrainError> {
    if found == expected {
        return Ok(());
    }
    Err(TrainError::Version {
        path,
        what,
        found,
        expected,
    })
}

/// Serialises `value` as pretty JSON and writes it atomically.
pub fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<(), TrainError> {
    // Our types serialise infallibly (string keys only; non-finite floats become null).
    let mut text = serde_json::to_string_pretty(value).expect("hemopinn types serialise to JSON");
    text.push('\n');
    Ok(hemopinn_export::write_atomic(path, text.as_bytes())?)
}

/// Builds the problem of `checkpoint` and its starting point, checking that the checkpoint
/// fits the problem and has iterations left to do.
pub fn prepare(checkpoint: Checkpoint) -> Result<Prepared, TrainError> {
    let (problem, scaling) = checkpoint.request().problem()?;
    let x0 = if checkpoint.x.is_empty() {
        problem.initial()
    } else if checkpoint.x.len() == problem.parameters() {
        checkpoint.x.clone()
    } else {
        return Err(TrainError::Parameters {
            item: "--resume: the checkpoint".into(),
            expected: problem.parameters(),
            found: checkpoint.x.len(),
        });
    };
    let total = checkpoint.schedule.total();
    if checkpoint.iteration >= total {
        return Err(TrainError::setting(
            "--resume: iterations",
            format!("{} of {total} done", checkpoint.iteration),
            "ask for more with --iters",
        ));
    }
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
        let c: Checkpoint = read_json(&path, "checkpoint")?;
        check_version(path, "checkpoint", c.schema_version, CHECKPOINT_VERSION)?;
        Ok(c)
    }

    /// The checkpoint to continue with `ssbroyden` SSBroyden2 iterations in all.
    pub fn resume(&self, ssbroyden: usize) -> Result<Checkpoint, TrainError> {
        let mut c = self.load_checkpoint()?;
        c.schedule.ssbroyden = ssbroyden;
        Ok(c)
    }

    /// Writes `checkpoint.json`.
    pub fn save_checkpoint(&self, c: &Checkpoint) -> Result<(), TrainError> {
        self.create()?;
        write_json(&self.file("checkpoint.json"), c)
    }

    /// Reads `summary.json`; a missing one means the run has not finished.
    pub fn load_summary(&self) -> Result<Summary, TrainError> {
        let path = self.file("summary.json");
        if !path.exists() {
            return Err(TrainError::Run {
                path: self.path.clone(),
                reason: format!(
                    "incomplete run (no summary.json: it has not finished; continue it with `hemopinn invert --resume {}`)",
                    self.path.display()
                ),
            });
        }
        let s: Summary = read_json(&path, "summary")?;
        check_version(path, "summary", s.schema_version, SUMMARY_VERSION)?;
        Ok(s)
    }

    /// Writes `summary.json`.
    pub fn save_summary(&self, s: &Summary) -> Result<(), TrainError> {
        self.create()?;
        write_json(&self.file("summary.json"), s)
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
        let done = checkpoint.iteration;
        let schedule = checkpoint.schedule;
        checkpoint.x = x0.clone();
        let mut monitor = Checkpointing {
            dir: self,
            every: every.max(1),
            stop,
            checkpoint,
            on_record,
            error: None,
        };
        let trained = train(&problem, x0, done, &schedule, &mut monitor);
        // The final checkpoint holds the best iterate.
        monitor.checkpoint.x = trained.x.clone();
        monitor.save();
        if let Some(e) = monitor.error.take() {
            return Err(e);
        }
        let checkpoint = monitor.checkpoint;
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
        let assessment = assess(&problem, &trained.x)?;
        let facts = TrainingFacts {
            stop_reason: trained.reason,
            iterations: checkpoint.records.len(),
            evaluations: trained.evaluations,
            wall_s: trained.wall_s,
            parameters: problem.parameters(),
        };
        let summary = Summary::of_pinn(&checkpoint.request(), &problem.tree.id, &scaling, &assessment, facts);
        self.save_summary(&summary)?;
        self.write_history(&checkpoint.records)?;
        let waveforms = self.write_waveforms(&problem, &trained.x)?;
        // The model is exported from the parameters and summary as read back from their files,
        // as `hemopinn export` of this folder does, so that both give the same bytes: serde_json
        // parses a float to within one ulp of the value written, not always to it exactly.
        self.export(&problem, &self.load_checkpoint()?.x, &self.load_summary()?, &self.path)?;
        Ok(RunEnd::Finished(Box::new(Finished {
            summary,
            records: checkpoint.records,
            waveforms,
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

    /// Writes `waveforms.csv`: the fields of the network at `x` over one cycle at the
    /// [`WAVEFORM_SITES`], [`WAVEFORM_SAMPLES`] times.
    pub fn write_waveforms(&self, problem: &Problem, x: &[f64]) -> Result<Waveforms, TrainError> {
        use hemopinn_models::units::{m3s_to_mls, pa_to_mmhg};
        let tree = &problem.tree;
        let n = WAVEFORM_SAMPLES;
        let period = tree.inflow.period_s();
        let times: Vec<f64> = (0..n).map(|k| k as f64 * period / n as f64).collect();
        let mut csv = String::from("site,vessel_id,xi,t_s,p_mmhg,u_m_s,q_ml_s,a_m2\n");
        let mut sites = vec![];
        for site in WAVEFORM_SITES {
            let s = tree.site(site)?;
            let f = problem.fields(x, &vec![s.vessel; n], &vec![s.xi; n], &times);
            for (t, v) in times.iter().zip(&f) {
                writeln!(
                    csv,
                    "{site},{},{},{t:.6},{:.4},{:.5},{:.5},{:.6e}",
                    tree.vessels[s.vessel].id,
                    s.xi,
                    pa_to_mmhg(v[1]),
                    v[0],
                    m3s_to_mls(v[3]),
                    v[2]
                )
                .expect("writing to a String");
            }
            sites.push((site, f));
        }
        hemopinn_export::write_atomic(&self.file("waveforms.csv"), csv.as_bytes())?;
        Ok(Waveforms { times, sites })
    }

    /// Writes the frozen network of `problem` at `x`, with `summary` in its metadata, into
    /// `out` (`model.safetensors`, `model.onnx`, `model.f64.onnx`, `model.json`).
    pub fn export(&self, problem: &Problem, x: &[f64], summary: &Summary, out: &Path) -> Result<(), TrainError> {
        let meta = serde_json::to_value(summary).expect("a summary serialises to JSON");
        Ok(hemopinn_export::write_all(out, &problem.freeze(x, meta))?)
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
