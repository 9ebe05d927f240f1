//! # hemopinn-train
//!
//! The training core of hemopinn: the network on burn with forward-mode space/time tangents
//! ([`network`]), the 1-D model's residuals ([`physics`]) and the boundary and data terms
//! ([`boundary`]) as tensor ops, and the optimisers of
//! `../shared/optimizers.md` ([`optim`]), acting on one flat f64 parameter vector. The loss
//! assembly, physics parameters and `hemopinn invert` are next.

pub mod boundary;
pub mod network;
pub mod optim;
pub mod physics;
