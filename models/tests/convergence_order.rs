//! Grid-refinement study on a smooth single-vessel case: a tapered Reymond-law vessel with a
//! smooth (three-harmonic) inflow and a WK3 outlet. The periodic midpoint and inlet pressure
//! are compared with the finest grid; the observed order must be >= 1.8 (issue 2).

use hemopinn_models::Inflow;
use hemopinn_models::solver::{Solver, SolverConfig};
use hemopinn_models::tree::{Tree, parse_spec};

const TREE: &str = r#"
schema_version = 1
id = "smooth_single"
description = "tapered single vessel for convergence tests"
inlet_vessel = 1
[inflow]
file = "none"
[blood]
density_kg_m3 = 1050.0
viscosity_pa_s = 0.004
[profile]
alpha = 1.3333333333333333
gamma = 2.0
[tube_law]
kind = "reymond"
a = 0.4
b = 5.0
p_m_pa = 2666.4477483
p_w_pa = 3999.67162245
p_ref_pa = 13332.2387415
[[vessel]]
id = 1
name = "tapered"
length_m = 0.4
radius_proximal_m = 0.006
radius_distal_m = 0.0045
pwv_m_s = 6.0
[[windkessel]]
vessel = 1
r1_pa_s_m3 = 2.0e7
r2_pa_s_m3 = 1.2e8
c_m3_pa = 2.0e-9
"#;

fn midpoint_pressure(cells: usize) -> (Vec<f64>, Vec<f64>) {
    let inflow = Inflow::fourier(1.0, 1.0e-4, vec![4.0e-5, 1.0e-5, 0.0], vec![6.0e-5, -2.0e-5, 8.0e-6]);
    let tree = Tree::from_spec(parse_spec("smooth", TREE).unwrap(), inflow).unwrap();
    let cfg = SolverConfig {
        dx_max_m: 0.4 / cells as f64,
        cfl: 0.8,
        samples_per_cycle: 200,
        tolerance_mmhg: 1e-7,
        max_cycles: 80,
        warm_start_coarsening: 1,
        ..Default::default()
    };
    let sol = Solver::new(&tree, &cfg).unwrap().run_periodic(&mut |_| true).unwrap();
    assert_eq!(sol.cells[0], cells);
    (
        sol.trace(0, 0.5).unwrap().p_pa.clone(),
        sol.trace(0, 0.0).unwrap().p_pa.clone(),
    )
}

fn rms(a: &[f64], b: &[f64]) -> f64 {
    (a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / a.len() as f64).sqrt()
}

#[test]
fn second_order_under_refinement() {
    let grids = [40, 80, 160];
    let reference = midpoint_pressure(640);
    let errors: Vec<(f64, f64)> = grids
        .iter()
        .map(|&n| {
            let (mid, inlet) = midpoint_pressure(n);
            (rms(&mid, &reference.0), rms(&inlet, &reference.1))
        })
        .collect();
    for (w, n) in errors.windows(2).zip(grids.windows(2)) {
        let order_mid = (w[0].0 / w[1].0).log2();
        let order_inlet = (w[0].1 / w[1].1).log2();
        println!(
            "N {} -> {}: midpoint error {:.3e} -> {:.3e} Pa (order {order_mid:.2}); inlet order {order_inlet:.2}",
            n[0], n[1], w[0].0, w[1].0
        );
        assert!(
            order_mid >= 1.8,
            "midpoint order {order_mid:.2} between N = {} and {}",
            n[0],
            n[1]
        );
        assert!(
            order_inlet >= 1.8,
            "inlet order {order_inlet:.2} between N = {} and {}",
            n[0],
            n[1]
        );
    }
}
