//! The run folder's housekeeping: one run per folder ([`RunDir::claim`]) and the temporaries a
//! killed invocation leaves ([`RunDir::remove_temporaries`]).

use super::RunDir;
use crate::{RunState, TrainError};

/// The files of a run folder besides the exported model ([`hemopinn_export::FILES`]).
const RUN_FILES: [&str; 8] = [
    "checkpoint.json",
    "summary.json",
    "report.html",
    "history.csv",
    "waveforms.csv",
    "resolve.csv",
    "convergence.png",
    "waveforms.png",
];

impl RunDir {
    /// Removes the temporary files (`.NAME.PID.tmp`, `.NAME.PID.tmp.png`) that an invocation
    /// killed while writing left behind: every file is written to one of these and renamed
    /// into place, so a killed run leaves complete files and, at most, such a temporary.
    pub fn remove_temporaries(&self) -> Result<(), TrainError> {
        let Ok(entries) = std::fs::read_dir(&self.path) else {
            return Ok(());
        };
        for e in entries.filter_map(Result::ok) {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.starts_with('.') && (name.ends_with(".tmp") || name.ends_with(".tmp.png")) {
                std::fs::remove_file(e.path()).map_err(|err| TrainError::io(e.path(), err))?;
            }
        }
        Ok(())
    }

    /// Makes this folder the home of a new run: a folder holding another run's files is
    /// refused unless `force`, and then those files are removed (a folder never holds the
    /// files of two runs).
    pub fn claim(&self, force: bool) -> Result<(), TrainError> {
        let held: Vec<&str> = RUN_FILES
            .iter()
            .chain(hemopinn_export::FILES.iter())
            .copied()
            .filter(|f| self.file(f).exists())
            .collect();
        if held.is_empty() {
            return self.remove_temporaries();
        }
        if !force {
            return Err(TrainError::RunState {
                path: self.path.clone(),
                state: RunState::Occupied { file: held[0] },
            });
        }
        for f in held.into_iter().map(|f| self.file(f)) {
            std::fs::remove_file(&f).map_err(|e| TrainError::io(&f, e))?;
        }
        self.remove_temporaries()
    }
}
