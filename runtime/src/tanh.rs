//! Vectorisable tanh in f32 and f64 for the fused network (`mlp.rs`): the libm function is
//! scalar, one call per element (~80% of an evaluation with candle's own tanh,
//! `docs/stack.md`). Both are straight-line, branch-free arithmetic that the compiler turns into
//! SIMD (plain multiply-adds: `mul_add` without the FMA target feature is a slow library call).
//! Written by hand because no crate offers a SIMD tanh for plain slices on stable Rust.
//!
//! - f32: tanh(x) = x P(x^2) / Q(x^2), a [13/6] odd rational minimax approximation on
//!   |x| <= 7.905 (beyond which tanh is +-1 in f32); a few f32 ulps (unit test).
//! - f64: below |x| = 0.25 the odd Taylor series to x^21 (truncation below 1e-17 relative);
//!   above, 1 - 2 / (e^{2|x|} + 1) with e^y by range reduction (y = k ln 2 + r, |r| <= ln 2 / 2,
//!   2^k from the exponent bits) and the Taylor polynomial of e^r to r^13. Within 1e-15 of
//!   libm's tanh (measured 6.6e-16, unit test), which keeps the runtime's 1e-12 parity in f64.

pub(crate) const CLAMP: f32 = 7.905_311;
pub(crate) const ALPHA: [f32; 7] = [
    4.893_524_6e-3,
    6.372_619_3e-4,
    1.485_722_4e-5,
    5.122_297e-8,
    -8.604_672e-11,
    2.000_188e-13,
    -2.760_768_5e-16,
];
pub(crate) const BETA: [f32; 4] = [4.893_525e-3, 2.268_434_6e-3, 1.185_347e-4, 1.198_258_4e-6];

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

/// [`tanh_f32`] with fused multiply-adds in the polynomials, as the AVX2 kernel's 8-lane tanh
/// (`mlp/avx2.rs`): the same bits where the CPU fuses natively (ARM64).
#[inline(always)]
pub fn tanh_f32_fused(x: f32) -> f32 {
    let x = x.clamp(-CLAMP, CLAMP);
    let x2 = x * x;
    let p = ALPHA[..6].iter().rev().fold(ALPHA[6], |p, &c| p.mul_add(x2, c));
    let q = BETA[..3].iter().rev().fold(BETA[3], |q, &c| q.mul_add(x2, c));
    p * x / q
}

/// Odd Taylor coefficients of tanh: x, x^3, ..., x^21 (2^2n (2^2n - 1) B_2n / (2n)!).
const SERIES: [f64; 11] = [
    1.0,
    -0.333_333_333_333_333_3,
    0.133_333_333_333_333_33,
    -0.053_968_253_968_253_97,
    0.021_869_488_536_155_203,
    -0.008_863_235_529_902_197,
    0.003_592_128_036_572_481,
    -0.001_455_834_387_051_318_3,
    0.000_590_027_440_945_586,
    -0.000_239_129_114_243_552_48,
    9.691_537_956_929_451e-5,
];
/// Where the series gives way to the exponential form.
const SERIES_BELOW: f64 = 0.25;
/// |x| beyond which tanh(x) rounds to +-1 in f64 (and e^{2|x|} stays far from overflow).
const CLAMP64: f64 = 19.1;
/// 1 / k!, k = 0..=13: the Taylor polynomial of e^r on |r| <= ln 2 / 2.
const EXP: [f64; 14] = [
    1.0,
    1.0,
    0.5,
    0.166_666_666_666_666_66,
    0.041_666_666_666_666_664,
    0.008_333_333_333_333_333,
    0.001_388_888_888_888_889,
    0.000_198_412_698_412_698_4,
    2.480_158_730_158_73e-5,
    2.755_731_922_398_589_3e-6,
    2.755_731_922_398_589e-7,
    2.505_210_838_544_172e-8,
    2.087_675_698_786_81e-9,
    1.605_904_383_682_161_3e-10,
];
/// ln 2 in two parts (fdlibm's split): k ln2_hi is exact for the k used here.
const LN2_HI: f64 = 0.693_147_180_369_123_8;
const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
/// 1.5 x 2^52: adding it rounds to an integer held in the low mantissa bits.
const ROUNDER: f64 = 6_755_399_441_055_744.0;

/// e^y for 0 <= y <= 2 CLAMP64, branch-free.
#[inline(always)]
fn exp_f64(y: f64) -> f64 {
    let shifted = y * std::f64::consts::LOG2_E + ROUNDER;
    let k = shifted - ROUNDER;
    // The integer k, from the mantissa bits the addition left it in.
    let ki = (shifted.to_bits() as i64).wrapping_sub(ROUNDER.to_bits() as i64);
    let r = (y - k * LN2_HI) - k * LN2_LO;
    let mut p = EXP[13];
    for &c in EXP[..13].iter().rev() {
        p = p * r + c;
    }
    p * f64::from_bits(((ki + 1023) as u64) << 52)
}

/// tanh(x) for one f64, branch-free.
#[inline(always)]
pub fn tanh_f64(x: f64) -> f64 {
    let a = x.abs().min(CLAMP64);
    let x2 = x * x;
    let mut s = SERIES[10];
    for &c in SERIES[..10].iter().rev() {
        s = s * x2 + c;
    }
    let series = s * x;
    let big = (1.0 - 2.0 / (exp_f64(2.0 * a) + 1.0)).copysign(x);
    if a < SERIES_BELOW { series } else { big }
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
            for got in [tanh_f32(x), tanh_f32_fused(x)] {
                worst = worst.max((got as f64 - want).abs() / want.abs().max(1e-30));
            }
        }
        assert!(worst < 1e-6, "worst relative error {worst:e}");
        assert!((tanh_f32(50.0) - 1.0).abs() <= 2e-7 && (tanh_f32(-1e30) + 1.0).abs() <= 2e-7);
        assert_eq!(tanh_f32(0.0), 0.0);
        assert_eq!(tanh_f32_fused(0.0), 0.0);
    }

    #[test]
    fn the_f64_tanh_is_within_1e_15_of_libm() {
        let mut worst: f64 = 0.0;
        for k in -400_000..=400_000 {
            let x = k as f64 * 6e-5 + 1e-7;
            let want = x.tanh();
            worst = worst.max((tanh_f64(x) - want).abs() / want.abs());
        }
        for &x in &[1e-300, 1e-12, 0.249_999_999, 0.25, 19.0, 19.2, 40.0, 1e300] {
            let (got, want) = (tanh_f64(x), f64::tanh(x));
            worst = worst.max((got - want).abs() / want.abs());
            assert_eq!(tanh_f64(-x), -got, "odd at {x}");
        }
        assert!(worst < 1e-15, "worst relative error {worst:e}");
        assert_eq!(tanh_f64(0.0), 0.0);
    }
}
