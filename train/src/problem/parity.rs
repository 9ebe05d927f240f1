//! Parity cases: one problem at one parameter vector, written to a safetensors file with
//! everything an independent implementation needs to rebuild the loss from `docs/pinn.md` (the points
//! of every block, the tree tables, the scales, the junction plan) and the values this crate
//! computed there (fields, loss terms, loss, gradient). The PyTorch reference
//! (`python_ref/`) reads it and recomputes all of them with torch autograd.
//!
//! Tensors are little-endian F64 except `points.vessel` (I64). The metadata key `case` holds
//! a JSON object with the scalars and the plan; `format` is `hemopinn-parity-case` and
//! `schema_version` is [`PARITY_SCHEMA`].

use std::collections::HashMap;

use rand::{Rng, SeedableRng};
use safetensors::tensor::{Dtype, TensorView};
use serde_json::json;

use hemopinn_models::patient::Patient;

use super::{Mode, Problem, Settings, Terms, pwv};
use crate::TrainError;

/// Schema version of parity-case files (`major.minor`).
pub const PARITY_SCHEMA: &str = "1.1";

/// `x` with every entry moved by `sigma` times a uniform draw in [-1, 1) (seeded): a
/// "random weights" point away from the Xavier initialisation.
pub fn perturbed(x: &[f64], sigma: f64, seed: u64) -> Vec<f64> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x9a71_7e55);
    x.iter()
        .map(|&v| v + sigma * (2.0 * rng.random::<f64>() - 1.0))
        .collect()
}

/// The problem of `patient` (its `for_patient` tree) and its parity case at the initial point
/// moved by `perturb` (see [`perturbed`], seeded with `settings.seed`).
pub fn case_for(
    patient: &Patient,
    mode: Mode,
    settings: Settings,
    perturb: f64,
) -> Result<(Problem, Vec<u8>), TrainError> {
    if !(perturb.is_finite() && perturb >= 0.0) {
        return Err(TrainError::setting("perturb", perturb, "must be finite and >= 0"));
    }
    let (problem, _) = Problem::for_patient(patient, mode, settings)?;
    let x = perturbed(&problem.initial(), perturb, settings.seed);
    let bytes = problem.parity_case(&x)?;
    Ok((problem, bytes))
}

impl Problem {
    /// Evaluates the problem at `x` and packs the case (inputs and results) as safetensors.
    pub fn parity_case(&self, x: &[f64]) -> Result<Vec<u8>, TrainError> {
        if x.len() != self.parameters() {
            return Err(TrainError::Parameters {
                item: "parity case".into(),
                expected: self.parameters(),
                found: x.len(),
            });
        }
        let eval = self.evaluate(x);
        if !eval.loss.is_finite() {
            return Err(TrainError::NonFinite {
                item: "parity case".into(),
                loss: eval.loss,
                hint: ": choose a smaller perturbation".into(),
            });
        }
        let pts = &self.batch.points;
        let fields = self.fields(x, &pts.vessel, &pts.xi, &pts.t);
        let tree = &self.tree;
        let nb = self.settings.boundary_times;
        let period = tree.inflow.period_s();
        let tb = super::design::boundary_times(period, nb);
        let template: Vec<f64> = tb.iter().map(|&t| tree.inflow.at(t)).collect();
        let s = &self.scales;
        let mut f64s: Vec<(&str, Vec<usize>, Vec<f64>)> = vec![
            ("x", vec![x.len()], x.to_vec()),
            ("points.xi", vec![pts.xi.len()], pts.xi.clone()),
            ("points.t_s", vec![pts.t.len()], pts.t.clone()),
            ("inlet.template_m3_s", vec![nb], template),
            (
                "rust.fields",
                vec![fields.len(), 4],
                fields.iter().flatten().copied().collect(),
            ),
            ("rust.terms", vec![7], eval.terms.into_array().to_vec()),
            ("rust.loss", vec![1], vec![eval.loss]),
            ("rust.gradient", vec![eval.gradient.len()], eval.gradient.clone()),
            (
                "vessel.u_offset_m_s",
                vec![s.u_offset_m_s.len()],
                s.u_offset_m_s.clone(),
            ),
            ("vessel.u_scale_m_s", vec![s.u_scale_m_s.len()], s.u_scale_m_s.clone()),
            (
                "vessel.mean_flow_m3_s",
                vec![s.vessel_mean_m3_s.len()],
                s.vessel_mean_m3_s.clone(),
            ),
            (
                "windkessel.mean_flow_m3_s",
                vec![s.outlet_mean_m3_s.len()],
                s.outlet_mean_m3_s.clone(),
            ),
        ];
        let nv = tree.vessels.len();
        let vessel_col = |f: &dyn Fn(usize) -> f64| (0..nv).map(f).collect::<Vec<f64>>();
        f64s.push(("vessel.length_m", vec![nv], vessel_col(&|v| tree.vessels[v].length_m)));
        f64s.push((
            "vessel.radius_proximal_m",
            vec![nv],
            vessel_col(&|v| tree.vessels[v].radius_proximal_m),
        ));
        f64s.push((
            "vessel.radius_distal_m",
            vec![nv],
            vessel_col(&|v| tree.vessels[v].radius_distal_m),
        ));
        f64s.push(("vessel.pwv_m_s", vec![nv], vessel_col(&|v| pwv(tree, v))));
        let nw = tree.windkessels.len();
        let wk = |f: &dyn Fn(&hemopinn_models::tree::Windkessel) -> f64| tree.windkessels.iter().map(f).collect();
        f64s.push(("windkessel.r1_pa_s_m3", vec![nw], wk(&|w| w.r1_pa_s_m3)));
        f64s.push(("windkessel.r2_pa_s_m3", vec![nw], wk(&|w| w.r2_pa_s_m3)));
        f64s.push(("windkessel.c_m3_pa", vec![nw], wk(&|w| w.c_m3_pa)));
        // A constant-C outlet as f = 0 (its factor is then exactly 1).
        let st = |w: &hemopinn_models::tree::Windkessel| {
            w.stiffening.map_or((0.0, self.law.p_ref_pa), |s| {
                (s.arterial_fraction, s.reference_pressure_pa)
            })
        };
        f64s.push(("windkessel.arterial_fraction", vec![nw], wk(&|w| st(w).0)));
        f64s.push(("windkessel.reference_pressure_pa", vec![nw], wk(&|w| st(w).1)));
        // Each outlet's wave correction and its rate at the boundary times (zero without one),
        // before lambda_u.
        let waves = super::design::wave_columns(tree, &tb);
        let wave_rows = |k: usize| -> Vec<f64> {
            waves
                .iter()
                .flat_map(|w| w.as_ref().map_or(vec![0.0; nb], |cols| cols[k].clone()))
                .collect()
        };
        f64s.push(("windkessel.wave_pa", vec![nw, nb], wave_rows(0)));
        f64s.push(("windkessel.wave_rate_pa_s", vec![nw, nb], wave_rows(1)));
        let bytes_of = |v: &[f64]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
        let mut owned: Vec<(String, Dtype, Vec<usize>, Vec<u8>)> = f64s
            .into_iter()
            .map(|(n, shape, v)| (n.to_string(), Dtype::F64, shape, bytes_of(&v)))
            .collect();
        owned.push((
            "points.vessel".into(),
            Dtype::I64,
            vec![pts.vessel.len()],
            pts.vessel.iter().flat_map(|&v| (v as i64).to_le_bytes()).collect(),
        ));
        let views = owned
            .iter()
            .map(|(n, d, shape, b)| Ok((n.clone(), TensorView::new(*d, shape.clone(), b)?)))
            .collect::<Result<Vec<_>, safetensors::SafeTensorError>>()?;
        let mut meta = HashMap::new();
        meta.insert("format".to_string(), "hemopinn-parity-case".to_string());
        meta.insert("schema_version".to_string(), PARITY_SCHEMA.to_string());
        meta.insert("case".to_string(), self.case_json().to_string());
        let bytes = safetensors::serialize(views, Some(meta))?;
        // Sorted header keys: the same case always gives the same bytes.
        Ok(hemopinn_export::weights::canonical_header(&bytes))
    }

    /// The scalars and the plan of the loss, as JSON.
    fn case_json(&self) -> serde_json::Value {
        let tree = &self.tree;
        let s = &self.scales;
        let b = &self.batch;
        let law = self.law;
        let w = self.settings.weights;
        let nodes: Vec<_> = self
            .nodes
            .iter()
            .map(|n| {
                json!({
                    "incoming": n.incoming,
                    "outgoing": n.outgoing,
                    "outlets": n.outlets.iter().map(|o| json!({
                        "windkessel": o.windkessel,
                        "fourier_offset": o.fourier,
                    })).collect::<Vec<_>>(),
                })
            })
            .collect();
        let physical: Vec<_> = self
            .physical
            .iter()
            .map(|p| {
                let name = match p {
                    super::Physical::LambdaU => "lambda_u",
                    super::Physical::LambdaRt => "lambda_rt",
                    super::Physical::LambdaCt => "lambda_ct",
                };
                json!({"name": name, "bounds": [p.bounds().0, p.bounds().1]})
            })
            .collect();
        json!({
            "patient_id": self.patient_id,
            "tree_id": tree.id,
            "mode": match self.mode {
                Mode::Forward => "forward",
                Mode::Validation => "validation",
                Mode::Clinical => "clinical",
            },
            "precision": self.settings.precision.to_string(),
            "shape": {
                "harmonics": self.shape.harmonics,
                "layers": self.shape.layers,
                "width": self.shape.width,
                "vessels": self.shape.vessels,
            },
            "network_parameters": self.shape.parameters(),
            "blocks": {
                "interior": b.n_interior,
                "boundary_times": self.settings.boundary_times,
                "stations": b.stations,
                "cuff_start": b.cuff_start,
                "cuff": b.n_cuff,
            },
            "outlet_harmonics": self.settings.outlet_harmonics,
            "period_s": tree.inflow.period_s(),
            "stroke_volume_m3": tree.inflow.stroke_volume_m3(),
            "sites": tree.sites.iter().map(|s| (s.name.clone(), json!([s.vessel, s.xi]))).collect::<serde_json::Map<_, _>>(),
            "density_kg_m3": tree.blood.density_kg_m3,
            "alpha": tree.profile.alpha,
            "friction_m2_s": tree.profile.friction_m2_s(&tree.blood),
            "law": {"a": law.a, "b": law.b, "p_m_pa": law.p_m_pa, "p_w_pa": law.p_w_pa, "p_ref_pa": law.p_ref_pa},
            "venous_pressure_pa": tree.venous_pressure_pa,
            "p_offset_pa": s.p_offset_pa,
            "p_scale_pa": s.p_scale_pa,
            "q_mean_m3_s": s.q_mean_m3_s,
            "q_pulse_m3_s": s.q_pulse_m3_s,
            "cuff_mmhg": [self.cuff_mmhg.0, self.cuff_mmhg.1],
            "pa_per_mmhg": hemopinn_models::units::PA_PER_MMHG,
            "inlet_vessel": self.inlet_vessel,
            "forward_lambda_u": self.forward_lambda_u,
            "physical": physical,
            "nodes": nodes,
            "weights": w.into_array(),
            "terms": Terms::<f64>::NAMES,
            "length_scale_m": crate::physics::L0_M,
            "velocity_scale_m_s": crate::physics::U0_M_S,
            "r1_cap_fraction": super::R1_CAP_FRACTION,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use safetensors::SafeTensors;

    #[test]
    fn a_case_holds_the_batch_and_the_evaluation() {
        let settings = Settings {
            interior_points: 16,
            boundary_times: 8,
            cuff_times: 8,
            outlet_harmonics: 2,
            ..Settings::default()
        };
        let (p, _) = Problem::for_patient(&Patient::default_patient(), Mode::Clinical, settings).unwrap();
        let x = perturbed(&p.initial(), 0.05, 3);
        let bytes = p.parity_case(&x).unwrap();
        let st = SafeTensors::deserialize(&bytes).unwrap();
        let n = p.points();
        assert_eq!(st.tensor("points.vessel").unwrap().shape(), &[n]);
        assert_eq!(st.tensor("rust.fields").unwrap().shape(), &[n, 4]);
        let g = st.tensor("rust.gradient").unwrap();
        assert_eq!(g.shape(), &[p.parameters()]);
        let loss = f64::from_le_bytes(st.tensor("rust.loss").unwrap().data()[..8].try_into().unwrap());
        assert_eq!(loss, p.evaluate(&x).loss);
        assert!(p.parity_case(&x[1..]).is_err());
    }

    #[test]
    fn perturbation_is_seeded_and_bounded() {
        let x = vec![0.0; 100];
        let a = perturbed(&x, 0.1, 1);
        assert_eq!(a, perturbed(&x, 0.1, 1));
        assert_ne!(a, perturbed(&x, 0.1, 2));
        assert!(a.iter().all(|v| v.abs() <= 0.1) && a.iter().any(|v| v.abs() > 0.05));
    }
}
