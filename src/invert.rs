//! `hemopinn invert`: the inverse solve of one patient on the truncated `reymond8` tree
//! (`hemopinn_train::inversion::invert` into the run folder's sink,
//! `hemopinn_train::run_dir::Folder`), with checkpoints, `--resume` and a clean stop on
//! Ctrl-C; this file parses, prints and plots.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::{Context, Result, bail};
use hemopinn_models::patient::Patient;
use hemopinn_models::units::pa_to_mmhg;
use hemopinn_train::TrainError;
use hemopinn_train::check::{
    CUFF_SAMPLING_TOLERANCE_MMHG, MASS_TOLERANCE, PDE_RATIO_TOLERANCE, RESOLVE_TOLERANCE_MMHG,
};
use hemopinn_train::inversion::self_consistent::Settled;
use hemopinn_train::inversion::{Method, Outcome, Plan, Refine, Request, invert};
use hemopinn_train::network::{Backend, Precision};
use hemopinn_train::problem::{Init, Mode, Problem, Settings, Terms, Weights};
use hemopinn_train::run_dir::{Checkpoint, Finished, Folder, Progress, RunDir};
use hemopinn_train::trainer::{Record, Schedule};
use indicatif::{ProgressBar, ProgressStyle};

use crate::prior_args::PriorArgs;
use hemopinn_plot::{Panel, Series, panels_png};

/// Arguments of `invert`.
#[derive(clap::Args)]
pub struct Args {
    /// Patient file (TOML); without it the embedded default patient.
    #[arg(long)]
    patient: Option<PathBuf>,
    /// `clinical` (CO, lambda_RT, lambda_CT learned: a real patient), `validation`
    /// (Windkessels fixed at the patient file's `[known]` lambda_rt and lambda_ct, CO learned)
    /// or `forward` (inflow known: the patient's known SV or CO, else the prior) [default:
    /// validation when the patient file gives both known multipliers, else clinical].
    #[arg(long)]
    mode: Option<Mode>,
    /// SSBroyden2 iterations (after the Rprop warm-up) [default: 4000; with --resume: the
    /// run's own schedule, or this many in all].
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
    iters: Option<u64>,
    /// Rprop warm-up iterations [default: 0 with --init pretrained, 100 with xavier].
    #[arg(long, value_parser = clap::value_parser!(u64).range(0..=1_000_000))]
    rprop: Option<u64>,
    /// A fresh collocation design every this many SSBroyden2 iterations (0: one design, and
    /// every iteration runs).
    #[arg(long, default_value_t = Schedule::default().redraw_every)]
    redraw_every: usize,
    /// Penalty continuation: the cuff weight starts this many decades higher and falls a decade
    /// per redraw to --cuff-weight.
    #[arg(long, default_value_t = Schedule::default().cuff_decades)]
    cuff_decades: usize,
    /// Do not move lambda_u to the cuff's least-squares fit of the field shape at each redraw
    /// (the gradient alone moves it).
    #[arg(long)]
    no_cuff_projection: bool,
    /// Draw every redraw's interior points by the PDE residual of the iterate at the redraw
    /// from a pool 8 times as large (residual-based adaptive collocation) instead of as a
    /// plain Latin hypercube.
    #[arg(long)]
    adaptive_collocation: bool,
    /// How the network starts: `pretrained` (the network shipped in
    /// train/pretrained/reymond8.json, made by `hemopinn pretrain`) or `xavier` (a random
    /// draw from --seed).
    #[arg(long, default_value = "pretrained")]
    init: Init,
    /// Run every iteration of the schedule instead of stopping at the redraw where CO, central
    /// SBP and the multipliers have settled (moved less than 0.5%, 0.5 mmHg and 0.5% over the
    /// last 500 iterations) and the field passes its fit, mass and re-solve checks.
    #[arg(long)]
    all_iters: bool,
    #[command(flatten)]
    prior: PriorArgs,
    /// Weight of the cuff misfit against the equations' residuals (each of weight 1).
    #[arg(long, default_value_t = Settings::default().weights.cuff)]
    cuff_weight: f64,
    /// Seed of the network initialisation and the collocation design.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Interior collocation points per vessel.
    #[arg(long, default_value_t = Settings::default().interior_points)]
    interior_points: usize,
    /// Tensor precision of the network and the loss: f32 (speed) or f64 (the reference); the
    /// optimiser works in f64 either way.
    #[arg(long, default_value_t = Settings::default().precision)]
    precision: Precision,
    /// Tensor backend: flex (CPU) or wgpu (GPU, f32 only; a build with `--features wgpu`).
    #[arg(long, default_value = "flex")]
    backend: Backend,
    /// Write a checkpoint every this many iterations.
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u64).range(1..))]
    checkpoint_every: u64,
    /// Output folder (default: the --resume folder).
    #[arg(long, required_unless_present = "resume")]
    out: Option<PathBuf>,
    /// `pinn` (the inverse PINN) or `classical` (repeated forward solves of the same tree,
    /// Brent on lambda_u or Gauss-Newton on the three multipliers' posterior; writes
    /// summary.json only).
    #[arg(long, default_value = "pinn")]
    method: Method,
    /// Keep the tree whose lumped outlets are fitted at the prior (the classical method; by
    /// default it refits the tree at each answer and inverts again until CO moves < 0.5% and
    /// cSBP < 0.5 mmHg, so the answer is a solution of the full tree).
    #[arg(long)]
    tree_at_prior: bool,
    /// Interior points per vessel of a second training when the first network fails its fit
    /// or physics check (0: never; it starts from the first network).
    #[arg(long, default_value_t = Refine::DEFAULT.points)]
    refine_points: usize,
    /// Replace the run already in --out (its files are removed first).
    #[arg(long)]
    force: bool,
    /// Continue the run whose checkpoint is in this folder (its patient, mode and settings).
    #[arg(long, conflicts_with_all = ["force", "patient", "mode", "rprop", "seed", "interior_points", "precision", "backend", "method", "cuff_weight", "redraw_every", "cuff_decades", "no_cuff_projection", "adaptive_collocation", "init", "all_iters", "refine_points", "cuff_sd", "prior_sd_u", "prior_sd_rt", "prior_sd_ct", "radial_sd", "radial", "no_radial"])]
    resume: Option<PathBuf>,
}

/// The patient of a `--patient` option: the file, or the embedded default patient.
pub(crate) fn load_patient(path: Option<&Path>) -> Result<Patient> {
    match path {
        Some(path) => Patient::load(path).with_context(|| format!("--patient {}", path.display())),
        None => Ok(Patient::default_patient()),
    }
}

/// Why `invert` chose `mode` for a patient when no `--mode` was given.
fn default_mode_note(mode: Mode) -> &'static str {
    match mode {
        Mode::Validation => {
            "mode validation: the patient file gives the Windkessels ([known] lambda_rt and lambda_ct); --mode clinical learns them instead"
        }
        _ => {
            "mode clinical: the Windkessels are unknown (the patient file has no [known] lambda_rt and lambda_ct), so CO, resistance and compliance are estimated under the population prior (docs/posterior.md); --mode validation fixes them at the prior"
        }
    }
}

/// Runs the subcommand.
pub fn run(args: &Args) -> Result<()> {
    let (checkpoint, dir) = match &args.resume {
        Some(dir) => {
            let c = RunDir::new(dir)
                .resume(args.iters.map(|n| n as usize))
                .context("--resume")?;
            let s = c.schedule;
            let told = if args.iters.is_some() {
                "as asked by --iters"
            } else {
                "its own schedule"
            };
            if c.training_done() {
                let done = if c.settled {
                    format!("the answer settled after {} iterations", c.iteration)
                } else {
                    format!("{} of {} iterations", c.iteration, s.total())
                };
                println!(
                    "resuming {}: training is complete ({done}) but the run was stopped before its summary was written; finishing it",
                    dir.display(),
                );
            } else {
                println!(
                    "resuming {}: {} of {} iterations done ({} Rprop + {} SSBroyden2, {told})",
                    dir.display(),
                    c.iteration,
                    s.total(),
                    s.rprop,
                    s.ssbroyden
                );
            }
            (c, RunDir::new(args.out.clone().unwrap_or_else(|| dir.clone())))
        }
        None => {
            let patient = args.prior.data_of(load_patient(args.patient.as_deref())?);
            let mode = args.mode.unwrap_or_else(|| {
                let mode = Mode::default_for(&patient);
                println!("{}", default_mode_note(mode));
                mode
            });
            let request = Request {
                patient,
                mode,
                settings: Settings {
                    interior_points: args.interior_points,
                    seed: args.seed,
                    precision: args.precision,
                    backend: args.backend,
                    weights: Weights {
                        cuff: args.cuff_weight,
                        ..Settings::default().weights
                    },
                    prior: args.prior.prior()?,
                    init: args.init,
                    ..Settings::default()
                },
                schedule: Schedule {
                    cuff_decades: args.cuff_decades,
                    cuff_projection: !args.no_cuff_projection,
                    adaptive: args.adaptive_collocation,
                    ..Schedule::asked(
                        args.init,
                        args.rprop.map(|n| n as usize),
                        args.iters.map(|n| n as usize),
                        args.redraw_every,
                        args.all_iters,
                    )
                },
            };
            let dir = RunDir::new(args.out.clone().expect("clap requires --out without --resume"));
            dir.claim(args.force).context("--out")?;
            let refine = Refine {
                points: args.refine_points,
                ..Refine::DEFAULT
            };
            (Checkpoint::new(request, refine), dir)
        }
    };
    let request = checkpoint.request();
    let plan = match args.method {
        Method::Pinn => Plan {
            refine: checkpoint.refine,
            ..Plan::pinn(request.mode)
        },
        Method::Classical => Plan {
            self_consistent: (!args.tree_at_prior).then(Settled::default),
            ..Plan::classical(request.mode)
        },
    };
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        // Only fails if a handler is already set (not in this process).
        let _ = ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst));
    }
    let mut progress = Bar {
        total: request.schedule.total(),
        bar: None,
    };
    let mut sink = Folder::new(&dir, checkpoint, args.checkpoint_every as usize, &stop, &mut progress);
    let outcome = invert(&request, &plan, &mut sink);
    let finished = sink.into_finished();
    progress.clear();
    match outcome {
        Err(TrainError::Interrupted { iterations }) => Err(Interrupted {
            iteration: iterations,
            dir: dir.path().to_path_buf(),
        }
        .into()),
        Err(e @ TrainError::NonFinite { .. }) => Err(anyhow::Error::new(e).context(format!(
            "{}/checkpoint.json keeps the best iterate",
            dir.path().display()
        ))),
        Err(e) => Err(e.into()),
        Ok(outcome) => match finished {
            Some(f) if args.method == Method::Pinn => self::finished(&f, dir.path()),
            _ => classical(&outcome, &request, &dir),
        },
    }
}

/// The progress of a PINN run on the terminal: the patient and the starting loss when
/// training begins (again, after a failed first network), then a progress bar.
struct Bar {
    /// Iterations of the schedule.
    total: usize,
    bar: Option<ProgressBar>,
}

impl Bar {
    fn clear(&mut self) {
        if let Some(bar) = self.bar.take() {
            bar.finish_and_clear();
        }
    }
}

impl Progress for Bar {
    fn started(&mut self, problem: &Problem, x0: &[f64], done: usize) {
        if self.bar.is_some() {
            self.clear();
            println!(
                "the first network failed its checks: training again with {} interior points per vessel",
                problem.settings.interior_points
            );
        }
        let p = problem.patient();
        println!(
            "patient {}: {:.1} y, HR {:.1} bpm, cfPWV {:.2} m/s, cuff {:.1}/{:.1} mmHg; mode {:?}; {} parameters; {} points",
            p.id,
            p.age_years,
            p.heart_rate_bpm,
            p.cfpwv_m_s,
            p.cuff_sbp_mmhg,
            p.cuff_dbp_mmhg,
            problem.mode,
            problem.parameters(),
            problem.points()
        );
        let e0 = problem.evaluate(x0);
        let mut line = format!("iteration {done}: loss {:.4e} =", e0.loss);
        for (name, v) in e0.terms.named() {
            let _ = write!(line, " {name} {v:.3e}");
        }
        println!("{line}");
        let bar = ProgressBar::new(self.total as u64);
        bar.set_style(
            ProgressStyle::with_template("{bar:30} {pos}/{len} {msg} [{elapsed}, eta {eta}]").expect("static template"),
        );
        bar.set_position(done as u64);
        self.bar = Some(bar);
    }

    fn record(&mut self, r: &Record) {
        if let Some(bar) = &self.bar {
            bar.set_position(r.iteration as u64);
            bar.set_message(format!("{} loss {:.3e} CO {:.2} L/min", r.phase, r.loss, r.co_l_min));
        }
    }
}

/// A run stopped by Ctrl-C, SIGTERM or SIGHUP after checkpointing: the process exits with
/// [`Interrupted::EXIT_CODE`] so that scripts and schedulers see the run is unfinished.
#[derive(Debug)]
pub struct Interrupted {
    iteration: usize,
    dir: PathBuf,
}

impl Interrupted {
    /// Exit status of an interrupted run (128 + SIGINT, the shells' convention).
    pub const EXIT_CODE: i32 = 130;
}

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "interrupted after {} iterations (checkpoint written); resume with: hemopinn invert --resume {}",
            self.iteration,
            self.dir.display()
        )
    }
}

impl std::error::Error for Interrupted {}

/// Prints a classical answer (its folder holds summary.json only).
fn classical(outcome: &Outcome, request: &Request, dir: &RunDir) -> Result<()> {
    let summary = &outcome.summary;
    let c = &outcome.classical().context("a classical plan's answer")?.result;
    if let Some(c) = &summary.self_consistency {
        for (k, r) in c.refits.iter().enumerate() {
            println!("refit {}: {}", k + 1, r.describe());
        }
        let f = &c.full_tree;
        println!(
            "the full tree at the answer minus the answer: cuff {:+.2}/{:+.2}, central {:+.2}/{:+.2} mmHg{}",
            f.cuff_sbp_mmhg,
            f.cuff_dbp_mmhg,
            f.central_sbp_mmhg,
            f.central_dbp_mmhg,
            if c.settled {
                ""
            } else {
                " (WARNING: the answer had not settled when the refits ran out)"
            }
        );
    }
    let k = &c.clinical;
    println!(
        "classical inverse: {} forward solves in {:.1} s: CO {:.2} L/min, cSBP/cDBP {:.1}/{:.1} mmHg, cuff {:.1}/{:.1} mmHg (target {:.1}/{:.1}); wrote {}/summary.json",
        c.forward_solves,
        c.wall_s,
        k.co_l_min,
        k.central.sbp_mmhg,
        k.central.dbp_mmhg,
        k.cuff.sbp_mmhg,
        k.cuff.dbp_mmhg,
        request.patient.cuff_sbp_mmhg,
        request.patient.cuff_dbp_mmhg,
        dir.path().display()
    );
    if let Some(u) = &summary.uncertainty {
        println!("{}", u.describe());
    }
    if let Some(w) = summary.cuff_misfit_warning() {
        println!("WARNING: {w}{}", prior_options(summary.mode));
    }
    if !c.converged {
        println!("WARNING: the optimiser stopped at its iteration budget before meeting its tolerance");
    }
    Ok(())
}

/// The options that widen the prior, after a clinical answer's misfit warning.
fn prior_options(mode: Mode) -> &'static str {
    match mode {
        Mode::Clinical => " (options --prior-sd-u, --prior-sd-rt, --prior-sd-ct)",
        _ => "",
    }
}

/// Plots and prints a finished PINN run.
fn finished(f: &Finished, dir: &Path) -> Result<()> {
    plot_convergence(&f.records, &dir.join("convergence.png"))?;
    plot_waveforms(f, &dir.join("waveforms.png"))?;
    let s = &f.summary;
    let pinn = s.pinn.as_ref().expect("a PINN run's summary");
    let c = &s.clinical;
    println!(
        "{} iterations ({:?}) in {:.1} s: CO {:.2} L/min (SV {:.1} ml), cSBP/cDBP {:.1}/{:.1} mmHg, cuff {:.1}/{:.1} mmHg (target {:.1}/{:.1}), loss {:.3e}",
        pinn.iterations,
        pinn.stop_reason,
        s.wall_time_s,
        c.co_l_min,
        c.sv_ml,
        c.central.sbp_mmhg,
        c.central.dbp_mmhg,
        c.cuff.sbp_mmhg,
        c.cuff.dbp_mmhg,
        s.patient.cuff_sbp_mmhg,
        s.patient.cuff_dbp_mmhg,
        pinn.loss.total
    );
    if let Some(r) = &pinn.rejected {
        println!(
            "the first network failed its checks (fit {}, physics {}); this answer is the second training's, on {} interior points per vessel",
            if r.fit_check.passed { "passed" } else { "failed" },
            if r.physics_check.passed { "passed" } else { "failed" },
            pinn.settings.interior_points
        );
    }
    let check = &pinn.fit_check;
    if !check.passed {
        println!(
            "warning: fit check failed: the dense cuff trace peaks {:.1} mmHg away from its training times (limit {CUFF_SAMPLING_TOLERANCE_MMHG}), \
             the held-out PDE residual is {:.1}x the training one (limit {PDE_RATIO_TOLERANCE}): the network may fit its collocation \
             points but not the equations between them; rerun with more points (e.g. --interior-points {})",
            check.cuff_sampling_mmhg,
            check.pde_ratio,
            4 * pinn.settings.interior_points
        );
    }
    let what = match s.mode {
        Mode::Clinical => "the posterior mode's balance of the cuff's error against the prior",
        _ => "what the physical solution nearest to the reading leaves",
    };
    println!(
        "cuff misfit {:.1} mmHg (the model's cuff {:.1}/{:.1} against the reading {:.1}/{:.1}: {what})",
        check.cuff_misfit_mmhg, c.cuff.sbp_mmhg, c.cuff.dbp_mmhg, s.patient.cuff_sbp_mmhg, s.patient.cuff_dbp_mmhg
    );
    if let Some(r) = &c.radial {
        println!(
            "radial beat misfit RMS {:.2} mmHg (the network's radial trace, calibrated to the cuff, against the recorded beat; delay {:.3} s)",
            r.rms_mmhg, r.delay_s
        );
    }
    if let Some(u) = &s.uncertainty {
        println!("{}", u.describe());
    }
    if let Some(w) = s.cuff_misfit_warning() {
        println!("WARNING: {w}{}", prior_options(s.mode));
    }
    let physics = &pinn.physics_check;
    println!(
        "physics check: mean flow conserved to {:.2}% (worst at {}; limit {:.1}%), forward re-solve at the inferred parameters RMS {} mmHg (limit {RESOLVE_TOLERANCE_MMHG}), cSBP {:+.1} mmHg against it; its misfit RMS {:.2} mmHg (in clinical mode the whole posterior in cuff mmHg), best neighbour {:.2} ({})",
        100.0 * physics.mass.worst,
        physics.mass.worst_at,
        100.0 * MASS_TOLERANCE,
        physics.resolve.rms_by_site(),
        physics.resolve.csbp_difference_mmhg,
        physics.optimality.misfit_rms_mmhg,
        physics.optimality.best_neighbour_rms_mmhg,
        physics.optimality.best_neighbour
    );
    if !physics.passed {
        println!(
            "WARNING: physics check failed: this answer is not a solution of the model's equations ({}); do not use it",
            physics.failures()
        );
    }
    println!(
        "wrote {}/{{summary.json, history.csv, waveforms.csv, resolve.csv, convergence.png, waveforms.png, checkpoint.json, model.safetensors, model.onnx, model.f64.onnx, model.json}}",
        dir.display()
    );
    Ok(())
}

fn plot_convergence(records: &[Record], path: &Path) -> Result<()> {
    let it: Vec<f64> = records.iter().map(|r| r.iteration as f64).collect();
    let log = |f: &dyn Fn(&Record) -> f64| records.iter().map(|r| f(r).max(1e-30).log10()).collect::<Vec<_>>();
    let mut series = vec![Series {
        dashed_as: None,
        label: "total".into(),
        x: &it,
        y: log(&|r| r.loss),
    }];
    for (k, name) in Terms::<f64>::NAMES.iter().enumerate() {
        if records.iter().any(|r| r.terms.into_array()[k] > 0.0) {
            series.push(Series {
                dashed_as: None,
                label: (*name).into(),
                x: &it,
                y: log(&|r| r.terms.into_array()[k]),
            });
        }
    }
    let co = Series {
        dashed_as: None,
        label: "CO".into(),
        x: &it,
        y: records.iter().map(|r| r.co_l_min).collect(),
    };
    Ok(panels_png(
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
    )?)
}

/// Pressure and velocity over one cycle at the sites of `waveforms.csv`, with the forward
/// re-solve's pressure at its sites dashed (on top of the PINN's when the PINN is physical).
fn plot_waveforms(f: &Finished, path: &Path) -> Result<()> {
    let w = &f.waveforms;
    if w.sites.is_empty() {
        bail!("no waveform sites to plot");
    }
    let series = |k: usize, scale: fn(f64) -> f64| {
        w.sites
            .iter()
            .map(|(site, v)| Series {
                label: (*site).into(),
                x: &w.times,
                y: v.iter().map(|f| scale(f[k])).collect(),
                dashed_as: None,
            })
            .collect::<Vec<_>>()
    };
    let mut pressure = series(1, pa_to_mmhg);
    let r = &f.resolve;
    for (site, forward, _) in &r.sites {
        if let Some(k) = w.sites.iter().position(|(s, _)| s == site) {
            pressure.push(Series {
                label: format!("{site} (forward re-solve)"),
                x: &r.times,
                y: forward.iter().map(|&p| pa_to_mmhg(p)).collect(),
                dashed_as: Some(k),
            });
        }
    }
    Ok(panels_png(
        path,
        &[
            Panel {
                title: "Pressure (PINN solid, forward solver at the PINN's parameters dashed)".into(),
                x_label: "t, s".into(),
                y_label: "P, mmHg".into(),
                series: pressure,
            },
            Panel {
                title: "Velocity (PINN)".into(),
                x_label: "t, s".into(),
                y_label: "u, m/s".into(),
                series: series(0, |u| u),
            },
        ],
    )?)
}
