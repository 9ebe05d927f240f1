//! Virtual cohort subjects are physiological and carry their truth (issue 4). The full
//! 50-subject cohort is a benchmark (BENCHMARKS.md); here four subjects keep CI short.

use hemopinn_models::Tree;
use hemopinn_models::cohort::{draw, simulate, solver_config};

/// Physiological ranges asserted for every subject (adults 25-75 years, resting).
const BRACHIAL_SBP: (f64, f64) = (85.0, 200.0);
const BRACHIAL_DBP: (f64, f64) = (40.0, 105.0);
const CENTRAL_SBP: (f64, f64) = (75.0, 195.0);
const CO_L_MIN: (f64, f64) = (2.5, 9.0);

fn inside(v: f64, r: (f64, f64)) -> bool {
    v >= r.0 && v <= r.1
}

#[test]
fn subjects_are_physiological_and_record_truth() {
    let full = Tree::named_or_file("reymond96").unwrap();
    let cfg = solver_config(&full);
    for d in draw(4, 11) {
        let s = simulate(&full, &d, &cfg, (0.0, 0.0)).unwrap();
        let p = &s.patient;
        let k = p.known.as_ref().unwrap();
        println!(
            "{}: {:.0} y, cfPWV {:.1}, SV {:.0} ml, CO {:.2}, cuff {:.0}/{:.0}, central {:.0}/{:.0}",
            p.id,
            p.age_years,
            p.cfpwv_m_s,
            s.metrics.sv_ml,
            s.metrics.co_l_min,
            p.cuff_sbp_mmhg,
            p.cuff_dbp_mmhg,
            s.metrics.central.sbp_mmhg,
            s.metrics.central.dbp_mmhg
        );
        assert!(inside(p.cuff_sbp_mmhg, BRACHIAL_SBP) && inside(p.cuff_dbp_mmhg, BRACHIAL_DBP));
        assert!(inside(s.metrics.central.sbp_mmhg, CENTRAL_SBP) && inside(s.metrics.co_l_min, CO_L_MIN));
        // The truth recorded is what was simulated, and the file validates.
        assert!((k.co_l_min.unwrap() - d.heart_rate_bpm * d.sv_ml / 1000.0).abs() < 1e-3);
        assert!((s.scaling.cfpwv_m_s / d.cfpwv_m_s - 1.0).abs() < 0.01);
        hemopinn_models::patient::Patient::from_toml("round trip", &p.to_toml()).unwrap();
    }
}
