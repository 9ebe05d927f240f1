//! The self-consistent tree on the default patient and the three example patients
//! (`models/patients/*.toml`), clinical mode, both methods: the answer on the tree fitted at
//! the prior and after the refits, and the full 96-artery tree at each answer minus the
//! answer's cuff and central SBP/DBP (issue 51, item 4).
//!
//! `cargo run --release -p hemopinn-train --example self_consistency`

use hemopinn_models::patient::Patient;
use hemopinn_train::TrainError;
use hemopinn_train::classical::default_max_iters;
use hemopinn_train::inversion::self_consistent::{
    FullTreeCheck, Refittable, SelfConsistency, Settled, classical_fixed_point, fit_point, pinn_fixed_point,
};
use hemopinn_train::inversion::{Memory, Plan, Request, invert, invert_classical};
use hemopinn_train::problem::Mode;
use hemopinn_train::trainer::{Evaluator, Unmonitored};

/// The full tree at `answer` minus it, as one cell: cuff SBP/DBP, central SBP/DBP.
fn cells(f: &FullTreeCheck) -> String {
    format!(
        "{:+.2}/{:+.2}, {:+.2}/{:+.2}",
        f.cuff_sbp_mmhg, f.cuff_dbp_mmhg, f.central_sbp_mmhg, f.central_dbp_mmhg
    )
}

/// The first answer and its full-tree check, as table cells.
fn before(first: &impl Refittable) -> Result<String, TrainError> {
    let a = first.clinical();
    let f = FullTreeCheck::of(first.problem().patient(), fit_point(first.problem(), &a), &a)?;
    Ok(format!("{:.3} / {:.1} | {}", a.co_l_min, a.central.sbp_mmhg, cells(&f)))
}

/// The refits and the last answer, as table cells.
fn after(c: &SelfConsistency, last: &impl Refittable, wall_s: f64) -> String {
    let b = last.clinical();
    format!(
        "{} | {:.3} / {:.1} | {} | {wall_s:.0} s",
        c.refits.len(),
        b.co_l_min,
        b.central.sbp_mmhg,
        cells(&c.full_tree)
    )
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/patients");
    let settled = Settled::default();
    println!(
        "| patient | method | prior's tree: CO / cSBP | full - answer (cuff, central SBP/DBP) | refits | refitted: CO / cSBP | full - answer | time |\n|---|---|---|---|---|---|---|---|"
    );
    for name in ["default", "elderly_hypertensive", "high_hr", "young_low_hr"] {
        let patient = Patient::load(&dir.join(format!("{name}.toml")))?;
        let request = Request::new(patient, Mode::Clinical);
        let iters = default_max_iters(Mode::Clinical);
        let first = invert_classical(&request, iters)?;
        let was = before(&first)?;
        let (last, c) = classical_fixed_point(first, iters, &settled)?;
        println!(
            "| {name} | classical | {was} | {} |",
            after(&c, &last, last.result.wall_s)
        );
        let first = invert(&request, &Plan::pinn(Mode::Clinical), &mut Memory(Unmonitored))?
            .into_pinn()
            .expect("the PINN's plan answers with a PINN");
        let was = before(&first)?;
        let (last, c) = pinn_fixed_point(first, &request.schedule, &settled, &Evaluator::Alone)?;
        println!("| {name} | pinn | {was} | {} |", after(&c, &last, last.wall_s));
    }
    Ok(())
}
