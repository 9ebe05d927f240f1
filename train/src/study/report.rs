//! The study's report: agreement of each method with the truth ([`Report`], written as
//! `validation.json`) and its markdown page (`VALIDATION.md`).

use std::fmt::Write as _;
use std::path::Path;

use serde::Serialize;

use super::{Agreement, Estimate, StudyConfig, SubjectResult};
use crate::TrainError;
use crate::check::{FitCheck, PhysicsCheck};
use crate::problem::Mode;
use crate::run_dir::write_json;
use crate::trainer::Schedule;

/// One method's agreement with the truth.
#[derive(Debug, Clone, Serialize)]
pub struct MethodReport {
    /// Cardiac output.
    pub co: Agreement,
    /// Central SBP.
    pub csbp: Agreement,
    /// Mean compute time per subject, s.
    pub mean_wall_s: f64,
    /// Mean forward solves per subject (classical baseline only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mean_forward_solves: Option<f64>,
    /// lambda_RT against the cohort's truth (clinical mode, when every subject has it).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lambda_rt: Option<Agreement>,
    /// lambda_CT against the cohort's truth.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lambda_ct: Option<Agreement>,
}

/// The study's report (`validation.json`).
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// What was learned.
    pub mode: Mode,
    /// Subjects.
    pub subjects: usize,
    /// The PINN's schedule.
    pub schedule: Schedule,
    /// The PINN's interior points per vessel.
    pub interior_points: usize,
    /// Interior points of a refined second training (0: off).
    pub refine_points: usize,
    /// Classical optimiser iteration budget.
    pub classical_iters: usize,
    /// Subjects whose first PINN was not trusted and was trained again.
    pub refined_subjects: usize,
    /// Subjects whose final PINN is not trusted (a fit or physics check fails).
    pub failing_final_check: usize,
    /// Subjects whose first PINN passed every check (no refinement).
    #[serde(default)]
    pub first_fit_trusted: usize,
    /// The PINN's agreement.
    pub pinn: MethodReport,
    /// The classical baseline's agreement.
    pub classical: MethodReport,
    /// Subjects whose classical optimiser stopped at its budget unconverged.
    pub classical_unconverged: usize,
    /// Subjects whose classical outcome is recorded.
    #[serde(skip)]
    pub classical_recorded: usize,
    /// Wall time of this invocation, s.
    pub total_wall_s: f64,
    /// Threads of this invocation.
    pub jobs: usize,
    /// Every subject.
    pub per_subject: Vec<SubjectResult>,
}

impl Report {
    /// The report of `results`, made with `config` on `jobs` threads in `total_wall_s`.
    pub fn new(results: Vec<SubjectResult>, config: &StudyConfig, jobs: usize, total_wall_s: f64) -> Self {
        let pick = |f: &dyn Fn(&SubjectResult) -> f64| results.iter().map(f).collect::<Vec<f64>>();
        let (tco, tcs) = (pick(&|r| r.true_co_l_min), pick(&|r| r.true_csbp_mmhg));
        let n = results.len() as f64;
        // Clinical mode learns the Windkessel multipliers: their recovery against the cohort's
        // truth, when every subject has it.
        let truth = |f: fn(&SubjectResult) -> Option<f64>| {
            let t: Option<Vec<f64>> = results.iter().map(f).collect();
            t.filter(|_| config.mode == Mode::Clinical)
        };
        let (true_rt, true_ct) = (truth(|r| r.true_lambda_rt), truth(|r| r.true_lambda_ct));
        let method = |get: fn(&SubjectResult) -> &Estimate, solves: Option<f64>| MethodReport {
            co: Agreement::of(&pick(&|r| get(r).co_l_min), &tco),
            csbp: Agreement::of(&pick(&|r| get(r).csbp_mmhg), &tcs),
            mean_wall_s: pick(&|r| get(r).wall_s).iter().sum::<f64>() / n,
            mean_forward_solves: solves,
            lambda_rt: true_rt.as_ref().map(|t| Agreement::of(&pick(&|r| get(r).lambda_rt), t)),
            lambda_ct: true_ct.as_ref().map(|t| Agreement::of(&pick(&|r| get(r).lambda_ct), t)),
        };
        let solves = pick(&|r| r.forward_solves as f64).iter().sum::<f64>() / n;
        Self {
            mode: config.mode,
            subjects: results.len(),
            schedule: config.schedule,
            interior_points: config.interior_points,
            refine_points: config.refine_points,
            classical_iters: config.classical_iters,
            refined_subjects: results.iter().filter(|r| r.pinn.rejected.is_some()).count(),
            failing_final_check: results.iter().filter(|r| !r.pinn.trusted()).count(),
            first_fit_trusted: results
                .iter()
                .filter(|r| r.pinn.rejected.is_none() && r.pinn.trusted())
                .count(),
            pinn: method(|r| &r.pinn, None),
            classical: method(|r| &r.classical, Some(solves)),
            classical_unconverged: results.iter().filter(|r| r.classical_converged == Some(false)).count(),
            classical_recorded: results.iter().filter(|r| r.classical_converged.is_some()).count(),
            total_wall_s,
            jobs,
            per_subject: results,
        }
    }

    /// Writes `validation.json` and `VALIDATION.md` into `out`.
    pub fn write(&self, out: &Path) -> Result<(), TrainError> {
        write_json(&out.join("validation.json"), self)?;
        Ok(hemopinn_export::write_atomic(
            &out.join("VALIDATION.md"),
            self.markdown().as_bytes(),
        )?)
    }

    /// The sentence on how this invocation's wall time relates to the subjects' records.
    fn invocation(&self) -> String {
        let reused = self.per_subject.iter().filter(|r| r.reused).count();
        let jobs = if self.jobs == 1 {
            "1 job".to_string()
        } else {
            format!("{} jobs", self.jobs)
        };
        let wall_s = self.total_wall_s;
        if reused == 0 {
            format!("Wall time {wall_s:.1} s ({jobs}).")
        } else if reused == self.subjects {
            "Report only: every subject was finished by an earlier invocation (their compute times are in the table)."
                .to_string()
        } else {
            format!(
                "Wall time of this invocation {wall_s:.1} s ({jobs}) for {} subjects; {reused} finished by an earlier, interrupted invocation are reused (their compute times are in the table).",
                self.subjects - reused
            )
        }
    }

    /// `VALIDATION.md`.
    pub fn markdown(&self) -> String {
        let clinical = self.mode == Mode::Clinical;
        let mut md = format!(
            "# Validation study ({:?} mode, {} subjects)\n\nTruth: forward 1-D solver on the full patient-scaled reymond96. Both methods see only the \
             truncated reymond8, the patient's characteristics and the cuff SBP/DBP. PINN: {} Rprop + {} SSBroyden2 iterations per subject, \
             {} interior points per vessel; a PINN that fails a check (fit: dense cuff trace peaking > 2 mmHg away from its training times, or held-out PDE residual > 5x the training one; \
             physics: mean flow not conserved within 0.5% along a vessel, at a junction or outlet or in total, or the forward re-solve at its parameters > 1 mmHg RMS away at root, cuff or radial) \
             is trained again with {} ({} of {} subjects; {} first fits passed every check; {} subjects' final fits fail a check too and are reported as they are); classical: {} on repeated forward solves of reymond8, at most {} iterations{}. {}\n\n\
             | method | quantity | Pearson r | bias | SD | limits of agreement | MAE | mean relative error |\n|---|---|---|---|---|---|---|---|\n",
            self.mode,
            self.subjects,
            self.schedule.rprop,
            self.schedule.ssbroyden,
            self.interior_points,
            if self.refine_points > 0 {
                format!("{} points", self.refine_points)
            } else {
                "nothing (refinement off)".to_string()
            },
            self.refined_subjects,
            self.subjects,
            self.first_fit_trusted,
            self.failing_final_check,
            if clinical {
                "Nelder-Mead on (lambda_u, lambda_RT, lambda_CT)"
            } else {
                "Brent on lambda_u"
            },
            self.classical_iters,
            match self.classical_recorded {
                0 => String::new(),
                n if n == self.subjects => format!(
                    " ({} of {n} subjects stopped there unconverged)",
                    self.classical_unconverged
                ),
                n => format!(
                    " ({} of the {n} subjects whose outcome is recorded stopped there unconverged)",
                    self.classical_unconverged
                ),
            },
            self.invocation()
        );
        for (name, m) in [("pinn", &self.pinn), ("classical", &self.classical)] {
            let rows = [
                ("co (L/min)", Some(m.co)),
                ("csbp (mmHg)", Some(m.csbp)),
                ("lambda_rt (-)", m.lambda_rt),
                ("lambda_ct (-)", m.lambda_ct),
            ];
            for (q, a) in rows.into_iter().filter_map(|(q, a)| a.map(|a| (q, a))) {
                let _ = writeln!(
                    md,
                    "| {name} | {q} | {:.4} | {:+.3} | {:.3} | [{:+.3}, {:+.3}] | {:.3} | {:.2}% |",
                    a.pearson_r, a.bias, a.sd, a.loa_low, a.loa_high, a.mae, a.mean_relative_error_pct
                );
            }
        }
        let _ = writeln!(
            md,
            "\nMean wall time per subject: PINN {:.1} s, classical {:.1} s ({:.1} forward solves).\n\n\
             | subject | age | cuff | true CO | PINN CO | classical CO | true cSBP | PINN cSBP | classical cSBP | PINN points | PINN checks: cuff misfit (mmHg), PDE ratio, mass defect, re-solve RMS (mmHg) [rejected first fit] | PINN s | classical s |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|",
            self.pinn.mean_wall_s,
            self.classical.mean_wall_s,
            self.classical.mean_forward_solves.unwrap_or(f64::NAN)
        );
        let misfit = |c: Option<&FitCheck>, p: Option<&PhysicsCheck>| {
            let fit = c.map_or("-".to_string(), |c| {
                format!("{:.1}, {:.1}x", c.cuff_misfit_mmhg, c.pde_ratio)
            });
            let physics = p.map_or("-".to_string(), |p| {
                format!("{:.2}%, {:.2}", 100.0 * p.mass.worst, p.resolve.worst_rms_mmhg)
            });
            format!("{fit}, {physics}")
        };
        for r in &self.per_subject {
            let points = r.pinn.interior_points.map_or("-".to_string(), |n| n.to_string());
            let last = misfit(r.pinn.fit_check.as_ref(), r.pinn.physics_check.as_ref());
            let checks = match &r.pinn.rejected {
                Some(first) => format!(
                    "{last} [{}]",
                    misfit(Some(&first.fit_check), Some(&first.physics_check))
                ),
                None => last,
            };
            let _ = writeln!(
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
            );
        }
        if clinical {
            self.multiplier_table(&mut md);
        }
        md
    }

    /// The clinical-mode table of the Windkessel multipliers against the truth.
    fn multiplier_table(&self, md: &mut String) {
        let _ = writeln!(
            md,
            "\nWindkessel multipliers (relative to the population prior; the truth multiplies the full tree's terminals, the estimates the truncated tree's lumped outlets):\n\n\
             | subject | true lambda_RT | PINN lambda_RT | classical lambda_RT | true lambda_CT | PINN lambda_CT | classical lambda_CT | PINN lambda_u | classical lambda_u | classical converged |\n|---|---|---|---|---|---|---|---|---|---|"
        );
        let opt = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.3}"));
        for r in &self.per_subject {
            let _ = writeln!(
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
            );
        }
    }
}
