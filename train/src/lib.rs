//! # hemopinn-train
//!
//! The training core of hemopinn and its inversion pipeline.
//!
//! - The PINN: the network on burn with forward-mode space/time tangents ([`network`]), the
//!   1-D model's residuals ([`physics`]) and the boundary and data terms ([`boundary`]) as
//!   tensor ops; [`problem`] assembles one patient's loss (collocation design, scales,
//!   learnable multipliers, named loss [`problem::Terms`]).
//! - Optimisation: the optimisers of `docs/optimisers.md` ([`optim`], from hemopinn-inverse) on
//!   one flat f64 parameter vector; [`trainer`] runs the Rprop + SSBroyden2 schedule with a
//!   [`trainer::Monitor`].
//! - The pipeline: [`inversion::invert`] inverts one patient as a [`inversion::Plan`] says
//!   (the PINN with the a posteriori [`check`] and the refine-on-failed-check rule, or the
//!   [`classical`] baseline by repeated forward solves, from hemopinn-inverse with the
//!   [`posterior`]; either on a self-consistent tree when asked) into a sink: [`run_dir`]'s
//!   run folder (checkpoint, typed summary, history, waveforms, the frozen model) or memory.
//!   [`study`] is the in-silico validation study of a cohort. [`compare`] checks a network
//!   against the forward 1-D solver; [`solver_settings`] holds the settings of every forward
//!   solve the inverse methods make.
//!
//! Errors are [`TrainError`]s, which name the item that is wrong.

pub mod boundary;
pub mod check;
pub mod compare;
mod error;
pub mod inversion;
pub mod network;
pub mod physics;
pub mod pretrained;
pub mod problem;
pub mod run_dir;
pub mod study;
pub mod trainer;

pub use error::{RunState, TrainError};
// The burn-free inverse (hemopinn-inverse) under the names the pipeline has always used.
pub use hemopinn_inverse::{classical, optim, posterior, settle, solver_settings};
