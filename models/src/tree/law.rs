//! The tube law of a tree: its global law ([`LawKind`]) and each vessel's wall ([`Wall`]).

use crate::tube_law::ReymondConstants;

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
