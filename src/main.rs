//! `hemopinn`: central haemodynamics from a brachial cuff reading.
//!
//! Subcommands: `invert` (inverse PINN solve of a patient), `simulate` (forward 1-D solve of an arterial tree), `trees` (list the built-in
//! trees). See README.md.

mod advice;
mod cohort_cmd;
mod eval;
mod export_cmd;
mod impedance;
mod invert;
mod parity_cmd;
mod pretrain_cmd;
mod prior_args;
mod simulate;
mod truncate_cmd;
mod validate;

use clap::{Parser, Subcommand};

/// The version and the commit the binary was built from (`build.rs`).
const VERSION: &str = concat!(env!("CARGO_PKG_VERSION"), " (commit ", env!("HEMOPINN_COMMIT"), ")");

/// Command line.
#[derive(Parser)]
#[command(
    name = "hemopinn",
    version = VERSION,
    about = "Central haemodynamics from a brachial cuff reading"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Inverse PINN solve of a patient from the cuff reading (CO, cSBP, fields).
    Invert(invert::Args),
    /// Evaluate an exported model (model.safetensors) with the candle runtime.
    Eval(eval::Args),
    /// Export a finished `invert` run as model.safetensors, model.onnx and model.json, or as a
    /// C99 kernel (`--format c`).
    Export(export_cmd::Args),
    /// In-silico validation study of a cohort: PINN and classical inverse against the truth.
    Validate(validate::Args),
    /// Forward 1-D simulation of an arterial tree to its periodic state.
    Simulate(simulate::Args),
    /// Truncate a network to a kept set of vessels with fitted lumped Windkessel outlets.
    Truncate(truncate_cmd::Args),
    /// Input impedance spectrum at a vessel's root (linear transmission-line theory).
    Impedance(impedance::Args),
    /// Write a parity case (problem, parameters and this implementation's loss, terms,
    /// gradient) for the PyTorch reference.
    ParityCase(parity_cmd::Args),
    /// Write the warm start's pre-trained network from a finished `invert` run.
    Pretrain(pretrain_cmd::Args),
    /// Virtual cohorts.
    #[command(subcommand)]
    Cohort(cohort_cmd::Command),
    /// List the built-in arterial trees.
    Trees,
}

fn main() {
    // Writing into a closed pipe (`hemopinn eval ... | head`) ends the process quietly, as
    // command-line tools do, instead of panicking in `println!`.
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of SIGPIPE before any thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Invert(args) => invert::run(&args),
        Command::Export(args) => export_cmd::run(&args),
        Command::Eval(args) => eval::run(&args),
        Command::Validate(args) => validate::run(&args),
        Command::Simulate(args) => simulate::run(&args),
        Command::Truncate(args) => truncate_cmd::run(&args),
        Command::Impedance(args) => impedance::run(&args),
        Command::ParityCase(args) => parity_cmd::run(&args),
        Command::Pretrain(args) => pretrain_cmd::run(&args),
        Command::Cohort(cmd) => cohort_cmd::run(&cmd),
        Command::Trees => {
            for id in hemopinn_models::tree::builtin::builtin_ids() {
                println!("{id}");
            }
            Ok(())
        }
    };
    if let Err(e) = result {
        match advice::advice(&e) {
            Some(fix) => eprintln!("error: {e:#}; {fix}"),
            None => eprintln!("error: {e:#}"),
        }
        // A run stopped by Ctrl-C, SIGTERM or SIGHUP after checkpointing exits with 130 (128 +
        // SIGINT, the shells' convention), so that scripts and schedulers see it is unfinished.
        let interrupted = e
            .chain()
            .any(|c| matches!(c.downcast_ref(), Some(hemopinn_train::TrainError::Interrupted { .. })));
        let code = if interrupted { 130 } else { 1 };
        std::process::exit(code);
    }
}
