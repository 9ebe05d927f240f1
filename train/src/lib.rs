//! # hemopinn-train
//!
//! The training core of hemopinn: the network on burn with forward-mode space/time tangents
//! ([`network`]), the 1-D model's residuals ([`physics`]) and the boundary and data terms
//! ([`boundary`]) as tensor ops, and the optimisers of
//! `../shared/optimizers.md` ([`optim`]), acting on one flat f64 parameter vector.
//! [`problem`] assembles one patient's loss (collocation design, scales, learnable lambdas);
//! [`trainer`] runs the Rprop + SSBroyden2 schedule on it; [`compare`] checks the result against
//! the forward 1-D solver; [`classical`] is the inverse baseline by repeated forward solves.

pub mod boundary;
pub mod check;
pub mod classical;
pub mod compare;
pub mod network;
pub mod optim;
pub mod physics;
pub mod problem;
pub mod trainer;
