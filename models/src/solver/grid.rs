//! Spatial discretisation: cells per vessel and the reference geometry at cell centres and
//! faces.

use serde::{Deserialize, Serialize};

use crate::tree::Vessel;

/// How cell sizes are chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum GridMode {
    /// dx <= dx_max in every vessel.
    #[default]
    Uniform,
    /// dx ~ dx_max c_v / c_min: the same number of cells per wavelength in every vessel
    /// (dx_max in the slowest vessel), so the Courant number is nearly uniform. The cell count
    /// is rounded to the nearest integer, so a cell may be up to 1.5 times that size.
    WaveSpeed,
}

/// Finite-volume grid of one vessel: `cells` cells of width `dx` on [0, L].
#[derive(Debug, Clone)]
pub struct VesselGrid {
    /// Number of cells.
    pub cells: usize,
    /// Cell width, m.
    pub dx: f64,
    /// The cell length that limits the global time step here, m: `dx`, or for a vessel given
    /// more cells for its taper ([`super::SolverConfig::max_taper_per_cell`]), the length of
    /// the cells it had before; such a vessel takes as many local steps per global step as its
    /// shorter cells need.
    pub dx_step: f64,
    /// Reference area at cell centres, m^2.
    pub a_ref_cell: Vec<f64>,
    /// 1 / A_ref at cell centres.
    pub inv_a_ref_cell: Vec<f64>,
    /// Taper rate dA_ref/dx / A_ref at cell centres, 1/m.
    pub tau_cell: Vec<f64>,
    /// Reference area at the cells' faces (cells + 1 values), m^2.
    pub a_ref_face: Vec<f64>,
    /// 1 / A_ref at faces.
    pub inv_a_ref_face: Vec<f64>,
    /// Taper rate at faces, 1/m.
    pub tau_face: Vec<f64>,
}

impl VesselGrid {
    /// Grid of `cells` uniform cells on the vessel.
    pub fn new(vessel: &Vessel, cells: usize) -> Self {
        let l = vessel.length_m;
        let dx = l / cells as f64;
        let dr = (vessel.radius_distal_m - vessel.radius_proximal_m) / l;
        let tau = |x: f64| 2.0 * dr / vessel.radius_at(x);
        let centres: Vec<f64> = (0..cells).map(|i| (i as f64 + 0.5) * dx).collect();
        let faces: Vec<f64> = (0..=cells).map(|j| j as f64 * dx).collect();
        let a_ref_cell: Vec<f64> = centres.iter().map(|&x| vessel.area_at(x)).collect();
        let a_ref_face: Vec<f64> = faces.iter().map(|&x| vessel.area_at(x)).collect();
        Self {
            cells,
            dx,
            dx_step: dx,
            inv_a_ref_cell: a_ref_cell.iter().map(|a| 1.0 / a).collect(),
            inv_a_ref_face: a_ref_face.iter().map(|a| 1.0 / a).collect(),
            a_ref_cell,
            tau_cell: centres.iter().map(|&x| tau(x)).collect(),
            a_ref_face,
            tau_face: faces.iter().map(|&x| tau(x)).collect(),
        }
    }

    /// Whether the vessel has more cells than the global time step resolves (it takes local
    /// steps when the step needs more than one).
    pub fn is_refined(&self) -> bool {
        self.dx_step > self.dx
    }
}
