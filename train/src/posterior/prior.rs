//! The prior of clinical mode: independent log-normal multipliers around the patient scaling's
//! demographic prior, and the cuff's measurement error (`docs/posterior.md`).

use serde::{Deserialize, Serialize};

use crate::TrainError;

/// Default SD of ln lambda_u: the between-subject spread of resting cardiac output at given
/// age and sex, about 20% (Poppe et al. 2015, JACC Cardiovasc Imaging 8:656, stroke volume
/// reference ranges by age; the cohort generator draws CO as median x (1 + 0.2 z)).
pub const DEFAULT_LOG_SD_U: f64 = 0.2;

/// Default SD of ln lambda_RT: the spread of total peripheral resistance at given MAP and
/// CO around the scaling's prior, about 20% (the cohort's lambda_RT, an outcome of its CO and
/// MAP draws, spans 0.7-1.5, i.e. ln lambda_RT within about +-2 SD of 0.2).
pub const DEFAULT_LOG_SD_RT: f64 = 0.2;

/// Default SD of ln lambda_CT: the spread of total arterial compliance at given age and
/// cfPWV, 20% (the cohort draws lambda_CT log-uniform on 0.7-1.4, whose ln has SD
/// ln 2 / sqrt 12 = 0.20).
pub const DEFAULT_LOG_SD_CT: f64 = 0.2;

/// Default SD of the cuff reading's error, mmHg: the mean error a validated oscillometric
/// device may have (ISO 81060-2: mean error <= 5 mmHg, SD <= 8 mmHg).
pub const DEFAULT_CUFF_SD_MMHG: f64 = 5.0;

/// Default SD of each compared value of the calibrated radial beat, mmHg: the measurement's
/// own error (device noise after averaging, calibration) and the model's (the 8-artery tree
/// against the arteries it stands for) together. Measured on the 50-subject clinical cohort
/// (classical baseline, `docs/validation/clinical_radial/`): at the answers the beat's RMS
/// misfit is ~1 mmHg, almost all of it the model's (device noise of 0.5 and 2 mmHg per sample
/// give the same answers); 2 mmHg raises r(CO) from 0.865 (cuff alone) to 0.891 and lowers
/// r(cSBP) from 0.998 to 0.980; 4 mmHg gives 0.861 and 0.996.
pub const DEFAULT_RADIAL_SD_MMHG: f64 = 2.0;

fn default_radial_sd() -> f64 {
    DEFAULT_RADIAL_SD_MMHG
}

/// The prior of the physics parameters theta = (ln lambda_u, ln lambda_RT, ln lambda_CT),
/// centred at 0 (the scaling's demographic prior), and the cuff's measurement error.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Prior {
    /// SD of ln lambda_u.
    pub log_sd_u: f64,
    /// SD of ln lambda_RT.
    pub log_sd_rt: f64,
    /// SD of ln lambda_CT.
    pub log_sd_ct: f64,
    /// SD of the cuff SBP and DBP errors, mmHg.
    pub cuff_sd_mmhg: f64,
    /// SD of each compared value of the calibrated radial beat, mmHg (used only with a radial
    /// waveform; records that predate it read the default).
    #[serde(default = "default_radial_sd")]
    pub radial_sd_mmhg: f64,
}

impl Default for Prior {
    fn default() -> Self {
        Self {
            log_sd_u: DEFAULT_LOG_SD_U,
            log_sd_rt: DEFAULT_LOG_SD_RT,
            log_sd_ct: DEFAULT_LOG_SD_CT,
            cuff_sd_mmhg: DEFAULT_CUFF_SD_MMHG,
            radial_sd_mmhg: DEFAULT_RADIAL_SD_MMHG,
        }
    }
}

impl Prior {
    /// The SDs of (ln lambda_u, ln lambda_RT, ln lambda_CT).
    pub fn log_sds(&self) -> [f64; 3] {
        [self.log_sd_u, self.log_sd_rt, self.log_sd_ct]
    }

    /// Checks that every SD is finite and positive.
    pub fn validate(&self) -> Result<(), TrainError> {
        let named = [
            ("prior log_sd_u", self.log_sd_u),
            ("prior log_sd_rt", self.log_sd_rt),
            ("prior log_sd_ct", self.log_sd_ct),
            ("prior cuff_sd_mmhg", self.cuff_sd_mmhg),
            ("prior radial_sd_mmhg", self.radial_sd_mmhg),
        ];
        for (name, v) in named {
            if !(v > 0.0 && v.is_finite()) {
                return Err(TrainError::setting(name, v, "must be finite and > 0"));
            }
        }
        Ok(())
    }

    /// The data part of the negative log posterior of an answer whose cuff is `cuff_mmhg`
    /// against the reading `reading_mmhg`: 1/2 sum ((cuff - reading) / sd)^2 over SBP, DBP.
    pub fn data_cost(&self, cuff_mmhg: (f64, f64), reading_mmhg: (f64, f64)) -> f64 {
        let s = self.cuff_sd_mmhg;
        0.5 * (((cuff_mmhg.0 - reading_mmhg.0) / s).powi(2) + ((cuff_mmhg.1 - reading_mmhg.1) / s).powi(2))
    }

    /// The radial beat's part: 1/2 sum ((model - measured) / sd_radial)^2 over the `points`
    /// compared phases whose RMS misfit is `rms_mmhg`.
    pub fn radial_cost(&self, rms_mmhg: f64, points: usize) -> f64 {
        0.5 * points as f64 * (rms_mmhg / self.radial_sd_mmhg).powi(2)
    }

    /// The prior part at log multipliers `theta` = (ln lambda_u, ln lambda_RT, ln lambda_CT):
    /// 1/2 sum (theta_k / sd_k)^2.
    pub fn prior_cost(&self, theta: [f64; 3]) -> f64 {
        0.5 * theta
            .iter()
            .zip(self.log_sds())
            .map(|(t, sd)| (t / sd).powi(2))
            .sum::<f64>()
    }
}
