//! Linear elastic tube law of Boileau et al. 2015 (IJNMBE 31(10) e02732) and openBF:
//!
//! P = P_ext + beta (sqrt(A) - sqrt(A0)) / A0,  beta = (4/3) sqrt(pi) E h0,
//!
//! closed form in both directions.

use super::TubeLaw;

/// The elastic law at one cross-section.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ElasticSection {
    /// Area at the external pressure, m^2.
    pub a0_m2: f64,
    /// beta = (4/3) sqrt(pi) E h0, Pa m.
    pub beta_pa_m: f64,
    /// External pressure, Pa.
    pub p_ext_pa: f64,
    /// Blood density, kg/m^3.
    pub rho: f64,
}

impl ElasticSection {
    /// Builds the section from Young's modulus E and wall thickness h0.
    pub fn new(a0_m2: f64, youngs_modulus_pa: f64, wall_thickness_m: f64, p_ext_pa: f64, rho: f64) -> Self {
        let beta = 4.0 / 3.0 * std::f64::consts::PI.sqrt() * youngs_modulus_pa * wall_thickness_m;
        Self {
            a0_m2,
            beta_pa_m: beta,
            p_ext_pa,
            rho,
        }
    }
}

impl TubeLaw for ElasticSection {
    fn area(&self, p: f64) -> f64 {
        let s = (p - self.p_ext_pa) * self.a0_m2 / self.beta_pa_m + self.a0_m2.sqrt();
        s * s
    }
    fn compliance(&self, p: f64) -> f64 {
        2.0 * self.area(p).sqrt() * self.a0_m2 / self.beta_pa_m
    }
    fn pressure(&self, a: f64) -> f64 {
        self.p_ext_pa + self.beta_pa_m * (a.sqrt() - self.a0_m2.sqrt()) / self.a0_m2
    }
    fn density(&self) -> f64 {
        self.rho
    }
    fn pressure_flux(&self, p: f64) -> f64 {
        let a = self.area(p);
        self.beta_pa_m / (3.0 * self.rho * self.a0_m2) * (a * a.sqrt() - self.a0_m2 * self.a0_m2.sqrt())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_derivative() {
        let s = ElasticSection::new(2.2e-5, 7e5, 3e-4, 0.0, 1060.0);
        for p in [-2000.0, 0.0, 5000.0, 12000.0, 20000.0] {
            assert!((s.pressure(s.area(p)) - p).abs() < 1e-9);
            let h = 1e-2;
            let fd = (s.area(p + h) - s.area(p - h)) / (2.0 * h);
            assert!((fd - s.compliance(p)).abs() < 1e-7 * s.compliance(p));
        }
        assert!((s.area(0.0) - s.a0_m2).abs() < 1e-15 * s.a0_m2);
    }
}
