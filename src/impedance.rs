//! `hemopinn impedance`: input impedance spectrum at a vessel's root (linear theory).

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result};
use hemopinn_models::Tree;
use hemopinn_models::linear::LinearNetwork;
use hemopinn_models::tree::builtin::REFERENCE_FULL;

use hemopinn_export::write_atomic;

/// Arguments of `impedance`.
#[derive(clap::Args)]
pub struct Args {
    /// Built-in tree id or tree file.
    #[arg(long, default_value = REFERENCE_FULL)]
    tree: String,
    /// Vessel id whose root impedance is wanted.
    #[arg(long, default_value_t = 1)]
    vessel: u32,
    /// Number of harmonics of the cardiac cycle.
    #[arg(long, default_value_t = 25)]
    harmonics: usize,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
}

/// Runs the subcommand.
pub fn run(args: &Args) -> Result<()> {
    let tree = Tree::named_or_file(&args.tree).with_context(|| format!("loading tree '{}'", args.tree))?;
    let v = tree
        .vessel_index(args.vessel)
        .with_context(|| format!("--vessel {}: no such vessel in tree {}", args.vessel, tree.id))?;
    anyhow::ensure!(
        (1..=10_000).contains(&args.harmonics),
        "--harmonics {} must lie in [1, 10000]",
        args.harmonics
    );
    let net = LinearNetwork::new(&tree, None);
    let f0 = 1.0 / tree.inflow.period_s();
    let mut csv = String::from("harmonic,frequency_hz,modulus_pa_s_m3,phase_rad\n");
    let (mut f, mut m, mut ph) = (Vec::new(), Vec::new(), Vec::new());
    for n in 0..=args.harmonics {
        let fr = n as f64 * f0;
        let z = net.input_impedance(v, 2.0 * std::f64::consts::PI * fr);
        writeln!(csv, "{n},{fr},{:e},{}", z.norm(), z.arg())?;
        f.push(fr);
        m.push(z.norm());
        ph.push(z.arg());
    }
    write_atomic(&args.out.join("impedance.csv"), csv.as_bytes())?;
    hemopinn_report::impedance_png(&tree, v, &f, m, ph, &args.out.join("impedance.png"))?;
    println!("wrote {}/{{impedance.csv, impedance.png}}", args.out.display());
    Ok(())
}
