//! A radial pulse waveform as data (issue 25): the samples a radial tonometer or a wrist
//! wearable records, over one or more beats, in a patient file (`[radial_waveform]`, inline
//! `time_s` and `pressure_mmhg` arrays, or a `file` of two CSV columns `time_s,pressure_mmhg`
//! beside the patient file), and the checks a recording must pass before it is used.
//!
//! The pressures are the device's, in mmHg, as calibrated by it to a cuff reading (the usual
//! clinical practice); the inverse methods use only the waveform's shape, re-calibrated to the
//! patient's own cuff reading ([`super::beat`]), so an offset or gain of the device's own
//! calibration does not enter the answer. A recording is refused, naming the sample, when:
//! - the columns differ in length, or hold fewer than two samples or a non-finite value;
//! - time does not increase strictly (sample k at or before sample k - 1);
//! - a step between samples is more than [`GAP_FACTOR`] times the median step (a gap);
//! - it is sampled more coarsely than [`MIN_SAMPLES_PER_BEAT`] samples per heart period;
//! - it spans less than one heart period (60 / HR: a beat shorter than the heart rate implies);
//! - a pressure lies outside [`PLAUSIBLE_MMHG`], or more than [`CUFF_MARGIN_MMHG`] below the
//!   cuff DBP or above the cuff SBP (a radial SBP exceeds the brachial one by a few mmHg, not
//!   by tens: such a value is a unit or calibration error).
//!
//! The CSV is read by hand, as the inflow files are: two numeric columns and a header need
//! no CSV crate, and the errors must name the line.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::PatientError;

/// Largest accepted step between two samples, in units of the recording's median step.
pub const GAP_FACTOR: f64 = 3.0;

/// Fewest samples per heart period: twice the phases a beat is compared at
/// (`beat::BEAT_POINTS`, 32, which asserts it), so that every phase bin holds samples.
pub const MIN_SAMPLES_PER_BEAT: usize = 64;

/// Accepted pressures of a waveform, mmHg.
pub const PLAUSIBLE_MMHG: (f64, f64) = (20.0, 300.0);

/// How far a waveform's pressures may lie below the cuff DBP or above the cuff SBP, mmHg.
pub const CUFF_MARGIN_MMHG: f64 = 20.0;

/// The header of a waveform CSV file.
pub const CSV_HEADER: &str = "time_s,pressure_mmhg";

/// A recorded radial pressure waveform: either inline samples or a CSV file beside the patient
/// file, which [`super::Patient::load`] reads into the samples (the file name is dropped then,
/// so that a loaded patient is self-contained).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RadialWaveform {
    /// A CSV file with the header `time_s,pressure_mmhg`, relative to the patient file's folder.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub file: Option<String>,
    /// Sample times, s (strictly increasing; any origin: the heart's timing is unknown).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub time_s: Vec<f64>,
    /// Pressures, mmHg.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub pressure_mmhg: Vec<f64>,
}

impl RadialWaveform {
    /// Inline samples.
    pub fn from_samples(time_s: Vec<f64>, pressure_mmhg: Vec<f64>) -> Self {
        Self {
            file: None,
            time_s,
            pressure_mmhg,
        }
    }

    /// The samples as CSV text ([`CSV_HEADER`], one sample a line).
    pub fn to_csv(&self) -> String {
        let mut s = format!("{CSV_HEADER}\n");
        for (t, p) in self.time_s.iter().zip(&self.pressure_mmhg) {
            s.push_str(&format!("{t:.6},{p:.4}\n"));
        }
        s
    }

    /// Reads the samples of a `file` reference from `dir` (the patient file's folder): the
    /// same waveform with inline samples and no file. Without a file, itself.
    pub fn resolved(&self, patient: &str, dir: Option<&Path>) -> Result<Self, PatientError> {
        let Some(file) = &self.file else {
            return Ok(self.clone());
        };
        let bad = |message: String| PatientError::Inconsistent {
            patient: patient.into(),
            message,
        };
        if !self.time_s.is_empty() || !self.pressure_mmhg.is_empty() {
            return Err(bad(format!(
                "radial_waveform gives both a file ({file}) and inline samples; give one of them"
            )));
        }
        let Some(dir) = dir else {
            return Err(bad(format!(
                "radial_waveform.file = {file:?} can only be read from a patient file on disk; give the samples inline \
                 (time_s, pressure_mmhg)"
            )));
        };
        let path = dir.join(file);
        let text = std::fs::read_to_string(&path).map_err(|source| PatientError::Io {
            path: path.clone(),
            source,
        })?;
        Self::from_csv(&path.display().to_string(), &text)
    }

    /// Parses CSV text with the header [`CSV_HEADER`]; errors name the line.
    pub fn from_csv(origin: &str, text: &str) -> Result<Self, PatientError> {
        let err = |message: String| PatientError::Parse {
            origin: origin.into(),
            message,
        };
        let (t, p) = crate::columns::two_columns(text, ["time_s", "pressure_mmhg"], "waveform").map_err(err)?;
        Ok(Self::from_samples(t, p))
    }

    /// The median step between samples, s (the recording's sampling interval).
    pub fn median_step_s(&self) -> f64 {
        let mut steps: Vec<f64> = self.time_s.windows(2).map(|w| w[1] - w[0]).collect();
        steps.sort_by(f64::total_cmp);
        steps[steps.len() / 2]
    }

    /// The time the samples cover, s: last minus first plus one sampling interval.
    pub fn span_s(&self) -> f64 {
        self.time_s[self.time_s.len() - 1] - self.time_s[0] + self.median_step_s()
    }

    /// Checks the samples of patient `patient` (module docs) against its heart period
    /// `period_s` and its cuff reading (SBP, DBP), mmHg. A `file` must have been resolved.
    pub fn validate(&self, patient: &str, period_s: f64, cuff_mmhg: (f64, f64)) -> Result<(), PatientError> {
        let bad = |message: String| PatientError::Inconsistent {
            patient: patient.into(),
            message: format!("radial_waveform: {message}"),
        };
        if let Some(file) = &self.file {
            return Err(bad(format!(
                "the file {file:?} has not been read; load the patient from its file"
            )));
        }
        let (t, p) = (&self.time_s, &self.pressure_mmhg);
        if t.len() != p.len() {
            return Err(bad(format!(
                "time_s has {} samples and pressure_mmhg {}; give one pressure per time",
                t.len(),
                p.len()
            )));
        }
        if t.len() < 2 {
            return Err(bad("fewer than two samples; record at least one whole beat".into()));
        }
        for (k, (&ti, &pi)) in t.iter().zip(p).enumerate() {
            if !(ti.is_finite() && pi.is_finite()) {
                return Err(bad(format!("sample {} is not finite (t = {ti}, p = {pi})", k + 1)));
            }
            if k > 0 && ti <= t[k - 1] {
                return Err(bad(format!(
                    "time does not increase at sample {} (t = {ti} s after {} s); sort the samples by time",
                    k + 1,
                    t[k - 1]
                )));
            }
        }
        let step = self.median_step_s();
        for k in 1..t.len() {
            if t[k] - t[k - 1] > GAP_FACTOR * step {
                return Err(bad(format!(
                    "a gap of {:.4} s before sample {} (t = {} s), {GAP_FACTOR} times the median step {:.4} s; \
                     give a recording without gaps",
                    t[k] - t[k - 1],
                    k + 1,
                    t[k],
                    step
                )));
            }
        }
        let per_beat = period_s / step;
        if per_beat < MIN_SAMPLES_PER_BEAT as f64 {
            return Err(bad(format!(
                "sampled every {step:.4} s, {per_beat:.1} samples per heart period ({period_s:.3} s); \
                 at least {MIN_SAMPLES_PER_BEAT} are needed ({:.0} Hz)",
                MIN_SAMPLES_PER_BEAT as f64 / period_s
            )));
        }
        // Half a sampling interval of slack: a recording of exactly one period spans it.
        if self.span_s() < period_s - 0.5 * step {
            return Err(bad(format!(
                "the samples span {:.3} s, less than one heart period (60 / heart_rate_bpm = {period_s:.3} s); \
                 record at least one whole beat",
                self.span_s()
            )));
        }
        let (sbp, dbp) = cuff_mmhg;
        for (k, &pi) in p.iter().enumerate() {
            let (lo, hi) = PLAUSIBLE_MMHG;
            if !(lo..=hi).contains(&pi) {
                return Err(bad(format!(
                    "pressure {pi} mmHg at sample {} (t = {} s) is outside [{lo}, {hi}] mmHg; is it in mmHg?",
                    k + 1,
                    t[k]
                )));
            }
            if pi < dbp - CUFF_MARGIN_MMHG || pi > sbp + CUFF_MARGIN_MMHG {
                return Err(bad(format!(
                    "pressure {pi} mmHg at sample {} (t = {} s) lies more than {CUFF_MARGIN_MMHG} mmHg outside the \
                     cuff reading {sbp}/{dbp} mmHg; a waveform calibrated to this reading stays near it: check \
                     the device's calibration or the reading",
                    k + 1,
                    t[k]
                )));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A smooth beat at 100 Hz over `beats` periods of 0.9 s, 80-120 mmHg.
    fn recording(beats: f64) -> RadialWaveform {
        let n = (beats * 90.0).round() as usize;
        let t: Vec<f64> = (0..n).map(|k| 0.3 + k as f64 * 0.01).collect();
        let p = t
            .iter()
            .map(|t| 100.0 + 20.0 * (2.0 * std::f64::consts::PI * t / 0.9).sin())
            .collect();
        RadialWaveform::from_samples(t, p)
    }

    fn check(w: &RadialWaveform) -> Result<(), String> {
        w.validate("p1", 0.9, (118.0, 80.0)).map_err(|e| e.to_string())
    }

    #[test]
    fn a_clean_recording_passes_and_round_trips_through_csv() {
        let w = recording(2.5);
        check(&w).unwrap();
        check(&recording(1.0)).unwrap();
        let back = RadialWaveform::from_csv("w.csv", &w.to_csv()).unwrap();
        assert_eq!(back.time_s.len(), w.time_s.len());
        let worst = back
            .pressure_mmhg
            .iter()
            .zip(&w.pressure_mmhg)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-4, "{worst}");
    }

    #[test]
    fn bad_recordings_are_refused_naming_the_sample_and_the_fix() {
        let mut gap = recording(2.0);
        gap.time_s.drain(40..45);
        gap.pressure_mmhg.drain(40..45);
        let e = check(&gap).unwrap_err();
        assert!(e.contains("gap") && e.contains("sample 41"), "{e}");

        let e = check(&recording(0.8)).unwrap_err();
        assert!(e.contains("less than one heart period") && e.contains("0.900"), "{e}");

        let mut unsorted = recording(2.0);
        unsorted.time_s.swap(10, 11);
        let e = check(&unsorted).unwrap_err();
        assert!(e.contains("does not increase at sample 12"), "{e}");

        let mut high = recording(2.0);
        high.pressure_mmhg[7] = 150.0;
        let e = check(&high).unwrap_err();
        assert!(
            e.contains("sample 8") && e.contains("outside the cuff reading 118/80"),
            "{e}"
        );

        let mut kpa = recording(2.0);
        kpa.pressure_mmhg.iter_mut().for_each(|p| *p /= 7.5);
        let e = check(&kpa).unwrap_err();
        assert!(e.contains("in mmHg?"), "{e}");

        let coarse = RadialWaveform::from_samples((0..20).map(|k| k as f64 * 0.1).collect(), vec![100.0; 20]);
        let e = check(&coarse).unwrap_err();
        assert!(
            e.contains("samples per heart period") && e.contains("at least 64"),
            "{e}"
        );

        let mut short = recording(2.0);
        short.pressure_mmhg.pop();
        assert!(check(&short).unwrap_err().contains("one pressure per time"));

        let e = RadialWaveform::from_csv("w.csv", "time_s,pressure_mmhg\n0.0,80\n0.01,eighty\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("w.csv") && e.contains("line 3") && e.contains("'eighty'"),
            "{e}"
        );
        let e = RadialWaveform::from_csv("w.csv", "t,p\n0,80\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("header must be 'time_s,pressure_mmhg'"), "{e}");
    }

    #[test]
    fn a_file_reference_is_read_from_the_patient_folder_or_refused() {
        let dir = std::env::temp_dir().join(format!("hemopinn_waveform_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let w = recording(1.5);
        std::fs::write(dir.join("r.csv"), w.to_csv()).unwrap();
        let reference = RadialWaveform {
            file: Some("r.csv".into()),
            ..Default::default()
        };
        let read = reference.resolved("p1", Some(&dir)).unwrap();
        assert!(read.file.is_none() && read.time_s.len() == w.time_s.len());
        check(&read).unwrap();
        let e = reference.resolved("p1", None).unwrap_err().to_string();
        assert!(e.contains("inline"), "{e}");
        let e = check(&reference).unwrap_err();
        assert!(e.contains("has not been read"), "{e}");
        let both = RadialWaveform {
            file: Some("r.csv".into()),
            ..w
        };
        assert!(
            both.resolved("p1", Some(&dir))
                .unwrap_err()
                .to_string()
                .contains("give one of them")
        );
        let missing = RadialWaveform {
            file: Some("absent.csv".into()),
            ..Default::default()
        };
        assert!(
            missing
                .resolved("p1", Some(&dir))
                .unwrap_err()
                .to_string()
                .contains("absent.csv")
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
