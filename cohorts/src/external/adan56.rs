//! The ADAN56 family ([`hemopinn_models::adan56`]): the virtual cohort's population draws on
//! ADAN56's network, resumable ([`super`]). Nothing is calibrated on it: every subject is
//! held out.
//!
//! Layout of the folder: `settings.json`; `held_out/patients/` (a cohort folder `hemopinn
//! validate --cohort` takes); `records/adan56_NNN.json`; and `adan56.csv`, one row per
//! subject, rebuilt from the records at the end of every pass.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use hemopinn_export::write_json;
use hemopinn_models::adan56::{Adan56Subject, Family, subject_id};
use hemopinn_models::cohort::{cuff_errors, draw};
use serde::{Deserialize, Serialize};

use super::{
    Clinic, Outcome, Pass, Settings, Truth, claim, finish, solve_all, write_patient, write_records_csv, write_truth,
};
use crate::{FolderError, MAX_SUBJECTS, Progress};

/// Version of `settings.json` and the records.
const SCHEMA: u32 = 1;

/// A solved subject's draw, network factors, truth and measurements.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Solved {
    age_years: f64,
    hr_bpm: f64,
    drawn_sv_ml: f64,
    drawn_map_mmhg: f64,
    drawn_cfpwv_m_s: f64,
    lambda_ct: f64,
    stiffness_factor: f64,
    resistance_factor: f64,
    #[serde(flatten)]
    truth: Truth,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct Record {
    number: u32,
    outcome: Outcome<Solved>,
}

impl Record {
    fn of(s: &Adan56Subject, solve_s: f64) -> Self {
        let d = &s.draw;
        Self {
            number: s.number as u32,
            outcome: Outcome::Solved(Solved {
                age_years: d.age_years,
                hr_bpm: d.heart_rate_bpm,
                drawn_sv_ml: d.sv_ml,
                drawn_map_mmhg: d.map_mmhg,
                drawn_cfpwv_m_s: d.cfpwv_m_s,
                lambda_ct: d.lambda_ct,
                stiffness_factor: s.stiffness_factor,
                resistance_factor: s.resistance_factor,
                truth: Truth::of(&s.measured, solve_s),
            }),
        }
    }

    fn header() -> String {
        format!(
            "number,status,age_years,hr_bpm,drawn_sv_ml,drawn_map_mmhg,drawn_cfpwv_m_s,lambda_ct,stiffness_factor,\
             resistance_factor,{}",
            Truth::HEADER
        )
    }

    fn csv_row(&self) -> String {
        match &self.outcome {
            Outcome::Failed(reason) => format!(
                "{},\"failed: {}\"{}",
                self.number,
                reason.replace('"', "'"),
                ",".repeat(8 + Truth::COLUMNS)
            ),
            Outcome::Solved(r) => format!(
                "{},ok,{:.1},{:.2},{:.2},{:.2},{:.3},{:.3},{:.4},{:.4},{}",
                self.number,
                r.age_years,
                r.hr_bpm,
                r.drawn_sv_ml,
                r.drawn_map_mmhg,
                r.drawn_cfpwv_m_s,
                r.lambda_ct,
                r.stiffness_factor,
                r.resistance_factor,
                r.truth.csv()
            ),
        }
    }
}

fn record_path(out: &Path, number: u32) -> PathBuf {
    out.join("records")
        .join(format!("{}.json", subject_id(number as usize)))
}

/// Solves and measures `n` population draws (`clinic`'s seed) on ADAN56's network into `out`,
/// resuming a folder of the same settings, until done or `stop` is set.
pub fn adan56(
    out: &Path,
    n: usize,
    clinic: &Clinic,
    progress: &dyn Progress,
    stop: &AtomicBool,
) -> Result<Pass, FolderError> {
    if !(1..=MAX_SUBJECTS).contains(&n) {
        return Err(FolderError::Count {
            what: "subjects",
            value: n,
            min: 1,
            max: MAX_SUBJECTS,
        });
    }
    let measurement = clinic.measurement()?;
    let errors = cuff_errors(n, clinic.seed, clinic.cuff_error_sd_mmhg)?;
    let settings = Settings {
        schema: SCHEMA,
        family: "adan56".into(),
        stride: None,
        subjects: Some(n),
        measurement,
    };
    claim(out, &settings)?;
    let dir = out.join("held_out");
    let truth = format!(
        "the ADAN56 family (Boileau et al. 2015's benchmark network, 77 segments), held out: the population draws of \
         `cohort generate --n {n} --seed {}` each on ADAN56's own anatomy, wall law and inflow shape, forward-solved, {}",
        clinic.seed,
        clinic.described()
    );
    write_truth(&dir, &truth)?;
    let draws = draw(n, clinic.seed);
    let numbers: Vec<u32> = (1..=n as u32).collect();
    let todo: Vec<u32> = numbers
        .iter()
        .copied()
        .filter(|&k| !record_path(out, k).exists())
        .collect();
    let family = if todo.is_empty() { None } else { Some(Family::new()?) };
    let wall_s = solve_all(numbers.len(), &todo, progress, stop, |k, t0| {
        let family = family.as_ref().expect("made when a subject is to do");
        let i = k as usize - 1;
        match family.simulate(k as usize, &draws[i], &measurement, errors[i]) {
            Ok(s) => {
                write_patient(&dir, &s.measured)?;
                write_json(&record_path(out, k), &Record::of(&s, t0.elapsed().as_secs_f64()))?;
                Ok(None)
            }
            Err(e) => {
                let r = Record {
                    number: k,
                    outcome: Outcome::Failed(e.to_string()),
                };
                write_json(&record_path(out, k), &r)?;
                Ok(Some(format!("{}: failed, recorded: {e}", subject_id(k as usize))))
            }
        }
    })?;
    let counts = write_records_csv(
        &out.join("adan56.csv"),
        &Record::header(),
        numbers.iter().map(|&k| record_path(out, k)),
        |r: &Record| (r.csv_row(), matches!(r.outcome, Outcome::Solved(_))),
    )?;
    finish(counts, numbers.len() - todo.len(), wall_s, stop)
}
