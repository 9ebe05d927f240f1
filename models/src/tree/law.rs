//! The tube law of a tree: its global law ([`LawKind`]), each vessel's wall ([`Wall`]), and
//! the cross-section they give at a point of a vessel ([`Tree::section`]).

use super::Tree;
use crate::tube_law::{ElasticSection, ReymondConstants, ReymondSection, Section};

/// Wall properties of one vessel, matching the tree's tube law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Wall {
    /// Reymond law: pulse wave velocity at the reference pressure, m/s.
    Reymond {
        /// PWV at p_ref, m/s.
        pwv_m_s: f64,
    },
    /// Linear elastic law: Young's modulus (Pa) and wall thickness (m).
    Elastic {
        /// Young's modulus E, Pa.
        youngs_modulus_pa: f64,
        /// Wall thickness h0, m.
        wall_thickness_m: f64,
    },
}

/// The tube law of a tree with its global constants.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LawKind {
    /// Reymond 2009 law.
    Reymond(ReymondConstants),
    /// Linear elastic law with the external pressure, Pa.
    Elastic {
        /// External pressure, Pa.
        external_pressure_pa: f64,
    },
}

impl Tree {
    /// The cross-section of vessel `vessel` (index) at distance `x_m` from its proximal end.
    pub fn section(&self, vessel: usize, x_m: f64) -> Section {
        let v = &self.vessels[vessel];
        let a_ref = v.area_at(x_m);
        let rho = self.blood.density_kg_m3;
        match (self.law, v.wall) {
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

    /// Reference pressure of the tree's law (where radii are given), Pa.
    pub fn reference_pressure(&self) -> f64 {
        match self.law {
            LawKind::Reymond(c) => c.p_ref_pa,
            LawKind::Elastic { external_pressure_pa } => external_pressure_pa,
        }
    }
}
