//! The frozen per-patient model: network weights, vessel embedding, learned lambdas and the
//! per-vessel tables that turn the network's (u_hat, p_hat) into u, P, A, Q; and its plain-Rust
//! f64 evaluation, the reference every exported format is checked against.

use serde::{Deserialize, Serialize};

use crate::ExportError;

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
}

/// u (m/s), P (Pa), A (m^2), Q (m^3/s) at one point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fields {
    /// Velocity.
    pub u: f64,
    /// Pressure.
    pub p: f64,
    /// Area.
    pub a: f64,
    /// Flow.
    pub q: f64,
}

impl FrozenModel {
    /// Inputs of the first layer: `[cos(k w t), sin(k w t)] (k = 1..M), xi, e_v`.
    pub fn inputs(&self) -> usize {
        2 * self.harmonics + 2
    }

    /// Checks shapes, finiteness and physical ranges.
    pub fn validate(&self) -> Result<(), ExportError> {
        let bad = |what: String| Err(ExportError::Invalid(what));
        let nv = self.vessels.len();
        if nv == 0 || self.embedding.len() != nv {
            return bad(format!(
                "embedding has {} entries for {nv} vessels",
                self.embedding.len()
            ));
        }
        if self.layers.is_empty() || self.layers[0].inputs != self.inputs() {
            return bad(format!("the first layer must take {} inputs", self.inputs()));
        }
        for (i, l) in self.layers.iter().enumerate() {
            if l.weight.len() != l.inputs * l.outputs || l.bias.len() != l.outputs {
                return bad(format!(
                    "layer {i}: weight/bias sizes do not match {}x{}",
                    l.inputs, l.outputs
                ));
            }
            if i > 0 && l.inputs != self.layers[i - 1].outputs {
                return bad(format!(
                    "layer {i}: {} inputs after {} outputs",
                    l.inputs,
                    self.layers[i - 1].outputs
                ));
            }
            if l.weight.iter().chain(&l.bias).any(|v| !v.is_finite()) {
                return bad(format!("layer {i}: weights contain NaN or Inf"));
            }
        }
        if self.layers.last().map(|l| l.outputs) != Some(2) {
            return bad("the last layer must have 2 outputs (u_hat, p_hat)".into());
        }
        for (name, &(v, xi)) in &self.sites {
            if v >= nv || !(0.0..=1.0).contains(&xi) {
                return bad(format!("site '{name}': vessel {v} / xi {xi} out of range"));
            }
        }
        if self.embedding.iter().any(|v| !v.is_finite()) {
            return bad("the embedding contains NaN or Inf".into());
        }
        for v in &self.vessels {
            let pos = [v.length_m, v.radius_proximal_m, v.radius_distal_m, v.pwv_m_s];
            if pos.iter().any(|x| !(x.is_finite() && *x > 0.0))
                || !(v.u_offset_m_s.is_finite() && v.u_scale_m_s.is_finite())
            {
                return bad(format!(
                    "vessel {} ({}): non-positive or non-finite table entry",
                    v.id, v.name
                ));
            }
        }
        let scalars = [
            self.period_s,
            self.p_scale_pa,
            self.density_kg_m3,
            self.law.p_w_pa,
            self.lambdas.u,
            self.lambdas.rt,
            self.lambdas.ct,
        ];
        if scalars.iter().any(|x| !(x.is_finite() && *x > 0.0)) || !self.p_offset_pa.is_finite() {
            return bad("period, scales, density, law width and lambdas must be finite and positive".into());
        }
        Ok(())
    }

    /// Reference area at (vessel, x), m^2 (radius linear in x).
    pub fn reference_area(&self, vessel: usize, x_m: f64) -> f64 {
        let v = &self.vessels[vessel];
        let r = v.radius_proximal_m + (v.radius_distal_m - v.radius_proximal_m) * x_m / v.length_m;
        std::f64::consts::PI * r * r
    }

    /// Area from pressure by the closed-form Reymond law, m^2.
    pub fn area(&self, vessel: usize, x_m: f64, p_pa: f64) -> f64 {
        let c = &self.law;
        let g = c.a * (p_pa - c.p_ref_pa)
            + c.b * c.p_w_pa * (((p_pa - c.p_m_pa) / c.p_w_pa).atan() - ((c.p_ref_pa - c.p_m_pa) / c.p_w_pa).atan());
        let pwv = self.vessels[vessel].pwv_m_s;
        self.reference_area(vessel, x_m) * (1.0 + g / (self.density_kg_m3 * pwv * pwv))
    }

    /// Raw network outputs (u_hat, p_hat) at (vessel, xi, t).
    pub fn network(&self, vessel: usize, xi: f64, t_s: f64) -> [f64; 2] {
        let w = 2.0 * std::f64::consts::PI / self.period_s;
        let mut a = Vec::with_capacity(self.inputs());
        for k in 1..=self.harmonics {
            let (s, c) = (k as f64 * w * t_s).sin_cos();
            a.push(c);
            a.push(s);
        }
        a.push(xi);
        a.push(self.embedding[vessel]);
        let last = self.layers.len() - 1;
        for (l, d) in self.layers.iter().enumerate() {
            let mut z = d.bias.clone();
            for (i, ai) in a.iter().enumerate() {
                let row = &d.weight[i * d.outputs..(i + 1) * d.outputs];
                for (zj, wij) in z.iter_mut().zip(row) {
                    *zj += ai * wij;
                }
            }
            a = if l == last {
                z
            } else {
                z.into_iter().map(f64::tanh).collect()
            };
        }
        [a[0], a[1]]
    }

    /// u, P, A, Q at (vessel, x in metres, t in seconds). Errors name an out-of-range input.
    pub fn evaluate(&self, vessel: usize, x_m: f64, t_s: f64) -> Result<Fields, ExportError> {
        let Some(v) = self.vessels.get(vessel) else {
            return Err(ExportError::Input(format!(
                "vessel index {vessel} out of range (the model has {} vessels)",
                self.vessels.len()
            )));
        };
        if !(x_m.is_finite() && (0.0..=v.length_m).contains(&x_m)) {
            return Err(ExportError::Input(format!(
                "x = {x_m} m outside [0, {}] m of vessel {} ({})",
                v.length_m, v.id, v.name
            )));
        }
        if !t_s.is_finite() {
            return Err(ExportError::Input(format!("t = {t_s} s is not finite")));
        }
        let [uh, ph] = self.network(vessel, x_m / v.length_m, t_s);
        let u = v.u_offset_m_s + v.u_scale_m_s * uh;
        let p = self.p_offset_pa + self.p_scale_pa * ph;
        let a = self.area(vessel, x_m, p);
        Ok(Fields { u, p, a, q: u * a })
    }
}

#[cfg(test)]
mod tests {
    use crate::testing::model;

    #[test]
    fn evaluation_is_periodic_and_inputs_are_checked() {
        let m = model();
        let a = m.evaluate(1, 0.03, 0.2).unwrap();
        let b = m.evaluate(1, 0.03, 0.2 + m.period_s).unwrap();
        assert!((a.p - b.p).abs() < 1e-9 * a.p.abs() && (a.u - b.u).abs() < 1e-9);
        assert!((a.q - a.u * a.a).abs() < 1e-18);
        // At the reference pressure the area is the reference area.
        let p_ref = m.law.p_ref_pa;
        assert!((m.area(2, 0.0, p_ref) - m.reference_area(2, 0.0)).abs() < 1e-18);
        assert!(
            m.evaluate(3, 0.0, 0.0)
                .unwrap_err()
                .to_string()
                .contains("vessel index 3")
        );
        assert!(
            m.evaluate(0, 0.06, 0.0)
                .unwrap_err()
                .to_string()
                .contains("outside [0, 0.05]")
        );
        assert!(m.evaluate(0, 0.01, f64::NAN).is_err());
    }
}
