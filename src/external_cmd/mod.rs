//! The external cohorts' commands, `hemopinn cohort external` (PWDB, [`pwdb`]) and
//! `hemopinn cohort adan56` ([`adan56`]), and what they share: each subject's patient file,
//! radial recording and record are written as it is solved, a stopped run (Ctrl-C, SIGTERM) is
//! resumed by running the same command again, and a folder made with other settings is
//! refused.

pub mod adan56;
pub mod pwdb;

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use anyhow::{Context, Result};
use hemopinn_models::cohort::Recording;
use hemopinn_models::external::{Measured, Measurement};
use hemopinn_models::patient::waveform::RadialWaveform;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use hemopinn_export::{write_atomic, write_json};

/// How the clinic measures each subject (the options both external cohorts take).
#[derive(Debug, Clone, clap::Args)]
pub struct ClinicArgs {
    /// SD of the cuff's seeded device error, mmHg.
    #[arg(long, default_value_t = 5.0)]
    cuff_error_sd: f64,
    /// SD of the tonometer's white noise on the radial recording, mmHg.
    #[arg(long, default_value_t = 1.0)]
    radial_noise_sd: f64,
    /// Seed of the device errors and recordings (and of `cohort adan56`'s population draws).
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

impl ClinicArgs {
    /// The measurement, its recording checked.
    fn measurement(&self) -> Result<Measurement> {
        let m = Measurement {
            cuff_error_sd_mmhg: self.cuff_error_sd,
            recording: Recording {
                noise_sd_mmhg: self.radial_noise_sd,
                ..Recording::default()
            },
            seed: self.seed,
        };
        m.recording.validate().context("--radial-noise-sd")?;
        Ok(m)
    }

    /// How the subjects were measured, for `TRUTH.txt`.
    fn described(&self) -> String {
        format!(
            "measured as a clinic would (cuff device error SD {} mmHg, cfPWV foot to foot, tonometer noise SD {} mmHg)",
            self.cuff_error_sd, self.radial_noise_sd
        )
    }
}

/// What made a cohort; a folder's subjects all share it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Settings {
    schema: u32,
    family: String,
    /// PWDB: every how many-th subject is taken.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    stride: Option<u32>,
    /// ADAN56: how many population draws (a Latin hypercube's strata depend on it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    subjects: Option<usize>,
    measurement: Measurement,
}

/// A subject's record: what was measured, or why it could not be.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
enum Outcome<S> {
    Solved(S),
    Failed(String),
}

/// What every external subject's record holds beside its family's parameters: the truth, the
/// clinic's measurement and the solve.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Truth {
    co_l_min: f64,
    sv_ml: f64,
    csbp_mmhg: f64,
    cdbp_mmhg: f64,
    cuff_sbp_true_mmhg: f64,
    cuff_dbp_true_mmhg: f64,
    cuff_error_sbp_mmhg: f64,
    cuff_error_dbp_mmhg: f64,
    cfpwv_m_s: f64,
    path_m: f64,
    cycles: usize,
    solve_s: f64,
}

impl Truth {
    /// The CSV columns, in [`Self::csv`]'s order.
    const HEADER: &str = "co_l_min,sv_ml,csbp_mmhg,cdbp_mmhg,cuff_sbp_true_mmhg,cuff_dbp_true_mmhg,\
                          cuff_error_sbp_mmhg,cuff_error_dbp_mmhg,cfpwv_m_s,path_m,cycles,solve_s";
    /// How many columns [`Self::HEADER`] names.
    const COLUMNS: usize = 12;

    fn of(m: &Measured, solve_s: f64) -> Self {
        let cuff = m.metrics.cuff.expect("a measured subject has a cuff");
        Self {
            co_l_min: m.metrics.co_l_min,
            sv_ml: m.metrics.sv_ml,
            csbp_mmhg: m.metrics.central.sbp_mmhg,
            cdbp_mmhg: m.metrics.central.dbp_mmhg,
            cuff_sbp_true_mmhg: cuff.sbp_mmhg,
            cuff_dbp_true_mmhg: cuff.dbp_mmhg,
            cuff_error_sbp_mmhg: m.cuff_error_mmhg.0,
            cuff_error_dbp_mmhg: m.cuff_error_mmhg.1,
            cfpwv_m_s: m.transit.cfpwv_m_s,
            path_m: m.transit.path_m,
            cycles: m.solution.cycles,
            solve_s,
        }
    }

    /// The CSV cells.
    fn csv(&self) -> String {
        format!(
            "{:.4},{:.3},{:.2},{:.2},{:.2},{:.2},{:.2},{:.2},{:.3},{:.4},{},{:.1}",
            self.co_l_min,
            self.sv_ml,
            self.csbp_mmhg,
            self.cdbp_mmhg,
            self.cuff_sbp_true_mmhg,
            self.cuff_dbp_true_mmhg,
            self.cuff_error_sbp_mmhg,
            self.cuff_error_dbp_mmhg,
            self.cfpwv_m_s,
            self.path_m,
            self.cycles,
            self.solve_s
        )
    }
}

/// Writes settings.json, or checks that the folder's equal `settings`.
fn claim(out: &Path, settings: &Settings) -> Result<()> {
    let path = out.join("settings.json");
    if let Ok(text) = std::fs::read_to_string(&path) {
        let old: Settings = serde_json::from_str(&text).with_context(|| format!("reading {}", path.display()))?;
        anyhow::ensure!(
            &old == settings,
            "--out {} holds an external cohort made with other settings ({}); write this one to another folder, \
             or rerun with that folder's settings to resume it",
            out.display(),
            text.trim()
        );
        return Ok(());
    }
    std::fs::create_dir_all(out.join("records")).with_context(|| format!("creating {}", out.display()))?;
    Ok(write_json(&path, settings)?)
}

/// Writes a cohort folder's `TRUTH.txt` (what its subjects are), creating `patients/`.
fn write_truth(dir: &Path, truth: &str) -> Result<()> {
    std::fs::create_dir_all(dir.join("patients")).with_context(|| format!("creating {}", dir.display()))?;
    Ok(write_atomic(&dir.join("TRUTH.txt"), format!("{truth}\n").as_bytes())?)
}

/// Writes a measured subject's patient file and radial recording into cohort folder `dir`.
fn write_patient(dir: &Path, m: &Measured) -> Result<()> {
    let dir = dir.join("patients");
    let id = &m.patient.id;
    let file = format!("{id}_radial.csv");
    write_atomic(&dir.join(&file), m.radial.to_csv().as_bytes())?;
    let patient = hemopinn_models::patient::Patient {
        radial_waveform: Some(RadialWaveform {
            file: Some(file),
            ..Default::default()
        }),
        ..m.patient.clone()
    };
    Ok(write_atomic(
        &dir.join(format!("{id}.toml")),
        patient.to_toml().as_bytes(),
    )?)
}

/// A finished or interrupted pass over the subjects.
struct Run {
    stopped: bool,
    start: Instant,
}

impl Run {
    /// Says what the folder holds; an error if the pass was interrupted.
    fn finish(self, what: &str, ok: usize, failed: usize, missing: usize, out: &Path) -> Result<()> {
        println!(
            "{what}: {ok} subjects solved, {failed} failed, {missing} still to do ({:.1} s, {} threads); wrote {}",
            self.start.elapsed().as_secs_f64(),
            rayon::current_num_threads(),
            out.display()
        );
        anyhow::ensure!(!self.stopped, "interrupted: run the same command again to resume");
        Ok(())
    }
}

/// Solves the subjects `todo` of a cohort of `total` in parallel with a progress bar, until
/// done or Ctrl-C / SIGTERM. `solve(number, start)` writes the subject's files and returns
/// a line to print (a failure it recorded) or None.
fn solve_all(
    out: &Path,
    total: usize,
    todo: &[u32],
    solve: impl Fn(u32, Instant) -> Result<Option<String>> + Sync,
) -> Result<Run> {
    if todo.len() < total {
        println!(
            "resuming {}: {} of {total} subjects already solved",
            out.display(),
            total - todo.len(),
        );
    }
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        // Only fails if a handler is already set (not in this process).
        let _ = ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst));
    }
    let bar = ProgressBar::new(todo.len() as u64);
    bar.set_style(ProgressStyle::with_template(
        "{bar:40} {pos}/{len} subjects [{elapsed} < {eta}] {msg}",
    )?);
    let start = Instant::now();
    todo.par_iter().try_for_each(|&n| -> Result<()> {
        if stop.load(Ordering::SeqCst) {
            return Ok(());
        }
        if let Some(line) = solve(n, Instant::now())? {
            bar.println(line);
        }
        bar.inc(1);
        Ok(())
    })?;
    bar.finish_and_clear();
    Ok(Run {
        stopped: stop.load(Ordering::SeqCst),
        start,
    })
}

/// Rebuilds a cohort's CSV from its records at `paths` (in order; a missing one is still to
/// do): `row(record)` is its line and whether it was solved. Returns (solved, failed, missing).
fn write_records_csv<R: serde::de::DeserializeOwned>(
    csv_path: &Path,
    header: &str,
    paths: impl Iterator<Item = PathBuf>,
    row: impl Fn(&R) -> (String, bool),
) -> Result<(usize, usize, usize)> {
    let mut csv = format!("{header}\n");
    let (mut ok, mut failed, mut missing) = (0, 0, 0);
    for path in paths {
        let Ok(text) = std::fs::read_to_string(&path) else {
            missing += 1;
            continue;
        };
        let r: R = serde_json::from_str(&text).with_context(|| format!("reading {}", path.display()))?;
        let (line, solved) = row(&r);
        if solved {
            ok += 1;
        } else {
            failed += 1;
        }
        csv.push_str(&line);
        csv.push('\n');
    }
    write_atomic(csv_path, csv.as_bytes())?;
    Ok((ok, failed, missing))
}
