//! The data of the posterior as whitened rows: each residual (model minus measurement) and its
//! gradient in the log multipliers divided by the measurement's SD. The cuff gives two rows
//! (SBP, DBP); a radial beat one per compared phase (issue 25). The Gauss-Newton step, the
//! Laplace approximation and the identifiability all read the same rows.
//!
//! The cuff's two rows carry the model-form term too ([`Prior::pulse_log_sd`]): a pulse gain
//! g = e^delta about the one-third-rule mean moves (SBP, DBP) by delta PP (2/3, -1/3) to first
//! order, so with delta ~ N(0, sd_g^2) marginalised the cuff's error covariance is
//! sd_cuff^2 I + sd_g^2 PP^2 d d^T, d = (2/3, -1/3), PP the reading's; the rows are whitened by
//! its Cholesky factor ([`cuff_whitening`]). A covariance fixed by the reading keeps the
//! Gauss-Newton step exact and every cost comparable.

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

/// How a pulse gain moves the cuff (SBP, DBP) per unit ln g, at pulse pressure `pp_mmhg`:
/// PP (2/3, -1/3) (the one-third-rule mean is held).
pub fn pulse_direction(pp_mmhg: f64) -> [f64; 2] {
    [2.0 / 3.0 * pp_mmhg, -pp_mmhg / 3.0]
}

/// The inverse of the lower Cholesky factor of the cuff's error covariance at a reading of
/// pulse pressure `pp_mmhg` (module docs): multiplying a residual pair by it whitens it.
pub fn cuff_whitening(prior: &Prior, pp_mmhg: f64) -> [[f64; 2]; 2] {
    let d = pulse_direction(pp_mmhg);
    let (v, g) = (prior.cuff_sd_mmhg.powi(2), prior.pulse_log_sd.powi(2));
    let (s11, s21, s22) = (v + g * d[0] * d[0], g * d[0] * d[1], v + g * d[1] * d[1]);
    let l11 = s11.sqrt();
    let l21 = s21 / l11;
    let l22 = (s22 - l21 * l21).sqrt();
    [[1.0 / l11, 0.0], [-l21 / (l11 * l22), 1.0 / l22]]
}

/// The length of the cuff residual `model - reading` (SBP, DBP) in SDs of the cuff's error
/// covariance, the model-form term included (module docs): its Mahalanobis distance.
pub fn cuff_misfit_sds(prior: &Prior, model: (f64, f64), reading: (f64, f64)) -> f64 {
    let w = cuff_whitening(prior, reading.0 - reading.1);
    let r = whiten(&w, model.0 - reading.0, model.1 - reading.1);
    r[0].hypot(r[1])
}

/// `w` times the pair (a, b).
fn whiten(w: &[[f64; 2]; 2], a: f64, b: f64) -> [f64; 2] {
    [w[0][0] * a + w[0][1] * b, w[1][0] * a + w[1][1] * b]
}

impl Rows {
    /// The cuff's two rows: the model's cuff (SBP, DBP) `cuff`, its Jacobian `jacobian` (the
    /// cuff rows of a [`Sensitivity`]) and the reading, with the model-form term (module docs).
    pub fn cuff(prior: &Prior, cuff: (f64, f64), jacobian: [[f64; 3]; 2], reading: (f64, f64)) -> Self {
        let w = cuff_whitening(prior, reading.0 - reading.1);
        let r = whiten(&w, cuff.0 - reading.0, cuff.1 - reading.1);
        let columns: Vec<[f64; 2]> = (0..3).map(|k| whiten(&w, jacobian[0][k], jacobian[1][k])).collect();
        Self {
            residuals: r.to_vec(),
            jacobian: (0..2).map(|i| [columns[0][i], columns[1][i], columns[2][i]]).collect(),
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
