//! The smallest edge binary (no argument-parsing crate), built for x86-64, ARM64 and
//! WebAssembly (`docs/edge.md`):
//!
//! - `hemopinn-eval MODEL VESSEL_INDEX X_M T_S`: `u,P,A,Q` at one point, f64;
//! - `hemopinn-eval MODEL --grid NX NT f32|f64`: every vessel's fields on an `NX` x `NT` grid
//!   over one cycle (x fastest), as CSV `vessel,x_m,t_s,u,P,A,Q` with Rust's shortest
//!   round-trip decimals, so that two builds' outputs compare bit for bit
//!   (`scripts/edge_parity.py`).
//!
//! Its size and memory are in BENCHMARKS.md.

use std::fmt::Write;
use std::path::Path;

use hemopinn_runtime::{Model, Precision, clinical};

const USAGE: &str = "usage: hemopinn-eval MODEL.safetensors VESSEL_INDEX X_M T_S\n       \
                     hemopinn-eval MODEL.safetensors --grid NX NT f32|f64";

/// `args[i]` parsed as `T`, or an error naming `what`.
fn parse<T: std::str::FromStr>(args: &[String], i: usize, what: &str, kind: &str) -> Result<T, String> {
    args[i]
        .parse()
        .map_err(|_| format!("{what} '{}' is not {kind}", args[i]))
}

/// One point, f64.
fn point(args: &[String]) -> Result<String, String> {
    let model = Model::load(Path::new(&args[1]), Precision::F64).map_err(|e| e.to_string())?;
    let v: usize = parse(args, 2, "VESSEL_INDEX", "an index")?;
    let x: f64 = parse(args, 3, "X_M", "a number")?;
    let t: f64 = parse(args, 4, "T_S", "a number")?;
    let f = model.evaluate(&[v], &[x], &[t]).map_err(|e| e.to_string())?;
    Ok(format!("u,P,A,Q\n{},{},{},{}\n", f.u[0], f.p[0], f.a[0], f.q[0]))
}

/// Every vessel on an `NX` x `NT` grid.
fn grid(args: &[String]) -> Result<String, String> {
    let nx: usize = parse(args, 3, "NX", "a count")?;
    let nt: usize = parse(args, 4, "NT", "a count")?;
    if nx < 2 || nt < 1 {
        return Err(format!(
            "the grid {nx} x {nt} is too small: NX >= 2 (both ends), NT >= 1"
        ));
    }
    let precision = match args[5].as_str() {
        "f32" => Precision::F32,
        "f64" => Precision::F64,
        other => return Err(format!("precision '{other}' is not f32 or f64")),
    };
    let model = Model::load(Path::new(&args[1]), precision).map_err(|e| e.to_string())?;
    let mut out = String::from("vessel,x_m,t_s,u,P,A,Q\n");
    for v in 0..model.vessels().len() {
        let (xs, ts, f) = clinical::grid(&model, v, nx, nt).map_err(|e| e.to_string())?;
        for k in 0..xs.len() {
            let _ = writeln!(
                out,
                "{v},{:e},{:e},{:e},{:e},{:e},{:e}",
                xs[k], ts[k], f.u[k], f.p[k], f.a[k], f.q[k]
            );
        }
    }
    Ok(out)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let result = match args.len() {
        5 if args[2] != "--grid" => point(&args),
        6 if args[2] == "--grid" => grid(&args),
        _ => {
            eprintln!("{USAGE}");
            std::process::exit(2);
        }
    };
    match result {
        Ok(s) => print!("{s}"),
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
    }
}
