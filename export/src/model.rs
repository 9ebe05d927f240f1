//! The frozen per-patient model: network weights, vessel embedding, learned lambdas and the
//! per-vessel tables that turn the network's (u_hat, p_hat) into u, P, A, Q. Its checks are
//! [`FrozenModel::validate`], its files in [`crate::weights`] (and `onnx`), its plain-Rust
//! evaluation in `evaluate` (feature `evaluate`).

use serde::{Deserialize, Serialize};

/// One dense layer: `z = a W + b` with W of shape (inputs, outputs), row-major.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Dense {
    /// Input width.
    pub inputs: usize,
    /// Output width.
    pub outputs: usize,
    /// Weights, `inputs x outputs`, row-major.
    pub weight: Vec<f64>,
    /// Biases, `outputs`.
    pub bias: Vec<f64>,
}

/// Per-vessel constants.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VesselTable {
    /// Id in the tree file.
    pub id: u32,
    /// Anatomical name.
    pub name: String,
    /// Length L, m.
    pub length_m: f64,
    /// Reference radius at x = 0 (at the law's reference pressure), m.
    pub radius_proximal_m: f64,
    /// Reference radius at x = L, m.
    pub radius_distal_m: f64,
    /// Pulse wave velocity at the reference pressure, m/s.
    pub pwv_m_s: f64,
    /// Velocity offset: u = u_offset + u_scale u_hat (lambda_u included), m/s.
    pub u_offset_m_s: f64,
    /// Velocity scale, m/s.
    pub u_scale_m_s: f64,
}

/// Reymond 2009 tube-law constants (SPEC section 2).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Law {
    /// Pressure-independent compliance fraction a.
    pub a: f64,
    /// Peak compliance fraction b.
    pub b: f64,
    /// Pressure of maximal compliance P_m, Pa.
    pub p_m_pa: f64,
    /// Width P_w, Pa.
    pub p_w_pa: f64,
    /// Reference pressure P_ref, Pa.
    pub p_ref_pa: f64,
}

/// The learned multipliers.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Multipliers {
    /// Inlet flow (SV / prior SV).
    pub u: f64,
    /// Terminal resistances.
    pub rt: f64,
    /// Terminal compliances.
    pub ct: f64,
}

/// A frozen per-patient model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrozenModel {
    /// Tree id (e.g. `reymond8@default`).
    pub tree_id: String,
    /// Patient id.
    pub patient_id: String,
    /// Fourier harmonics M of the time features.
    pub harmonics: usize,
    /// Cardiac period T, s.
    pub period_s: f64,
    /// Dense layers, input first; tanh after every layer but the last.
    pub layers: Vec<Dense>,
    /// Vessel embedding e_v.
    pub embedding: Vec<f64>,
    /// Per-vessel tables, in network vessel order.
    pub vessels: Vec<VesselTable>,
    /// Pressure offset: P = p_offset + p_scale p_hat, Pa.
    pub p_offset_pa: f64,
    /// Pressure scale, Pa.
    pub p_scale_pa: f64,
    /// Blood density, kg/m^3.
    pub density_kg_m3: f64,
    /// Tube law.
    pub law: Law,
    /// Learned multipliers.
    pub lambdas: Multipliers,
    /// Named sites: name -> (vessel index, xi) (`aortic_root`, `cuff`, `radial` for reymond8).
    pub sites: std::collections::BTreeMap<String, (usize, f64)>,
    /// Training summary (free-form JSON, carried into the files' metadata).
    pub summary: serde_json::Value,
    /// The model card (estimates with intervals, cuff fit, checks); absent in files of
    /// schema 1.1 and earlier, and for models not made by a training run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub card: Option<crate::Card>,
}

impl FrozenModel {
    /// Inputs of the first layer: `[cos(k w t), sin(k w t)] (k = 1..M), xi, e_v` (saturating:
    /// a file's absurd `harmonics` fails validation instead of overflowing).
    pub fn inputs(&self) -> usize {
        self.harmonics.saturating_mul(2).saturating_add(2)
    }
}
