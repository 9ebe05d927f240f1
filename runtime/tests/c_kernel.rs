//! The C99 kernel (`hemopinn_export::c_kernel`, `hemopinn export --format c`) compiled with the
//! system's C compiler (`cc -std=c99 -Wall -Wextra -pedantic -Werror`) and held to the Rust
//! evaluations on a dense grid of every vessel: f64 against the plain-Rust reference
//! (`FrozenModel::evaluate`, <= 1e-12 of each field's largest magnitude), f32 against the
//! candle runtime in f32 (<= 1e-6), the clinical summary against the runtime's, and every bad
//! input refused with its code.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use hemopinn_export::FrozenModel;
use hemopinn_export::c_kernel::{C_FILES, MIN_SUMMARY_SAMPLES, c_sources, write_c};
use hemopinn_runtime::{Model, Precision, clinical};

mod common;
use common::frozen;

/// Grid per vessel: positions (ends included) x times over one cycle.
const NX: usize = 33;
const NT: usize = 128;

/// A fresh folder under the target's test scratch space.
fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("c_kernel_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs `cc` with `args` in `dir`; panics with its messages if it fails.
fn cc(dir: &Path, args: &[&str]) {
    let out = Command::new("cc")
        .current_dir(dir)
        .args(["-std=c99", "-O2", "-Wall", "-Wextra", "-pedantic", "-Werror"])
        .args(args)
        .output()
        .expect("no C compiler: install one as `cc` (Debian: gcc)");
    assert!(
        out.status.success(),
        "cc {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The kernel of `model` and the harness, compiled in a scratch folder; returns the harness.
fn build(model: &FrozenModel, name: &str) -> PathBuf {
    let dir = scratch(name);
    write_c(&dir, model).unwrap();
    let harness = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/c/harness.c");
    std::fs::copy(harness, dir.join("harness.c")).unwrap();
    cc(&dir, &["-o", "harness", "harness.c", C_FILES[1], "-lm"]);
    // Each precision alone compiles as cleanly (what a single-precision target builds).
    cc(&dir, &["-DHEMOPINN_NO_F64", "-c", "-o", "f32.o", C_FILES[1]]);
    cc(&dir, &["-DHEMOPINN_NO_F32", "-c", "-o", "f64.o", C_FILES[1]]);
    dir.join("harness")
}

/// Runs the harness with `args` and `input` on stdin; its stdout.
fn harness(exe: &Path, args: &[&str], input: &str) -> String {
    let mut child = Command::new(exe)
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    // Written from a thread: the harness answers line by line, and a full stdout pipe would
    // stop it reading stdin.
    let mut stdin = child.stdin.take().unwrap();
    let input = input.to_owned();
    let writer = std::thread::spawn(move || stdin.write_all(input.as_bytes()));
    let out = child.wait_with_output().unwrap();
    writer.join().unwrap().unwrap();
    assert!(out.status.success(), "harness {args:?} failed");
    String::from_utf8(out.stdout).unwrap()
}

/// The dense grid of every vessel: (vessel, x, t).
fn grid(model: &FrozenModel) -> Vec<(usize, f64, f64)> {
    let mut points = vec![];
    for (v, vessel) in model.vessels.iter().enumerate() {
        for j in 0..NT {
            for i in 0..NX {
                let x = (vessel.length_m * (i as f64 / (NX - 1) as f64)).min(vessel.length_m);
                points.push((v, x, j as f64 * model.period_s / NT as f64));
            }
        }
    }
    points
}

/// The points as the harness reads them (Rust's shortest round-trip decimals).
fn csv(points: &[(usize, f64, f64)]) -> String {
    let mut s = String::from("vessel,x_m,t_s\n");
    for (v, x, t) in points {
        s.push_str(&format!("{v},{x:e},{t:e}\n"));
    }
    s
}

/// u, P, A, Q of each line of the harness's output.
fn fields(out: &str) -> Vec<[f64; 4]> {
    out.lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').skip(3).map(|x| x.parse().unwrap()).collect();
            [v[0], v[1], v[2], v[3]]
        })
        .collect()
}

/// Per field: max |got - want| / max |want|, and how many values are the same bits.
fn compare(got: &[[f64; 4]], want: &[[f64; 4]]) -> [(f64, usize); 4] {
    assert_eq!(got.len(), want.len());
    std::array::from_fn(|k| {
        let scale = want.iter().map(|w| w[k].abs()).fold(0.0, f64::max);
        let err = got
            .iter()
            .zip(want)
            .map(|(g, w)| (g[k] - w[k]).abs())
            .fold(0.0, f64::max);
        let same = got
            .iter()
            .zip(want)
            .filter(|(g, w)| g[k].to_bits() == w[k].to_bits())
            .count();
        (err / scale, same)
    })
}

#[test]
fn the_c_kernel_equals_the_rust_evaluations_on_a_dense_grid() {
    let model = frozen();
    let exe = build(&model, "grid");
    let points = grid(&model);
    let input = csv(&points);
    let reference: Vec<[f64; 4]> = points
        .iter()
        .map(|&(v, x, t)| {
            let f = model.evaluate(v, x, t).unwrap();
            [f.u, f.p, f.a, f.q]
        })
        .collect();
    let c64 = fields(&harness(&exe, &["f64"], &input));
    let bytes = hemopinn_export::weights::to_safetensors(&model).unwrap();
    let candle32 = Model::from_bytes(&bytes, Precision::F32).unwrap();
    let (v, x, t): (Vec<usize>, Vec<f64>, Vec<f64>) =
        points
            .iter()
            .fold((vec![], vec![], vec![]), |(mut v, mut x, mut t), p| {
                v.push(p.0);
                x.push(p.1);
                t.push(p.2);
                (v, x, t)
            });
    let f = candle32.evaluate(&v, &x, &t).unwrap();
    let rust32: Vec<[f64; 4]> = (0..points.len()).map(|i| [f.u[i], f.p[i], f.a[i], f.q[i]]).collect();
    let c32 = fields(&harness(&exe, &["f32"], &input));
    let names = ["u", "P", "A", "Q"];
    for (k, ((e64, same), (e32, _))) in compare(&c64, &reference)
        .into_iter()
        .zip(compare(&c32, &rust32))
        .enumerate()
    {
        println!(
            "{}: C f64 vs reference {e64:.2e} ({same} of {} the same bits); C f32 vs candle f32 {e32:.2e}",
            names[k],
            points.len()
        );
        assert!(e64 <= 1e-12, "{}: f64 {e64:e}", names[k]);
        assert!(e32 <= 1e-6, "{}: f32 {e32:e}", names[k]);
    }
}

#[test]
fn the_c_summary_is_the_runtime_s_and_bad_inputs_are_refused() {
    let model = frozen();
    let exe = build(&model, "summary");
    let bytes = hemopinn_export::weights::to_safetensors(&model).unwrap();
    let out = harness(&exe, &["summary", "1000"], "");
    let rows: Vec<Vec<f64>> = out
        .lines()
        .skip(1)
        .map(|l| l.split(',').skip(1).map(|x| x.parse().unwrap()).collect())
        .collect();
    let keys = [
        "/co_root_flow_l_min",
        "/sv_root_flow_ml",
        "/hr_bpm",
        "/central/sbp_mmhg",
        "/central/dbp_mmhg",
        "/central/map_mmhg",
        "/cuff/sbp_mmhg",
        "/cuff/dbp_mmhg",
        "/cuff/map_mmhg",
    ];
    for (row, precision, tol) in [(&rows[0], Precision::F64, 1e-12), (&rows[1], Precision::F32, 1e-6)] {
        let s = clinical::summary(&Model::from_bytes(&bytes, precision).unwrap(), 1000).unwrap();
        for (key, &got) in keys.iter().zip(row.iter()) {
            let want = s.pointer(key).and_then(|v| v.as_f64()).unwrap();
            let err = (got - want).abs() / want.abs();
            println!("{precision:?} {key}: C {got} runtime {want} ({err:.1e})");
            assert!(err <= tol, "{precision:?} {key}: {got} against {want}");
        }
    }
    assert_eq!(MIN_SUMMARY_SAMPLES, clinical::MIN_SUMMARY_SAMPLES);
    assert_eq!(harness(&exe, &["summary", "99"], "").trim(), "error,4,4");
    let l = model.vessels[0].length_m;
    let bad = format!(
        "vessel,x_m,t_s\n8,0,0\n-1,0,0\n0,{},0\n0,-1e-9,0\n0,nan,0\n0,0,inf\n0,0,nan\n0,{l:e},0.1\n",
        l * 1.01
    );
    let out = harness(&exe, &["f64"], &bad);
    let codes: Vec<&str> = out.lines().skip(1).collect();
    assert_eq!(
        &codes[..7],
        [
            "error,1", "error,1", "error,2", "error,2", "error,2", "error,3", "error,3"
        ]
    );
    assert!(codes[7].starts_with("0,"), "x = L is inside: {}", codes[7]);
    let out = harness(&exe, &["f32"], &bad);
    assert_eq!(out.lines().filter(|l| l.starts_with("error")).count(), 7);
}

#[test]
fn the_sources_are_deterministic_and_name_their_model() {
    let model = frozen();
    let a = c_sources(&model).unwrap();
    assert_eq!(a, c_sources(&model).unwrap());
    assert!(a.summary);
    let hash =
        hemopinn_export::weights::ModelFile::from_bytes(&hemopinn_export::weights::to_safetensors(&model).unwrap())
            .unwrap()
            .metadata["content_sha256"]
            .clone();
    assert!(a.header.contains(&hash) && a.source.contains(&hash));
    assert!(a.header.contains("#define HEMOPINN_SITE_CUFF_VESSEL 6"));
    // Without the summary's sites there is no summary, and a bad model is refused by name.
    let mut no_root = model.clone();
    no_root.sites.remove("aortic_root");
    let c = c_sources(&no_root).unwrap();
    assert!(!c.summary && !c.source.contains("hemopinn_summary_f64"));
    let mut bad = model;
    bad.layers[1].weight[3] = f64::NAN;
    assert!(c_sources(&bad).unwrap_err().to_string().contains("net.1.weight"));
}
