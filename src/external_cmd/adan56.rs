//! `hemopinn cohort adan56`: the ADAN56 family ([`hemopinn_models::adan56`]), the own
//! cohort's population draws on ADAN56's network, resumable ([`super`]). Nothing is
//! calibrated on it: every subject is held out.
//!
//! Layout of `--out`: `settings.json`; `held_out/patients/` (a cohort folder `hemopinn
//! validate --cohort` takes); `records/adan56_NNN.json`; and `adan56.csv`, one row per
//! subject, rebuilt from the records at the end of every run.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use hemopinn_models::adan56::{Adan56Subject, Family, subject_id};
use hemopinn_models::cohort::{cuff_errors, draw};
use serde::{Deserialize, Serialize};

use super::{Outcome, Settings, Truth, claim, solve_all, write_patient, write_records_csv, write_truth};
use hemopinn_export::write_json;

/// Version of `settings.json` and the records.
const SCHEMA: u32 = 1;

/// Most subjects one command draws.
const MAX_SUBJECTS: usize = 10_000;

/// Arguments of `cohort adan56`.
#[derive(clap::Args)]
pub struct Args {
    /// Output folder (resumed when it holds a cohort of the same settings).
    #[arg(long)]
    out: PathBuf,
    /// Number of subjects (population draws, as `cohort generate --n`).
    #[arg(long, default_value_t = 50)]
    n: usize,
    /// How the clinic measures.
    #[command(flatten)]
    clinic: super::ClinicArgs,
}

/// A solved subject's draw, network factors, truth and measurements.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Solved {
    age_years: f64,
    hr_bpm: f64,
    drawn_sv_ml: f64,
    drawn_map_mmhg: f64,
    drawn_cfpwv_m_s: f64,
    lambda_ct: f64,
    stiffness_factor: f64,
    resistance_factor: f64,
    #[serde(flatten)]
    truth: Truth,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct Record {
    number: u32,
    outcome: Outcome<Solved>,
}

impl Record {
    fn of(s: &Adan56Subject, solve_s: f64) -> Self {
        let d = &s.draw;
        Self {
            number: s.number as u32,
            outcome: Outcome::Solved(Solved {
                age_years: d.age_years,
                hr_bpm: d.heart_rate_bpm,
                drawn_sv_ml: d.sv_ml,
                drawn_map_mmhg: d.map_mmhg,
                drawn_cfpwv_m_s: d.cfpwv_m_s,
                lambda_ct: d.lambda_ct,
                stiffness_factor: s.stiffness_factor,
                resistance_factor: s.resistance_factor,
                truth: Truth::of(&s.measured, solve_s),
            }),
        }
    }

    fn header() -> String {
        format!(
            "number,status,age_years,hr_bpm,drawn_sv_ml,drawn_map_mmhg,drawn_cfpwv_m_s,lambda_ct,stiffness_factor,\
             resistance_factor,{}",
            Truth::HEADER
        )
    }

    fn csv_row(&self) -> String {
        match &self.outcome {
            Outcome::Failed(reason) => format!(
                "{},\"failed: {}\"{}",
                self.number,
                reason.replace('"', "'"),
                ",".repeat(8 + Truth::COLUMNS)
            ),
            Outcome::Solved(r) => format!(
                "{},ok,{:.1},{:.2},{:.2},{:.2},{:.3},{:.3},{:.4},{:.4},{}",
                self.number,
                r.age_years,
                r.hr_bpm,
                r.drawn_sv_ml,
                r.drawn_map_mmhg,
                r.drawn_cfpwv_m_s,
                r.lambda_ct,
                r.stiffness_factor,
                r.resistance_factor,
                r.truth.csv()
            ),
        }
    }
}

fn record_path(out: &Path, number: u32) -> PathBuf {
    out.join("records")
        .join(format!("{}.json", subject_id(number as usize)))
}

/// Runs the subcommand.
pub fn run(args: &Args) -> Result<()> {
    anyhow::ensure!(
        (1..=MAX_SUBJECTS).contains(&args.n),
        "--n {}: must be 1 to {MAX_SUBJECTS}",
        args.n
    );
    let measurement = args.clinic.measurement()?;
    let errors = cuff_errors(args.n, args.clinic.seed, args.clinic.cuff_error_sd).context("--cuff-error-sd")?;
    let settings = Settings {
        schema: SCHEMA,
        family: "adan56".into(),
        stride: None,
        subjects: Some(args.n),
        measurement,
    };
    claim(&args.out, &settings)?;
    let dir = args.out.join("held_out");
    let truth = format!(
        "the ADAN56 family (Boileau et al. 2015's benchmark network, 77 segments), held out: the population draws of \
         `cohort generate --n {} --seed {}` each on ADAN56's own anatomy, wall law and inflow shape, forward-solved, {}",
        args.n,
        args.clinic.seed,
        args.clinic.described()
    );
    write_truth(&dir, &truth)?;
    let draws = draw(args.n, args.clinic.seed);
    let numbers: Vec<u32> = (1..=args.n as u32).collect();
    let todo: Vec<u32> = numbers
        .iter()
        .copied()
        .filter(|&n| !record_path(&args.out, n).exists())
        .collect();
    let family = if todo.is_empty() {
        None
    } else {
        Some(Family::new().context("the published ADAN56 network")?)
    };
    let run = solve_all(&args.out, numbers.len(), &todo, |n, t0| {
        let family = family.as_ref().expect("made when a subject is to do");
        let i = n as usize - 1;
        match family.simulate(n as usize, &draws[i], &measurement, errors[i]) {
            Ok(s) => {
                write_patient(&dir, &s.measured)?;
                write_json(&record_path(&args.out, n), &Record::of(&s, t0.elapsed().as_secs_f64()))?;
                Ok(None)
            }
            Err(e) => {
                let r = Record {
                    number: n,
                    outcome: Outcome::Failed(e.to_string()),
                };
                write_json(&record_path(&args.out, n), &r)?;
                Ok(Some(format!("{}: failed, recorded: {e}", subject_id(n as usize))))
            }
        }
    })?;
    let (ok, failed, missing) = write_records_csv(
        &args.out.join("adan56.csv"),
        &Record::header(),
        numbers.iter().map(|&n| record_path(&args.out, n)),
        |r: &Record| (r.csv_row(), matches!(r.outcome, Outcome::Solved(_))),
    )?;
    run.finish("ADAN56 cohort", ok, failed, missing, &args.out)
}
