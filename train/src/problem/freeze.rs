//! The trained network of a problem as a frozen model (the export mapping).

use super::{Problem, pwv};

impl Problem {
    /// The trained network at `x` as a frozen model (lambda_u folded into the velocity scales),
    /// with `summary` carried into the files' metadata.
    pub fn freeze(&self, x: &[f64], summary: serde_json::Value) -> hemopinn_export::FrozenModel {
        use hemopinn_export::model::{Dense, FrozenModel, Law, Multipliers, VesselTable};
        let l = self.lambdas(x);
        let mut at = 0;
        let mut take = |n: usize| {
            at += n;
            x[at - n..at].to_vec()
        };
        let layers = self
            .shape
            .weight_shapes()
            .into_iter()
            .map(|(inputs, outputs)| Dense {
                inputs,
                outputs,
                weight: take(inputs * outputs),
                bias: take(outputs),
            })
            .collect();
        let embedding = take(self.shape.vessels);
        let s = &self.scales;
        let vessels = self
            .tree
            .vessels
            .iter()
            .enumerate()
            .map(|(i, v)| VesselTable {
                id: v.id,
                name: v.name.clone(),
                length_m: v.length_m,
                radius_proximal_m: v.radius_proximal_m,
                radius_distal_m: v.radius_distal_m,
                pwv_m_s: pwv(&self.tree, i),
                u_offset_m_s: l.u * s.u_offset_m_s[i],
                u_scale_m_s: l.u * s.u_scale_m_s[i],
            })
            .collect();
        let c = self.law;
        FrozenModel {
            tree_id: self.tree.id.clone(),
            patient_id: self.patient_id.clone(),
            harmonics: self.shape.harmonics,
            period_s: self.tree.inflow.period_s(),
            layers,
            embedding,
            vessels,
            p_offset_pa: self.pressure_affine(l.u).0,
            p_scale_pa: self.pressure_affine(l.u).1,
            density_kg_m3: self.tree.blood.density_kg_m3,
            law: Law {
                a: c.a,
                b: c.b,
                p_m_pa: c.p_m_pa,
                p_w_pa: c.p_w_pa,
                p_ref_pa: c.p_ref_pa,
            },
            lambdas: Multipliers {
                u: l.u,
                rt: l.rt,
                ct: l.ct,
            },
            sites: self
                .tree
                .sites
                .iter()
                .map(|s| (s.name.clone(), (s.vessel, s.xi)))
                .collect(),
            summary,
            card: None,
        }
    }
}
