//! The external cohorts' folders, PWDB's ([`pwdb`]) and ADAN56's ([`adan56`]), and what they
//! share: each subject's patient file, radial recording and record are written as it is
//! solved; a stopped pass is resumed by running it again on the same folder, and a folder made
//! with other settings is refused ([`FolderError::OtherSettings`]).

pub mod adan56;
pub mod pwdb;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use hemopinn_export::{write_atomic, write_json};
use hemopinn_models::cohort::Recording;
use hemopinn_models::external::{Measured, Measurement};
use hemopinn_models::patient::Patient;
use hemopinn_models::patient::waveform::RadialWaveform;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::{FolderError, Progress};

/// How the clinic measures each subject (both external cohorts take it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clinic {
    /// SD of the cuff's seeded device error, mmHg.
    pub cuff_error_sd_mmhg: f64,
    /// SD of the tonometer's white noise on the radial recording, mmHg.
    pub radial_noise_sd_mmhg: f64,
    /// Seed of the device errors and recordings (and of ADAN56's population draws).
    pub seed: u64,
}

impl Default for Clinic {
    fn default() -> Self {
        Self {
            cuff_error_sd_mmhg: 5.0,
            radial_noise_sd_mmhg: 1.0,
            seed: 1,
        }
    }
}

impl Clinic {
    /// The measurement, its recording checked.
    pub fn measurement(&self) -> Result<Measurement, FolderError> {
        let m = Measurement {
            cuff_error_sd_mmhg: self.cuff_error_sd_mmhg,
            recording: Recording {
                noise_sd_mmhg: self.radial_noise_sd_mmhg,
                ..Recording::default()
            },
            seed: self.seed,
        };
        m.recording.validate()?;
        Ok(m)
    }

    /// How the subjects were measured, for `TRUTH.txt`.
    fn described(&self) -> String {
        format!(
            "measured as a clinic would (cuff device error SD {} mmHg, cfPWV foot to foot, tonometer noise SD {} mmHg)",
            self.cuff_error_sd_mmhg, self.radial_noise_sd_mmhg
        )
    }
}

/// What a pass over an external cohort did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pass {
    /// Subjects in the folder solved (this pass and earlier ones).
    pub solved: usize,
    /// Subjects whose solve failed (recorded).
    pub failed: usize,
    /// Subjects still to do.
    pub missing: usize,
    /// Subjects this pass found solved already.
    pub already: usize,
    /// Seconds of this pass.
    pub wall_s: f64,
    /// Threads it ran on.
    pub threads: usize,
}

impl std::fmt::Display for Pass {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} subjects solved, {} failed, {} still to do ({:.1} s, {} threads)",
            self.solved, self.failed, self.missing, self.wall_s, self.threads
        )
    }
}

/// What made a cohort; a folder's subjects all share it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Settings {
    schema: u32,
    family: String,
    /// PWDB: every how many-th subject is taken.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    stride: Option<u32>,
    /// ADAN56: how many population draws (a Latin hypercube's strata depend on it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    subjects: Option<usize>,
    measurement: Measurement,
}

/// A subject's record: what was measured, or why it could not be.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
enum Outcome<S> {
    Solved(S),
    Failed(String),
}

/// What every external subject's record holds beside its family's parameters: the truth, the
/// clinic's measurement and the solve.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Truth {
    co_l_min: f64,
    sv_ml: f64,
    csbp_mmhg: f64,
    cdbp_mmhg: f64,
    cuff_sbp_true_mmhg: f64,
    cuff_dbp_true_mmhg: f64,
    cuff_error_sbp_mmhg: f64,
    cuff_error_dbp_mmhg: f64,
    cfpwv_m_s: f64,
    path_m: f64,
    cycles: usize,
    solve_s: f64,
}

impl Truth {
    /// The CSV columns, in [`Self::csv`]'s order.
    const HEADER: &str = "co_l_min,sv_ml,csbp_mmhg,cdbp_mmhg,cuff_sbp_true_mmhg,cuff_dbp_true_mmhg,\
                          cuff_error_sbp_mmhg,cuff_error_dbp_mmhg,cfpwv_m_s,path_m,cycles,solve_s";
    /// How many columns [`Self::HEADER`] names.
    const COLUMNS: usize = 12;

    fn of(m: &Measured, solve_s: f64) -> Self {
        let cuff = m.metrics.cuff.expect("a measured subject has a cuff");
        Self {
            co_l_min: m.metrics.co_l_min,
            sv_ml: m.metrics.sv_ml,
            csbp_mmhg: m.metrics.central.sbp_mmhg,
            cdbp_mmhg: m.metrics.central.dbp_mmhg,
            cuff_sbp_true_mmhg: cuff.sbp_mmhg,
            cuff_dbp_true_mmhg: cuff.dbp_mmhg,
            cuff_error_sbp_mmhg: m.cuff_error_mmhg.0,
            cuff_error_dbp_mmhg: m.cuff_error_mmhg.1,
            cfpwv_m_s: m.transit.cfpwv_m_s,
            path_m: m.transit.path_m,
            cycles: m.solution.cycles,
            solve_s,
        }
    }

    /// The CSV cells.
    fn csv(&self) -> String {
        format!(
            "{:.4},{:.3},{:.2},{:.2},{:.2},{:.2},{:.2},{:.2},{:.3},{:.4},{},{:.1}",
            self.co_l_min,
            self.sv_ml,
            self.csbp_mmhg,
            self.cdbp_mmhg,
            self.cuff_sbp_true_mmhg,
            self.cuff_dbp_true_mmhg,
            self.cuff_error_sbp_mmhg,
            self.cuff_error_dbp_mmhg,
            self.cfpwv_m_s,
            self.path_m,
            self.cycles,
            self.solve_s
        )
    }
}

/// Writes settings.json, or checks that the folder's equal `settings`.
fn claim(out: &Path, settings: &Settings) -> Result<(), FolderError> {
    let path = out.join("settings.json");
    if let Ok(text) = std::fs::read_to_string(&path) {
        let old: Settings = serde_json::from_str(&text).map_err(|e| FolderError::Format {
            path: path.clone(),
            message: e.to_string(),
        })?;
        if &old != settings {
            return Err(FolderError::OtherSettings {
                path: out.into(),
                found: text.trim().into(),
            });
        }
        return Ok(());
    }
    let records = out.join("records");
    std::fs::create_dir_all(&records).map_err(|e| FolderError::io(records, e))?;
    Ok(write_json(&path, settings)?)
}

/// Writes a cohort folder's `TRUTH.txt` (what its subjects are), creating `patients/`.
fn write_truth(dir: &Path, truth: &str) -> Result<(), FolderError> {
    let patients = dir.join("patients");
    std::fs::create_dir_all(&patients).map_err(|e| FolderError::io(patients, e))?;
    Ok(write_atomic(&dir.join("TRUTH.txt"), format!("{truth}\n").as_bytes())?)
}

/// Writes a measured subject's patient file and radial recording into cohort folder `dir`.
fn write_patient(dir: &Path, m: &Measured) -> Result<(), FolderError> {
    let dir = dir.join("patients");
    let id = &m.patient.id;
    let file = format!("{id}_radial.csv");
    write_atomic(&dir.join(&file), m.radial.to_csv().as_bytes())?;
    let patient = Patient {
        radial_waveform: Some(RadialWaveform {
            file: Some(file),
            ..Default::default()
        }),
        ..m.patient.clone()
    };
    Ok(write_atomic(
        &dir.join(format!("{id}.toml")),
        patient.to_toml().as_bytes(),
    )?)
}

/// Solves the subjects `todo` of a cohort of `total` in parallel until done or `stop` is set.
/// `solve(number, start)` writes the subject's files and returns a line to show (a failure it
/// recorded) or None. Returns the seconds the pass took.
fn solve_all(
    total: usize,
    todo: &[u32],
    progress: &dyn Progress,
    stop: &AtomicBool,
    solve: impl Fn(u32, Instant) -> Result<Option<String>, FolderError> + Sync,
) -> Result<f64, FolderError> {
    progress.begin(todo.len(), total);
    let start = Instant::now();
    todo.par_iter().try_for_each(|&n| -> Result<(), FolderError> {
        if stop.load(Ordering::SeqCst) {
            return Ok(());
        }
        if let Some(line) = solve(n, Instant::now())? {
            progress.line(&line);
        }
        progress.step();
        Ok(())
    })?;
    progress.end();
    Ok(start.elapsed().as_secs_f64())
}

/// Rebuilds a cohort's CSV from its records at `paths` (in order; a missing one is still to
/// do): `row(record)` is its line and whether it was solved. Returns (solved, failed, missing).
fn write_records_csv<R: serde::de::DeserializeOwned>(
    csv_path: &Path,
    header: &str,
    paths: impl Iterator<Item = PathBuf>,
    row: impl Fn(&R) -> (String, bool),
) -> Result<(usize, usize, usize), FolderError> {
    let mut csv = format!("{header}\n");
    let (mut ok, mut failed, mut missing) = (0, 0, 0);
    for path in paths {
        let Ok(text) = std::fs::read_to_string(&path) else {
            missing += 1;
            continue;
        };
        let r: R = serde_json::from_str(&text).map_err(|e| FolderError::Format {
            path: path.clone(),
            message: e.to_string(),
        })?;
        let (line, solved) = row(&r);
        if solved {
            ok += 1;
        } else {
            failed += 1;
        }
        csv.push_str(&line);
        csv.push('\n');
    }
    write_atomic(csv_path, csv.as_bytes())?;
    Ok((ok, failed, missing))
}

/// The pass's figures, refusing an interrupted one ([`FolderError::Interrupted`]) after its
/// CSV is written.
fn finish(
    (solved, failed, missing): (usize, usize, usize),
    already: usize,
    wall_s: f64,
    stop: &AtomicBool,
) -> Result<Pass, FolderError> {
    if stop.load(Ordering::SeqCst) && missing > 0 {
        return Err(FolderError::Interrupted { missing });
    }
    Ok(Pass {
        solved,
        failed,
        missing,
        already,
        wall_s,
        threads: rayon::current_num_threads(),
    })
}
