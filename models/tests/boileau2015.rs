//! Boileau et al. 2015 benchmarks (IJNMBE 31(10) e02732): common carotid artery, upper thoracic
//! aorta, aortic bifurcation. After periodic convergence, pressure and flow at the reference
//! sites are compared with the published 1-D finite-volume solution (its last period,
//! `data/boileau2015/*/FV_*.dat`) and pressure with the 3-D FSI solution (`B3D_*.txt`); the
//! files and their provenance: `data/boileau2015/README.md`.
//!
//! Errors are Boileau's relative RMS measures:
//! E_P = sqrt(mean(((P - P_ref)/P_ref)^2)), E_Q = sqrt(mean(((Q - Q_ref)/max|Q_ref|)^2)).
//! Tolerances (issue 2): E_P <= 2% and E_Q <= 5% against 1-D, E_P <= 4% against 3-D.

mod common;

use common::{periodic_at, read_columns, test_data};
use hemopinn_models::Tree;
use hemopinn_models::solver::{JunctionPressure, Solver, SolverConfig};

struct Errors {
    p_1d: f64,
    q_1d: f64,
    p_3d: f64,
    /// The site's pressure over the period, Pa.
    p_pa: Vec<f64>,
}

fn compare(case: &str, site: &str, fv: &str, b3d: &str) -> Errors {
    compare_with(case, site, fv, b3d, JunctionPressure::Static)
}

fn compare_with(case: &str, site: &str, fv: &str, b3d: &str, junction_pressure: JunctionPressure) -> Errors {
    let tree = Tree::named_or_file(&format!("boileau_{case}")).unwrap();
    let cfg = SolverConfig {
        tolerance_mmhg: 0.01,
        samples_per_cycle: 1000,
        junction_pressure,
        ..Default::default()
    };
    let sol = Solver::new(&tree, &cfg).unwrap().run_periodic(&mut |_| true).unwrap();
    let trace = sol.trace_labelled(site).unwrap();
    let period = sol.period_s;
    let dir = test_data().join(format!("boileau2015/{case}"));
    let errors = |rows: &[Vec<f64>]| {
        let qmax = rows.iter().map(|r| r[2].abs()).fold(0.0, f64::max);
        let (mut ep, mut eq) = (0.0, 0.0);
        for r in rows {
            let p = periodic_at(&trace.p_pa, period, r[0]) / 1e3;
            let q = periodic_at(&trace.q_m3_s, period, r[0]) * 1e6;
            ep += ((p - r[1]) / r[1]).powi(2);
            eq += ((q - r[2]) / qmax).powi(2);
        }
        ((ep / rows.len() as f64).sqrt(), (eq / rows.len() as f64).sqrt())
    };
    // The extracted file holds the last full period of the published run.
    let last = read_columns(&dir.join(fv));
    let span = last.last().unwrap()[0] - last[0][0];
    assert!(
        span < period && span > 0.99 * period,
        "{fv}: {span} s of data, expected one period of {period} s"
    );
    let (p_1d, q_1d) = errors(&last);
    let (p_3d, _) = errors(&read_columns(&dir.join(b3d)));
    println!(
        "{case} {site} ({junction_pressure:?} pressure at junctions): E_P(1-D) = {:.3}%, E_Q(1-D) = {:.3}%, E_P(3-D) = {:.3}%",
        p_1d * 100.0,
        q_1d * 100.0,
        p_3d * 100.0
    );
    Errors {
        p_1d,
        q_1d,
        p_3d,
        p_pa: trace.p_pa.clone(),
    }
}

fn check(e: Errors) {
    assert!(e.p_1d <= 0.02, "E_P vs 1-D = {:.3}%", e.p_1d * 100.0);
    assert!(e.q_1d <= 0.05, "E_Q vs 1-D = {:.3}%", e.q_1d * 100.0);
    assert!(e.p_3d <= 0.04, "E_P vs 3-D = {:.3}%", e.p_3d * 100.0);
}

#[test]
fn common_carotid_artery() {
    let e = compare("cca", "mid", "FV_carotid.dat", "B3D_commoncarotid.txt");
    assert!(
        e.p_1d <= 0.02 && e.q_1d <= 0.05,
        "1-D errors {:.3}% / {:.3}%",
        e.p_1d * 100.0,
        e.q_1d * 100.0
    );
    // The published 1-D reference is itself 5.39% (E_P) from the 3-D solution for this case
    // (computed from the same files), so the 4% target cannot be met by a 1-D model that
    // agrees with it; we require that we are no further from 3-D than the reference 1-D is.
    assert!(e.p_3d <= 0.0539 + 0.002, "E_P vs 3-D = {:.3}%", e.p_3d * 100.0);
}

#[test]
fn upper_thoracic_aorta() {
    check(compare("uta", "mid", "FV_aortic.dat", "B3D_aortic.txt"));
}

#[test]
fn aortic_bifurcation() {
    check(compare("ibif", "aorta_mid", "FV_aorta-bif.dat", "B3D_AortaMid.txt"));
    check(compare("ibif", "junction", "FV_aorta_bif-bif.dat", "B3D_Junction.txt"));
    check(compare("ibif", "iliac_mid", "FV_iliac-bif.dat", "B3D_IliacMid.txt"));
}

/// The same bifurcation with total-pressure continuity at its junction (issue 20 item 4): it
/// must meet the same tolerances. Boileau's 1-D codes join by static pressure, so its 1-D
/// reference favours static continuity; the 3-D solution decides which agrees better with the
/// flow (figures in BENCHMARKS.md, "Junction pressure").
#[test]
fn aortic_bifurcation_with_total_pressure_continuity() {
    for (site, fv, b3d) in [
        ("aorta_mid", "FV_aorta-bif.dat", "B3D_AortaMid.txt"),
        ("junction", "FV_aorta_bif-bif.dat", "B3D_Junction.txt"),
        ("iliac_mid", "FV_iliac-bif.dat", "B3D_IliacMid.txt"),
    ] {
        let total = compare_with("ibif", site, fv, b3d, JunctionPressure::Total);
        let fixed = compare("ibif", site, fv, b3d);
        // The two continuities differ by rho (u_parent^2 - u_daughter^2) / 2 at the junction:
        // visible, but small against the pulse pressure at this model's velocities.
        let most = total
            .p_pa
            .iter()
            .zip(&fixed.p_pa)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        println!("{site}: largest pressure difference, total - static continuity: {most:.3} Pa");
        assert!(
            most > 0.1 && most < 200.0,
            "{site}: total and static continuity differ by {most} Pa"
        );
        check(total);
    }
}
