//! Fast inverse of the Reymond law for the solver's inner loop.
//!
//! The forward solver needs P(A) and the flux integral G(P(A)) at every cell twice per time
//! step; Newton's method costs several `atan` calls each time. Because g is the same function
//! for every vessel, P = g^{-1}(y) and G(g^{-1}(y)) are tabulated once on a uniform grid in y
//! with exact derivatives (dP/dy = 1/g'(P), dG/dy = y/g'(P)) and evaluated by cubic Hermite
//! interpolation. With the default spacing the interpolation error is below 1e-8 Pa (test
//! below); outside the table the exact Newton inverse is used. No crate offers this
//! law-specific table, hence the few lines here.

use super::ReymondConstants;
use crate::units::mmhg_to_pa;

/// Cubic Hermite table of g^{-1}(y) and G(g^{-1}(y)).
#[derive(Debug, Clone)]
pub struct ReymondTable {
    consts: ReymondConstants,
    y0: f64,
    inv_h: f64,
    /// Per node: [P, h dP/dy, G, h dG/dy].
    nodes: Vec<[f64; 4]>,
}

impl ReymondTable {
    /// Default table: P from -60 to 400 mmHg, 16384 intervals.
    pub fn new(consts: ReymondConstants) -> Self {
        Self::with_range(consts, mmhg_to_pa(-60.0), mmhg_to_pa(400.0), 16384)
    }

    /// A table covering pressures [p_min, p_max] with `intervals` uniform steps in y.
    pub fn with_range(consts: ReymondConstants, p_min: f64, p_max: f64, intervals: usize) -> Self {
        let (y0, y1) = (consts.g(p_min), consts.g(p_max));
        let h = (y1 - y0) / intervals as f64;
        let nodes = (0..=intervals)
            .map(|k| {
                let y = y0 + k as f64 * h;
                let p = consts.g_inverse(y);
                let gp = consts.g_prime(p);
                [p, h / gp, consts.g_integral(p), h * y / gp]
            })
            .collect();
        Self {
            consts,
            y0,
            inv_h: 1.0 / h,
            nodes,
        }
    }

    /// The law's constants.
    pub fn constants(&self) -> &ReymondConstants {
        &self.consts
    }

    /// (P, G(P)) for g(P) = y.
    #[inline(always)]
    pub fn eval(&self, y: f64) -> (f64, f64) {
        let t = (y - self.y0) * self.inv_h;
        // Compared as floats: an infinite or NaN y (a diverging solve) takes the exact path,
        // whose NaN the solver reports, instead of indexing with a saturated cast.
        if t >= 0.0 && t < (self.nodes.len() - 1) as f64 {
            let k = t as usize;
            let s = t - k as f64;
            let (n0, n1) = (&self.nodes[k], &self.nodes[k + 1]);
            let s2 = s * s;
            let s3 = s2 * s;
            let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
            let h10 = s3 - 2.0 * s2 + s;
            let h01 = 3.0 * s2 - 2.0 * s3;
            let h11 = s3 - s2;
            let p = h00 * n0[0] + h10 * n0[1] + h01 * n1[0] + h11 * n1[1];
            let g = h00 * n0[2] + h10 * n0[3] + h01 * n1[2] + h11 * n1[3];
            (p, g)
        } else {
            let p = self.consts.g_inverse(y);
            (p, self.consts.g_integral(p))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_matches_newton_inverse() {
        let c = ReymondConstants {
            a: 0.4,
            b: 5.0,
            p_m_pa: mmhg_to_pa(20.0),
            p_w_pa: mmhg_to_pa(30.0),
            p_ref_pa: mmhg_to_pa(100.0),
        };
        let t = ReymondTable::new(c);
        let (mut ep, mut eg) = (0.0_f64, 0.0_f64);
        for i in 0..200_000 {
            let p = mmhg_to_pa(-70.0 + 480.0 * (i as f64 + 0.37) / 200_000.0);
            let (tp, tg) = t.eval(c.g(p));
            let exact_p = c.g_inverse(c.g(p));
            ep = ep.max((tp - exact_p).abs());
            // G enters the flux as G / (rho PWV^2): its error in pressure units, for the softest
            // wall of our trees (PWV 4 m/s).
            eg = eg.max((tg - c.g_integral(exact_p)).abs() / (1050.0 * 16.0));
        }
        assert!(ep < 1e-8, "max P error {ep} Pa");
        // A diverging solve's infinite or NaN argument is no index (it used to panic).
        for y in [f64::INFINITY, f64::NEG_INFINITY, f64::NAN, 1e300] {
            let (p, _) = t.eval(y);
            assert!(
                !p.is_finite() || p > mmhg_to_pa(400.0) || p < mmhg_to_pa(-60.0),
                "{y}: {p}"
            );
        }
        assert!(eg < 1e-7, "max G error {eg} Pa-equivalent");
        println!("table: max P error {ep:.2e} Pa, max G/(rho c^2) error {eg:.2e} Pa");
    }
}
