//! Tube laws: the pressure-area relation of a vessel cross-section.
//!
//! Two laws, one file each: [`reymond`] (Reymond et al. 2009, closed form of the paper's
//! App. C) and [`elastic`] (the linear-elastic law of Boileau et al. 2015 / openBF).
//! [`Section`] holds either. This module only knows A(P): the tree builds the section at a
//! point of one of its vessels (`Tree::section`).

pub mod elastic;
pub mod reymond;
pub mod table;

pub use elastic::ElasticSection;
pub use reymond::{ReymondConstants, ReymondSection};
pub use table::ReymondTable;

/// A pressure-area relation A(P) with its derivative and inverse.
pub trait TubeLaw {
    /// Lumen area at transmural pressure `p_pa`, m^2.
    fn area(&self, p_pa: f64) -> f64;
    /// Area compliance dA/dP at `p_pa`, m^2/Pa.
    fn compliance(&self, p_pa: f64) -> f64;
    /// Inverse: the pressure at which the lumen area is `a_m2`, Pa.
    fn pressure(&self, a_m2: f64) -> f64;
    /// Blood density used by the law, kg/m^3.
    fn density(&self) -> f64;
    /// Local wave speed c = sqrt(A / (rho dA/dP)) at `p_pa`, m/s.
    fn wave_speed(&self, p_pa: f64) -> f64 {
        (self.area(p_pa) / (self.density() * self.compliance(p_pa))).sqrt()
    }
    /// Characteristic impedance rho c / A at `p_pa`, Pa s/m^3.
    fn characteristic_impedance(&self, p_pa: f64) -> f64 {
        self.density() * self.wave_speed(p_pa) / self.area(p_pa)
    }
    /// B = (1/rho) int_{P0}^{P} A(p) dp, the pressure part of the momentum flux, m^4/s^2
    /// (P0 the law's reference pressure).
    fn pressure_flux(&self, p_pa: f64) -> f64;
}

/// The tube law at one cross-section: either law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Section {
    /// Reymond law.
    Reymond(ReymondSection),
    /// Linear elastic law.
    Elastic(ElasticSection),
}

impl TubeLaw for Section {
    fn area(&self, p: f64) -> f64 {
        match self {
            Section::Reymond(s) => s.area(p),
            Section::Elastic(s) => s.area(p),
        }
    }
    fn compliance(&self, p: f64) -> f64 {
        match self {
            Section::Reymond(s) => s.compliance(p),
            Section::Elastic(s) => s.compliance(p),
        }
    }
    fn pressure(&self, a: f64) -> f64 {
        match self {
            Section::Reymond(s) => s.pressure(a),
            Section::Elastic(s) => s.pressure(a),
        }
    }
    fn density(&self) -> f64 {
        match self {
            Section::Reymond(s) => s.rho,
            Section::Elastic(s) => s.rho,
        }
    }
    fn pressure_flux(&self, p: f64) -> f64 {
        match self {
            Section::Reymond(s) => s.pressure_flux(p),
            Section::Elastic(s) => s.pressure_flux(p),
        }
    }
}
