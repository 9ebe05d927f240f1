//! `hemopinn eval`: evaluate an exported model (`model.safetensors`) with the candle runtime:
//! one point, the waveform at a site over cycles, a vessel's space-time grid, or the clinical
//! summary; CSV (default) or JSON on stdout.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use hemopinn_runtime::table::{card_text, table};
use hemopinn_runtime::{Model, Precision, clinical};

/// Most samples per cycle (a --grid is 101 times as many points).
const MAX_SAMPLES: usize = 100_000;
/// Most cycles of a --site waveform.
const MAX_CYCLES: usize = 1000;

/// Arguments of `eval`.
#[derive(clap::Args)]
pub struct Args {
    /// The exported model.
    #[arg(long)]
    model: PathBuf,
    /// Vessel: its id in the tree file (as in `model.json`'s vessels, e.g. 7 for the brachial
    /// artery of reymond8) or its name, with --x and --t, or with --grid. (The ONNX graph's
    /// `vessel` input is instead the 0-based network index: export/SCHEMA.md.)
    #[arg(long)]
    vessel: Option<String>,
    /// Position along the vessel, m.
    #[arg(long, requires = "t")]
    x: Option<f64>,
    /// Time, s.
    #[arg(long, requires = "x")]
    t: Option<f64>,
    /// A named site (e.g. aortic_root, cuff, radial): its waveform over --cycle cycles.
    #[arg(long, conflicts_with_all = ["vessel", "x", "t"])]
    site: Option<String>,
    /// Cycles for --site.
    #[arg(long, default_value_t = 1)]
    cycle: usize,
    /// Samples per cycle (--site, --grid, --summary).
    #[arg(long, default_value_t = 256)]
    samples: usize,
    /// The vessel's space-time field on a 101-position grid (needs --vessel).
    #[arg(long, requires = "vessel")]
    grid: bool,
    /// The clinical summary as JSON: central and cuff pressures, and CO and SV as the integral
    /// of the aortic-root flow (`co_root_flow_l_min`, `sv_root_flow_ml`; the run's
    /// summary.json `co_l_min` is lambda_u x the prior SV instead), with the model card
    /// (`card`: the training run's estimates, 90% intervals, cuff fit and checks).
    #[arg(long, conflicts_with_all = ["vessel", "x", "t", "site", "grid"])]
    summary: bool,
    /// Evaluation precision: f64 or f32.
    #[arg(long, default_value = "f64", value_parser = ["f64", "f32"])]
    precision: String,
    /// Output: csv or json; with --summary, json (the default there) or text (the model card
    /// for people: estimates with their 90% intervals, the cuff fit, every check).
    #[arg(long, value_parser = ["csv", "json", "text"])]
    format: Option<String>,
}

/// Runs the subcommand.
pub fn run(args: &Args) -> Result<()> {
    let precision = if args.precision == "f32" {
        Precision::F32
    } else {
        Precision::F64
    };
    let model = Model::load(&args.model, precision).with_context(|| format!("--model {}", args.model.display()))?;
    if !(1..=MAX_SAMPLES).contains(&args.samples) || !(1..=MAX_CYCLES).contains(&args.cycle) {
        bail!(
            "--samples ({}) must lie in [1, {MAX_SAMPLES}] and --cycle ({}) in [1, {MAX_CYCLES}]",
            args.samples,
            args.cycle
        );
    }
    let format = args.format.as_deref();
    if args.summary {
        let summary = clinical::summary(&model, args.samples)?;
        match format {
            Some("text") => print!("{}", card_text(&model, &summary)),
            Some("csv") => bail!("--summary is JSON or text: use --format json or --format text"),
            _ => println!("{}", serde_json::to_string_pretty(&summary)?),
        }
        return Ok(());
    }
    if format == Some("text") {
        bail!("--format text is for --summary; fields are csv or json");
    }
    let json = format == Some("json");
    let points: Vec<(usize, f64, f64)> = if let Some(site) = &args.site {
        let &(v, xi) = model.sites().get(site).with_context(|| {
            format!(
                "--site {site}: the model's sites are {:?}",
                model.sites().keys().collect::<Vec<_>>()
            )
        })?;
        let x = xi * model.vessels()[v].length_m;
        let n = args.samples * args.cycle;
        (0..n)
            .map(|k| (v, x, k as f64 * model.period_s() / args.samples as f64))
            .collect()
    } else if let Some(key) = &args.vessel {
        let v = model.vessel_index(key)?;
        if args.grid {
            let (xs, ts, f) = clinical::grid(&model, v, 101, args.samples)?;
            let pts: Vec<_> = xs.iter().zip(&ts).map(|(&x, &t)| (v, x, t)).collect();
            print!("{}", table(&model, &pts, &f, json));
            return Ok(());
        }
        match (args.x, args.t) {
            (Some(x), Some(t)) => vec![(v, x, t)],
            _ => bail!("--vessel needs --x and --t (or --grid)"),
        }
    } else {
        bail!("say what to evaluate: --vessel V --x X --t T, --site NAME, --vessel V --grid, or --summary");
    };
    let (v, x, t): (Vec<usize>, Vec<f64>, Vec<f64>) = (
        points.iter().map(|p| p.0).collect(),
        points.iter().map(|p| p.1).collect(),
        points.iter().map(|p| p.2).collect(),
    );
    let f = model.evaluate(&v, &x, &t)?;
    print!("{}", table(&model, &points, &f, json));
    Ok(())
}
