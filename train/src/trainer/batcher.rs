//! Trainings that share their loss evaluations ([`Batcher`]): each training runs on its own
//! thread as it would alone and hands every loss evaluation to the batcher, which evaluates
//! the requests of all its trainings at once ([`Problem::evaluate_together`], one batched
//! graph) and hands each its own result back.
//!
//! A batch goes as soon as every training that has joined is waiting on one, or when the
//! oldest request has waited as long as the last batch took to evaluate, counted from its
//! arrival or from the end of the batch it arrived during (a training busy with a forward
//! solve of its own does not hold the others up for longer). The thread whose
//! request completes the batch, or whose wait runs out, evaluates it; the others sleep. Which
//! requests share a batch depends on timing, not on the results: on the CPU backend each
//! problem's evaluation together with others is its evaluation alone, to the bit, so a
//! training's result does not depend on the batch it ran in.

use std::collections::HashMap;
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use crate::problem::{Evaluation, Problem};

/// The shortest time a request waits for others before its batch goes.
const MIN_WINDOW: Duration = Duration::from_millis(1);

/// Where a training's loss and gradient are evaluated.
#[derive(Clone, Default)]
pub enum Evaluator {
    /// On its own ([`Problem::evaluate`]).
    #[default]
    Alone,
    /// Together with the other trainings of a [`Batcher`].
    Together(Arc<Batcher>),
}

impl Evaluator {
    /// A new batcher's evaluator.
    pub fn together() -> Self {
        Self::Together(Arc::new(Batcher::default()))
    }

    /// The batcher's counts so far (none for [`Evaluator::Alone`]).
    pub fn counts(&self) -> Option<BatchCounts> {
        match self {
            Self::Alone => None,
            Self::Together(b) => Some(b.lock().counts),
        }
    }
}

/// How the batcher's evaluations were grouped.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BatchCounts {
    /// Batches evaluated.
    pub batches: usize,
    /// Evaluations in them.
    pub evaluations: usize,
    /// The largest batch.
    pub largest: usize,
    /// Seconds spent evaluating batches.
    pub wall_s: f64,
}

impl BatchCounts {
    /// Evaluations per batch, mean.
    pub fn mean_batch(&self) -> f64 {
        self.evaluations as f64 / self.batches.max(1) as f64
    }
}

/// A request waiting for its batch.
struct Pending {
    ticket: u64,
    problem: Arc<Problem>,
    x: Vec<f64>,
}

#[derive(Default)]
struct State {
    /// Trainings that have joined and not yet left.
    members: usize,
    pending: Vec<Pending>,
    /// When the oldest pending request arrived.
    oldest: Option<Instant>,
    done: HashMap<u64, Evaluation>,
    next_ticket: u64,
    /// Whether a batch is being evaluated.
    running: bool,
    /// Whether a batch's evaluation panicked (its requests have no result).
    failed: bool,
    /// How long the last batch took.
    last: Duration,
    counts: BatchCounts,
}

/// The shared evaluations of a group of trainings.
#[derive(Default)]
pub struct Batcher {
    state: Mutex<State>,
    changed: Condvar,
}

impl Batcher {
    fn lock(&self) -> MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// Joins a training to the batcher: until the [`Member`] is dropped, batches wait for its
    /// requests.
    pub fn join(self: &Arc<Self>) -> Member {
        self.lock().members += 1;
        Member {
            batcher: Arc::clone(self),
        }
    }

    /// Evaluates `x` on `problem` in the next batch.
    fn evaluate(&self, problem: &Arc<Problem>, x: &[f64]) -> Evaluation {
        let mut s = self.lock();
        let ticket = s.next_ticket;
        s.next_ticket += 1;
        s.pending.push(Pending {
            ticket,
            problem: Arc::clone(problem),
            x: x.to_vec(),
        });
        s.oldest.get_or_insert_with(Instant::now);
        self.changed.notify_all();
        loop {
            if let Some(e) = s.done.remove(&ticket) {
                return e;
            }
            assert!(!s.failed, "a batched loss evaluation panicked on another thread");
            let window = s.last.max(MIN_WINDOW);
            let waited = s.oldest.map_or(Duration::ZERO, |t| t.elapsed());
            let full = s.pending.len() >= s.members;
            if !s.running && !s.pending.is_empty() && (full || waited >= window) {
                s = self.run_batch(s);
                continue;
            }
            s = if s.running || s.pending.is_empty() {
                self.changed.wait(s).unwrap_or_else(std::sync::PoisonError::into_inner)
            } else {
                self.changed
                    .wait_timeout(s, window - waited)
                    .unwrap_or_else(std::sync::PoisonError::into_inner)
                    .0
            };
        }
    }

    /// Takes every pending request, evaluates them together without the lock, and files the
    /// results.
    fn run_batch<'a>(&'a self, mut s: MutexGuard<'a, State>) -> MutexGuard<'a, State> {
        let batch = std::mem::take(&mut s.pending);
        s.oldest = None;
        s.running = true;
        drop(s);
        let start = Instant::now();
        let jobs: Vec<(&Problem, &[f64])> = batch.iter().map(|p| (p.problem.as_ref(), p.x.as_slice())).collect();
        let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| Problem::evaluate_together(&jobs)));
        let took = start.elapsed();
        let mut s = self.lock();
        s.running = false;
        match result {
            Ok(evaluations) => {
                let n = batch.len();
                s.done.extend(batch.iter().map(|p| p.ticket).zip(evaluations));
                s.last = took;
                // Requests that came in during this batch wait from now: the trainings that
                // get their results back now are about to ask again, and should share the
                // next batch rather than follow it.
                if !s.pending.is_empty() {
                    s.oldest = Some(Instant::now());
                }
                let c = &mut s.counts;
                c.batches += 1;
                c.evaluations += n;
                c.largest = c.largest.max(n);
                c.wall_s += took.as_secs_f64();
                self.changed.notify_all();
                s
            }
            Err(panic) => {
                s.failed = true;
                self.changed.notify_all();
                drop(s);
                std::panic::resume_unwind(panic)
            }
        }
    }
}

/// A training's place in a [`Batcher`]; leaving (drop) lets batches go without it.
pub struct Member {
    batcher: Arc<Batcher>,
}

impl Member {
    /// The loss, terms and gradient of `problem` at `x`, evaluated in a batch.
    pub fn evaluate(&self, problem: &Arc<Problem>, x: &[f64]) -> Evaluation {
        self.batcher.evaluate(problem, x)
    }
}

impl Drop for Member {
    fn drop(&mut self) {
        self.batcher.lock().members -= 1;
        self.batcher.changed.notify_all();
    }
}
