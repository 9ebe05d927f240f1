//! SSBroyden2's dense inverse-Hessian approximation H, kept as its packed upper triangle
//! (column j holds rows 0..=j) in f64 or f32 ([`Storage`]). H is symmetric by construction,
//! so every product and update touches the triangle only; per iteration it is read once
//! (H g) and read and written once (the rank-3 update, which also yields the next H g), each
//! pass in two column blocks of about equal entries on two threads. At the PINN's size
//! (n ~ 2.8k) the triangle is 32 MB in f64 and 16 MB in f32; f32 entries halve the bytes (and
//! the bench time, but not the time inside a training run: BENCHMARKS.md). The arithmetic is
//! f64 throughout (each entry is widened on read and rounded once on write), so f32 storage
//! rounds H to ~6e-8 relative per update and nothing else.
//!
//! Hand-written rather than nalgebra: nalgebra has no packed symmetric storage and offers
//! rank-1 updates (`ger`, `syger`) only, one pass over the matrix each.

use nalgebra::DMatrix;

/// The precision H's entries are stored in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Storage {
    /// 64-bit entries (the reference).
    #[default]
    F64,
    /// 32-bit entries: half the memory traffic of the two passes per iteration.
    F32,
}

/// A matrix entry in storage: widened to f64 for arithmetic, rounded back on store.
trait Entry: Copy + Send + Sync {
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

#[derive(Debug, Clone)]
enum Packed {
    F64(Vec<f64>),
    F32(Vec<f32>),
}

/// The symmetric inverse-Hessian approximation of an SSBroyden2 run.
#[derive(Debug, Clone)]
pub struct InverseHessian {
    n: usize,
    packed: Packed,
}

/// Offset of column `j` in the packed triangle.
fn start(j: usize) -> usize {
    j * (j + 1) / 2
}

/// Independent partial sums of a dot product: the reduction's add chain would otherwise be
/// serial (floating-point addition is not reassociated by the compiler), which caps a pass at
/// one add per add-latency instead of a few per cycle.
const LANES: usize = 8;

impl InverseHessian {
    /// The n x n identity in `storage`.
    pub fn identity(n: usize, storage: Storage) -> Self {
        let len = start(n);
        let mut h = Self {
            n,
            packed: match storage {
                Storage::F64 => Packed::F64(vec![0.0; len]),
                Storage::F32 => Packed::F32(vec![0.0; len]),
            },
        };
        h.set_identity();
        h
    }

    /// The upper triangle of `m` (square) in `storage`.
    pub fn from_upper(m: &DMatrix<f64>, storage: Storage) -> Self {
        let n = m.nrows();
        let mut h = Self::identity(n, storage);
        match &mut h.packed {
            Packed::F64(d) => fill_from(d, m),
            Packed::F32(d) => fill_from(d, m),
        }
        h
    }

    /// The order n.
    pub fn n(&self) -> usize {
        self.n
    }

    /// The precision of the entries.
    pub fn storage(&self) -> Storage {
        match self.packed {
            Packed::F64(_) => Storage::F64,
            Packed::F32(_) => Storage::F32,
        }
    }

    /// The full symmetric matrix in f64.
    pub fn to_full(&self) -> DMatrix<f64> {
        let mut m = DMatrix::zeros(self.n, self.n);
        for j in 0..self.n {
            for i in 0..=j {
                let v = self.get(i, j);
                m[(i, j)] = v;
                m[(j, i)] = v;
            }
        }
        m
    }

    /// Entry (i, j), i <= j.
    fn get(&self, i: usize, j: usize) -> f64 {
        match &self.packed {
            Packed::F64(d) => d[start(j) + i],
            Packed::F32(d) => d[start(j) + i].get(),
        }
    }

    /// Resets H to the identity.
    pub fn set_identity(&mut self) {
        match &mut self.packed {
            Packed::F64(d) => identity_into(d, self.n),
            Packed::F32(d) => identity_into(d, self.n),
        }
    }

    /// Whether H is positive definite: a Cholesky factorisation of its f64 lower triangle
    /// succeeds. faer's blocked factorisation, on one thread (the same answer on any number
    /// of cores): ~0.35 s at n = 2.8k, against ~1.3-2.3 s for nalgebra's unblocked one.
    pub fn is_positive_definite(&self) -> bool {
        use faer::dyn_stack::{MemBuffer, MemStack};
        use faer::linalg::cholesky::llt::factor::{cholesky_in_place, cholesky_in_place_scratch};
        let mut lower = faer::Mat::<f64>::from_fn(self.n, self.n, |i, j| if i >= j { self.get(j, i) } else { 0.0 });
        let par = faer::Par::Seq;
        let mut mem = MemBuffer::new(cholesky_in_place_scratch::<f64>(self.n, par, Default::default()));
        let stack = MemStack::new(&mut mem);
        cholesky_in_place(lower.as_mut(), Default::default(), par, stack, Default::default()).is_ok()
    }

    /// Zeroes row and column `i` but the diagonal entry.
    pub fn decouple(&mut self, i: usize) {
        match &mut self.packed {
            Packed::F64(d) => decouple_in(d, self.n, i),
            Packed::F32(d) => decouple_in(d, self.n, i),
        }
    }

    /// H v.
    pub fn product(&self, v: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; self.n];
        match &self.packed {
            Packed::F64(d) => product_into(d, v, &mut out),
            Packed::F32(d) => product_into(d, v, &mut out),
        }
        out
    }

    /// H <- beta H + sum_k c_k u_k u_k^T in a single pass, and with `next = (g, out)` the
    /// product H_new g written into `out` during the same pass.
    pub fn rank3_update(&mut self, beta: f64, terms: [(f64, &[f64]); 3], next: Option<(&[f64], &mut [f64])>) {
        match &mut self.packed {
            Packed::F64(d) => update_into(d, self.n, beta, terms, next),
            Packed::F32(d) => update_into(d, self.n, beta, terms, next),
        }
    }
}

fn fill_from<T: Entry>(d: &mut [T], m: &DMatrix<f64>) {
    for j in 0..m.ncols() {
        for i in 0..=j {
            d[start(j) + i] = T::put(m[(i, j)]);
        }
    }
}

fn identity_into<T: Entry>(d: &mut [T], n: usize) {
    d.fill(T::put(0.0));
    for j in 0..n {
        d[start(j) + j] = T::put(1.0);
    }
}

fn decouple_in<T: Entry>(d: &mut [T], n: usize, i: usize) {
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

fn product_into<T: Entry>(d: &[T], v: &[f64], out: &mut [f64]) {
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

/// The rank-3 update's coefficients and vectors.
#[derive(Clone, Copy)]
struct Update<'a> {
    beta: f64,
    c: [f64; 3],
    u: [&'a [f64]; 3],
}

fn update_into<T: Entry>(
    d: &mut [T],
    n: usize,
    beta: f64,
    terms: [(f64, &[f64]); 3],
    next: Option<(&[f64], &mut [f64])>,
) {
    let [(c0, u0), (c1, u1), (c2, u2)] = terms;
    let up = Update {
        beta,
        c: [c0, c1, c2],
        u: [u0, u1, u2],
    };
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

#[cfg(test)]
mod tests {
    use super::*;

    fn spd(n: usize) -> DMatrix<f64> {
        let a = DMatrix::from_fn(n, n, |i, j| ((i * 13 + j * 7) % 17) as f64 / 17.0 - 0.5);
        &a * a.transpose() + DMatrix::identity(n, n)
    }

    #[test]
    fn products_and_updates_match_the_dense_matrix_in_both_storages() {
        for (storage, tol) in [(Storage::F64, 1e-13), (Storage::F32, 1e-6)] {
            for n in [1, 2, 7, 9, 100] {
                let m = spd(n);
                let mut h = InverseHessian::from_upper(&m, storage);
                assert_eq!(h.storage(), storage);
                let v: Vec<f64> = (0..n).map(|i| (i as f64 * 0.9).cos()).collect();
                let dense = &m * nalgebra::DVector::from_column_slice(&v);
                let scale = m.norm() * (1.0 + dense.norm());
                let err = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
                assert!(
                    err(&h.product(&v), dense.as_slice()) < tol * scale,
                    "{storage:?} n = {n}"
                );
                // The rank-3 update and the product with the updated matrix from the same pass.
                let u: Vec<Vec<f64>> = (0..3)
                    .map(|k| (0..n).map(|i| ((i + k) as f64 * 0.7).sin()).collect())
                    .collect();
                let c = [0.3, -0.2, 0.5];
                let mut expect = &m * 0.8;
                for k in 0..3 {
                    let uk = nalgebra::DVector::from_column_slice(&u[k]);
                    expect += &uk * uk.transpose() * c[k];
                }
                let mut out = vec![0.0; n];
                h.rank3_update(0.8, [(c[0], &u[0]), (c[1], &u[1]), (c[2], &u[2])], Some((&v, &mut out)));
                assert!(
                    (h.to_full() - &expect).norm() < tol * expect.norm(),
                    "{storage:?} n = {n}: update"
                );
                let direct = h.product(&v);
                assert!(err(&out, &direct) < 1e-12 * scale, "{storage:?} n = {n}: fused product");
            }
        }
    }

    #[test]
    fn identity_decouple_and_the_positive_definiteness_test() {
        let m = spd(6);
        let mut h = InverseHessian::from_upper(&m, Storage::F32);
        assert!(h.is_positive_definite());
        h.decouple(2);
        let full = h.to_full();
        for k in 0..6 {
            if k != 2 {
                assert_eq!(full[(2, k)], 0.0);
                assert_eq!(full[(k, 2)], 0.0);
            }
        }
        assert!((full[(2, 2)] - m[(2, 2)]).abs() < 1e-6 * m[(2, 2)]);
        let mut bad = m.clone();
        bad[(3, 3)] = -1.0;
        assert!(!InverseHessian::from_upper(&bad, Storage::F64).is_positive_definite());
        h.set_identity();
        assert_eq!(h.to_full(), DMatrix::identity(6, 6));
    }
}
