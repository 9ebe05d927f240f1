//! The training crate's errors: each variant names the item that is wrong and, where there is
//! one, the fix.

use std::path::PathBuf;

use hemopinn_export::ExportError;
use hemopinn_inverse::InverseError;
use hemopinn_models::patient::PatientError;
use hemopinn_models::{SolverError, TreeError};

/// Why a training-crate operation failed.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// The backend cannot run this problem.
    #[error("backend {backend}: {reason}")]
    Backend {
        /// The backend.
        backend: &'static str,
        /// Why not, and the fix.
        reason: &'static str,
    },
    /// The wgpu backend found no GPU adapter it can run on.
    #[error(
        "backend wgpu: no usable GPU adapter ({detail}); install a Vulkan driver (the GPU's own, or \
         Mesa's software device: `apt-get install mesa-vulkan-drivers libvulkan1`) or use the flex \
         (CPU) backend"
    )]
    NoAdapter {
        /// What the runtime reported.
        detail: String,
    },
    /// The tree cannot be used by the PINN.
    #[error("tree '{tree}': {reason}")]
    UnsupportedTree {
        /// Tree id.
        tree: String,
        /// Why.
        reason: &'static str,
    },
    /// A parameter vector does not fit the problem.
    #[error("{item}: {found} parameters, the problem has {expected}")]
    Parameters {
        /// Where the vector came from.
        item: String,
        /// Entries the problem needs.
        expected: usize,
        /// Entries found.
        found: usize,
    },
    /// The loss became non-finite.
    #[error("{item}: the loss is not finite ({loss}){hint}")]
    NonFinite {
        /// Where.
        item: String,
        /// The value.
        loss: f64,
        /// What was kept or what to do.
        hint: String,
    },
    /// Training was stopped (Ctrl-C, a signal, the caller's monitor) before it finished.
    #[error("interrupted after {iterations} iterations")]
    Interrupted {
        /// Iterations done.
        iterations: usize,
    },
    /// A run folder's state does not allow the request.
    #[error("{path}: {reason}")]
    Run {
        /// The run folder or file.
        path: PathBuf,
        /// Why, and the fix.
        reason: String,
    },
    /// A run folder is not in the state the request needs.
    #[error("{}: {state}", path.display())]
    RunState {
        /// The run folder.
        path: PathBuf,
        /// What it holds.
        state: RunState,
    },
    /// The pre-trained network does not fit the problem's layout.
    #[error("init pretrained: the network in {file} was pre-trained with {what} {found}; this problem needs {wanted}")]
    PretrainedLayout {
        /// The pre-trained network's file.
        file: &'static str,
        /// What differs (formulation, tree, outlet harmonics, parameters).
        what: &'static str,
        /// The network's.
        found: String,
        /// The problem's.
        wanted: String,
    },
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// A file is not in the expected format.
    #[error("{path} is not a hemopinn {what}: {message}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What it should hold (checkpoint, summary, subject record).
        what: &'static str,
        /// The parser's message.
        message: String,
    },
    /// A file has another schema version than this build reads.
    #[error("{path} has {what} version {found}, this build reads version {expected}")]
    Version {
        /// The file.
        path: PathBuf,
        /// What it holds.
        what: &'static str,
        /// Its version.
        found: u32,
        /// The version this build reads.
        expected: u32,
    },
    /// A study subject lacks what the study needs.
    #[error("subject {subject}: {reason}")]
    Subject {
        /// Subject id.
        subject: String,
        /// What is missing, and the fix.
        reason: String,
    },
    /// A safetensors container could not be written.
    #[error("safetensors: {0}")]
    Safetensors(#[from] safetensors::SafeTensorError),
    /// A setting is out of range, a name is not one of the choices, or the inverse problem
    /// (the classical method, the posterior, the optimisers) failed.
    #[error(transparent)]
    Inverse(#[from] InverseError),
    /// The tree is invalid.
    #[error(transparent)]
    Tree(#[from] TreeError),
    /// The patient is invalid.
    #[error(transparent)]
    Patient(#[from] PatientError),
    /// A forward solve failed.
    #[error(transparent)]
    Solver(#[from] SolverError),
    /// Writing the frozen model failed.
    #[error(transparent)]
    Export(#[from] ExportError),
}

/// What a run folder holds when a request does not fit it. The front ends add their own fix
/// (the command line its options, [`TrainError::RunState`]).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RunState {
    /// The files of another run (the first one found).
    #[error("holds another run ({file})")]
    Occupied {
        /// A file of that run.
        file: &'static str,
    },
    /// A checkpoint without its summary: the run has not finished.
    #[error("incomplete run (no summary.json: it has not finished)")]
    Unfinished,
    /// A finished run (its summary is there).
    #[error("this run has finished ({done} of {total} iterations; summary.json is there)")]
    Finished {
        /// Iterations done.
        done: usize,
        /// Iterations of its schedule.
        total: usize,
    },
    /// A resumed run asked for fewer SSBroyden2 iterations than it has done.
    #[error("{asked} SSBroyden2 iterations in all is fewer than the {done} this run has done")]
    FewerIterations {
        /// Iterations asked for.
        asked: usize,
        /// Iterations done.
        done: usize,
    },
    /// The summary and the checkpoint belong to different runs.
    #[error("summary.json (run {summary}) and checkpoint.json (run {checkpoint}) belong to different runs")]
    MixedRuns {
        /// The summary's run id.
        summary: String,
        /// The checkpoint's run id.
        checkpoint: String,
    },
}

impl TrainError {
    /// An out-of-range setting.
    pub fn setting(name: impl Into<String>, value: impl std::fmt::Display, expected: impl Into<String>) -> Self {
        InverseError::setting(name, value, expected).into()
    }

    /// A read or write failure of `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            source,
        }
    }
}
