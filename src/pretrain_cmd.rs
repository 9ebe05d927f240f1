//! `hemopinn pretrain`: the warm start's network (`train/pretrained/reymond8.json`) from a
//! finished, trusted `invert` run of the reference patient
//! (`hemopinn_train::run_dir::RunDir::pretrained`); this file parses and writes.

use std::path::PathBuf;

use anyhow::{Context, Result};
use hemopinn_export::write_json;
use hemopinn_train::pretrained::PRETRAINED_PATH;
use hemopinn_train::run_dir::RunDir;

/// Arguments of `pretrain`.
#[derive(clap::Args)]
pub struct Args {
    /// Folder of a finished `hemopinn invert --init xavier` run whose answer is trusted.
    #[arg(long)]
    from_run: PathBuf,
    /// The file to write (the repository's shipped network, embedded by the next build).
    #[arg(long, default_value = PRETRAINED_PATH)]
    out: PathBuf,
}

/// Runs the subcommand.
pub fn run(args: &Args) -> Result<()> {
    let pretrained = RunDir::new(&args.from_run)
        .pretrained()
        .with_context(|| format!("--from-run {}", args.from_run.display()))?;
    write_json(&args.out, &pretrained).with_context(|| format!("--out {}", args.out.display()))?;
    println!(
        "wrote {}: the network of {} ({} mode, loss {:.3e}, {} + {} parameters); rebuild to embed it",
        args.out.display(),
        pretrained.provenance.patient,
        pretrained.provenance.mode.name(),
        pretrained.provenance.loss,
        pretrained.network.len(),
        pretrained.outlets.len()
    );
    Ok(())
}
