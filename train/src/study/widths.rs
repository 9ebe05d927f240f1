//! How much a method's answers say (issue 25): the median width of the 90% credible intervals
//! over the cohort, the median singular values of the data's whitened Jacobian (what the cuff,
//! and the radial beat when measured, identify) and the median fit of the radial beat.

use serde::Serialize;

use super::{Estimate, SubjectResult};

/// Medians over a cohort; none where a subject lacks the figure (records that predate it).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Widths {
    /// Median 90% interval of CO as high / low.
    pub co_ratio_90: Option<f64>,
    /// Median 90% interval of central SBP, high - low, mmHg.
    pub csbp_90_mmhg: Option<f64>,
    /// Median 90% interval of lambda_RT as high / low.
    pub lambda_rt_ratio_90: Option<f64>,
    /// Median 90% interval of lambda_CT as high / low.
    pub lambda_ct_ratio_90: Option<f64>,
    /// Median singular values of the whitened data Jacobian, per unit ln lambda, largest first
    /// (two with the cuff alone: the third is 0).
    pub data_singular_values: Option<[f64; 3]>,
    /// Subjects whose estimate fitted a radial beat.
    pub radial_subjects: usize,
    /// Median RMS misfit of the radial beat over those subjects, mmHg.
    pub radial_rms_mmhg: Option<f64>,
}

/// The median of `v` (None if empty).
fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

impl Widths {
    /// The medians of `get`'s estimates over `results`.
    pub fn of(results: &[SubjectResult], get: fn(&SubjectResult) -> &Estimate) -> Self {
        let all = |f: &dyn Fn(&Estimate) -> Option<f64>| -> Option<f64> {
            let v: Option<Vec<f64>> = results.iter().map(|r| f(get(r))).collect();
            median(v?)
        };
        let sv = |k: usize| {
            all(&|e| {
                let s = &e.identifiability.as_ref()?.data_singular_values;
                (!s.is_empty()).then(|| s.get(k).copied().unwrap_or(0.0))
            })
        };
        let radial: Vec<f64> = results
            .iter()
            .filter_map(|r| get(r).radial.map(|f| f.rms_mmhg))
            .collect();
        Self {
            co_ratio_90: all(&|e| e.uncertainty.as_ref().map(|u| u.co_l_min.high / u.co_l_min.low)),
            csbp_90_mmhg: all(&|e| {
                e.uncertainty
                    .as_ref()
                    .map(|u| u.central_sbp_mmhg.high - u.central_sbp_mmhg.low)
            }),
            lambda_rt_ratio_90: all(&|e| e.uncertainty.as_ref().map(|u| u.lambda_rt.high / u.lambda_rt.low)),
            lambda_ct_ratio_90: all(&|e| e.uncertainty.as_ref().map(|u| u.lambda_ct.high / u.lambda_ct.low)),
            data_singular_values: (|| Some([sv(0)?, sv(1)?, sv(2)?]))(),
            radial_subjects: radial.len(),
            radial_rms_mmhg: median(radial),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn medians_of_odd_and_even_counts() {
        assert_eq!(median(vec![3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(vec![4.0, 1.0, 2.0, 3.0]), Some(2.5));
        assert_eq!(median(vec![]), None);
    }
}
