//! `hemopinn truncate`: cut a network to a kept set of vessels with fitted lumped outlets.

use std::path::PathBuf;

use anyhow::{Context, Result};
use hemopinn_models::Tree;
use hemopinn_models::solver::{GridMode, Solver, SolverConfig};
use hemopinn_models::tree::builtin::{REFERENCE_FULL, REFERENCE_TRUNCATED};
use hemopinn_models::truncate::{CutSpectra, OutletCompliance, OutletWave, truncated_toml};

use hemopinn_export::write_atomic;

/// Arguments of `truncate`.
#[derive(clap::Args)]
pub struct Args {
    /// Built-in tree id or tree file.
    #[arg(long, default_value = REFERENCE_FULL)]
    tree: String,
    /// Comma-separated ids of the vessels to keep (must include the inlet vessel).
    #[arg(long, value_delimiter = ',', default_value = "1,2,14,18,3,4,7,8")]
    keep: Vec<u32>,
    /// Id of the truncated tree.
    #[arg(long, default_value = REFERENCE_TRUNCATED)]
    id: String,
    /// Output tree file (TOML).
    #[arg(long)]
    out: PathBuf,
    /// Where the pressure/flow spectra at the cuts come from: the full network's `nonlinear`
    /// forward solution (default) or its `linear` transmission-line solution.
    #[arg(long, value_enum, default_value_t = Spectra::Nonlinear)]
    spectra: Spectra,
    /// The lumped outlets' compliance: `stiffening` (default; the removed arteries' share of C
    /// follows the tube law) or `constant` (the paper's three-element Windkessel).
    #[arg(long, value_enum, default_value_t = Compliance::Stiffening)]
    outlet_compliance: Compliance,
    /// The lumped outlets' wave correction: `fitted` (default; the pressure at the cut that
    /// the three elements miss, 15 harmonics) or `none` (three elements only).
    #[arg(long, value_enum, default_value_t = Wave::Fitted)]
    outlet_wave: Wave,
}

/// The lumped outlets' wave correction on the command line.
#[derive(Clone, Copy, clap::ValueEnum)]
enum Wave {
    None,
    Fitted,
}

/// The lumped outlets' compliance on the command line.
#[derive(Clone, Copy, clap::ValueEnum)]
enum Compliance {
    Constant,
    Stiffening,
}

/// Source of the cut spectra on the command line.
#[derive(Clone, Copy, clap::ValueEnum)]
enum Spectra {
    Linear,
    Nonlinear,
}

/// Runs the subcommand.
pub fn run(args: &Args) -> Result<()> {
    let tree = Tree::named_or_file(&args.tree).with_context(|| format!("loading tree '{}'", args.tree))?;
    let compliance = match args.outlet_compliance {
        Compliance::Constant => OutletCompliance::Constant,
        Compliance::Stiffening => OutletCompliance::Stiffening,
    };
    let wave = match args.outlet_wave {
        Wave::None => OutletWave::None,
        Wave::Fitted => OutletWave::Fitted,
    };
    let text = match args.spectra {
        Spectra::Linear => truncated_toml(&tree, &args.keep, &args.id, CutSpectra::Linear, compliance, wave)?,
        Spectra::Nonlinear => {
            println!("solving the full network {} (nonlinear forward solver) ...", tree.id);
            let cfg = SolverConfig {
                grid: GridMode::WaveSpeed,
                ..Default::default()
            };
            let sol = Solver::new(&tree, &cfg)?.run_periodic(&mut |_| true)?;
            truncated_toml(
                &tree,
                &args.keep,
                &args.id,
                CutSpectra::Nonlinear(&sol),
                compliance,
                wave,
            )?
        }
    };
    write_atomic(&args.out, text.as_bytes())?;
    println!("wrote {}", args.out.display());
    Ok(())
}
