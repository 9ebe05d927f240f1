//! `hemopinn export`: the frozen model of a finished `invert` run as `model.safetensors`,
//! `model.onnx` (f32), `model.f64.onnx` and `model.json` (`export/SCHEMA.md`).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use hemopinn_train::problem::Problem;

use crate::invert::load_checkpoint;

/// Arguments of `export`.
#[derive(clap::Args)]
pub struct Args {
    /// Folder of a finished `hemopinn invert` run (checkpoint.json and summary.json).
    #[arg(long)]
    run: PathBuf,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
}

/// Runs the subcommand.
pub fn run(args: &Args) -> Result<()> {
    export_run(&args.run, &args.out)?;
    println!("wrote {}/{{{}}}", args.out.display(), hemopinn_export::FILES.join(", "));
    Ok(())
}

/// Exports the run in `run` into `out`.
pub fn export_run(run: &Path, out: &Path) -> Result<()> {
    if !run.is_dir() {
        bail!("--run {}: no such folder", run.display());
    }
    let checkpoint = load_checkpoint(run).with_context(|| format!("--run {}", run.display()))?;
    let summary_path = run.join("summary.json");
    let summary: serde_json::Value = match std::fs::read_to_string(&summary_path) {
        Ok(text) => serde_json::from_str(&text).with_context(|| format!("{} is not JSON", summary_path.display()))?,
        Err(_) => bail!(
            "--run {}: incomplete run (no summary.json: it has not finished; continue it with `hemopinn invert --resume {}`)",
            run.display(),
            run.display()
        ),
    };
    let (problem, _) = Problem::for_patient(&checkpoint.patient, checkpoint.mode, checkpoint.settings)
        .map_err(|e| anyhow::anyhow!(e))?;
    if checkpoint.x.len() != problem.parameters() {
        bail!(
            "--run {}: the checkpoint has {} parameters, the problem {}",
            run.display(),
            checkpoint.x.len(),
            problem.parameters()
        );
    }
    let model = problem.freeze(&checkpoint.x, summary);
    hemopinn_export::write_all(out, &model).with_context(|| format!("exporting into {}", out.display()))?;
    Ok(())
}
