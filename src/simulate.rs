//! `hemopinn simulate`: forward solve, waveforms CSV, summary JSON and a pressure/flow plot.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result};
use hemopinn_models::Tree;
use hemopinn_models::metrics::ClinicalMetrics;
use hemopinn_models::patient::scaling::{Scaling, patient_tree, patient_tree_known};
use hemopinn_models::patient::{Known, Patient};
use hemopinn_models::solver::{GridMode, JunctionPressure, Solution, Solver, SolverConfig};
use hemopinn_models::tree::builtin::{REFERENCE_FULL, REFERENCE_TRUNCATED};
use hemopinn_models::units::{m3s_to_mls, pa_to_mmhg};
use hemopinn_train::problem::scaled_tree;
use hemopinn_train::problem::{Lambdas, Mode};
use hemopinn_train::run_dir::RunDir;
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;

use hemopinn_export::{write_atomic, write_json};
use hemopinn_plot::{Panel, Series, panels_png};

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

#[derive(Serialize)]
struct Summary<'a> {
    tree: &'a str,
    patient: Option<&'a Patient>,
    scaling: Option<&'a Scaling>,
    /// The solver settings that made it.
    solver: &'a SolverConfig,
    metrics: ClinicalMetrics,
    cycles: usize,
    periodicity_rms_mmhg: f64,
    dt_s: f64,
    steps_per_cycle: usize,
    cells: usize,
    cell_updates: u64,
    wall_time_s: f64,
    ns_per_cell_update: f64,
    inflow_volume_ml: f64,
    outflow_volume_ml: f64,
}

/// Runs the subcommand.
pub fn run(args: &Args) -> Result<()> {
    // A clinical run's multipliers act on the lumped outlets of the tree scaled at the prior
    // (as its physics check re-solves it); a patient file's `[known]` ones on the full tree's
    // terminals before truncation (as the cohort's truth).
    let mut lumped: Option<Lambdas> = None;
    let mut run_solver: Option<SolverConfig> = None;
    let (tree_id, patient_file) = match &args.from_run {
        Some(dir) => {
            let summary = RunDir::new(dir).load_summary().context("--from-run")?;
            run_solver = Some(summary.forward_solver.clone());
            let mut patient = summary.patient.clone();
            let l = summary.clinical.lambdas;
            if summary.mode == Mode::Clinical {
                lumped = Some(l);
            }
            patient.known = Some(Known {
                sv_ml: Some(summary.clinical.sv_ml),
                co_l_min: None,
                lambda_rt: Some(l.rt),
                lambda_ct: Some(l.ct),
                ..patient.known.unwrap_or_default()
            });
            println!(
                "run {}: {} on {}, inferred SV {:.2} ml, lambda_RT {:.4}, lambda_CT {:.4}",
                dir.display(),
                summary.method.name(),
                summary.tree,
                summary.clinical.sv_ml,
                l.rt,
                l.ct
            );
            // A patient-scaled tree is named `base@patient`: the run's base tree is scaled
            // to its patient again below.
            let base = summary.tree.split('@').next().unwrap_or(&summary.tree).to_string();
            (base, Some(patient))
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
        let full = Tree::named_or_file(REFERENCE_FULL)?;
        let (sv, (lrt, lct)) = (patient.known_sv_ml(), patient.known_lambdas());
        let (tree, scaling) = match lumped {
            Some(l) => {
                let (prior, scaling) = patient_tree(&full, &base, &patient, 1.0, 1.0, None)?;
                (scaled_tree(&prior, l), scaling)
            }
            None => patient_tree_known(&full, &base, &patient)?,
        };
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
    let metrics = ClinicalMetrics::of(&tree, &sol);
    write_waveforms(&tree, &sol, &args.out.join("waveforms.csv"))?;
    plot_pressures(&tree, &sol, &args.out.join("pressure_flow.png"))?;
    let summary = Summary {
        tree: &tree.id,
        patient: patient.as_ref(),
        scaling: scaling.as_ref(),
        solver: &cfg,
        cycles: sol.cycles,
        periodicity_rms_mmhg: sol.rms_mmhg,
        dt_s: sol.dt_s,
        steps_per_cycle: sol.steps_per_cycle,
        cells: sol.total_cells(),
        cell_updates: sol.cell_updates,
        wall_time_s: sol.wall_time_s,
        ns_per_cell_update: sol.wall_time_s * 1e9 / sol.cell_updates as f64,
        inflow_volume_ml: sol.budget.inflow_m3 * 1e6,
        outflow_volume_ml: sol.budget.windkessel_m3.iter().sum::<f64>() * 1e6,
        metrics,
    };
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

/// Long-format CSV: one row per (vessel, site, sample).
fn write_waveforms(tree: &Tree, sol: &Solution, path: &std::path::Path) -> Result<()> {
    let mut s = String::from("vessel_id,vessel_name,site,xi,t_s,p_mmhg,q_ml_s,u_m_s,a_m2\n");
    for (probe, trace) in sol.probes.iter().zip(&sol.traces) {
        let v = &tree.vessels[probe.vessel];
        let name = v.name.replace(',', ";");
        for (i, t) in sol.time_s.iter().enumerate() {
            let (p, q, a) = (trace.p_pa[i], trace.q_m3_s[i], trace.a_m2[i]);
            writeln!(
                s,
                "{},{},{},{},{:.6},{:.4},{:.5},{:.5},{:.6e}",
                v.id,
                name,
                probe.label,
                probe.xi,
                t,
                pa_to_mmhg(p),
                m3s_to_mls(q),
                q / a,
                a
            )?;
        }
    }
    Ok(write_atomic(path, s.as_bytes())?)
}

fn plot_pressures(tree: &Tree, sol: &Solution, path: &std::path::Path) -> Result<()> {
    let root = sol.trace(tree.inlet_vessel, 0.0).expect("inlet is recorded");
    let mut pressure = vec![Series {
        dashed_as: None,
        label: "aortic root".into(),
        x: &sol.time_s,
        y: root.p_pa.iter().map(|&p| pa_to_mmhg(p)).collect(),
    }];
    if let Some(c) = sol.trace_labelled("cuff") {
        pressure.push(Series {
            dashed_as: None,
            label: "cuff site (brachial)".into(),
            x: &sol.time_s,
            y: c.p_pa.iter().map(|&p| pa_to_mmhg(p)).collect(),
        });
    }
    let flow = vec![Series {
        dashed_as: None,
        label: "aortic root".into(),
        x: &sol.time_s,
        y: root.q_m3_s.iter().map(|&q| m3s_to_mls(q)).collect(),
    }];
    Ok(panels_png(
        path,
        &[
            Panel {
                title: format!("{}: pressure", tree.id),
                x_label: "t [s]".into(),
                y_label: "P [mmHg]".into(),
                series: pressure,
            },
            Panel {
                title: "flow".into(),
                x_label: "t [s]".into(),
                y_label: "Q [ml/s]".into(),
                series: flow,
            },
        ],
    )?)
}
