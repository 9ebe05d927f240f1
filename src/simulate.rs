//! `hemopinn simulate`: forward solve, waveforms CSV, summary JSON and a pressure/flow plot.

use std::path::PathBuf;

use anyhow::{Context, Result};
use hemopinn_export::{write_atomic, write_json};
use hemopinn_models::Tree;
use hemopinn_models::patient::Patient;
use hemopinn_models::solver::{GridMode, JunctionPressure, SolveReport, Solver, SolverConfig, waveforms_csv};
use hemopinn_models::tree::builtin::{REFERENCE_FULL, REFERENCE_TRUNCATED};
use hemopinn_train::inversion::scaled_for;
use hemopinn_train::run_dir::RunDir;
use indicatif::{ProgressBar, ProgressStyle};

/// Arguments of `simulate`.
#[derive(clap::Args)]
pub struct Args {
    /// Built-in tree id (see `hemopinn trees`) or a tree file.
    #[arg(long, default_value = REFERENCE_FULL)]
    tree: String,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    /// Cell sizes: `uniform` (dx <= dx-max everywhere) or `wave-speed` (same cells per
    /// wavelength in every vessel).
    #[arg(long, value_enum, default_value_t = Grid::WaveSpeed)]
    grid: Grid,
    /// Largest cell, mm (in the slowest vessel for `wave-speed`).
    #[arg(long, default_value_t = 1.0)]
    dx_max_mm: f64,
    /// Periodicity tolerance (cycle-to-cycle RMS of midpoint pressure), mmHg.
    #[arg(long, default_value_t = 0.1)]
    tolerance_mmhg: f64,
    /// Output samples per cycle.
    #[arg(long, default_value_t = 500)]
    samples: usize,
    /// Patient file; the tree (reymond96 or reymond8) is scaled to this patient. Without it
    /// the embedded default patient is used.
    #[arg(long, conflicts_with = "unscaled")]
    patient: Option<PathBuf>,
    /// Run the tree as it is (no patient scaling, the tree's own inflow). Trees other than
    /// reymond96 / reymond8 always run unscaled.
    #[arg(long)]
    unscaled: bool,
    /// Simulate the patient of a finished `hemopinn invert` run at its inferred parameters
    /// (its tree, SV, lambda_RT and lambda_CT) with the solver settings the run's own solves
    /// used (its summary's `forward_solver`), as the run's physics check does; `--grid`,
    /// `--dx-max-mm`, `--tolerance-mmhg` and `--junction-pressure` are then ignored.
    #[arg(long, conflicts_with_all = ["tree", "patient", "unscaled"])]
    from_run: Option<PathBuf>,
    /// What is continuous where vessels meet: `static` pressure (the model's default, the
    /// inverse methods' too) or `total` pressure (static + rho u^2 / 2).
    #[arg(long, value_enum, default_value_t = Junction::Static)]
    junction_pressure: Junction,
}

/// Grid choice on the command line.
#[derive(Clone, Copy, clap::ValueEnum)]
enum Grid {
    Uniform,
    WaveSpeed,
}

/// Junction pressure condition on the command line.
#[derive(Clone, Copy, clap::ValueEnum)]
enum Junction {
    Static,
    Total,
}

/// Runs the subcommand.
pub fn run(args: &Args) -> Result<()> {
    let mut lumped = None;
    let mut run_solver = None;
    let (tree_id, patient_file) = match &args.from_run {
        Some(dir) => {
            let summary = RunDir::new(dir).load_summary().context("--from-run")?;
            let at = summary.at_answer();
            let l = summary.clinical.lambdas;
            println!(
                "run {}: {} on {}, inferred SV {:.2} ml, lambda_RT {:.4}, lambda_CT {:.4}",
                dir.display(),
                summary.method.name(),
                summary.tree,
                summary.clinical.sv_ml,
                l.rt,
                l.ct
            );
            (lumped, run_solver) = (at.lumped, Some(at.solver));
            (at.base_tree, Some(at.patient))
        }
        None => (args.tree.clone(), None),
    };
    let base = Tree::named_or_file(&tree_id).with_context(|| format!("loading tree '{tree_id}'"))?;
    let scalable = [REFERENCE_FULL, REFERENCE_TRUNCATED].contains(&base.id.as_str());
    let (tree, patient, scaling) = if args.unscaled || !scalable {
        if !scalable && args.patient.is_some() {
            anyhow::bail!(
                "--patient: tree {} is not a Reymond network and cannot be patient-scaled; drop --patient",
                base.id
            );
        }
        (base, None, None)
    } else {
        let patient = match (patient_file, &args.patient) {
            (Some(p), _) => p,
            (None, Some(path)) => Patient::load(path)?,
            (None, None) => Patient::default_patient(),
        };
        let (sv, (lrt, lct)) = (patient.known_sv_ml(), patient.known_lambdas());
        let (tree, scaling) = scaled_for(&base, &patient, lumped)?;
        println!(
            "patient {}: {:.1} y, HR {:.1} bpm, cfPWV {:.2} m/s -> stiffness x{:.3}, resistance x{:.3}, SV {:.1} ml, lambda_RT {lrt:.4}, lambda_CT {lct:.4}",
            patient.id,
            patient.age_years,
            patient.heart_rate_bpm,
            patient.cfpwv_m_s,
            scaling.stiffness,
            scaling.resistance,
            sv.unwrap_or(scaling.sv_prior_ml)
        );
        (tree, Some(patient), Some(scaling))
    };
    let cfg = SolverConfig {
        samples_per_cycle: args.samples,
        ..run_solver.unwrap_or(SolverConfig {
            grid: match args.grid {
                Grid::Uniform => GridMode::Uniform,
                Grid::WaveSpeed => GridMode::WaveSpeed,
            },
            dx_max_m: args.dx_max_mm * 1e-3,
            tolerance_mmhg: args.tolerance_mmhg,
            junction_pressure: match args.junction_pressure {
                Junction::Static => JunctionPressure::Static,
                Junction::Total => JunctionPressure::Total,
            },
            ..Default::default()
        })
    };
    let mut solver = Solver::new(&tree, &cfg)?;
    let bar = ProgressBar::new(cfg.max_cycles as u64);
    bar.set_style(ProgressStyle::with_template("{spinner} cycle {pos} {msg} [{elapsed}]").expect("static template"));
    bar.set_message("(warm start on a coarse grid)");
    bar.enable_steady_tick(std::time::Duration::from_millis(200));
    let solution = solver.run_periodic(&mut |r| {
        bar.set_position(r.cycle as u64);
        bar.set_message(format!("RMS change {:.4} mmHg", r.rms_mmhg));
        true
    });
    bar.finish_and_clear();
    let sol = solution?;
    write_atomic(&args.out.join("waveforms.csv"), waveforms_csv(&tree, &sol).as_bytes())?;
    hemopinn_report::pressure_flow_png(&tree, &sol, &args.out.join("pressure_flow.png"))?;
    let summary = SolveReport::of(&tree, patient.as_ref(), scaling.as_ref(), &cfg, &sol);
    write_json(&args.out.join("summary.json"), &summary)?;
    let m = &summary.metrics;
    println!(
        "{}: periodic after {} cycles ({:.2} s). CO {:.2} L/min, SV {:.1} ml, central {:.1}/{:.1} mmHg (MAP {:.1})",
        tree.id,
        sol.cycles,
        sol.wall_time_s,
        m.co_l_min,
        m.sv_ml,
        m.central.sbp_mmhg,
        m.central.dbp_mmhg,
        m.central.map_mmhg
    );
    if let Some(c) = m.cuff {
        println!("cuff site: {:.1}/{:.1} mmHg", c.sbp_mmhg, c.dbp_mmhg);
    }
    println!(
        "wrote {}/{{waveforms.csv, summary.json, pressure_flow.png}}",
        args.out.display()
    );
    Ok(())
}
