//! The study report's markdown page (`VALIDATION.md`): the settings in words, the agreement
//! and coverage tables, and one row per subject.

use std::fmt::Write as _;

use super::coverage::Coverage;
use super::report::{MethodReport, Report};
use super::{Estimate, SubjectResult};
use crate::check::{FitCheck, PhysicsCheck};
use crate::posterior::Interval;
use crate::problem::Mode;

impl Report {
    /// `VALIDATION.md`.
    pub fn markdown(&self) -> String {
        let clinical = self.mode == Mode::Clinical;
        let mut md = format!(
            "# Validation study ({:?} mode, {} subjects)\n\nTruth: {}. The methods see only the \
             truncated reymond8, the patient's characteristics and the cuff SBP/DBP. {}classical: {} on repeated forward solves of reymond8, at most {} iterations{}. {}\n\n\
             | method | quantity | Pearson r | bias | SD | limits of agreement | MAE | mean relative error | percentage error |\n|---|---|---|---|---|---|---|---|---|\n",
            self.mode,
            self.subjects,
            self.truth,
            self.pinn_sentence(),
            if clinical {
                "damped Gauss-Newton on the posterior of (lambda_u, lambda_RT, lambda_CT) (docs/posterior.md)"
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
        let methods: Vec<(&str, &MethodReport)> = self
            .pinn
            .iter()
            .map(|m| ("pinn", m))
            .chain([("classical", &self.classical)])
            .collect();
        for (name, m) in &methods {
            let rows = [
                ("co (L/min)", Some(m.co)),
                ("csbp (mmHg)", Some(m.csbp)),
                ("lambda_rt (-)", m.lambda_rt),
                ("lambda_ct (-)", m.lambda_ct),
            ];
            for (q, a) in rows.into_iter().filter_map(|(q, a)| a.map(|a| (q, a))) {
                let _ = writeln!(
                    md,
                    "| {name} | {q} | {:.4} | {:+.3} | {:.3} | [{:+.3}, {:+.3}] | {:.3} | {:.2}% | {:.1}% |",
                    a.pearson_r,
                    a.bias,
                    a.sd,
                    a.loa_low,
                    a.loa_high,
                    a.mae,
                    a.mean_relative_error_pct,
                    a.percentage_error_pct
                );
            }
        }
        let multipliers = if clinical { " lambda_RT | lambda_CT |" } else { "" };
        let _ = writeln!(
            md,
            "\nCoverage: the share of subjects whose 90% credible interval (Laplace, docs/posterior.md) holds the truth; near a bound: subjects with a multiplier within 5% of its bound.\n\n\
             | method | CO | cSBP |{multipliers} near a bound |\n|---|---|---|{}---|",
            if clinical { "---|---|" } else { "" }
        );
        for (name, m) in &methods {
            let c: &Coverage = &m.coverage;
            let pct = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{:.0}%", 100.0 * v));
            let lambdas = if clinical {
                format!(" {} | {} |", pct(c.lambda_rt_coverage_90), pct(c.lambda_ct_coverage_90))
            } else {
                String::new()
            };
            let _ = writeln!(
                md,
                "| {name} | {} | {} |{lambdas} {} |",
                pct(c.co_coverage_90),
                pct(c.csbp_coverage_90),
                c.near_bound_subjects
            );
        }
        let consistent: Vec<_> = methods
            .iter()
            .filter_map(|(name, m)| m.self_consistency.map(|c| (name, c)))
            .collect();
        if !consistent.is_empty() {
            let _ = writeln!(
                md,
                "\nSelf-consistency: each answer's tree refitted at the answer and the subject inverted again until CO moved < 0.5% and cSBP < 0.5 mmHg; \
                 then the full patient-scaled reymond96 at the answer's SV and multipliers against the answer's cuff and central SBP and DBP.\n\n\
                 | method | subjects | mean refits | unsettled | within 1 mmHg | median worst | worst |\n|---|---|---|---|---|---|---|"
            );
            for (name, c) in consistent {
                let _ = writeln!(
                    md,
                    "| {name} | {} | {:.2} | {} | {} | {:.2} mmHg | {:.2} mmHg |",
                    c.subjects, c.mean_refits, c.unsettled, c.within_tolerance, c.median_mmhg, c.worst_mmhg
                );
            }
        }
        if clinical {
            let _ = writeln!(
                md,
                "\nMedian widths of the 90% intervals (CO and the multipliers: high / low; cSBP: high - low), median singular values of the data's whitened Jacobian (per unit ln lambda; the cuff alone gives two) and the median radial beat misfit ({}):\n\n\
                 | method | CO | cSBP | lambda_RT | lambda_CT | singular values | radial RMS (subjects) |\n|---|---|---|---|---|---|---|",
                if self.use_radial {
                    "radial waveforms used where the patient has one"
                } else {
                    "radial waveforms not used"
                }
            );
            for (name, m) in &methods {
                let w = &m.widths;
                let f = |v: Option<f64>, d: usize, unit: &str| v.map_or("-".to_string(), |v| format!("{v:.d$}{unit}"));
                let sv = w
                    .data_singular_values
                    .map_or("-".to_string(), |s| format!("{:.2}, {:.2}, {:.2}", s[0], s[1], s[2]));
                let _ = writeln!(
                    md,
                    "| {name} | x{} | {} | x{} | x{} | {sv} | {} ({}) |",
                    f(w.co_ratio_90, 3, ""),
                    f(w.csbp_90_mmhg, 1, " mmHg"),
                    f(w.lambda_rt_ratio_90, 2, ""),
                    f(w.lambda_ct_ratio_90, 2, ""),
                    f(w.radial_rms_mmhg, 2, " mmHg"),
                    w.radial_subjects
                );
            }
        }
        if let Some(b) = &self.pinn_minus_classical {
            let _ = writeln!(
                md,
                "\nPINN - classical (the same estimate by two solvers): CO mean absolute difference {:.3} L/min (bias {:+.3}), cSBP {:.2} mmHg (bias {:+.2}).",
                b.co.mae, b.co.bias, b.csbp.mae, b.csbp.bias
            );
        }
        let _ = writeln!(
            md,
            "\nMean wall time per subject: {}classical {:.1} s ({:.1} forward solves).\n",
            self.pinn
                .as_ref()
                .map_or(String::new(), |p| format!("PINN {:.1} s, ", p.mean_wall_s)),
            self.classical.mean_wall_s,
            self.classical.mean_forward_solves.unwrap_or(f64::NAN)
        );
        if self.pinn.is_some() {
            self.subject_table(&mut md);
        } else {
            self.classical_table(&mut md);
        }
        if clinical {
            self.multiplier_table(&mut md);
        }
        md
    }

    /// The PINN's settings in words, or that the study ran without it.
    fn pinn_sentence(&self) -> String {
        if self.pinn.is_none() {
            return "The classical baseline alone (`--methods classical`); ".into();
        }
        format!(
            "PINN: {} Rprop + {} SSBroyden2 iterations per subject, {} interior points per vessel; a PINN that fails a check (fit: dense cuff trace peaking > 2 mmHg \
             away from its training times, or held-out PDE residual > 5x the training one; physics: mean flow not conserved within 0.5% along a vessel, at a junction \
             or outlet or in total, or the forward re-solve at its parameters > 1 mmHg RMS away at root, cuff or radial) is trained again with {} ({} of {} subjects; \
             {} first fits passed every check; {} subjects' final fits fail a check too and are reported as they are); ",
            self.schedule.rprop,
            self.schedule.ssbroyden,
            self.interior_points,
            if self.refine_points > 0 {
                format!(
                    "{} points, {}",
                    self.refine_points,
                    if self.refine_from_first {
                        "starting from the first network"
                    } else {
                        "from scratch"
                    }
                )
            } else {
                "nothing (refinement off)".to_string()
            },
            self.refined_subjects,
            self.subjects,
            self.first_fit_trusted,
            self.failing_final_check
        )
    }

    /// One row per subject with both methods and the PINN's checks.
    fn subject_table(&self, md: &mut String) {
        let _ = writeln!(
            md,
            "| subject | age | cuff | true CO | PINN CO | classical CO | true cSBP | PINN cSBP | classical cSBP | PINN points | PINN checks: cuff misfit (mmHg), PDE ratio, mass defect, re-solve RMS (mmHg) [rejected first fit] | PINN s | classical s |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|"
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
        for (r, pinn) in self.per_subject.iter().filter_map(|r| Some((r, r.pinn.as_ref()?))) {
            let points = pinn.interior_points.map_or("-".to_string(), |n| n.to_string());
            let last = misfit(pinn.fit_check.as_ref(), pinn.physics_check.as_ref());
            let checks = match &pinn.rejected {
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
                pinn.co_l_min,
                r.classical.co_l_min,
                r.true_csbp_mmhg,
                pinn.csbp_mmhg,
                r.classical.csbp_mmhg,
                points,
                checks,
                pinn.wall_s,
                r.classical.wall_s
            );
        }
    }

    /// One row per subject of a classical-only study, with the 90% intervals.
    fn classical_table(&self, md: &mut String) {
        let _ = writeln!(
            md,
            "| subject | age | cuff | true CO | CO [90% interval] | true cSBP | cSBP [90% interval] | forward solves | converged | s |\n|---|---|---|---|---|---|---|---|---|---|"
        );
        let with = |v: f64, i: Option<&Interval>, digits: usize| match i {
            Some(i) => format!("{v:.digits$} [{:.digits$}, {:.digits$}]", i.low, i.high),
            None => format!("{v:.digits$}"),
        };
        for r in &self.per_subject {
            let k = &r.classical;
            let u = k.uncertainty.as_ref();
            let _ = writeln!(
                md,
                "| {} | {:.0} | {:.0}/{:.0} | {:.2} | {} | {:.1} | {} | {} | {} | {:.0} |",
                r.id,
                r.age_years,
                r.cuff_sbp_mmhg,
                r.cuff_dbp_mmhg,
                r.true_co_l_min,
                with(k.co_l_min, u.map(|u| &u.co_l_min), 2),
                r.true_csbp_mmhg,
                with(k.csbp_mmhg, u.map(|u| &u.central_sbp_mmhg), 1),
                r.forward_solves,
                r.classical_converged.map_or("-", |c| if c { "yes" } else { "no" }),
                k.wall_s
            );
        }
    }

    /// The clinical-mode table of the Windkessel multipliers against the truth.
    fn multiplier_table(&self, md: &mut String) {
        let _ = writeln!(
            md,
            "\nWindkessel multipliers (relative to the population prior; the truth multiplies the full tree's terminals, the estimates the truncated tree's lumped outlets):\n\n\
             | subject | true lambda_RT | PINN lambda_RT | classical lambda_RT | true lambda_CT | PINN lambda_CT | classical lambda_CT | PINN lambda_u | classical lambda_u | classical converged |\n|---|---|---|---|---|---|---|---|---|---|"
        );
        let opt = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.3}"));
        let pinn = |r: &SubjectResult, f: fn(&Estimate) -> f64| opt(r.pinn.as_ref().map(f));
        for r in &self.per_subject {
            let _ = writeln!(
                md,
                "| {} | {} | {} | {:.3} | {} | {} | {:.3} | {} | {:.3} | {} |",
                r.id,
                opt(r.true_lambda_rt),
                pinn(r, |e| e.lambda_rt),
                r.classical.lambda_rt,
                opt(r.true_lambda_ct),
                pinn(r, |e| e.lambda_ct),
                r.classical.lambda_ct,
                pinn(r, |e| e.lambda_u),
                r.classical.lambda_u,
                r.classical_converged.map_or("-", |c| if c { "yes" } else { "no" })
            );
        }
    }

    /// The sentence on how this invocation's wall time relates to the subjects' records.
    fn invocation(&self) -> String {
        let reused = self.per_subject.iter().filter(|r| r.reused).count();
        let mut jobs = if self.jobs == 1 {
            "1 job".to_string()
        } else {
            format!("{} jobs", self.jobs)
        };
        if let Some(b) = &self.batched {
            jobs += &format!(
                "; the PINN trainings batched: {} evaluations in {} batches, {:.1} a batch on average, at most {}",
                b.evaluations,
                b.batches,
                b.mean_batch(),
                b.largest
            );
        }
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
}
