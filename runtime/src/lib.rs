//! # hemopinn-runtime
//!
//! Evaluates exported hemopinn models (`model.safetensors`, schema in `export/SCHEMA.md`, read
//! by `hemopinn_export::weights`) on the CPU with candle, in f32 or f64: u, P, A, Q at any
//! batch of (vessel, x, t) ([`model::Model`]), waveforms at a site, space-time fields and the
//! clinical summary ([`clinical`]). No burn, no training code, no ONNX writer.

pub mod atan;
pub mod clinical;
mod error;
mod forward;
mod mlp;
pub mod model;
mod precision;
pub mod table;
pub mod tanh;

pub use error::RuntimeError;
pub use mlp::KERNEL_VARIABLE;
pub use model::{Fields, Model};
pub use precision::Precision;
