//! A finished run folder as the warm start's network ([`RunDir::pretrained`], what
//! `hemopinn pretrain` ships).

use super::RunDir;
use crate::TrainError;
use crate::pretrained::{PRETRAIN_COMMAND, Pretrained, Provenance};
use crate::problem::Init;

impl RunDir {
    /// The network of this finished PINN run (its checkpoint's final parameters, its
    /// summary's checks), refused unless the run's answer is trusted and it started from
    /// Xavier (a network pre-trained from another pre-trained one would hide where it came
    /// from).
    pub fn pretrained(&self) -> Result<Pretrained, TrainError> {
        let (checkpoint, summary) = self.load_finished()?;
        let refuse = |reason: &str| {
            Err(TrainError::Run {
                path: self.path().to_path_buf(),
                reason: reason.into(),
            })
        };
        let Some(pinn) = summary.pinn.as_ref() else {
            return refuse("is a classical run: pre-train from a PINN run");
        };
        if !pinn.trusted {
            return refuse("its answer is not trusted (a check failed): pre-train from a run that passes");
        }
        if checkpoint.settings.init != Init::Xavier {
            return refuse("started from a pre-trained network: pre-train from a run started from a Xavier draw");
        }
        let (problem, _) = checkpoint.request().problem()?;
        let provenance = Provenance {
            command: PRETRAIN_COMMAND.into(),
            patient: checkpoint.patient.id.clone(),
            mode: checkpoint.mode,
            settings: checkpoint.settings,
            schedule: checkpoint.schedule,
            loss: pinn.loss.total,
            trusted: pinn.trusted,
            version: env!("CARGO_PKG_VERSION").into(),
        };
        Pretrained::of(&problem, &checkpoint.x, provenance)
    }
}
