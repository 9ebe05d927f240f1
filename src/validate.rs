//! `hemopinn validate`: the in-silico validation study (issue 9). For every subject of a
//! cohort made by `hemopinn cohort generate` (truth: the forward solver on the full
//! patient-scaled `reymond96`), the inverse PINN on the truncated `reymond8` tree and the
//! classical baseline (repeated forward solves of the same `reymond8`) estimate CO and cSBP
//! from the cuff reading; the report compares both with the truth. Subjects run in parallel
//! (`--jobs`); a finished subject (`subjects/ID.json`) is not redone after an interruption.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use hemopinn_models::patient::Patient;
use hemopinn_train::check::FitCheck;
use hemopinn_train::classical::{DEFAULT_MAX_ITERS, classical_inverse};
use hemopinn_train::problem::{Mode, Problem, Settings};
use hemopinn_train::trainer::{Schedule, Unmonitored, train};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::output::{write_atomic, write_json};
use crate::plot::{ScatterPanel, scatter_png};

/// Arguments of `validate`.
#[derive(clap::Args)]
pub struct Args {
    /// Cohort folder (`patients/*.toml` with their `[known]` truth).
    #[arg(long)]
    cohort: PathBuf,
    /// `validation` (Windkessels at their true values, CO learned) or `clinical`.
    #[arg(long, default_value = "validation", value_parser = ["validation", "clinical"])]
    mode: String,
    /// Output folder.
    #[arg(long)]
    out: PathBuf,
    /// SSBroyden2 iterations per subject.
    #[arg(long, default_value_t = 4000, value_parser = clap::value_parser!(u64).range(1..))]
    iters: u64,
    /// Rprop warm-up iterations per subject.
    #[arg(long, default_value_t = 100)]
    rprop: u64,
    /// Subjects solved at once (the PINN uses one core each).
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u64).range(1..))]
    jobs: u64,
    /// Most optimiser iterations of the classical baseline per subject (Brent in validation
    /// mode: one forward solve each; Nelder-Mead in clinical mode: one to five).
    #[arg(long, default_value_t = DEFAULT_MAX_ITERS as u64, value_parser = clap::value_parser!(u64).range(1..))]
    classical_iters: u64,
    /// Interior collocation points per vessel of the PINN.
    #[arg(long, default_value_t = Settings::default().interior_points as u64, value_parser = clap::value_parser!(u64).range(8..))]
    interior_points: u64,
    /// When a trained PINN fails the fit check (its dense cuff trace misses the reading by
    /// more than 2 mmHg, or its held-out PDE residual is over 5x the training one: it fits its
    /// collocation points but not the equations between them), train it again from scratch
    /// with this many interior points per vessel; 0: never.
    #[arg(long, default_value_t = 1024)]
    refine_points: u64,
}

/// One method's estimate for a subject.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Estimate {
    co_l_min: f64,
    csbp_mmhg: f64,
    lambda_u: f64,
    lambda_rt: f64,
    lambda_ct: f64,
    wall_s: f64,
    /// The PINN's fit check (none for the classical baseline).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    fit_check: Option<FitCheck>,
    /// Interior points per vessel of the PINN that gave this estimate.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    interior_points: Option<usize>,
    /// The first PINN's fit check when it failed and the subject was trained again.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    rejected: Option<FitCheck>,
}

/// A finished subject.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct SubjectResult {
    id: String,
    age_years: f64,
    cuff_sbp_mmhg: f64,
    cuff_dbp_mmhg: f64,
    true_co_l_min: f64,
    true_csbp_mmhg: f64,
    pinn: Estimate,
    classical: Estimate,
    forward_solves: usize,
    /// Whether the classical optimiser met its tolerance within `--classical-iters` (absent in
    /// records written before it was kept).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    classical_converged: Option<bool>,
    /// The cohort's true terminal-resistance multiplier (clinical mode estimates it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    true_lambda_rt: Option<f64>,
    /// The cohort's true terminal-compliance multiplier.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    true_lambda_ct: Option<f64>,
    /// Read back from an earlier invocation's record rather than computed by this one.
    #[serde(skip)]
    reused: bool,
}

/// The report's sentence on how this invocation's wall time relates to the subjects' records.
fn invocation(wall_s: f64, jobs: u64, reused: usize, subjects: usize) -> String {
    let jobs = if jobs == 1 {
        "1 job".to_string()
    } else {
        format!("{jobs} jobs")
    };
    if reused == 0 {
        format!("Wall time {wall_s:.1} s ({jobs}).")
    } else if reused == subjects {
        "Report only: every subject was finished by an earlier invocation (their compute times are in the table)."
            .to_string()
    } else {
        format!(
            "Wall time of this invocation {wall_s:.1} s ({jobs}) for {} subjects; {reused} finished by an earlier, interrupted invocation are reused (their compute times are in the table).",
            subjects - reused
        )
    }
}

/// Agreement statistics of estimates against the truth.
#[derive(Debug, Clone, Serialize)]
struct Agreement {
    pearson_r: f64,
    bias: f64,
    sd: f64,
    loa_low: f64,
    loa_high: f64,
    mae: f64,
    mean_relative_error_pct: f64,
}

fn agreement(est: &[f64], truth: &[f64]) -> Agreement {
    let n = est.len() as f64;
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (me, mt) = (mean(est), mean(truth));
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (e, t) in est.iter().zip(truth) {
        sxy += (e - me) * (t - mt);
        sxx += (e - me).powi(2);
        syy += (t - mt).powi(2);
    }
    let d: Vec<f64> = est.iter().zip(truth).map(|(e, t)| e - t).collect();
    let bias = mean(&d);
    let sd = if d.len() > 1 {
        (d.iter().map(|x| (x - bias).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
    } else {
        0.0
    };
    Agreement {
        pearson_r: sxy / (sxx * syy).sqrt(),
        bias,
        sd,
        loa_low: bias - 1.96 * sd,
        loa_high: bias + 1.96 * sd,
        mae: d.iter().map(|x| x.abs()).sum::<f64>() / n,
        mean_relative_error_pct: 100.0 * d.iter().zip(truth).map(|(x, t)| (x / t).abs()).sum::<f64>() / n,
    }
}

/// The PINN of one subject with `interior_points` per vessel: its estimate and fit check.
fn pinn(patient: &Patient, mode: Mode, schedule: &Schedule, interior_points: usize) -> Result<(Problem, Estimate)> {
    let settings = Settings {
        interior_points,
        ..Settings::default()
    };
    let (problem, _) = Problem::for_patient(patient, mode, settings).map_err(|e| anyhow::anyhow!(e))?;
    let t0 = Instant::now();
    let trained = train(&problem, problem.initial(), 0, schedule, &mut Unmonitored);
    let c = problem.clinical(&trained.x);
    let terms = problem.evaluate(&trained.x).terms;
    let check = FitCheck::of(&problem, &trained.x, &c, &terms).map_err(|e| anyhow::anyhow!(e))?;
    let estimate = Estimate {
        co_l_min: c.co_l_min,
        csbp_mmhg: c.central.sbp_mmhg,
        lambda_u: c.lambdas.u,
        lambda_rt: c.lambdas.rt,
        lambda_ct: c.lambdas.ct,
        wall_s: t0.elapsed().as_secs_f64(),
        fit_check: Some(check),
        interior_points: Some(interior_points),
        rejected: None,
    };
    Ok((problem, estimate))
}

fn subject(patient: &Patient, mode: Mode, schedule: &Schedule, args: &Args) -> Result<SubjectResult> {
    let known = patient.known.clone().with_context(|| {
        format!(
            "subject {}: no [known] truth (make the cohort with `hemopinn cohort generate`)",
            patient.id
        )
    })?;
    let (truth_co, truth_csbp) = match (known.co_l_min, known.csbp_mmhg) {
        (Some(a), Some(b)) => (a, b),
        _ => bail!("subject {}: [known] needs co_l_min and csbp_mmhg", patient.id),
    };
    let (problem, mut estimate) = pinn(patient, mode, schedule, args.interior_points as usize)?;
    let first = estimate.fit_check.expect("the PINN is checked");
    if !first.passed && args.refine_points > 0 {
        let (_, refined) = pinn(patient, mode, schedule, args.refine_points as usize)?;
        estimate = Estimate {
            wall_s: estimate.wall_s + refined.wall_s,
            rejected: Some(first),
            ..refined
        };
    }
    let k = classical_inverse(&problem, args.classical_iters as usize)
        .map_err(|e| anyhow::anyhow!("subject {}: {e}", patient.id))?;
    Ok(SubjectResult {
        id: patient.id.clone(),
        age_years: patient.age_years,
        cuff_sbp_mmhg: patient.cuff_sbp_mmhg,
        cuff_dbp_mmhg: patient.cuff_dbp_mmhg,
        true_co_l_min: truth_co,
        true_csbp_mmhg: truth_csbp,
        pinn: estimate,
        classical: Estimate {
            co_l_min: k.co_l_min,
            csbp_mmhg: k.central.sbp_mmhg,
            lambda_u: k.lambdas.u,
            lambda_rt: k.lambdas.rt,
            lambda_ct: k.lambdas.ct,
            wall_s: k.wall_s,
            fit_check: None,
            interior_points: None,
            rejected: None,
        },
        forward_solves: k.forward_solves,
        classical_converged: Some(k.converged),
        true_lambda_rt: known.lambda_rt,
        true_lambda_ct: known.lambda_ct,
        reused: false,
    })
}

/// Runs the subcommand.
pub fn run(args: &Args) -> Result<()> {
    let mode: Mode = args.mode.parse().map_err(|e: String| anyhow::anyhow!(e))?;
    let dir = args.cohort.join("patients");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .with_context(|| {
            format!(
                "--cohort {}: no patients/ folder (run `hemopinn cohort generate` first)",
                args.cohort.display()
            )
        })?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    if files.is_empty() {
        bail!("--cohort {}: patients/ holds no .toml files", args.cohort.display());
    }
    let patients = files
        .iter()
        .map(|f| Patient::load(f).with_context(|| format!("{}", f.display())))
        .collect::<Result<Vec<_>>>()?;
    let schedule = Schedule {
        rprop: args.rprop as usize,
        ssbroyden: args.iters as usize,
    };
    let subjects_dir = args.out.join("subjects");
    let start = Instant::now();
    let bar = ProgressBar::new(patients.len() as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} subjects {msg} [{elapsed}, eta {eta}]")
            .expect("static template"),
    );
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.jobs as usize)
        .build()
        .context("thread pool")?;
    let results: Vec<Result<SubjectResult>> = pool.install(|| {
        patients
            .par_iter()
            .map(|p| {
                let path = subjects_dir.join(format!("{}.json", p.id));
                if let Ok(text) = std::fs::read_to_string(&path)
                    && let Ok(mut done) = serde_json::from_str::<SubjectResult>(&text)
                {
                    // Records from before the true multipliers were kept take them from the cohort.
                    let known = p.known.as_ref();
                    done.true_lambda_rt = done.true_lambda_rt.or(known.and_then(|k| k.lambda_rt));
                    done.true_lambda_ct = done.true_lambda_ct.or(known.and_then(|k| k.lambda_ct));
                    done.reused = true;
                    bar.inc(1);
                    return Ok(done);
                }
                let r = subject(p, mode, &schedule, args)?;
                write_json(&path, &r)?;
                bar.inc(1);
                bar.set_message(format!(
                    "last: {} CO {:.2} vs {:.2}",
                    r.id, r.pinn.co_l_min, r.true_co_l_min
                ));
                Ok(r)
            })
            .collect()
    });
    bar.finish_and_clear();
    let results = results.into_iter().collect::<Result<Vec<_>>>()?;
    report(&results, mode, args, start.elapsed().as_secs_f64())
}

fn report(results: &[SubjectResult], mode: Mode, args: &Args, wall: f64) -> Result<()> {
    let pick = |f: &dyn Fn(&SubjectResult) -> f64| results.iter().map(f).collect::<Vec<f64>>();
    let (tco, tcs) = (pick(&|r| r.true_co_l_min), pick(&|r| r.true_csbp_mmhg));
    let refined = results.iter().filter(|r| r.pinn.rejected.is_some()).count();
    let failing = results
        .iter()
        .filter(|r| r.pinn.fit_check.as_ref().is_some_and(|c| !c.passed))
        .count();
    let unconverged = results.iter().filter(|r| r.classical_converged == Some(false)).count();
    let recorded = results.iter().filter(|r| r.classical_converged.is_some()).count();
    // Clinical mode learns the Windkessel multipliers: their recovery against the cohort's
    // truth, when every subject has it.
    let multipliers = |get: fn(&Estimate) -> f64, truth: fn(&SubjectResult) -> Option<f64>| {
        let t: Option<Vec<f64>> = results.iter().map(truth).collect();
        t.filter(|_| mode == Mode::Clinical).map(|t| {
            (
                agreement(&pick(&|r| get(&r.pinn)), &t),
                agreement(&pick(&|r| get(&r.classical)), &t),
            )
        })
    };
    let lambda_rt = multipliers(|e| e.lambda_rt, |r| r.true_lambda_rt);
    let lambda_ct = multipliers(|e| e.lambda_ct, |r| r.true_lambda_ct);
    let mut stats = serde_json::json!({
        "mode": mode,
        "subjects": results.len(),
        "schedule": {"rprop": args.rprop, "ssbroyden": args.iters},
        "interior_points": args.interior_points,
        "refine_points": args.refine_points,
        "refined_subjects": refined,
        "failing_final_check": failing,
        "pinn": {
            "co": agreement(&pick(&|r| r.pinn.co_l_min), &tco),
            "csbp": agreement(&pick(&|r| r.pinn.csbp_mmhg), &tcs),
            "mean_wall_s": pick(&|r| r.pinn.wall_s).iter().sum::<f64>() / results.len() as f64,
        },
        "classical": {
            "co": agreement(&pick(&|r| r.classical.co_l_min), &tco),
            "csbp": agreement(&pick(&|r| r.classical.csbp_mmhg), &tcs),
            "mean_wall_s": pick(&|r| r.classical.wall_s).iter().sum::<f64>() / results.len() as f64,
            "mean_forward_solves": pick(&|r| r.forward_solves as f64).iter().sum::<f64>() / results.len() as f64,
        },
        "classical_unconverged": unconverged,
        "total_wall_s": wall,
        "per_subject": results,
    });
    let mut quantities = vec![("co", "L/min"), ("csbp", "mmHg")];
    for (q, a) in [("lambda_rt", lambda_rt), ("lambda_ct", lambda_ct)] {
        if let Some((pinn, classical)) = a {
            stats["pinn"][q] = serde_json::to_value(pinn)?;
            stats["classical"][q] = serde_json::to_value(classical)?;
            quantities.push((q, "-"));
        }
    }
    write_json(&args.out.join("validation.json"), &stats)?;
    let mut md = format!(
        "# Validation study ({:?} mode, {} subjects)\n\nTruth: forward 1-D solver on the full patient-scaled reymond96. Both methods see only the \
         truncated reymond8, the patient's characteristics and the cuff SBP/DBP. PINN: {} Rprop + {} SSBroyden2 iterations per subject, \
         {} interior points per vessel; a PINN that fails the fit check (dense cuff trace off the reading by > 2 mmHg, or held-out PDE residual > 5x the training one) is trained again with {} \
         ({} of {} subjects; {} subjects' final fits fail the check too and are reported as they are); classical: {} on repeated forward solves of reymond8, at most {} iterations{}. {}\n\n\
         | method | quantity | Pearson r | bias | SD | limits of agreement | MAE | mean relative error |\n|---|---|---|---|---|---|---|---|\n",
        mode,
        results.len(),
        args.rprop,
        args.iters,
        args.interior_points,
        if args.refine_points > 0 {
            format!("{} points", args.refine_points)
        } else {
            "nothing (refinement off)".to_string()
        },
        refined,
        results.len(),
        failing,
        if mode == Mode::Clinical {
            "Nelder-Mead on (lambda_u, lambda_RT, lambda_CT)"
        } else {
            "Brent on lambda_u"
        },
        args.classical_iters,
        match recorded {
            0 => String::new(),
            n if n == results.len() => format!(" ({unconverged} of {n} subjects stopped there unconverged)"),
            n => format!(" ({unconverged} of the {n} subjects whose outcome is recorded stopped there unconverged)"),
        },
        invocation(
            wall,
            args.jobs,
            results.iter().filter(|r| r.reused).count(),
            results.len()
        )
    );
    for method in ["pinn", "classical"] {
        for &(q, unit) in &quantities {
            let a = &stats[method][q];
            let f = |k: &str| a[k].as_f64().unwrap_or(f64::NAN);
            writeln!(
                md,
                "| {method} | {q} ({unit}) | {:.4} | {:+.3} | {:.3} | [{:+.3}, {:+.3}] | {:.3} | {:.2}% |",
                f("pearson_r"),
                f("bias"),
                f("sd"),
                f("loa_low"),
                f("loa_high"),
                f("mae"),
                f("mean_relative_error_pct")
            )?;
        }
    }
    writeln!(
        md,
        "\nMean wall time per subject: PINN {:.1} s, classical {:.1} s ({:.1} forward solves).\n\n\
         | subject | age | cuff | true CO | PINN CO | classical CO | true cSBP | PINN cSBP | classical cSBP | PINN points | PINN fit check: cuff misfit (mmHg), PDE ratio [rejected first fit] | PINN s | classical s |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|",
        stats["pinn"]["mean_wall_s"].as_f64().unwrap_or(f64::NAN),
        stats["classical"]["mean_wall_s"].as_f64().unwrap_or(f64::NAN),
        stats["classical"]["mean_forward_solves"].as_f64().unwrap_or(f64::NAN)
    )?;
    for r in results {
        let misfit = |c: Option<&FitCheck>| {
            c.map_or("-".to_string(), |c| {
                format!("{:.1}, {:.1}x", c.cuff_misfit_mmhg, c.pde_ratio)
            })
        };
        let points = r.pinn.interior_points.map_or("-".to_string(), |n| n.to_string());
        let checks = match &r.pinn.rejected {
            Some(first) => format!("{} [{}]", misfit(r.pinn.fit_check.as_ref()), misfit(Some(first))),
            None => misfit(r.pinn.fit_check.as_ref()),
        };
        writeln!(
            md,
            "| {} | {:.0} | {:.0}/{:.0} | {:.2} | {:.2} | {:.2} | {:.1} | {:.1} | {:.1} | {} | {} | {:.0} | {:.0} |",
            r.id,
            r.age_years,
            r.cuff_sbp_mmhg,
            r.cuff_dbp_mmhg,
            r.true_co_l_min,
            r.pinn.co_l_min,
            r.classical.co_l_min,
            r.true_csbp_mmhg,
            r.pinn.csbp_mmhg,
            r.classical.csbp_mmhg,
            points,
            checks,
            r.pinn.wall_s,
            r.classical.wall_s
        )?;
    }
    if mode == Mode::Clinical {
        writeln!(
            md,
            "\nWindkessel multipliers (relative to the population prior; the truth multiplies the full tree's terminals, the estimates the truncated tree's lumped outlets):\n\n\
             | subject | true lambda_RT | PINN lambda_RT | classical lambda_RT | true lambda_CT | PINN lambda_CT | classical lambda_CT | PINN lambda_u | classical lambda_u | classical converged |\n|---|---|---|---|---|---|---|---|---|---|"
        )?;
        let opt = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.3}"));
        for r in results {
            writeln!(
                md,
                "| {} | {} | {:.3} | {:.3} | {} | {:.3} | {:.3} | {:.3} | {:.3} | {} |",
                r.id,
                opt(r.true_lambda_rt),
                r.pinn.lambda_rt,
                r.classical.lambda_rt,
                opt(r.true_lambda_ct),
                r.pinn.lambda_ct,
                r.classical.lambda_ct,
                r.pinn.lambda_u,
                r.classical.lambda_u,
                r.classical_converged.map_or("-", |c| if c { "yes" } else { "no" })
            )?;
        }
    }
    write_atomic(&args.out.join("VALIDATION.md"), md.as_bytes())?;
    plots(results, &args.out)?;
    println!(
        "{} subjects in {:.1} s: PINN r(CO) {:.4}, r(cSBP) {:.4}; classical r(CO) {:.4}, r(cSBP) {:.4}; wrote {}/{{VALIDATION.md, validation.json, correlation.png, bland_altman.png, subjects/}}",
        results.len(),
        wall,
        stats["pinn"]["co"]["pearson_r"].as_f64().unwrap_or(f64::NAN),
        stats["pinn"]["csbp"]["pearson_r"].as_f64().unwrap_or(f64::NAN),
        stats["classical"]["co"]["pearson_r"].as_f64().unwrap_or(f64::NAN),
        stats["classical"]["csbp"]["pearson_r"].as_f64().unwrap_or(f64::NAN),
        args.out.display()
    );
    Ok(())
}

fn plots(results: &[SubjectResult], out: &Path) -> Result<()> {
    type Get = fn(&SubjectResult) -> (f64, f64, f64);
    let quantities: [(&str, Get); 2] = [
        ("CO, L/min", |r| {
            (r.true_co_l_min, r.pinn.co_l_min, r.classical.co_l_min)
        }),
        ("cSBP, mmHg", |r| {
            (r.true_csbp_mmhg, r.pinn.csbp_mmhg, r.classical.csbp_mmhg)
        }),
    ];
    let mut corr = vec![];
    let mut ba = vec![];
    for (name, get) in quantities {
        let v: Vec<(f64, f64, f64)> = results.iter().map(get).collect();
        corr.push(ScatterPanel {
            title: format!("{name}: estimate against truth"),
            x_label: format!("true {name}"),
            y_label: format!("estimated {name}"),
            series: vec![
                ("PINN".into(), v.iter().map(|&(t, p, _)| (t, p)).collect()),
                ("classical".into(), v.iter().map(|&(t, _, c)| (t, c)).collect()),
            ],
            identity: true,
            hlines: vec![],
        });
        let d: Vec<f64> = v.iter().map(|&(t, p, _)| p - t).collect();
        let a = agreement(
            &v.iter().map(|x| x.1).collect::<Vec<_>>(),
            &v.iter().map(|x| x.0).collect::<Vec<_>>(),
        );
        ba.push(ScatterPanel {
            title: format!("{name}: Bland-Altman (PINN; bias and 1.96 SD limits)"),
            x_label: format!("mean of PINN and truth, {name}"),
            y_label: format!("PINN - truth, {name}"),
            series: vec![(
                "PINN".into(),
                v.iter().zip(&d).map(|(&(t, p, _), &dd)| (0.5 * (t + p), dd)).collect(),
            )],
            identity: false,
            hlines: vec![a.bias, a.loa_low, a.loa_high],
        });
    }
    scatter_png(&out.join("correlation.png"), &corr)?;
    scatter_png(&out.join("bland_altman.png"), &ba)
}
