//! The report crate's errors, naming the file.

use std::path::PathBuf;

use hemopinn_export::ExportError;
use hemopinn_plot::PlotError;

/// Why a figure or a report page could not be made.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A figure could not be drawn or written.
    #[error(transparent)]
    Plot(#[from] PlotError),
    /// A figure to inline could not be read.
    #[error("{}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// The page could not be written.
    #[error(transparent)]
    Write(#[from] ExportError),
}
