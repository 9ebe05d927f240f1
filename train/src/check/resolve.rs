//! The forward re-solve of a trained network: the project's 1-D forward solver on the same
//! tree at the network's inferred multipliers (lambda_u, and lambda_RT, lambda_CT in clinical
//! mode). A network that solves its own equations gives the same pressures; one that meets
//! the cuff by bending them does not (measured on the default patient before this check:
//! 3.3, 4.1 and 4.2 mmHg RMS at root, cuff and radial).

use hemopinn_models::metrics::{ClinicalMetrics, PressureSummary};
use hemopinn_models::solver::{Solution, Solver};
use hemopinn_models::units::pa_to_mmhg;
use serde::{Deserialize, Serialize};

use crate::TrainError;
use crate::problem::Problem;
use crate::problem::scaled_tree;

/// Largest accepted RMS difference between the network's and the re-solve's pressure at each
/// of [`RESOLVE_SITES`], mmHg.
pub const RESOLVE_TOLERANCE_MMHG: f64 = 1.0;

/// Where the pressures are compared.
pub const RESOLVE_SITES: [&str; 3] = ["aortic_root", "cuff", "radial"];

/// One site's comparison.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SiteAgreement {
    /// Site name.
    pub site: String,
    /// RMS of network - re-solve pressure over the cycle, mmHg.
    pub rms_mmhg: f64,
    /// Largest |network - re-solve| pressure, mmHg.
    pub max_mmhg: f64,
    /// The re-solve's pressures there.
    pub forward: PressureSummary,
}

/// The re-solve check of one trained network.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResolveCheck {
    /// Per site of [`RESOLVE_SITES`].
    pub sites: Vec<SiteAgreement>,
    /// The re-solve's cardiac output, L/min.
    pub co_l_min: f64,
    /// Network - re-solve cardiac output, L/min (the inflow is imposed in both: a check of
    /// the inlet condition).
    pub co_difference_l_min: f64,
    /// The re-solve's central SBP, mmHg.
    pub csbp_mmhg: f64,
    /// Network - re-solve central SBP, mmHg.
    pub csbp_difference_mmhg: f64,
    /// The largest per-site RMS, mmHg.
    pub worst_rms_mmhg: f64,
    /// Whether every site's RMS is within [`RESOLVE_TOLERANCE_MMHG`].
    pub passed: bool,
}

impl ResolveCheck {
    /// The per-site RMS differences as one line (`aortic_root 0.07, cuff 0.27, radial 0.30`).
    pub fn rms_by_site(&self) -> String {
        self.sites
            .iter()
            .map(|s| format!("{} {:.2}", s.site, s.rms_mmhg))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// Pressure over the cycle at each of [`RESOLVE_SITES`], from the re-solve and the network,
/// at the re-solve's sample times (for plots).
#[derive(Debug, Clone, PartialEq)]
pub struct ResolveTraces {
    /// Sample times within the cycle, s.
    pub times: Vec<f64>,
    /// Per site: name, re-solve pressure (Pa), network pressure (Pa).
    pub sites: Vec<(&'static str, Vec<f64>, Vec<f64>)>,
}

/// Re-solves the tree of `problem` at the multipliers of `x` and compares.
pub fn resolve(problem: &Problem, x: &[f64]) -> Result<(ResolveCheck, ResolveTraces), TrainError> {
    let lambdas = problem.lambdas(x);
    let tree = scaled_tree(&problem.tree, lambdas);
    let sol: Solution = Solver::new(&tree, crate::solver_settings::settings())?.run_periodic(&mut |_| true)?;
    let metrics = ClinicalMetrics::of(&tree, &sol);
    let clinical = problem.clinical(x);
    let n = sol.time_s.len();
    let mut sites = vec![];
    let mut traces = vec![];
    for name in RESOLVE_SITES {
        let site = tree.site(name)?;
        let forward = sol
            .trace_labelled(name)
            .expect("the solver records every site of its tree")
            .p_pa
            .clone();
        let net: Vec<f64> = problem
            .fields(x, &vec![site.vessel; n], &vec![site.xi; n], &sol.time_s)
            .iter()
            .map(|f| f[1])
            .collect();
        let rms = rms_difference_mmhg(&net, &forward);
        let max = worst_of(net.iter().zip(&forward).map(|(a, b)| pa_to_mmhg(a - b).abs()));
        sites.push(SiteAgreement {
            site: name.into(),
            rms_mmhg: rms,
            max_mmhg: max,
            forward: PressureSummary::of(&forward),
        });
        traces.push((name, forward, net));
    }
    let worst = worst_of(sites.iter().map(|s| s.rms_mmhg));
    Ok((
        ResolveCheck {
            sites,
            co_l_min: metrics.co_l_min,
            co_difference_l_min: clinical.co_l_min - metrics.co_l_min,
            csbp_mmhg: metrics.central.sbp_mmhg,
            csbp_difference_mmhg: clinical.central.sbp_mmhg - metrics.central.sbp_mmhg,
            worst_rms_mmhg: worst,
            passed: worst <= RESOLVE_TOLERANCE_MMHG,
        },
        ResolveTraces {
            times: sol.time_s.clone(),
            sites: traces,
        },
    ))
}

/// RMS of `a - b` over paired samples (pressures in Pa), mmHg.
pub fn rms_difference_mmhg(a_pa: &[f64], b_pa: &[f64]) -> f64 {
    let squares: f64 = a_pa.iter().zip(b_pa).map(|(a, b)| pa_to_mmhg(a - b).powi(2)).sum();
    (squares / a_pa.len() as f64).sqrt()
}

/// The largest value, NaN if any is NaN (a NaN difference is the worst of all).
fn worst_of(values: impl Iterator<Item = f64>) -> f64 {
    values.fold(0.0, |m, v| if m.is_nan() || v.is_nan() { f64::NAN } else { m.max(v) })
}
