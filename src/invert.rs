//! `hemopinn invert`: the inverse PINN solve of one patient on the truncated `reymond8` tree
//! (SPEC section 5), with checkpoints, `--resume` and a clean stop on Ctrl-C.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::{Context, Result, bail};
use hemopinn_models::patient::Patient;
use hemopinn_models::patient::scaling::Scaling;
use hemopinn_models::units::{m3s_to_mls, pa_to_mmhg};
use hemopinn_train::check::{CUFF_MISFIT_TOLERANCE_MMHG, FitCheck, PDE_RATIO_TOLERANCE};
use hemopinn_train::classical::{DEFAULT_MAX_ITERS, classical_inverse};
use hemopinn_train::network::{Backend, Precision};
use hemopinn_train::optim::StopReason;
use hemopinn_train::problem::{Clinical, Mode, Problem, Settings, TERMS};
use hemopinn_train::trainer::{Monitor, Record, Schedule, train};
use indicatif::{ProgressBar, ProgressStyle};
use serde::{Deserialize, Serialize};

use crate::output::{write_atomic, write_json};
use crate::plot::{Panel, Series, panels_png};

/// Version of `checkpoint.json`.
const CHECKPOINT_VERSION: u32 = 1;

/// Arguments of `invert`.
#[derive(clap::Args)]
pub struct Args {
    /// Patient file (TOML); without it the embedded default patient.
    #[arg(long)]
    patient: Option<PathBuf>,
    /// `validation` (Windkessels fixed, CO learned), `clinical` (CO, lambda_RT, lambda_CT
    /// learned) or `forward` (inflow known: the patient's known SV or CO, else the prior).
    #[arg(long, default_value = "validation", value_parser = parse_mode)]
    mode: Mode,
    /// SSBroyden2 iterations (after the Rprop warm-up).
    #[arg(long, default_value_t = 4000, value_parser = clap::value_parser!(u64).range(1..))]
    iters: u64,
    /// Rprop warm-up iterations.
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u64).range(0..))]
    rprop: u64,
    /// Seed of the network initialisation and the collocation design.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Interior collocation points per vessel.
    #[arg(long, default_value_t = Settings::default().interior_points)]
    interior_points: usize,
    /// Tensor precision: f64 (reference) or f32.
    #[arg(long, default_value = "f64", value_parser = parse_precision)]
    precision: Precision,
    /// Tensor backend: flex (CPU) or wgpu (GPU, f32 only; a build with `--features wgpu`).
    #[arg(long, default_value = "flex", value_parser = parse_backend)]
    backend: Backend,
    /// Write a checkpoint every this many iterations.
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u64).range(1..))]
    checkpoint_every: u64,
    /// Output folder (default: the --resume folder).
    #[arg(long, required_unless_present = "resume")]
    out: Option<PathBuf>,
    /// `pinn` (the inverse PINN) or `classical` (repeated forward solves of the same tree,
    /// Brent on lambda_u or Nelder-Mead on the three multipliers; writes summary.json only).
    #[arg(long, default_value = "pinn", value_parser = ["pinn", "classical"])]
    method: String,
    /// Continue the run whose checkpoint is in this folder (its patient, mode and settings).
    #[arg(long, conflicts_with_all = ["patient", "mode", "seed", "interior_points", "precision", "backend"])]
    resume: Option<PathBuf>,
}

/// The patient of a `--patient` option: the file, or the embedded default patient.
pub(crate) fn load_patient(path: Option<&Path>) -> Result<Patient> {
    match path {
        Some(path) => Patient::load(path).with_context(|| format!("--patient {}", path.display())),
        None => Ok(Patient::default_patient()),
    }
}

pub(crate) fn parse_mode(s: &str) -> Result<Mode, String> {
    s.parse()
}

fn parse_backend(s: &str) -> Result<Backend, String> {
    match s {
        "flex" => Ok(Backend::Flex),
        "wgpu" => Ok(Backend::Wgpu),
        other => Err(format!("unknown backend '{other}': expected 'flex' or 'wgpu'")),
    }
}

pub(crate) fn parse_precision(s: &str) -> Result<Precision, String> {
    match s {
        "f64" => Ok(Precision::F64),
        "f32" => Ok(Precision::F32),
        other => Err(format!("unknown precision '{other}': expected 'f64' or 'f32'")),
    }
}

/// What a checkpoint holds: enough to rebuild the problem and continue.
#[derive(Serialize, Deserialize)]
pub struct Checkpoint {
    schema_version: u32,
    /// The patient.
    pub patient: Patient,
    /// What is learned.
    pub mode: Mode,
    /// Collocation design and precision.
    pub settings: Settings,
    schedule: Schedule,
    /// Iterations done.
    iteration: usize,
    /// Parameters after `iteration` iterations (the best iterate once the run has finished).
    pub x: Vec<f64>,
    records: Vec<Record>,
}

/// Reads `checkpoint.json` of a run folder, checking its version.
pub fn load_checkpoint(dir: &Path) -> Result<Checkpoint> {
    let path = dir.join("checkpoint.json");
    let text = std::fs::read_to_string(&path).with_context(|| format!("cannot read {}", path.display()))?;
    let c: Checkpoint =
        serde_json::from_str(&text).with_context(|| format!("{} is not a hemopinn checkpoint", path.display()))?;
    if c.schema_version != CHECKPOINT_VERSION {
        bail!(
            "{} has checkpoint version {}, this build reads version {CHECKPOINT_VERSION}",
            path.display(),
            c.schema_version
        );
    }
    Ok(c)
}

#[derive(Serialize)]
struct Summary<'a> {
    patient: &'a Patient,
    tree: &'a str,
    mode: Mode,
    scaling: &'a Scaling,
    clinical: &'a Clinical,
    /// Final loss terms (unweighted) by name, and the weighted total.
    loss: serde_json::Value,
    stop_reason: StopReason,
    iterations: usize,
    evaluations: usize,
    wall_time_s: f64,
    settings: &'a Settings,
    schedule: &'a Schedule,
    parameters: usize,
    /// The a posteriori check: held-out residuals and the dense cuff misfit.
    fit_check: &'a FitCheck,
}

/// Writes checkpoints and drives the progress bar.
struct Progress<'a> {
    bar: ProgressBar,
    every: usize,
    stop: Arc<AtomicBool>,
    checkpoint: Checkpoint,
    dir: &'a Path,
    error: Option<anyhow::Error>,
}

impl Progress<'_> {
    fn save(&mut self) {
        if let Err(e) = write_json(&self.dir.join("checkpoint.json"), &self.checkpoint) {
            self.error = Some(e);
        }
    }
}

impl Monitor for Progress<'_> {
    fn iteration(&mut self, record: &Record, x: &[f64]) -> bool {
        self.bar.set_position(record.iteration as u64);
        self.bar.set_message(format!(
            "{} loss {:.3e} CO {:.2} L/min",
            record.phase, record.loss, record.co_l_min
        ));
        self.checkpoint.records.push(record.clone());
        let finite = record.loss.is_finite();
        if finite {
            self.checkpoint.iteration = record.iteration;
            self.checkpoint.x = x.to_vec();
        }
        let stop = self.stop.load(Ordering::SeqCst);
        if stop || (finite && record.iteration.is_multiple_of(self.every)) {
            self.save();
        }
        !stop && self.error.is_none()
    }
}

/// Runs the subcommand.
pub fn run(args: &Args) -> Result<()> {
    let (checkpoint, dir) = match &args.resume {
        Some(dir) => {
            let c = load_checkpoint(dir).context("--resume")?;
            let schedule = Schedule {
                rprop: c.schedule.rprop,
                ssbroyden: args.iters as usize,
            };
            (
                Checkpoint { schedule, ..c },
                args.out.clone().unwrap_or_else(|| dir.clone()),
            )
        }
        None => {
            let patient = load_patient(args.patient.as_deref())?;
            let settings = Settings {
                interior_points: args.interior_points,
                seed: args.seed,
                precision: args.precision,
                backend: args.backend,
                ..Settings::default()
            };
            settings.validate().map_err(|e| anyhow::anyhow!("settings: {e}"))?;
            let c = Checkpoint {
                schema_version: CHECKPOINT_VERSION,
                patient,
                mode: args.mode,
                settings,
                schedule: Schedule {
                    rprop: args.rprop as usize,
                    ssbroyden: args.iters as usize,
                },
                iteration: 0,
                x: vec![],
                records: vec![],
            };
            (c, args.out.clone().expect("clap requires --out without --resume"))
        }
    };
    let (problem, scaling) = Problem::for_patient(&checkpoint.patient, checkpoint.mode, checkpoint.settings)
        .map_err(|e| anyhow::anyhow!(e))?;
    if args.method == "classical" {
        if args.resume.is_some() {
            bail!("--method classical has nothing to resume");
        }
        let c = classical_inverse(&problem, DEFAULT_MAX_ITERS).map_err(|e| anyhow::anyhow!(e))?;
        let summary = serde_json::json!({
            "patient": checkpoint.patient, "tree": problem.tree.id, "mode": checkpoint.mode,
            "method": "classical", "scaling": scaling, "classical": c,
        });
        write_json(&dir.join("summary.json"), &summary)?;
        println!(
            "classical inverse: {} forward solves in {:.1} s: CO {:.2} L/min, cSBP/cDBP {:.1}/{:.1} mmHg, cuff {:.1}/{:.1} mmHg (target {:.1}/{:.1}); wrote {}/summary.json",
            c.forward_solves,
            c.wall_s,
            c.co_l_min,
            c.central.sbp_mmhg,
            c.central.dbp_mmhg,
            c.cuff.sbp_mmhg,
            c.cuff.dbp_mmhg,
            checkpoint.patient.cuff_sbp_mmhg,
            checkpoint.patient.cuff_dbp_mmhg,
            dir.display()
        );
        return Ok(());
    }
    let x0 = if checkpoint.x.is_empty() {
        problem.initial()
    } else if checkpoint.x.len() == problem.parameters() {
        checkpoint.x.clone()
    } else {
        bail!(
            "--resume: the checkpoint has {} parameters, the problem {}",
            checkpoint.x.len(),
            problem.parameters()
        );
    };
    let done = checkpoint.iteration;
    let schedule = checkpoint.schedule;
    if done >= schedule.total() {
        bail!(
            "--resume: the checkpoint has done {done} of {} iterations; ask for more with --iters",
            schedule.total()
        );
    }
    let p = &checkpoint.patient;
    println!(
        "patient {}: {:.1} y, HR {:.1} bpm, cfPWV {:.2} m/s, cuff {:.1}/{:.1} mmHg; mode {:?}; {} parameters; {} points",
        p.id,
        p.age_years,
        p.heart_rate_bpm,
        p.cfpwv_m_s,
        p.cuff_sbp_mmhg,
        p.cuff_dbp_mmhg,
        checkpoint.mode,
        problem.parameters(),
        problem.points()
    );
    let e0 = problem.evaluate(&x0);
    let mut line = format!("iteration {done}: loss {:.4e} =", e0.loss);
    for (name, v) in TERMS.iter().zip(e0.terms) {
        let _ = write!(line, " {name} {v:.3e}");
    }
    println!("{line}");
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        // Only fails if a handler is already set (not in this process).
        let _ = ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst));
    }
    let bar = ProgressBar::new(schedule.total() as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} {msg} [{elapsed}, eta {eta}]").expect("static template"),
    );
    bar.set_position(done as u64);
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let mut progress = Progress {
        bar,
        every: args.checkpoint_every as usize,
        stop: stop.clone(),
        checkpoint,
        dir: &dir,
        error: None,
    };
    progress.checkpoint.x = x0.clone();
    let trained = train(&problem, x0, done, &schedule, &mut progress);
    progress.bar.finish_and_clear();
    if let Some(e) = progress.error.take() {
        return Err(e.context("writing the checkpoint"));
    }
    // The final checkpoint holds the best iterate.
    progress.checkpoint.x = trained.x.clone();
    progress.save();
    if let Some(e) = progress.error.take() {
        return Err(e.context("writing the checkpoint"));
    }
    let checkpoint = progress.checkpoint;
    match trained.reason {
        StopReason::Interrupted => {
            println!(
                "interrupted after {} iterations; resume with: hemopinn invert --resume {}",
                checkpoint.iteration,
                dir.display()
            );
            return Ok(());
        }
        StopReason::NonFinite => bail!(
            "the loss became non-finite after {} iterations; the best iterate (loss {:.4e}) is kept in {}",
            checkpoint.records.len(),
            trained.loss,
            dir.join("checkpoint.json").display()
        ),
        _ => {}
    }
    let clinical = problem.clinical(&trained.x);
    let last = problem.evaluate(&trained.x);
    let mut loss = serde_json::Map::new();
    for (name, v) in TERMS.iter().zip(last.terms) {
        loss.insert((*name).into(), v.into());
    }
    loss.insert("total".into(), last.loss.into());
    let fit_check = FitCheck::of(&problem, &trained.x, &clinical, &last.terms).map_err(|e| anyhow::anyhow!(e))?;
    let summary = Summary {
        patient: &checkpoint.patient,
        tree: &problem.tree.id,
        mode: checkpoint.mode,
        scaling: &scaling,
        clinical: &clinical,
        loss: loss.into(),
        stop_reason: trained.reason,
        iterations: checkpoint.records.len(),
        evaluations: trained.evaluations,
        wall_time_s: trained.wall_s,
        settings: &checkpoint.settings,
        schedule: &checkpoint.schedule,
        parameters: problem.parameters(),
        fit_check: &fit_check,
    };
    write_json(&dir.join("summary.json"), &summary)?;
    write_history(&checkpoint.records, &dir.join("history.csv"))?;
    plot_convergence(&checkpoint.records, &dir.join("convergence.png"))?;
    write_waveforms(&problem, &trained.x, &dir)?;
    crate::export_cmd::export_run(&dir, &dir).context("exporting the trained model")?;
    println!(
        "{} iterations ({:?}) in {:.1} s: CO {:.2} L/min (SV {:.1} ml), cSBP/cDBP {:.1}/{:.1} mmHg, cuff {:.1}/{:.1} mmHg (target {}/{}), loss {:.3e}",
        checkpoint.records.len(),
        trained.reason,
        trained.wall_s,
        clinical.co_l_min,
        clinical.sv_ml,
        clinical.central.sbp_mmhg,
        clinical.central.dbp_mmhg,
        clinical.cuff.sbp_mmhg,
        clinical.cuff.dbp_mmhg,
        checkpoint.patient.cuff_sbp_mmhg,
        checkpoint.patient.cuff_dbp_mmhg,
        last.loss
    );
    if !fit_check.passed {
        println!(
            "warning: fit check failed: the dense cuff trace misses the reading by {:.1} mmHg (limit {CUFF_MISFIT_TOLERANCE_MMHG}), \
             the held-out PDE residual is {:.1}x the training one (limit {PDE_RATIO_TOLERANCE}): the network may fit its collocation \
             points but not the equations between them; rerun with more points (e.g. --interior-points {})",
            fit_check.cuff_misfit_mmhg,
            fit_check.pde_ratio,
            4 * checkpoint.settings.interior_points
        );
    }
    println!(
        "wrote {}/{{summary.json, history.csv, waveforms.csv, convergence.png, waveforms.png, checkpoint.json, model.safetensors, model.onnx, model.f64.onnx, model.json}}",
        dir.display()
    );
    Ok(())
}

fn write_history(records: &[Record], path: &Path) -> Result<()> {
    let mut s = Record::csv_header();
    s.push('\n');
    for r in records {
        s.push_str(&r.csv_row());
        s.push('\n');
    }
    write_atomic(path, s.as_bytes())
}

fn plot_convergence(records: &[Record], path: &Path) -> Result<()> {
    let it: Vec<f64> = records.iter().map(|r| r.iteration as f64).collect();
    let log = |f: &dyn Fn(&Record) -> f64| records.iter().map(|r| f(r).max(1e-30).log10()).collect::<Vec<_>>();
    let mut series = vec![Series {
        label: "total".into(),
        x: &it,
        y: log(&|r| r.loss),
    }];
    for (k, name) in TERMS.iter().enumerate() {
        if records.iter().any(|r| r.terms[k] > 0.0) {
            series.push(Series {
                label: (*name).into(),
                x: &it,
                y: log(&|r| r.terms[k]),
            });
        }
    }
    let co = Series {
        label: "CO".into(),
        x: &it,
        y: records.iter().map(|r| r.co_l_min).collect(),
    };
    panels_png(
        path,
        &[
            Panel {
                title: "Loss terms".into(),
                x_label: "iteration".into(),
                y_label: "log10 loss".into(),
                series,
            },
            Panel {
                title: "Cardiac output".into(),
                x_label: "iteration".into(),
                y_label: "CO, L/min".into(),
                series: vec![co],
            },
        ],
    )
}

/// Pressure and velocity over one cycle at the aortic root, the cuff site and the radial site.
fn write_waveforms(problem: &Problem, x: &[f64], dir: &Path) -> Result<()> {
    let tree = &problem.tree;
    let n = 256;
    let period = tree.inflow.period_s();
    let times: Vec<f64> = (0..n).map(|k| k as f64 * period / n as f64).collect();
    let mut csv = String::from("site,vessel_id,xi,t_s,p_mmhg,u_m_s,q_ml_s,a_m2\n");
    let (mut pressure, mut velocity) = (vec![], vec![]);
    for site in ["aortic_root", "cuff", "radial"] {
        let s = tree.site(site)?;
        let f = problem.fields(x, &vec![s.vessel; n], &vec![s.xi; n], &times);
        for (t, v) in times.iter().zip(&f) {
            writeln!(
                csv,
                "{site},{},{},{t:.6},{:.4},{:.5},{:.5},{:.6e}",
                tree.vessels[s.vessel].id,
                s.xi,
                pa_to_mmhg(v[1]),
                v[0],
                m3s_to_mls(v[3]),
                v[2]
            )?;
        }
        pressure.push((site, f.iter().map(|v| pa_to_mmhg(v[1])).collect::<Vec<_>>()));
        velocity.push((site, f.iter().map(|v| v[0]).collect::<Vec<_>>()));
    }
    write_atomic(&dir.join("waveforms.csv"), csv.as_bytes())?;
    let series = |v: Vec<(&str, Vec<f64>)>| {
        v.into_iter()
            .map(|(label, y)| Series {
                label: label.into(),
                x: &times,
                y,
            })
            .collect()
    };
    panels_png(
        &dir.join("waveforms.png"),
        &[
            Panel {
                title: "Pressure (PINN)".into(),
                x_label: "t, s".into(),
                y_label: "P, mmHg".into(),
                series: series(pressure),
            },
            Panel {
                title: "Velocity (PINN)".into(),
                x_label: "t, s".into(),
                y_label: "u, m/s".into(),
                series: series(velocity),
            },
        ],
    )
}
