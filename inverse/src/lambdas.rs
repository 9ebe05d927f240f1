//! The learned physics multipliers (lambda_u, lambda_RT, lambda_CT): their bounds and the
//! arctan map between a multiplier and its unbounded parameter theta, and the tree they make.

use hemopinn_models::Tree;
use hemopinn_models::tree::capped_resistances;
use serde::{Deserialize, Serialize};

/// Bounds of lambda_u (inlet flow multiplier on the prior stroke volume): 0.2-3x the prior.
pub const LAMBDA_U_BOUNDS: (f64, f64) = (0.2, 3.0);

/// Bounds of lambda_CT (paper: [0.4, 2.265]).
pub const LAMBDA_CT_BOUNDS: (f64, f64) = (0.4, 2.265);
/// Bounds of lambda_RT (paper: [0.2, 3.255]).
pub const LAMBDA_RT_BOUNDS: (f64, f64) = (0.2, 3.255);

/// theta with c + h (2/pi) atan(theta) = lambda.
pub fn theta_for(lambda: f64, (min, max): (f64, f64)) -> f64 {
    let (c, h) = (0.5 * (min + max), 0.5 * (max - min));
    ((lambda - c) / h * std::f64::consts::FRAC_PI_2).tan()
}

/// lambda = c + h (2/pi) atan(theta) in the bounds (min, max).
pub fn lambda_of(theta: f64, (min, max): (f64, f64)) -> f64 {
    let (c, h) = (0.5 * (min + max), 0.5 * (max - min));
    c + h * std::f64::consts::FRAC_2_PI * theta.atan()
}

/// Learned values at a parameter vector.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Lambdas {
    /// Inlet flow multiplier (SV / prior SV).
    pub u: f64,
    /// Terminal resistance multiplier (1 unless clinical).
    pub rt: f64,
    /// Terminal compliance multiplier (1 unless clinical).
    pub ct: f64,
}

/// `tree` with the inflow x lambda_u and the outlets x (lambda_RT, lambda_CT)
/// (R1 = min(R1, 0.9 R_T) as in the patient scaling).
pub fn scaled_tree(tree: &Tree, l: Lambdas) -> Tree {
    let mut t = tree.clone();
    t.inflow = t.inflow.scaled(l.u);
    for w in &mut t.windkessels {
        (w.r1_pa_s_m3, w.r2_pa_s_m3) = capped_resistances(w.r1_pa_s_m3, l.rt * w.total_resistance());
        w.c_m3_pa *= l.ct;
    }
    t
}
