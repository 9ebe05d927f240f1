//! The tube law as the solver's inner loop sees it: per-point evaluation of pressure, the
//! pressure flux B and the taper source, specialised (monomorphised) per law so the hot loop
//! has no dispatch.
//!
//! Conservative form solved (U = (A, Q)):
//!   A_t + Q_x = 0
//!   Q_t + (alpha Q^2/A + B)_x = -K_R Q/A + S_taper,
//! with B(A, x) = (1/rho) int_{P0}^{P(A,x)} A(p, x) dp and S_taper = (1/rho) int_{P0}^{P} dA(p,x)/dx dp,
//! which equals (A/rho) P_x = d_x B - S_taper exactly for tapered vessels.

use crate::tube_law::ReymondTable;

/// Point evaluations of one vessel's wall law; `a_ref` is the local reference area and `tau`
/// the local taper rate dA_ref/dx / A_ref.
pub(crate) trait PointLaw {
    /// (P, B) at area `a`; `inv_a_ref` = 1 / a_ref (precomputed: divisions dominate the loop).
    fn p_and_b(&self, a: f64, a_ref: f64, inv_a_ref: f64) -> (f64, f64);
    /// c^2 = A / (rho dA/dP) at (A, P).
    fn c2(&self, a: f64, p: f64, a_ref: f64) -> f64;
    /// S_taper at area `a` with flux `b`.
    fn taper_source(&self, a: f64, b: f64, a_ref: f64, tau: f64) -> f64;
    /// dA/dx at fixed pressure.
    fn area_slope(&self, a: f64, a_ref: f64, tau: f64) -> f64;
}

/// Reymond law with the shared fast inverse.
pub(crate) struct ReymondPoint<'a> {
    pub table: &'a ReymondTable,
    /// rho PWV^2, Pa.
    pub k: f64,
    /// 1 / k.
    pub inv_k: f64,
    /// 1 / rho.
    pub inv_rho: f64,
}

impl PointLaw for ReymondPoint<'_> {
    #[inline(always)]
    fn p_and_b(&self, a: f64, a_ref: f64, inv_a_ref: f64) -> (f64, f64) {
        let y = (a * inv_a_ref - 1.0) * self.k;
        let (p, g) = self.table.eval(y);
        let b = a_ref * self.inv_rho * ((p - self.table.constants().p_ref_pa) + g * self.inv_k);
        (p, b)
    }
    #[inline(always)]
    fn c2(&self, a: f64, p: f64, a_ref: f64) -> f64 {
        a * self.k * self.inv_rho / (a_ref * self.table.constants().g_prime(p))
    }
    #[inline(always)]
    fn taper_source(&self, _a: f64, b: f64, _a_ref: f64, tau: f64) -> f64 {
        // dA/dx|_p = tau A(p, x) for A = A_ref(x) f(p), so S_taper = tau B.
        tau * b
    }
    #[inline(always)]
    fn area_slope(&self, a: f64, _a_ref: f64, tau: f64) -> f64 {
        tau * a
    }
}

/// Linear elastic law (closed form).
pub(crate) struct ElasticPoint {
    /// beta = (4/3) sqrt(pi) E h0, Pa m.
    pub beta: f64,
    pub p_ext: f64,
    pub rho: f64,
}

impl PointLaw for ElasticPoint {
    #[inline(always)]
    fn p_and_b(&self, a: f64, a_ref: f64, inv_a_ref: f64) -> (f64, f64) {
        let (s, s0) = (a.sqrt(), a_ref.sqrt());
        let p = self.p_ext + self.beta * (s - s0) * inv_a_ref;
        let b = self.beta / (3.0 * self.rho) * inv_a_ref * (a * s - a_ref * s0);
        (p, b)
    }
    #[inline(always)]
    fn c2(&self, a: f64, _p: f64, a_ref: f64) -> f64 {
        self.beta * a.sqrt() / (2.0 * self.rho * a_ref)
    }
    #[inline(always)]
    fn taper_source(&self, a: f64, _b: f64, a_ref: f64, tau: f64) -> f64 {
        if tau == 0.0 {
            return 0.0;
        }
        let (s, s0) = (a.sqrt(), a_ref.sqrt());
        tau * self.beta / self.rho * (2.0 / (3.0 * a_ref) * (a * s - a_ref * s0) - (a - a_ref) / (2.0 * s0))
    }
    #[inline(always)]
    fn area_slope(&self, a: f64, a_ref: f64, tau: f64) -> f64 {
        tau * (2.0 * a - (a * a_ref).sqrt())
    }
}
