//! # hemopinn-inverse
//!
//! The inverse problem of hemopinn without a tensor library: what the PINN's pipeline and the
//! classical method share, on a [`Case`] (the patient-scaled tree, the mode, the cuff reading,
//! the radial beat and the prior).
//!
//! - [`classical`]: the classical inverse by repeated forward solves (Brent on lambda_u in
//!   validation mode, the posterior mode by Gauss-Newton in clinical mode).
//! - [`posterior`]: the prior, the data's error model with its model-form terms, the posterior
//!   mode and its Laplace intervals (`docs/posterior.md`).
//! - [`settle`]: the rule that says when a sequence of answers has settled.
//! - [`optim`]: the optimisers of `docs/optimisers.md` on one flat f64 parameter vector.
//! - [`solver_settings`]: the settings of every forward solve the inverse methods make.
//! - [`Mode`], [`lambdas`] (the multipliers and their bounds) and [`clinical`] (what an answer
//!   says of the patient).
//!
//! Errors are [`InverseError`]s, which name the item that is wrong.

pub mod case;
pub mod classical;
pub mod clinical;
mod error;
pub mod lambdas;
pub mod mode;
pub mod optim;
pub mod posterior;
pub mod settle;
pub mod solver_settings;

pub use case::Case;
pub use error::InverseError;
pub use mode::Mode;
