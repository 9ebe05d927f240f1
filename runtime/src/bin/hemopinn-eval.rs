//! `hemopinn-eval MODEL VESSEL_INDEX X T`: the smallest edge binary (no argument-parsing
//! crate): prints `u,P,A,Q` for one point, f64. Its size and memory are in BENCHMARKS.md.

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() != 5 {
        eprintln!("usage: hemopinn-eval MODEL.safetensors VESSEL_INDEX X_M T_S");
        std::process::exit(2);
    }
    let run = || -> Result<String, String> {
        let model = hemopinn_runtime::Model::load(std::path::Path::new(&args[1]), hemopinn_runtime::Precision::F64)
            .map_err(|e| e.to_string())?;
        let num = |i: usize, what: &str| {
            args[i]
                .parse::<f64>()
                .map_err(|_| format!("{what} '{}' is not a number", args[i]))
        };
        let v: usize = args[2]
            .parse()
            .map_err(|_| format!("VESSEL_INDEX '{}' is not an index", args[2]))?;
        let f = model
            .evaluate(&[v], &[num(3, "X_M")?], &[num(4, "T_S")?])
            .map_err(|e| e.to_string())?;
        Ok(format!("u,P,A,Q\n{},{},{},{}", f.u[0], f.p[0], f.a[0], f.q[0]))
    };
    match run() {
        Ok(s) => println!("{s}"),
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
    }
}
