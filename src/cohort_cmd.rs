//! `hemopinn cohort`: the cohort folders (`hemopinn_cohorts`). `generate` draws and simulates
//! the virtual cohort; `external` solves and measures PWDB's subjects; `adan56` the population
//! on ADAN56's network. The external passes resume when run again on the same folder and stop
//! cleanly on Ctrl-C or SIGTERM. This file parses, shows the progress and prints.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::{Context, Result};
use hemopinn_cohorts::{Clinic, FolderError, MAX_SUBJECTS, OwnCohort, Progress};
use hemopinn_models::cohort::Recording;
use hemopinn_models::pwdb::default_data_dir;
use indicatif::{ProgressBar, ProgressStyle};

/// `cohort` subcommands.
#[derive(clap::Subcommand)]
pub enum Command {
    /// Draw and simulate a virtual cohort.
    Generate(Args),
    /// Solve and measure the external cohort: PWDB subjects, another model family.
    External(PwdbArgs),
    /// Solve and measure the ADAN56 family: the population draws on ADAN56's network, a
    /// family nothing is calibrated on.
    Adan56(Adan56Args),
}

/// Arguments of `cohort generate`.
#[derive(clap::Args)]
pub struct Args {
    /// Number of subjects.
    #[arg(long, default_value_t = 50)]
    n: usize,
    /// Random seed (the same seed gives the same cohort).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    /// SD of a seeded cuff device error added to each simulated SBP and DBP, mmHg (independent
    /// normal errors, from the seed's own stream: the same subjects and truth as without;
    /// `cohort.csv` lists each error). The default is the error the posterior assumes (a
    /// clinic's reading carries one); 0: the reading is the simulated cuff site's.
    #[arg(long, default_value_t = 5.0)]
    cuff_error_sd: f64,
    /// SD of seeded white noise added to each sample of the subjects' radial waveforms, mmHg
    /// (0: the simulated radial site as it is). Each subject's `patients/<id>_radial.csv` is
    /// recorded from a random moment of the cycle; clinical studies use it unless told to
    /// ignore it.
    #[arg(long, default_value_t = 0.0)]
    radial_noise_sd: f64,
    /// Sampling rate of the radial waveforms, Hz.
    #[arg(long, default_value_t = 128.0)]
    radial_rate_hz: f64,
    /// Length of the radial waveforms, s.
    #[arg(long, default_value_t = 8.0)]
    radial_seconds: f64,
    /// Replace the cohort already in --out (its patient files, table and plot are removed
    /// first, so that no subject of the old cohort is left among the new).
    #[arg(long)]
    force: bool,
}

/// How the clinic measures each subject (the options both external cohorts take).
#[derive(Debug, Clone, clap::Args)]
pub struct ClinicArgs {
    /// SD of the cuff's seeded device error, mmHg.
    #[arg(long, default_value_t = Clinic::default().cuff_error_sd_mmhg)]
    cuff_error_sd: f64,
    /// SD of the tonometer's white noise on the radial recording, mmHg.
    #[arg(long, default_value_t = Clinic::default().radial_noise_sd_mmhg)]
    radial_noise_sd: f64,
    /// Seed of the device errors and recordings (and of `cohort adan56`'s population draws).
    #[arg(long, default_value_t = Clinic::default().seed)]
    seed: u64,
}

impl ClinicArgs {
    fn clinic(&self) -> Clinic {
        Clinic {
            cuff_error_sd_mmhg: self.cuff_error_sd,
            radial_noise_sd_mmhg: self.radial_noise_sd,
            seed: self.seed,
        }
    }
}

/// Arguments of `cohort external`.
#[derive(clap::Args)]
pub struct PwdbArgs {
    /// Output folder (resumed when it holds a cohort of the same settings).
    #[arg(long)]
    out: PathBuf,
    /// Only the first N subjects of the cohort (every 13th PWDB subject from 1; 337 in all).
    #[arg(long)]
    first: Option<usize>,
    /// How the clinic measures.
    #[command(flatten)]
    clinic: ClinicArgs,
    /// The PWDB data folder (configurations, geometry, names, flow template).
    #[arg(long)]
    pwdb: Option<PathBuf>,
}

/// Arguments of `cohort adan56`.
#[derive(clap::Args)]
pub struct Adan56Args {
    /// Output folder (resumed when it holds a cohort of the same settings).
    #[arg(long)]
    out: PathBuf,
    /// Number of subjects (population draws, as `cohort generate --n`).
    #[arg(long, default_value_t = 50)]
    n: usize,
    /// How the clinic measures.
    #[command(flatten)]
    clinic: ClinicArgs,
}

/// A progress bar over a pass's subjects.
struct Bar(ProgressBar);

impl Bar {
    fn new() -> Self {
        let bar = ProgressBar::new(0);
        bar.set_style(
            ProgressStyle::with_template("{bar:40} {pos}/{len} subjects [{elapsed} < {eta}] {msg}")
                .expect("static template"),
        );
        Self(bar)
    }
}

impl Progress for Bar {
    fn begin(&self, todo: usize, total: usize) {
        if todo < total {
            println!("resuming: {} of {total} subjects already solved", total - todo);
        }
        self.0.set_length(todo as u64);
    }
    fn step(&self) {
        self.0.inc(1);
    }
    fn line(&self, line: &str) {
        self.0.println(line);
    }
    fn end(&self) {
        self.0.finish_and_clear();
    }
}

/// A stop flag set by Ctrl-C, SIGTERM or SIGHUP.
pub fn stop_flag() -> Arc<AtomicBool> {
    let stop = Arc::new(AtomicBool::new(false));
    let set = stop.clone();
    // Only fails if a handler is already set (not in this process).
    let _ = ctrlc::set_handler(move || set.store(true, Ordering::SeqCst));
    stop
}

/// The command line's fix for a cohort folder's error.
fn advised(e: FolderError, option: &str) -> anyhow::Error {
    match e {
        FolderError::Occupied { .. } => anyhow::anyhow!("--out: {e}: pass --force to replace it"),
        FolderError::Count { .. } => anyhow::anyhow!("{option}: {e}"),
        FolderError::Cohort(_) => anyhow::Error::new(e).context("--cuff-error-sd, --radial-noise-sd"),
        e => anyhow::Error::new(e).context("--out"),
    }
}

/// Runs the subcommand.
pub fn run(cmd: &Command) -> Result<()> {
    match cmd {
        Command::Generate(args) => generate(args),
        Command::External(args) => {
            let data = args.pwdb.clone().unwrap_or_else(default_data_dir);
            let stop = stop_flag();
            let p = hemopinn_cohorts::pwdb(&args.out, args.first, &args.clinic.clinic(), &data, &Bar::new(), &stop)
                .map_err(|e| advised(e, "--first"))?;
            println!("external cohort: {p}; wrote {}", args.out.display());
            Ok(())
        }
        Command::Adan56(args) => {
            anyhow::ensure!(
                (1..=MAX_SUBJECTS).contains(&args.n),
                "--n {}: must be 1 to {MAX_SUBJECTS}",
                args.n
            );
            let stop = stop_flag();
            let p = hemopinn_cohorts::adan56(&args.out, args.n, &args.clinic.clinic(), &Bar::new(), &stop)
                .map_err(|e| advised(e, "--n"))?;
            println!("ADAN56 cohort: {p}; wrote {}", args.out.display());
            Ok(())
        }
    }
}

/// `cohort generate`.
fn generate(args: &Args) -> Result<()> {
    let c = OwnCohort {
        n: args.n,
        seed: args.seed,
        cuff_error_sd_mmhg: args.cuff_error_sd,
        recording: Recording {
            rate_hz: args.radial_rate_hz,
            seconds: args.radial_seconds,
            noise_sd_mmhg: args.radial_noise_sd,
        },
        force: args.force,
    };
    let g = hemopinn_cohorts::generate(&args.out, &c, &Bar::new())
        .map_err(|e| advised(e, "--n"))
        .context("cohort generate")?;
    println!(
        "wrote {}/{{cohort.csv, pairplot.png, patients/}}: cohort of {g}",
        args.out.display()
    );
    Ok(())
}
