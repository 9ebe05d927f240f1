//! `checkpoint.json`: what a PINN run needs to continue (its request, its refinement rule, the
//! iterations done, the parameters, the records).

use hemopinn_models::patient::Patient;
use serde::{Deserialize, Serialize};

use crate::inversion::{Refine, Refinement, Request, Start};
use crate::problem::{Mode, Settings};
use crate::trainer::{Record, Schedule};

/// Version of `checkpoint.json`. Version 1 files whose records hold the loss terms as arrays
/// (before the terms were named) are read as well.
pub const CHECKPOINT_VERSION: u32 = 1;

/// What a checkpoint holds: enough to rebuild the problem and continue.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Checkpoint {
    /// Format version ([`CHECKPOINT_VERSION`]).
    pub schema_version: u32,
    /// The run's id (start time and process id), also in its summary: a summary and a
    /// checkpoint of different ids in one folder are never exported together. Empty in
    /// checkpoints written before it was kept.
    #[serde(default)]
    pub run_id: String,
    /// The patient.
    pub patient: Patient,
    /// What is learned.
    pub mode: Mode,
    /// Collocation design and precision.
    pub settings: Settings,
    /// The schedule.
    pub schedule: Schedule,
    /// Iterations done.
    pub iteration: usize,
    /// Parameters after `iteration` iterations (the best iterate once the run has finished;
    /// empty before the first iteration).
    pub x: Vec<f64>,
    /// Every iteration's record so far.
    pub records: Vec<Record>,
    /// Training stopped because the answer settled ([`Schedule::stop_settled`]) before the
    /// schedule's budget was spent (false in checkpoints that predate it).
    #[serde(default)]
    pub settled: bool,
    /// When the run trains again on a denser design (off in checkpoints that predate it).
    #[serde(default)]
    pub refine: Refine,
    /// The first network's checks, once the run trains on the denser design (`settings` is
    /// then the denser one's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub refinement: Option<Refinement>,
}

impl Checkpoint {
    /// The checkpoint of a run of `request`, refined as `refine` says, that has not started.
    pub fn new(request: Request, refine: Refine) -> Self {
        Self {
            schema_version: CHECKPOINT_VERSION,
            run_id: new_run_id(),
            patient: request.patient,
            mode: request.mode,
            settings: request.settings,
            schedule: request.schedule,
            iteration: 0,
            x: vec![],
            records: vec![],
            settled: false,
            refine,
            refinement: None,
        }
    }

    /// Whether training is over: the schedule spent, or the answer settled.
    pub fn training_done(&self) -> bool {
        self.settled || self.iteration >= self.schedule.total()
    }

    /// Where training continues: its parameters (none before the first iteration), the
    /// iterations and seconds done, the run id, and the first network of a refined run.
    pub fn start(&self) -> Start {
        Start {
            x: (!self.x.is_empty()).then(|| self.x.clone()),
            done: self.iteration,
            settled: self.settled,
            records_before: self.records.len(),
            earlier_wall_s: self
                .records
                .last()
                .map_or_else(|| self.refinement.as_ref().map_or(0.0, |r| r.wall_s), |r| r.wall_s),
            run_id: Some(self.run_id.clone()),
            refinement: self.refinement.clone(),
        }
    }

    /// Where the run stands, in words (`schedule_from`: where its schedule came from).
    pub fn progress(&self, schedule_from: &str) -> String {
        let s = self.schedule;
        if !self.training_done() {
            return format!(
                "{} of {} iterations done ({} Rprop + {} SSBroyden2, {schedule_from})",
                self.iteration,
                s.total(),
                s.rprop,
                s.ssbroyden
            );
        }
        let done = if self.settled {
            format!("the answer settled after {} iterations", self.iteration)
        } else {
            format!("{} of {} iterations", self.iteration, s.total())
        };
        format!("training is complete ({done}) but the run was stopped before its summary was written; finishing it")
    }

    /// The request the run carries out.
    pub fn request(&self) -> Request {
        Request {
            patient: self.patient.clone(),
            mode: self.mode,
            settings: self.settings,
            schedule: self.schedule,
        }
    }
}

/// A fresh run id: the start time (ns since the Unix epoch) and the process id, in hex. It
/// names a run, it does not enter any result (the same seed gives the same numbers).
pub fn new_run_id() -> String {
    let ns = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos());
    format!("{ns:x}-{:x}", std::process::id())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::run_dir::RunDir;
    use crate::{RunState, TrainError};

    #[test]
    fn a_settled_checkpoint_is_done_and_trains_no_further_unless_asked() {
        let mut c = Checkpoint::new(
            Request::new(Patient::default_patient(), Mode::Clinical),
            Refine::DEFAULT,
        );
        c.iteration = 750;
        assert!(!c.training_done(), "750 of {} iterations", c.schedule.total());
        assert_eq!(c.start().schedule(&c.schedule), c.schedule);
        c.settled = true;
        assert!(c.training_done());
        // The schedule still to run ends where the run settled: the trainer trains no more.
        let r = c.start().schedule(&c.schedule);
        assert_eq!(r.total(), 750);
        assert_eq!((r.rprop, r.redraw_every), (c.schedule.rprop, c.schedule.redraw_every));
        // A checkpoint from before the flag was kept reads as not settled.
        let mut json = serde_json::to_value(&c).unwrap();
        json.as_object_mut().unwrap().remove("settled");
        let old: Checkpoint = serde_json::from_value(json).unwrap();
        assert!(!old.settled && !old.training_done());
    }

    #[test]
    fn resuming_a_settled_run_with_its_summary_is_refused_unless_more_iterations_are_asked_for() {
        let path = std::env::temp_dir().join(format!("hemopinn-settled-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&path);
        std::fs::create_dir_all(&path).unwrap();
        let dir = RunDir::new(&path);
        let mut c = Checkpoint::new(
            Request::new(Patient::default_patient(), Mode::Clinical),
            Refine::DEFAULT,
        );
        c.iteration = 750;
        c.settled = true;
        dir.save_checkpoint(&c).unwrap();
        std::fs::write(path.join("summary.json"), "{}").unwrap();
        let e = dir.resume(None).unwrap_err();
        assert!(
            matches!(
                &e,
                TrainError::RunState {
                    state: RunState::Finished { done: 750, .. },
                    ..
                }
            ) && e.to_string().contains("has finished"),
            "{e}"
        );
        // More iterations: training goes on from the settled answer, the old summary removed.
        let again = dir.resume(Some(1000)).unwrap();
        assert!(!again.settled && !again.training_done());
        assert!(!path.join("summary.json").exists());
        std::fs::remove_dir_all(&path).unwrap();
    }
}
