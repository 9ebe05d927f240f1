//! The training schedule (`docs/pinn.md`, `docs/optimisers.md`): Rprop warm-up, then SSBroyden2, over the problem's
//! flat parameter vector, with a per-iteration record (every loss term, the lambdas, CO) handed
//! to a [`Monitor`] that may checkpoint or stop the run.
//!
//! The Rprop warm-up keeps the lambdas at their priors (their gradient is masked) and trains
//! the network and the outlet flow coefficients; SSBroyden2 then learns everything.
//!
//! With `redraw_every` > 0 the SSBroyden2 phase trains on a fresh collocation design every
//! `redraw_every` iterations (segments); the inverse Hessian is carried across a redraw
//! (checked for positive definiteness) with the line search restarted, so that no curvature
//! update mixes two designs. The best iterate is tracked within a segment, and the answer is
//! the segment-best with the lowest loss on an independent, denser design.
//!
//! With `adaptive`, each redraw's interior points follow the PDE residual of the iterate at
//! the redraw ([`Problem::adaptive_variant`]); a run resumed inside a segment draws that
//! segment's design again from the resumed iterate.
//!
//! Resuming from a checkpoint restarts the current optimiser's internal state (Rprop step
//! sizes, SSBroyden2's inverse Hessian = I): the parameters and the iteration count carry
//! over, the curvature model does not (a 2.8k x 2.8k matrix per checkpoint is 63 MB).

use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::check::FieldCheck;
use crate::optim::rprop::Rprop;
use crate::optim::ssbroyden::{Carried, SsBroyden};
use crate::optim::{Objective, StopReason};
use crate::posterior::{LOG_STEP, Linearisation};
use crate::pretrained::Init;
use crate::problem::{Lambdas, Mode, Problem, Terms};
pub use crate::settle::{SETTLE, SegmentEnd, Settle};

/// Default SSBroyden2 iterations between collocation redraws (measured on the default patient
/// in clinical mode from the pre-trained network: 250 settled after 750 iterations, 500 after
/// 1500, with the same answer; BENCHMARKS.md "A patient in under a minute").
pub const DEFAULT_REDRAW_EVERY: usize = 250;

/// Default Rprop warm-up iterations of a run from a Xavier draw (a run from the pre-trained
/// network needs none: its fields are already near a solution).
pub const XAVIER_RPROP: usize = 100;

/// Default decades of the cuff-weight continuation: none. With lambda_u by projection the
/// continuation only delays it (its early large cuff weight bends the field to meet the reading
/// at the warm-up's lambda_u, and the projection then has nothing to correct; measured: the
/// elderly patient's lambda_u at 1.75 after 1000 iterations with 3 decades, BENCHMARKS.md).
pub const DEFAULT_CUFF_DECADES: usize = 0;

/// Default of [`Schedule::adaptive`]: off. Measured on subject_001 of the 50-subject cohort
/// (the high-PP subject whose forward re-solve fails): the radial re-solve RMS was 2.11 mmHg
/// with it against 1.97 without (BENCHMARKS.md).
pub const DEFAULT_ADAPTIVE: bool = false;

/// How many iterations of each optimiser.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Schedule {
    /// Rprop warm-up iterations.
    pub rprop: usize,
    /// SSBroyden2 iterations.
    pub ssbroyden: usize,
    /// A fresh collocation design every this many SSBroyden2 iterations (0: one design).
    #[serde(default)]
    pub redraw_every: usize,
    /// Penalty continuation: the first SSBroyden2 segment weights the cuff misfit this many
    /// decades above its final weight, every later segment one decade less, until the final
    /// weight (the cuff holds the inflow multiplier while the fields are still far from a
    /// solution, then the equations take over). Needs redraws (segments).
    #[serde(default)]
    pub cuff_decades: usize,
    /// Multipliers by projection: at the start of every SSBroyden2 segment lambda_u moves by a
    /// Gauss-Newton step on the network's cuff misfit with the forward solver's sensitivity
    /// ([`Problem::cuff_projection`]; in clinical mode all three multipliers, by a step on the
    /// posterior, [`Problem::posterior_projection`]) and is held there while the segment trains
    /// the fields (gradients masked, inverse-Hessian rows and columns decoupled). Records
    /// without it predate it (false).
    #[serde(default)]
    pub cuff_projection: bool,
    /// Residual-based adaptive collocation: each redraw's interior points are drawn from a
    /// large pool by the PDE residual of the iterate at the redraw
    /// ([`Problem::adaptive_variant`]) instead of a plain Latin hypercube. Records without it
    /// predate it (false).
    #[serde(default)]
    pub adaptive: bool,
    /// Stop at a segment end once the answer has settled ([`Settle`]) and its field passes
    /// the fit, mass and re-solve checks ([`FieldCheck`]) instead of running the whole
    /// budget. Records without it predate it (false).
    #[serde(default)]
    pub stop_settled: bool,
    /// When an answer has settled, for [`Schedule::stop_settled`]. Records without it were
    /// run with [`crate::settle::SETTLE_FIFTH`].
    #[serde(default = "crate::settle::settle_fifth")]
    pub settle: Settle,
}

impl Default for Schedule {
    fn default() -> Self {
        Self {
            rprop: 0,
            ssbroyden: 4000,
            redraw_every: DEFAULT_REDRAW_EVERY,
            cuff_decades: DEFAULT_CUFF_DECADES,
            cuff_projection: true,
            adaptive: DEFAULT_ADAPTIVE,
            stop_settled: true,
            settle: SETTLE,
        }
    }
}

impl Schedule {
    /// The default schedule for a run that starts as `init` says: [`XAVIER_RPROP`] Rprop
    /// iterations from a Xavier draw, none from the pre-trained network.
    pub fn default_for(init: Init) -> Self {
        Self {
            rprop: match init {
                Init::Xavier => XAVIER_RPROP,
                Init::Pretrained => 0,
            },
            ..Self::default()
        }
    }

    /// Checks that there is at least one SSBroyden2 iteration.
    pub fn validate(&self) -> Result<(), crate::TrainError> {
        if self.ssbroyden == 0 {
            return Err(crate::TrainError::setting(
                "iters (SSBroyden2 iterations)",
                0,
                "must be at least 1",
            ));
        }
        if self.cuff_decades > 0 && self.redraw_every == 0 {
            return Err(crate::TrainError::setting(
                "cuff decades",
                self.cuff_decades,
                "needs collocation redraws (the continuation steps at each redraw): set redraw_every too",
            ));
        }
        if self.stop_settled && self.redraw_every == 0 {
            return Err(crate::TrainError::setting(
                "stop when settled",
                self.stop_settled,
                "compares the answers at segment ends: set redraw_every too",
            ));
        }
        if self.adaptive && self.redraw_every == 0 {
            return Err(crate::TrainError::setting(
                "adaptive collocation",
                self.adaptive,
                "draws its designs at redraws: set redraw_every too",
            ));
        }
        Ok(())
    }

    /// Total iterations.
    pub fn total(&self) -> usize {
        self.rprop + self.ssbroyden
    }

    /// The iterations after which a fresh collocation design is drawn.
    pub fn redraw_points(&self) -> Vec<usize> {
        if self.redraw_every == 0 {
            return vec![];
        }
        (1..)
            .map(|j| self.rprop + j * self.redraw_every)
            .take_while(|&i| i < self.total())
            .collect()
    }
}

/// One iteration's record (a row of `history.csv`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Record {
    /// Iteration, 1-based over the whole schedule.
    pub iteration: usize,
    /// `rprop` or `ssbroyden`.
    pub phase: String,
    /// Weighted loss.
    pub loss: f64,
    /// Unweighted loss terms.
    pub terms: Terms<f64>,
    /// Learned multipliers.
    pub lambdas: Lambdas,
    /// Cardiac output at this iterate, L/min.
    pub co_l_min: f64,
    /// Loss evaluations so far (line-search trials included).
    pub evaluations: usize,
    /// Wall time since the start of this run, s.
    pub wall_s: f64,
}

impl Record {
    /// CSV header matching [`Record::csv_row`].
    pub fn csv_header() -> String {
        let mut h = String::from("iteration,phase,loss");
        for t in Terms::<f64>::NAMES {
            h.push(',');
            h.push_str(t);
        }
        h.push_str(",lambda_u,lambda_rt,lambda_ct,co_l_min,evaluations,wall_s");
        h
    }

    /// One CSV row.
    pub fn csv_row(&self) -> String {
        let mut r = format!("{},{},{:e}", self.iteration, self.phase, self.loss);
        for t in self.terms.into_array() {
            r.push_str(&format!(",{t:e}"));
        }
        let l = self.lambdas;
        r.push_str(&format!(
            ",{},{},{},{},{},{:.3}",
            l.u, l.rt, l.ct, self.co_l_min, self.evaluations, self.wall_s
        ));
        r
    }
}

/// Receives every iteration; returning false stops the run (a checkpoint is the caller's).
pub trait Monitor {
    /// The record of the iteration just done and its parameters.
    fn iteration(&mut self, record: &Record, x: &[f64]) -> bool;
}

/// A monitor that records nothing and never stops the run.
pub struct Unmonitored;

impl Monitor for Unmonitored {
    fn iteration(&mut self, _: &Record, _: &[f64]) -> bool {
        true
    }
}

/// How much denser than the training design the design is on which segment-best iterates
/// are compared.
pub const SELECTION_DENSITY: usize = 2;

/// The result of a training run.
#[derive(Debug, Clone)]
pub struct Trained {
    /// Final parameters: the best iterate seen (lowest loss).
    pub x: Vec<f64>,
    /// Its loss.
    pub loss: f64,
    /// Why the run stopped.
    pub reason: StopReason,
    /// Records of this run's iterations.
    pub records: Vec<Record>,
    /// Loss evaluations in this run.
    pub evaluations: usize,
    /// Wall time of this run, s.
    pub wall_s: f64,
    /// The answer at each segment end of this run (none without redraws).
    pub segments: Vec<SegmentEnd>,
    /// The field checks of `x`, when the settled stop made them ([`crate::check::FieldCheck`]:
    /// the assessment reuses them).
    pub field_check: Option<FieldCheck>,
}

/// The problem as an optimiser objective, recording every accepted iterate.
struct Tracked<'a> {
    problem: &'a Problem,
    /// The current segment's design when it is not the problem's own.
    segment: Option<Problem>,
    monitor: &'a mut dyn Monitor,
    phase: &'static str,
    /// Parameters held fixed (gradient masked): the projected multipliers' thetas.
    held: std::ops::Range<usize>,
    iteration: usize,
    evaluations: usize,
    recent: Vec<(u64, Terms<f64>)>,
    records: Vec<Record>,
    best: (f64, Vec<f64>),
    start: Instant,
}

impl Tracked<'_> {
    /// The design being trained on.
    fn design(&self) -> &Problem {
        self.segment.as_ref().unwrap_or(self.problem)
    }
}

impl Objective for Tracked<'_> {
    fn value_and_gradient(&mut self, x: &[f64], g: &mut [f64]) -> f64 {
        let e = self.design().evaluate(x);
        g.copy_from_slice(&e.gradient);
        if self.phase == "rprop" {
            // The warm-up fits the fields at the prior lambdas: Rprop's sign steps would drive
            // a bounded lambda into its saturated tail (zero gradient) within a few steps.
            g[self.problem.physics_range()].fill(0.0);
        } else {
            g[self.held.clone()].fill(0.0);
        }
        self.evaluations += 1;
        self.recent.push((e.loss.to_bits(), e.terms));
        e.loss
    }

    fn accept(&mut self, x: &[f64], f: f64) -> bool {
        self.iteration += 1;
        let terms = self
            .recent
            .iter()
            .rev()
            .find(|(bits, _)| *bits == f.to_bits())
            .map_or(Terms::splat(f64::NAN), |(_, t)| *t);
        self.recent.clear();
        if f < self.best.0 {
            self.best = (f, x.to_vec());
        }
        let lambdas = self.problem.lambdas(x);
        let record = Record {
            iteration: self.iteration,
            phase: self.phase.into(),
            loss: f,
            terms,
            lambdas,
            co_l_min: self.problem.cardiac_output_l_min(lambdas.u),
            evaluations: self.evaluations,
            wall_s: self.start.elapsed().as_secs_f64(),
        };
        let go_on = self.monitor.iteration(&record, x);
        self.records.push(record);
        go_on
    }
}

/// Trains from `x0`, `done` iterations of the schedule having been run already (0 for a fresh
/// start, the checkpoint's count on resume).
///
/// The SSBroyden2 phase runs in segments between design redraws; the inverse Hessian is
/// carried across segment ends and the line search restarted. With more than one segment, the
/// answer is the segment-best iterate with the lowest loss on an independent dense design
/// (the training losses of different designs are not comparable).
pub fn train(problem: &Problem, x0: Vec<f64>, done: usize, schedule: &Schedule, monitor: &mut dyn Monitor) -> Trained {
    let settle = &schedule.settle;
    let redraws = schedule.redraw_points();
    let final_weight = problem.settings.weights.cuff;
    // Segment k trains on draw k (draw 0 is the problem's own design) with the continuation's
    // cuff weight; an adaptive draw is made from the iterate at the segment's start.
    let segment_design = |k: usize, x: &[f64]| -> Option<Problem> {
        let weight = final_weight * 10f64.powi(schedule.cuff_decades.saturating_sub(k) as i32);
        let built = if k > 0 && schedule.adaptive {
            problem.adaptive_variant(k as u64, x, weight)
        } else if k > 0 || weight != final_weight {
            problem.variant(k as u64, 1, weight)
        } else {
            return None;
        };
        Some(built.expect("a problem's own settings build again"))
    };
    let mut obj = Tracked {
        problem,
        segment: None,
        monitor,
        phase: "rprop",
        held: 0..0,
        iteration: done,
        evaluations: 0,
        recent: Vec::new(),
        records: Vec::new(),
        best: (f64::INFINITY, x0.clone()),
        start: Instant::now(),
    };
    let mut x = x0;
    let mut reason = StopReason::MaxIterations;
    if done < schedule.rprop {
        let out = Rprop::default().run(&mut obj, &x, schedule.rprop - done);
        x = out.x;
        if matches!(out.reason, StopReason::Interrupted | StopReason::NonFinite) {
            reason = out.reason;
        }
    }
    obj.phase = "ssbroyden";
    let projecting = schedule.cuff_projection && problem.mode != Mode::Forward;
    if projecting {
        // Validation mode projects lambda_u; clinical mode all three multipliers.
        let range = problem.physics_range();
        obj.held = match problem.mode {
            Mode::Clinical => range,
            _ => range.start..range.start + 1,
        };
    }
    let mut ends = redraws.clone();
    ends.push(schedule.total());
    // Selection among segment-best iterates, on a design independent of every training one.
    let selector = (ends.len() > 1).then(|| {
        problem
            .variant(u64::MAX, SELECTION_DENSITY, final_weight)
            .expect("a problem's own settings build again")
    });
    let mut chosen: Option<(f64, Vec<f64>)> = None;
    // Whether the chosen iterate's field was checked and failed: it is not checked again (a
    // forward solve) until another iterate is chosen.
    let mut chosen_failed = false;
    let mut field_check = None;
    let mut segments: Vec<SegmentEnd> = Vec::new();
    let mut linearised: Option<(Lambdas, Linear)> = None;
    let mut h: Option<Carried> = None;
    for end in ends {
        let from = obj.iteration.max(schedule.rprop);
        if reason != StopReason::MaxIterations || from >= end {
            continue;
        }
        let segment_start = from == schedule.rprop || redraws.contains(&from);
        if projecting && segment_start {
            let l = problem.lambdas(&x);
            // The forward solver's linearisation is made again only when the multipliers have
            // moved more than its own step since it was made (in clinical mode by forward
            // differences, [`Linearisation::at`]).
            if linearised.as_ref().is_none_or(|(at, _)| !near(*at, l)) {
                let s = match problem.mode {
                    Mode::Clinical => Linearisation::at(&problem.tree, l, problem.beat.as_ref())
                        .ok()
                        .map(|s| Linear::Posterior(Box::new(s))),
                    _ => crate::classical::cuff_sensitivity(&problem.tree, l).map(Linear::Cuff),
                };
                linearised = s.map(|s| (l, s));
            }
            let projected = match linearised.as_ref().map(|(_, s)| s) {
                Some(Linear::Posterior(s)) => problem.posterior_projection(&x, s),
                Some(Linear::Cuff(j)) => problem.cuff_projection(&x, Some(*j)),
                None if problem.mode == Mode::Clinical => None,
                None => problem.cuff_projection(&x, None),
            };
            if let Some(projected) = projected {
                x = projected;
                obj.best = (f64::INFINITY, x.clone());
            }
        }
        // Row and column i of H zeroed but the diagonal: with the gradient's entry i masked,
        // the steps -H g then never move the held parameter i, and SSBroyden2's rank-two
        // updates (built from H y and s, both zero in entry i) keep them zero. Block-diagonal
        // with positive blocks, H stays positive definite.
        if let Some(h) = h.as_mut() {
            for i in obj.held.clone() {
                h.h.decouple(i);
            }
        }
        let k = redraws.iter().filter(|&&r| r <= from).count();
        obj.segment = segment_design(k, &x);
        let (out, h_end) = SsBroyden::default().run_from(&mut obj, &x, end - from, h.take());
        reason = out.reason;
        x = out.x;
        h = Some(h_end);
        if let Some(sel) = &selector {
            let candidate = obj.best.1.clone();
            let f = sel.evaluate(&candidate).loss;
            let clinical = problem.clinical(&candidate);
            let answer = SegmentEnd {
                iteration: obj.iteration,
                wall_s: obj.start.elapsed().as_secs_f64(),
                selection_loss: f,
                lambdas: clinical.lambdas,
                co_l_min: clinical.co_l_min,
                csbp_mmhg: clinical.central.sbp_mmhg,
            };
            if chosen.as_ref().is_none_or(|(best, _)| f < *best || best.is_nan()) {
                chosen = Some((f, candidate));
                chosen_failed = false;
            }
            segments.push(answer);
            // A settled answer ends the run only when its field passes the checks it will be
            // judged by (fit, mass, re-solve); one that settled on a field still off its own
            // equations trains on: CO and cSBP settle before a steep wave front is resolved.
            let mut settled = schedule.stop_settled
                && end < schedule.total()
                && matches!(reason, StopReason::MaxIterations | StopReason::Converged)
                && settle.settled(&segments)
                && !chosen_failed;
            if settled {
                let check = chosen.as_ref().and_then(|(_, x)| FieldCheck::of(problem, x).ok());
                settled = check.as_ref().is_some_and(FieldCheck::passed);
                chosen_failed = !settled;
                if settled {
                    field_check = check;
                }
            }
            if settled {
                reason = StopReason::Settled;
                continue;
            }
        }
        if end < schedule.total() && matches!(reason, StopReason::MaxIterations | StopReason::Converged) {
            // A segment that converged early on its design ends here too: the next design
            // follows.
            reason = StopReason::MaxIterations;
            obj.best = (f64::INFINITY, x.clone());
        }
    }
    let (loss, x) = match chosen {
        Some((_, x)) => (problem.evaluate(&x).loss, x),
        None => obj.best,
    };
    Trained {
        x,
        loss,
        reason,
        records: obj.records,
        evaluations: obj.evaluations,
        wall_s: obj.start.elapsed().as_secs_f64(),
        segments,
        field_check,
    }
}

/// The forward solver's linearisation a projection steps with.
enum Linear {
    /// Clinical mode: the cuff (and more) linearised in the three log multipliers.
    Posterior(Box<Linearisation>),
    /// Validation mode: (dSBP, dDBP) per unit lambda_u, mmHg.
    Cuff((f64, f64)),
}

/// Whether every multiplier of `l` lies within the sensitivity's own step ([`LOG_STEP`], in
/// its log) of `at`: the linearisation there serves at `l` too.
fn near(at: Lambdas, l: Lambdas) -> bool {
    [(at.u, l.u), (at.rt, l.rt), (at.ct, l.ct)]
        .into_iter()
        .all(|(a, b)| (b / a).ln().abs() <= LOG_STEP)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::problem::{Settings, Weights};
    use hemopinn_models::patient::Patient;

    fn small(weights: Weights) -> Problem {
        let settings = Settings {
            interior_points: 16,
            boundary_times: 8,
            cuff_times: 8,
            outlet_harmonics: 2,
            weights,
            ..Settings::default()
        };
        Problem::for_patient(&Patient::default_patient(), Mode::Validation, settings)
            .unwrap()
            .0
    }

    const SHORT: Schedule = Schedule {
        rprop: 4,
        ssbroyden: 4,
        redraw_every: 0,
        cuff_decades: 0,
        cuff_projection: false,
        adaptive: false,
        stop_settled: false,
        settle: SETTLE,
    };

    /// Two SSBroyden2 segments of 4 iterations after 4 Rprop, lambda_u by projection.
    const SEGMENTED: Schedule = Schedule {
        rprop: 4,
        ssbroyden: 8,
        redraw_every: 4,
        cuff_decades: 0,
        cuff_projection: true,
        adaptive: false,
        stop_settled: false,
        settle: SETTLE,
    };

    struct StopAfter(usize);

    impl Monitor for StopAfter {
        fn iteration(&mut self, r: &Record, _: &[f64]) -> bool {
            r.iteration < self.0
        }
    }

    #[test]
    fn same_seed_gives_the_same_run_and_the_loss_falls() {
        let p = small(Weights::splat(1.0));
        let a = train(&p, p.initial(), 0, &SHORT, &mut Unmonitored);
        let b = train(&p, p.initial(), 0, &SHORT, &mut Unmonitored);
        assert_eq!(a.x, b.x);
        assert_eq!(a.records.len(), 8);
        let loss: Vec<f64> = a.records.iter().map(|r| r.loss).collect();
        assert_eq!(loss, b.records.iter().map(|r| r.loss).collect::<Vec<_>>());
        assert!(loss[7] < 0.5 * loss[0], "{loss:?}");
        assert_eq!(a.records[3].phase, "rprop");
        assert_eq!(a.records[4].phase, "ssbroyden");
        // The warm-up keeps lambda_u at its prior.
        assert_eq!(a.records[3].lambdas.u, 1.0);
    }

    #[test]
    fn a_monitor_can_stop_the_run_and_it_resumes_from_the_count() {
        let p = small(Weights::splat(1.0));
        let a = train(&p, p.initial(), 0, &SHORT, &mut StopAfter(6));
        assert_eq!(a.reason, StopReason::Interrupted);
        assert_eq!(a.records.len(), 6);
        let b = train(&p, a.x.clone(), 6, &SHORT, &mut Unmonitored);
        assert_eq!(b.records.first().unwrap().iteration, 7);
        assert_eq!(b.records.last().unwrap().iteration, 8);
    }

    #[test]
    fn under_projection_lambda_u_moves_only_at_segment_starts_to_the_cuff_fit() {
        let p = small(Weights::splat(1.0));
        let schedule = SEGMENTED;
        let t = train(&p, p.initial(), 0, &schedule, &mut Unmonitored);
        let l: Vec<f64> = t.records.iter().map(|r| r.lambdas.u).collect();
        assert_eq!(l.len(), 12);
        // Held through each segment (iterations 5-8 and 9-12), moved between them.
        assert!(
            l[4..8].iter().all(|&v| v == l[4]) && l[8..].iter().all(|&v| v == l[8]),
            "{l:?}"
        );
        assert!(l[4] != 1.0 && l[8] != l[4], "{l:?}");
        let same = train(&p, p.initial(), 0, &schedule, &mut Unmonitored);
        assert_eq!(same.x, t.x, "deterministic");
    }

    #[test]
    fn an_adaptive_schedule_is_deterministic_and_trains() {
        let p = small(Weights::splat(1.0));
        let schedule = Schedule {
            adaptive: true,
            ..SEGMENTED
        };
        let a = train(&p, p.initial(), 0, &schedule, &mut Unmonitored);
        let b = train(&p, p.initial(), 0, &schedule, &mut Unmonitored);
        assert_eq!(a.x, b.x);
        assert_eq!(a.records.len(), 12);
        assert!(
            a.loss.is_finite() && a.loss < a.records[0].loss,
            "{} vs {}",
            a.loss,
            a.records[0].loss
        );
        // The second segment trains on another design than the uniform schedule's.
        let uniform = train(
            &p,
            p.initial(),
            0,
            &Schedule {
                adaptive: false,
                ..schedule
            },
            &mut Unmonitored,
        );
        assert_eq!(
            uniform.records[7].loss, a.records[7].loss,
            "the first segment is the same"
        );
        assert_ne!(uniform.records[11].loss, a.records[11].loss);
    }

    #[test]
    fn a_settling_run_stops_at_the_first_segment_end_that_agrees_with_one_a_window_before() {
        let p = small(Weights::splat(1.0));
        let schedule = Schedule {
            ssbroyden: 16,
            stop_settled: true,
            ..SEGMENTED
        };
        // The default window (500 iterations) is longer than this whole run: no stop.
        let t = train(&p, p.initial(), 0, &schedule, &mut Unmonitored);
        let ends = &t.segments;
        assert_eq!((ends.len(), t.records.len()), (4, 20), "{ends:?}");
        assert_eq!(t.reason, StopReason::MaxIterations);
        // Each end is at a redraw or the budget's end.
        for (k, e) in ends.iter().enumerate() {
            assert_eq!(e.iteration, 4 + 4 * (k + 1), "{ends:?}");
            assert!(e.co_l_min > 0.0 && e.csbp_mmhg.is_finite() && e.selection_loss.is_finite());
        }
        // A window of two segments: each end is compared with the one two before it.
        let settle = Settle { window: 8, ..SETTLE };
        let schedule = Schedule { settle, ..schedule };
        let t = train(&p, p.initial(), 0, &schedule, &mut Unmonitored);
        let ends = &t.segments;
        let agree: Vec<bool> = (1..=ends.len()).map(|n| settle.settled(&ends[..n])).collect();
        assert!(
            !agree[0] && !agree[1],
            "no end has one 8 iterations before it: {agree:?}"
        );
        for k in 2..ends.len() {
            assert_eq!(agree[k], ends[k].settled_since(&ends[k - 2], &settle));
        }
        match t.reason {
            StopReason::Settled => {
                assert_eq!(agree.iter().position(|&a| a), Some(agree.len() - 1), "{agree:?}");
                assert_eq!(t.records.last().unwrap().iteration, ends.last().unwrap().iteration);
            }
            _ => {
                // An end that agreed but whose field failed its checks is no stop point, nor
                // is the budget's last end.
                assert_eq!(t.records.len(), 20);
            }
        }
        let again = train(&p, p.initial(), 0, &schedule, &mut Unmonitored);
        assert_eq!(again.x, t.x, "deterministic");
        // The same answers at the same ends (their wall times aside).
        let answers = |t: &Trained| -> Vec<(usize, f64, f64, f64)> {
            t.segments
                .iter()
                .map(|e| (e.iteration, e.selection_loss, e.co_l_min, e.csbp_mmhg))
                .collect()
        };
        assert_eq!(answers(&again), answers(&t));
    }

    #[test]
    fn a_settled_answer_whose_field_fails_its_checks_trains_on() {
        let p = small(Weights::splat(1.0));
        let schedule = Schedule {
            ssbroyden: 16,
            stop_settled: true,
            ..SEGMENTED
        };
        // Every end agrees with the one a segment before it: only the field check can keep the
        // run going, and 20 iterations of a 16-point network solve no equations.
        let settle = Settle {
            co_relative: f64::INFINITY,
            csbp_mmhg: f64::INFINITY,
            lambda_relative: f64::INFINITY,
            window: 4,
        };
        let t = train(&p, p.initial(), 0, &Schedule { settle, ..schedule }, &mut Unmonitored);
        assert!(settle.settled(&t.segments[..2]), "{:?}", t.segments);
        assert!(!crate::check::field_passes(&p, &t.x));
        assert_eq!((t.reason, t.records.len()), (StopReason::MaxIterations, 20));
    }

    #[test]
    fn options_that_need_redraws_are_refused_by_name_without_them() {
        let s = Schedule {
            redraw_every: 0,
            cuff_decades: 3,
            stop_settled: false,
            ..Schedule::default()
        };
        let e = s.validate().unwrap_err().to_string();
        assert!(e.contains("cuff decades") && e.contains("redraw_every"), "{e}");
        let a = Schedule {
            redraw_every: 0,
            adaptive: true,
            stop_settled: false,
            ..Schedule::default()
        };
        let e = a.validate().unwrap_err().to_string();
        assert!(e.contains("adaptive collocation") && e.contains("redraw_every"), "{e}");
        let settling = Schedule {
            redraw_every: 0,
            stop_settled: true,
            ..Schedule::default()
        };
        let e = settling.validate().unwrap_err().to_string();
        assert!(e.contains("stop when settled") && e.contains("redraw_every"), "{e}");
        assert!(Schedule::default().validate().is_ok());
    }

    #[test]
    fn a_non_finite_loss_stops_with_the_best_point() {
        // Weights at the edge of f64: the weighted sum overflows to infinity.
        let p = small(Weights {
            momentum: 1e308,
            continuity: 1e308,
            mass: 1e308,
            pressure: 1e308,
            windkessel: 1e308,
            inlet: 1e308,
            cuff: 1e308,
        });
        let x0 = p.initial();
        let t = train(&p, x0.clone(), 0, &SHORT, &mut Unmonitored);
        assert_eq!(t.reason, StopReason::NonFinite);
        assert_eq!(t.x, x0);
    }
}
