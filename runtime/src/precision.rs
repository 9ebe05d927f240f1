//! The precision a frozen model is evaluated in.

use candle_core::DType;

/// Evaluation precision.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Precision {
    /// float32 (weights rounded once at load).
    F32,
    /// float64 (the file's own precision).
    F64,
}

impl Precision {
    pub(crate) fn dtype(self) -> DType {
        match self {
            Self::F32 => DType::F32,
            Self::F64 => DType::F64,
        }
    }
}
