//! The command-line options of the clinical-mode prior, the cuff's error and the radial
//! waveform's (`docs/posterior.md`), shared by `invert` and `validate`.

use hemopinn_models::patient::Patient;
use hemopinn_train::posterior::{
    DEFAULT_AMPLIFICATION_LOG_SD, DEFAULT_CUFF_SD_MMHG, DEFAULT_LOG_SD_CT, DEFAULT_LOG_SD_RT, DEFAULT_LOG_SD_U,
    DEFAULT_PULSE_LOG_SD, DEFAULT_RADIAL_SD_MMHG, Prior, PriorField,
};

/// Prior SDs and the cuff's measurement error.
#[derive(Debug, Clone, clap::Args)]
pub struct PriorArgs {
    /// SD of the cuff SBP and DBP errors, mmHg (the data term's unit; the credible intervals
    /// scale with it).
    #[arg(long, default_value_t = DEFAULT_CUFF_SD_MMHG)]
    cuff_sd: f64,
    /// Clinical mode: prior SD of ln lambda_u (the inflow over the demographic prior).
    #[arg(long, default_value_t = DEFAULT_LOG_SD_U)]
    prior_sd_u: f64,
    /// Clinical mode: prior SD of ln lambda_RT about -ln lambda_u (the resistance that carries
    /// the CO at the cuff's MAP).
    #[arg(long, default_value_t = DEFAULT_LOG_SD_RT)]
    prior_sd_rt: f64,
    /// Clinical mode: prior SD of ln lambda_CT.
    #[arg(long, default_value_t = DEFAULT_LOG_SD_CT)]
    prior_sd_ct: f64,
    /// Clinical mode with a radial waveform: SD of each compared value of the calibrated
    /// radial beat, mmHg (the measurement's and the model's error together).
    #[arg(long, default_value_t = DEFAULT_RADIAL_SD_MMHG)]
    radial_sd: f64,
    /// Clinical mode: SD of the pulse-gain discrepancy ln g, the model-form term (how much more
    /// or less pulse per ml the patient's arteries may make than the model's; 0: none).
    #[arg(long, default_value_t = DEFAULT_PULSE_LOG_SD)]
    model_pulse_sd: f64,
    /// Clinical mode: SD of the amplification discrepancy ln a, the model-form term of the
    /// central pulse alone (how much the patient's central pulse may differ from the gained
    /// model's; it widens the central SBP's interval; 0: none).
    #[arg(long, default_value_t = DEFAULT_AMPLIFICATION_LOG_SD)]
    model_amplification_sd: f64,
    /// Clinical mode: fit the patient file's radial waveform as well as the cuff. Off by
    /// default: on PWDB's held-out half the beat made CO's spread nearly twice the cuff's and
    /// its intervals cover 59% (`docs/validation/external/`).
    #[arg(long, overrides_with = "no_radial")]
    radial: bool,
    /// Clinical mode: the cuff alone, leaving out any radial waveform (the default; kept so that
    /// the commands recorded with earlier studies run unchanged).
    #[arg(long, overrides_with = "radial")]
    no_radial: bool,
}

impl PriorArgs {
    /// The prior, checked (an SD that is not finite and positive is refused by its option).
    pub fn prior(&self) -> anyhow::Result<Prior> {
        let prior = Prior {
            log_sd_u: self.prior_sd_u,
            log_sd_rt: self.prior_sd_rt,
            log_sd_ct: self.prior_sd_ct,
            cuff_sd_mmhg: self.cuff_sd,
            radial_sd_mmhg: self.radial_sd,
            pulse_log_sd: self.model_pulse_sd,
            amplification_log_sd: self.model_amplification_sd,
            resistance_follows_flow: true,
        };
        if let Some((field, v, rule)) = prior.first_invalid() {
            let flag = match field {
                PriorField::LogSdU => "--prior-sd-u",
                PriorField::LogSdRt => "--prior-sd-rt",
                PriorField::LogSdCt => "--prior-sd-ct",
                PriorField::CuffSd => "--cuff-sd",
                PriorField::RadialSd => "--radial-sd",
                PriorField::PulseLogSd => "--model-pulse-sd",
                PriorField::AmplificationLogSd => "--model-amplification-sd",
            };
            anyhow::bail!("{flag} {v}: {rule}");
        }
        Ok(prior)
    }

    /// Whether the patients' radial waveforms are used (`--radial`, the last of `--radial` and
    /// `--no-radial` given).
    pub fn use_radial(&self) -> bool {
        self.radial && !self.no_radial
    }

    /// `patient` as the inverse methods see it: without its radial waveform unless `--radial`
    /// (a note says so when the file had one).
    pub fn data_of(&self, mut patient: Patient) -> Patient {
        if !self.use_radial() && patient.radial_waveform.take().is_some() {
            eprintln!(
                "note: {}'s radial waveform is not used (the cuff alone is the default: docs/validation/external/); --radial fits it as well",
                patient.id
            );
        }
        patient
    }
}
