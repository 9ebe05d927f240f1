//! Settings of the forward solver ([`SolverConfig`]) and where its first cycle starts from
//! ([`InitialState`]).

use serde::{Deserialize, Serialize};

use super::GridMode;
use crate::SolverError;
use crate::tree::Tree;
use crate::tube_law::TubeLaw;

/// Finest accepted `dx_max_m`, m (0.05 mm; a reymond8 solve at 0.25 mm already takes ~1 min).
pub const MIN_DX_M: f64 = 5e-5;
/// Coarsest accepted `dx_max_m`, m (a cell longer than this resolves no pulse wave).
pub const MAX_DX_M: f64 = 0.05;
/// Most output samples per cycle.
pub const MAX_SAMPLES: usize = 100_000;
/// Most cycles.
pub const MAX_CYCLES: usize = 1000;

/// Settings of the forward solver.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct SolverConfig {
    /// Target Courant number (max over cells of (|u| + c) dt / dx), in (0, 1].
    pub cfl: f64,
    /// Largest cell size, m (see [`GridMode`]).
    pub dx_max_m: f64,
    /// How cell sizes vary between vessels.
    pub grid: GridMode,
    /// Fewest cells in a vessel.
    pub min_cells: usize,
    /// Largest change of the reference area across one cell, as |ln(A_distal / A_proximal)|
    /// over the vessel divided by its cells. A vessel that tapers faster than this on its
    /// wave-speed or uniform grid gets more cells, and is advanced in local steps so that the
    /// global time step stays what its original grid allowed (the ophthalmic arteries taper
    /// 4:1 in 11 mm: 4 cells on the default grid, 14 with 0.1). `None`: no refinement (a
    /// settings file turns it off with a value above every taper, such as 10).
    pub max_taper_per_cell: Option<f64>,
    /// For [`GridMode::WaveSpeed`]: the wave speed at which a cell is `dx_max_m` long, m/s.
    /// `None` takes the slowest vessel of the tree (dx_max there). A fixed value keeps the
    /// number of cells per wavelength of a reference network when a patient's arteries are
    /// stiffer or softer (the cohort uses the reference `reymond96`'s slowest speed).
    pub wave_speed_reference_m_s: Option<f64>,
    /// Output samples per cycle.
    pub samples_per_cycle: usize,
    /// Periodicity tolerance: cycle-to-cycle RMS of midpoint pressure, mmHg.
    pub tolerance_mmhg: f64,
    /// Fewest cycles to run.
    pub min_cycles: usize,
    /// Most cycles to run before giving up.
    pub max_cycles: usize,
    /// Warm start: first converge on a grid this many times coarser (to `warm_start_tolerance_mmhg`),
    /// then interpolate onto the real grid. 1 = start from the steady state directly.
    pub warm_start_coarsening: usize,
    /// Periodicity tolerance of the coarse warm-start run, mmHg.
    pub warm_start_tolerance_mmhg: f64,
    /// Where the first cycle starts from.
    pub initial_state: InitialState,
    /// Accelerate convergence by extrapolating the slowest transient between cycles.
    pub extrapolate: bool,
    /// What is continuous where two or more vessels meet.
    pub junction_pressure: JunctionPressure,
}

/// The pressure condition at a junction of two or more vessels (a node with one vessel end,
/// the inlet or a terminal Windkessel, always joins by static pressure).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum JunctionPressure {
    /// Static pressure P is the same in every vessel end (the paper's and most 1-D codes').
    #[default]
    Static,
    /// Total pressure P + rho u^2 / 2 is the same in every vessel end, and Windkessels at the
    /// junction see it: energy flux is conserved through the junction.
    Total,
}

/// The state the first cycle starts from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum InitialState {
    /// The linear transmission-line periodic solution at t = 0 (close to the nonlinear
    /// periodic state: fewer cycles to converge).
    #[default]
    Linear,
    /// The steady mean-flow (Poiseuille) solution.
    Steady,
}

impl Default for SolverConfig {
    fn default() -> Self {
        Self {
            cfl: 0.9,
            dx_max_m: 1e-3,
            grid: GridMode::Uniform,
            min_cells: 1,
            max_taper_per_cell: Some(0.1),
            wave_speed_reference_m_s: None,
            samples_per_cycle: 500,
            tolerance_mmhg: 0.1,
            min_cycles: 2,
            max_cycles: 40,
            warm_start_coarsening: 4,
            warm_start_tolerance_mmhg: 0.2,
            initial_state: InitialState::Linear,
            extrapolate: true,
            junction_pressure: JunctionPressure::Static,
        }
    }
}

impl SolverConfig {
    /// The wave-speed grid with cells `dx_max_m` long where the wave is as slow as in
    /// `reference`'s slowest vessel (at its reference pressure), other settings default: a
    /// stiffer patient's tree then gets proportionally longer cells (the same resolution of
    /// each wave) rather than more of them.
    pub fn wave_speed_grid(reference: &Tree) -> Self {
        let p_ref = reference.reference_pressure();
        let c_min = (0..reference.vessels.len())
            .map(|i| reference.section(i, 0.0).wave_speed(p_ref))
            .fold(f64::INFINITY, f64::min);
        Self {
            grid: GridMode::WaveSpeed,
            wave_speed_reference_m_s: Some(c_min),
            ..Default::default()
        }
    }

    /// Checks every setting's range.
    pub(super) fn validate(&self) -> Result<(), SolverError> {
        let bad = |field, value, expected| Err(SolverError::Config { field, value, expected });
        if !(self.cfl > 0.0 && self.cfl <= 1.0) {
            return bad("cfl", self.cfl, "must lie in (0, 1]");
        }
        if let Some(c) = self.wave_speed_reference_m_s
            && !(c > 0.0 && c.is_finite())
        {
            return bad("wave_speed_reference_m_s", c, "must be positive");
        }
        if !(MIN_DX_M..=MAX_DX_M).contains(&self.dx_max_m) {
            return bad(
                "dx_max_m",
                self.dx_max_m,
                "must lie in [5e-5, 0.05] m (0.05 to 50 mm: finer runs for hours, coarser resolves no wave)",
            );
        }
        if let Some(t) = self.max_taper_per_cell
            && !(t > 0.0 && t.is_finite())
        {
            return bad(
                "max_taper_per_cell",
                t,
                "must be positive (default 0.1; a value above the steepest taper, such as 10, refines nothing)",
            );
        }
        if self.min_cells < 1 {
            return bad("min_cells", self.min_cells as f64, "must be at least 1");
        }
        if !(4..=MAX_SAMPLES).contains(&self.samples_per_cycle) {
            return bad(
                "samples_per_cycle",
                self.samples_per_cycle as f64,
                "must lie in [4, 100000]",
            );
        }
        if self.tolerance_mmhg.is_nan() || self.tolerance_mmhg <= 0.0 {
            return bad("tolerance_mmhg", self.tolerance_mmhg, "must be positive");
        }
        if self.warm_start_coarsening < 1 {
            return bad(
                "warm_start_coarsening",
                self.warm_start_coarsening as f64,
                "must be at least 1",
            );
        }
        if self.min_cycles < 2 || self.max_cycles < self.min_cycles || self.max_cycles > MAX_CYCLES {
            return bad(
                "max_cycles",
                self.max_cycles as f64,
                "need 2 <= min_cycles <= max_cycles <= 1000",
            );
        }
        Ok(())
    }
}
