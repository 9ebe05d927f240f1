//! The virtual cohort: patients drawn by Latin hypercube sampling from population ranges,
//! forward-solved on their patient-scaled `reymond96` tree.
//!
//! Variables and ranges (each stratum of the hypercube maps through the quantile function):
//! - age: uniform 25-75 years (the range of the population tables);
//! - sex: male / female, half each;
//! - height: normal, men 1.77 +- 0.07 m, women 1.64 +- 0.065 m (European adults, NCD-RisC
//!   2016), clipped at +-2 SD;
//! - heart rate: normal 70 +- 10 bpm, clipped at +-2 SD (PWDB row `hr_bpm`: Yashin 2006 means
//!   66-72 bpm, pooled SD 11);
//! - cfPWV: log-normal through the age category's median, 10th and 90th percentile for normal
//!   blood pressure (Reference Values for Arterial Stiffness' Collaboration 2010, Table 5),
//!   limited to the 10th-90th percentile range (beyond it the scaled network, whose every
//!   artery stiffens with the global multiplier, gives pulse pressures above 150 mmHg);
//! - cardiac output: 70 bpm x Poppe 2015's median SV(age) x (1 + 0.2 z), z clipped at +-1.5,
//!   and SV = CO / HR (drawing CO rather than SV keeps independent HR and SV draws from
//!   combining into implausible resting outputs; 2.8-6.0 L/min at 56 years);
//! - mean arterial pressure: normal with McEniery 2005's mean and SD for the age, clipped at
//!   +-2 SD; the terminal resistances are set so that the network carries the drawn CO at that
//!   MAP, and lambda_RT is recorded relative to the prior the simulated cuff reading implies
//!   (so lambda_RT is an outcome, typically 0.7-1.5, not a draw: independent draws of CO and
//!   resistance would spread MAP over 50-160 mmHg);
//! - lambda_CT: log-uniform 0.7-1.4 (inside the PINN's arctan bounds [0.4, 2.265]).
//!
//! The cuff reading is the simulated cuff site's SBP and DBP, plus, when asked for
//! ([`cuff_errors`]), a seeded device error: independent normal errors of SBP and DBP with a
//! stated SD (validated devices: mean error <= 5 mmHg, SD <= 8 mmHg; the inverse's posterior
//! assumes SD 5 mmHg), so that the credible intervals' coverage can be checked against
//! readings that carry the error they assume.
//!
//! Each subject also gets a radial pressure waveform ([`radial_recording`], issue 25): the
//! simulated radial site of the full tree, sampled by a virtual tonometer over several beats
//! from a random moment in the cycle (the heart's timing is unknown to the inverse methods),
//! with optional seeded white measurement noise.
//!
//! The same seed gives the same cohort (ChaCha8 generator; the device errors come from their
//! own stream of the same seed, so a cohort with errors has the same subjects and truth as
//! the one without; the recordings' start times and noise from another, so they change
//! neither).

use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use statrs::distribution::{ContinuousCDF, Normal};

use crate::Tree;
use crate::metrics::ClinicalMetrics;
use crate::patient::population::{cfpwv_reference, mceniery_map_mmhg, poppe_sv_ml};
use crate::patient::scaling::Scaling;
use crate::patient::template;
use crate::patient::waveform::RadialWaveform;
use crate::patient::{Known, PATIENT_SCHEMA_VERSION, Patient, Sex};
use crate::solver::{Solution, Solver, SolverConfig};
use crate::units::M3_PER_ML;

/// One subject's drawn characteristics.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Draw {
    /// Subject id, e.g. `subject_007`.
    pub id: String,
    /// Age, years.
    pub age_years: f64,
    /// Sex.
    pub sex: Sex,
    /// Height, m.
    pub height_m: f64,
    /// Heart rate, bpm.
    pub heart_rate_bpm: f64,
    /// cfPWV, m/s.
    pub cfpwv_m_s: f64,
    /// Stroke volume, ml.
    pub sv_ml: f64,
    /// Target mean arterial pressure, mmHg.
    pub map_mmhg: f64,
    /// Terminal compliance multiplier relative to the prior.
    pub lambda_ct: f64,
}

/// Latin hypercube sample of `n` subjects.
pub fn draw(n: usize, seed: u64) -> Vec<Draw> {
    const DIMS: usize = 8;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    // u[d][i] in stratum perm_d(i) of [0, 1).
    let u: Vec<Vec<f64>> = (0..DIMS)
        .map(|_| {
            let mut strata: Vec<usize> = (0..n).collect();
            strata.shuffle(&mut rng);
            strata
                .iter()
                .map(|&s| (s as f64 + rng.random::<f64>()) / n as f64)
                .collect()
        })
        .collect();
    let std_normal = Normal::new(0.0, 1.0).expect("valid normal");
    let z = |p: f64, clip: f64| std_normal.inverse_cdf(p.clamp(1e-9, 1.0 - 1e-9)).clamp(-clip, clip);
    let log_uniform = |p: f64, lo: f64, hi: f64| (lo.ln() + p * (hi.ln() - lo.ln())).exp();
    (0..n)
        .map(|i| {
            let age = 25.0 + 50.0 * u[0][i];
            let sex = if u[1][i] < 0.5 { Sex::Male } else { Sex::Female };
            let (hm, hs) = match sex {
                Sex::Male => (1.77, 0.07),
                Sex::Female => (1.64, 0.065),
            };
            let (map_mean, map_sd) = mceniery_map_mmhg(age);
            let (med, p10, p90) = cfpwv_reference(age);
            let zp = z(u[4][i], 1.281_551_565_545);
            let sigma = if zp < 0.0 { (med / p10).ln() } else { (p90 / med).ln() } / 1.281_551_565_545;
            let hr = 70.0 + 10.0 * z(u[3][i], 2.0);
            let co_ml_min = 70.0 * poppe_sv_ml(age) * (1.0 + 0.2 * z(u[5][i], 1.5));
            Draw {
                id: format!("subject_{:03}", i + 1),
                age_years: age,
                sex,
                height_m: hm + hs * z(u[2][i], 2.0),
                heart_rate_bpm: hr,
                cfpwv_m_s: med * (sigma * zp).exp(),
                sv_ml: co_ml_min / hr,
                map_mmhg: map_mean + map_sd * z(u[6][i], 2.0),
                lambda_ct: log_uniform(u[7][i], 0.7, 1.4),
            }
        })
        .collect()
}

/// Largest accepted SD of the seeded cuff device error, mmHg (twice the validation
/// protocols' SD limit of 8 mmHg).
pub const MAX_CUFF_ERROR_SD_MMHG: f64 = 16.0;

/// Seeded device errors (SBP, DBP) of `n` cuff readings, mmHg: independent N(0, `sd_mmhg`^2)
/// draws from stream 1 of `seed`'s ChaCha8 generator (the draws of [`draw`] use stream 0).
/// Zero errors for an SD of zero.
pub fn cuff_errors(n: usize, seed: u64, sd_mmhg: f64) -> Result<Vec<(f64, f64)>, CohortError> {
    if !(0.0..=MAX_CUFF_ERROR_SD_MMHG).contains(&sd_mmhg) {
        return Err(CohortError::CuffErrorSd { value: sd_mmhg });
    }
    if sd_mmhg == 0.0 {
        return Ok(vec![(0.0, 0.0); n]);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(1);
    let normal = Normal::new(0.0, sd_mmhg).expect("a positive finite SD");
    let mut e = || normal.inverse_cdf(rng.random::<f64>().clamp(1e-12, 1.0 - 1e-12));
    Ok((0..n).map(|_| (e(), e())).collect())
}

/// Largest accepted SD of a recording's seeded white noise, mmHg.
pub const MAX_RADIAL_NOISE_SD_MMHG: f64 = 10.0;

/// How the virtual tonometer records each subject's radial waveform.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Recording {
    /// Sampling rate, Hz (clinical tonometers: 128-256 Hz).
    pub rate_hz: f64,
    /// Length, s (a tonometer's capture: about 10 s).
    pub seconds: f64,
    /// SD of independent normal noise added to each sample, mmHg (0: none).
    pub noise_sd_mmhg: f64,
}

impl Default for Recording {
    fn default() -> Self {
        Self {
            rate_hz: 128.0,
            seconds: 8.0,
            noise_sd_mmhg: 0.0,
        }
    }
}

impl Recording {
    /// Checks the settings.
    pub fn validate(&self) -> Result<(), CohortError> {
        let bad = |field: &'static str, value: f64, accepted: &'static str| {
            Err(CohortError::Recording { field, value, accepted })
        };
        if !(self.rate_hz.is_finite() && (50.0..=2000.0).contains(&self.rate_hz)) {
            return bad("radial rate_hz", self.rate_hz, "50-2000 Hz");
        }
        if !(self.seconds.is_finite() && (2.0..=60.0).contains(&self.seconds)) {
            return bad("radial seconds", self.seconds, "2-60 s (at least one beat at 30 bpm)");
        }
        if !(0.0..=MAX_RADIAL_NOISE_SD_MMHG).contains(&self.noise_sd_mmhg) {
            return bad("radial noise_sd_mmhg", self.noise_sd_mmhg, "0-10 mmHg");
        }
        Ok(())
    }
}

/// Subject `index`'s recording of its simulated radial site (the `radial` trace of
/// `solution`, uniform over one period): samples at `rec.rate_hz` over `rec.seconds`,
/// starting at a uniformly random moment of the cycle, each plus N(0, noise SD^2) noise;
/// times from 0. Seeded by `seed` and `index` (stream 2: the draws and the cuff errors are
/// untouched).
pub fn radial_recording(solution: &Solution, rec: &Recording, seed: u64, index: usize) -> Option<RadialWaveform> {
    let trace = solution.trace_labelled("radial")?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ (index as u64 + 1).wrapping_mul(0x9e37_79b9_7f4a_7c15));
    rng.set_stream(2);
    let period = solution.period_s;
    let start = rng.random::<f64>() * period;
    let normal = (rec.noise_sd_mmhg > 0.0).then(|| Normal::new(0.0, rec.noise_sd_mmhg).expect("a positive finite SD"));
    let p = &trace.p_pa;
    let n = p.len();
    let samples = (rec.seconds * rec.rate_hz).round() as usize;
    let (mut time_s, mut pressure_mmhg) = (Vec::with_capacity(samples), Vec::with_capacity(samples));
    for k in 0..samples {
        let t = k as f64 / rec.rate_hz;
        // Linear interpolation of the periodic trace at model time start + t.
        let x = ((start + t) / period).rem_euclid(1.0) * n as f64;
        let i = (x.floor() as usize).min(n - 1);
        let w = x - i as f64;
        let value = crate::units::pa_to_mmhg((1.0 - w) * p[i] + w * p[(i + 1) % n]);
        let noise = normal.map_or(0.0, |d| d.inverse_cdf(rng.random::<f64>().clamp(1e-12, 1.0 - 1e-12)));
        time_s.push(t);
        pressure_mmhg.push(value + noise);
    }
    Some(RadialWaveform::from_samples(time_s, pressure_mmhg))
}

/// A bad cohort setting.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum CohortError {
    /// A radial recording setting outside its range.
    #[error("{field} = {value} is outside the accepted range {accepted}")]
    Recording {
        /// The setting.
        field: &'static str,
        /// The value given.
        value: f64,
        /// The accepted range.
        accepted: &'static str,
    },
    /// The device error's SD is outside [0, MAX_CUFF_ERROR_SD_MMHG].
    #[error(
        "cuff error SD {value} mmHg: must be between 0 (no device error) and {MAX_CUFF_ERROR_SD_MMHG} mmHg \
         (validated devices: SD <= 8 mmHg)"
    )]
    CuffErrorSd {
        /// The value given.
        value: f64,
    },
}

/// A simulated subject: its patient file (cuff values from the simulation, truth in `known`).
#[derive(Debug, Clone)]
pub struct Subject {
    /// The draw.
    pub draw: Draw,
    /// Patient file contents.
    pub patient: Patient,
    /// Scaling used.
    pub scaling: Scaling,
    /// Metrics of the forward solution.
    pub metrics: ClinicalMetrics,
    /// Forward solution.
    pub solution: Solution,
    /// The device error added to the simulated cuff SBP and DBP, mmHg (0, 0 without one).
    pub cuff_error_mmhg: (f64, f64),
}

/// Header of `cohort.csv`, the columns of [`Subject::csv_row`] and [`Draw::failed_csv_row`].
pub const CSV_HEADER: &str = "id,status,age_years,sex,height_m,heart_rate_bpm,cfpwv_m_s,sv_ml,co_l_min,lambda_rt,lambda_ct,\
                              cuff_sbp_mmhg,cuff_dbp_mmhg,csbp_mmhg,cdbp_mmhg,cycles,solve_s,\
                              cuff_error_sbp_mmhg,cuff_error_dbp_mmhg";

impl Subject {
    /// The subject's row of `cohort.csv`, solved in `solve_s` seconds.
    pub fn csv_row(&self, solve_s: f64) -> String {
        let p = &self.patient;
        let k = p.known.as_ref();
        let truth = |f: fn(&Known) -> Option<f64>| k.and_then(f).map_or(String::new(), |v| format!("{v:.4}"));
        let m = &self.metrics;
        format!(
            "{},ok,{:.2},{:?},{:.4},{:.2},{:.3},{:.2},{:.4},{},{},{:.2},{:.2},{:.2},{:.2},{},{:.2},{:.2},{:.2}",
            p.id,
            p.age_years,
            p.sex,
            p.height_m,
            p.heart_rate_bpm,
            p.cfpwv_m_s,
            m.sv_ml,
            m.co_l_min,
            truth(|k| k.lambda_rt),
            truth(|k| k.lambda_ct),
            p.cuff_sbp_mmhg,
            p.cuff_dbp_mmhg,
            m.central.sbp_mmhg,
            m.central.dbp_mmhg,
            self.solution.cycles,
            solve_s,
            self.cuff_error_mmhg.0,
            self.cuff_error_mmhg.1
        )
    }
}

impl Draw {
    /// The row of `cohort.csv` of a draw whose forward solve failed.
    pub fn failed_csv_row(&self) -> String {
        format!("{},failed,{:.2},{:?},,,,,,,,,,,,,,,", self.id, self.age_years, self.sex)
    }
}

/// Failure of one subject.
#[derive(Debug, thiserror::Error)]
pub enum SubjectError {
    /// Scaling failed.
    #[error(transparent)]
    Tree(#[from] crate::TreeError),
    /// The forward solve failed.
    #[error(transparent)]
    Solver(#[from] crate::SolverError),
    /// The simulated reading (device error included) is not a valid patient file, e.g. a
    /// cuff SBP above the accepted range; the subject is left out rather than clipped.
    #[error("the simulated reading is not a valid patient: {0}")]
    Patient(#[from] crate::patient::PatientError),
}

/// Scales `reference_full` for the draw, forward-solves it, and records the cuff reading (the
/// simulated cuff pressures plus the device error `cuff_error_mmhg`, SBP and DBP) and the
/// truth.
pub fn simulate(
    reference_full: &Tree,
    d: &Draw,
    cfg: &SolverConfig,
    cuff_error_mmhg: (f64, f64),
) -> Result<Subject, SubjectError> {
    // The network is built for the drawn MAP and CO: a provisional cuff reading with that MAP
    // (pulse pressure 40 mmHg; only the MAP enters the scaling) and the drawn SV as the prior.
    let mut patient = Patient {
        schema_version: PATIENT_SCHEMA_VERSION,
        id: d.id.clone(),
        age_years: d.age_years,
        sex: d.sex,
        height_m: d.height_m,
        weight_kg: None,
        heart_rate_bpm: d.heart_rate_bpm,
        cfpwv_m_s: d.cfpwv_m_s,
        cuff_sbp_mmhg: d.map_mmhg + 80.0 / 3.0,
        cuff_dbp_mmhg: d.map_mmhg - 40.0 / 3.0,
        radial_waveform: None,
        known: None,
    };
    let scaling = Scaling::for_patient_with_sv(reference_full, &patient, d.sv_ml, 1.0, d.lambda_ct)?;
    let mut tree = scaling.apply(reference_full)?;
    tree.inflow = template::inflow_template(&reference_full.inflow, d.heart_rate_bpm, d.sv_ml * M3_PER_ML);
    tree.id = format!("{}@{}", reference_full.id, d.id);
    let solution = Solver::new(&tree, cfg)?.run_periodic(&mut |_| true)?;
    let metrics = ClinicalMetrics::of(&tree, &solution);
    let cuff = metrics.cuff.expect("reymond96 has a cuff site");
    patient.cuff_sbp_mmhg = cuff.sbp_mmhg + cuff_error_mmhg.0;
    patient.cuff_dbp_mmhg = cuff.dbp_mmhg + cuff_error_mmhg.1;
    patient.validate()?;
    // lambda_RT relative to the prior that the patient's own cuff MAP implies: the reading's,
    // device error included, as the inverse methods compute it (the prior C depends on age
    // only, so lambda_CT needs no such care).
    let prior = Scaling::for_patient(reference_full, &patient, 1.0, 1.0)?;
    patient.known = Some(Known {
        co_l_min: Some(metrics.co_l_min),
        sv_ml: Some(metrics.sv_ml),
        csbp_mmhg: Some(metrics.central.sbp_mmhg),
        cdbp_mmhg: Some(metrics.central.dbp_mmhg),
        lambda_rt: Some(scaling.resistance / prior.resistance),
        lambda_ct: Some(d.lambda_ct),
    });
    Ok(Subject {
        draw: d.clone(),
        patient,
        scaling,
        metrics,
        solution,
        cuff_error_mmhg,
    })
}

/// The patient files of a cohort folder (`dir/patients/*.toml`, as `hemopinn cohort generate`
/// writes them), sorted by file name. An unreadable or missing `patients/` folder is the
/// I/O error of reading it.
pub fn patient_files(dir: &std::path::Path) -> std::io::Result<Vec<std::path::PathBuf>> {
    let mut files: Vec<_> = std::fs::read_dir(dir.join("patients"))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    Ok(files)
}

/// Solver settings for cohort subjects: the wave-speed grid with the cells per wavelength of
/// the reference `reymond96` at dx = 1 mm in its slowest vessel
/// ([`SolverConfig::wave_speed_grid`]).
pub fn solver_config(reference_full: &Tree) -> SolverConfig {
    SolverConfig::wave_speed_grid(reference_full)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_cohort_and_strata_are_covered() {
        let (a, b, c) = (draw(20, 7), draw(20, 7), draw(20, 8));
        assert_eq!(a, b);
        assert_ne!(a, c);
        // Latin hypercube: exactly one subject per age decile-stratum of width 50/20 years.
        let mut strata: Vec<usize> = a
            .iter()
            .map(|d| ((d.age_years - 25.0) / 50.0 * 20.0) as usize)
            .collect();
        strata.sort();
        assert_eq!(strata, (0..20).collect::<Vec<_>>());
        for d in &a {
            assert!((1.4..=2.0).contains(&d.height_m) && (50.0..=90.0).contains(&d.heart_rate_bpm));
            assert!((4.0..=20.0).contains(&d.cfpwv_m_s) && (0.7..=1.4).contains(&d.lambda_ct));
            assert!((70.0..=115.0).contains(&d.map_mmhg));
        }
    }

    #[test]
    fn a_recording_samples_the_radial_trace_from_a_random_start_with_seeded_noise() {
        use crate::patient::beat::{Beat, Calibration};
        // A synthetic solution: a smooth radial trace over 0.8 s.
        let period = 0.8;
        let p_mmhg = |t: f64| 90.0 + 20.0 * (std::f64::consts::TAU * t / period).sin().max(-0.5);
        let n = 400;
        let solution = Solution {
            period_s: period,
            cycles: 1,
            rms_mmhg: 0.0,
            dt_s: 1e-4,
            steps_per_cycle: n,
            total_steps: n,
            cells: vec![],
            cell_updates: 0,
            wall_time_s: 0.0,
            time_s: (0..n).map(|i| i as f64 * period / n as f64).collect(),
            probes: vec![crate::solver::Probe {
                label: "radial".into(),
                vessel: 0,
                xi: 0.5,
            }],
            traces: vec![crate::solver::Trace {
                p_pa: (0..n)
                    .map(|i| crate::units::mmhg_to_pa(p_mmhg(i as f64 * period / n as f64)))
                    .collect(),
                ..Default::default()
            }],
            budget: Default::default(),
        };
        let rec = Recording::default();
        let a = radial_recording(&solution, &rec, 7, 0).unwrap();
        assert_eq!(a, radial_recording(&solution, &rec, 7, 0).unwrap());
        assert_eq!(a.time_s.len(), 1024);
        assert_ne!(
            a.pressure_mmhg,
            radial_recording(&solution, &rec, 7, 1).unwrap().pressure_mmhg
        );
        a.validate("s", period, (110.0, 80.0)).unwrap();
        // The start is where the samples match the trace.
        let start = (0..800)
            .map(|k| k as f64 * period / 800.0)
            .min_by(|x, y| {
                let e = |s: f64| {
                    (0..50)
                        .map(|k| (a.pressure_mmhg[k] - p_mmhg(s + a.time_s[k])).powi(2))
                        .sum::<f64>()
                };
                e(*x).total_cmp(&e(*y))
            })
            .unwrap();
        // The beat aligns the trace with the recording at that start.
        let cal = Calibration {
            dbp_mmhg: 80.0,
            map_mmhg: 93.0,
        };
        let beat = Beat::of_recording("s", &a, period, cal).unwrap();
        let trace: Vec<f64> = solution.traces[0]
            .p_pa
            .iter()
            .map(|&p| crate::units::pa_to_mmhg(p))
            .collect();
        let aligned = beat.align(&trace).unwrap();
        assert!(
            (aligned.delay_s - start).abs() < 2e-3,
            "{} against {start}",
            aligned.delay_s
        );
        // Noise of the stated SD, the same recording times.
        let noisy = radial_recording(
            &solution,
            &Recording {
                noise_sd_mmhg: 2.0,
                ..rec
            },
            7,
            0,
        )
        .unwrap();
        let d: Vec<f64> = noisy
            .pressure_mmhg
            .iter()
            .zip(&a.pressure_mmhg)
            .map(|(x, y)| x - y)
            .collect();
        let sd = (d.iter().map(|v| v * v).sum::<f64>() / d.len() as f64).sqrt();
        assert!((sd / 2.0 - 1.0).abs() < 0.1, "{sd}");
        for bad in [
            Recording { rate_hz: 10.0, ..rec },
            Recording { seconds: 0.5, ..rec },
            Recording {
                noise_sd_mmhg: f64::NAN,
                ..rec
            },
        ] {
            assert!(matches!(bad.validate(), Err(CohortError::Recording { .. })), "{bad:?}");
        }
        rec.validate().unwrap();
    }

    #[test]
    fn cuff_errors_are_seeded_normal_draws_of_the_stated_sd() {
        let a = cuff_errors(4000, 7, 5.0).unwrap();
        assert_eq!(a, cuff_errors(4000, 7, 5.0).unwrap());
        assert_ne!(a, cuff_errors(4000, 8, 5.0).unwrap());
        let all: Vec<f64> = a.iter().flat_map(|&(s, d)| [s, d]).collect();
        let mean = all.iter().sum::<f64>() / all.len() as f64;
        let sd = (all.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (all.len() - 1) as f64).sqrt();
        // Standard errors over 8000 draws: 0.056 mmHg for the mean, 0.8% for the SD.
        assert!(
            mean.abs() < 0.2 && (sd / 5.0 - 1.0).abs() < 0.03,
            "mean {mean}, sd {sd}"
        );
        let corr = a.iter().map(|&(s, d)| s * d).sum::<f64>() / a.len() as f64 / (sd * sd);
        assert!(corr.abs() < 0.05, "SBP and DBP errors are independent: {corr}");
        assert_eq!(cuff_errors(3, 7, 0.0).unwrap(), vec![(0.0, 0.0); 3]);
        for bad in [-1.0, f64::NAN, 20.0] {
            assert!(
                matches!(cuff_errors(3, 7, bad), Err(CohortError::CuffErrorSd { .. })),
                "{bad}"
            );
        }
    }
}
