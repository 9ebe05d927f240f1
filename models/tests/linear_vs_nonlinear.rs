//! At small pulse amplitude (inflow = mean + 1% of its pulsatile part) the nonlinear forward
//! solver and linear theory (linearised about the nonlinear run's mean state) must give the
//! same oscillatory pressure at every vessel midpoint, to 1% of the pulse pressure (issue 3).
//! The means differ by design (the linear DC solution is the Poiseuille network, without the
//! convective pressure loss of tapering vessels) and are removed before comparing.
//!
//! The linear model includes the mean-flow (convective) terms of the linearised equations
//! (`models/src/linear/mod.rs`); without them reymond96 differed by 1.3-5% in all 96 vessels.
//! Measured (BENCHMARKS.md): ibif 0.08%, CCA 0.10%, reymond8 0.19%, reymond96 <= 0.66% in all
//! 96 vessels. The two ophthalmic arteries (a 4:1 area taper in 11 mm) differed by 10% on their
//! 4 cells of the wave-speed grid; they now get 14 cells in local time steps (the solver's
//! `max_taper_per_cell`) and differ by 0.65%.

use hemopinn_models::Tree;
use hemopinn_models::linear::LinearNetwork;
use hemopinn_models::solver::{GridMode, Solver, SolverConfig};

/// The difference at every vessel midpoint.
fn relative_errors(name: &str) -> Vec<f64> {
    let mut tree = Tree::named_or_file(name).unwrap();
    tree.inflow = tree.inflow.with_pulsatility(0.01);
    let cfg = SolverConfig {
        grid: GridMode::WaveSpeed,
        tolerance_mmhg: 1e-4,
        max_cycles: 80,
        ..Default::default()
    };
    let sol = Solver::new(&tree, &cfg).unwrap().run_periodic(&mut |_| true).unwrap();
    let mean = |p: &[f64]| p.iter().sum::<f64>() / p.len() as f64;
    let means: Vec<[f64; 3]> = (0..tree.vessels.len())
        .map(|v| [0.0, 0.5, 1.0].map(|xi| mean(&sol.trace(v, xi).unwrap().p_pa)))
        .collect();
    let net = LinearNetwork::new(&tree, Some(means));
    let lin = net.periodic(60);
    let mut errors = Vec::new();
    for v in 0..tree.vessels.len() {
        let p = &sol.trace(v, 0.5).unwrap().p_pa;
        let (pl, _) = lin.waveform(v, 0.5, &sol.time_s);
        let (mn, ml) = (mean(p), mean(&pl));
        let pp = p.iter().cloned().fold(f64::MIN, f64::max) - p.iter().cloned().fold(f64::MAX, f64::min);
        let e = p
            .iter()
            .zip(&pl)
            .map(|(a, b)| ((a - mn) - (b - ml)).abs())
            .fold(0.0, f64::max)
            / pp;
        if e > 0.01 {
            println!(
                "  {name} vessel {} ({}): {:.2}%",
                tree.vessels[v].id,
                tree.vessels[v].name,
                e * 100.0
            );
        }
        errors.push(e);
    }
    errors
}

fn worst_relative_error(name: &str) -> f64 {
    let worst = relative_errors(name).into_iter().fold(0.0, f64::max);
    println!(
        "{name}: worst oscillatory difference {:.3}% of pulse pressure",
        worst * 100.0
    );
    worst
}

#[test]
fn aortic_bifurcation_linear_limit() {
    assert!(worst_relative_error("boileau_ibif") <= 0.01);
}

#[test]
fn carotid_linear_limit() {
    assert!(worst_relative_error("boileau_cca") <= 0.01);
}

#[test]
fn thoracic_aorta_linear_limit() {
    assert!(worst_relative_error("boileau_uta") <= 0.01);
}

#[test]
fn reymond8_linear_limit() {
    assert!(worst_relative_error("reymond8") <= 0.01);
}

#[test]
fn reymond96_linear_limit() {
    // Every vessel, the ophthalmic arteries included (issue 20 item 3).
    assert!(worst_relative_error("reymond96") <= 0.01);
}
