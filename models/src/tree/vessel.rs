//! Vessels and the blood in them: fluid constants ([`Blood`], [`Profile`]) and one vessel's
//! geometry ([`Vessel`]).

use super::Wall;

/// Blood density and viscosity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Blood {
    /// Density rho, kg/m^3.
    pub density_kg_m3: f64,
    /// Dynamic viscosity mu, Pa s.
    pub viscosity_pa_s: f64,
}

/// Velocity profile constants of the 1-D model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Profile {
    /// Momentum-flux coefficient alpha.
    pub alpha: f64,
    /// Profile exponent gamma.
    pub gamma: f64,
}

impl Profile {
    /// Friction coefficient K_R = 2 (gamma + 2) pi mu / rho, m^2/s: the momentum source is
    /// -K_R Q / A (gamma = 2: Poiseuille, 8 mu u / (rho R^2)).
    pub fn friction_m2_s(&self, blood: &Blood) -> f64 {
        2.0 * (self.gamma + 2.0) * std::f64::consts::PI * blood.viscosity_pa_s / blood.density_kg_m3
    }
}

/// One validated vessel.
#[derive(Debug, Clone, PartialEq)]
pub struct Vessel {
    /// Id from the file.
    pub id: u32,
    /// Anatomical name.
    pub name: String,
    /// Length L, m.
    pub length_m: f64,
    /// Reference radius at x = 0, m.
    pub radius_proximal_m: f64,
    /// Reference radius at x = L, m.
    pub radius_distal_m: f64,
    /// Wall parameters.
    pub wall: Wall,
    /// Indices (into [`Tree::vessels`](super::Tree::vessels)) of the daughters.
    pub daughters: Vec<usize>,
}

impl Vessel {
    /// Reference radius at position x (linear taper), m.
    pub fn radius_at(&self, x_m: f64) -> f64 {
        let w = (x_m / self.length_m).clamp(0.0, 1.0);
        self.radius_proximal_m + w * (self.radius_distal_m - self.radius_proximal_m)
    }

    /// Reference area at position x, m^2.
    pub fn area_at(&self, x_m: f64) -> f64 {
        let r = self.radius_at(x_m);
        std::f64::consts::PI * r * r
    }
}
