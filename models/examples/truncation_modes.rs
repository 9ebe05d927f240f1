//! The truncation's error as the inverse methods meet it (issue 20): for every patient file in
//! `DIR/patients`, the full `reymond96` scaled to the patient at its known multipliers and
//! stroke volume (the cohort's truth) against three `reymond8` trees:
//! - `same`: built at the known multipliers and SV (what `truncation_cohort` compares);
//! - `validation`: built at the known multipliers and the prior SV, then its inflow scaled to
//!   the known SV (lambda_u), as validation mode's model is at the true lambda_u;
//! - `clinical`: built at the prior (lambda = 1, prior SV), then lambda_u, lambda_RT and
//!   lambda_CT applied as the inverse methods apply them (R_T x lambda_RT with R1 capped at 0.9
//!   R_T, C x lambda_CT), as clinical mode's model is at the true parameters.
//!
//! Prints truncated minus full (mmHg) per patient and mode, then per mode the mean, mean
//! absolute and worst difference of each quantity.
//!
//!     cargo run --release -p hemopinn-models --example truncation_modes -- DIR [TREE]
//!
//! TREE: the truncated tree (built-in id or file; default the built-in `reymond8`).

use hemopinn_models::Tree;
use hemopinn_models::cohort::{patient_files, solver_config};
use hemopinn_models::patient::Patient;
use hemopinn_models::patient::scaling::{patient_tree, patient_tree_known};
use hemopinn_models::tree::capped_resistances;
use hemopinn_models::truncation_check::{QUANTITIES, site_pressures, summarise};

type Error = Box<dyn std::error::Error>;

/// `tree` with its inflow x `u` and its outlets' R_T x `rt`, C x `ct` (the inverse methods'
/// rule, `hemopinn_inverse::lambdas::scaled_tree`).
fn with_multipliers(tree: &Tree, u: f64, rt: f64, ct: f64) -> Tree {
    let mut t = tree.clone();
    t.inflow = t.inflow.scaled(u);
    for w in &mut t.windkessels {
        (w.r1_pa_s_m3, w.r2_pa_s_m3) = capped_resistances(w.r1_pa_s_m3, rt * w.total_resistance());
        w.c_m3_pa *= ct;
    }
    t
}

fn main() -> Result<(), Error> {
    let mut args = std::env::args().skip(1);
    let dir = args
        .next()
        .ok_or("usage: truncation_modes DIR [TREE] (a cohort folder with patients/*.toml)")?;
    let truncated = args.next().unwrap_or_else(|| "reymond8".into());
    let files = patient_files(std::path::Path::new(&dir))?;
    let full = Tree::named_or_file("reymond96")?;
    let cut = Tree::named_or_file(&truncated)?;
    let cfg = solver_config(&full);
    const MODES: [&str; 3] = ["same", "validation", "clinical"];
    println!("patient,mode,{}", QUANTITIES.join(","));
    let mut rows: Vec<Vec<[f64; 6]>> = vec![Vec::new(); MODES.len()];
    for f in &files {
        let p = Patient::load(f)?;
        let truth = site_pressures(&patient_tree_known(&full, &full, &p)?.0, &cfg)?;
        let (lrt, lct) = p.known_lambdas();
        let sv = p.known_sv_ml().ok_or("the patient file has no known SV or CO")?;
        let same = patient_tree_known(&full, &cut, &p)?.0;
        let (at_known, s) = patient_tree(&full, &cut, &p, lrt, lct, None)?;
        let lu = sv / s.sv_prior_ml;
        let validation = with_multipliers(&at_known, lu, 1.0, 1.0);
        let clinical = with_multipliers(&patient_tree(&full, &cut, &p, 1.0, 1.0, None)?.0, lu, lrt, lct);
        for (k, tree) in [same, validation, clinical].iter().enumerate() {
            let m = site_pressures(tree, &cfg)?;
            let d: [f64; 6] = std::array::from_fn(|i| m[i] - truth[i]);
            let cells: Vec<String> = d.iter().map(|v| format!("{v:+.2}")).collect();
            println!("{},{},{}", p.id, MODES[k], cells.join(","));
            rows[k].push(d);
        }
    }
    println!("\nmode,quantity,mean,mean |d|,worst");
    for (mode, rows) in MODES.iter().zip(&rows) {
        for (name, [mean, mean_abs, worst]) in QUANTITIES.iter().zip(summarise(rows)) {
            println!("{mode},{name},{mean:+.2},{mean_abs:.2},{worst:+.2}");
        }
    }
    Ok(())
}
