//! The seeded model of the runtime's tests.

use hemopinn_export::model::{Dense, FrozenModel, Law, Multipliers, VesselTable};
use rand::{Rng, SeedableRng};

/// A random model of the SPEC shape: 8 vessels, M = 4, 4 x 28 tanh.
pub fn frozen() -> FrozenModel {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let mut dense = |i: usize, o: usize| {
        let a = (6.0 / (i + o) as f64).sqrt();
        Dense {
            inputs: i,
            outputs: o,
            weight: (0..i * o).map(|_| a * (2.0 * rng.random::<f64>() - 1.0)).collect(),
            bias: (0..o).map(|_| 0.2 * (rng.random::<f64>() - 0.5)).collect(),
        }
    };
    let layers = vec![dense(10, 28), dense(28, 28), dense(28, 28), dense(28, 28), dense(28, 2)];
    FrozenModel {
        tree_id: "reymond8@test".into(),
        patient_id: "test".into(),
        harmonics: 4,
        period_s: 0.88,
        layers,
        embedding: (0..8).map(|k| -1.0 + 2.0 * k as f64 / 7.0).collect(),
        vessels: (0..8)
            .map(|k| VesselTable {
                id: [1, 2, 14, 18, 3, 4, 7, 8][k],
                name: format!("vessel {k}"),
                length_m: 0.02 + 0.05 * k as f64,
                radius_proximal_m: 0.014 - 0.001 * k as f64,
                radius_distal_m: 0.013 - 0.001 * k as f64,
                pwv_m_s: 5.0 + 0.5 * k as f64,
                u_offset_m_s: 0.1 + 0.02 * k as f64,
                u_scale_m_s: 0.4,
            })
            .collect(),
        p_offset_pa: 13_000.0,
        p_scale_pa: 3_000.0,
        density_kg_m3: 1050.0,
        law: Law {
            a: 0.4,
            b: 5.0,
            p_m_pa: 2666.4477483,
            p_w_pa: 3999.67162245,
            p_ref_pa: 13332.2387415,
        },
        lambdas: Multipliers {
            u: 1.1,
            rt: 1.0,
            ct: 1.0,
        },
        sites: [("aortic_root".to_string(), (0, 0.0)), ("cuff".to_string(), (6, 0.8))]
            .into_iter()
            .collect(),
        summary: serde_json::json!({}),
        card: None,
    }
}
