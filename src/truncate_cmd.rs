//! `hemopinn truncate`: cut a network to a kept set of vessels with fitted lumped outlets.

use std::path::PathBuf;

use anyhow::{Context, Result};
use hemopinn_models::Tree;
use hemopinn_models::truncate::truncated_toml;

use crate::output::write_atomic;

/// Arguments of `truncate`.
#[derive(clap::Args)]
pub struct Args {
    /// Built-in tree id or tree file.
    #[arg(long, default_value = "reymond96")]
    tree: String,
    /// Comma-separated ids of the vessels to keep (must include the inlet vessel).
    #[arg(long, value_delimiter = ',', default_value = "1,2,14,18,3,4,7,8")]
    keep: Vec<u32>,
    /// Id of the truncated tree.
    #[arg(long, default_value = "reymond8")]
    id: String,
    /// Output tree file (TOML).
    #[arg(long)]
    out: PathBuf,
}

/// Runs the subcommand.
pub fn run(args: &Args) -> Result<()> {
    let tree = Tree::named_or_file(&args.tree).with_context(|| format!("loading tree '{}'", args.tree))?;
    let text = truncated_toml(&tree, &args.keep, &args.id)?;
    write_atomic(&args.out, text.as_bytes())?;
    println!("wrote {}", args.out.display());
    Ok(())
}
