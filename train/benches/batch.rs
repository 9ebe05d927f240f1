//! Batched loss evaluation (issue 55): P patients' loss terms and gradients in one batched
//! graph ([`Problem::evaluate_together`]) against each patient's own [`Problem::evaluate`],
//! on the default design (clinical mode, f32 unless asked), for each P asked.
//!
//!     cargo bench -p hemopinn-train --bench batch                      # P = 1, 2, 8 on flex
//!     cargo bench -p hemopinn-train --features wgpu --bench batch -- wgpu 1 8 50
//!
//! Arguments: an optional backend (`flex` or `wgpu`) and precision (`f32` or `f64`), then the
//! batch sizes. Prints one line per P: the median time of one batched evaluation (one
//! iteration's loss and gradient for every patient), per patient, and the same P patients
//! one after the other.

use hemopinn_models::patient::Patient;
use hemopinn_train::network::{Backend, Precision};
use hemopinn_train::problem::{Mode, Problem, Settings};

/// Median and minimum seconds of `runs` calls of `f`, after one call that is not timed (a
/// GPU compiles its kernels on the first).
fn median_s(mut f: impl FnMut(), runs: usize) -> (f64, f64) {
    f();
    let mut times: Vec<f64> = (0..runs)
        .map(|_| {
            let t0 = std::time::Instant::now();
            f();
            t0.elapsed().as_secs_f64()
        })
        .collect();
    times.sort_by(f64::total_cmp);
    (times[runs / 2], times[0])
}

/// Patient k: the default patient at another age, heart rate and cuff reading (each patient
/// its own tree, scales and design).
fn patient(k: usize) -> Patient {
    let f = (k as f64 * 0.618_034).fract();
    Patient {
        id: format!("p{k}"),
        age_years: 25.0 + 50.0 * f,
        heart_rate_bpm: 60.0 + 25.0 * (1.0 - f),
        cuff_sbp_mmhg: 112.0 + 30.0 * f,
        cuff_dbp_mmhg: 70.0 + 10.0 * f,
        ..Patient::default_patient()
    }
}

fn main() {
    let mut args: Vec<String> = std::env::args().skip(1).filter(|a| a != "--bench").collect();
    let backend = match args.first().map(String::as_str) {
        Some("wgpu") => Backend::Wgpu,
        Some("flex") => Backend::Flex,
        _ => Backend::Flex,
    };
    args.retain(|a| a != "wgpu" && a != "flex");
    let precision = if args.iter().any(|a| a == "f64") {
        Precision::F64
    } else {
        Precision::F32
    };
    args.retain(|a| a != "f64" && a != "f32");
    let sizes: Vec<usize> = if args.is_empty() {
        vec![1, 2, 8]
    } else {
        args.iter()
            .map(|a| a.parse().expect("batch sizes are whole numbers"))
            .collect()
    };
    let settings = Settings {
        precision,
        backend,
        ..Settings::default()
    };
    let largest = sizes.iter().copied().max().unwrap_or(1);
    let problems: Vec<Problem> = (0..largest)
        .map(|k| {
            Problem::for_patient(&patient(k), Mode::Clinical, settings)
                .expect("the default design builds")
                .0
        })
        .collect();
    let xs: Vec<Vec<f64>> = problems.iter().map(Problem::initial).collect();
    println!(
        "{backend:?} {precision}: {} parameters, {} points a patient, rayon threads {}",
        problems[0].parameters(),
        problems[0].points(),
        rayon::current_num_threads()
    );
    for p in sizes {
        let jobs: Vec<(&Problem, &[f64])> = problems[..p].iter().zip(&xs).map(|(q, x)| (q, x.as_slice())).collect();
        let runs = if p >= 32 { 5 } else { 11 };
        let (together, min) = median_s(
            || {
                std::hint::black_box(Problem::evaluate_together(&jobs));
            },
            runs,
        );
        let (alone, _) = median_s(
            || {
                for (q, x) in &jobs {
                    std::hint::black_box(q.evaluate(x));
                }
            },
            runs,
        );
        println!(
            "P = {p:>3}: batched {:8.1} ms an iteration (min {:.1}), {:6.2} ms a patient; one after the other {:8.1} ms ({:6.2} a patient); ratio {:.2}",
            1e3 * together,
            1e3 * min,
            1e3 * together / p as f64,
            1e3 * alone,
            1e3 * alone / p as f64,
            alone / together
        );
    }
}
