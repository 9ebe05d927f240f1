//! The seeded test model of this crate's tests and, through the feature `fixture` (to be
//! enabled from dev-dependencies only), of other crates' tests: not part of the default API.

use rand::{Rng, SeedableRng};

use crate::model::{Dense, FrozenModel, Law, Multipliers, VesselTable};

/// The small frozen reference model committed in `models/reference/tiny/` (3 vessels, M = 2,
/// 2 x 6 tanh, weights from a fixed seed): the test fixture of the exporters, the runtime and
/// the burn-onnx import round trip (feature `fixture`).
pub fn reference_model() -> FrozenModel {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let mut dense = |i: usize, o: usize| Dense {
        inputs: i,
        outputs: o,
        weight: (0..i * o).map(|_| rng.random::<f64>() - 0.5).collect(),
        bias: (0..o).map(|_| 0.1 * (rng.random::<f64>() - 0.5)).collect(),
    };
    let layers = vec![dense(6, 6), dense(6, 6), dense(6, 2)];
    FrozenModel {
        tree_id: "reference-tiny".into(),
        patient_id: "none".into(),
        harmonics: 2,
        period_s: 0.9,
        layers,
        embedding: vec![-1.0, 0.0, 1.0],
        vessels: (0..3)
            .map(|k| VesselTable {
                id: k as u32 + 1,
                name: format!("vessel {k}"),
                length_m: 0.05 * (k + 1) as f64,
                radius_proximal_m: 0.01,
                radius_distal_m: 0.008,
                pwv_m_s: 5.0 + k as f64,
                u_offset_m_s: 0.2,
                u_scale_m_s: 0.5,
            })
            .collect(),
        p_offset_pa: 13000.0,
        p_scale_pa: 3000.0,
        density_kg_m3: 1050.0,
        law: Law {
            a: 0.4,
            b: 5.0,
            p_m_pa: 2666.4,
            p_w_pa: 3999.7,
            p_ref_pa: 13332.2,
        },
        lambdas: Multipliers {
            u: 1.1,
            rt: 1.0,
            ct: 1.0,
        },
        sites: [("cuff".to_string(), (1, 0.8))].into_iter().collect(),
        summary: serde_json::json!({"note": "reference model with seeded random weights"}),
        card: None,
    }
}
