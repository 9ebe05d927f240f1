//! # hemopinn-train
//!
//! The training core of hemopinn. This first part holds the optimisers of
//! `../shared/optimizers.md`, acting on one flat f64 parameter vector through the
//! [`optim::Objective`] trait: Rprop (warm-up), SSBroyden2 (main), L-BFGS and Adam.

pub mod optim;
