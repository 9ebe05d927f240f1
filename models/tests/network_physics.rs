//! Physics of a converged `reymond96` solve: junction mass conservation, the global volume
//! budget and physiological pressures (issue 2).

mod common;

use common::assert_conserves;
use hemopinn_models::Tree;
use hemopinn_models::metrics::ClinicalMetrics;
use hemopinn_models::solver::{JunctionPressure, Solver, SolverConfig};

#[test]
fn reymond96_conserves_mass_and_is_physiological() {
    let tree = Tree::named_or_file("reymond96").unwrap();
    let cfg = SolverConfig {
        grid: hemopinn_models::solver::GridMode::WaveSpeed,
        ..Default::default()
    };
    let sol = Solver::new(&tree, &cfg).unwrap().run_periodic(&mut |_| true).unwrap();
    let b = &sol.budget;
    let (out, rel) = assert_conserves(b);
    println!(
        "inflow {:.6} ml, terminal outflow {:.6} ml, relative {rel:.2e}",
        b.inflow_m3 * 1e6,
        out * 1e6
    );
    assert!(rel <= 1e-4, "inflow vs terminal outflow: relative {rel:e}");

    let m = ClinicalMetrics::of(&tree, &sol);
    let cuff = m.cuff.unwrap();
    println!(
        "reymond96: cSBP/cDBP {:.1}/{:.1} mmHg, MAP {:.1}, brachial SBP/DBP {:.1}/{:.1}, PP amplification {:.2}, CO {:.2} L/min, {} cycles",
        m.central.sbp_mmhg,
        m.central.dbp_mmhg,
        m.central.map_mmhg,
        cuff.sbp_mmhg,
        cuff.dbp_mmhg,
        m.pp_amplification.unwrap(),
        m.co_l_min,
        sol.cycles
    );
    // Physiological ranges for a young adult with SV 103 ml at 60 bpm (Reymond 2009 inflow).
    assert!((110.0..=160.0).contains(&m.central.sbp_mmhg));
    assert!((55.0..=90.0).contains(&m.central.dbp_mmhg));
    assert!((85.0..=115.0).contains(&m.central.map_mmhg));
    assert!(
        cuff.sbp_mmhg > m.central.sbp_mmhg,
        "systolic amplification towards the periphery"
    );
    assert!(cuff.dbp_mmhg < m.central.dbp_mmhg + 1.0);
    assert!((1.05..=1.6).contains(&m.pp_amplification.unwrap()));
    assert!((m.co_l_min - 6.197).abs() < 0.01, "CO = SV x HR of the inflow");
    // The reference cuff pressures that patient scaling relies on.
    let (s, d) = hemopinn_models::patient::scaling::REFERENCE_CUFF_MMHG;
    assert!(
        (cuff.sbp_mmhg - s).abs() < 0.1 && (cuff.dbp_mmhg - d).abs() < 0.1,
        "update REFERENCE_CUFF_MMHG"
    );
}

/// Total-pressure continuity at the junctions (issue 20 item 4): the same conservation, and a
/// solution within a few mmHg of static continuity's: rho u^2 / 2 is ~7 mmHg at the aortic
/// root's 1.3 m/s peak, and it is the difference between parent and branch velocities that
/// moves the branch's static pressure.
#[test]
fn reymond96_with_total_pressure_junctions_conserves_mass() {
    let tree = Tree::named_or_file("reymond96").unwrap();
    let solve = |junction_pressure| {
        let cfg = SolverConfig {
            grid: hemopinn_models::solver::GridMode::WaveSpeed,
            junction_pressure,
            ..Default::default()
        };
        let sol = Solver::new(&tree, &cfg).unwrap().run_periodic(&mut |_| true).unwrap();
        (ClinicalMetrics::of(&tree, &sol), sol)
    };
    let (total, sol) = solve(JunctionPressure::Total);
    let (_, rel) = assert_conserves(&sol.budget);
    assert!(rel <= 1e-4, "inflow vs terminal outflow: relative {rel:e}");
    let (fixed, _) = solve(JunctionPressure::Static);
    let cuff = |m: &ClinicalMetrics| m.cuff.unwrap();
    let differences = [
        total.central.sbp_mmhg - fixed.central.sbp_mmhg,
        total.central.dbp_mmhg - fixed.central.dbp_mmhg,
        total.central.map_mmhg - fixed.central.map_mmhg,
        cuff(&total).sbp_mmhg - cuff(&fixed).sbp_mmhg,
        cuff(&total).dbp_mmhg - cuff(&fixed).dbp_mmhg,
    ];
    println!("reymond96, total - static continuity: central SBP/DBP/MAP, cuff SBP/DBP {differences:.3?} mmHg");
    assert!(
        differences.iter().all(|d| d.abs() < 4.0) && differences.iter().any(|d| d.abs() > 0.05),
        "{differences:?} mmHg"
    );
}
