//! What the tensor evaluators (the ONNX graph, the candle runtime) precompute from a model: the
//! per-vessel tables they gather by vessel index, the first layer with its rows grouped to match
//! their feature order, and the tube law's constant term.

use crate::model::{FrozenModel, Law};

/// The per-vessel tables, each `[V]` in network vessel order.
#[derive(Debug, Clone, PartialEq)]
pub struct GatherTables {
    /// Length L, m.
    pub length_m: Vec<f64>,
    /// Reference radius at x = 0, m.
    pub radius_proximal_m: Vec<f64>,
    /// r1 - r0 (the radius is r0 + (r1 - r0) xi), m.
    pub radius_slope_m: Vec<f64>,
    /// 1 / (rho PWV^2), 1/Pa.
    pub inverse_stiffness_per_pa: Vec<f64>,
    /// Velocity offset, m/s.
    pub u_offset_m_s: Vec<f64>,
    /// Velocity scale, m/s.
    pub u_scale_m_s: Vec<f64>,
    /// Vessel embedding e_v.
    pub embedding: Vec<f64>,
}

impl FrozenModel {
    /// The per-vessel tables of a tensor evaluator.
    pub fn gather_tables(&self) -> GatherTables {
        let col = |f: &dyn Fn(&crate::model::VesselTable) -> f64| self.vessels.iter().map(f).collect::<Vec<f64>>();
        GatherTables {
            length_m: col(&|v| v.length_m),
            radius_proximal_m: col(&|v| v.radius_proximal_m),
            radius_slope_m: col(&|v| v.radius_distal_m - v.radius_proximal_m),
            inverse_stiffness_per_pa: col(&|v| 1.0 / (self.density_kg_m3 * v.pwv_m_s * v.pwv_m_s)),
            u_offset_m_s: col(&|v| v.u_offset_m_s),
            u_scale_m_s: col(&|v| v.u_scale_m_s),
            embedding: self.embedding.clone(),
        }
    }

    /// Layer `layer`'s weights (row-major, `inputs x outputs`) for features ordered
    /// `[cos(k w t) (k = 1..M), sin(k w t) (k = 1..M), xi, e_v]`: the first layer's rows are
    /// regrouped from the file's interleaved order `cos1, sin1, cos2, sin2, ..., xi, e_v`; the
    /// other layers are unchanged.
    pub fn grouped_weights(&self, layer: usize) -> Vec<f64> {
        let d = &self.layers[layer];
        if layer > 0 {
            return d.weight.clone();
        }
        let m = self.harmonics;
        (0..m)
            .map(|k| 2 * k)
            .chain((0..m).map(|k| 2 * k + 1))
            .chain([2 * m, 2 * m + 1])
            .flat_map(|r| d.weight[r * d.outputs..(r + 1) * d.outputs].iter().copied())
            .collect()
    }
}

impl Law {
    /// atan((P_ref - P_m) / P_w): the constant of g(P) = a (P - P_ref) + b P_w (atan((P - P_m)
    /// / P_w) - atan((P_ref - P_m) / P_w)).
    pub fn atan_ref(&self) -> f64 {
        ((self.p_ref_pa - self.p_m_pa) / self.p_w_pa).atan()
    }
}
