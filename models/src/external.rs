//! The external cohorts (issue 51): subjects of other published model families, PWDB
//! ([`crate::pwdb`], each subject on its own 116-artery network) and ADAN56
//! ([`crate::adan56`]), solved with our forward solver and measured as a clinic would
//! ([`measure`]):
//! - the cuff: the simulated cuff site's SBP and DBP plus a seeded device error
//!   ([`crate::cohort::cuff_errors`], SD 5 mmHg by default, the error the posterior assumes);
//! - cfPWV foot to foot on the carotid and femoral traces over the path-length estimate
//!   ([`crate::clinic`]);
//! - the radial beat: a tonometer recording of the wrist site with white noise
//!   ([`crate::cohort::radial_recording`]), calibrated to the cuff's MAP and DBP as a
//!   tonometer stores it ([`calibrated_to_cuff`]);
//! - age from the family; sex male and height 1.70 m, the person PWDB's baseline network and
//!   openBF's generator stand for (neither family varies them).
//!
//! The truth is the subject's own: CO and SV the net flow through its aortic root, central SBP
//! and DBP at the root. No multipliers are recorded: the subject is not made from ours.

pub mod table;

use std::path::Path;

use crate::clinic::{Transit, foot_to_foot_cfpwv};
use crate::cohort::{Recording, radial_recording};
use crate::metrics::ClinicalMetrics;
use crate::patient::beat::Harmonics;
use crate::patient::waveform::RadialWaveform;
use crate::patient::{Known, PATIENT_SCHEMA_VERSION, Patient, Sex};
use crate::pwdb::network::subject_tree;
use crate::pwdb::{Config, Half, PwdbError};
use crate::solver::{Solution, Solver, SolverConfig};

/// Height given to every PWDB subject, m (openBF's generator scales PWDB's lengths by height
/// over 1.70 m).
pub const PWDB_HEIGHT_M: f64 = 1.70;

/// How the clinic measures: the cuff's device error, the tonometer, the seed of both.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Measurement {
    /// SD of the cuff's device error, mmHg.
    pub cuff_error_sd_mmhg: f64,
    /// The radial recording.
    pub recording: Recording,
    /// Seed of the device errors and the recordings.
    pub seed: u64,
}

impl Default for Measurement {
    fn default() -> Self {
        Self {
            cuff_error_sd_mmhg: 5.0,
            recording: Recording {
                noise_sd_mmhg: 1.0,
                ..Recording::default()
            },
            seed: 1,
        }
    }
}

/// Who a subject is, as a clinic records it: the patient file's id, age and heart rate, and
/// the index that seeds its recording's noise.
#[derive(Debug, Clone)]
pub struct Person {
    /// Patient id.
    pub id: String,
    /// Age, years.
    pub age_years: f64,
    /// Heart rate, bpm (the tree's inflow period).
    pub hr_bpm: f64,
    /// Index of the subject's noise stream ([`radial_recording`]).
    pub index: usize,
}

/// A solved subject measured as a clinic would.
#[derive(Debug, Clone)]
pub struct Measured {
    /// The patient file (the clinic's measurements; the truth under `known`).
    pub patient: Patient,
    /// The radial recording, calibrated to the cuff.
    pub radial: RadialWaveform,
    /// The solution's metrics (the truth).
    pub metrics: ClinicalMetrics,
    /// The cfPWV measurement.
    pub transit: Transit,
    /// The device error added to the cuff SBP and DBP, mmHg.
    pub cuff_error_mmhg: (f64, f64),
    /// The forward solution.
    pub solution: Solution,
}

/// A solved, measured PWDB subject.
#[derive(Debug, Clone)]
pub struct ExternalSubject {
    /// PWDB's configuration.
    pub config: Config,
    /// Its half of the cohort.
    pub half: Half,
    /// What was measured.
    pub measured: Measured,
}

/// A subject that could not be made.
#[derive(Debug, thiserror::Error)]
pub enum ExternalError {
    /// The PWDB data.
    #[error(transparent)]
    Pwdb(#[from] PwdbError),
    /// The subject's tree.
    #[error("{id}: the tree: {source}")]
    Tree {
        /// Patient id.
        id: String,
        /// Cause.
        source: crate::TreeError,
    },
    /// The forward solve.
    #[error("{id}: {source}")]
    Solver {
        /// Patient id.
        id: String,
        /// Cause.
        source: crate::SolverError,
    },
    /// The measurement.
    #[error("{id}: {reason}")]
    Measurement {
        /// Patient id.
        id: String,
        /// What could not be measured.
        reason: String,
    },
    /// The measured reading is not a valid patient (e.g. outside the accepted ranges).
    #[error("{id}: the measured reading is not a valid patient: {source}")]
    Patient {
        /// Patient id.
        id: String,
        /// Cause.
        source: crate::patient::PatientError,
    },
}

/// The patient id of PWDB subject `number`.
pub fn subject_id(number: u32) -> String {
    format!("pwdb_{number:04}")
}

/// A tonometer's recording calibrated to the cuff `reading` (SBP, DBP) as the tonometers of
/// clinical practice store it: the affine map that puts the mean of its beat (the fit of its
/// harmonics at heart rate `hr_bpm`) at the cuff's MAP by the one-third rule and the beat's
/// minimum at the cuff's DBP. None for a flat recording (mean within 0.001 mmHg of its minimum) or one without a whole beat.
pub fn calibrated_to_cuff(w: &RadialWaveform, hr_bpm: f64, (sbp, dbp): (f64, f64)) -> Option<RadialWaveform> {
    let period = 60.0 / hr_bpm;
    let h = Harmonics::fit(&w.time_s, &w.pressure_mmhg, period)?;
    let n = 512;
    let min = (0..n)
        .map(|k| h.at(k as f64 * period / n as f64))
        .fold(f64::INFINITY, f64::min);
    let mean = h.cos[0];
    // A pulse smaller than a thousandth of a mmHg is a flat recording (round-off).
    if (mean - min).is_nan() || mean - min <= 1e-3 {
        return None;
    }
    let map = crate::clinic::one_third_rule_map_mmhg(sbp, dbp);
    let gain = (map - dbp) / (mean - min);
    let pressure_mmhg = w.pressure_mmhg.iter().map(|p| dbp + gain * (p - min)).collect();
    Some(RadialWaveform::from_samples(w.time_s.clone(), pressure_mmhg))
}

/// Builds, solves and measures PWDB subject `number` (data in `dir`), with the cuff's device
/// error `cuff_error_mmhg` (SBP, DBP) and the recording of `m` (its noise seeded by `m.seed`
/// and the subject number).
pub fn simulate(
    dir: &Path,
    number: u32,
    m: &Measurement,
    cuff_error_mmhg: (f64, f64),
) -> Result<ExternalSubject, ExternalError> {
    let (config, tree) = subject_tree(dir, number)?;
    let person = Person {
        id: subject_id(number),
        age_years: config.age_years,
        hr_bpm: config.hr_bpm,
        index: number as usize,
    };
    Ok(ExternalSubject {
        half: Half::of(number),
        config,
        measured: measure(&tree, &person, m, cuff_error_mmhg)?,
    })
}

/// Solves `tree` (its inflow at `person`'s heart rate) and measures it as a clinic would: the
/// cuff with the device error `cuff_error_mmhg` (SBP, DBP), cfPWV foot to foot, and the
/// radial recording of `m` calibrated to the cuff. The person is male and [`PWDB_HEIGHT_M`]
/// tall (the external families vary neither).
pub fn measure(
    tree: &crate::Tree,
    person: &Person,
    m: &Measurement,
    cuff_error_mmhg: (f64, f64),
) -> Result<Measured, ExternalError> {
    let id = || person.id.clone();
    let cfg = SolverConfig::wave_speed_grid(tree);
    let solver = |source| ExternalError::Solver { id: id(), source };
    let solution = Solver::new(tree, &cfg)
        .map_err(solver)?
        .run_periodic(&mut |_| true)
        .map_err(solver)?;
    let unmeasured = |reason: &str| ExternalError::Measurement {
        id: id(),
        reason: reason.into(),
    };
    let metrics = ClinicalMetrics::of(tree, &solution);
    let cuff = metrics.cuff.ok_or_else(|| unmeasured("the network has no cuff site"))?;
    let transit = foot_to_foot_cfpwv(tree, &solution)
        .map_err(|e| unmeasured(&e.to_string()))?
        .ok_or_else(|| unmeasured("no foot-to-foot transit between the carotid and femoral traces"))?;
    let raw = radial_recording(&solution, &m.recording, m.seed, person.index)
        .ok_or_else(|| unmeasured("the network has no radial site"))?;
    let reading = (cuff.sbp_mmhg + cuff_error_mmhg.0, cuff.dbp_mmhg + cuff_error_mmhg.1);
    let radial = calibrated_to_cuff(&raw, person.hr_bpm, reading)
        .ok_or_else(|| unmeasured("the radial recording is flat or has no whole beat"))?;
    let patient = Patient {
        schema_version: PATIENT_SCHEMA_VERSION,
        id: id(),
        age_years: person.age_years,
        sex: Sex::Male,
        height_m: PWDB_HEIGHT_M,
        weight_kg: None,
        heart_rate_bpm: person.hr_bpm,
        cfpwv_m_s: transit.cfpwv_m_s,
        cuff_sbp_mmhg: reading.0,
        cuff_dbp_mmhg: reading.1,
        radial_waveform: None,
        known: Some(Known {
            co_l_min: Some(metrics.co_l_min),
            sv_ml: Some(metrics.sv_ml),
            csbp_mmhg: Some(metrics.central.sbp_mmhg),
            cdbp_mmhg: Some(metrics.central.dbp_mmhg),
            lambda_rt: None,
            lambda_ct: None,
        }),
    };
    patient
        .validate()
        .and_then(|()| radial.validate(&patient.id, patient.period_s(), reading))
        .map_err(|source| ExternalError::Patient { id: id(), source })?;
    Ok(Measured {
        patient,
        radial,
        metrics,
        transit,
        cuff_error_mmhg,
        solution,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_recording_calibrated_to_the_cuff_has_its_map_and_dbp() {
        // 3 beats of 1 s at 128 Hz, a radial pulse 70-150 in the tonometer's own offset.
        let t: Vec<f64> = (0..384).map(|k| k as f64 / 128.0).collect();
        let p: Vec<f64> = t
            .iter()
            .map(|&t| 300.0 + 40.0 * (std::f64::consts::TAU * t).sin() + 10.0 * (2.0 * std::f64::consts::TAU * t).cos())
            .collect();
        let w = calibrated_to_cuff(&RadialWaveform::from_samples(t.clone(), p), 60.0, (120.0, 75.0)).unwrap();
        let h = Harmonics::fit(&t, &w.pressure_mmhg, 1.0).unwrap();
        let min = (0..512).map(|k| h.at(k as f64 / 512.0)).fold(f64::INFINITY, f64::min);
        assert!(
            (h.cos[0] - 90.0).abs() < 1e-9 && (min - 75.0).abs() < 1e-9,
            "{} {min}",
            h.cos[0]
        );
        let flat = RadialWaveform::from_samples(t.clone(), vec![80.0; t.len()]);
        assert!(calibrated_to_cuff(&flat, 60.0, (120.0, 75.0)).is_none());
    }
}
