//! SSBroyden2's dense inverse-Hessian approximation H, kept as its packed upper triangle
//! (column j holds rows 0..=j) in f64 or f32 ([`Storage`]). H is symmetric by construction,
//! so every product and update touches the triangle only. An iteration's rank-3 update is
//! deferred ([`InverseHessian::defer`]) and applied in the same pass as the next product, so
//! per iteration H is read and written once, in two column blocks of about equal entries on
//! two threads (`passes.rs`). At the PINN's size (n ~ 2.8k) the triangle is 32 MB in f64 and
//! 16 MB in f32; f32 entries halve the bytes (and the bench time, but not the time inside a
//! training run: BENCHMARKS.md). The arithmetic is f64 throughout (each entry is widened on
//! read and rounded once on write), so f32 storage rounds H to ~6e-8 relative per update and
//! nothing else.
//!
//! Hand-written rather than nalgebra: nalgebra has no packed symmetric storage and offers
//! rank-1 updates (`ger`, `syger`) only, one pass over the matrix each.

mod passes;

use nalgebra::DMatrix;

use passes::{Entry, Update, decouple_in, fill_from, identity_into, product_into, start, update_into};

/// The precision H's entries are stored in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Storage {
    /// 64-bit entries (the reference).
    #[default]
    F64,
    /// 32-bit entries: half the memory traffic of the pass per iteration.
    F32,
}

/// A rank-3 update H <- beta H + sum_k c_k u_k u_k^T.
#[derive(Debug, Clone, PartialEq)]
pub struct Rank3 {
    /// The factor of H.
    pub beta: f64,
    /// The coefficients c_k and vectors u_k.
    pub terms: [(f64, Vec<f64>); 3],
}

impl Rank3 {
    /// The updated matrix times `g`, from `hg` = H g: beta H g + sum_k c_k u_k (u_k . g), in
    /// O(n) without a pass over H.
    pub fn times(&self, hg: &[f64], g: &[f64]) -> Vec<f64> {
        let mut out: Vec<f64> = hg.iter().map(|v| self.beta * v).collect();
        for (c, u) in &self.terms {
            let w = c * super::dot(u, g);
            out.iter_mut().zip(u).for_each(|(o, x)| *o += w * x);
        }
        out
    }

    fn borrowed(&self) -> Update<'_> {
        let [(c0, u0), (c1, u1), (c2, u2)] = &self.terms;
        Update {
            beta: self.beta,
            c: [*c0, *c1, *c2],
            u: [u0, u1, u2],
        }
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
    /// An update not yet applied to `packed` ([`InverseHessian::defer`]); H is `packed` with
    /// it applied.
    pending: Option<Rank3>,
}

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
            pending: None,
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

    /// Entry (i, j), i <= j, with a deferred update applied.
    fn get(&self, i: usize, j: usize) -> f64 {
        let stored = match &self.packed {
            Packed::F64(d) => d[start(j) + i],
            Packed::F32(d) => d[start(j) + i].get(),
        };
        match &self.pending {
            None => stored,
            Some(up) => {
                let v = up.beta * stored + up.terms.iter().map(|(c, u)| c * u[i] * u[j]).sum::<f64>();
                match self.packed {
                    Packed::F64(_) => v,
                    Packed::F32(_) => f32::put(v).get(),
                }
            }
        }
    }

    /// Resets H to the identity.
    pub fn set_identity(&mut self) {
        self.pending = None;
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
        self.flush();
        match &mut self.packed {
            Packed::F64(d) => decouple_in(d, self.n, i),
            Packed::F32(d) => decouple_in(d, self.n, i),
        }
    }

    /// H v, in one read of the triangle; a deferred update is applied in the same pass (a
    /// read and a write).
    pub fn product(&mut self, v: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; self.n];
        match self.pending.take() {
            Some(up) => self.apply(&up, Some((v, &mut out))),
            None => match &self.packed {
                Packed::F64(d) => product_into(d, v, &mut out),
                Packed::F32(d) => product_into(d, v, &mut out),
            },
        }
        out
    }

    /// Makes `up` the next update of H, applied in the pass of the next [`Self::product`] (or
    /// before any other change of H). An update still deferred is applied first.
    pub fn defer(&mut self, up: Rank3) {
        self.flush();
        self.pending = Some(up);
    }

    /// Applies a deferred update.
    fn flush(&mut self) {
        if let Some(up) = self.pending.take() {
            self.apply(&up, None);
        }
    }

    /// `up` applied to the stored triangle in one pass, with `next = (g, out)` the updated
    /// matrix times g written into `out`.
    fn apply(&mut self, up: &Rank3, next: Option<(&[f64], &mut [f64])>) {
        match &mut self.packed {
            Packed::F64(d) => update_into(d, self.n, up.borrowed(), next),
            Packed::F32(d) => update_into(d, self.n, up.borrowed(), next),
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
                let up = Rank3 {
                    beta: 0.8,
                    terms: [(c[0], u[0].clone()), (c[1], u[1].clone()), (c[2], u[2].clone())],
                };
                let before = h.product(&v);
                h.defer(up.clone());
                // A deferred update is seen by every reader of H before it is applied.
                assert!(
                    (h.to_full() - &expect).norm() < tol * expect.norm(),
                    "{storage:?} n = {n}: deferred update"
                );
                let fused = h.product(&v);
                assert!(
                    (h.to_full() - &expect).norm() < tol * expect.norm(),
                    "{storage:?} n = {n}: update"
                );
                let direct = h.product(&v);
                assert!(
                    err(&fused, &direct) < 1e-12 * scale,
                    "{storage:?} n = {n}: fused product"
                );
                let algebraic = up.times(&before, &v);
                assert!(
                    err(&algebraic, &direct) < tol * scale,
                    "{storage:?} n = {n}: update times g"
                );
                // Decoupling applies the deferred update first.
                h.defer(up.clone());
                h.decouple(0);
                let mut expect_d = &expect * 0.8;
                for k in 0..3 {
                    let uk = nalgebra::DVector::from_column_slice(&u[k]);
                    expect_d += &uk * uk.transpose() * c[k];
                }
                for k in 1..n {
                    expect_d[(0, k)] = 0.0;
                    expect_d[(k, 0)] = 0.0;
                }
                assert!(
                    (h.to_full() - &expect_d).norm() < tol * expect_d.norm(),
                    "{storage:?} n = {n}: decouple after a deferred update"
                );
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
