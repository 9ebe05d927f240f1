//! The passes over H's packed upper triangle (column j holds rows 0..=j): the product, the
//! fused rank-3 update (optionally with the product of the updated matrix), and the fills;
//! each pass over the triangle in two column blocks of about equal entries on two threads.

use nalgebra::DMatrix;

/// A matrix entry in storage: widened to f64 for arithmetic, rounded back on store.
pub(super) trait Entry: Copy + Send + Sync {
    fn get(self) -> f64;
    fn put(v: f64) -> Self;
}

impl Entry for f64 {
    #[inline(always)]
    fn get(self) -> f64 {
        self
    }
    #[inline(always)]
    fn put(v: f64) -> Self {
        v
    }
}

impl Entry for f32 {
    #[inline(always)]
    fn get(self) -> f64 {
        self as f64
    }
    #[inline(always)]
    fn put(v: f64) -> Self {
        v as f32
    }
}

/// Offset of column `j` in the packed triangle.
pub(super) fn start(j: usize) -> usize {
    j * (j + 1) / 2
}

/// Independent partial sums of a dot product: the reduction's add chain would otherwise be
/// serial (floating-point addition is not reassociated by the compiler), which caps a pass at
/// one add per add-latency instead of a few per cycle.
pub(super) const LANES: usize = 8;

pub(super) fn fill_from<T: Entry>(d: &mut [T], m: &DMatrix<f64>) {
    for j in 0..m.ncols() {
        for i in 0..=j {
            d[start(j) + i] = T::put(m[(i, j)]);
        }
    }
}

pub(super) fn identity_into<T: Entry>(d: &mut [T], n: usize) {
    d.fill(T::put(0.0));
    for j in 0..n {
        d[start(j) + j] = T::put(1.0);
    }
}

pub(super) fn decouple_in<T: Entry>(d: &mut [T], n: usize, i: usize) {
    // Column i (rows 0..i) and row i (columns i+1..n).
    d[start(i)..start(i) + i].fill(T::put(0.0));
    for j in i + 1..n {
        d[start(j) + i] = T::put(0.0);
    }
}

/// `out += a * c` and the dot product `a . v` in one pass over the column `a`.
#[inline(always)]
fn axpy_dot<T: Entry>(a: &[T], c: f64, v: &[f64], out: &mut [f64]) -> f64 {
    let mut acc = [0.0; LANES];
    let split = a.len() - a.len() % LANES;
    for ((a, v), o) in a[..split]
        .chunks_exact(LANES)
        .zip(v[..split].chunks_exact(LANES))
        .zip(out[..split].chunks_exact_mut(LANES))
    {
        for k in 0..LANES {
            let x = a[k].get();
            o[k] += x * c;
            acc[k] += x * v[k];
        }
    }
    let mut tail = 0.0;
    for i in split..a.len() {
        let x = a[i].get();
        out[i] += x * c;
        tail += x * v[i];
    }
    acc.iter().sum::<f64>() + tail
}

/// The first column of the second block: columns `0..c` hold about half the triangle's
/// entries. The passes run the two blocks on two threads (each with its own output vector,
/// added in a fixed order: the same bits on any number of cores).
fn second_block(n: usize) -> usize {
    ((n as f64 / std::f64::consts::SQRT_2).round() as usize).min(n)
}

/// Adds `b` into `a`.
fn add_into(a: &mut [f64], b: &[f64]) {
    for (x, y) in a.iter_mut().zip(b) {
        *x += y;
    }
}

pub(super) fn product_into<T: Entry>(d: &[T], v: &[f64], out: &mut [f64]) {
    let n = v.len();
    let c = second_block(n);
    let (lo, hi) = d.split_at(start(c));
    let mut out_hi = vec![0.0; n];
    rayon::join(
        || product_cols(lo, 0..c, v, out),
        || product_cols(hi, c..n, v, &mut out_hi),
    );
    add_into(out, &out_hi);
}

/// H v over the columns `cols` (their packed block `d`), accumulated into `out`.
fn product_cols<T: Entry>(d: &[T], cols: std::ops::Range<usize>, v: &[f64], out: &mut [f64]) {
    let base = start(cols.start);
    for j in cols {
        let col = &d[start(j) - base..start(j + 1) - base];
        let acc = axpy_dot(&col[..j], v[j], &v[..j], &mut out[..j]);
        out[j] += acc + col[j].get() * v[j];
    }
}

/// A rank-3 update H <- beta H + sum_k c_k u_k u_k^T: its coefficients and vectors.
#[derive(Clone, Copy)]
pub(super) struct Update<'a> {
    pub beta: f64,
    pub c: [f64; 3],
    pub u: [&'a [f64]; 3],
}

/// The update `up` of the packed triangle `d` (order `n`), with `next = (g, out)` the product
/// H_new g written into `out` during the same pass.
pub(super) fn update_into<T: Entry>(d: &mut [T], n: usize, up: Update, next: Option<(&[f64], &mut [f64])>) {
    let c = second_block(n);
    let (lo, hi) = d.split_at_mut(start(c));
    match next {
        None => {
            rayon::join(|| update_cols(lo, 0..c, up, None), || update_cols(hi, c..n, up, None));
        }
        Some((g, out)) => {
            let mut out_hi = vec![0.0; n];
            out.fill(0.0);
            rayon::join(
                || update_cols(lo, 0..c, up, Some((g, out))),
                || update_cols(hi, c..n, up, Some((g, &mut out_hi))),
            );
            add_into(out, &out_hi);
        }
    }
}

/// The update over the columns `cols` (their packed block `d`), with H_new g accumulated into
/// `out` when asked.
fn update_cols<T: Entry>(d: &mut [T], cols: std::ops::Range<usize>, up: Update, next: Option<(&[f64], &mut [f64])>) {
    let Update {
        beta,
        c,
        u: [u0, u1, u2],
    } = up;
    let new = |x: T, a: [f64; 3], i: usize| beta * x.get() + a[0] * u0[i] + a[1] * u1[i] + a[2] * u2[i];
    let base = start(cols.start);
    match next {
        None => {
            for j in cols {
                let a = [c[0] * u0[j], c[1] * u1[j], c[2] * u2[j]];
                for (i, x) in d[start(j) - base..start(j + 1) - base].iter_mut().enumerate() {
                    *x = T::put(new(*x, a, i));
                }
            }
        }
        Some((g, out)) => {
            for j in cols {
                let a = [c[0] * u0[j], c[1] * u1[j], c[2] * u2[j]];
                let col = &mut d[start(j) - base..start(j + 1) - base];
                let gj = g[j];
                let mut acc = [0.0; LANES];
                let split = j - j % LANES;
                for (((chunk, o), gc), ((x0, x1), x2)) in col[..split]
                    .chunks_exact_mut(LANES)
                    .zip(out[..split].chunks_exact_mut(LANES))
                    .zip(g[..split].chunks_exact(LANES))
                    .zip(
                        u0[..split]
                            .chunks_exact(LANES)
                            .zip(u1[..split].chunks_exact(LANES))
                            .zip(u2[..split].chunks_exact(LANES)),
                    )
                {
                    for k in 0..LANES {
                        let v = T::put(beta * chunk[k].get() + a[0] * x0[k] + a[1] * x1[k] + a[2] * x2[k]);
                        chunk[k] = v;
                        // The product uses the stored (rounded) entry, as the next pass will.
                        let v = v.get();
                        o[k] += v * gj;
                        acc[k] += v * gc[k];
                    }
                }
                let mut tail = 0.0;
                for i in split..j {
                    col[i] = T::put(new(col[i], a, i));
                    let v = col[i].get();
                    out[i] += v * gj;
                    tail += v * g[i];
                }
                col[j] = T::put(new(col[j], a, j));
                out[j] += acc.iter().sum::<f64>() + tail + col[j].get() * gj;
            }
        }
    }
}
