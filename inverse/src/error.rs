//! The inverse crate's errors: each variant names the item that is wrong and, where there is
//! one, the fix.

use hemopinn_models::patient::PatientError;
use hemopinn_models::{SolverError, TreeError};

/// Why an inverse operation failed.
#[derive(Debug, thiserror::Error)]
pub enum InverseError {
    /// A setting is outside its range.
    #[error("{name} = {value}: {expected}")]
    Setting {
        /// The setting (e.g. `prior sd_u`).
        name: String,
        /// Its value.
        value: String,
        /// What it must be.
        expected: String,
    },
    /// A name in a file or a request is not one of the known choices.
    #[error("unknown {what} '{value}': expected {expected}")]
    Unknown {
        /// What was named (mode).
        what: &'static str,
        /// The name given.
        value: String,
        /// The choices.
        expected: &'static str,
    },
    /// The operation does not apply in this mode.
    #[error("mode {mode}: {reason}")]
    Mode {
        /// The mode.
        mode: &'static str,
        /// Why not, and the fix.
        reason: &'static str,
    },
    /// An optimiser or a forward solve it relies on failed.
    #[error("{optimiser}: {message}")]
    Optimiser {
        /// The optimiser (or the step of the method).
        optimiser: &'static str,
        /// What happened.
        message: String,
    },
    /// The tree is invalid.
    #[error(transparent)]
    Tree(#[from] TreeError),
    /// The patient is invalid.
    #[error(transparent)]
    Patient(#[from] PatientError),
    /// A forward solve failed.
    #[error(transparent)]
    Solver(#[from] SolverError),
}

impl InverseError {
    /// A setting `name` whose `value` is not what it must be (`expected`).
    pub fn setting(name: impl Into<String>, value: impl std::fmt::Display, expected: impl Into<String>) -> Self {
        Self::Setting {
            name: name.into(),
            value: value.to_string(),
            expected: expected.into(),
        }
    }
}
