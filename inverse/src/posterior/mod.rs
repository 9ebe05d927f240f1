//! The estimate as a posterior (`docs/posterior.md`): in clinical mode the cuff reading (with
//! its measurement error), a radial beat when one was recorded ([`Rows`]), and a log-normal prior on each multiplier around the patient
//! scaling's demographic prior ([`Prior`]); the forward solver's sensitivity to the log
//! multipliers ([`sensitivity()`]) and the cheaper linearisation the PINN's projection steps with
//! ([`Linearisation`]); the Laplace approximation's 90% credible intervals
//! ([`uncertainty`]) and what the cuff can identify ([`Identifiability`]). Both methods
//! estimate the same posterior mode: the classical baseline finds it by Gauss-Newton over forward solves ([`posterior_mode`]),
//! the PINN projects its multipliers onto it (hemopinn-train's `Problem::cuff_projection`).

mod gain;
mod laplace;
mod linearisation;
mod mode;
mod prior;
mod rows;
mod sensitivity;

pub use laplace::{Identifiability, Interval, Uncertainty, Z90, uncertainty};
pub use linearisation::{Linearisation, RadialRows};
pub use mode::{PosteriorMode, STEP_TOLERANCE, gauss_newton_step, log_multipliers, multipliers_at, posterior_mode};
pub use prior::{
    DEFAULT_AMPLIFICATION_LOG_SD, DEFAULT_CUFF_SD_MMHG, DEFAULT_LOG_SD_CT, DEFAULT_LOG_SD_RT, DEFAULT_LOG_SD_U,
    DEFAULT_PULSE_LOG_SD, DEFAULT_RADIAL_SD_MMHG, Prior, PriorField,
};
pub use rows::{Rows, cuff_misfit_sds, cuff_whitening, pulse_direction};
pub(crate) use sensitivity::solve_with_radial;
pub use sensitivity::{
    LOG_STEP, OUTPUTS, RadialSensitivity, SOLVES, Sensitivity, Solved, moved, sensitivity, sensitivity_around,
};

#[cfg(test)]
mod tests;
