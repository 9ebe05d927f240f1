//! The f32 layer with AVX2 and FMA intrinsics: the accumulators of 4 outputs x 16 points stay in
//! 8 registers across the whole sum over the inputs (the portable kernel keeps them in L1 and
//! loads and stores one per multiply-add: the compiler does not vectorise register-sized
//! blocks, `BENCHMARKS.md`, "Candle runtime"). The tanh is `tanh.rs`'s rational function on
//! 8 lanes.

use std::arch::x86_64::{
    __m256, _mm256_div_ps, _mm256_fmadd_ps, _mm256_loadu_ps, _mm256_max_ps, _mm256_min_ps, _mm256_mul_ps,
    _mm256_set1_ps, _mm256_storeu_ps,
};

use super::{Dense, LANES, OUTPUTS};
use crate::tanh::{ALPHA, BETA, CLAMP};

/// Points per register block: two registers of 8 f32.
const STEP: usize = 16;
const _: () = assert!(LANES.is_multiple_of(STEP) && OUTPUTS == 4);

/// tanh on 8 lanes (the f32 rational function of `tanh.rs`, with fused multiply-adds).
#[target_feature(enable = "avx2,fma")]
fn tanh8(x: __m256) -> __m256 {
    let x = _mm256_min_ps(_mm256_max_ps(x, _mm256_set1_ps(-CLAMP)), _mm256_set1_ps(CLAMP));
    let x2 = _mm256_mul_ps(x, x);
    let mut p = _mm256_set1_ps(ALPHA[6]);
    for &c in ALPHA[..6].iter().rev() {
        p = _mm256_fmadd_ps(p, x2, _mm256_set1_ps(c));
    }
    let mut q = _mm256_set1_ps(BETA[3]);
    for &c in BETA[..3].iter().rev() {
        q = _mm256_fmadd_ps(q, x2, _mm256_set1_ps(c));
    }
    _mm256_div_ps(_mm256_mul_ps(p, x), q)
}

/// One layer on a block: `out[j][p] = act(b[j] + sum_k w[k][j] in[k][p])`, tanh unless `last`.
#[target_feature(enable = "avx2,fma")]
pub(super) fn layer(d: &Dense<f32>, input: &[[f32; LANES]], out: &mut [[f32; LANES]], last: bool) {
    let input = &input[..d.inputs];
    for ((wg, bg), og) in
        d.w.chunks_exact(d.inputs * OUTPUTS)
            .zip(d.b.chunks_exact(OUTPUTS))
            .zip(out[..d.outputs].chunks_exact_mut(OUTPUTS))
    {
        for p in (0..LANES).step_by(STEP) {
            let b = [0, 1, 2, 3].map(|o| _mm256_set1_ps(bg[o]));
            let mut acc = [[b[0]; 2], [b[1]; 2], [b[2]; 2], [b[3]; 2]];
            for (x, w) in input.iter().zip(wg.chunks_exact(OUTPUTS)) {
                let x = &x[p..p + STEP];
                // SAFETY: `x` holds 16 f32, read as two unaligned 8-lane loads.
                let (x0, x1) = unsafe { (_mm256_loadu_ps(x.as_ptr()), _mm256_loadu_ps(x.as_ptr().add(8))) };
                for (a, &w) in acc.iter_mut().zip(w) {
                    let w = _mm256_set1_ps(w);
                    a[0] = _mm256_fmadd_ps(w, x0, a[0]);
                    a[1] = _mm256_fmadd_ps(w, x1, a[1]);
                }
            }
            for (o, a) in og.iter_mut().zip(acc) {
                let o = &mut o[p..p + STEP];
                let (y0, y1) = if last { (a[0], a[1]) } else { (tanh8(a[0]), tanh8(a[1])) };
                // SAFETY: `o` holds 16 f32, written as two unaligned 8-lane stores.
                unsafe {
                    _mm256_storeu_ps(o.as_mut_ptr(), y0);
                    _mm256_storeu_ps(o.as_mut_ptr().add(8), y1);
                }
            }
        }
    }
}
