//! Complete default inverse solves against the forward 1-D solver on the same patient-scaled
//! `reymond8` tree:
//! - the README's main job, the embedded default patient's own reading (128/80 mmHg, which the
//!   model with fixed Windkessels cannot meet exactly): the answer must be a solution of its
//!   equations (the physics check) and agree with the classical inverse of the same tree;
//! - a reading made by the forward solver at a known stroke volume 15% above the prior: the
//!   PINN, started from the prior, must recover CO and cSBP;
//! - clinical mode on the default patient: the PINN's answer must be the classical baseline's
//!   posterior mode (docs/posterior.md).
//!
//! Prints the figures.

use hemopinn_models::patient::Patient;
use hemopinn_train::check::{MASS_TOLERANCE, RESOLVE_TOLERANCE_MMHG};
use hemopinn_train::classical::{DEFAULT_MAX_ITERS, default_max_iters};
use hemopinn_train::compare::{field_errors, forward_truth};
use hemopinn_train::inversion::{Memory, PinnAnswer, Plan, Refine, Request, invert, invert_classical};
use hemopinn_train::network::Precision;
use hemopinn_train::pretrained::initial_point;
use hemopinn_train::problem::Init;
use hemopinn_train::problem::{LAMBDA_CT_BOUNDS, LAMBDA_RT_BOUNDS, LAMBDA_U_BOUNDS, Mode, Problem, Settings};
use hemopinn_train::trainer::{Schedule, Unmonitored, train};

/// The PINN's answer to `request` through the pipeline, refined as `refine` says.
fn pinn(request: &Request, refine: Refine) -> PinnAnswer {
    let plan = Plan {
        refine,
        ..Plan::pinn(request.mode)
    };
    invert(request, &plan, &mut Memory(Unmonitored))
        .unwrap()
        .into_pinn()
        .unwrap()
}

/// Largest accepted relative CO difference from the classical inverse of the same tree.
const CO_AGREEMENT: f64 = 0.01;

/// Largest accepted cSBP difference from the classical inverse, mmHg (issue 17; measured
/// +0.60 mmHg on this patient with lambda_u by projection, BENCHMARKS.md; +1.17 since the
/// lumped outlets carry their waves, scaling revision 5, whose 15 harmonics the fields must
/// carry too).
const CSBP_AGREEMENT_MMHG: f64 = 1.5;

#[test]
fn default_patient_answer_obeys_its_equations_and_agrees_with_the_classical_inverse() {
    // From a Xavier draw (the shipped network was trained on this patient's reading: starting
    // from it would start at the answer's fields), as the pre-trained network itself is made.
    let mut request = Request::new(Patient::default_patient(), Mode::Validation);
    request.settings.init = Init::Xavier;
    request.schedule = Schedule::default_for(Init::Xavier);
    let pinn = pinn(&request, Refine::OFF);
    let classical = invert_classical(&request, DEFAULT_MAX_ITERS).unwrap().result;
    let a = &pinn.assessment;
    let (p, c) = (&a.clinical, &classical.clinical);
    let physics = &a.physics_check;
    let co_rel = (p.co_l_min - c.co_l_min) / c.co_l_min;
    let csbp = p.central.sbp_mmhg - c.central.sbp_mmhg;
    println!(
        "default patient: PINN CO {:.3} L/min, cSBP {:.2}, cuff {:.1}/{:.1}; classical CO {:.3} ({:+.2}%), cSBP {:.2} ({csbp:+.2}), \
         cuff {:.1}/{:.1}; mass defect {:.3}% at {}; re-solve RMS {}; PDE ratio {:.2}; {:.0} s",
        p.co_l_min,
        p.central.sbp_mmhg,
        p.cuff.sbp_mmhg,
        p.cuff.dbp_mmhg,
        c.co_l_min,
        100.0 * co_rel,
        c.central.sbp_mmhg,
        c.cuff.sbp_mmhg,
        c.cuff.dbp_mmhg,
        100.0 * physics.mass.worst,
        physics.mass.worst_at,
        physics.resolve.rms_by_site(),
        a.fit_check.pde_ratio,
        pinn.wall_s
    );
    assert!(physics.mass.worst <= MASS_TOLERANCE, "{:?}", physics.mass);
    assert!(
        physics.resolve.worst_rms_mmhg <= RESOLVE_TOLERANCE_MMHG,
        "{:?}",
        physics.resolve
    );
    assert!(a.trusted(), "{:?}", a.fit_check);
    assert!(
        co_rel.abs() <= CO_AGREEMENT,
        "CO {:.2}% from the classical inverse",
        100.0 * co_rel
    );
    assert!(
        csbp.abs() <= CSBP_AGREEMENT_MMHG,
        "cSBP {csbp:+.2} mmHg from the classical inverse"
    );
}

#[test]
fn default_patient_inverse_recovers_co_and_csbp() {
    let patient = Patient::default_patient();
    let (prior, _) = Problem::for_patient(&patient, Mode::Forward, Settings::default()).unwrap();
    let lambda_true = 1.15;
    let truth = forward_truth(&prior, lambda_true).unwrap();
    let cuff = truth.cuff();
    let measured = Patient {
        cuff_sbp_mmhg: cuff.sbp_mmhg,
        cuff_dbp_mmhg: cuff.dbp_mmhg,
        ..patient
    };
    let problem = Problem::new(
        prior.tree.clone(),
        &measured,
        Mode::Validation,
        Settings::default(),
        1.0,
    )
    .unwrap();
    // From the shipped network (trained on the default reading, not this one) with the default
    // schedule, as `invert` runs.
    let x0 = initial_point(&problem).unwrap();
    let trained = train(&problem, x0, 0, &Schedule::default(), &mut Unmonitored);
    let c = problem.clinical(&trained.x);
    let e = field_errors(&problem, &trained.x, &truth);
    let m = &truth.metrics;
    let co_err = (c.co_l_min - m.co_l_min) / m.co_l_min;
    let csbp_err = c.central.sbp_mmhg - m.central.sbp_mmhg;
    println!(
        "inverse, default patient: CO {:.3} vs {:.3} L/min ({:+.2}%), cSBP {:.2} vs {:.2} mmHg ({csbp_err:+.2}), \
         cuff {:.2}/{:.2} vs {:.2}/{:.2}; field L2 P {:.3}% Q {:.2}% (worst probe {:.2}% / {:.2}%); \
         loss {:.3e}, {:?}, {} iterations, {} evaluations, {:.1} s",
        c.co_l_min,
        m.co_l_min,
        100.0 * co_err,
        c.central.sbp_mmhg,
        m.central.sbp_mmhg,
        c.cuff.sbp_mmhg,
        c.cuff.dbp_mmhg,
        cuff.sbp_mmhg,
        cuff.dbp_mmhg,
        100.0 * e.pressure,
        100.0 * e.flow,
        100.0 * e.worst_probe_pressure,
        100.0 * e.worst_probe_flow,
        trained.loss,
        trained.reason,
        trained.records.len(),
        trained.evaluations,
        trained.wall_s
    );
    assert!(co_err.abs() <= 0.03, "CO error {:.2}%", 100.0 * co_err);
    assert!(csbp_err.abs() <= 3.0, "cSBP error {csbp_err:.2} mmHg");
    assert!(e.pressure <= 0.02, "pressure L2 {:.3}%", 100.0 * e.pressure);
    assert!(e.flow <= 0.10, "flow L2 {:.2}%", 100.0 * e.flow);
}

/// The frozen model's plain-Rust evaluation equals the training crate's on the same weights.
#[test]
fn frozen_model_matches_the_training_evaluation() {
    // At the reference precision: the frozen model evaluates in f64 and is compared to f64
    // rounding (an f32 problem's fields differ from it by f32 rounding: 9e-5 relative at
    // most, measured on these points).
    let settings = Settings {
        precision: Precision::F64,
        ..Settings::default()
    };
    let (p, _) = Problem::for_patient(&Patient::default_patient(), Mode::Clinical, settings).unwrap();
    let mut x = p.initial();
    for (i, v) in x.iter_mut().enumerate() {
        *v += 0.1 * ((i as f64) * 1.3).cos();
    }
    let frozen = p.freeze(&x, serde_json::json!({}));
    let n = 400;
    let vessel: Vec<usize> = (0..n).map(|i| i % 8).collect();
    let xi: Vec<f64> = (0..n).map(|i| (i as f64 * 0.377).fract()).collect();
    let t: Vec<f64> = (0..n).map(|i| (i as f64 * 0.123).fract() * frozen.period_s).collect();
    let fields = p.fields(&x, &vessel, &xi, &t);
    let mut worst: f64 = 0.0;
    for i in 0..n {
        let f = frozen
            .evaluate(vessel[i], xi[i] * frozen.vessels[vessel[i]].length_m, t[i])
            .unwrap();
        for (a, b) in [f.u, f.p, f.a, f.q].iter().zip(fields[i]) {
            worst = worst.max((a - b).abs() / b.abs().max(1e-12));
        }
    }
    assert!(worst <= 1e-12, "worst relative difference {worst:e}");
}

#[test]
fn default_patient_clinical_answer_is_the_classical_posterior_mode() {
    // Clinical mode (issue 18): both methods estimate the mode of the same posterior
    // (docs/posterior.md); measured CO 3.718 / 3.720 L/min, cSBP 120.6 / 120.5 mmHg,
    // multipliers equal to 0.1% (BENCHMARKS.md).
    let request = Request::new(Patient::default_patient(), Mode::Clinical);
    let pinn = pinn(&request, Refine::OFF);
    let classical = invert_classical(&request, default_max_iters(Mode::Clinical))
        .unwrap()
        .result;
    let a = &pinn.assessment;
    let (p, c) = (&a.clinical, &classical.clinical);
    let co_rel = (p.co_l_min - c.co_l_min) / c.co_l_min;
    let csbp = p.central.sbp_mmhg - c.central.sbp_mmhg;
    println!(
        "default patient, clinical: PINN lambdas {:?}, CO {:.3}, cSBP {:.2}; classical {:?}, CO {:.3} ({:+.2}%), cSBP {:.2} ({csbp:+.2}); {}",
        p.lambdas,
        p.co_l_min,
        p.central.sbp_mmhg,
        c.lambdas,
        c.co_l_min,
        100.0 * co_rel,
        c.central.sbp_mmhg,
        a.uncertainty.describe()
    );
    assert!(a.trusted(), "{:?}", a.physics_check);
    assert!(co_rel.abs() <= CO_AGREEMENT, "CO {co_rel:+e}");
    assert!(csbp.abs() <= CSBP_AGREEMENT_MMHG, "cSBP {csbp:+} mmHg");
    let bounds = [LAMBDA_U_BOUNDS, LAMBDA_RT_BOUNDS, LAMBDA_CT_BOUNDS];
    for ((pv, cv), (lo, hi)) in [
        (p.lambdas.u, c.lambdas.u),
        (p.lambdas.rt, c.lambdas.rt),
        (p.lambdas.ct, c.lambdas.ct),
    ]
    .into_iter()
    .zip(bounds)
    {
        assert!((pv / cv - 1.0).abs() < 0.01, "multiplier {pv} against {cv}");
        assert!(
            pv > 1.05 * lo && pv < hi / 1.05,
            "multiplier {pv} near a bound of [{lo}, {hi}]"
        );
    }
    let u = &a.uncertainty;
    assert!(u.co_l_min.covers(p.co_l_min) && u.central_sbp_mmhg.covers(p.central.sbp_mmhg));
}

#[test]
fn a_refinement_starts_from_the_first_network() {
    // Six iterations from a Xavier draw are no solution: the first fit is refined. Trained
    // again at 64 points per vessel for the same six iterations, the refinement that starts
    // from the first network has twelve iterations behind it and the one from scratch six,
    // on the same design (same seed): the first must fit its equations better (measured: loss
    // 0.649 against 1.030; the two would be equal if the start were ignored).
    let mut request = Request::new(Patient::default_patient(), Mode::Validation);
    request.settings.init = Init::Xavier;
    request.schedule = Schedule {
        rprop: 3,
        ssbroyden: 3,
        ..Schedule::default_for(Init::Xavier)
    };
    let warm = pinn(
        &request,
        Refine {
            points: 64,
            from_first: true,
        },
    );
    let cold = pinn(
        &request,
        Refine {
            points: 64,
            from_first: false,
        },
    );
    assert!(
        warm.rejected.is_some() && cold.rejected.is_some(),
        "both first fits are refined"
    );
    assert_eq!((warm.interior_points, cold.interior_points), (64, 64));
    let (w, c) = (warm.assessment.loss, cold.assessment.loss);
    println!("refined from the first network: loss {w:.3e}; from scratch: {c:.3e}");
    assert!(w < 0.8 * c, "warm {w:e} against cold {c:e}");
}
