//! `hemopinn`: central haemodynamics from a brachial cuff reading.
//!
//! Subcommands: `simulate` (forward 1-D solve of an arterial tree), `trees` (list the built-in
//! trees). See README.md.

mod output;
mod plot;
mod simulate;

use clap::{Parser, Subcommand};

/// Command line.
#[derive(Parser)]
#[command(
    name = "hemopinn",
    version,
    about = "Central haemodynamics from a brachial cuff reading"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Forward 1-D simulation of an arterial tree to its periodic state.
    Simulate(simulate::Args),
    /// List the built-in arterial trees.
    Trees,
}

fn main() {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Simulate(args) => simulate::run(&args),
        Command::Trees => {
            for id in hemopinn_models::tree::builtin::builtin_ids() {
                println!("{id}");
            }
            Ok(())
        }
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}
