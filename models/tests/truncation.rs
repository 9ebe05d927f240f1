//! `reymond8` against the full `reymond96` network (issue 3), both solved with
//! the nonlinear forward solver; and the built-in `reymond8` regenerated from scratch.

use std::sync::OnceLock;

use hemopinn_models::Tree;
use hemopinn_models::metrics::ClinicalMetrics;
use hemopinn_models::solver::{GridMode, Solution, Solver, SolverConfig};
use hemopinn_models::tree::builtin;
use hemopinn_models::truncate::{CutSpectra, OutletCompliance, OutletWave, truncated_toml};

const KEEP: [u32; 8] = [1, 2, 14, 18, 3, 4, 7, 8];

fn solve(tree: &Tree) -> Solution {
    let cfg = SolverConfig {
        grid: GridMode::WaveSpeed,
        ..Default::default()
    };
    Solver::new(tree, &cfg).unwrap().run_periodic(&mut |_| true).unwrap()
}

fn full() -> &'static (Tree, Solution) {
    static FULL: OnceLock<(Tree, Solution)> = OnceLock::new();
    FULL.get_or_init(|| {
        let t = Tree::named_or_file("reymond96").unwrap();
        let s = solve(&t);
        (t, s)
    })
}

fn cut() -> &'static (Tree, Solution) {
    static CUT: OnceLock<(Tree, Solution)> = OnceLock::new();
    CUT.get_or_init(|| {
        let t = Tree::named_or_file("reymond8").unwrap();
        let s = solve(&t);
        (t, s)
    })
}

#[test]
fn builtin_reymond8_is_regenerated_identically() {
    let (tree, sol) = full();
    let text = truncated_toml(
        tree,
        &KEEP,
        "reymond8",
        CutSpectra::Nonlinear(sol),
        OutletCompliance::Stiffening,
        OutletWave::Fitted,
    )
    .unwrap();
    assert_eq!(
        text,
        builtin::builtin_toml("reymond8").unwrap(),
        "regenerate with `hemopinn truncate --out models/trees/reymond8.toml`"
    );
}

#[test]
fn reymond8_reproduces_reymond96_pressures() {
    let ((ft, fs), (ct, cs)) = (full(), cut());
    let (f, c) = (ClinicalMetrics::of(ft, fs), ClinicalMetrics::of(ct, cs));
    let (fc, cc) = (f.cuff.unwrap(), c.cuff.unwrap());
    // The lumped outlets carry their wave corrections (issue 20 item 2): measured -0.05 /
    // -0.01 / 0.00 at the root, +0.33 / +0.05 / 0.00 at the cuff (without the waves the cuff SBP
    // was 4.2 mmHg low). Asserted within 1 mmHg (the issue asks 2) and MAP within 0.3.
    let rows = [
        ("aortic root SBP", f.central.sbp_mmhg, c.central.sbp_mmhg, 1.0),
        ("aortic root DBP", f.central.dbp_mmhg, c.central.dbp_mmhg, 1.0),
        ("aortic root MAP", f.central.map_mmhg, c.central.map_mmhg, 0.3),
        ("cuff SBP", fc.sbp_mmhg, cc.sbp_mmhg, 1.0),
        ("cuff DBP", fc.dbp_mmhg, cc.dbp_mmhg, 1.0),
        ("cuff MAP", fc.map_mmhg, cc.map_mmhg, 0.3),
    ];
    for (what, full, cut, tol) in rows {
        println!(
            "{what}: reymond96 {full:.2}, reymond8 {cut:.2}, difference {:+.2} mmHg",
            cut - full
        );
        assert!(
            (cut - full).abs() <= tol,
            "{what}: {cut:.2} vs {full:.2} mmHg (tolerance {tol})"
        );
    }
}

#[test]
fn lumped_outlets_preserve_mean_flow() {
    let ((ft, fs), (ct, cs)) = (full(), cut());
    let mut checked = 0;
    for (k, w) in ct.windkessels.iter().enumerate() {
        let Some(root) = w.name.split("removed root ").nth(1) else {
            continue;
        };
        let root: u32 = root.trim_end_matches(')').parse().unwrap();
        let d = ft.vessel_index(root).unwrap();
        let q = &fs.trace(d, 0.0).unwrap().q_m3_s;
        let full_mean = q.iter().sum::<f64>() / q.len() as f64;
        let cut_mean = cs.budget.windkessel_m3[k] / cs.period_s;
        let rel = (cut_mean - full_mean) / full_mean;
        println!(
            "removed root {root:>3}: mean flow {:.4} ml/s full, {:.4} ml/s lumped ({:+.3}%)",
            full_mean * 1e6,
            cut_mean * 1e6,
            rel * 100.0
        );
        assert!(rel.abs() <= 0.005, "removed root {root}: {rel:e}");
        checked += 1;
    }
    assert_eq!(checked, 7);
}

/// A young, the default and a stiff patient (issue 20's cases): each patient's `reymond8`
/// against its `reymond96`, both scaled to the patient. The lumped outlets are fitted to each
/// cut of the patient's own full-tree solution: R_T = mean P / mean Q (so MAP is the full
/// tree's), R1 and a stiffening C to the in-situ impedance (scaling revision 4), and the
/// pressure at the cut those three elements miss as the outlet's wave correction (revision 5;
/// BENCHMARKS.md "The removed subtrees' wave"). Measured, mmHg: every SBP and DBP within 0.31
/// and MAP within 0.09 (revision 4: cuff SBP -3.09, -3.44, -0.99, DBP up to +1.96), asserted
/// within 1 (the issue asks 2) and MAP within 0.3.
#[test]
fn patient_truncations_keep_the_full_tree_pressures() {
    use hemopinn_models::cohort::solver_config;
    use hemopinn_models::patient::Patient;
    use hemopinn_models::truncation_check::{QUANTITIES, truncation_difference};
    let patients = [
        Patient::default_patient(),
        Patient::from_toml(
            "young",
            "schema_version = 1\nid = \"young_29m\"\nage_years = 29.0\nsex = \"male\"\nheight_m = 1.83\n\
             heart_rate_bpm = 52.0\ncfpwv_m_s = 6.1\ncuff_sbp_mmhg = 122.0\ncuff_dbp_mmhg = 72.0\n",
        )
        .unwrap(),
        Patient::from_toml(
            "stiff",
            "schema_version = 1\nid = \"ish_67f\"\nage_years = 67.0\nsex = \"female\"\nheight_m = 1.62\n\
             heart_rate_bpm = 72.0\ncfpwv_m_s = 11.8\ncuff_sbp_mmhg = 168.0\ncuff_dbp_mmhg = 78.0\n",
        )
        .unwrap(),
    ];
    let full = Tree::named_or_file("reymond96").unwrap();
    let cut = Tree::named_or_file("reymond8").unwrap();
    let cfg = solver_config(&full);
    for p in &patients {
        let d = truncation_difference(&full, &cut, p, &cfg).unwrap();
        let shown: Vec<String> = QUANTITIES
            .iter()
            .zip(d.all())
            .map(|(q, v)| format!("{q} {v:+.2}"))
            .collect();
        println!("{}: reymond8 - reymond96, mmHg: {}", p.id, shown.join(", "));
        for (site, [sbp, dbp, map]) in [("central", d.central), ("cuff", d.cuff)] {
            assert!(sbp.abs() <= 1.0, "{}: {site} SBP {sbp:+.2} mmHg", p.id);
            assert!(map.abs() <= 0.3, "{}: {site} MAP {map:+.2} mmHg", p.id);
            assert!(dbp.abs() <= 1.0, "{}: {site} DBP {dbp:+.2} mmHg", p.id);
        }
    }
}

/// In linear theory a truncation whose outlets carry their wave corrections is the full tree
/// at the kept vessels: the full tree's pressure and flow at every cut satisfy the truncated
/// tree's outlet relations (three elements fitted to the cut, plus the rest of the cut's
/// pressure as the wave), so the truncated tree's linear solution is the full tree's to the
/// fitted harmonics when both are linearised about the same mean pressures (the full tree's
/// steady state; the truncated tree's own is 0.1 mmHg off it). Without the waves the
/// constant-C three elements leave it mmHg off.
#[test]
fn linear_truncation_with_waves_is_the_full_tree_at_the_kept_vessels() {
    use hemopinn_models::linear::LinearNetwork;
    use hemopinn_models::steady::steady_state;
    use hemopinn_models::truncate::{FIT_HARMONICS, truncate_with};
    let full = Tree::named_or_file("reymond96").unwrap();
    let (p, _) = steady_state(&full, full.inflow.mean_m3_s());
    let profile = |t: &Tree| -> Vec<[f64; 3]> {
        t.vessels
            .iter()
            .map(|v| {
                let i = full.vessel_index(v.id).unwrap();
                let (a, b) = (p[full.proximal_node(i)], p[full.distal_node(i)]);
                [a, 0.5 * (a + b), b]
            })
            .collect()
    };
    let waveform = |t: &Tree, id: u32| {
        let net = LinearNetwork::new(t, Some(profile(t)));
        let sol = net.periodic(FIT_HARMONICS);
        let times: Vec<f64> = (0..200).map(|k| k as f64 / 200.0 * t.inflow.period_s()).collect();
        sol.waveform(t.vessel_index(id).unwrap(), 0.5, &times).0
    };
    let worst = |wave: OutletWave| {
        let (cut, _) = truncate_with(
            &full,
            &KEEP,
            "cut",
            CutSpectra::Linear,
            OutletCompliance::Constant,
            wave,
        )
        .unwrap();
        KEEP.iter()
            .map(|&id| {
                waveform(&full, id)
                    .iter()
                    .zip(waveform(&cut, id))
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0_f64, f64::max)
            })
            .fold(0.0_f64, f64::max)
            / 133.322
    };
    let (with, without) = (worst(OutletWave::Fitted), worst(OutletWave::None));
    println!(
        "largest |P_cut - P_full| at the kept vessels' midpoints: {with:.2e} mmHg with waves, {without:.2} without"
    );
    assert!(with < 1e-4, "{with:e} mmHg");
    assert!(without > 0.5, "{without} mmHg");
}
