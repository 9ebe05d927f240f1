use super::*;
use crate::problem::{LAMBDA_U_BOUNDS, Mode, Settings, theta_for};
use crate::trainer::{Schedule, Unmonitored, train};
use hemopinn_models::Tree;
use hemopinn_models::patient::Patient;
use hemopinn_models::solver::{GridMode, Solver, SolverConfig};
use hemopinn_models::tree::builtin::REFERENCE_TRUNCATED;
use hemopinn_models::units::m3s_to_mls;

fn small() -> Problem {
    let settings = Settings {
        interior_points: 32,
        boundary_times: 16,
        cuff_times: 16,
        precision: crate::network::Precision::F64,
        ..Settings::default()
    };
    Problem::for_patient(&Patient::default_patient(), Mode::Validation, settings)
        .unwrap()
        .0
}

/// Cycle-mean flow at (v, xi) by the trapezoid rule on `n` times (periodic: the plain mean).
fn mean_flow(p: &Problem, x: &[f64], v: usize, xi: f64, n: usize) -> f64 {
    let period = p.tree.inflow.period_s();
    let t: Vec<f64> = (0..n).map(|k| (k as f64 + 0.5) * period / n as f64).collect();
    p.fields(x, &vec![v; n], &vec![xi; n], &t)
        .iter()
        .map(|f| f[3])
        .sum::<f64>()
        / n as f64
}

#[test]
fn mass_check_matches_an_independent_cycle_mean_and_the_junction_sums() {
    let p = small();
    let x = p.initial();
    let m = MassCheck::of(&p, &x);
    assert_eq!(m.vessels.len(), p.tree.vessels.len());
    // Another time grid (offset midpoints, 2000 samples): the same means to 1e-9 relative.
    for (v, f) in m.vessels.iter().enumerate() {
        for (xi, got) in [(0.0, f.proximal_ml_s), (1.0, f.distal_ml_s)] {
            let want = m3s_to_mls(mean_flow(&p, &x, v, xi, 2000));
            assert!(
                (got - want).abs() <= 1e-9 * want.abs().max(1e-3),
                "vessel {v} xi {xi}: {got} vs {want}"
            );
        }
    }
    // A junction's inflow is the sum of its incoming vessels' distal means.
    let nodes = p.tree.nodes();
    for b in m.junctions.iter().chain(&m.outlets) {
        let distal: f64 = nodes[b.node].incoming.iter().map(|&v| m.vessels[v].distal_ml_s).sum();
        let proximal: f64 = nodes[b.node].outgoing.iter().map(|&v| m.vessels[v].proximal_ml_s).sum();
        let expect = if nodes[b.node].windkessels.is_empty() {
            distal
        } else {
            distal - proximal
        };
        assert!((b.in_ml_s - expect).abs() < 1e-12 * expect.abs().max(1.0));
    }
    // The untrained network conserves nothing; the worst defect is named and fails.
    assert!(m.worst > MASS_TOLERANCE && !m.passed && !m.worst_at.is_empty(), "{m:?}");
    assert!(m.worst >= m.total_defect);
}

#[test]
fn resolve_runs_the_solver_at_the_inferred_inflow() {
    let p = small();
    let mut x = p.initial();
    let (r1, traces) = resolve(&p, &x).unwrap();
    // The inflow is imposed in the solver at lambda_u = 1: its CO is the prior's.
    assert!(
        (r1.co_l_min - p.cardiac_output_l_min(1.0)).abs() < 1e-3 * r1.co_l_min,
        "{r1:?}"
    );
    assert_eq!(traces.sites.len(), RESOLVE_SITES.len());
    assert_eq!(traces.times.len(), traces.sites[0].1.len());
    // The same network at lambda_u = 1.2: the re-solve follows the inferred multiplier.
    x[p.physics_range().start] = theta_for(1.2, LAMBDA_U_BOUNDS);
    let (r2, _) = resolve(&p, &x).unwrap();
    assert!(
        (r2.co_l_min / r1.co_l_min - 1.2).abs() < 1e-3,
        "{} vs {}",
        r2.co_l_min,
        r1.co_l_min
    );
    assert!(r2.csbp_mmhg > r1.csbp_mmhg + 2.0, "more flow, higher pressure");
    // The flat untrained pressure is far from any physical trace.
    assert!(r1.worst_rms_mmhg > RESOLVE_TOLERANCE_MMHG && !r1.passed);
}

#[test]
fn a_short_run_is_not_trusted() {
    // The short run (20 Rprop + 200 SSBroyden2 iterations) reported CO 1.41 L/min
    // with no warning; its field is not a solution of its equations.
    let p = small();
    let schedule = Schedule {
        rprop: 20,
        ssbroyden: 200,
        ..Schedule::default()
    };
    let t = train(&p, p.initial(), 0, &schedule, &mut Unmonitored);
    let (physics, _, _) = PhysicsCheck::of(&p, &t.x).unwrap();
    assert!(!physics.passed, "{physics:?}");
    assert!(!physics.failures().is_empty());
}

#[test]
fn optimality_finds_the_better_neighbour_of_a_multiplier_off_the_optimum() {
    // lambda_u = 1.3 for the default reading (whose classical optimum is ~0.95): the re-solve
    // at 1.3 x 0.99 fits clearly better, so the answer is not the nearest physical solution.
    let p = small();
    let l = crate::problem::Lambdas {
        u: 1.3,
        rt: 1.0,
        ct: 1.0,
    };
    let cuff = crate::classical::solve(&p.tree, l).unwrap().cuff.unwrap();
    let s = crate::posterior::sensitivity(&p.tree, l, None).unwrap();
    let o = OptimalityCheck::of(&p, l, &cuff, &s);
    assert!(!o.passed && o.best_neighbour == "lambda_u x 0.99", "{o:?}");
    assert!(o.misfit_rms_mmhg - o.best_neighbour_rms_mmhg > OPTIMALITY_TOLERANCE_MMHG);
}

#[test]
fn in_clinical_mode_the_posterior_mode_has_no_better_neighbour() {
    // The default patient's posterior mode (the classical baseline's answer on the prior's
    // tree) leaves cuff misfit on purpose (the prior's pull, and the model-form term lets the
    // pulse miss), and a neighbour fits the cuff alone better; by the posterior none is.
    let settings = Settings {
        interior_points: 16,
        boundary_times: 8,
        cuff_times: 8,
        outlet_harmonics: 2,
        ..Settings::default()
    };
    let p = Problem::for_patient(&Patient::default_patient(), Mode::Clinical, settings)
        .unwrap()
        .0;
    let mode = crate::classical::classical_inverse(&p.case(), crate::classical::DEFAULT_CLINICAL_MAX_ITERS).unwrap();
    let (l, cuff) = (mode.clinical.lambdas, mode.clinical.cuff);
    let misfit = (cuff.sbp_mmhg - p.cuff_mmhg.0).hypot(cuff.dbp_mmhg - p.cuff_mmhg.1);
    assert!(misfit > 2.0, "the mode leaves {misfit} mmHg");
    let s = crate::posterior::sensitivity(&p.tree, l, None).unwrap();
    let o = OptimalityCheck::of(&p, l, &cuff, &s);
    assert!(o.passed && o.best_neighbour == "none", "{o:?}");
}

#[test]
fn the_physics_check_shares_its_re_solve_with_the_sensitivity_and_its_neighbours() {
    // The sensitivity that the check returns (its centre the re-solve, six more solves) is the
    // one solved from scratch, and the optimality check's neighbours are its moved points.
    let p = small();
    let x = p.initial();
    let l = p.lambdas(&x);
    let (physics, _, shared) = PhysicsCheck::of(&p, &x).unwrap();
    let fresh = crate::posterior::sensitivity(&p.tree, l, None).unwrap();
    for (a, b) in shared.values.iter().zip(&fresh.values) {
        assert!(
            (a - b).abs() <= 1e-9 * b.abs(),
            "{:?} vs {:?}",
            shared.values,
            fresh.values
        );
    }
    assert_eq!(shared.jacobian, fresh.jacobian);
    assert_eq!(shared.moved, fresh.moved);
    let cuff = crate::classical::solve(
        &p.tree,
        crate::problem::Lambdas {
            u: l.u * (-0.01f64).exp(),
            ..l
        },
    )
    .unwrap()
    .cuff
    .unwrap();
    assert_eq!([cuff.sbp_mmhg, cuff.dbp_mmhg], fresh.moved[0][0][..2]);
    let o = &physics.optimality;
    assert!(o.misfit_rms_mmhg.is_finite() && o.best_neighbour_rms_mmhg <= o.misfit_rms_mmhg);
}

/// The wave-speed grid gives the uniform grid's answer on the built-in tree within a
/// small fraction of the re-solve check's 1 mmHg, with fewer cell updates.
#[test]
fn the_wave_speed_grid_agrees_with_the_uniform_grid_at_fewer_cell_updates() {
    let s = crate::solver_settings::settings();
    assert_eq!(s.grid, GridMode::WaveSpeed);
    let tree = Tree::named_or_file(REFERENCE_TRUNCATED).unwrap();
    let a = Solver::new(&tree, s).unwrap().run_periodic(&mut |_| true).unwrap();
    let b = Solver::new(&tree, &SolverConfig::default())
        .unwrap()
        .run_periodic(&mut |_| true)
        .unwrap();
    assert!(
        a.cell_updates < b.cell_updates,
        "{} vs {}",
        a.cell_updates,
        b.cell_updates
    );
    for site in RESOLVE_SITES {
        let (p, q) = (
            &a.trace_labelled(site).unwrap().p_pa,
            &b.trace_labelled(site).unwrap().p_pa,
        );
        let rms_mmhg = rms_difference_mmhg(p, q);
        assert!(rms_mmhg < 0.1, "{site}: {rms_mmhg} mmHg RMS between the grids");
    }
}
