//! `hemopinn export`: the frozen model of a finished `invert` run as `model.safetensors`,
//! `model.onnx` (f32), `model.f64.onnx` and `model.json` (`export/SCHEMA.md`).

use std::path::PathBuf;

use anyhow::{Context, Result};
use hemopinn_train::run_dir::RunDir;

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
    RunDir::new(&args.run)
        .export_to(&args.out)
        .with_context(|| format!("--run {}", args.run.display()))?;
    println!("wrote {}/{{{}}}", args.out.display(), hemopinn_export::FILES.join(", "));
    Ok(())
}
