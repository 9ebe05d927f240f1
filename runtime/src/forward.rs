//! The tensor pass of an evaluation chunk: table gathers, Fourier features, the MLP (one fused
//! op, `mlp.rs`), the output scaling and the Reymond A(P) on tensors, its constants from the model
//! file's `law.reymond` ([`hemopinn_export::model::Law`]).

use candle_core::{DType, Tensor};

use crate::atan::Atan;
use crate::model::{Fields, Model};
use crate::precision::Precision;

impl Model {
    /// u, P, A, Q at points already checked by `evaluate`.
    pub(crate) fn forward(&self, vessel: &[usize], x: &[f64], t: &[f64]) -> candle_core::Result<Fields> {
        let (dev, dt) = (&self.device, self.precision.dtype());
        let n = vessel.len();
        let idx = Tensor::from_vec(vessel.iter().map(|&v| v as u32).collect::<Vec<u32>>(), n, dev)?;
        let g = |k: usize| self.tables[k].index_select(&idx, 0);
        let (len, r0, slope, inv_k, u_off, u_scale, emb) = (g(0)?, g(1)?, g(2)?, g(3)?, g(4)?, g(5)?, g(6)?);
        let xt = Tensor::from_slice(x, n, dev)?.to_dtype(dt)?;
        let xi = xt.div(&len)?;
        let h = Tensor::cat(&[self.trig(t)?, xi.reshape((n, 1))?, emb.reshape((n, 1))?], 1)?;
        let h = h.contiguous()?.apply_op1_no_bwd(&self.mlp)?;
        let uh = h.narrow(1, 0, 1)?.reshape(n)?;
        let ph = h.narrow(1, 1, 1)?.reshape(n)?;
        let u = (u_off + u_scale.mul(&uh)?)?;
        let p = ((ph * self.p_scale)? + self.p_offset)?;
        // A = A_ref (1 + g(P) / (rho c^2)), g(P) = a (P - P_ref) + b P_w (atan z - atan z_ref).
        let c = self.law;
        let r = (r0 + slope.mul(&xi)?)?;
        let a_ref = (r.sqr()? * std::f64::consts::PI)?;
        let z = ((&p - c.p_m_pa)? / c.p_w_pa)?;
        let at = z.contiguous()?.apply_op1_no_bwd(&Atan)?;
        let g = (((&p - c.p_ref_pa)? * c.a)? + ((at - c.atan_ref())? * (c.b * c.p_w_pa))?)?;
        let area = a_ref.mul(&(g.mul(&inv_k)? + 1.0)?)?;
        let q = u.mul(&area)?;
        let v = |t: Tensor| -> candle_core::Result<Vec<f64>> { t.to_dtype(DType::F64)?.to_vec1() };
        Ok(Fields {
            u: v(u)?,
            p: v(p)?,
            a: v(area)?,
            q: v(q)?,
        })
    }

    /// cos(k w t) and sin(k w t), k = 1..M, per point ([n, 2M] in the model's precision): the
    /// phase in that precision, its cos and sin by the `libm` crate in f64, rounded once. The
    /// platforms' own libm functions differ by an ulp (glibc against WebAssembly's wasi-libc,
    /// in f32 and in f64), which moved u by up to 1.3e-6 of its largest value in f32; one
    /// implementation everywhere gives the same bits (`docs/edge.md`).
    fn trig(&self, t: &[f64]) -> candle_core::Result<Tensor> {
        let m = self.harmonics;
        let w = 2.0 * std::f64::consts::PI / self.period_s;
        let kw: Vec<f64> = (1..=m).map(|k| k as f64 * w).collect();
        let mut out = vec![0.0; t.len() * 2 * m];
        for (row, &t) in out.chunks_exact_mut(2 * m).zip(t) {
            for (k, &kw) in kw.iter().enumerate() {
                let phase = match self.precision {
                    Precision::F32 => f64::from(t as f32 * kw as f32),
                    Precision::F64 => t * kw,
                };
                row[k] = libm::cos(phase);
                row[m + k] = libm::sin(phase);
            }
        }
        Tensor::from_vec(out, (t.len(), 2 * m), &self.device)?.to_dtype(self.precision.dtype())
    }
}
