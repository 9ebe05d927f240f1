//! The adaptive time step: one global step limited by the CFL condition, chosen from the
//! fastest characteristic speed each vessel has shown, kept from cycle to cycle while the
//! Courant number stays near its target; the local steps of vessels refined for their taper
//! (as many as their shorter cells need at that step); and the checks at output samples that
//! measure those speeds.

use super::discretisation::with_law;
use super::grid::VesselGrid;
use super::law::PointLaw;
use super::local_steps::{LocalGroup, local_groups};
use super::{Solver, SolverConfig};
use crate::SolverError;
use crate::tree::Tree;

/// The time step in use and the speeds it is chosen from.
pub(super) struct TimeStep {
    /// Per vessel: the largest |alpha u| + c~ seen since the last reset, m/s.
    pub max_speed: Vec<f64>,
    /// The step (s) and the steps per output sample, once chosen.
    pub dt: Option<(f64, usize)>,
    /// Per vessel: local steps per global step (1, or more in a refined vessel whose cells
    /// need them at the current step).
    pub substeps: Vec<usize>,
    /// Per node: local steps per global step (1 where no vessel takes local steps).
    pub node_substeps: Vec<usize>,
    /// The vessels in local steps, by their number of local steps.
    pub groups: Vec<LocalGroup>,
}

impl TimeStep {
    /// No step chosen yet, no speeds seen.
    pub fn new(tree: &Tree) -> Self {
        Self {
            max_speed: vec![0.0; tree.vessels.len()],
            dt: None,
            substeps: vec![1; tree.vessels.len()],
            node_substeps: vec![1; tree.nodes().len()],
            groups: Vec::new(),
        }
    }

    /// Time step for the coming cycle and the number of steps per output sample. The step is
    /// kept from cycle to cycle (a changing step would perturb the periodic state) unless the
    /// last cycle's Courant number exceeded the target by more than 5%.
    pub fn choose(&mut self, grids: &[VesselGrid], cfg: &SolverConfig, period: f64, tree: &Tree) -> (f64, usize) {
        if let Some((dt, m)) = self.dt {
            let courant = grids
                .iter()
                .zip(&self.max_speed)
                .map(|(g, &c)| c * dt / g.dx_step)
                .fold(0.0, f64::max);
            if courant <= 1.05 * cfg.cfl {
                self.set_substeps(grids, cfg, tree, true);
                return (dt, m);
            }
        }
        let chosen = self.fresh(grids, cfg, period);
        self.set(chosen, grids, cfg, tree);
        chosen
    }

    /// Uses step `chosen` (from [`TimeStep::fresh`]) from now on.
    pub fn set(&mut self, chosen: (f64, usize), grids: &[VesselGrid], cfg: &SolverConfig, tree: &Tree) {
        self.dt = Some(chosen);
        self.set_substeps(grids, cfg, tree, false);
    }

    /// Each refined vessel's local steps: the fewest that keep its Courant number at most
    /// `cfg.cfl` at the current step; with `keep`, never fewer than before (a changing number
    /// perturbs the periodic state as a changing step would; the first sample after a change
    /// then averages end faces a quarter of the change off t^n). Vessels in local steps that
    /// meet at a node take the same number.
    fn set_substeps(&mut self, grids: &[VesselGrid], cfg: &SolverConfig, tree: &Tree, keep: bool) {
        let Some((dt, _)) = self.dt else { return };
        for ((k, g), &c) in self.substeps.iter_mut().zip(grids).zip(&self.max_speed) {
            if g.is_refined() {
                let needed = ((c * dt / (cfg.cfl * g.dx)).ceil() as usize).max(1);
                *k = if keep { needed.max(*k) } else { needed };
            }
        }
        (self.node_substeps, self.groups) = local_groups(tree, &mut self.substeps);
    }

    /// Cell updates per global step.
    pub fn updates_per_step(&self, grids: &[VesselGrid]) -> usize {
        grids.iter().zip(&self.substeps).map(|(g, k)| g.cells * k).sum()
    }

    /// A fresh step from the speeds seen so far: the largest with Courant number at most
    /// `cfg.cfl` that puts a whole number of steps into every output sample.
    pub fn fresh(&self, grids: &[VesselGrid], cfg: &SolverConfig, period: f64) -> (f64, usize) {
        let dt_cfl = grids
            .iter()
            .zip(&self.max_speed)
            .map(|(g, &c)| g.dx_step / c)
            .fold(f64::INFINITY, f64::min)
            * cfg.cfl;
        let s = cfg.samples_per_cycle;
        let m = ((period / (s as f64 * dt_cfl)).ceil() as usize).max(1);
        (period / (m * s) as f64, m)
    }
}

impl Solver<'_> {
    /// Finite, positive states and the Courant number (run at output samples).
    pub(super) fn check_states(&mut self, t: f64, dt: f64, cycle: usize) -> Result<(), SolverError> {
        for v in 0..self.disc.grids.len() {
            let (g, st) = (&self.disc.grids[v], &self.state.vessels[v]);
            let speed = with_law!(self.disc, v, |law| {
                let mut speed: f64 = 0.0;
                for i in 0..g.cells {
                    let (a, q, p) = (st.a[i], st.q[i], st.p[i]);
                    if !(a > 0.0 && a.is_finite() && q.is_finite() && p.is_finite()) {
                        return Err(SolverError::NonFinite {
                            vessel: self.tree.vessels[v].id,
                            time_s: t,
                            cycle,
                            what: format!("cell {i}: A = {a}, Q = {q}, P = {p}"),
                        });
                    }
                    let u = q / a;
                    let c2 = law.c2(a, p, g.a_ref_cell[i]);
                    let ct = (c2 + self.disc.flow.alpha * (self.disc.flow.alpha - 1.0) * u * u).sqrt();
                    speed = speed.max((self.disc.flow.alpha * u).abs() + ct);
                }
                speed
            });
            let courant = speed * dt / (g.dx * self.clock.substeps[v] as f64);
            if courant > 1.0 {
                return Err(SolverError::Cfl {
                    vessel: self.tree.vessels[v].id,
                    courant,
                    limit: 1.0,
                    time_s: t,
                });
            }
            self.clock.max_speed[v] = self.clock.max_speed[v].max(speed);
        }
        Ok(())
    }
}
