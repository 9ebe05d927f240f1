//! Local time stepping (issue 20 item 3): a vessel that tapers faster than the solver's
//! `max_taper_per_cell` gets more cells and takes several local steps per global step. It must
//! give the answer of the same cells advanced in global steps, conserve mass, and leave the
//! global time step where the vessel's original cells put it.

mod common;

use common::assert_conserves;
use hemopinn_models::Tree;
use hemopinn_models::solver::{GridMode, JunctionPressure, Solution, Solver, SolverConfig};

/// Boileau's common carotid feeding a branch 11 mm long whose area tapers 4:1 (radius 2 -> 1
/// mm, as the ophthalmic arteries taper), which ends in the carotid's Windkessel.
fn tapered_branch() -> Tree {
    let cca = Tree::named_or_file("boileau_cca").unwrap();
    let mut spec = cca.to_spec();
    let mut branch = spec.vessels[0].clone();
    branch.id = 2;
    branch.name = "tapered branch".into();
    branch.length_m = 0.011;
    branch.radius_proximal_m = 2e-3;
    branch.radius_distal_m = 1e-3;
    spec.vessels[0].daughters = vec![2];
    spec.vessels.push(branch);
    spec.windkessels[0].vessel = 2;
    Tree::from_spec(spec, cca.inflow.clone()).unwrap()
}

fn config(max_taper_per_cell: Option<f64>, min_cells: usize) -> SolverConfig {
    SolverConfig {
        grid: GridMode::Uniform,
        dx_max_m: 2e-3,
        min_cells,
        max_taper_per_cell,
        tolerance_mmhg: 1e-3,
        ..Default::default()
    }
}

fn solve(tree: &Tree, cfg: &SolverConfig) -> (Vec<(usize, bool)>, Solution) {
    let mut solver = Solver::new(tree, cfg).unwrap();
    let grids = solver.grids().iter().map(|g| (g.cells, g.is_refined())).collect();
    (grids, solver.run_periodic(&mut |_| true).unwrap())
}

#[test]
fn a_steep_taper_takes_local_steps_and_matches_global_steps_on_the_same_cells() {
    let tree = tapered_branch();
    // On 2 mm cells the branch has 6, each changing the area by 23%; with at most 10% per
    // cell it has 14, in local steps.
    let (coarse_grids, coarse) = solve(&tree, &config(None, 1));
    let (grids, local) = solve(&tree, &config(Some(0.1), 1));
    assert_eq!(coarse_grids, [(63, false), (6, false)]);
    assert_eq!(grids, [(63, false), (14, true)]);
    // The same cells, every vessel in global steps (the time step cut to the branch's cells).
    let (reference_grids, reference) = solve(&tree, &config(None, 14));
    assert_eq!(reference_grids, [(63, false), (14, false)]);

    assert_conserves(&local.budget);
    println!(
        "dt: branch's original cells {:.3e} s, local steps {:.3e} s, global steps {:.3e} s",
        coarse.dt_s, local.dt_s, reference.dt_s
    );
    assert!(local.dt_s >= coarse.dt_s, "local steps must not cut the global step");
    assert_eq!(local.steps_per_cycle, coarse.steps_per_cycle);
    assert!(local.dt_s > 2.0 * reference.dt_s);

    let mean = |x: &[f64]| x.iter().sum::<f64>() / x.len() as f64;
    for (v, name) in [(0, "carotid"), (1, "branch")] {
        let (p, p_ref) = (
            &local.trace(v, 0.5).unwrap().p_pa,
            &reference.trace(v, 0.5).unwrap().p_pa,
        );
        let pp = p_ref.iter().cloned().fold(f64::MIN, f64::max) - p_ref.iter().cloned().fold(f64::MAX, f64::min);
        let worst = p.iter().zip(p_ref).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max) / pp;
        let (q, q_ref) = (
            mean(&local.trace(v, 0.5).unwrap().q_m3_s),
            mean(&reference.trace(v, 0.5).unwrap().q_m3_s),
        );
        let (mp, mp_ref) = (mean(p), mean(p_ref));
        println!(
            "{name} midpoint: largest pressure difference {:.3}% of the pulse pressure, mean pressure {:+.4} mmHg, mean flow {:+.2e} relative",
            100.0 * worst,
            (mp - mp_ref) / 133.322,
            q / q_ref - 1.0
        );
        // Measured: 0.002% and 0.011%; mean pressure within 0.0004 mmHg; mean flow within 4e-7
        // and 8e-5 (the runs' periodicity, 1e-3 mmHg).
        assert!(worst < 1e-3, "{name}: {worst:e}");
        assert!((mp - mp_ref).abs() < 0.01 * 133.322, "{name}: mean pressure");
        assert!((q / q_ref - 1.0).abs() < 5e-4, "{name}: mean flow");
    }
    // What the refinement buys: the branch's 6 original cells are far from the 14 cells'
    // answer (measured: 2.3 mmHg lower mean pressure at the branch's midpoint).
    let (p, p_ref) = (
        &coarse.trace(1, 0.5).unwrap().p_pa,
        &reference.trace(1, 0.5).unwrap().p_pa,
    );
    let shift = (mean(p) - mean(p_ref)) / 133.322;
    println!("branch midpoint on its 6 original cells: mean pressure {shift:+.3} mmHg");
    assert!(shift.abs() > 0.5, "{shift}");
}

/// The same under total-pressure continuity at the carotid-branch junction (issue 20 item 4).
#[test]
fn local_steps_match_global_steps_under_total_pressure_continuity() {
    let tree = tapered_branch();
    let total = |max_taper, min_cells| SolverConfig {
        junction_pressure: JunctionPressure::Total,
        ..config(max_taper, min_cells)
    };
    let (grids, local) = solve(&tree, &total(Some(0.1), 1));
    let (_, reference) = solve(&tree, &total(None, 14));
    assert_eq!(grids, [(63, false), (14, true)]);
    assert_conserves(&local.budget);
    let (p, p_ref) = (
        &local.trace(1, 0.5).unwrap().p_pa,
        &reference.trace(1, 0.5).unwrap().p_pa,
    );
    let pp = p_ref.iter().cloned().fold(f64::MIN, f64::max) - p_ref.iter().cloned().fold(f64::MAX, f64::min);
    let worst = p.iter().zip(p_ref).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max) / pp;
    println!(
        "total pressure: branch midpoint differs by {:.3}% of the pulse pressure",
        100.0 * worst
    );
    assert!(worst < 1e-3, "{worst:e}");
}
