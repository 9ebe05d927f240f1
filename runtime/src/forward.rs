//! The tensor pass of an evaluation chunk: table gathers, Fourier features, the MLP (one fused
//! op, `mlp.rs`), the output scaling and the Reymond A(P) on tensors, its constants from the model
//! file's `law.reymond` ([`hemopinn_export::model::Law`]).

use candle_core::{DType, Tensor};

use crate::atan::Atan;
use crate::model::{Fields, Model};

impl Model {
    /// u, P, A, Q at points already checked by `evaluate`.
    pub(crate) fn forward(&self, vessel: &[usize], x: &[f64], t: &[f64]) -> candle_core::Result<Fields> {
        let (dev, dt) = (&self.device, self.precision.dtype());
        let n = vessel.len();
        let idx = Tensor::from_vec(vessel.iter().map(|&v| v as u32).collect::<Vec<u32>>(), n, dev)?;
        let g = |k: usize| self.tables[k].index_select(&idx, 0);
        let (len, r0, slope, inv_k, u_off, u_scale, emb) = (g(0)?, g(1)?, g(2)?, g(3)?, g(4)?, g(5)?, g(6)?);
        let xt = Tensor::from_slice(x, n, dev)?.to_dtype(dt)?;
        let tt = Tensor::from_slice(t, (n, 1), dev)?.to_dtype(dt)?;
        let xi = xt.div(&len)?;
        let w = 2.0 * std::f64::consts::PI / self.period_s;
        let kw: Vec<f64> = (1..=self.harmonics).map(|k| k as f64 * w).collect();
        let kw = Tensor::from_vec(kw, (1, self.harmonics), dev)?.to_dtype(dt)?;
        let phase = tt.broadcast_mul(&kw)?;
        let h = Tensor::cat(
            &[phase.cos()?, phase.sin()?, xi.reshape((n, 1))?, emb.reshape((n, 1))?],
            1,
        )?;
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
}
