//! Patients: the file format (TOML, `schema_version = 1`), validation, the embedded default
//! patient, population relations ([`population`]), patient-specific scaling of the reference
//! tree ([`scaling`]) and the inflow template ([`template`]).

pub mod answer_tree;
pub mod beat;
pub mod in_situ;
pub mod population;
pub mod scaling;
pub mod template;
pub mod waveform;

use std::path::Path;

use serde::{Deserialize, Serialize};

use beat::{Beat, Calibration};
use waveform::RadialWaveform;

/// Schema version of patient files.
pub const PATIENT_SCHEMA_VERSION: u32 = 1;

/// Sex, as used by the population relations.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Sex {
    /// Male.
    Male,
    /// Female.
    Female,
}

/// Values known for a patient (virtual cohort truth, or a clinical reference), used for
/// validation only; the inverse solve never reads them.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Known {
    /// Cardiac output, L/min.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub co_l_min: Option<f64>,
    /// Stroke volume, ml.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sv_ml: Option<f64>,
    /// Central (aortic root) systolic pressure, mmHg.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub csbp_mmhg: Option<f64>,
    /// Central diastolic pressure, mmHg.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cdbp_mmhg: Option<f64>,
    /// Multiplier of all terminal resistances relative to the population prior.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lambda_rt: Option<f64>,
    /// Multiplier of all terminal compliances relative to the population prior.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lambda_ct: Option<f64>,
}

/// A patient file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Patient {
    /// File format version.
    pub schema_version: u32,
    /// Identifier.
    pub id: String,
    /// Age, years.
    pub age_years: f64,
    /// Sex.
    pub sex: Sex,
    /// Height, m.
    pub height_m: f64,
    /// Weight, kg (optional; not used by the scaling).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub weight_kg: Option<f64>,
    /// Heart rate, beats/min.
    pub heart_rate_bpm: f64,
    /// Carotid-femoral pulse wave velocity, m/s.
    pub cfpwv_m_s: f64,
    /// Brachial cuff systolic pressure, mmHg.
    pub cuff_sbp_mmhg: f64,
    /// Brachial cuff diastolic pressure, mmHg.
    pub cuff_dbp_mmhg: f64,
    /// A recorded radial pressure waveform ([`waveform`]), used by clinical mode's inverse
    /// methods as data beside the cuff reading.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radial_waveform: Option<RadialWaveform>,
    /// Known values for validation.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub known: Option<Known>,
}

/// Invalid patient data.
#[derive(Debug, thiserror::Error)]
pub enum PatientError {
    /// Unreadable file.
    #[error("cannot read patient file {path}: {source}")]
    Io {
        /// File.
        path: std::path::PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// Parse error (missing or unknown field, wrong type): the message names the field.
    #[error("patient file {origin}: {message}")]
    Parse {
        /// File.
        origin: String,
        /// Parser message.
        message: String,
    },
    /// A field outside its accepted range.
    #[error("patient {patient}: {field} = {value} is outside the accepted range [{min}, {max}]")]
    OutOfRange {
        /// Patient id.
        patient: String,
        /// Field name.
        field: &'static str,
        /// Value.
        value: f64,
        /// Lower bound.
        min: f64,
        /// Upper bound.
        max: f64,
    },
    /// Fields inconsistent with each other.
    #[error("patient {patient}: {message}")]
    Inconsistent {
        /// Patient id.
        patient: String,
        /// What is wrong and how to fix it.
        message: String,
    },
    /// An id that cannot name the patient's files.
    #[error(
        "patient id {id:?}: {reason}; an id names the patient's result files, so it must be 1 to {MAX_ID_LEN} \
         letters, digits, '_', '-' or '.' (not first)"
    )]
    BadId {
        /// The id as given.
        id: String,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// Wrong schema version.
    #[error("patient file {origin}: schema_version {found} is not supported (this build reads {supported})")]
    SchemaVersion {
        /// File.
        origin: String,
        /// Found.
        found: u32,
        /// Supported.
        supported: u32,
    },
}

impl Patient {
    /// The embedded default patient (`models/patients/default.toml`).
    pub fn default_patient() -> Self {
        Self::from_toml("default patient", include_str!("../../patients/default.toml"))
            .expect("the embedded default patient is valid")
    }

    /// Loads and validates a patient file; a radial waveform `file` is read from the patient
    /// file's folder (into inline samples).
    pub fn load(path: &Path) -> Result<Self, PatientError> {
        let text = std::fs::read_to_string(path).map_err(|source| PatientError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(&path.display().to_string(), &text, path.parent())
    }

    /// Parses and validates TOML text (a radial waveform, if any, given inline).
    pub fn from_toml(origin: &str, text: &str) -> Result<Self, PatientError> {
        Self::parse(origin, text, None)
    }

    /// Parses TOML text, reads a waveform file from `dir`, and validates.
    fn parse(origin: &str, text: &str, dir: Option<&Path>) -> Result<Self, PatientError> {
        let mut p: Patient = toml::from_str(text).map_err(|e| PatientError::Parse {
            origin: origin.into(),
            message: e.to_string(),
        })?;
        if p.schema_version != PATIENT_SCHEMA_VERSION {
            return Err(PatientError::SchemaVersion {
                origin: origin.into(),
                found: p.schema_version,
                supported: PATIENT_SCHEMA_VERSION,
            });
        }
        if let Some(w) = &p.radial_waveform {
            p.radial_waveform = Some(w.resolved(&p.id, dir)?);
        }
        p.validate()?;
        Ok(p)
    }

    /// The patient as TOML text.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a patient always serialises")
    }

    /// Checks the id (a safe file name: [`check_id`]) and every field against its
    /// physiological range.
    pub fn validate(&self) -> Result<(), PatientError> {
        check_id(&self.id)?;
        let check = |field: &'static str, value: f64, min: f64, max: f64| {
            if value.is_finite() && value >= min && value <= max {
                Ok(())
            } else {
                Err(PatientError::OutOfRange {
                    patient: self.id.clone(),
                    field,
                    value,
                    min,
                    max,
                })
            }
        };
        check("age_years", self.age_years, 18.0, 100.0)?;
        check("height_m", self.height_m, 1.2, 2.3)?;
        if let Some(w) = self.weight_kg {
            check("weight_kg", w, 30.0, 250.0)?;
        }
        check("heart_rate_bpm", self.heart_rate_bpm, 30.0, 220.0)?;
        check("cfpwv_m_s", self.cfpwv_m_s, 3.0, 25.0)?;
        check("cuff_sbp_mmhg", self.cuff_sbp_mmhg, 60.0, 260.0)?;
        check("cuff_dbp_mmhg", self.cuff_dbp_mmhg, 30.0, 160.0)?;
        if self.cuff_sbp_mmhg <= self.cuff_dbp_mmhg {
            return Err(PatientError::Inconsistent {
                patient: self.id.clone(),
                message: format!(
                    "cuff_sbp_mmhg ({}) must be greater than cuff_dbp_mmhg ({}); are they swapped?",
                    self.cuff_sbp_mmhg, self.cuff_dbp_mmhg
                ),
            });
        }
        if let Some(k) = &self.known {
            let opt = |field, v: Option<f64>, min, max| v.map_or(Ok(()), |v| check(field, v, min, max));
            opt("known.co_l_min", k.co_l_min, 1.0, 20.0)?;
            opt("known.sv_ml", k.sv_ml, 10.0, 250.0)?;
            opt("known.csbp_mmhg", k.csbp_mmhg, 50.0, 260.0)?;
            opt("known.cdbp_mmhg", k.cdbp_mmhg, 20.0, 160.0)?;
            opt("known.lambda_rt", k.lambda_rt, 0.2, 3.255)?;
            opt("known.lambda_ct", k.lambda_ct, 0.4, 2.265)?;
        }
        if let Some(w) = &self.radial_waveform {
            w.validate(&self.id, self.period_s(), (self.cuff_sbp_mmhg, self.cuff_dbp_mmhg))?;
        }
        Ok(())
    }

    /// The radial waveform's beat, calibrated to the cuff's mean (one-third rule) and
    /// diastolic pressure ([`beat`]); None without a waveform.
    pub fn radial_beat(&self) -> Result<Option<Beat>, PatientError> {
        let Some(w) = &self.radial_waveform else {
            return Ok(None);
        };
        let cal = Calibration {
            dbp_mmhg: self.cuff_dbp_mmhg,
            map_mmhg: self.cuff_map_mmhg(),
        };
        Beat::of_recording(&self.id, w, self.period_s(), cal).map(Some)
    }

    /// Cardiac period T = 60 / HR, s.
    pub fn period_s(&self) -> f64 {
        60.0 / self.heart_rate_bpm
    }

    /// The stroke volume the patient file knows, ml: `known.sv_ml`, else `known.co_l_min` / HR.
    pub fn known_sv_ml(&self) -> Option<f64> {
        let k = self.known.as_ref()?;
        k.sv_ml.or(k.co_l_min.map(|co| co * 1e3 / self.heart_rate_bpm))
    }

    /// The patient without its `[known]` values: what an inverse method may see when the
    /// values it estimates must not be within its reach (clinical mode).
    pub fn without_known(&self) -> Self {
        Self {
            known: None,
            ..self.clone()
        }
    }

    /// The Windkessel multipliers (lambda_RT, lambda_CT) the patient file knows, 1 (the prior)
    /// for each it does not.
    pub fn known_lambdas(&self) -> (f64, f64) {
        let k = self.known.as_ref();
        (
            k.and_then(|k| k.lambda_rt).unwrap_or(1.0),
            k.and_then(|k| k.lambda_ct).unwrap_or(1.0),
        )
    }

    /// Mean arterial pressure from the cuff, one-third rule: DBP + (SBP - DBP) / 3, mmHg.
    pub fn cuff_map_mmhg(&self) -> f64 {
        crate::clinic::one_third_rule_map_mmhg(self.cuff_sbp_mmhg, self.cuff_dbp_mmhg)
    }
}

/// Longest accepted patient id.
pub const MAX_ID_LEN: usize = 64;

/// Checks that `id` can name files inside an output folder: 1 to [`MAX_ID_LEN`] ASCII
/// letters, digits, `_`, `-` or `.`, not starting with `.` (so no path separators, no `..`,
/// no hidden files).
pub fn check_id(id: &str) -> Result<(), PatientError> {
    let bad = |reason| Err(PatientError::BadId { id: id.into(), reason });
    if id.is_empty() {
        return bad("is empty");
    }
    if id.len() > MAX_ID_LEN {
        return bad("is too long");
    }
    if id.starts_with('.') {
        return bad("starts with '.'");
    }
    if !id.chars().all(|c| c.is_ascii_alphanumeric() || "_-.".contains(c)) {
        return bad("holds a character other than a letter, a digit, '_', '-' or '.'");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn with(line: &str, replacement: &str) -> Result<Patient, PatientError> {
        let text = include_str!("../../patients/default.toml").replacen(line, replacement, 1);
        Patient::from_toml("test.toml", &text)
    }

    #[test]
    fn default_patient_is_valid() {
        let p = Patient::default_patient();
        assert_eq!(p.id, "default");
        assert!((p.period_s() - 60.0 / 68.0).abs() < 1e-15);
    }

    #[test]
    fn errors_name_field_value_and_range() {
        let e = with("heart_rate_bpm = 68.0", "heart_rate_bpm = 250.0")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("heart_rate_bpm") && e.contains("250") && e.contains("[30, 220]"),
            "{e}"
        );
        let e = with("cfpwv_m_s = 7.6", "cfpwv_m_s = 2.0").unwrap_err().to_string();
        assert!(e.contains("cfpwv_m_s") && e.contains("[3, 25]"), "{e}");
        let e = with("cuff_sbp_mmhg = 128.0", "cuff_sbp_mmhg = 70.0")
            .unwrap_err()
            .to_string();
        assert!(e.contains("cuff_sbp_mmhg") && e.contains("swapped"), "{e}");
        let e = with("height_m = 1.78\n", "").unwrap_err().to_string();
        assert!(e.contains("height_m"), "missing field: {e}");
        let e = with("height_m = 1.78", "height_m = 1.78\nshoe_size = 44")
            .unwrap_err()
            .to_string();
        assert!(e.contains("shoe_size"), "unknown field: {e}");
        let e = with("sex = \"male\"", "sex = \"other\"").unwrap_err().to_string();
        assert!(e.contains("sex") || e.contains("male"), "{e}");
    }

    #[test]
    fn ids_that_cannot_name_a_file_are_refused() {
        for bad in [
            "../../escaped_subject",
            "a/b",
            "",
            ".hidden",
            "semi;colon",
            "sp ace",
            &"x".repeat(65),
        ] {
            let e = with("id = \"default\"", &format!("id = {bad:?}"))
                .unwrap_err()
                .to_string();
            assert!(e.contains("patient id") && e.contains("letters, digits"), "{bad}: {e}");
        }
        for good in ["subject_001", "py-patient", "P.12", &"x".repeat(64)] {
            assert_eq!(with("id = \"default\"", &format!("id = {good:?}")).unwrap().id, good);
        }
    }

    #[test]
    fn a_waveform_file_beside_the_patient_file_is_read_checked_and_calibrated() {
        let dir = std::env::temp_dir().join(format!("hemopinn_patient_waveform_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = Patient::default_patient();
        let t = p.period_s();
        // 1.5 beats at 125 Hz of a pulse between the cuff's DBP and SBP.
        let time_s: Vec<f64> = (0..(1.5 * t * 125.0) as usize).map(|k| k as f64 / 125.0).collect();
        let pressure = |t_s: f64| {
            let s = (std::f64::consts::PI * (t_s / t - 0.1)).sin();
            80.0 + 45.0 * (-s * s / 0.04).exp()
        };
        let w = RadialWaveform::from_samples(time_s.clone(), time_s.iter().map(|&x| pressure(x)).collect());
        std::fs::write(dir.join("p_radial.csv"), w.to_csv()).unwrap();
        let text = format!(
            "{}\n[radial_waveform]\nfile = \"p_radial.csv\"\n",
            include_str!("../../patients/default.toml")
        );
        std::fs::write(dir.join("p.toml"), &text).unwrap();
        let loaded = Patient::load(&dir.join("p.toml")).unwrap();
        let read = loaded.radial_waveform.as_ref().unwrap();
        assert!(read.file.is_none() && read.time_s.len() == time_s.len());
        // Self-contained once loaded: its TOML round-trips without the file.
        assert_eq!(Patient::from_toml("again", &loaded.to_toml()).unwrap(), loaded);
        let beat = loaded.radial_beat().unwrap().unwrap();
        let mean = beat.mmhg.iter().sum::<f64>() / beat.mmhg.len() as f64;
        assert!(
            (mean - p.cuff_map_mmhg()).abs() < 1e-9,
            "calibrated to the cuff MAP: {mean}"
        );
        assert!(Patient::default_patient().radial_beat().unwrap().is_none());
        // The same file reference in text without a folder, and a recording with a gap.
        let e = Patient::from_toml("text", &text).unwrap_err().to_string();
        assert!(e.contains("inline"), "{e}");
        let mut gap = w.clone();
        gap.time_s.drain(30..40);
        gap.pressure_mmhg.drain(30..40);
        std::fs::write(dir.join("p_radial.csv"), gap.to_csv()).unwrap();
        let e = Patient::load(&dir.join("p.toml")).unwrap_err().to_string();
        assert!(
            e.contains("patient default") && e.contains("gap") && e.contains("sample 31"),
            "{e}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn round_trip() {
        let p = Patient::default_patient();
        assert_eq!(Patient::from_toml("rt", &p.to_toml()).unwrap(), p);
    }
}
