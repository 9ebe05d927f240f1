//! The cohort folders' errors: each names the folder or file and, where there is one, the fix.

use std::path::PathBuf;

use hemopinn_export::ExportError;
use hemopinn_models::TreeError;
use hemopinn_models::cohort::CohortError;
use hemopinn_models::external::ExternalError;
use hemopinn_plot::PlotError;

/// Why a cohort folder could not be made or resumed.
#[derive(Debug, thiserror::Error)]
pub enum FolderError {
    /// A count out of its range.
    #[error("{what} {value}: must be {min} to {max}")]
    Count {
        /// What is counted.
        what: &'static str,
        /// The value asked for.
        value: usize,
        /// The fewest accepted.
        min: usize,
        /// The most accepted.
        max: usize,
    },
    /// The folder already holds another cohort.
    #[error("{} already holds a cohort ({files} patient files); write the new one to another folder, or replace it", path.display())]
    Occupied {
        /// The folder.
        path: PathBuf,
        /// Patient files found.
        files: usize,
    },
    /// The folder holds a cohort made with other settings.
    #[error(
        "{} holds an external cohort made with other settings ({found}); write this one to another folder, or rerun with that folder's settings to resume it",
        path.display()
    )]
    OtherSettings {
        /// The folder.
        path: PathBuf,
        /// Its settings, as written.
        found: String,
    },
    /// The pass was stopped (Ctrl-C, SIGTERM) before every subject was solved.
    #[error("interrupted with {missing} subjects still to do: run the same command again to resume")]
    Interrupted {
        /// Subjects still to do.
        missing: usize,
    },
    /// A file could not be read, created or removed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// A file is not what this build writes.
    #[error("{} is not a record of this cohort: {message}", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// The parser's message.
        message: String,
    },
    /// The cohort's settings or draws.
    #[error(transparent)]
    Cohort(#[from] CohortError),
    /// An external family's network.
    #[error(transparent)]
    External(#[from] ExternalError),
    /// A tree.
    #[error(transparent)]
    Tree(#[from] TreeError),
    /// A file could not be written.
    #[error(transparent)]
    Write(#[from] ExportError),
    /// A plot could not be drawn.
    #[error(transparent)]
    Plot(#[from] PlotError),
}

impl FolderError {
    /// A read, create or remove failure of `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            source,
        }
    }
}
