//! # hemopinn-report
//!
//! The figures of hemopinn (PNG, drawn by hemopinn-plot): a PINN run's convergence and
//! waveforms ([`convergence_png`], [`waveforms_png`]), a validation study's agreement with
//! the truth ([`study_figures`]), and a forward solve's pressure and flow and an input
//! impedance ([`pressure_flow_png`], [`impedance_png`]). The training crate computes; this
//! crate draws what it computed.

mod forward;
mod run;
mod study;

pub use forward::{impedance_png, pressure_flow_png};
pub use run::{convergence_png, waveforms_png};
pub use study::study_figures;
