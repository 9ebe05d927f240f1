//! `hemopinn parity-case`: one problem at one parameter vector, with the values this
//! implementation computes there, as a safetensors file for the PyTorch reference
//! (`python_ref/`, `train/src/problem/parity.rs`).

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use hemopinn_train::network::Precision;
use hemopinn_train::problem::parity::case_for;
use hemopinn_train::problem::{Mode, Settings};

use crate::invert::load_patient;

/// Arguments of `parity-case`.
#[derive(clap::Args)]
pub struct Args {
    /// Patient file (TOML); without it the embedded default patient.
    #[arg(long)]
    patient: Option<PathBuf>,
    /// `validation`, `clinical` or `forward`.
    #[arg(long, default_value = "validation")]
    mode: Mode,
    /// Seed of the network initialisation and the collocation design.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Tensor precision of the evaluation: f64 or f32.
    #[arg(long, default_value = "f64")]
    precision: Precision,
    /// Move every parameter by this much times a uniform draw in [-1, 1) (0: the initial point).
    #[arg(long, default_value_t = 0.0)]
    perturb: f64,
    /// Interior collocation points per vessel.
    #[arg(long, default_value_t = Settings::default().interior_points)]
    interior_points: usize,
    /// Output file (.safetensors).
    #[arg(long)]
    out: PathBuf,
}

/// Runs the subcommand.
pub fn run(args: &Args) -> Result<()> {
    if !(args.perturb.is_finite() && args.perturb >= 0.0) {
        bail!("--perturb {}: must be finite and >= 0", args.perturb);
    }
    let patient = load_patient(args.patient.as_deref())?;
    let settings = Settings {
        seed: args.seed,
        precision: args.precision,
        interior_points: args.interior_points,
        ..Settings::default()
    };
    let (problem, bytes) = case_for(&patient, args.mode, settings, args.perturb)?;
    hemopinn_export::write_atomic(&args.out, &bytes).with_context(|| format!("--out {}", args.out.display()))?;
    println!(
        "wrote {} ({} points, {} parameters)",
        args.out.display(),
        problem.points(),
        problem.parameters()
    );
    Ok(())
}
