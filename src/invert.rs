//! `hemopinn invert`: the inverse solve of one patient on the truncated `reymond8` tree
//! (`hemopinn_train::inversion::invert` into the run folder's sink,
//! `hemopinn_train::run_dir::Folder`), with checkpoints, `--resume` and a clean stop on
//! Ctrl-C; this file parses, prints and plots.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use hemopinn_models::patient::Patient;
use hemopinn_train::TrainError;
use hemopinn_train::inversion::self_consistent::Settled;
use hemopinn_train::inversion::{Method, Outcome, Plan, Refine, Request, Summary, invert};
use hemopinn_train::network::{Backend, Precision};
use hemopinn_train::problem::{Init, Mode, Problem, Settings, Weights};
use hemopinn_train::run_dir::{Checkpoint, Finished, Folder, Progress, RunDir};
use hemopinn_train::trainer::{Record, Schedule};
use indicatif::{ProgressBar, ProgressStyle};

use crate::prior_args::PriorArgs;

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
            let told = if args.iters.is_some() {
                "as asked by --iters"
            } else {
                "its own schedule"
            };
            println!("resuming {}: {}", dir.display(), c.progress(told));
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
    let stop = crate::cohort_cmd::stop_flag();
    let mut progress = Bar {
        total: request.schedule.total(),
        bar: None,
    };
    let mut sink = Folder::new(&dir, checkpoint, args.checkpoint_every as usize, &stop, &mut progress);
    let outcome = invert(&request, &plan, &mut sink);
    let finished = sink.into_finished();
    progress.clear();
    match outcome {
        Err(e @ TrainError::Interrupted { .. }) => Err(anyhow::Error::new(e).context(format!(
            "checkpoint written; resume with: hemopinn invert --resume {}",
            dir.path().display()
        ))),
        Err(e @ TrainError::NonFinite { .. }) => Err(anyhow::Error::new(e).context(format!(
            "{}/checkpoint.json keeps the best iterate",
            dir.path().display()
        ))),
        Err(e) => Err(e.into()),
        Ok(outcome) => match finished {
            Some(f) if args.method == Method::Pinn => self::finished(&f, dir.path()),
            _ => classical(&outcome, &dir),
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
        for line in problem.describe_start(x0, done) {
            println!("{line}");
        }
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

/// Prints a classical answer (its folder holds summary.json only).
fn classical(outcome: &Outcome, dir: &RunDir) -> Result<()> {
    hemopinn_report::write_run_page(&outcome.summary, dir.path())?;
    print_summary(&outcome.summary);
    println!("wrote {}/{{summary.json, report.html}}", dir.path().display());
    Ok(())
}

/// Prints a summary in words, with the options that act on its warnings.
fn print_summary(s: &Summary) {
    for line in s.describe() {
        println!("{line}");
    }
    if let Some(w) = s.cuff_misfit_warning() {
        println!("WARNING: {w}{}", prior_options(s.mode));
    }
    if let Some(p) = s.pinn.as_ref().filter(|p| !p.fit_check.passed) {
        println!("(more points: --interior-points {})", 4 * p.settings.interior_points);
    }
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
    hemopinn_report::convergence_png(&f.records, &dir.join("convergence.png"))?;
    hemopinn_report::waveforms_png(f, &dir.join("waveforms.png"))?;
    hemopinn_report::write_run_page(&f.summary, dir)?;
    print_summary(&f.summary);
    println!(
        "wrote {}/{{summary.json, report.html, history.csv, waveforms.csv, resolve.csv, convergence.png, waveforms.png, checkpoint.json, model.safetensors, model.onnx, model.f64.onnx, model.json}}",
        dir.display()
    );
    Ok(())
}
