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
//! the redraw ([`Problem::adaptive_variant`](crate::problem::Problem::adaptive_variant)); a run resumed inside a segment draws that
//! segment's design again from the resumed iterate.
//!
//! Resuming from a checkpoint restarts the current optimiser's internal state (Rprop step
//! sizes, SSBroyden2's inverse Hessian = I): the parameters and the iteration count carry
//! over, the curvature model does not (a 2.8k x 2.8k matrix per checkpoint is 63 MB).

mod batcher;
mod objective;
mod record;
mod run;
mod schedule;
#[cfg(test)]
mod tests;

pub use crate::settle::{SETTLE, SegmentEnd, Settle};
pub use batcher::{BatchCounts, Batcher, Evaluator, Member};
pub use record::{Monitor, Phase, Record, Unmonitored};
pub use run::{SELECTION_DENSITY, Trained, train, train_with};
pub use schedule::{DEFAULT_ADAPTIVE, DEFAULT_CUFF_DECADES, DEFAULT_REDRAW_EVERY, Schedule, XAVIER_RPROP};
