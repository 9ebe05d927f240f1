//! The external cohort of PWDB subjects ([`hemopinn_models::external`]), resumable
//! ([`super`]).
//!
//! Layout of the folder: `settings.json`; `calibration/patients/` and `held_out/patients/`
//! (each a cohort folder `hemopinn validate --cohort` takes); `records/pwdb_NNNN.json`; and
//! `external.csv`, one row per subject, rebuilt from the records at the end of every pass.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use hemopinn_export::write_json;
use hemopinn_models::cohort::cuff_errors;
use hemopinn_models::external::{ExternalSubject, simulate, subject_id};
use hemopinn_models::pwdb::{Half, SUBJECT_STRIDE, SUBJECTS, cohort_subjects};
use serde::{Deserialize, Serialize};

use super::{
    Clinic, Outcome, Pass, Settings, Truth, claim, finish, solve_all, write_patient, write_records_csv, write_truth,
};
use crate::{FolderError, Progress};

/// Version of `settings.json` and the records (2: the radial recordings calibrated to the
/// cuff).
const SCHEMA: u32 = 2;

/// One subject's line of `external.csv`: what was measured, or why it could not be.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Record {
    number: u32,
    half: Half,
    outcome: Outcome<Solved>,
}

/// A solved subject's configuration, truth and measurements.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Solved {
    age_years: f64,
    hr_bpm: f64,
    lvet_ms: f64,
    pwdb_sv_ml: f64,
    pwdb_mbp_mmhg: f64,
    #[serde(flatten)]
    truth: Truth,
}

impl Record {
    fn of(s: &ExternalSubject, solve_s: f64) -> Self {
        let c = &s.config;
        Self {
            number: c.number,
            half: s.half,
            outcome: Outcome::Solved(Solved {
                age_years: c.age_years,
                hr_bpm: c.hr_bpm,
                lvet_ms: c.lvet_ms,
                pwdb_sv_ml: c.sv_ml,
                pwdb_mbp_mmhg: c.mbp_mmhg,
                truth: Truth::of(&s.measured, solve_s),
            }),
        }
    }

    fn header() -> String {
        format!(
            "number,half,status,age_years,hr_bpm,lvet_ms,pwdb_sv_ml,pwdb_mbp_mmhg,{}",
            Truth::HEADER
        )
    }

    fn csv_row(&self) -> String {
        let head = format!("{},{}", self.number, self.half.name());
        match &self.outcome {
            Outcome::Failed(reason) => format!(
                "{head},\"failed: {}\"{}",
                reason.replace('"', "'"),
                ",".repeat(5 + Truth::COLUMNS)
            ),
            Outcome::Solved(r) => format!(
                "{head},ok,{:.0},{:.3},{:.0},{:.3},{:.3},{}",
                r.age_years,
                r.hr_bpm,
                r.lvet_ms,
                r.pwdb_sv_ml,
                r.pwdb_mbp_mmhg,
                r.truth.csv()
            ),
        }
    }
}

fn record_path(out: &Path, number: u32) -> PathBuf {
    out.join("records").join(format!("{}.json", subject_id(number)))
}

/// Writes one solved subject's patient file, recording and record.
fn write_subject(out: &Path, s: &ExternalSubject, solve_s: f64) -> Result<(), FolderError> {
    write_patient(&out.join(s.half.name()), &s.measured)?;
    Ok(write_json(&record_path(out, s.config.number), &Record::of(s, solve_s))?)
}

/// Solves and measures PWDB's subjects (every 13th from 1; the first `first` of them when
/// given) from the data folder `data` into `out`, resuming a folder of the same settings,
/// until done or `stop` is set.
pub fn pwdb(
    out: &Path,
    first: Option<usize>,
    clinic: &Clinic,
    data: &Path,
    progress: &dyn Progress,
    stop: &AtomicBool,
) -> Result<Pass, FolderError> {
    let measurement = clinic.measurement()?;
    // One error per PWDB subject number, so a subject's reading does not depend on which
    // others are in the run.
    let errors = cuff_errors(SUBJECTS as usize, clinic.seed, clinic.cuff_error_sd_mmhg)?;
    let settings = Settings {
        schema: SCHEMA,
        family: "pwdb".into(),
        stride: Some(SUBJECT_STRIDE),
        subjects: None,
        measurement,
    };
    let mut subjects = cohort_subjects();
    if let Some(n) = first {
        if n == 0 || n > subjects.len() {
            return Err(FolderError::Count {
                what: "first subjects",
                value: n,
                min: 1,
                max: subjects.len(),
            });
        }
        subjects.truncate(n);
    }
    claim(out, &settings)?;
    for half in [Half::Calibration, Half::HeldOut] {
        let truth = format!(
            "the {} half of the external cohort: PWDB subjects (Charlton et al. 2019), each forward-solved on its own 116-artery \
             network, {}",
            half.name().replace('_', "-"),
            clinic.described()
        );
        write_truth(&out.join(half.name()), &truth)?;
    }
    let todo: Vec<u32> = subjects
        .iter()
        .copied()
        .filter(|&n| !record_path(out, n).exists())
        .collect();
    let wall_s = solve_all(subjects.len(), &todo, progress, stop, |n, t0| {
        match simulate(data, n, &measurement, errors[n as usize - 1]) {
            Ok(s) => write_subject(out, &s, t0.elapsed().as_secs_f64())?,
            Err(e) => {
                let r = Record {
                    number: n,
                    half: Half::of(n),
                    outcome: Outcome::Failed(e.to_string()),
                };
                write_json(&record_path(out, n), &r)?;
                return Ok(Some(format!("{}: failed, recorded: {e}", subject_id(n))));
            }
        }
        Ok(None)
    })?;
    let rows = subjects.iter().map(|&n| record_path(out, n));
    let counts = write_records_csv(&out.join("external.csv"), &Record::header(), rows, |r: &Record| {
        (r.csv_row(), matches!(r.outcome, Outcome::Solved(_)))
    })?;
    finish(counts, subjects.len() - todo.len(), wall_s, stop)
}
