//! How much of the truncation's error is the outlet scaling rule and how much the
//! three-element Windkessel itself (issue 20 item 2). For every patient file in
//! `DIR/patients`: the full `reymond96` scaled to the patient is solved, then truncated to the
//! `reymond8` vessels with outlets fitted to *that* solution's in-situ impedance (the best WK3
//! each cut can have for this patient), and both that tree and the scaled built-in `reymond8`
//! are compared with the full tree at the aortic root and the cuff.
//!
//!     cargo run --release -p hemopinn-models --example truncation_refit -- DIR [MAX [ROOTS]]
//!
//! ROOTS (comma-separated vessel ids of `reymond96`) keeps the whole subtree under each of
//! those removed roots too: which cut's Windkessel carries the error. `CONSTANT_C=1` fits
//! constant-C outlets instead of stiffening ones; `REFIT_ONLY=1` skips the scaled built-in
//! tree.

use hemopinn_models::Tree;
use hemopinn_models::cohort::{patient_files, solver_config};
use hemopinn_models::patient::Patient;
use hemopinn_models::patient::scaling::patient_tree_known;
use hemopinn_models::solver::Solver;
use hemopinn_models::truncate::{CutSpectra, OutletCompliance, OutletWave, truncate_with};
use hemopinn_models::truncation_check::{
    QUANTITIES, site_pressures, site_pressures_of, summarise, truncation_difference,
};

/// The `reymond8` vessels (models/trees/reymond8.toml's header).
const KEEP: [u32; 8] = [1, 2, 14, 18, 3, 4, 7, 8];

/// The refit's outlet kind (`CONSTANT_C` set: constant C).
fn compliance() -> OutletCompliance {
    if std::env::var_os("CONSTANT_C").is_some() {
        OutletCompliance::Constant
    } else {
        OutletCompliance::Stiffening
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let dir = args
        .next()
        .ok_or("usage: truncation_refit DIR [MAX] (a cohort folder with patients/*.toml)")?;
    let max: usize = args.next().map_or(Ok(usize::MAX), |s| s.parse())?;
    let roots: Vec<u32> = match args.next() {
        Some(list) => list.split(',').map(str::parse).collect::<Result<_, _>>()?,
        None => Vec::new(),
    };
    let mut files = patient_files(std::path::Path::new(&dir))?;
    files.truncate(max);
    let full = Tree::named_or_file("reymond96")?;
    let cut = Tree::named_or_file("reymond8")?;
    let cfg = solver_config(&full);
    let mut keep = KEEP.to_vec();
    let mut stack: Vec<usize> = roots
        .iter()
        .map(|&r| full.vessel_index(r).ok_or(format!("no vessel {r} in reymond96")))
        .collect::<Result<_, _>>()?;
    while let Some(i) = stack.pop() {
        keep.push(full.vessels[i].id);
        stack.extend(full.vessels[i].daughters.iter().copied());
    }
    keep.sort_unstable();
    keep.dedup();
    let names: Vec<String> = QUANTITIES.iter().map(|q| format!("{q} (scaled),{q} (refit)")).collect();
    println!("patient,age,cfpwv,{}", names.join(","));
    let (mut scaled_rows, mut refit_rows) = (Vec::new(), Vec::new());
    for f in &files {
        let p = Patient::load(f)?;
        let scaled = if std::env::var_os("REFIT_ONLY").is_some() {
            [f64::NAN; 6]
        } else {
            truncation_difference(&full, &cut, &p, &cfg)?.all()
        };
        let (patient_full, _) = patient_tree_known(&full, &full, &p)?;
        let sol = Solver::new(&patient_full, &cfg)?.run_periodic(&mut |_| true)?;
        let (refit, _) = truncate_with(
            &patient_full,
            &keep,
            "reymond8_refit",
            CutSpectra::Nonlinear(&sol),
            compliance(),
            OutletWave::None,
        )?;
        let (a, b) = (site_pressures_of(&patient_full, &sol)?, site_pressures(&refit, &cfg)?);
        let refit_d: [f64; 6] = std::array::from_fn(|i| b[i] - a[i]);
        if std::env::var_os("LINEAR").is_some() {
            // Linear theory on both trees, the cut outlets fitted to linear spectra: what the
            // WK3 misses without the walls' nonlinearity.
            let (lin_cut, _) = truncate_with(
                &patient_full,
                &keep,
                "reymond8_linear",
                CutSpectra::Linear,
                compliance(),
                OutletWave::None,
            )?;
            let linear = |t: &Tree| -> Result<[f64; 4], Box<dyn std::error::Error>> {
                let net = hemopinn_models::linear::LinearNetwork::new(t, None);
                let sol = net.periodic(30);
                let times: Vec<f64> = (0..1000).map(|k| k as f64 * sol.period_s / 1000.0).collect();
                let cuff = t.site("cuff")?;
                let (pr, _) = sol.waveform(t.inlet_vessel, 0.0, &times);
                let (pc, _) = sol.waveform(cuff.vessel, cuff.xi, &times);
                let mm = |v: &[f64]| {
                    let to = hemopinn_models::units::pa_to_mmhg;
                    (
                        to(v.iter().copied().fold(f64::MIN, f64::max)),
                        to(v.iter().copied().fold(f64::MAX, f64::min)),
                    )
                };
                let ((a, b), (c, d)) = (mm(&pr), mm(&pc));
                Ok([a, b, c, d])
            };
            let (lf, lc) = (linear(&patient_full)?, linear(&lin_cut)?);
            println!(
                "{} linear theory, truncated - full: central SBP {:+.2} DBP {:+.2}, cuff SBP {:+.2} DBP {:+.2}",
                p.id,
                lc[0] - lf[0],
                lc[1] - lf[1],
                lc[2] - lf[2],
                lc[3] - lf[3]
            );
        }
        let cells: Vec<String> = scaled
            .iter()
            .zip(&refit_d)
            .map(|(s, r)| format!("{s:+.2},{r:+.2}"))
            .collect();
        println!("{},{:.0},{:.1},{}", p.id, p.age_years, p.cfpwv_m_s, cells.join(","));
        scaled_rows.push(scaled);
        refit_rows.push(refit_d);
    }
    println!("\nquantity,scaled: mean |d|,worst,refit: mean |d|,worst");
    for ((name, [_, s_abs, s_worst]), [_, r_abs, r_worst]) in QUANTITIES
        .iter()
        .zip(summarise(&scaled_rows))
        .zip(summarise(&refit_rows))
    {
        println!("{name},{s_abs:.2},{s_worst:+.2},{r_abs:.2},{r_worst:+.2}");
    }
    Ok(())
}
