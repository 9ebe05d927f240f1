//! The self-consistent tree (issue 51, item 4) on the stiff, hypertensive 72-year-old
//! example patient (`models/patients/elderly_hypertensive.toml`, cfPWV 12.5 m/s, 162/84
//! mmHg), the classical method in clinical mode: on the tree fitted at the prior the full 96-artery tree at the
//! answer is more than 1 mmHg off the answer; after refitting the tree at the answer and
//! inverting again until CO moves < 0.5% and cSBP < 0.5 mmHg, it is within 1 mmHg.
//! The posterior is the model's own family's (no model-form term): with the term the answer
//! stays nearer the prior, and the prior's tree is then only 0.95 mmHg off at it.
//!
//! Prints the refits.

use hemopinn_models::patient::Patient;
use hemopinn_train::classical::default_max_iters;
use hemopinn_train::inversion::self_consistent::{
    FULL_TREE_TOLERANCE_MMHG, FullTreeCheck, Refittable, Settled, classical_fixed_point, fit_point,
};
use hemopinn_train::inversion::{Request, invert_classical};
use hemopinn_train::problem::Mode;

#[test]
fn the_classical_answer_on_its_refitted_tree_is_a_solution_of_the_full_tree() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../models/patients/elderly_hypertensive.toml"
    );
    let patient = Patient::load(std::path::Path::new(path)).unwrap();
    let mut request = Request::new(patient, Mode::Clinical);
    request.settings.prior.pulse_log_sd = 0.0;
    let iters = default_max_iters(Mode::Clinical);
    let on_prior = invert_classical(&request, iters).unwrap();
    let first = on_prior.clinical();
    let before = FullTreeCheck::of(
        on_prior.problem().patient(),
        fit_point(on_prior.problem(), &first),
        &first,
    )
    .unwrap();
    let (fit, c) = classical_fixed_point(on_prior, iters, &Settled::default()).unwrap();
    let last = fit.clinical();
    println!(
        "prior's tree: CO {:.3} L/min, cSBP {:.2} mmHg; full tree at that answer minus it: cuff {:+.2}/{:+.2}, central {:+.2}/{:+.2} mmHg",
        first.co_l_min,
        first.central.sbp_mmhg,
        before.cuff_sbp_mmhg,
        before.cuff_dbp_mmhg,
        before.central_sbp_mmhg,
        before.central_dbp_mmhg
    );
    for (k, r) in c.refits.iter().enumerate() {
        println!("refit {}: {}", k + 1, r.describe());
    }
    let f = c.full_tree;
    println!(
        "settled {} after {} refits: full tree minus answer: cuff {:+.2}/{:+.2}, central {:+.2}/{:+.2} mmHg; {} forward solves, {:.1} s",
        c.settled,
        c.refits.len(),
        f.cuff_sbp_mmhg,
        f.cuff_dbp_mmhg,
        f.central_sbp_mmhg,
        f.central_dbp_mmhg,
        fit.result.forward_solves,
        fit.result.wall_s
    );
    assert!(before.worst_mmhg() > FULL_TREE_TOLERANCE_MMHG, "{before:?}");
    assert!(c.settled && c.refits.len() <= Settled::default().max_refits);
    assert!(f.within(), "{f:?}");
    assert!((last.co_l_min - c.refits.last().unwrap().co_l_min).abs() < 1e-12);
}
