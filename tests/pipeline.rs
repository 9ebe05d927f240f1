//! One request, three routes, one answer: `hemopinn invert` (the run folder's sink), the
//! validation study's subject and the pipeline in memory (what the Python bindings call; their
//! own test compares them with the command line) answer bit for bit alike, wall times and run
//! ids aside, for the PINN with its refinement rule and for the classical method.

mod common;

use std::path::Path;

use common::{hemopinn, read_json, stderr, tmp};
use hemopinn_models::patient::{Known, Patient};
use hemopinn_train::classical::default_max_iters;
use hemopinn_train::inversion::{Memory, Method, Outcome, Plan, Refine, Request, invert};
use hemopinn_train::network::Backend;
use hemopinn_train::posterior::Prior;
use hemopinn_train::problem::{Init, Mode, Settings};
use hemopinn_train::study::{Estimate, StudyConfig, StudyMethods, subject};
use hemopinn_train::trainer::{DEFAULT_REDRAW_EVERY, Evaluator, Schedule, Unmonitored};
use serde_json::Value;

/// Interior points per vessel of the second training (a short Xavier run fails its checks).
const REFINE_POINTS: usize = 384;

/// Every leaf of a JSON value but wall times and run ids, with its path.
fn leaves(v: &Value, path: &str, out: &mut Vec<(String, Value)>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                if !k.contains("wall") && k != "run_id" {
                    leaves(x, &format!("{path}.{k}"), out);
                }
            }
        }
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                leaves(x, &format!("{path}[{i}]"), out);
            }
        }
        x => out.push((path.into(), x.clone())),
    }
}

/// Asserts that `a` and `b` hold the same values, bit for bit, wall times and run ids aside.
fn assert_same(what: &str, a: &Value, b: &Value) {
    let (mut x, mut y) = (vec![], vec![]);
    leaves(a, "", &mut x);
    leaves(b, "", &mut y);
    assert!(x.len() > 20, "{what}: only {} values", x.len());
    let differ: Vec<_> = x.iter().zip(&y).filter(|(p, q)| p != q).take(5).collect();
    assert!(
        x.len() == y.len() && differ.is_empty(),
        "{what}: {} against {} values; differing: {differ:?}",
        x.len(),
        y.len()
    );
}

/// The test patient: the default one with a truth the study compares with (the inverse does
/// not read it in validation mode beyond the multipliers, which are the prior's).
fn patient() -> Patient {
    Patient {
        id: "pipeline".into(),
        known: Some(Known {
            co_l_min: Some(5.0),
            csbp_mmhg: Some(120.0),
            lambda_rt: Some(1.0),
            lambda_ct: Some(1.0),
            ..Known::default()
        }),
        ..Patient::default_patient()
    }
}

/// `hemopinn invert` of the patient file with `extra` options; its summary.json.
fn command_line(file: &Path, name: &str, extra: &[&str]) -> Value {
    let dir = tmp(name);
    let d = dir.to_str().unwrap();
    let mut args = vec![
        "invert",
        "--patient",
        file.to_str().unwrap(),
        "--mode",
        "validation",
        "--out",
        d,
    ];
    args.extend(extra);
    let o = hemopinn(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let summary = read_json(&dir.join("summary.json"));
    std::fs::remove_dir_all(&dir).unwrap();
    summary
}

fn json(v: &impl serde::Serialize) -> Value {
    serde_json::to_value(v).unwrap()
}

#[test]
fn the_command_line_the_study_and_the_pipeline_in_memory_give_one_answer() {
    let patient = patient();
    let file = tmp("pipeline-patient.toml");
    std::fs::write(&file, toml::to_string(&patient).unwrap()).unwrap();
    let schedule = Schedule::asked(Init::Xavier, Some(4), Some(8), DEFAULT_REDRAW_EVERY, false);
    let request = Request {
        settings: Settings {
            init: Init::Xavier,
            ..Settings::default()
        },
        schedule,
        ..Request::new(patient.clone(), Mode::Validation)
    };
    let refine = Refine {
        points: REFINE_POINTS,
        from_first: true,
    };
    let memory = |plan: Plan| -> Outcome { invert(&request, &plan, &mut Memory(Unmonitored)).unwrap() };
    let pinn = memory(Plan {
        refine,
        ..Plan::pinn(Mode::Validation)
    });
    let classical = memory(Plan {
        self_consistent: None,
        ..Plan::classical(Mode::Validation)
    });
    // The refinement ran: the first network of 12 iterations from a Xavier draw fails.
    let answer = pinn.pinn().unwrap();
    assert!(answer.rejected.is_some() && answer.interior_points == REFINE_POINTS);
    assert_eq!(
        pinn.summary.pinn.as_ref().unwrap().settings.interior_points,
        REFINE_POINTS
    );

    let points = REFINE_POINTS.to_string();
    let cli_pinn = command_line(
        &file,
        "pipeline-pinn",
        &[
            "--init",
            "xavier",
            "--rprop",
            "4",
            "--iters",
            "8",
            "--refine-points",
            &points,
        ],
    );
    assert_same("PINN: command line against memory", &cli_pinn, &json(&pinn.summary));
    let cli_classical = command_line(
        &file,
        "pipeline-classical",
        &["--method", "classical", "--tree-at-prior"],
    );
    assert_same(
        "classical: command line against memory",
        &cli_classical,
        &json(&classical.summary),
    );

    let config = StudyConfig {
        mode: Mode::Validation,
        methods: StudyMethods::Both,
        schedule,
        interior_points: Settings::default().interior_points,
        refine_points: refine.points,
        refine_from_first: refine.from_first,
        classical_iters: default_max_iters(Mode::Validation),
        prior: Prior::default(),
        init: Init::Xavier,
        use_radial: false,
        precision: Settings::default().precision,
        self_consistent: None,
        backend: Backend::Flex,
    };
    let study = subject(&patient, &config, &Evaluator::Alone).unwrap();
    assert_same(
        "PINN: study against memory",
        &json(study.pinn.as_ref().unwrap()),
        &json(&Estimate::of_pinn(answer)),
    );
    assert_same(
        "classical: study against memory",
        &json(&study.classical),
        &json(&Estimate::of_classical(&classical.classical().unwrap().result)),
    );
    assert_eq!(classical.classical().unwrap().result.clinical.lambdas.rt, 1.0);
    assert_eq!(
        pinn.summary.method,
        Method::Pinn,
        "the PINN's plan answers with the PINN"
    );
    std::fs::remove_file(&file).unwrap();
}
