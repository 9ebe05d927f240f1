//! The prior of clinical mode: independent log-normal multipliers around the patient scaling's
//! demographic prior, and the cuff's measurement error (`docs/posterior.md`).

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::InverseError;

/// Default SD of ln lambda_u: the between-subject spread of resting cardiac output at given
/// age and sex, about 20% (Poppe et al. 2015, JACC Cardiovasc Imaging 8:656, stroke volume
/// reference ranges by age; the cohort generator draws CO as median x (1 + 0.2 z)).
pub const DEFAULT_LOG_SD_U: f64 = 0.2;

/// Default SD of ln lambda_RT about -ln lambda_u ([`Prior::resistance_follows_flow`]): the
/// scaling's prior resistance is the cuff's MAP (one-third rule) over the prior CO, so at a
/// CO of lambda_u times the prior the resistance that carries it at that MAP is lambda_RT =
/// 1 / lambda_u; what is left is the one-third rule's MAP against the true mean (the device's
/// error, 5 mmHg on SBP and DBP: 4% of a MAP of 90 mmHg, and the form factor's spread) and the
/// model's mean pressure drop, 10% together. (Records that predate it centred ln lambda_RT at
/// 0 with SD 0.2 independently of lambda_u, which counted the MAP twice: the prior's centre
/// and the data both held it, and with the model-form term the cuff's MAP then set lambda_u
/// to SD 0.14 where it has 0.2.)
pub const DEFAULT_LOG_SD_RT: f64 = 0.1;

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

/// Default SD of the pulse-gain discrepancy ln g (`docs/posterior.md`, "Model-form
/// uncertainty"): the RMS over the external cohort's calibration half (PWDB, 169 subjects) of
/// ln(cuff pulse pressure of PWDB's network / that of our patient-scaled `reymond96` at the
/// subject's own age, HR, SV, cfPWV and cuff reading), from `cargo run --release -p
/// hemopinn-models --example pulse_discrepancy -- COHORT/external.csv`: 0.438 (mean -0.358,
/// SD 0.254; cohort settings schema 2, seed 1). Zero-mean: another family may make more or less
/// pulse per ml than ours by as much as PWDB does.
pub const DEFAULT_PULSE_LOG_SD: f64 = 0.44;

/// Default SD of the amplification discrepancy ln a (`docs/posterior.md`, "Model-form
/// uncertainty"): what is left of the central pulse once the cuff's gain is taken out, the RMS
/// over the external cohort's calibration half (PWDB, 169 subjects) of ln((cSBP - MAP) of
/// PWDB's network / that of our patient-scaled `reymond96`) - ln g, g the cuff pulse pressure's
/// ratio, at each subject's own age, HR, SV, cfPWV and cuff reading, from the same `cargo run
/// --release -p hemopinn-models --example pulse_discrepancy`: 0.202 (mean +0.069; by age 25-75
/// RMS 0.16, 0.17, 0.16, 0.21, 0.25, 0.25). Zero-mean, as the gain's.
pub const DEFAULT_AMPLIFICATION_LOG_SD: f64 = 0.2;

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
    /// Clinical mode: SD of the pulse-gain discrepancy ln g, the model-form term. The patient's
    /// arteries make g times the pulse (about the one-third-rule mean) that the model's make at
    /// the same multipliers, ln g ~ N(0, sd^2), marginalised ([`super::Rows::cuff`]) and in
    /// the intervals ([`super::uncertainty`]). 0: the model is taken as the patient's (records
    /// that predate it read 0).
    #[serde(default)]
    pub pulse_log_sd: f64,
    /// Clinical mode: SD of the amplification discrepancy ln a, the model-form term of the
    /// central pulse alone. The patient's central pulse above the mean is a times the gained
    /// model's (g (cSBP - MAP)), ln a ~ N(0, sd^2); the cuff does not see it, so it widens the
    /// central SBP's interval and moves nothing else ([`super::uncertainty`]). 0: none
    /// (records that predate it read 0).
    #[serde(default)]
    pub amplification_log_sd: f64,
    /// Whether ln lambda_RT is centred at -ln lambda_u (the resistance that carries the CO at
    /// the cuff's MAP, [`DEFAULT_LOG_SD_RT`]) rather than at 0 (records that predate it read
    /// false).
    #[serde(default)]
    pub resistance_follows_flow: bool,
}

impl Default for Prior {
    fn default() -> Self {
        Self {
            log_sd_u: DEFAULT_LOG_SD_U,
            log_sd_rt: DEFAULT_LOG_SD_RT,
            log_sd_ct: DEFAULT_LOG_SD_CT,
            cuff_sd_mmhg: DEFAULT_CUFF_SD_MMHG,
            radial_sd_mmhg: DEFAULT_RADIAL_SD_MMHG,
            pulse_log_sd: DEFAULT_PULSE_LOG_SD,
            amplification_log_sd: DEFAULT_AMPLIFICATION_LOG_SD,
            resistance_follows_flow: true,
        }
    }
}

impl Prior {
    /// The SDs of (ln lambda_u, ln lambda_RT, ln lambda_CT).
    pub fn log_sds(&self) -> [f64; 3] {
        [self.log_sd_u, self.log_sd_rt, self.log_sd_ct]
    }

    /// The first SD out of its range, its value and the range it must be in, or None. The one
    /// statement of the rule: every SD finite and positive, the model-form terms' finite and
    /// >= 0 (0: none). Front ends name the field as their user typed it.
    pub fn first_invalid(&self) -> Option<(PriorField, f64, &'static str)> {
        use PriorField::*;
        let zero_allowed = [
            (PulseLogSd, self.pulse_log_sd),
            (AmplificationLogSd, self.amplification_log_sd),
        ];
        let positive = [
            (LogSdU, self.log_sd_u),
            (LogSdRt, self.log_sd_rt),
            (LogSdCt, self.log_sd_ct),
            (CuffSd, self.cuff_sd_mmhg),
            (RadialSd, self.radial_sd_mmhg),
        ];
        let bad_zero = zero_allowed.into_iter().find(|&(_, v)| !(v >= 0.0 && v.is_finite()));
        let bad_positive = || positive.into_iter().find(|&(_, v)| !(v > 0.0 && v.is_finite()));
        bad_zero
            .map(|(f, v)| (f, v, "must be a finite number >= 0"))
            .or_else(|| bad_positive().map(|(f, v)| (f, v, "must be a finite number > 0")))
    }

    /// Checks every SD ([`Self::first_invalid`]), naming the field.
    pub fn validate(&self) -> Result<(), InverseError> {
        match self.first_invalid() {
            Some((field, v, rule)) => Err(InverseError::setting(field.name(), v, rule)),
            None => Ok(()),
        }
    }

    /// The cuff's misfit without the model-form term (validation mode, where the model is the
    /// subject's): 1/2 sum ((cuff - reading) / sd)^2 over SBP, DBP. Clinical mode's is
    /// [`super::Rows::cuff`]'s.
    pub fn data_cost(&self, cuff_mmhg: (f64, f64), reading_mmhg: (f64, f64)) -> f64 {
        let s = self.cuff_sd_mmhg;
        0.5 * (((cuff_mmhg.0 - reading_mmhg.0) / s).powi(2) + ((cuff_mmhg.1 - reading_mmhg.1) / s).powi(2))
    }

    /// The radial beat's part: 1/2 sum ((model - measured) / sd_radial)^2 over the `points`
    /// compared phases whose RMS misfit is `rms_mmhg`.
    pub fn radial_cost(&self, rms_mmhg: f64, points: usize) -> f64 {
        0.5 * points as f64 * (rms_mmhg / self.radial_sd_mmhg).powi(2)
    }

    /// The precision matrix of theta = (ln lambda_u, ln lambda_RT, ln lambda_CT): diagonal, or
    /// with ln lambda_RT centred at -ln lambda_u ([`Self::resistance_follows_flow`]) the
    /// precision of (ln lambda_u, ln lambda_RT + ln lambda_u, ln lambda_CT) carried back.
    pub fn precision(&self) -> Matrix3<f64> {
        let [u, rt, ct] = self.log_sds().map(|v| v.powi(-2));
        if self.resistance_follows_flow {
            Matrix3::new(u + rt, rt, 0.0, rt, rt, 0.0, 0.0, 0.0, ct)
        } else {
            Matrix3::from_diagonal(&Vector3::new(u, rt, ct))
        }
    }

    /// How far the multipliers `theta` = (ln lambda_u, ln lambda_RT, ln lambda_CT) are from
    /// the prior's centre, each in its own SDs (ln lambda_RT about -ln lambda_u when the
    /// resistance follows the flow).
    pub fn prior_sds(&self, theta: [f64; 3]) -> [f64; 3] {
        let rt = if self.resistance_follows_flow {
            theta[1] + theta[0]
        } else {
            theta[1]
        };
        [theta[0] / self.log_sd_u, rt / self.log_sd_rt, theta[2] / self.log_sd_ct]
    }

    /// The prior part at log multipliers `theta` = (ln lambda_u, ln lambda_RT, ln lambda_CT):
    /// 1/2 theta^T P theta ([`Self::precision`]).
    pub fn prior_cost(&self, theta: [f64; 3]) -> f64 {
        0.5 * self.prior_sds(theta).iter().map(|z| z * z).sum::<f64>()
    }
}

/// A constant of the [`Prior`], for an error that names it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PriorField {
    /// [`Prior::log_sd_u`].
    LogSdU,
    /// [`Prior::log_sd_rt`].
    LogSdRt,
    /// [`Prior::log_sd_ct`].
    LogSdCt,
    /// [`Prior::cuff_sd_mmhg`].
    CuffSd,
    /// [`Prior::radial_sd_mmhg`].
    RadialSd,
    /// [`Prior::pulse_log_sd`].
    PulseLogSd,
    /// [`Prior::amplification_log_sd`].
    AmplificationLogSd,
}

impl PriorField {
    /// The field's name in a settings file.
    pub fn name(self) -> &'static str {
        match self {
            Self::LogSdU => "prior log_sd_u",
            Self::LogSdRt => "prior log_sd_rt",
            Self::LogSdCt => "prior log_sd_ct",
            Self::CuffSd => "prior cuff_sd_mmhg",
            Self::RadialSd => "prior radial_sd_mmhg",
            Self::PulseLogSd => "prior pulse_log_sd",
            Self::AmplificationLogSd => "prior amplification_log_sd",
        }
    }
}
