//! The fixed output scales and normalisations of a problem, from the tree's prior (steady)
//! state and the cuff reading.

use hemopinn_models::Tree;
use hemopinn_models::clinic::one_third_rule_map_mmhg;
use hemopinn_models::inflow::Inflow;
use hemopinn_models::steady::steady_state;
use hemopinn_models::units::mmhg_to_pa;
use serde::{Deserialize, Serialize};

/// Fixed output scales and normalisations.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scales {
    /// Pressure offset (MAP), Pa.
    pub p_offset_pa: f64,
    /// Pressure scale (PP / 2), Pa.
    pub p_scale_pa: f64,
    /// Velocity offset per vessel (prior mean velocity), m/s.
    pub u_offset_m_s: Vec<f64>,
    /// Velocity scale per vessel (prior pulsatile amplitude), m/s.
    pub u_scale_m_s: Vec<f64>,
    /// Prior mean inflow, m^3/s.
    pub q_mean_m3_s: f64,
    /// Prior pulsatile amplitude of the inflow (peak - mean), m^3/s.
    pub q_pulse_m3_s: f64,
    /// Prior mean flow of each vessel, m^3/s.
    pub vessel_mean_m3_s: Vec<f64>,
    /// Prior mean flow into each Windkessel, m^3/s.
    pub outlet_mean_m3_s: Vec<f64>,
}

/// The prior scales of `tree` (inflow = the template at lambda_u = 1) for a cuff reading.
pub(super) fn prior_scales(tree: &Tree, sbp_mmhg: f64, dbp_mmhg: f64) -> Scales {
    let inflow: &Inflow = &tree.inflow;
    let q_mean = inflow.mean_m3_s();
    let q_peak = (0..512)
        .map(|k| inflow.at(k as f64 * inflow.period_s() / 512.0))
        .fold(f64::MIN, f64::max);
    let pulsatility = (q_peak - q_mean) / q_mean;
    let (p_node, q_vessel) = steady_state(tree, q_mean);
    let (u_offset, u_scale): (Vec<f64>, Vec<f64>) = tree
        .vessels
        .iter()
        .enumerate()
        .map(|(i, v)| {
            let u = q_vessel[i] / v.area_at(0.5 * v.length_m);
            (u, u * pulsatility)
        })
        .unzip();
    let outlet_mean = tree
        .windkessels
        .iter()
        .map(|w| (p_node[tree.distal_node(w.vessel)] - tree.venous_pressure_pa) / w.total_resistance())
        .collect();
    let map = one_third_rule_map_mmhg(sbp_mmhg, dbp_mmhg);
    Scales {
        p_offset_pa: mmhg_to_pa(map),
        p_scale_pa: mmhg_to_pa(0.5 * (sbp_mmhg - dbp_mmhg)),
        u_offset_m_s: u_offset,
        u_scale_m_s: u_scale,
        q_mean_m3_s: q_mean,
        q_pulse_m3_s: q_peak - q_mean,
        vessel_mean_m3_s: q_vessel.clone(),
        outlet_mean_m3_s: outlet_mean,
    }
}
