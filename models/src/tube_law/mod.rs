//! Tube laws: the pressure-area relation of a vessel cross-section.
//!
//! Two laws, one file each: [`reymond`] (Reymond et al. 2009, closed form of the paper's
//! App. C) and [`elastic`] (the linear-elastic law of Boileau et al. 2015 / openBF).
//! [`Section`] picks the right one for a point of a [`crate::Tree`].

pub mod elastic;
pub mod reymond;
pub mod table;

pub use elastic::ElasticSection;
pub use reymond::{ReymondConstants, ReymondSection};
pub use table::ReymondTable;

use crate::tree::{LawKind, Tree, Wall};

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

/// The tube law at one point of a tree.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Section {
    /// Reymond law.
    Reymond(ReymondSection),
    /// Linear elastic law.
    Elastic(ElasticSection),
}

impl Section {
    /// The cross-section of vessel `vessel` (index) at distance `x_m` from its proximal end.
    pub fn of(tree: &Tree, vessel: usize, x_m: f64) -> Self {
        let v = &tree.vessels[vessel];
        let a_ref = v.area_at(x_m);
        let rho = tree.blood.density_kg_m3;
        match (tree.law, v.wall) {
            (LawKind::Reymond(consts), Wall::Reymond { pwv_m_s }) => Section::Reymond(ReymondSection {
                consts,
                a_ref_m2: a_ref,
                pwv_m_s,
                rho,
            }),
            (
                LawKind::Elastic { external_pressure_pa },
                Wall::Elastic {
                    youngs_modulus_pa,
                    wall_thickness_m,
                },
            ) => Section::Elastic(ElasticSection::new(
                a_ref,
                youngs_modulus_pa,
                wall_thickness_m,
                external_pressure_pa,
                rho,
            )),
            _ => unreachable!("Tree::from_spec guarantees walls match the law"),
        }
    }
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
