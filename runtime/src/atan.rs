//! Elementwise arctangent as a candle custom op: candle 0.11 has no atan, and the tube law
//! needs it. Written by hand because no crate provides it for candle tensors.

use candle_core::{CpuStorage, CustomOp1, Layout, Result, Shape};

/// atan(x), f32 and f64, forward only.
pub struct Atan;

/// Maps a contiguous input (callers pass `.contiguous()` tensors).
fn map<T: Copy>(data: &[T], layout: &Layout, f: impl Fn(T) -> T) -> Result<Vec<T>> {
    match layout.contiguous_offsets() {
        Some((start, end)) => Ok(data[start..end].iter().map(|&v| f(v)).collect()),
        None => candle_core::bail!("atan: the input must be contiguous"),
    }
}

impl CustomOp1 for Atan {
    fn name(&self) -> &'static str {
        "atan"
    }

    fn cpu_fwd(&self, storage: &CpuStorage, layout: &Layout) -> Result<(CpuStorage, Shape)> {
        let out = match storage {
            // The `libm` crate's, in f64 (rounded once for f32): the platforms' own atan differ
            // by an ulp (glibc against wasi-libc), one implementation gives the same bits.
            CpuStorage::F64(d) => CpuStorage::F64(map(d, layout, libm::atan)?),
            CpuStorage::F32(d) => CpuStorage::F32(map(d, layout, |v| libm::atan(f64::from(v)) as f32)?),
            _ => candle_core::bail!("atan: only f32 and f64 are supported"),
        };
        Ok((out, layout.shape().clone()))
    }
}
