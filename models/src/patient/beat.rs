//! The beat that the inverse methods fit to a radial waveform, and the alignment of a model's
//! radial trace with it (issue 25).
//!
//! - **One beat from the recording.** The samples are folded on the patient's heart period
//!   T = 60 / HR (phase = (t - t_first) mod T) and fitted by least squares with the mean and
//!   [`HARMONICS`] harmonics: ensemble averaging over the beats and a low-pass at
//!   `HARMONICS` / T (12 Hz at 60 bpm), as tonometers average and filter before they report a
//!   waveform. Device noise is averaged down instead of setting the beat's minimum.
//! - **Calibrated to the cuff by its mean and diastolic pressure** (the MAP/DBP calibration of
//!   clinical tonometry; MAP by the one-third rule, [`super::Patient::cuff_map_mmhg`]):
//!   P_cal = DBP + (MAP - DBP) (P - min P) / (mean P - min P). Only the shape is data: the
//!   levels are the cuff's. A model trace (the forward solver's, or the PINN's) is reduced the
//!   same way: its first [`HARMONICS`] harmonics, calibrated by its own mean and minimum to the
//!   same cuff values, so that the model and the measurement differ only in shape.
//! - **Aligned in time.** The heart's timing is unknown, so the model trace is shifted by the
//!   delay that fits the measured beat best (least squares over the [`BEAT_POINTS`] compared
//!   phases; a search over [`SEARCH_SHIFTS`] shifts, refined by Brent's method). A shift of a
//!   Fourier series is exact and smooth, so the fitted residuals change smoothly with the
//!   model's parameters (the finite-difference Jacobians of the posterior need that).
//!
//! The beat is compared at [`BEAT_POINTS`] equally spaced phases. The minimum of each curve is
//! a soft minimum over [`MIN_POINTS`] phases ([`SOFT_MIN_WIDTH`]): the same for the model and the
//! measurement, so it shifts neither, and smooth where a hard minimum would jump between two
//! troughs of nearly equal depth (a kink in the residuals that the finite-difference Jacobians
//! would turn into noise).

use std::f64::consts::TAU;

use argmin::core::{CostFunction, Executor};
use argmin::solver::brent::BrentOpt;
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::PatientError;
use super::waveform::{MIN_SAMPLES_PER_BEAT, RadialWaveform};

/// Harmonics of the heart rate kept in a beat.
pub const HARMONICS: usize = 12;

/// Phases at which a model beat is compared with the measured one.
pub const BEAT_POINTS: usize = 32;

// A recording fills every phase bin of a beat: the waveform's sampling rule asks two samples
// a bin.
const _: () = assert!(MIN_SAMPLES_PER_BEAT >= 2 * BEAT_POINTS);

/// Phases over which each curve's minimum (its diastolic anchor) is taken.
pub const MIN_POINTS: usize = 256;

/// Width of the soft minimum that anchors a curve's diastolic pressure, as a fraction of its
/// mean minus its minimum: -tau ln sum_k exp(-P_k / tau) over the [`MIN_POINTS`] phases, which
/// lies at most tau ln MIN_POINTS below the minimum, changes smoothly with the curve where the
/// hard minimum jumps between two near-equal troughs, and (tau relative) moves with an affine
/// change of the curve, as the calibration must.
pub const SOFT_MIN_WIDTH: f64 = 0.02;

/// A curve whose mean is within this of its minimum is flat, mmHg.
pub const FLAT_MMHG: f64 = 0.5;

/// Shifts of the coarse delay search over one period.
pub const SEARCH_SHIFTS: usize = 256;

/// Shifts either side of a given delay that [`Beat::align_near`] searches.
pub const NEAR_SHIFTS: usize = 8;

/// The cuff values a beat is calibrated to, mmHg.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// Diastolic pressure: the beat's minimum.
    pub dbp_mmhg: f64,
    /// Mean pressure: the beat's mean.
    pub map_mmhg: f64,
}

/// A periodic curve as its mean and harmonics: P(t) = a_0 + sum_n a_n cos(n w t) + b_n sin(n w
/// t), w = 2 pi / T.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Harmonics {
    /// Period, s.
    pub period_s: f64,
    /// a_0, a_1..a_H, mmHg.
    pub cos: Vec<f64>,
    /// (0), b_1..b_H, mmHg.
    pub sin: Vec<f64>,
}

impl Harmonics {
    /// The least-squares fit of the mean and [`HARMONICS`] harmonics of period `period_s` to
    /// samples at times `time_s` (any origin: the phase is measured from the first sample).
    /// None if the fit is not defined (too few distinct phases).
    pub fn fit(time_s: &[f64], p_mmhg: &[f64], period_s: f64) -> Option<Self> {
        let w = TAU / period_s;
        let t0 = time_s[0];
        let cols = 2 * HARMONICS + 1;
        let a = DMatrix::from_fn(time_s.len(), cols, |i, j| {
            let t = time_s[i] - t0;
            match j {
                0 => 1.0,
                j if j % 2 == 1 => (w * j.div_ceil(2) as f64 * t).cos(),
                j => (w * (j / 2) as f64 * t).sin(),
            }
        });
        let b = DVector::from_column_slice(p_mmhg);
        let x = a.svd(true, true).solve(&b, 1e-10).ok()?;
        let mut cos = vec![x[0]];
        let mut sin = vec![0.0];
        for n in 1..=HARMONICS {
            cos.push(x[2 * n - 1]);
            sin.push(x[2 * n]);
        }
        (cos.iter().chain(&sin).all(|v| v.is_finite())).then_some(Self { period_s, cos, sin })
    }

    /// The mean and first [`HARMONICS`] harmonics of a trace sampled uniformly over one period
    /// from t = 0 (the discrete Fourier transform's), mmHg.
    pub fn of_uniform(p_mmhg: &[f64], period_s: f64) -> Self {
        let n = p_mmhg.len() as f64;
        let mut cos = vec![p_mmhg.iter().sum::<f64>() / n];
        let mut sin = vec![0.0];
        for k in 1..=HARMONICS {
            let (mut a, mut b) = (0.0, 0.0);
            for (i, p) in p_mmhg.iter().enumerate() {
                let phi = TAU * k as f64 * i as f64 / n;
                a += p * phi.cos();
                b += p * phi.sin();
            }
            cos.push(2.0 * a / n);
            sin.push(2.0 * b / n);
        }
        Self { period_s, cos, sin }
    }

    /// P(t), mmHg.
    pub fn at(&self, t: f64) -> f64 {
        let w = TAU / self.period_s;
        self.cos[0]
            + (1..self.cos.len())
                .map(|n| {
                    let phi = w * n as f64 * t;
                    self.cos[n] * phi.cos() + self.sin[n] * phi.sin()
                })
                .sum::<f64>()
    }

    /// The affine map (offset, gain) that calibrates this curve (module docs) to `cal`: a
    /// value P maps to DBP + gain (P - offset). None if the curve is flat.
    fn calibration_map(&self, cal: Calibration) -> Option<(f64, f64)> {
        let t = self.period_s;
        let curve: Vec<f64> = (0..MIN_POINTS)
            .map(|k| self.at(k as f64 * t / MIN_POINTS as f64))
            .collect();
        let hard = curve.iter().copied().fold(f64::INFINITY, f64::min);
        let mean = self.cos[0];
        // Also refuses a NaN curve.
        if (mean - hard).partial_cmp(&FLAT_MMHG) != Some(std::cmp::Ordering::Greater) {
            return None;
        }
        let tau = SOFT_MIN_WIDTH * (mean - hard);
        let min = hard - tau * curve.iter().map(|p| (-(p - hard) / tau).exp()).sum::<f64>().ln();
        Some((min, (cal.map_mmhg - cal.dbp_mmhg) / (mean - min)))
    }

    /// The curve at `points` equally spaced phases from `delay_s`, calibrated by `map`
    /// ([`Harmonics::calibration_map`]).
    fn calibrated_with(&self, map: (f64, f64), cal: Calibration, delay_s: f64, points: usize) -> Vec<f64> {
        let t = self.period_s;
        (0..points)
            .map(|k| cal.dbp_mmhg + map.1 * (self.at(delay_s + k as f64 * t / points as f64) - map.0))
            .collect()
    }

    /// The curve at `points` equally spaced phases from `delay_s`, calibrated (module docs) to
    /// `cal`; None if it is flat (its mean not above its minimum).
    fn calibrated(&self, delay_s: f64, points: usize, cal: Calibration) -> Option<Vec<f64>> {
        let map = self.calibration_map(cal)?;
        Some(self.calibrated_with(map, cal, delay_s, points))
    }
}

/// The measured beat: the recording's harmonics and its calibrated values at the compared
/// phases.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Beat {
    /// The cuff values it is calibrated to.
    pub calibration: Calibration,
    /// The recording's mean and harmonics (phase 0 at its first sample).
    pub harmonics: Harmonics,
    /// The calibrated beat at [`BEAT_POINTS`] phases k T / BEAT_POINTS, mmHg.
    pub mmhg: Vec<f64>,
}

/// A model trace aligned with a measured beat.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Aligned {
    /// The model time of the recording's phase 0, s (in [0, T)).
    pub delay_s: f64,
    /// The model's calibrated beat at the compared phases, mmHg.
    pub mmhg: Vec<f64>,
    /// RMS of model minus measurement over the compared phases, mmHg.
    pub rms_mmhg: f64,
}

impl Beat {
    /// The beat of a validated recording for heart period `period_s`, calibrated to `cal`.
    pub fn of_recording(
        patient: &str,
        w: &RadialWaveform,
        period_s: f64,
        cal: Calibration,
    ) -> Result<Self, PatientError> {
        let bad = |message: &str| PatientError::Inconsistent {
            patient: patient.into(),
            message: format!("radial_waveform: {message}"),
        };
        let harmonics = Harmonics::fit(&w.time_s, &w.pressure_mmhg, period_s)
            .ok_or_else(|| bad("its harmonics cannot be fitted; record at least one whole beat without gaps"))?;
        let mmhg = harmonics
            .calibrated(0.0, BEAT_POINTS, cal)
            .ok_or_else(|| bad("the waveform is flat (its mean is not above its minimum)"))?;
        Ok(Self {
            calibration: cal,
            harmonics,
            mmhg,
        })
    }

    /// The period of the beat, s.
    pub fn period_s(&self) -> f64 {
        self.harmonics.period_s
    }

    /// The model trace `trace_mmhg` (sampled uniformly over one period from t = 0) reduced as
    /// the beat is and shifted by the delay that fits it best (module docs). None if the trace
    /// is flat.
    pub fn align(&self, trace_mmhg: &[f64]) -> Option<Aligned> {
        self.align_near(trace_mmhg, None)
    }

    /// [`Beat::align`] with the delay searched only within [`NEAR_SHIFTS`] shifts of `around`
    /// (s) when given: a neighbouring model (a finite-difference step of its parameters) keeps
    /// the trough of the alignment cost that its centre chose, so its residuals do not jump to
    /// another of nearly equal depth.
    pub fn align_near(&self, trace_mmhg: &[f64], around: Option<f64>) -> Option<Aligned> {
        let t = self.period_s();
        let cal = self.calibration;
        let model = Harmonics::of_uniform(trace_mmhg, t);
        let map = model.calibration_map(cal)?;
        let cost = |d: f64| -> f64 {
            let m = model.calibrated_with(map, cal, d, BEAT_POINTS);
            m.iter().zip(&self.mmhg).map(|(a, b)| (a - b).powi(2)).sum()
        };
        let step = t / SEARCH_SHIFTS as f64;
        let shifts: Vec<f64> = match around {
            None => (0..SEARCH_SHIFTS).map(|k| k as f64 * step).collect(),
            Some(d0) => (-(NEAR_SHIFTS as i64)..=NEAR_SHIFTS as i64)
                .map(|k| d0 + k as f64 * step)
                .collect(),
        };
        let best = shifts
            .into_iter()
            .map(|d| (d, cost(d)))
            .min_by(|a, b| a.1.total_cmp(&b.1))?;
        if !best.1.is_finite() {
            return None;
        }
        let refined = Executor::new(
            DelayCost(&cost),
            BrentOpt::new(best.0 - step, best.0 + step).set_tolerance(1e-10, 1e-12),
        )
        .configure(|s| s.max_iters(100))
        .run()
        .ok()
        .and_then(|r| r.state.best_param)
        .filter(|d| cost(*d) <= best.1)
        .unwrap_or(best.0);
        let delay_s = refined.rem_euclid(t);
        let mmhg = model.calibrated_with(map, cal, delay_s, BEAT_POINTS);
        let rms_mmhg =
            (mmhg.iter().zip(&self.mmhg).map(|(a, b)| (a - b).powi(2)).sum::<f64>() / BEAT_POINTS as f64).sqrt();
        Some(Aligned {
            delay_s,
            mmhg,
            rms_mmhg,
        })
    }
}

/// The alignment cost as a function of the delay, for argmin's Brent.
struct DelayCost<'a, F: Fn(f64) -> f64>(&'a F);

impl<F: Fn(f64) -> f64> CostFunction for DelayCost<'_, F> {
    type Param = f64;
    type Output = f64;
    fn cost(&self, d: &f64) -> Result<f64, argmin::core::Error> {
        Ok((self.0)(*d))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A smooth pulse-like periodic curve (a systolic peak and a smaller reflected one), mmHg.
    fn pulse(t: f64, period: f64) -> f64 {
        let bump = |centre: f64, width: f64| {
            let s = (std::f64::consts::PI * (t / period - centre)).sin();
            (-s * s / width).exp()
        };
        80.0 + 35.0 * bump(0.15, 0.02) + 12.0 * bump(0.42, 0.015)
    }

    const CAL: Calibration = Calibration {
        dbp_mmhg: 78.0,
        map_mmhg: 95.0,
    };

    #[test]
    fn a_model_trace_shifted_by_a_known_delay_is_aligned_and_matched() {
        let period = 0.85;
        // The recording starts 0.31 s into the model's cycle, over 2.3 beats at 200 Hz.
        let times: Vec<f64> = (0..391).map(|k| 5.0 + k as f64 * 0.005).collect();
        let delay = 0.31;
        let p: Vec<f64> = times.iter().map(|t| pulse(t - 5.0 + delay, period)).collect();
        let w = RadialWaveform::from_samples(times, p);
        let beat = Beat::of_recording("p", &w, period, CAL).unwrap();
        // Calibrated: the mean and minimum are the cuff's.
        let mean = beat.mmhg.iter().sum::<f64>() / BEAT_POINTS as f64;
        assert!((mean - CAL.map_mmhg).abs() < 1e-9, "{mean}");
        let min = beat.mmhg.iter().copied().fold(f64::INFINITY, f64::min);
        assert!((CAL.dbp_mmhg - 1e-9..CAL.dbp_mmhg + 2.0).contains(&min), "{min}");
        // The model: the same curve at another scale and level, from its own t = 0.
        let trace: Vec<f64> = (0..600)
            .map(|k| 1.3 * pulse(k as f64 * period / 600.0, period) - 20.0)
            .collect();
        let a = beat.align(&trace).unwrap();
        assert!((a.delay_s - delay).abs() < 1e-4, "delay {} against {delay}", a.delay_s);
        assert!(a.rms_mmhg < 0.05, "rms {}", a.rms_mmhg);
        // Another shape is not matched.
        let other: Vec<f64> = (0..600)
            .map(|k| pulse(k as f64 * period / 600.0, period) + 8.0 * (TAU * 3.0 * k as f64 / 600.0).cos())
            .collect();
        assert!(beat.align(&other).unwrap().rms_mmhg > 1.0);
    }

    #[test]
    fn the_fitted_residuals_change_smoothly_with_the_model() {
        // The posterior differentiates the aligned beat by finite differences of the model:
        // a small change of the model must give a proportionally small change of the answer.
        let period = 1.0;
        let times: Vec<f64> = (0..300).map(|k| k as f64 * 0.005).collect();
        let w = RadialWaveform::from_samples(times.clone(), times.iter().map(|t| pulse(t + 0.2, period)).collect());
        let beat = Beat::of_recording("p", &w, period, CAL).unwrap();
        // A model whose shape and timing move with e: a later, taller reflection.
        let model = |e: f64| -> Vec<f64> {
            (0..512)
                .map(|k| {
                    let t = k as f64 / 512.0;
                    pulse(t - 0.05 * e, period) + 10.0 * e * (TAU * (t - 0.3)).cos().max(0.0).powi(3)
                })
                .collect()
        };
        let at = |e: f64| beat.align(&model(e)).unwrap().mmhg;
        // Central differences over steps h and h / 4 agree: no noise from the delay search.
        let (m, p) = (at(-1e-2), at(1e-2));
        let (m4, p4) = (at(-2.5e-3), at(2.5e-3));
        for k in 0..BEAT_POINTS {
            let d1 = (p[k] - m[k]) / 2e-2;
            let d4 = (p4[k] - m4[k]) / 5e-3;
            assert!(
                (d1 - d4).abs() < 0.02 * d1.abs().max(1.0),
                "phase {k}: {d1} against {d4}"
            );
        }
    }

    #[test]
    fn noise_is_averaged_down_and_a_flat_recording_is_refused() {
        let period = 0.9;
        let times: Vec<f64> = (0..1000).map(|k| k as f64 * 0.008).collect();
        let clean: Vec<f64> = times.iter().map(|t| pulse(*t, period)).collect();
        // A deterministic stand-in for device noise, +-2 mmHg.
        let noisy: Vec<f64> = clean
            .iter()
            .enumerate()
            .map(|(k, p)| p + 2.0 * ((k as f64 * 12.9898).sin() * 43_758.545).fract())
            .collect();
        let b = |p: Vec<f64>| {
            Beat::of_recording("p", &RadialWaveform::from_samples(times.clone(), p), period, CAL).unwrap()
        };
        let sd = (noisy.iter().zip(&clean).map(|(a, b)| (a - b).powi(2)).sum::<f64>() / clean.len() as f64).sqrt();
        let (c, n) = (b(clean), b(noisy));
        let rms = (c.mmhg.iter().zip(&n.mmhg).map(|(a, b)| (a - b).powi(2)).sum::<f64>() / BEAT_POINTS as f64).sqrt();
        // The fitted curve keeps ~sqrt(25 / 1000) of the noise; the calibration's gain
        // (MAP - DBP) / (mean - min) carries the minimum's error to the peak, ~3 times as far
        // above the minimum as the mean: measured 0.78 mmHg for noise of RMS 1.15 mmHg.
        assert!(rms < 0.8 * sd, "noise left in the beat: {rms} mmHg of {sd}");
        let flat = RadialWaveform::from_samples(times.clone(), vec![90.0; times.len()]);
        let e = Beat::of_recording("p", &flat, period, CAL).unwrap_err().to_string();
        assert!(e.contains("flat"), "{e}");
    }
}
