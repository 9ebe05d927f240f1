//! The posterior around an answer: its Laplace (Gauss-Newton) approximation from the forward
//! solver's sensitivity, the 90% credible intervals it gives, and the identifiability of the
//! multipliers from the two cuff numbers (`docs/posterior.md`).
//!
//! With residuals r = ((cuff - reading) / sd_cuff, (beat - measured beat) / sd_radial, theta /
//! sd_theta) the Hessian of the negative log posterior is approximated by J^T J: H = J_c^T J_c
//! / sd_cuff^2 + J_b^T J_b / sd_radial^2 + diag(1 / sd_theta^2), J_c the 2 x n Jacobian of the
//! cuff SBP and DBP in the learned log multipliers (n = 3 in clinical mode; n = 1, lambda_u
//! alone with a flat prior, in validation mode), J_b the radial beat's (when measured).
//! Covariance H^-1; an output y with gradient g has variance g^T H^-1 g.
//!
//! In clinical mode with a model-form term ([`Prior::pulse_log_sd`]) the pulse gain delta =
//! ln g is a fourth parameter with prior N(0, sd_g^2): it moves the cuff by PP (2/3, -1/3) per
//! unit (PP the reading's, as the mode's whitening has it), the beat not at all (the
//! tonometer's beat is calibrated to the cuff). The joint covariance's block of the multipliers
//! is then the marginal posterior the Gauss-Newton step whitens for ([`super::Rows::cuff`]).
//! The reported central SBP is MAP + g_hat (cSBP - MAP), g_hat the gain's mode given the
//! multipliers ([`super::gain::gain_mode`], solved exactly in g); its variance takes delta
//! (g_hat (cSBP - MAP) per unit) and its correlation with the multipliers, and the
//! amplification term ([`Prior::amplification_log_sd`]): (sd_a g_hat (cSBP - MAP))^2 more.

use hemopinn_models::clinic::one_third_rule_map_mmhg;
use nalgebra::{DMatrix, DVector, Matrix2x3, Vector3};
use serde::{Deserialize, Serialize};

use super::gain::gain_mode;
use super::prior::Prior;
use super::rows::{Rows, pulse_direction};
use super::sensitivity::Sensitivity;

/// The whitened Jacobian rows of the data at `s` (the cuff's two, then the radial beat's if
/// `s` holds them); in `clinical` mode the cuff's with the model-form term marginalised.
fn whitened_jacobian(s: &Sensitivity, prior: &Prior, clinical: bool) -> Vec<[f64; 3]> {
    let model_form = Prior {
        pulse_log_sd: if clinical { prior.pulse_log_sd } else { 0.0 },
        ..*prior
    };
    let cuff = Rows::cuff(
        &model_form,
        (s.values[0], s.values[1]),
        [s.jacobian[0], s.jacobian[1]],
        (s.values[0], s.values[1]),
    )
    .jacobian;
    let radial = s
        .radial
        .iter()
        .flat_map(|r| &r.jacobian)
        .map(|row| row.map(|v| v / prior.radial_sd_mmhg));
    cuff.into_iter().chain(radial).collect()
}
use crate::InverseError;

/// The standard normal quantile of 0.95: a central 90% interval is +-1.645 SD.
pub const Z90: f64 = 1.644_853_626_951_472_2;

/// A central 90% credible interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Interval {
    /// The answer (the posterior mode).
    pub estimate: f64,
    /// Lower end.
    pub low: f64,
    /// Upper end.
    pub high: f64,
}

impl Interval {
    /// Whether `v` lies inside.
    pub fn covers(&self, v: f64) -> bool {
        (self.low..=self.high).contains(&v)
    }
}

/// 90% credible intervals of an answer (Laplace approximation at it).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Uncertainty {
    /// Cardiac output, L/min (log-normal: CO is proportional to lambda_u).
    pub co_l_min: Interval,
    /// Central SBP, mmHg (normal, linearised).
    pub central_sbp_mmhg: Interval,
    /// Inflow multiplier (log-normal).
    pub lambda_u: Interval,
    /// Resistance multiplier (log-normal); the known value, a point, in validation mode.
    pub lambda_rt: Interval,
    /// Compliance multiplier (log-normal); the known value, a point, in validation mode.
    pub lambda_ct: Interval,
    /// Posterior covariance of the learned log multipliers (row-major, n x n; the model-form
    /// term marginalised).
    pub covariance: Vec<Vec<f64>>,
    /// The pulse gain g of the patient's arteries over the model's (log-normal), when the
    /// posterior has the model-form term (None without, and in records that predate it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pulse_gain: Option<Interval>,
    /// What the pulse gain adds to the model's central SBP, mmHg: ln g_hat (cSBP - MAP) (0
    /// without the model-form term). `central_sbp_mmhg` includes it.
    #[serde(default)]
    pub central_sbp_model_form_mmhg: f64,
}

impl Uncertainty {
    /// The same intervals with central SBP's moved to centre on the model's central SBP
    /// `model_mmhg` (a PINN answer's own value) plus the pulse gain's part; the width is the
    /// forward solver's.
    pub fn with_central_sbp(mut self, model_mmhg: f64) -> Self {
        let estimate = model_mmhg + self.central_sbp_model_form_mmhg;
        let shift = estimate - self.central_sbp_mmhg.estimate;
        self.central_sbp_mmhg = Interval {
            estimate,
            low: self.central_sbp_mmhg.low + shift,
            high: self.central_sbp_mmhg.high + shift,
        };
        self
    }

    /// One line for people: each interval as `low-high`.
    pub fn describe(&self) -> String {
        let i = |v: &Interval, digits: usize| format!("{:.*}-{:.*}", digits, v.low, digits, v.high);
        let given = if let Some(g) = &self.pulse_gain {
            format!(
                "with the model-form term: the patient's arteries may make more or less pulse per ml than the \
                 patient-scaled Reymond network's, by as much as another published network does, pulse gain {:.2} \
                 ({:.2}-{:.2}), cSBP {:.1} mmHg with it; the cSBP interval assumes an arm that amplifies the pulse \
                 as Reymond's and PWDB's do: on ADAN56's, which barely does, cSBP read 14 mmHg low; \
                 docs/validation/external",
                g.estimate, g.low, g.high, self.central_sbp_mmhg.estimate
            )
        } else {
            "given that the patient's arteries are the Reymond network's, patient-scaled: on subjects of another \
             published network they hold less often, docs/validation/external"
                .to_string()
        };
        format!(
            "90% credible intervals: CO {} L/min, cSBP {} mmHg, lambda_u {}, lambda_RT {}, lambda_CT {} ({given})",
            i(&self.co_l_min, 2),
            i(&self.central_sbp_mmhg, 1),
            i(&self.lambda_u, 3),
            i(&self.lambda_rt, 3),
            i(&self.lambda_ct, 3)
        )
    }
}

/// What the two cuff numbers say about the three multipliers at a point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Identifiability {
    /// Singular values of the cuff Jacobian in (ln lambda_u, ln lambda_RT, ln lambda_CT), mmHg
    /// per unit ln lambda, largest first (two: two numbers).
    pub singular_values_mmhg: [f64; 2],
    /// The unit direction in (ln lambda_u, ln lambda_RT, ln lambda_CT) that leaves the cuff
    /// SBP and DBP unchanged to first order (sign: + ln lambda_u).
    pub unidentified: [f64; 3],
    /// Singular values of the whole data's whitened Jacobian (each row over its measurement SD:
    /// the cuff's two, and a radial beat's when measured), per unit ln lambda, largest first:
    /// comparable with and without the waveform. Empty in records that predate it.
    #[serde(default)]
    pub data_singular_values: Vec<f64>,
}

impl Identifiability {
    /// The identifiability at `s` (its cuff rows; and all its data rows, whitened by `prior`'s
    /// SDs, with the model-form term in `clinical` mode).
    pub fn of(s: &Sensitivity, prior: &Prior, clinical: bool) -> Self {
        let rows = whitened_jacobian(s, prior, clinical);
        let j = DMatrix::from_fn(rows.len(), 3, |i, k| rows[i][k]);
        let mut data_singular_values: Vec<f64> = j.singular_values().iter().copied().collect();
        data_singular_values.sort_by(|a, b| b.total_cmp(a));
        let jc = Matrix2x3::from_fn(|i, k| s.jacobian[i][k]);
        let svd = jc.svd(false, true);
        let v_t = svd.v_t.expect("requested");
        let mut order = [0, 1];
        if svd.singular_values[1] > svd.singular_values[0] {
            order = [1, 0];
        }
        let rows: Vec<Vector3<f64>> = (0..2).map(|i| v_t.row(i).transpose()).collect();
        let mut null = rows[0].cross(&rows[1]).normalize();
        if null[0] < 0.0 {
            null = -null;
        }
        Self {
            singular_values_mmhg: order.map(|i| svd.singular_values[i]),
            unidentified: [null[0], null[1], null[2]],
            data_singular_values,
        }
    }
}

/// The Laplace intervals at the answer whose forward sensitivity is `s`, for the cuff
/// `reading`; `clinical` learns the three multipliers under `prior` (and the pulse gain, module
/// docs), otherwise lambda_u alone with a flat prior.
pub fn uncertainty(
    s: &Sensitivity,
    prior: &Prior,
    clinical: bool,
    reading: (f64, f64),
) -> Result<Uncertainty, InverseError> {
    let n = if clinical { 3 } else { 1 };
    let gain = clinical && prior.pulse_log_sd > 0.0;
    let m = n + usize::from(gain);
    // The gain's rows as the mode's whitening has them (at the reading's pulse, which the
    // gained model's pulse meets): the multipliers' block of the joint covariance is then the
    // marginal the mode was found under.
    let d = pulse_direction(reading.0 - reading.1);
    let mut rows: Vec<Vec<f64>> = (0..2)
        .map(|i| {
            let mut row: Vec<f64> = s.jacobian[i][..n].to_vec();
            if gain {
                row.push(d[i]);
            }
            row.iter().map(|v| v / prior.cuff_sd_mmhg).collect()
        })
        .collect();
    rows.extend(s.radial.iter().flat_map(|r| &r.jacobian).map(|j| {
        let mut row: Vec<f64> = j[..n].iter().map(|v| v / prior.radial_sd_mmhg).collect();
        row.resize(m, 0.0);
        row
    }));
    let jc = DMatrix::from_fn(rows.len(), m, |i, k| rows[i][k]);
    let mut h = jc.transpose() * &jc;
    if clinical {
        let precision = prior.precision();
        for i in 0..3 {
            for k in 0..3 {
                h[(i, k)] += precision[(i, k)];
            }
        }
    }
    if gain {
        h[(n, n)] += prior.pulse_log_sd.powi(-2);
    }
    let cov = h
        .try_inverse()
        .filter(|c| c.iter().all(|v| v.is_finite()))
        .ok_or_else(|| InverseError::Optimiser {
            optimiser: "Laplace approximation",
            message: "the posterior Hessian is singular: the cuff does not move the learned multipliers".into(),
        })?;
    let sd_of = |g: &DVector<f64>| (g.transpose() * &cov * g)[(0, 0)].max(0.0).sqrt();
    let unit = |k: usize| DVector::from_fn(m, |i, _| f64::from(u8::from(i == k)));
    let log_normal = |estimate: f64, sd: f64| Interval {
        estimate,
        low: estimate * (-Z90 * sd).exp(),
        high: estimate * (Z90 * sd).exp(),
    };
    let point = |v: f64| Interval {
        estimate: v,
        low: v,
        high: v,
    };
    let l = s.lambdas;
    // The pulse gain at the answer (its mode given the multipliers, `gain_mode`) scales the
    // model's central SBP about the cuff's one-third-rule mean.
    let cuff_map = one_third_rule_map_mmhg(s.values[0], s.values[1]);
    let delta = if gain {
        gain_mode(
            (s.values[0], s.values[1]),
            reading,
            prior.cuff_sd_mmhg,
            prior.pulse_log_sd,
        )
    } else {
        0.0
    };
    let g = delta.exp();
    let central_pulse = g * (s.values[2] - cuff_map);
    // d/d theta of MAP + g (cSBP - MAP), and d/d ln g.
    let csbp_gradient = DVector::from_fn(m, |k, _| {
        if k < n {
            let map_k = (s.jacobian[0][k] + 2.0 * s.jacobian[1][k]) / 3.0;
            map_k + g * (s.jacobian[2][k] - map_k)
        } else {
            central_pulse
        }
    });
    // The amplification term: the central pulse's own discrepancy, unseen by the cuff.
    let amplification = if clinical {
        prior.amplification_log_sd * central_pulse
    } else {
        0.0
    };
    let csbp_sd = sd_of(&csbp_gradient).hypot(amplification);
    let model_form = cuff_map + central_pulse - s.values[2];
    let csbp = s.values[2] + model_form;
    // CO = HR x SV_prior x lambda_u: d ln CO / d ln lambda_u = 1.
    let u_sd = sd_of(&unit(0));
    Ok(Uncertainty {
        co_l_min: log_normal(s.values[3], u_sd),
        central_sbp_mmhg: Interval {
            estimate: csbp,
            low: csbp - Z90 * csbp_sd,
            high: csbp + Z90 * csbp_sd,
        },
        lambda_u: log_normal(l.u, u_sd),
        lambda_rt: if clinical {
            log_normal(l.rt, sd_of(&unit(1)))
        } else {
            point(l.rt)
        },
        lambda_ct: if clinical {
            log_normal(l.ct, sd_of(&unit(2)))
        } else {
            point(l.ct)
        },
        covariance: (0..n).map(|i| (0..n).map(|k| cov[(i, k)]).collect()).collect(),
        pulse_gain: gain.then(|| log_normal(delta.exp(), sd_of(&unit(n)))),
        central_sbp_model_form_mmhg: model_form,
    })
}
