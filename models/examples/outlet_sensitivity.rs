//! How a patient's truncated tree's pressures answer its lumped outlets (issue 20): the
//! patient's `reymond8` and `reymond96` (known multipliers and stroke volume, as the cohort's
//! truth was made) are solved with the cohort's solver settings; then each lumped outlet's R1
//! (R_T held) and C are changed one at a time and the truncated tree solved again.
//!
//!     cargo run --release -p hemopinn-models --example outlet_sensitivity -- PATIENT [ROOT]
//!
//! Prints truncated minus full (central SBP, DBP, cuff SBP, DBP; mmHg), then for each lumped
//! outlet the change that R1 x 1.5 and C x 0.7 make. With ROOT (the removed vessel an outlet
//! stands for, e.g. 9 for the ulnar forearm), a grid of R1 and C factors for that outlet
//! instead, each row truncated minus full.

use hemopinn_models::Tree;
use hemopinn_models::cohort::solver_config;
use hemopinn_models::metrics::ClinicalMetrics;
use hemopinn_models::patient::Patient;
use hemopinn_models::patient::scaling::patient_tree_known;
use hemopinn_models::solver::{Solver, SolverConfig};

type Error = Box<dyn std::error::Error>;

/// Central SBP, DBP and cuff SBP, DBP of `tree`'s periodic solution, mmHg.
fn pressures(tree: &Tree, cfg: &SolverConfig) -> Result<[f64; 4], Error> {
    let solution = Solver::new(tree, cfg)?.run_periodic(&mut |_| true)?;
    let m = ClinicalMetrics::of(tree, &solution);
    let cuff = m.cuff.ok_or("the tree has no cuff site")?;
    Ok([m.central.sbp_mmhg, m.central.dbp_mmhg, cuff.sbp_mmhg, cuff.dbp_mmhg])
}

/// `tree` with outlet `k`'s R1 times `r1` (R_T held) and C times `c`.
fn changed(tree: &Tree, k: usize, r1: f64, c: f64) -> Result<Tree, Error> {
    let mut spec = tree.to_spec();
    let w = &mut spec.windkessels[k];
    let total = w.r1_pa_s_m3 + w.r2_pa_s_m3;
    w.r1_pa_s_m3 *= r1;
    w.r2_pa_s_m3 = total - w.r1_pa_s_m3;
    w.c_m3_pa *= c;
    Ok(Tree::from_spec(spec, tree.inflow.clone())?)
}

fn minus(a: [f64; 4], b: [f64; 4]) -> String {
    let d: Vec<String> = a.iter().zip(b).map(|(x, y)| format!("{:+6.2}", x - y)).collect();
    d.join(" ")
}

fn main() -> Result<(), Error> {
    let mut args = std::env::args().skip(1);
    let file = args
        .next()
        .ok_or("usage: outlet_sensitivity PATIENT [ROOT] (a patient file)")?;
    let root: Option<u32> = args.next().map(|r| r.parse()).transpose()?;
    let patient = Patient::load(std::path::Path::new(&file))?;
    let full = Tree::named_or_file("reymond96")?;
    let cut = Tree::named_or_file("reymond8")?;
    let cfg = solver_config(&full);
    let truth = pressures(&patient_tree_known(&full, &full, &patient)?.0, &cfg)?;
    let (tree, _) = patient_tree_known(&full, &cut, &patient)?;
    let base = pressures(&tree, &cfg)?;
    println!("{}: central SBP, DBP, cuff SBP, DBP (mmHg)", patient.id);
    println!("{:<48} {:.2?}\n{:<48} {:.2?}", "full", truth, "truncated", base);
    println!("{:<48} {}", "truncated - full", minus(base, truth));
    let lumped = |k: &usize| tree.windkessels[*k].removed_root.is_some();
    match root {
        None => {
            for k in (0..tree.windkessels.len()).filter(lumped) {
                for (label, r1, c) in [("R1 x 1.5", 1.5, 1.0), ("C x 0.7", 1.0, 0.7)] {
                    let p = pressures(&changed(&tree, k, r1, c)?, &cfg)?;
                    let name = format!("{} {label}: change", tree.windkessels[k].name);
                    println!("{name:<48} {}", minus(p, base));
                }
            }
        }
        Some(r) => {
            let k = (0..tree.windkessels.len())
                .find(|k| tree.windkessels[*k].removed_root == Some(r))
                .ok_or_else(|| format!("no lumped outlet stands for removed vessel {r}"))?;
            for r1 in [0.5, 0.7, 1.0, 1.4] {
                for c in [0.3, 0.45, 0.6, 0.8, 1.0] {
                    let p = pressures(&changed(&tree, k, r1, c)?, &cfg)?;
                    let name = format!("R1 x {r1}, C x {c}: truncated - full");
                    println!("{name:<48} {}", minus(p, truth));
                }
            }
        }
    }
    Ok(())
}
