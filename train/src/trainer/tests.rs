//! Tests of the training run: determinism, stop and resume, the projection, adaptive
//! designs, the settled stop, refused options, a non-finite loss and old schedules.

use super::*;
use crate::optim::StopReason;
use crate::problem::{Mode, Problem, Settings, Weights};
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
    assert_eq!(a.records[3].phase, Phase::Rprop);
    assert_eq!(a.records[4].phase, Phase::Ssbroyden);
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

#[test]
fn a_schedule_recorded_without_its_rule_reads_as_the_rule_it_ran_with() {
    let schedule = Schedule::default();
    assert_eq!(schedule.settle, SETTLE);
    let mut json = serde_json::to_value(schedule).unwrap();
    json.as_object_mut().unwrap().remove("settle");
    let old: Schedule = serde_json::from_value(json).unwrap();
    assert_eq!(old.settle, crate::settle::SETTLE_STRICT);
    assert_ne!(old, schedule, "records of the two rules are not mixed");
}

/// Three trainings on three threads sharing one batcher (two patients, two modes, segmented
/// with projections) end where each ends alone, to the bit, and their evaluations were
/// batched.
#[test]
fn trainings_sharing_a_batcher_end_where_each_ends_alone() {
    let older = Patient {
        id: "older".into(),
        age_years: 67.0,
        cuff_sbp_mmhg: 152.0,
        cuff_dbp_mmhg: 78.0,
        ..Patient::default_patient()
    };
    let settings = small(Weights::splat(1.0)).settings;
    let problems: Vec<Problem> = [
        (Patient::default_patient(), Mode::Validation),
        (older.clone(), Mode::Validation),
        (older, Mode::Clinical),
    ]
    .into_iter()
    .map(|(patient, mode)| Problem::for_patient(&patient, mode, settings).unwrap().0)
    .collect();
    let alone: Vec<Trained> = problems
        .iter()
        .map(|p| train(p, p.initial(), 0, &SEGMENTED, &mut Unmonitored))
        .collect();
    let evaluator = Evaluator::together();
    let together: Vec<Trained> = std::thread::scope(|scope| {
        let runs: Vec<_> = problems
            .iter()
            .map(|p| {
                let evaluator = &evaluator;
                scope.spawn(move || train_with(p, p.initial(), 0, &SEGMENTED, &mut Unmonitored, evaluator))
            })
            .collect();
        runs.into_iter().map(|r| r.join().unwrap()).collect()
    });
    for (a, t) in alone.iter().zip(&together) {
        assert_eq!(a.x, t.x);
        assert_eq!(a.loss.to_bits(), t.loss.to_bits());
        assert_eq!(a.evaluations, t.evaluations);
    }
    let counts = evaluator.counts().unwrap();
    let evaluations: usize = together.iter().map(|t| t.evaluations).sum();
    // The batcher saw every training evaluation (the selection's are made directly).
    assert_eq!(counts.evaluations, evaluations);
    assert!(counts.largest >= 2, "no two evaluations shared a batch: {counts:?}");
}
