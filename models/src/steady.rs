//! Steady (mean-flow) solution of the network with Poiseuille vessel resistances: the mean
//! state the linear model is linearised about, the forward solver's steady initial state, and
//! DC input resistances.

use nalgebra::{DMatrix, DVector};

use crate::tree::Tree;

/// Poiseuille resistance of a vessel at its reference geometry, Pa s/m^3:
/// R = rho K_R int_0^L dx / A(x)^2 with the radius linear in x.
pub fn vessel_resistance(tree: &Tree, vessel: usize) -> f64 {
    let v = &tree.vessels[vessel];
    let kr = tree.profile.friction_m2_s(&tree.blood);
    let (r0, r1, l) = (v.radius_proximal_m, v.radius_distal_m, v.length_m);
    let pi2 = std::f64::consts::PI * std::f64::consts::PI;
    let integral = if ((r1 - r0) / r0).abs() < 1e-9 {
        l / (pi2 * r0.powi(4))
    } else {
        let s = (r1 - r0) / l;
        (r0.powi(-3) - r1.powi(-3)) / (3.0 * s * pi2)
    };
    tree.blood.density_kg_m3 * kr * integral
}

/// Steady node pressures (Pa) and vessel flows (m^3/s) for a constant inflow `q_in`.
pub fn steady_state(tree: &Tree, q_in: f64) -> (Vec<f64>, Vec<f64>) {
    let nodes = tree.nodes();
    let k = nodes.len();
    let mut m = DMatrix::<f64>::zeros(k, k);
    let mut rhs = DVector::<f64>::zeros(k);
    let p_out = tree.venous_pressure_pa;
    for (i, _) in tree.vessels.iter().enumerate() {
        let g = 1.0 / vessel_resistance(tree, i);
        let (a, b) = (tree.proximal_node(i), tree.distal_node(i));
        m[(a, a)] += g;
        m[(b, b)] += g;
        m[(a, b)] -= g;
        m[(b, a)] -= g;
    }
    for w in &tree.windkessels {
        let g = 1.0 / w.total_resistance();
        let b = tree.distal_node(w.vessel);
        m[(b, b)] += g;
        rhs[b] += g * p_out;
    }
    for (n, node) in nodes.iter().enumerate() {
        if node.inlet {
            rhs[n] += q_in;
        }
    }
    let p = m
        .lu()
        .solve(&rhs)
        .expect("a validated tree has every node connected to an outlet");
    let q = (0..tree.vessels.len())
        .map(|i| (p[tree.proximal_node(i)] - p[tree.distal_node(i)]) / vessel_resistance(tree, i))
        .collect();
    (p.iter().copied().collect(), q)
}
