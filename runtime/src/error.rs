//! Errors of the runtime. Every variant names the item that is wrong: the file, the point of a
//! batch, the vessel, the site.

use std::path::PathBuf;

use hemopinn_export::ExportError;
use hemopinn_export::point::PointError;

/// Errors of loading and evaluation.
#[derive(Debug, thiserror::Error)]
pub enum RuntimeError {
    /// The file cannot be opened or mapped.
    #[error("cannot read {}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// Not a valid model file: the reader of `hemopinn_export::weights` refused it (container,
    /// format, schema version, a tensor missing or of the wrong shape, invalid values).
    #[error("not a valid hemopinn model: {0}")]
    Format(ExportError),
    /// The three input arrays of a batch differ in length.
    #[error("{vessels} vessels, {positions} positions and {times} times: the three must have the same length")]
    Lengths {
        /// Vessel indices given.
        vessels: usize,
        /// Positions given.
        positions: usize,
        /// Times given.
        times: usize,
    },
    /// A point of a batch is out of range (its error says how).
    #[error("point {point}: {error}")]
    Point {
        /// Index of the point in the batch.
        point: usize,
        /// What is wrong with it.
        error: PointError,
    },
    /// A vessel index, position or time out of range.
    #[error(transparent)]
    Range(#[from] PointError),
    /// A relative position outside [0, 1].
    #[error("xi = {xi} outside [0, 1]")]
    Xi {
        /// The relative position asked for.
        xi: f64,
    },
    /// A vessel id or name the model does not have.
    #[error("no vessel '{key}': the model has ids {ids:?}")]
    UnknownVessel {
        /// The id or name asked for.
        key: String,
        /// The model's vessel ids.
        ids: Vec<u32>,
    },
    /// A named site the model does not have.
    #[error("the model has no '{site}' site (it has {known:?})")]
    UnknownSite {
        /// The site asked for.
        site: &'static str,
        /// The model's sites.
        known: Vec<String>,
    },
    /// Too few samples per cycle for the clinical summary.
    #[error(
        "samples = {samples}: the clinical summary needs at least {min} samples per cycle to resolve the \
         pressure peak and the flow integral (the default is 256)"
    )]
    Samples {
        /// Samples asked for.
        samples: usize,
        /// Fewest accepted.
        min: usize,
    },
    /// candle failed.
    #[error("candle: {0}")]
    Candle(#[from] candle_core::Error),
}

/// A file the reader refused. (No `#[from]`: the message already carries the reader's error,
/// and a `source` would print it twice in an error chain.)
impl From<ExportError> for RuntimeError {
    fn from(e: ExportError) -> Self {
        Self::Format(e)
    }
}
