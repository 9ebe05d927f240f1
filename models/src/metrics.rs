//! Clinical metrics of a periodic solution: CO, SV, central and peripheral SBP/DBP, MAP,
//! pulse pressure.

use serde::Serialize;

use crate::TreeError;
use crate::solver::{Solution, Trace};
use crate::tree::Tree;
use crate::units::{M3_PER_ML, m3s_to_lmin, pa_to_mmhg};

/// Systolic, diastolic and mean pressure of a waveform, mmHg.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct PressureSummary {
    /// Max over the cycle.
    pub sbp_mmhg: f64,
    /// Min over the cycle.
    pub dbp_mmhg: f64,
    /// Time mean.
    pub map_mmhg: f64,
    /// SBP - DBP.
    pub pp_mmhg: f64,
}

impl PressureSummary {
    /// From a pressure trace in Pa sampled uniformly over one period.
    pub fn of(p_pa: &[f64]) -> Self {
        let max = p_pa.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let min = p_pa.iter().cloned().fold(f64::INFINITY, f64::min);
        let mean = p_pa.iter().sum::<f64>() / p_pa.len() as f64;
        Self {
            sbp_mmhg: pa_to_mmhg(max),
            dbp_mmhg: pa_to_mmhg(min),
            map_mmhg: pa_to_mmhg(mean),
            pp_mmhg: pa_to_mmhg(max - min),
        }
    }
}

/// Headline haemodynamics of a solution.
#[derive(Debug, Clone, Serialize)]
pub struct ClinicalMetrics {
    /// Cardiac output, L/min.
    pub co_l_min: f64,
    /// Stroke volume, ml.
    pub sv_ml: f64,
    /// Heart rate, beats/min.
    pub hr_bpm: f64,
    /// Aortic root (central) pressure.
    pub central: PressureSummary,
    /// Cuff site pressure (tree site `cuff`), if the tree has one.
    pub cuff: Option<PressureSummary>,
    /// Pulse pressure amplification cuff PP / central PP.
    pub pp_amplification: Option<f64>,
}

impl ClinicalMetrics {
    /// Computes the metrics; the central pressure is at the inlet vessel's proximal end.
    pub fn of(tree: &Tree, sol: &Solution) -> Self {
        let root = sol
            .trace(tree.inlet_vessel, 0.0)
            .expect("inlet probe is always recorded");
        let n = root.q_m3_s.len() as f64;
        let q_mean = root.q_m3_s.iter().sum::<f64>() / n;
        let sv = q_mean * sol.period_s;
        let central = PressureSummary::of(&root.p_pa);
        let cuff = sol.trace_labelled("cuff").map(|t| PressureSummary::of(&t.p_pa));
        Self {
            co_l_min: m3s_to_lmin(q_mean),
            sv_ml: sv / M3_PER_ML,
            hr_bpm: 60.0 / sol.period_s,
            central,
            cuff,
            pp_amplification: cuff.map(|c| c.pp_mmhg / central.pp_mmhg),
        }
    }
}

/// Pressure summary at a named site of the tree.
pub fn site_pressure(tree: &Tree, sol: &Solution, site: &str) -> Result<PressureSummary, TreeError> {
    let s = tree.site(site)?;
    let trace: &Trace = sol.trace_labelled(&s.name).expect("sites are always recorded");
    Ok(PressureSummary::of(&trace.p_pa))
}
