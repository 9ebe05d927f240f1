//! `hemopinn cohort generate`: the virtual cohort (Latin hypercube draws, forward solves on
//! patient-scaled `reymond96`, patient files, `cohort.csv`, a pair plot).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use anyhow::{Context, Result};
use hemopinn_models::Tree;
use hemopinn_models::cohort::{
    CSV_HEADER, Recording, Subject, cuff_errors, draw, radial_recording, simulate, solver_config,
};
use hemopinn_models::patient::waveform::RadialWaveform;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;

use hemopinn_export::write_atomic;
use hemopinn_plot::scatter_matrix_png;

/// Largest cohort one command draws (each subject is a full-tree forward solve, ~10 s).
const MAX_SUBJECTS: usize = 10_000;

/// `cohort` subcommands.
#[derive(clap::Subcommand)]
pub enum Command {
    /// Draw and simulate a virtual cohort.
    Generate(Args),
    /// Solve and measure the external cohort: PWDB subjects, another model family.
    External(crate::external_cmd::pwdb::Args),
    /// Solve and measure the ADAN56 family: the population draws on ADAN56's network, a
    /// family nothing is calibrated on.
    Adan56(crate::external_cmd::adan56::Args),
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

/// Refuses an --out that holds a cohort unless `force`, then removes that cohort's files.
fn clear_old_cohort(out: &Path, force: bool) -> Result<()> {
    let patients = out.join("patients");
    let old: Vec<PathBuf> = match std::fs::read_dir(&patients) {
        Ok(entries) => entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "toml" || x == "csv"))
            .collect(),
        Err(_) => vec![],
    };
    let owned = [out.join("cohort.csv"), out.join("pairplot.png")];
    if old.is_empty() && !owned.iter().any(|f| f.exists()) {
        return Ok(());
    }
    anyhow::ensure!(
        force,
        "--out {} already holds a cohort ({} patient files); write the new one to another folder, or pass --force to replace it",
        out.display(),
        old.len()
    );
    for f in old.iter().chain(owned.iter().filter(|f| f.exists())) {
        std::fs::remove_file(f).with_context(|| format!("removing {} of the old cohort", f.display()))?;
    }
    Ok(())
}

/// Runs the subcommand.
pub fn run(cmd: &Command) -> Result<()> {
    let args = match cmd {
        Command::Generate(args) => args,
        Command::External(args) => return crate::external_cmd::pwdb::run(args),
        Command::Adan56(args) => return crate::external_cmd::adan56::run(args),
    };
    anyhow::ensure!(args.n >= 1, "--n must be at least 1");
    anyhow::ensure!(
        args.n <= MAX_SUBJECTS,
        "--n {} is more than {MAX_SUBJECTS} subjects; split the cohort over seeds",
        args.n
    );
    let errors = cuff_errors(args.n, args.seed, args.cuff_error_sd).context("--cuff-error-sd")?;
    let recording = Recording {
        rate_hz: args.radial_rate_hz,
        seconds: args.radial_seconds,
        noise_sd_mmhg: args.radial_noise_sd,
    };
    recording
        .validate()
        .context("--radial-noise-sd, --radial-rate-hz, --radial-seconds")?;
    clear_old_cohort(&args.out, args.force)?;
    let full = Tree::named_or_file(hemopinn_models::tree::builtin::REFERENCE_FULL)?;
    let draws = draw(args.n, args.seed);
    let cfg = solver_config(&full);
    let bar = ProgressBar::new(args.n as u64);
    bar.set_style(ProgressStyle::with_template(
        "{bar:40} {pos}/{len} subjects [{elapsed} < {eta}] {msg}",
    )?);
    let failures = Mutex::new(Vec::new());
    let start = std::time::Instant::now();
    let results: Vec<Option<(Subject, RadialWaveform, f64)>> = draws
        .par_iter()
        .zip(errors.par_iter())
        .enumerate()
        .map(|(i, (d, &error))| {
            let t0 = std::time::Instant::now();
            let r = simulate(&full, d, &cfg, error)
                .map_err(|e| e.to_string())
                .and_then(|s| {
                    let w = radial_recording(&s.solution, &recording, args.seed, i)
                        .ok_or_else(|| "the full tree has no radial site".to_string())?;
                    w.validate(
                        &s.patient.id,
                        s.patient.period_s(),
                        (s.patient.cuff_sbp_mmhg, s.patient.cuff_dbp_mmhg),
                    )
                    .map_err(|e| e.to_string())?;
                    Ok((s, w))
                });
            bar.inc(1);
            match r {
                Ok((s, w)) => Some((s, w, t0.elapsed().as_secs_f64())),
                Err(e) => {
                    bar.println(format!("{}: failed, skipped: {e}", d.id));
                    failures
                        .lock()
                        .expect("no panics while holding the lock")
                        .push((d.id.clone(), e));
                    None
                }
            }
        })
        .collect();
    bar.finish_and_clear();
    let wall = start.elapsed().as_secs_f64();
    let dir = args.out.join("patients");
    let mut csv = format!("{CSV_HEADER}\n");
    let (mut age, mut pwv, mut co, mut csbp) = (vec![], vec![], vec![], vec![]);
    for (d, r) in draws.iter().zip(&results) {
        let Some((s, w, secs)) = r else {
            writeln!(csv, "{}", d.failed_csv_row())?;
            continue;
        };
        let p = &s.patient;
        let file = format!("{}_radial.csv", p.id);
        write_atomic(&dir.join(&file), w.to_csv().as_bytes())?;
        let with_file = hemopinn_models::patient::Patient {
            radial_waveform: Some(RadialWaveform {
                file: Some(file),
                ..Default::default()
            }),
            ..p.clone()
        };
        write_atomic(&dir.join(format!("{}.toml", p.id)), with_file.to_toml().as_bytes())?;
        writeln!(csv, "{}", s.csv_row(*secs))?;
        age.push(p.age_years);
        pwv.push(p.cfpwv_m_s);
        co.push(s.metrics.co_l_min);
        csbp.push(s.metrics.central.sbp_mmhg);
    }
    write_atomic(&args.out.join("cohort.csv"), csv.as_bytes())?;
    if !age.is_empty() {
        scatter_matrix_png(
            &args.out.join("pairplot.png"),
            &format!(
                "virtual cohort (n = {}, seed {}, cuff error SD {} mmHg, radial noise SD {} mmHg)",
                age.len(),
                args.seed,
                args.cuff_error_sd,
                args.radial_noise_sd
            ),
            &[
                ("age [y]", &age),
                ("cfPWV [m/s]", &pwv),
                ("CO [L/min]", &co),
                ("cSBP [mmHg]", &csbp),
            ],
        )
        .context("writing the pair plot")?;
    }
    let failures = failures.into_inner().expect("lock not poisoned");
    println!(
        "cohort: {} of {} subjects simulated in {:.1} s ({} threads); wrote {}/{{cohort.csv, pairplot.png, patients/}}",
        age.len(),
        args.n,
        wall,
        rayon::current_num_threads(),
        args.out.display()
    );
    for (id, e) in &failures {
        println!("  failed: {id}: {e}");
    }
    Ok(())
}
