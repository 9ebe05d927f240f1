//! `hemopinn export`: the frozen model of a finished `invert` run (or of a `model.safetensors`)
//! as `model.safetensors`, `model.onnx` (f32), `model.f64.onnx` and `model.json`
//! (`export/SCHEMA.md`), or as the C99 kernel `hemopinn_model.{h,c}` (`--format c`,
//! `docs/edge.md`).

use std::path::PathBuf;

use anyhow::{Context, Result};
use hemopinn_export::FrozenModel;
use hemopinn_train::run_dir::RunDir;

/// What `export` writes.
#[derive(Clone, Copy, clap::ValueEnum)]
pub enum Format {
    /// model.safetensors, model.onnx, model.f64.onnx and model.json.
    All,
    /// hemopinn_model.h and hemopinn_model.c: a C99 kernel (double and float, math.h only).
    C,
}

/// Arguments of `export`.
#[derive(clap::Args)]
#[command(group(clap::ArgGroup::new("source").required(true).args(["run", "model"])))]
pub struct Args {
    /// Folder of a finished `hemopinn invert` run (checkpoint.json and summary.json).
    #[arg(long)]
    run: Option<PathBuf>,
    /// An exported model.safetensors instead of a run folder.
    #[arg(long)]
    model: Option<PathBuf>,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    /// What to write.
    #[arg(long, value_enum, default_value = "all")]
    format: Format,
}

/// Runs the subcommand.
pub fn run(args: &Args) -> Result<()> {
    let model = source(args)?;
    match args.format {
        Format::All => {
            hemopinn_export::write_all(&args.out, &model).with_context(|| format!("--out {}", args.out.display()))?;
            println!("wrote {}/{{{}}}", args.out.display(), hemopinn_export::FILES.join(", "));
        }
        Format::C => {
            hemopinn_export::c_kernel::write_c(&args.out, &model)
                .with_context(|| format!("--out {}", args.out.display()))?;
            println!(
                "wrote {}/{{{}}}",
                args.out.display(),
                hemopinn_export::c_kernel::C_FILES.join(", ")
            );
        }
    }
    Ok(())
}

/// The frozen model named by `--run` or `--model`.
fn source(args: &Args) -> Result<FrozenModel> {
    if let Some(run) = &args.run {
        return RunDir::new(run)
            .frozen()
            .with_context(|| format!("--run {}", run.display()));
    }
    let Some(path) = &args.model else {
        anyhow::bail!("name the model: --run RUN_FOLDER or --model model.safetensors");
    };
    let bytes = std::fs::read(path).with_context(|| format!("--model {}", path.display()))?;
    hemopinn_export::weights::from_safetensors(&bytes).with_context(|| format!("--model {}", path.display()))
}
