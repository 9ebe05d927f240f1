//! Inverting one patient. A [`Request`] (the patient, what is learned, the PINN's design and
//! schedule) is inverted by [`invert`] as a [`Plan`] says: the PINN on the patient-scaled
//! `reymond8` tree with its a posteriori checks ([`Assessment`]) and a second, denser training
//! when they fail ([`Refine`]), or the classical baseline on the same tree
//! ([`invert_classical`]); either refitted to a self-consistent tree
//! ([`self_consistent`]) when asked, and summarised ([`Summary`], `summary.json`). A [`Sink`]
//! says where training starts and keeps what comes out: `crate::run_dir`'s run folder
//! (checkpoints, resume, files) for the command line, [`Memory`] for the validation study and
//! the Python bindings.

mod assessment;
mod at_answer;
mod baseline;
mod card;
mod describe;
mod outcome;
mod pinn;
mod pipeline;
mod request;
pub mod self_consistent;
mod sink;
mod summary;

pub use assessment::{Assessment, Rejected, assess};
pub use at_answer::{AtAnswer, scaled_for};
pub use baseline::{ClassicalFit, invert_classical};
pub use outcome::{Answer, Outcome};
pub use pinn::{PinnAnswer, PinnFit, train_on};
pub use pipeline::{Plan, Refine, invert, invert_with};
pub use request::{Method, Request};
pub use sink::{Memory, Refinement, Sink, Start};
pub use summary::{CLINICAL_MISFIT_SDS, ClassicalRun, LossReport, PinnRun, SUMMARY_VERSION, Summary, TrainingFacts};
