//! The wgpu (GPU, f32) training backend against burn flex in f32 on the same problem: the loss
//! terms and the gradient at the same parameters, and a short inverse's cardiac output.
//!
//! Runs wherever wgpu finds an adapter: a GPU, or in CI Mesa's software Vulkan device
//! (lavapipe, `mesa-vulkan-drivers`, installed by `.ci/run`). Built only with the `wgpu`
//! feature (`cargo test --release -p hemopinn-train --features wgpu --test wgpu`). The design is
//! reduced to 64 interior points per vessel so that the software device runs it in CI time.
//! Prints the figures.
#![cfg(feature = "wgpu")]

use hemopinn_models::patient::Patient;
use hemopinn_train::TrainError;
use hemopinn_train::compare::forward_truth;
use hemopinn_train::network::{Backend, Precision};
use hemopinn_train::pretrained::initial_point;
use hemopinn_train::problem::{Mode, Problem, Settings};
use hemopinn_train::trainer::{Schedule, Unmonitored, train};

/// Largest accepted relative difference of a loss term between the backends: f32 sums over
/// 1,248 rows in another order (measured on lavapipe: 3e-7 to 1e-5, and 8.7e-5 for the mass
/// term, a balance of cycle means that cancels to 1e-4 of its parts; BENCHMARKS.md).
const TERM_TOLERANCE: f64 = 1e-3;

/// Largest accepted relative L2 difference of the gradients (measured 7.5e-6).
const GRADIENT_TOLERANCE: f64 = 1e-4;

/// Largest accepted relative CO difference after the short inverse (issue 24).
const CO_TOLERANCE: f64 = 0.01;

/// The reduced design, in f32, on `backend`.
fn settings(backend: Backend) -> Settings {
    Settings {
        interior_points: 64,
        boundary_times: 32,
        cuff_times: 32,
        precision: Precision::F32,
        backend,
        ..Settings::default()
    }
}

/// The default patient's tree with the reading the forward solver makes at a stroke volume 15%
/// above the prior (the inverse has to move from the shipped network's answer), and that
/// reading's CO.
fn measured() -> (Patient, hemopinn_models::tree::Tree, f64) {
    let patient = Patient::default_patient();
    let (prior, _) = Problem::for_patient(&patient, Mode::Forward, settings(Backend::Flex)).unwrap();
    let truth = forward_truth(&prior, 1.15).unwrap();
    let cuff = truth.cuff();
    let measured = Patient {
        cuff_sbp_mmhg: cuff.sbp_mmhg,
        cuff_dbp_mmhg: cuff.dbp_mmhg,
        ..patient
    };
    (measured, prior.tree.clone(), truth.metrics.co_l_min)
}

fn problem(backend: Backend) -> Problem {
    let (patient, tree, _) = measured();
    Problem::new(tree, &patient, Mode::Validation, settings(backend), 1.0).unwrap()
}

#[test]
fn wgpu_loss_terms_and_gradient_agree_with_flex_f32() {
    let (flex, gpu) = (problem(Backend::Flex), problem(Backend::Wgpu));
    let x = initial_point(&flex).unwrap();
    let start = std::time::Instant::now();
    let a = flex.evaluate(&x);
    let flex_s = start.elapsed().as_secs_f64();
    let start = std::time::Instant::now();
    let b = gpu.evaluate(&x);
    let first_s = start.elapsed().as_secs_f64();
    let start = std::time::Instant::now();
    let b2 = gpu.evaluate(&x);
    let second_s = start.elapsed().as_secs_f64();
    println!(
        "{} rows; flex f32 {:.3} s, wgpu first evaluation {:.1} s (shader compiles), second {:.3} s",
        flex.points(),
        flex_s,
        first_s,
        second_s
    );
    assert_eq!(b.loss.to_bits(), b2.loss.to_bits(), "wgpu repeats its own value");
    let mut worst_term = 0.0_f64;
    for ((name, p), (_, q)) in a.terms.named().zip(b.terms.named()) {
        let rel = (p - q).abs() / p.abs().max(f64::MIN_POSITIVE);
        println!("  {name}: flex {p:.6e}, wgpu {q:.6e}, relative {rel:.2e}");
        if p != 0.0 || q != 0.0 {
            worst_term = worst_term.max(rel);
        }
    }
    let norm = |v: &[f64]| v.iter().map(|g| g * g).sum::<f64>().sqrt();
    let diff: Vec<f64> = a.gradient.iter().zip(&b.gradient).map(|(p, q)| p - q).collect();
    let grad_rel = norm(&diff) / norm(&a.gradient);
    let loss_rel = (a.loss - b.loss).abs() / a.loss;
    println!("  loss relative {loss_rel:.2e}, worst term {worst_term:.2e}, gradient relative L2 {grad_rel:.2e}");
    assert!(worst_term <= TERM_TOLERANCE, "a term differs by {worst_term:.2e}");
    assert!(grad_rel <= GRADIENT_TOLERANCE, "gradients differ by {grad_rel:.2e}");
}

/// Three patients' loss evaluated as one batch on wgpu (issue 55) against each one's wgpu
/// evaluation alone and its flex f32 evaluation alone, within the tolerances above.
#[test]
fn a_wgpu_batch_of_three_agrees_with_each_problem_alone() {
    let (measured, _, _) = measured();
    let patients = [
        measured.clone(),
        Patient {
            id: "older".into(),
            age_years: 67.0,
            cuff_sbp_mmhg: 152.0,
            cuff_dbp_mmhg: 78.0,
            ..measured.clone()
        },
        Patient {
            id: "younger".into(),
            age_years: 28.0,
            heart_rate_bpm: 72.0,
            ..measured
        },
    ];
    let build = |backend| -> Vec<Problem> {
        patients
            .iter()
            .map(|p| Problem::for_patient(p, Mode::Clinical, settings(backend)).unwrap().0)
            .collect()
    };
    let (flex, gpu) = (build(Backend::Flex), build(Backend::Wgpu));
    let xs: Vec<Vec<f64>> = flex.iter().map(|p| initial_point(p).unwrap()).collect();
    let jobs: Vec<(&Problem, &[f64])> = gpu.iter().zip(&xs).map(|(p, x)| (p, x.as_slice())).collect();
    let start = std::time::Instant::now();
    let together = Problem::evaluate_together(&jobs);
    let batch_s = start.elapsed().as_secs_f64();
    let norm = |v: &[f64]| v.iter().map(|g| g * g).sum::<f64>().sqrt();
    let gap = |a: &hemopinn_train::problem::Evaluation, b: &hemopinn_train::problem::Evaluation| {
        let diff: Vec<f64> = a.gradient.iter().zip(&b.gradient).map(|(p, q)| p - q).collect();
        ((a.loss - b.loss).abs() / a.loss, norm(&diff) / norm(&a.gradient))
    };
    println!("wgpu batch of 3: {batch_s:.2} s (first batched evaluation: shader compiles)");
    for (((f, g), x), t) in flex.iter().zip(&gpu).zip(&xs).zip(&together) {
        let (alone, cpu) = (g.evaluate(x), f.evaluate(x));
        let (loss_own, grad_own) = gap(&alone, t);
        let (loss_cpu, grad_cpu) = gap(&cpu, t);
        println!(
            "  {}: against wgpu alone loss {loss_own:.2e}, gradient {grad_own:.2e} (same bits: {}); against flex f32 loss {loss_cpu:.2e}, gradient {grad_cpu:.2e}",
            g.patient_id,
            alone.gradient == t.gradient && alone.loss == t.loss
        );
        for (rel, what) in [(loss_own, "loss vs wgpu alone"), (loss_cpu, "loss vs flex")] {
            assert!(rel <= TERM_TOLERANCE, "{}: {what} {rel:.2e}", g.patient_id);
        }
        for (rel, what) in [(grad_own, "gradient vs wgpu alone"), (grad_cpu, "gradient vs flex")] {
            assert!(rel <= GRADIENT_TOLERANCE, "{}: {what} {rel:.2e}", g.patient_id);
        }
    }
}

#[test]
fn a_short_wgpu_inverse_reaches_the_flex_f32_cardiac_output() {
    let (_, _, co_true) = measured();
    let schedule = Schedule {
        ssbroyden: 200,
        redraw_every: 100,
        stop_settled: false,
        ..Schedule::default()
    };
    let run = |backend| {
        let p = problem(backend);
        let x0 = initial_point(&p).unwrap();
        let t = train(&p, x0, 0, &schedule, &mut Unmonitored);
        (p.clinical(&t.x).co_l_min, t.loss, t.wall_s)
    };
    let (co_flex, loss_flex, s_flex) = run(Backend::Flex);
    let (co_gpu, loss_gpu, s_gpu) = run(Backend::Wgpu);
    let rel = (co_gpu - co_flex) / co_flex;
    println!(
        "200 SSBroyden2 iterations: flex f32 CO {co_flex:.4} L/min (loss {loss_flex:.3e}, {s_flex:.1} s), \
         wgpu CO {co_gpu:.4} (loss {loss_gpu:.3e}, {s_gpu:.1} s), {:+.3}%; truth {co_true:.4}",
        100.0 * rel
    );
    assert!(rel.abs() <= CO_TOLERANCE, "wgpu CO {:+.2}% from flex", 100.0 * rel);
}

/// Set in the child process of [`without_an_adapter_the_wgpu_backend_is_a_clear_error`].
const CHILD: &str = "HEMOPINN_WGPU_NO_ADAPTER_CHILD";

/// With no Vulkan driver to be found (the loader pointed at a file that does not exist), the
/// wgpu backend is a typed error that names the fix, not a panic inside wgpu. Run in a child
/// process: the device is acquired once per process.
#[test]
fn without_an_adapter_the_wgpu_backend_is_a_clear_error() {
    if std::env::var_os(CHILD).is_some() {
        let (patient, tree, _) = measured();
        let Err(e) = Problem::new(tree, &patient, Mode::Validation, settings(Backend::Wgpu), 1.0) else {
            panic!("a wgpu problem was built without a Vulkan driver");
        };
        println!("error: {e}");
        assert!(matches!(e, TrainError::NoAdapter { .. }), "{e:?}");
        assert!(e.to_string().contains("mesa-vulkan-drivers"), "{e}");
        return;
    }
    let out = std::process::Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "without_an_adapter_the_wgpu_backend_is_a_clear_error",
            "--nocapture",
        ])
        .env(CHILD, "1")
        .env("VK_ICD_FILENAMES", "/nonexistent/vulkan_icd.json")
        .env("VK_DRIVER_FILES", "/nonexistent/vulkan_icd.json")
        // and no OpenGL one either (wgpu falls back to GL through EGL: Mesa llvmpipe).
        .env("__EGL_VENDOR_LIBRARY_FILENAMES", "/nonexistent/egl_vendor.json")
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    println!("{text}");
    assert!(
        out.status.success(),
        "child failed:\n{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains("error: backend wgpu: no usable GPU adapter"), "{text}");
}
