//! How well a method's stated uncertainty describes its error over a cohort: the share of
//! subjects whose 90% credible interval covers the truth (issue 18: about 90% if the
//! intervals are honest), and how many answers sit against a multiplier's bound.

use serde::Serialize;

use super::{Estimate, SubjectResult};
use crate::posterior::{Interval, Uncertainty};
use crate::problem::{LAMBDA_CT_BOUNDS, LAMBDA_RT_BOUNDS, LAMBDA_U_BOUNDS};

/// A multiplier is "at its bound" within this factor of it (issue 18: within 5%).
pub const NEAR_BOUND_FACTOR: f64 = 1.05;

/// Shares of subjects whose 90% interval covers the truth, for each quantity with a truth;
/// none where a subject lacks intervals (records that predate them).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Coverage {
    /// Cardiac output.
    pub co_coverage_90: Option<f64>,
    /// Central SBP.
    pub csbp_coverage_90: Option<f64>,
    /// lambda_RT (clinical mode, when every subject has its truth).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lambda_rt_coverage_90: Option<f64>,
    /// lambda_CT.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lambda_ct_coverage_90: Option<f64>,
    /// Subjects with a multiplier within 5% of one of its bounds.
    pub near_bound_subjects: usize,
}

impl Coverage {
    /// The coverage of `get`'s estimates over `results`; the multipliers' truth is used in
    /// clinical mode (`multipliers`).
    pub fn of(results: &[SubjectResult], get: fn(&SubjectResult) -> &Estimate, multipliers: bool) -> Self {
        let share = |interval: fn(&Uncertainty) -> &Interval, truth: fn(&SubjectResult) -> Option<f64>| {
            let hits: Option<Vec<bool>> = results
                .iter()
                .map(|r| Some(interval(get(r).uncertainty.as_ref()?).covers(truth(r)?)))
                .collect();
            hits.filter(|h| !h.is_empty())
                .map(|h| h.iter().filter(|&&x| x).count() as f64 / h.len() as f64)
        };
        let clinical = |v: Option<f64>| v.filter(|_| multipliers);
        Self {
            co_coverage_90: share(|u| &u.co_l_min, |r| Some(r.true_co_l_min)),
            csbp_coverage_90: share(|u| &u.central_sbp_mmhg, |r| Some(r.true_csbp_mmhg)),
            lambda_rt_coverage_90: clinical(share(|u| &u.lambda_rt, |r| r.true_lambda_rt)),
            lambda_ct_coverage_90: clinical(share(|u| &u.lambda_ct, |r| r.true_lambda_ct)),
            near_bound_subjects: results.iter().filter(|r| near_bound(get(r))).count(),
        }
    }
}

/// Whether any multiplier of `e` lies within [`NEAR_BOUND_FACTOR`] of a bound.
pub fn near_bound(e: &Estimate) -> bool {
    let near = |v: f64, (lo, hi): (f64, f64)| v <= lo * NEAR_BOUND_FACTOR || v >= hi / NEAR_BOUND_FACTOR;
    near(e.lambda_u, LAMBDA_U_BOUNDS) || near(e.lambda_rt, LAMBDA_RT_BOUNDS) || near(e.lambda_ct, LAMBDA_CT_BOUNDS)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::problem::Mode;
    use crate::study::report::Report;
    use crate::study::{StudyConfig, StudyMethods};
    use crate::trainer::Schedule;

    fn interval(estimate: f64, half: f64) -> Interval {
        Interval {
            estimate,
            low: estimate - half,
            high: estimate + half,
        }
    }

    /// A classical estimate of CO `co` with a 90% interval of +-`half` L/min and multipliers
    /// `l`.
    fn subject(id: usize, true_co: f64, co: f64, half: f64, l: [f64; 3]) -> SubjectResult {
        let u = Uncertainty {
            co_l_min: interval(co, half),
            central_sbp_mmhg: interval(120.0, 5.0),
            lambda_u: interval(l[0], 0.1),
            lambda_rt: interval(l[1], 0.1),
            lambda_ct: interval(l[2], 0.1),
            covariance: vec![],
            pulse_gain: None,
            central_sbp_model_form_mmhg: 0.0,
        };
        let classical = Estimate {
            co_l_min: co,
            csbp_mmhg: 120.0,
            lambda_u: l[0],
            lambda_rt: l[1],
            lambda_ct: l[2],
            wall_s: 1.0,
            fit_check: None,
            interior_points: None,
            physics_check: None,
            rejected: None,
            uncertainty: Some(u),
            self_consistency: None,
            iterations: None,
            stop_reason: None,
            radial: None,
            identifiability: None,
        };
        SubjectResult {
            id: format!("s{id}"),
            age_years: 50.0,
            cuff_sbp_mmhg: 130.0,
            cuff_dbp_mmhg: 80.0,
            true_co_l_min: true_co,
            true_csbp_mmhg: 121.0 + id as f64,
            pinn: None,
            classical,
            forward_solves: 22,
            classical_converged: Some(true),
            true_lambda_rt: Some(1.0),
            true_lambda_ct: Some(1.0),
            config: None,
            settings: None,
            version: None,
            reused: false,
        }
    }

    #[test]
    fn coverage_counts_the_intervals_that_hold_the_truth_and_the_answers_at_a_bound() {
        let one = [1.0, 1.0, 1.0];
        let results = vec![
            subject(0, 4.0, 4.1, 0.2, one),
            subject(1, 4.0, 4.5, 0.2, one),
            subject(2, 5.0, 4.9, 0.3, [1.0, 3.2, 1.0]),
            subject(3, 3.0, 3.0, 0.1, [0.205, 1.0, 1.0]),
        ];
        let c = Coverage::of(&results, |r| &r.classical, true);
        assert_eq!(c.co_coverage_90, Some(0.75));
        // cSBP 120 +- 5 holds 121..=125 (subjects 0-3: 121, 122, 123, 124).
        assert_eq!(c.csbp_coverage_90, Some(1.0));
        // lambda_RT 3.2 +- 0.1 misses the truth 1.0.
        assert_eq!(c.lambda_rt_coverage_90, Some(0.75));
        assert_eq!(c.near_bound_subjects, 2);
        assert_eq!(
            Coverage::of(&results, |r| &r.classical, false).lambda_rt_coverage_90,
            None
        );
        // A subject without intervals leaves the coverage unknown, not 0 or 1.
        let mut old = results.clone();
        old[1].classical.uncertainty = None;
        assert_eq!(Coverage::of(&old, |r| &r.classical, true).co_coverage_90, None);
    }

    #[test]
    fn a_classical_only_report_has_no_pinn_part_and_lists_the_intervals() {
        let results: Vec<SubjectResult> = (0..3)
            .map(|i| subject(i, 4.0 + i as f64, 4.1 + i as f64, 0.3, [1.0, 1.0, 1.0]))
            .collect();
        let config = StudyConfig {
            mode: Mode::Clinical,
            methods: StudyMethods::Classical,
            schedule: Schedule::default(),
            interior_points: 256,
            refine_points: 0,
            refine_from_first: false,
            classical_iters: 20,
            prior: Default::default(),
            init: Default::default(),
            use_radial: true,
            precision: crate::network::Precision::F64,
            self_consistent: None,
            backend: Default::default(),
        };
        let report = Report::new(results, &config, 1, 3.0);
        assert!(report.pinn.is_none() && report.pinn_minus_classical.is_none());
        assert_eq!(report.classical.coverage.co_coverage_90, Some(1.0));
        let json = serde_json::to_value(&report).unwrap();
        assert_eq!(json["classical"]["coverage"]["co_coverage_90"], 1.0);
        let md = report.markdown();
        assert!(md.contains("The classical baseline alone"), "{md}");
        assert!(md.contains("| s2 | 50 | 130/80 | 6.00 | 6.10 [5.80, 6.40] |"), "{md}");
        assert!(!md.contains("| pinn |"), "{md}");
    }
}
