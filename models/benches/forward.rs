//! Forward-solver benchmark (issue 2): full periodic solves on one thread, with the cells,
//! steps, cycles and ns per cell update; plus the accuracy of the wave-speed grid against the
//! uniform dx <= 1 mm grid on `reymond96`; the linear network solver; and the cost of a
//! patient's truncated tree (scaling revision 5: one coarse full-tree solve, seven outlet fits
//! and their wave corrections, then cached).
//!
//! `cargo bench -p hemopinn-models --bench forward` (add `-- --quick` to skip the uniform
//! reymond96 reference solve).

use hemopinn_models::Tree;
use hemopinn_models::metrics::ClinicalMetrics;
use hemopinn_models::patient::Patient;
use hemopinn_models::patient::scaling::patient_tree;
use hemopinn_models::solver::{GridMode, Solution, Solver, SolverConfig};

fn solve(tree: &Tree, grid: GridMode) -> Solution {
    let cfg = SolverConfig {
        grid,
        ..Default::default()
    };
    Solver::new(tree, &cfg).unwrap().run_periodic(&mut |_| true).unwrap()
}

fn report(name: &str, grid: GridMode, repeats: usize) -> Solution {
    let tree = Tree::named_or_file(name).unwrap();
    let mut times = Vec::new();
    let mut last = None;
    for _ in 0..repeats {
        let sol = solve(&tree, grid);
        times.push(sol.wall_time_s);
        last = Some(sol);
    }
    let sol = last.unwrap();
    times.sort_by(f64::total_cmp);
    let median = times[times.len() / 2];
    let m = ClinicalMetrics::of(&tree, &sol);
    println!(
        "{name:14} {grid:?}: median {median:.3} s over {repeats} (min {:.3}); cells {}, steps/cycle {}, cycles {} (+ coarse warm start), \
         total steps {}, cell updates {:.1}M, {:.1} ns/cell update; cSBP {:.2} mmHg",
        times[0],
        sol.total_cells(),
        sol.steps_per_cycle,
        sol.cycles,
        sol.total_steps,
        sol.cell_updates as f64 / 1e6,
        median * 1e9 / sol.cell_updates as f64,
        m.central.sbp_mmhg
    );
    sol
}

fn max_diff_mmhg(a: &Solution, b: &Solution, label: &str) -> f64 {
    let (ta, tb) = (a.trace_labelled(label).unwrap(), b.trace_labelled(label).unwrap());
    ta.p_pa
        .iter()
        .zip(&tb.p_pa)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
        / 133.322_387_415
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    report("boileau_ibif", GridMode::Uniform, 5);
    report("boileau_uta", GridMode::Uniform, 5);
    report("reymond8", GridMode::WaveSpeed, 5);
    let ws = report("reymond96", GridMode::WaveSpeed, 3);
    let tree = Tree::named_or_file("reymond96").unwrap();
    let mut times = Vec::new();
    for _ in 0..5 {
        let t0 = std::time::Instant::now();
        let net = hemopinn_models::linear::LinearNetwork::new(&tree, None);
        let sol = net.periodic(25);
        std::hint::black_box(&sol.harmonics);
        times.push(t0.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    println!(
        "linear solver, reymond96, 25 harmonics (+ DC): median {:.2} ms over 5",
        times[2] * 1e3
    );
    patient_trees();
    if !quick {
        let uni = report("reymond96", GridMode::Uniform, 1);
        for site in ["aortic_root", "cuff", "radial", "carotid", "femoral"] {
            println!(
                "  wave-speed vs uniform grid, max |dP| at {site}: {:.3} mmHg",
                max_diff_mmhg(&ws, &uni, site)
            );
        }
    }
}

/// A patient's `reymond8` (`patient_tree`): the first build of each patient solves its full
/// tree for the lumped outlets' R_T, a second build of the same tree is the process's cache.
fn patient_trees() {
    let full = Tree::named_or_file("reymond96").unwrap();
    let cut = Tree::named_or_file("reymond8").unwrap();
    let toml = |id: &str, age: f64, sex: &str, hr: f64, pwv: f64, sbp: f64, dbp: f64| {
        let text = format!(
            "schema_version = 1\nid = \"{id}\"\nage_years = {age}\nsex = \"{sex}\"\nheight_m = 1.70\n\
             heart_rate_bpm = {hr}\ncfpwv_m_s = {pwv}\ncuff_sbp_mmhg = {sbp}\ncuff_dbp_mmhg = {dbp}\n"
        );
        Patient::from_toml(id, &text).unwrap()
    };
    let patients = [
        Patient::default_patient(),
        toml("young_29m", 29.0, "male", 52.0, 6.1, 122.0, 72.0),
        toml("stiff_74f", 74.0, "female", 70.0, 15.5, 196.0, 58.0),
    ];
    for p in &patients {
        let time = || {
            let t0 = std::time::Instant::now();
            std::hint::black_box(patient_tree(&full, &cut, p, 1.0, 1.0, None).unwrap());
            t0.elapsed().as_secs_f64()
        };
        let (first, again) = (time(), time());
        println!(
            "patient tree reymond8@{}: first build {first:.2} s (its full-tree solve), again {:.2} ms (cached)",
            p.id,
            again * 1e3
        );
    }
}
