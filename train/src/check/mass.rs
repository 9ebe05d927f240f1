//! Mass conservation of a trained field, checked on a dense grid: in a periodic 1-D solution
//! the cycle-mean flow is the same everywhere along a vessel, the vessels' mean flows balance
//! at every junction, an outlet's mean flow is its mean pressure drop over its total
//! resistance (a periodic RCR Windkessel stores nothing over a cycle), and everything that
//! enters at the root leaves through the outlets. None of these is a loss term of its own, so
//! a field that bends the equations everywhere alike (and passes the held-out
//! [`super::FitCheck`]) shows here.

use hemopinn_models::units::m3s_to_mls;
use serde::{Deserialize, Serialize};

use crate::problem::Problem;

/// Largest accepted mass defect: relative change of the mean flow along a vessel, relative
/// imbalance at a junction or an outlet, or of the total outflow against the inflow.
pub const MASS_TOLERANCE: f64 = 0.005;

/// Positions along each vessel at which the mean flow is taken.
pub const MASS_POSITIONS: usize = 33;

/// Times per cycle over which the flow is averaged (the fields are periodic, so the uniform
/// mean is the spectrally accurate cycle mean).
pub const MASS_TIMES: usize = 512;

/// Mean flow along one vessel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VesselFlow {
    /// Vessel id.
    pub vessel_id: u32,
    /// Cycle-mean flow at the proximal end, ml/s.
    pub proximal_ml_s: f64,
    /// Cycle-mean flow at the distal end, ml/s.
    pub distal_ml_s: f64,
    /// (max - min) of the mean flow over [`MASS_POSITIONS`] positions, over its mean.
    pub defect: f64,
}

/// Mean-flow balance at a junction or at the outlets of a node.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Balance {
    /// Index of the node in the tree's node list.
    pub node: usize,
    /// What arrives (incoming vessels' distal mean flows), ml/s.
    pub in_ml_s: f64,
    /// What leaves: outgoing vessels' proximal mean flows (a junction), or the outlets'
    /// (mean P - P_venous) / R_T (an outlet node), ml/s.
    pub out_ml_s: f64,
    /// |in - out| / in.
    pub defect: f64,
}

/// The mass check of one trained field.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MassCheck {
    /// Along every vessel.
    pub vessels: Vec<VesselFlow>,
    /// At every junction without outlets.
    pub junctions: Vec<Balance>,
    /// At every node with outlets.
    pub outlets: Vec<Balance>,
    /// Mean flow into the root, ml/s.
    pub inflow_ml_s: f64,
    /// Total outflow of the outlets, sum of (mean P - P_venous) / R_T, ml/s.
    pub outflow_ml_s: f64,
    /// |outflow - inflow| / inflow.
    pub total_defect: f64,
    /// The largest defect of all the above.
    pub worst: f64,
    /// Where the largest defect is (`vessel 7`, `junction 3`, `outlets at node 5`, `total`).
    pub worst_at: String,
    /// Whether `worst` is within [`MASS_TOLERANCE`].
    pub passed: bool,
}

/// Cycle-mean flow (m^3/s) and pressure (Pa) at points of one vessel.
fn means(problem: &Problem, x: &[f64], v: usize, xis: &[f64]) -> Vec<(f64, f64)> {
    let period = problem.tree.inflow.period_s();
    let times: Vec<f64> = (0..MASS_TIMES).map(|k| k as f64 * period / MASS_TIMES as f64).collect();
    let n = xis.len() * MASS_TIMES;
    let mut xi = Vec::with_capacity(n);
    let mut t = Vec::with_capacity(n);
    for &s in xis {
        xi.extend(std::iter::repeat_n(s, MASS_TIMES));
        t.extend_from_slice(&times);
    }
    let fields = problem.fields(x, &vec![v; n], &xi, &t);
    fields
        .chunks(MASS_TIMES)
        .map(|c| {
            let m = MASS_TIMES as f64;
            (
                c.iter().map(|f| f[3]).sum::<f64>() / m,
                c.iter().map(|f| f[1]).sum::<f64>() / m,
            )
        })
        .collect()
}

impl MassCheck {
    /// Checks the field of `problem` at `x`.
    pub fn of(problem: &Problem, x: &[f64]) -> Self {
        let tree = &problem.tree;
        let lambdas = problem.lambdas(x);
        let xis: Vec<f64> = (0..MASS_POSITIONS)
            .map(|i| i as f64 / (MASS_POSITIONS - 1) as f64)
            .collect();
        // Per vessel: mean flow and pressure at every position (first = proximal, last = distal).
        let per_vessel: Vec<Vec<(f64, f64)>> = (0..tree.vessels.len()).map(|v| means(problem, x, v, &xis)).collect();
        let vessels = per_vessel
            .iter()
            .enumerate()
            .map(|(v, m)| {
                let q: Vec<f64> = m.iter().map(|p| p.0).collect();
                let (lo, hi) = q
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &q| (a.min(q), b.max(q)));
                let mean = q.iter().sum::<f64>() / q.len() as f64;
                VesselFlow {
                    vessel_id: tree.vessels[v].id,
                    proximal_ml_s: m3s_to_mls(q[0]),
                    distal_ml_s: m3s_to_mls(q[q.len() - 1]),
                    defect: (hi - lo) / mean.abs(),
                }
            })
            .collect::<Vec<_>>();
        let distal = |v: usize| per_vessel[v][MASS_POSITIONS - 1];
        let proximal = |v: usize| per_vessel[v][0];
        let (mut junctions, mut outlets) = (vec![], vec![]);
        let mut outflow = 0.0;
        for (k, node) in tree.nodes().iter().enumerate() {
            if node.incoming.is_empty() {
                continue; // the root: the total below
            }
            let q_in: f64 = node.incoming.iter().map(|&v| distal(v).0).sum();
            let q_on: f64 = node.outgoing.iter().map(|&v| proximal(v).0).sum();
            if node.windkessels.is_empty() {
                junctions.push(balance(k, q_in, q_on));
                continue;
            }
            // The node's pressure: the first incoming vessel's distal end (junction pressure
            // continuity is a loss term of its own).
            let p_mean = distal(node.incoming[0]).1;
            let q_wk: f64 = node
                .windkessels
                .iter()
                .map(|&w| (p_mean - tree.venous_pressure_pa) / (lambdas.rt * tree.windkessels[w].total_resistance()))
                .sum();
            outflow += q_wk;
            outlets.push(balance(k, q_in - q_on, q_wk));
        }
        let inflow = proximal(tree.inlet_vessel).0;
        let total_defect = ((outflow - inflow) / inflow).abs();
        let mut worst = (total_defect, "total".to_string());
        let candidates = vessels
            .iter()
            .map(|f| (f.defect, format!("vessel {}", f.vessel_id)))
            .chain(junctions.iter().map(|b| (b.defect, format!("junction {}", b.node))))
            .chain(
                outlets
                    .iter()
                    .map(|b| (b.defect, format!("outlets at node {}", b.node))),
            );
        for c in candidates {
            // A NaN defect is the worst of all.
            if c.0.is_nan() || c.0 > worst.0 {
                worst = c;
            }
        }
        Self {
            vessels,
            junctions,
            outlets,
            inflow_ml_s: m3s_to_mls(inflow),
            outflow_ml_s: m3s_to_mls(outflow),
            total_defect,
            passed: worst.0 <= MASS_TOLERANCE,
            worst: worst.0,
            worst_at: worst.1,
        }
    }
}

fn balance(node: usize, q_in: f64, q_out: f64) -> Balance {
    Balance {
        node,
        in_ml_s: m3s_to_mls(q_in),
        out_ml_s: m3s_to_mls(q_out),
        defect: ((q_in - q_out) / q_in).abs(),
    }
}
