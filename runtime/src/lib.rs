//! # hemopinn-runtime
//!
//! Evaluates exported hemopinn models (`model.safetensors`, schema in `export/SCHEMA.md`) on
//! the CPU with candle, in f32 or f64: u, P, A, Q at any batch of (vessel, x, t)
//! ([`model::Model`]), waveforms at a site, space-time fields and the clinical summary
//! ([`clinical`]). No burn, no training code.

pub mod atan;
pub mod clinical;
pub mod model;
pub mod tanh;

pub use model::{Fields, Model, Precision};

/// Errors of loading and evaluation.
#[derive(Debug, thiserror::Error)]
pub enum RuntimeError {
    /// The file cannot be read.
    #[error("{0}")]
    Io(String),
    /// Not a valid model file (format, version, tensor missing or of the wrong shape).
    #[error("not a valid hemopinn model: {0}")]
    Schema(String),
    /// Invalid values (NaN/Inf weights, non-positive tables).
    #[error("invalid model: {0}")]
    Invalid(String),
    /// An evaluation input is out of range.
    #[error("{0}")]
    Input(String),
    /// The safetensors container is corrupt or truncated.
    #[error("not a valid safetensors file: {0}")]
    Safetensors(#[from] safetensors::SafeTensorError),
    /// candle failed.
    #[error("candle: {0}")]
    Candle(#[from] candle_core::Error),
}
