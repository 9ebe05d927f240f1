//! # hemopinn-cohorts
//!
//! The cohort folders a validation study reads (`hemopinn validate --cohort`), written as they
//! are solved and resumable: the virtual cohort of the model's own family ([`generate`]), and
//! the external cohorts of other published families, PWDB's subjects ([`pwdb`], a calibration
//! and a held-out half) and the population on ADAN56's network ([`adan56`], all held out).
//! The physics (draws, forward solves, the clinic's measurement) is `hemopinn-models`'; this
//! crate writes the folders. A caller sees the progress through a [`Progress`] and stops a
//! pass with a flag; errors are [`FolderError`]s, naming the folder or file.

mod error;
pub mod external;
pub mod own;
mod progress;

pub use error::FolderError;
pub use external::adan56::adan56;
pub use external::pwdb::pwdb;
pub use external::{Clinic, Pass};
pub use own::{Generated, OwnCohort, generate};
pub use progress::Progress;

/// Most subjects one cohort draws (each is a full-tree forward solve, about 10 s).
pub const MAX_SUBJECTS: usize = 10_000;
