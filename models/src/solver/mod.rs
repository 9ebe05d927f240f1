//! The nonlinear 1-D forward solver.
//!
//! Each vessel is discretised by cell-centred finite volumes and advanced with the two-step
//! Lax-Wendroff scheme (`step.rs`); vessel ends meet at junctions solved by Newton's method on
//! characteristics + mass + pressure (`junction.rs`, or total pressure: `total_pressure.rs`); outlets are three-element Windkessels
//! (`windkessel.rs`); the inflow is prescribed. One global time step, limited by the CFL
//! condition, advances all vessels. Cycles are repeated until the cycle-to-cycle RMS change of
//! the pressure at every vessel midpoint falls below a tolerance.
//!
//! A [`Solver`] holds its fixed discretisation (grids, wall laws, probes:
//! `discretisation.rs`), its evolving state (`state.rs`), its adaptive time step
//! (`time_step.rs`) and the scratch space of one step of the network (`network.rs`); the
//! periodic driver (`periodic.rs`, with `warm_start.rs`) runs it to a [`Solution`].

mod config;
mod discretisation;
pub mod grid;
mod junction;
mod law;
mod local_steps;
mod network;
mod periodic;
mod report;
mod solution;
mod state;
mod step;
mod time_step;
mod total_pressure;
mod warm_start;
mod windkessel;

pub use config::{InitialState, JunctionPressure, SolverConfig};
pub use grid::{GridMode, VesselGrid};
pub use report::{SolveReport, waveforms_csv};
pub use solution::{CycleReport, Probe, Solution, Trace, VolumeBudget};

use crate::SolverError;
use crate::tree::Tree;
use discretisation::Discretisation;
use network::Scratch;
use state::State;
use time_step::TimeStep;

/// Forward solver for one tree.
pub struct Solver<'t> {
    tree: &'t Tree,
    cfg: SolverConfig,
    disc: Discretisation,
    state: State,
    clock: TimeStep,
    scratch: Scratch,
    /// Per outlet: the inflow pulse's scaling of its wave correction (1 where it has none).
    wave_scale: Vec<f64>,
}

impl<'t> Solver<'t> {
    /// Builds grids and the initial state (see [`InitialState`]).
    pub fn new(tree: &'t Tree, cfg: &SolverConfig) -> Result<Self, SolverError> {
        cfg.validate()?;
        tree.check_wave_periods()?;
        let disc = Discretisation::new(tree, cfg);
        let mut solver = Self {
            tree,
            cfg: cfg.clone(),
            state: State::new(tree, &disc.grids),
            disc,
            clock: TimeStep::new(tree),
            scratch: Scratch::new(tree.vessels.len()),
            wave_scale: tree.wave_scales(),
        };
        solver.state.initialise(
            tree,
            &solver.disc.grids,
            solver.cfg.initial_state,
            &solver.wave_scale,
            &mut solver.clock.max_speed,
        );
        Ok(solver)
    }

    /// Grids of all vessels.
    pub fn grids(&self) -> &[VesselGrid] {
        &self.disc.grids
    }
}
