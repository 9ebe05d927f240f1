//! A vectorisable f32 tanh as a candle custom op: candle's CPU tanh calls the scalar libm
//! function per element (~80% of an evaluation, `docs/stack.md`). Here tanh(x) = x P(x^2) /
//! Q(x^2), a [13/6] odd rational minimax approximation on |x| <= 7.905 (beyond which tanh is
//! +-1 in f32), written as straight-line arithmetic that the compiler turns into SIMD (plain
//! multiply-adds: `mul_add` without the FMA target feature is a slow libm call). Max
//! error measured against f64 tanh: see the unit test (a few f32 ulps). f64 keeps candle's
//! exact tanh (the 1e-12 parity needs it).

use candle_core::{CpuStorage, CustomOp1, Layout, Result, Shape};

/// Fast tanh for f32 tensors (f64 falls back to the exact function).
pub struct FastTanh;

const CLAMP: f32 = 7.905_311;
const ALPHA: [f32; 7] = [
    4.893_524_6e-3,
    6.372_619_3e-4,
    1.485_722_4e-5,
    5.122_297e-8,
    -8.604_672e-11,
    2.000_188e-13,
    -2.760_768_5e-16,
];
const BETA: [f32; 4] = [4.893_525e-3, 2.268_434_6e-3, 1.185_347e-4, 1.198_258_4e-6];

/// tanh(x) for one f32, branch-free.
#[inline(always)]
pub fn tanh_f32(x: f32) -> f32 {
    let x = x.clamp(-CLAMP, CLAMP);
    let x2 = x * x;
    let p = ALPHA[6] * x2 + ALPHA[5];
    let p = p * x2 + ALPHA[4];
    let p = p * x2 + ALPHA[3];
    let p = p * x2 + ALPHA[2];
    let p = p * x2 + ALPHA[1];
    let p = (p * x2 + ALPHA[0]) * x;
    let q = BETA[3] * x2 + BETA[2];
    let q = q * x2 + BETA[1];
    let q = q * x2 + BETA[0];
    p / q
}

impl CustomOp1 for FastTanh {
    fn name(&self) -> &'static str {
        "fast-tanh"
    }

    fn cpu_fwd(&self, storage: &CpuStorage, layout: &Layout) -> Result<(CpuStorage, Shape)> {
        let Some((start, end)) = layout.contiguous_offsets() else {
            candle_core::bail!("fast-tanh: the input must be contiguous");
        };
        let out = match storage {
            CpuStorage::F32(d) => CpuStorage::F32(d[start..end].iter().map(|&v| tanh_f32(v)).collect()),
            CpuStorage::F64(d) => CpuStorage::F64(d[start..end].iter().map(|&v| v.tanh()).collect()),
            _ => candle_core::bail!("fast-tanh: only f32 and f64 are supported"),
        };
        Ok((out, layout.shape().clone()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_tanh_is_within_a_few_ulps() {
        let mut worst: f64 = 0.0;
        for k in -200_000..=200_000 {
            let x = k as f32 * 1e-4;
            let want = (x as f64).tanh();
            let got = tanh_f32(x) as f64;
            worst = worst.max((got - want).abs() / want.abs().max(1e-30));
        }
        assert!(worst < 1e-6, "worst relative error {worst:e}");
        assert!((tanh_f32(50.0) - 1.0).abs() <= 2e-7 && (tanh_f32(-1e30) + 1.0).abs() <= 2e-7);
        assert_eq!(tanh_f32(0.0), 0.0);
    }
}
