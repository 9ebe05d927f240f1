//! The network's dense layers as one candle custom op over an evaluation chunk: every layer's
//! matmul, bias and tanh fused, block by block of points, so that a block's activations stay
//! in L1 and no intermediate tensor is allocated.
//!
//! Written by hand because candle's matmul (the `gemm` crate) is tuned for large matrices: for
//! 28-wide layers its packing and the separate bias, contiguous and tanh passes (a tensor
//! each) cost more than the arithmetic (`BENCHMARKS.md`, "Candle runtime"). Layout: a block of
//! [`LANES`] points is held feature-major (`act[k][p]`), so the inner loops run over the points
//! and the compiler vectorises them (the f64 tanh too: `tanh.rs`); [`OUTPUTS`] outputs are
//! accumulated at once, sharing each load of the inputs. With AVX2 and FMA (detected at run
//! time, no `-C target-cpu` needed) the same code is compiled a second time with fused
//! multiply-adds, and f32 layers use the intrinsics kernel of `mlp/avx2.rs`, whose
//! accumulators stay in registers. ARM64 runs the fused code (its multiply-adds are native),
//! in the same order: its fields are the same bits as x86-64's (`docs/edge.md`).

use candle_core::{CpuStorage, CustomOp1, Layout, Result, Shape};

use crate::precision::Precision;
use crate::tanh::{tanh_f32, tanh_f32_fused, tanh_f64};

#[cfg(target_arch = "x86_64")]
mod avx2;

/// Points per block. Measured with the portable kernel (`cargo bench --bench eval`, 206,848
/// points): 8 points with register-sized accumulators did not vectorise (332 ms in f32); 64
/// gave 197 ms (f64) and 81 ms (f32); 256 gives 166 and 70 (41 in f32 with `mlp/avx2.rs`).
const LANES: usize = 256;
/// Outputs accumulated at once.
const OUTPUTS: usize = 4;

/// One dense layer `y = x W + b` laid out for the kernel: the outputs padded with zero
/// columns to a multiple of [`OUTPUTS`] (a padded output is tanh(0) = 0, and the next layer's
/// rows for it are zero), and W stored group by group, `w[g][k][o]` = W[k][g OUTPUTS + o], so
/// that the inner loop reads one contiguous run of weights without bounds checks.
#[derive(Debug, Clone)]
struct Dense<T> {
    /// Inputs (the previous layer's padded outputs).
    inputs: usize,
    /// Outputs, padded.
    outputs: usize,
    w: Vec<T>,
    b: Vec<T>,
}

impl<T: Copy + Default> Dense<T> {
    /// The layer of W (row-major [inputs][outputs]) and b, each value converted by `cast`, its
    /// inputs padded to `padded_inputs`.
    fn new(inputs: usize, outputs: usize, w: &[f64], b: &[f64], padded_inputs: usize, cast: fn(f64) -> T) -> Self {
        let padded = outputs.div_ceil(OUTPUTS) * OUTPUTS;
        let mut grouped = vec![T::default(); padded_inputs * padded];
        for g in 0..padded / OUTPUTS {
            for k in 0..inputs {
                for o in 0..OUTPUTS {
                    let j = g * OUTPUTS + o;
                    if j < outputs {
                        grouped[(g * padded_inputs + k) * OUTPUTS + o] = cast(w[k * outputs + j]);
                    }
                }
            }
        }
        let mut bias: Vec<T> = b.iter().map(|&v| cast(v)).collect();
        bias.resize(padded, T::default());
        Self {
            inputs: padded_inputs,
            outputs: padded,
            w: grouped,
            b: bias,
        }
    }
}

/// The layers in one precision.
#[derive(Debug, Clone)]
enum Layers {
    F32(Vec<Dense<f32>>),
    F64(Vec<Dense<f64>>),
}

/// The network (tanh after every layer but the last) as a forward-only custom op from the
/// input features (n x inputs, contiguous) to the outputs (n x outputs).
#[derive(Debug, Clone)]
pub struct Mlp {
    layers: Layers,
    inputs: usize,
    outputs: usize,
}

impl Mlp {
    /// The network of `layers` (inputs, outputs, W row-major [inputs][outputs], b), kept in
    /// f64 or rounded once to f32.
    pub fn new(layers: &[(usize, usize, Vec<f64>, Vec<f64>)], precision: Precision) -> Self {
        fn build<T: Copy + Default>(
            layers: &[(usize, usize, Vec<f64>, Vec<f64>)],
            cast: fn(f64) -> T,
        ) -> Vec<Dense<T>> {
            let mut padded_inputs = layers[0].0;
            layers
                .iter()
                .map(|(i, o, w, b)| {
                    let d = Dense::new(*i, *o, w, b, padded_inputs, cast);
                    padded_inputs = d.outputs;
                    d
                })
                .collect()
        }
        let layers_of = match precision {
            Precision::F32 => Layers::F32(build(layers, |v| v as f32)),
            Precision::F64 => Layers::F64(build(layers, |v| v)),
        };
        Self {
            layers: layers_of,
            inputs: layers[0].0,
            outputs: layers[layers.len() - 1].1,
        }
    }
}

/// The arithmetic the kernel needs of f32 and f64.
trait Lane: Copy + Default + std::ops::Mul<Output = Self> + std::ops::Add<Output = Self> {
    fn fused(self, a: Self, b: Self) -> Self;
    fn activation(self) -> Self;
    /// The activation of the fused kernel.
    fn activation_fused(self) -> Self;
    /// One layer on a block (the portable kernel unless a type has a faster one).
    #[inline(always)]
    fn layer<const FMA: bool>(d: &Dense<Self>, input: &[[Self; LANES]], out: &mut [[Self; LANES]], last: bool) {
        layer::<Self, FMA>(d, input, out, last)
    }
}

impl Lane for f32 {
    #[inline(always)]
    fn fused(self, a: Self, b: Self) -> Self {
        self.mul_add(a, b)
    }
    #[inline(always)]
    fn activation(self) -> Self {
        tanh_f32(self)
    }
    #[inline(always)]
    fn activation_fused(self) -> Self {
        tanh_f32_fused(self)
    }
    #[inline(always)]
    fn layer<const FMA: bool>(d: &Dense<Self>, input: &[[Self; LANES]], out: &mut [[Self; LANES]], last: bool) {
        #[cfg(target_arch = "x86_64")]
        if FMA && native_fma() {
            // SAFETY: AVX2 and FMA were detected on this CPU (`native_fma`).
            return unsafe { avx2::layer(d, input, out, last) };
        }
        layer::<Self, FMA>(d, input, out, last)
    }
}

impl Lane for f64 {
    #[inline(always)]
    fn fused(self, a: Self, b: Self) -> Self {
        self.mul_add(a, b)
    }
    #[inline(always)]
    fn activation(self) -> Self {
        tanh_f64(self)
    }
    /// The f64 tanh is the same in both kernels (the AVX2 kernel compiles it unfused).
    #[inline(always)]
    fn activation_fused(self) -> Self {
        tanh_f64(self)
    }
}

/// `w * x + acc`, fused when `FMA` (only where the CPU has it: without the target feature
/// `mul_add` is a slow library call).
#[inline(always)]
fn madd<T: Lane, const FMA: bool>(w: T, x: T, acc: T) -> T {
    if FMA { w.fused(x, acc) } else { w * x + acc }
}

/// One layer on a block: `out[j][p] = act(b[j] + sum_k w[k][j] in[k][p])`, tanh unless `last`.
#[inline(always)]
fn layer<T: Lane, const FMA: bool>(d: &Dense<T>, input: &[[T; LANES]], out: &mut [[T; LANES]], last: bool) {
    let input = &input[..d.inputs];
    for ((wg, bg), og) in
        d.w.chunks_exact(d.inputs * OUTPUTS)
            .zip(d.b.chunks_exact(OUTPUTS))
            .zip(out[..d.outputs].chunks_exact_mut(OUTPUTS))
    {
        let mut acc = [[T::default(); LANES]; OUTPUTS];
        for (a, &b) in acc.iter_mut().zip(bg) {
            *a = [b; LANES];
        }
        for (x, w) in input.iter().zip(wg.chunks_exact(OUTPUTS)) {
            for (a, &w) in acc.iter_mut().zip(w) {
                for (a, &x) in a.iter_mut().zip(x) {
                    *a = madd::<T, FMA>(w, x, *a);
                }
            }
        }
        for (o, a) in og.iter_mut().zip(&acc) {
            for (o, &a) in o.iter_mut().zip(a) {
                *o = if last {
                    a
                } else if FMA {
                    a.activation_fused()
                } else {
                    a.activation()
                };
            }
        }
    }
}

/// The network on `n` points of `x` (row-major n x `d_in`) into `y` (n x `d_out`).
#[inline(always)]
fn network<T: Lane, const FMA: bool>(layers: &[Dense<T>], x: &[T], y: &mut [T], d_in: usize, d_out: usize) {
    let n = x.len() / d_in;
    let widest = layers.iter().map(|d| d.inputs.max(d.outputs)).max().unwrap_or(0);
    let mut a = vec![[T::default(); LANES]; widest];
    let mut b = vec![[T::default(); LANES]; widest];
    for start in (0..n).step_by(LANES) {
        let m = LANES.min(n - start);
        for (k, row) in a.iter_mut().enumerate().take(d_in) {
            for (p, v) in row.iter_mut().enumerate() {
                // The tail block repeats its last point (its results are not copied out).
                *v = x[(start + p.min(m - 1)) * d_in + k];
            }
        }
        for (l, d) in layers.iter().enumerate() {
            T::layer::<FMA>(d, &a, &mut b, l + 1 == layers.len());
            std::mem::swap(&mut a, &mut b);
        }
        for p in 0..m {
            for j in 0..d_out {
                y[(start + p) * d_out + j] = a[j][p];
            }
        }
    }
}

/// [`network`] compiled with AVX2 and FMA.
///
/// # Safety
/// The CPU must have AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn network_fma<T: Lane>(layers: &[Dense<T>], x: &[T], y: &mut [T], d_in: usize, d_out: usize) {
    network::<T, true>(layers, x, y, d_in, d_out)
}

/// The variable that picks the network's kernel: unset, the fastest this CPU runs; `portable`,
/// plain multiply-adds (what WebAssembly runs by default); `fused`, fused multiply-adds in
/// software where the CPU has none (3-5x slower on WebAssembly, BENCHMARKS.md). The same kernel gives
/// the same bits on x86-64, ARM64 and WebAssembly (`docs/edge.md`).
pub const KERNEL_VARIABLE: &str = "HEMOPINN_RUNTIME_KERNEL";

/// Whether this CPU has fused multiply-adds the kernel can use: x86-64 with AVX2 and FMA
/// (detected at run time), ARM64 always (part of the architecture).
fn native_fma() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        cfg!(target_arch = "aarch64")
    }
}

/// Whether the fused kernel runs: [`KERNEL_VARIABLE`]'s choice, else where the CPU fuses
/// natively (read once).
fn fused_kernel() -> bool {
    static FUSED: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *FUSED.get_or_init(|| match std::env::var(KERNEL_VARIABLE).as_deref() {
        Ok("portable") => false,
        Ok("fused") => true,
        _ => native_fma(),
    })
}

/// The network with the kernel [`fused_kernel`] picks.
fn run<T: Lane>(layers: &[Dense<T>], x: &[T], d_in: usize, d_out: usize) -> Vec<T> {
    let mut y = vec![T::default(); x.len() / d_in * d_out];
    if !fused_kernel() {
        network::<T, false>(layers, x, &mut y, d_in, d_out);
        return y;
    }
    #[cfg(target_arch = "x86_64")]
    if native_fma() {
        // SAFETY: both features were detected on this CPU (`native_fma`).
        unsafe { network_fma(layers, x, &mut y, d_in, d_out) };
        return y;
    }
    network::<T, true>(layers, x, &mut y, d_in, d_out);
    y
}

impl CustomOp1 for Mlp {
    fn name(&self) -> &'static str {
        "fused-mlp"
    }

    fn cpu_fwd(&self, storage: &CpuStorage, layout: &Layout) -> Result<(CpuStorage, Shape)> {
        let (d_in, d_out) = (self.inputs, self.outputs);
        let Some((start, end)) = layout.contiguous_offsets() else {
            candle_core::bail!("fused-mlp: the input must be contiguous");
        };
        let dims = layout.shape().dims();
        if dims.len() != 2 || dims[1] != d_in {
            candle_core::bail!("fused-mlp: input of shape {dims:?}, the network takes (n, {d_in})");
        }
        let out = match (storage, &self.layers) {
            (CpuStorage::F32(d), Layers::F32(l)) => CpuStorage::F32(run(l, &d[start..end], d_in, d_out)),
            (CpuStorage::F64(d), Layers::F64(l)) => CpuStorage::F64(run(l, &d[start..end], d_in, d_out)),
            _ => candle_core::bail!("fused-mlp: the input's dtype is not the network's precision"),
        };
        Ok((out, Shape::from((dims[0], d_out))))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The fused kernel against a plain per-point evaluation, on a network of odd widths (so
    /// that partial output groups and a tail block are exercised), with and without FMA.
    #[test]
    fn the_fused_network_equals_the_plain_one() {
        let widths = [5usize, 7, 6, 3];
        let mut seed = 1u64;
        let mut next = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        let layers: Vec<(usize, usize, Vec<f64>, Vec<f64>)> = widths
            .windows(2)
            .map(|w| {
                (
                    w[0],
                    w[1],
                    (0..w[0] * w[1]).map(|_| next()).collect(),
                    (0..w[1]).map(|_| next()).collect(),
                )
            })
            .collect();
        let n = 2 * LANES + 3;
        let x: Vec<f64> = (0..n * widths[0]).map(|_| next()).collect();
        let mut want = vec![];
        for p in 0..n {
            let mut h: Vec<f64> = x[p * widths[0]..(p + 1) * widths[0]].to_vec();
            for (l, (i, o, w, b)) in layers.iter().enumerate() {
                let z: Vec<f64> = (0..*o)
                    .map(|j| b[j] + (0..*i).map(|k| h[k] * w[k * o + j]).sum::<f64>())
                    .collect();
                h = if l + 1 == layers.len() {
                    z
                } else {
                    z.iter().map(|v| v.tanh()).collect()
                };
            }
            want.extend(h);
        }
        let Layers::F64(l64) = Mlp::new(&layers, Precision::F64).layers else {
            unreachable!()
        };
        let mut got = vec![0.0; want.len()];
        network::<f64, false>(&l64, &x, &mut got, 5, 3);
        let fma = run(&l64, &x, 5, 3);
        for ((a, b), c) in got.iter().zip(&want).zip(&fma) {
            assert!((a - b).abs() <= 1e-14 && (c - b).abs() <= 1e-14, "{a} {c} against {b}");
        }
        let Layers::F32(l32) = Mlp::new(&layers, Precision::F32).layers else {
            unreachable!()
        };
        let x32: Vec<f32> = x.iter().map(|&v| v as f32).collect();
        let mut plain32 = vec![0.0f32; want.len()];
        network::<f32, false>(&l32, &x32, &mut plain32, 5, 3);
        // `run` takes the AVX2 kernel where the CPU has it, the portable one elsewhere.
        for ((a, p), b) in run(&l32, &x32, 5, 3).iter().zip(&plain32).zip(&want) {
            assert!(
                (*a as f64 - b).abs() <= 1e-5 && (*p as f64 - b).abs() <= 1e-5,
                "{a} {p} against {b}"
            );
        }
    }

    /// What ARM64 runs in f32 (the generic code with fused multiply-adds and the fused tanh) is
    /// the AVX2 intrinsics kernel's bits, layer by layer: ARM64 and x86-64 agree.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_generic_fused_f32_layer_is_the_avx2_kernels_bits() {
        if !(std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")) {
            eprintln!("this CPU has no AVX2+FMA: nothing to compare");
            return;
        }
        let (inputs, outputs) = (9usize, 8usize);
        let w: Vec<f64> = (0..inputs * outputs)
            .map(|k| ((k * 37 % 101) as f64 - 50.0) / 9.0)
            .collect();
        let b: Vec<f64> = (0..outputs).map(|k| k as f64 / 3.0 - 1.0).collect();
        let d = Dense::new(inputs, outputs, &w, &b, inputs, |v| v as f32);
        let mut input = vec![[0.0f32; LANES]; inputs];
        for (k, row) in input.iter_mut().enumerate() {
            for (p, v) in row.iter_mut().enumerate() {
                *v = ((k * LANES + p) as f32 * 0.618_034).sin() * 1.7;
            }
        }
        for last in [false, true] {
            let mut generic = vec![[0.0f32; LANES]; outputs];
            let mut intrinsics = generic.clone();
            layer::<f32, true>(&d, &input, &mut generic, last);
            // SAFETY: both features were detected above.
            unsafe { avx2::layer(&d, &input, &mut intrinsics, last) };
            for (g, i) in generic.iter().flatten().zip(intrinsics.iter().flatten()) {
                assert_eq!(g.to_bits(), i.to_bits(), "{g} against {i} (last layer: {last})");
            }
        }
    }
}
