//! The truncation's error over a cohort (issue 20): every patient file in `DIR/patients`
//! (`hemopinn cohort generate`), `reymond8` against `reymond96`, both scaled to the patient
//! with its known multipliers and stroke volume and solved with the cohort's solver settings.
//! Prints one row per patient, then the mean, mean absolute and worst difference of each
//! quantity.
//!
//!     cargo run --release -p hemopinn-models --example truncation_cohort -- DIR [TREE]
//!
//! TREE: the truncated tree (built-in id or file; default the built-in `reymond8`).

use hemopinn_models::Tree;
use hemopinn_models::cohort::{patient_files, solver_config};
use hemopinn_models::patient::Patient;
use hemopinn_models::truncation_check::{QUANTITIES, summarise, truncation_difference};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let dir = args
        .next()
        .ok_or("usage: truncation_cohort DIR [TREE] (a cohort folder with patients/*.toml)")?;
    let truncated = args.next().unwrap_or_else(|| "reymond8".into());
    let files = patient_files(std::path::Path::new(&dir))?;
    let full = Tree::named_or_file("reymond96")?;
    let cut = Tree::named_or_file(&truncated)?;
    let cfg = solver_config(&full);
    println!("patient,age,cfpwv,{}", QUANTITIES.join(","));
    let mut rows = Vec::new();
    for f in &files {
        let p = Patient::load(f)?;
        let d = truncation_difference(&full, &cut, &p, &cfg)?.all();
        let cells: Vec<String> = d.iter().map(|v| format!("{v:+.2}")).collect();
        println!("{},{:.0},{:.1},{}", p.id, p.age_years, p.cfpwv_m_s, cells.join(","));
        rows.push(d);
    }
    println!("\nquantity,mean,mean |d|,worst");
    for (name, [mean, mean_abs, worst]) in QUANTITIES.iter().zip(summarise(&rows)) {
        println!("{name},{mean:+.2},{mean_abs:.2},{worst:+.2}");
    }
    Ok(())
}
