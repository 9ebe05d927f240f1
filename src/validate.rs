//! `hemopinn validate`: the in-silico validation study of a cohort (`hemopinn_train::study`):
//! the PINN and the classical baseline on every subject, resumably, then `VALIDATION.md`,
//! `validation.json`, `correlation.png` and `bland_altman.png`. This file parses and shows
//! progress.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use hemopinn_train::network::{Backend, Precision};
use hemopinn_train::problem::Init;
use hemopinn_train::problem::{Mode, Settings};
use hemopinn_train::study::report::Report;
use hemopinn_train::study::{StudyConfig, StudyMethods, SubjectResult, load_cohort};
use hemopinn_train::trainer::{Evaluator, Schedule};
use indicatif::{ProgressBar, ProgressStyle};

use crate::prior_args::PriorArgs;

/// Arguments of `validate`.
#[derive(clap::Args)]
pub struct Args {
    /// Cohort folder (`patients/*.toml` with their `[known]` truth).
    #[arg(long)]
    cohort: PathBuf,
    /// `validation` (Windkessels at their true values, CO learned) or `clinical`.
    #[arg(long, default_value = "validation")]
    mode: Mode,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    /// SSBroyden2 iterations per subject.
    #[arg(long, default_value_t = 4000, value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
    iters: u64,
    /// Rprop warm-up iterations per subject [default: 0 with --init pretrained, 100 with
    /// xavier].
    #[arg(long, value_parser = clap::value_parser!(u64).range(0..=1_000_000))]
    rprop: Option<u64>,
    /// `both` (the PINN and the classical baseline) or `classical` (the baseline alone: forward
    /// solves, minutes for a cohort).
    #[arg(long, default_value = "both")]
    methods: StudyMethods,
    /// Subjects solved at once (a PINN uses two cores when they are free: `--jobs 1` on a
    /// 2-core machine).
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u64).range(1..=256), conflicts_with = "batch")]
    jobs: u64,
    /// Solve this many subjects at once with their PINN trainings evaluated as one batch (one
    /// batched network over the P patients: what fills a GPU, `--backend wgpu`); each answer
    /// is the one it has alone, to the bit on the CPU backend.
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=1024))]
    batch: Option<u64>,
    /// Most optimiser iterations of the classical baseline per subject (Brent in validation
    /// mode: one forward solve each; Gauss-Newton steps in clinical mode: seven solves, two at
    /// a time) [default: 60 in validation mode, 20 in clinical mode].
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=100_000))]
    classical_iters: Option<u64>,
    /// How each PINN starts: `pretrained` (train/pretrained/reymond8.json) or `xavier`.
    #[arg(long, default_value = "pretrained")]
    init: Init,
    /// Run every PINN's every iteration (no stop when its answer has settled; see `invert
    /// --all-iters`).
    #[arg(long)]
    all_iters: bool,
    #[command(flatten)]
    prior: PriorArgs,
    /// Interior collocation points per vessel of the PINN.
    #[arg(long, default_value_t = Settings::default().interior_points as u64, value_parser = clap::value_parser!(u64).range(8..))]
    interior_points: u64,
    /// When a trained PINN is not trusted (a failed fit check: its held-out PDE residual is
    /// over 5x the training one, or its dense cuff trace and its cuff times disagree by more
    /// than 2 mmHg; or a failed physics check: mass, forward re-solve, optimality), train it
    /// again with this many interior points per vessel, starting from the first network; 0:
    /// never.
    #[arg(long, default_value_t = 1024)]
    refine_points: u64,
    /// Tensor precision of each PINN's network and loss: f32 (speed) or f64 (the reference).
    #[arg(long, default_value_t = Settings::default().precision)]
    precision: Precision,
    /// Tensor backend of the PINNs: flex (CPU) or wgpu (GPU, f32 only; a build with
    /// `--features wgpu`).
    #[arg(long, default_value = "flex")]
    backend: Backend,
    /// Keep each subject's tree fitted at the prior (by default both methods refit it at
    /// their answer and invert again until CO moves < 0.5% and cSBP < 0.5 mmHg).
    #[arg(long)]
    tree_at_prior: bool,
}

/// Runs the subcommand.
pub fn run(args: &Args) -> Result<()> {
    if args.mode == Mode::Forward {
        bail!("--mode forward: a validation study inverts; use 'validation' or 'clinical'");
    }
    let patients = load_cohort(&args.cohort).with_context(|| {
        format!(
            "--cohort {} (a folder made by `hemopinn cohort generate`, `cohort external` or `cohort adan56`)",
            args.cohort.display()
        )
    })?;
    let defaults = StudyConfig::default_for(args.mode);
    let config = StudyConfig {
        methods: args.methods,
        schedule: Schedule::asked(
            args.init,
            args.rprop.map(|n| n as usize),
            Some(args.iters as usize),
            defaults.schedule.redraw_every,
            args.all_iters,
        ),
        interior_points: args.interior_points as usize,
        refine_points: args.refine_points as usize,
        classical_iters: args.classical_iters.map_or(defaults.classical_iters, |n| n as usize),
        prior: args.prior.prior()?,
        init: args.init,
        use_radial: args.prior.use_radial(),
        precision: args.precision,
        backend: args.backend,
        self_consistent: if args.tree_at_prior {
            None
        } else {
            defaults.self_consistent
        },
        ..defaults
    };
    let start = Instant::now();
    let bar = ProgressBar::new(patients.len() as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} subjects {msg} [{elapsed}, eta {eta}]")
            .expect("static template"),
    );
    let on_subject = |r: &SubjectResult| {
        bar.inc(1);
        if !r.reused {
            let e = r.pinn.as_ref().unwrap_or(&r.classical);
            bar.set_message(format!("last: {} CO {:.2} vs {:.2}", r.id, e.co_l_min, r.true_co_l_min));
        }
    };
    let (jobs, evaluator) = match args.batch {
        Some(p) => (p as usize, Evaluator::together()),
        None => (args.jobs as usize, Evaluator::Alone),
    };
    let subjects = args.out.join("subjects");
    let results = hemopinn_train::study::run(&patients, &config, jobs, &evaluator, &subjects, &on_subject);
    bar.finish_and_clear();
    let mut report = Report::new(results?, &config, jobs, start.elapsed().as_secs_f64());
    if let Some(counts) = evaluator.counts() {
        report = report.with_batches(counts);
    }
    // A cohort folder may say where its truth comes from (`hemopinn cohort external` does).
    if let Ok(truth) = std::fs::read_to_string(args.cohort.join("TRUTH.txt")) {
        report = report.with_truth(truth.trim());
    }
    report.write(&args.out)?;
    hemopinn_report::study_figures(&report.per_subject, &args.out)?;
    hemopinn_report::write_study_page(&report, &args.out)?;
    let pinn = report.pinn.as_ref().map_or(String::new(), |p| {
        format!("PINN r(CO) {:.4}, r(cSBP) {:.4}; ", p.co.pearson_r, p.csbp.pearson_r)
    });
    println!(
        "{} subjects in {:.1} s: {pinn}classical r(CO) {:.4}, r(cSBP) {:.4}; wrote {}/{{VALIDATION.md, report.html, validation.json, correlation.png, bland_altman.png, subjects/}}",
        report.subjects,
        report.total_wall_s,
        report.classical.co.pearson_r,
        report.classical.csbp.pearson_r,
        args.out.display()
    );
    Ok(())
}
