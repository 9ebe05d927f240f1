//! The Reymond et al. (2009, AJP-Heart 297:H208) compliance law, integrated in closed form
//! (paper, App. C):
//!
//! dA/dP = C_d [a + b / (1 + ((P - P_m)/P_w)^2)],  C_d = A_ref / (rho PWV^2),
//!
//! A(P) = A_ref + C_d [a (P - P_ref) + b P_w (atan((P - P_m)/P_w) - atan((P_ref - P_m)/P_w))].
//!
//! Writing g(P) for the bracket, A = A_ref (1 + g(P) / (rho PWV^2)); g is the same increasing
//! function for every vessel (a, b, P_m, P_w, P_ref are global), with a <= g' <= a + b. The
//! inverse P(A) solves g(P) = (A/A_ref - 1) rho PWV^2 by Newton's method kept inside a bracket.

use super::TubeLaw;

/// The global constants of the law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReymondConstants {
    /// Pressure-independent compliance fraction a (Reymond: 0.4).
    pub a: f64,
    /// Peak compliance fraction b (Reymond: 5).
    pub b: f64,
    /// Pressure of maximal compliance P_m, Pa (20 mmHg).
    pub p_m_pa: f64,
    /// Width P_w, Pa (30 mmHg).
    pub p_w_pa: f64,
    /// Reference pressure of A_ref and PWV, Pa (100 mmHg).
    pub p_ref_pa: f64,
}

impl ReymondConstants {
    /// g(P) = a (P - P_ref) + b P_w (atan z - atan z_ref), Pa.
    #[inline]
    pub fn g(&self, p: f64) -> f64 {
        let z = (p - self.p_m_pa) / self.p_w_pa;
        let zr = (self.p_ref_pa - self.p_m_pa) / self.p_w_pa;
        self.a * (p - self.p_ref_pa) + self.b * self.p_w_pa * (z.atan() - zr.atan())
    }

    /// g'(P) = a + b / (1 + z^2) (dimensionless).
    #[inline]
    pub fn g_prime(&self, p: f64) -> f64 {
        let z = (p - self.p_m_pa) / self.p_w_pa;
        self.a + self.b / (1.0 + z * z)
    }

    /// G(P) = int_{P_ref}^{P} g(p) dp, Pa^2 (closed form).
    pub fn g_integral(&self, p: f64) -> f64 {
        let (pm, pw) = (self.p_m_pa, self.p_w_pa);
        let z = (p - pm) / pw;
        let zr = (self.p_ref_pa - pm) / pw;
        let d = p - self.p_ref_pa;
        0.5 * self.a * d * d
            + self.b * pw * ((p - pm) * (z.atan() - zr.atan()) - 0.5 * pw * ((1.0 + z * z) / (1.0 + zr * zr)).ln())
    }

    /// Inverse of g: the P with g(P) = y, by Newton's method safeguarded by bisection.
    /// Converges for every finite y because g is increasing with slope in [a, a + b].
    pub fn g_inverse(&self, y: f64) -> f64 {
        let p0 = self.p_ref_pa;
        // |P - P*| <= |g(P) - y| / a bounds the root around any guess.
        let mut p = p0 + y / self.g_prime(p0);
        let r = self.g(p) - y;
        let (mut lo, mut hi) = if r > 0.0 {
            (p - r / self.a, p)
        } else {
            (p, p - r / self.a)
        };
        for _ in 0..100 {
            let r = self.g(p) - y;
            if r > 0.0 {
                hi = p;
            } else {
                lo = p;
            }
            let mut next = p - r / self.g_prime(p);
            if !(next > lo && next < hi) {
                next = 0.5 * (lo + hi);
            }
            if (next - p).abs() <= 1e-13 * (1.0 + p.abs()) || hi - lo <= 1e-13 * (1.0 + p.abs()) {
                return next;
            }
            p = next;
        }
        p
    }
}

/// The law at one cross-section.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReymondSection {
    /// Global constants.
    pub consts: ReymondConstants,
    /// Reference area at P_ref, m^2.
    pub a_ref_m2: f64,
    /// Pulse wave velocity at P_ref (from distensibility D: PWV = 1/sqrt(rho D)), m/s.
    pub pwv_m_s: f64,
    /// Blood density, kg/m^3.
    pub rho: f64,
}

impl ReymondSection {
    /// rho PWV^2, Pa.
    #[inline]
    pub fn stiffness_pa(&self) -> f64 {
        self.rho * self.pwv_m_s * self.pwv_m_s
    }
}

impl TubeLaw for ReymondSection {
    fn area(&self, p: f64) -> f64 {
        self.a_ref_m2 * (1.0 + self.consts.g(p) / self.stiffness_pa())
    }
    fn compliance(&self, p: f64) -> f64 {
        self.a_ref_m2 * self.consts.g_prime(p) / self.stiffness_pa()
    }
    fn pressure(&self, a: f64) -> f64 {
        self.consts.g_inverse((a / self.a_ref_m2 - 1.0) * self.stiffness_pa())
    }
    fn density(&self) -> f64 {
        self.rho
    }
    fn pressure_flux(&self, p: f64) -> f64 {
        self.a_ref_m2 / self.rho * ((p - self.consts.p_ref_pa) + self.consts.g_integral(p) / self.stiffness_pa())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::units::mmhg_to_pa;

    pub(crate) fn consts() -> ReymondConstants {
        ReymondConstants {
            a: 0.4,
            b: 5.0,
            p_m_pa: mmhg_to_pa(20.0),
            p_w_pa: mmhg_to_pa(30.0),
            p_ref_pa: mmhg_to_pa(100.0),
        }
    }

    fn section() -> ReymondSection {
        ReymondSection {
            consts: consts(),
            a_ref_m2: 6.0e-4,
            pwv_m_s: 5.0,
            rho: 1050.0,
        }
    }

    #[test]
    fn reference_area_at_reference_pressure() {
        let s = section();
        assert_eq!(s.area(s.consts.p_ref_pa), s.a_ref_m2);
    }

    #[test]
    fn compliance_is_derivative_of_area() {
        let s = section();
        for p_mmhg in [0.0, 20.0, 60.0, 100.0, 180.0, 300.0] {
            let p = mmhg_to_pa(p_mmhg);
            let h = 1e-2;
            let fd = (s.area(p + h) - s.area(p - h)) / (2.0 * h);
            assert!(
                (fd - s.compliance(p)).abs() <= 1e-8 * s.compliance(p),
                "P = {p_mmhg} mmHg"
            );
        }
    }

    #[test]
    fn compliance_matches_the_paper_form() {
        // dA/dP = A_ref/(rho PWV^2) [a + b/(1 + ((P - Pm)/Pw)^2)] (paper eq. p4:const).
        let s = section();
        let p = mmhg_to_pa(75.0);
        let z: f64 = (75.0 - 20.0) / 30.0;
        let expected = s.a_ref_m2 / (1050.0 * 25.0) * (0.4 + 5.0 / (1.0 + z * z));
        assert!((s.compliance(p) - expected).abs() < 1e-14 * expected);
    }

    #[test]
    fn inverse_recovers_pressure_everywhere() {
        let s = section();
        for i in 0..=2000 {
            let p = mmhg_to_pa(-50.0 + 0.3 * i as f64);
            let back = s.pressure(s.area(p));
            assert!((back - p).abs() < 1e-7, "P = {p}: got {back}");
        }
        // Far outside the physiological range the bracketed Newton still converges.
        let c = consts();
        for y in [-1e7, -1e5, 0.0, 1e5, 1e8] {
            let p = c.g_inverse(y);
            assert!((c.g(p) - y).abs() <= 1e-9 * (1.0 + y.abs()), "y = {y}");
        }
    }

    #[test]
    fn pressure_flux_is_integral_of_area() {
        let s = section();
        let (p0, p1) = (s.consts.p_ref_pa, mmhg_to_pa(140.0));
        let n = 20000;
        let h = (p1 - p0) / n as f64;
        let simpson: f64 = (0..=n)
            .map(|i| {
                let w = if i == 0 || i == n {
                    1.0
                } else if i % 2 == 1 {
                    4.0
                } else {
                    2.0
                };
                w * s.area(p0 + i as f64 * h)
            })
            .sum::<f64>()
            * h
            / 3.0
            / s.rho;
        let b = s.pressure_flux(p1);
        assert!((b - simpson).abs() < 1e-11 * b.abs(), "{b} vs {simpson}");
    }

    #[test]
    fn wave_speed_is_pwv_scaled_at_reference() {
        let s = section();
        let c = s.wave_speed(s.consts.p_ref_pa);
        let gp = s.consts.g_prime(s.consts.p_ref_pa);
        assert!((c - s.pwv_m_s / gp.sqrt()).abs() < 1e-12);
    }
}
