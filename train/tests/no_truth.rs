//! No truth near the inverse: a clinical-mode answer is the same, bit for bit, whether or not
//! the patient file carries `[known]` values (a cohort subject's truth, or a clinical
//! reference), for both methods. Validation mode reads the known Windkessels by design and
//! must differ: that shows the `[known]` values below are ones an inverse could leak.

use hemopinn_models::patient::{Known, Patient};
use hemopinn_train::classical::default_max_iters;
use hemopinn_train::inversion::{Request, invert_classical, train_on};
use hemopinn_train::pretrained::initial_point;
use hemopinn_train::problem::Mode;
use hemopinn_train::trainer::{Evaluator, Unmonitored};

/// The default patient with `[known]` values far from its prior (SV 40% above it, resistance
/// halved, compliance doubled).
fn with_truth() -> Patient {
    let mut p = Patient::default_patient();
    p.known = Some(Known {
        co_l_min: Some(9.1),
        sv_ml: Some(134.0),
        csbp_mmhg: Some(150.0),
        cdbp_mmhg: Some(70.0),
        lambda_rt: Some(0.5),
        lambda_ct: Some(2.0),
    });
    p
}

#[test]
fn a_clinical_request_holds_no_truth() {
    let request = Request::new(with_truth(), Mode::Clinical);
    assert_eq!(request.patient.known, None);
    let (problem, _) = request.problem().unwrap();
    assert_eq!(problem.patient().known, None);
    // Validation mode keeps them: its Windkessels are the known ones.
    let validation = Request::new(with_truth(), Mode::Validation);
    assert!(validation.patient.known.is_some());
}

#[test]
fn classical_clinical_answer_is_bit_identical_with_and_without_known() {
    let max_iters = default_max_iters(Mode::Clinical);
    // Everything but the wall time.
    let answer = |patient: Patient| {
        let mut r = invert_classical(&Request::new(patient, Mode::Clinical), max_iters).unwrap();
        r.result.wall_s = 0.0;
        r
    };
    let (with, without) = (answer(with_truth()), answer(Patient::default_patient()));
    assert_eq!(with.result, without.result);
    let c = &with.result.clinical;
    println!(
        "classical clinical, with and without [known]: CO {:.4} L/min, cSBP {:.3} mmHg, lambda_RT {:.4}, lambda_CT {:.4}",
        c.co_l_min, c.central.sbp_mmhg, c.lambdas.rt, c.lambdas.ct
    );
    // Its validation answer does read them (lambda_RT 0.5, lambda_CT 2 instead of the prior).
    let validation = |patient: Patient| {
        invert_classical(&Request::new(patient, Mode::Validation), max_iters)
            .unwrap()
            .result
    };
    assert_ne!(
        validation(with_truth()).clinical,
        validation(Patient::default_patient()).clinical
    );
}

#[test]
fn pinn_clinical_training_is_bit_identical_with_and_without_known() {
    let short = |patient: Patient| {
        let mut request = Request::new(patient, Mode::Clinical);
        request.schedule.rprop = 5;
        request.schedule.ssbroyden = 10;
        let (problem, scaling) = request.problem().unwrap();
        let x0 = initial_point(&problem).unwrap();
        let fit = train_on(
            problem,
            scaling,
            x0,
            0,
            &request.schedule,
            &mut Unmonitored,
            &Evaluator::Alone,
        );
        (fit.problem.clinical(&fit.trained.x), fit.trained.x)
    };
    let (with, without) = (short(with_truth()), short(Patient::default_patient()));
    assert_eq!(with.1, without.1, "the trained parameters differ");
    assert_eq!(with.0, without.0);
}
