//! The data of the posterior as whitened rows: each residual (model minus measurement) and its
//! gradient in the log multipliers divided by the measurement's SD. The cuff gives two rows
//! (SBP, DBP); a radial beat one per compared phase (issue 25). The Gauss-Newton step, the
//! Laplace approximation and the identifiability all read the same rows.

use hemopinn_models::patient::beat::Beat;

use super::prior::Prior;
use super::sensitivity::Sensitivity;

/// Whitened residuals and their gradients in (ln lambda_u, ln lambda_RT, ln lambda_CT).
#[derive(Debug, Clone, PartialEq)]
pub struct Rows {
    /// (model - measurement) / SD, one per row.
    pub residuals: Vec<f64>,
    /// d residual / d ln lambda, one per row.
    pub jacobian: Vec<[f64; 3]>,
}

impl Rows {
    /// The cuff's two rows: the model's cuff (SBP, DBP) `cuff`, its Jacobian `jacobian` (the
    /// cuff rows of a [`Sensitivity`]) and the reading.
    pub fn cuff(prior: &Prior, cuff: (f64, f64), jacobian: [[f64; 3]; 2], reading: (f64, f64)) -> Self {
        let sd = prior.cuff_sd_mmhg;
        Self {
            residuals: vec![(cuff.0 - reading.0) / sd, (cuff.1 - reading.1) / sd],
            jacobian: jacobian.map(|row| row.map(|v| v / sd)).to_vec(),
        }
    }

    /// These rows and the radial beat's: the model's aligned beat `model`, its Jacobian and the
    /// measured beat.
    pub fn with_radial(mut self, prior: &Prior, model: &[f64], jacobian: &[[f64; 3]], measured: &Beat) -> Self {
        let sd = prior.radial_sd_mmhg;
        self.residuals
            .extend(model.iter().zip(&measured.mmhg).map(|(m, d)| (m - d) / sd));
        self.jacobian.extend(jacobian.iter().map(|row| row.map(|v| v / sd)));
        self
    }

    /// The rows of the forward solver's answer at `s` against the reading and, when given,
    /// the measured beat (whose rows `s` then holds).
    pub fn at(prior: &Prior, s: &Sensitivity, reading: (f64, f64), beat: Option<&Beat>) -> Self {
        let rows = Self::cuff(
            prior,
            (s.values[0], s.values[1]),
            [s.jacobian[0], s.jacobian[1]],
            reading,
        );
        match (beat, &s.radial) {
            (Some(b), Some(r)) => rows.with_radial(prior, &r.values, &r.jacobian, b),
            _ => rows,
        }
    }

    /// The data part of the negative log posterior: 1/2 sum residual^2.
    pub fn cost(&self) -> f64 {
        0.5 * self.residuals.iter().map(|r| r * r).sum::<f64>()
    }
}
