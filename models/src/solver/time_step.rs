//! The adaptive time step: one global step limited by the CFL condition, chosen from the
//! fastest characteristic speed each vessel has shown, kept from cycle to cycle while the
//! Courant number stays near its target, and the checks at output samples that measure those
//! speeds.

use super::discretisation::with_law;
use super::grid::VesselGrid;
use super::law::PointLaw;
use super::{Solver, SolverConfig};
use crate::SolverError;

/// The time step in use and the speeds it is chosen from.
pub(super) struct TimeStep {
    /// Per vessel: the largest |alpha u| + c~ seen since the last reset, m/s.
    pub max_speed: Vec<f64>,
    /// The step (s) and the steps per output sample, once chosen.
    pub dt: Option<(f64, usize)>,
}

impl TimeStep {
    /// No step chosen yet, no speeds seen.
    pub fn new(vessels: usize) -> Self {
        Self {
            max_speed: vec![0.0; vessels],
            dt: None,
        }
    }

    /// Time step for the coming cycle and the number of steps per output sample. The step is
    /// kept from cycle to cycle (a changing step would perturb the periodic state) unless the
    /// last cycle's Courant number exceeded the target by more than 5%.
    pub fn choose(&mut self, grids: &[VesselGrid], cfg: &SolverConfig, period: f64) -> (f64, usize) {
        if let Some((dt, m)) = self.dt {
            let courant = grids
                .iter()
                .zip(&self.max_speed)
                .map(|(g, &c)| c * dt / g.dx_step())
                .fold(0.0, f64::max);
            if courant <= 1.05 * cfg.cfl {
                return (dt, m);
            }
        }
        let chosen = self.fresh(grids, cfg, period);
        self.dt = Some(chosen);
        chosen
    }

    /// A fresh step from the speeds seen so far: the largest with Courant number at most
    /// `cfg.cfl` that puts a whole number of steps into every output sample.
    pub fn fresh(&self, grids: &[VesselGrid], cfg: &SolverConfig, period: f64) -> (f64, usize) {
        let dt_cfl = grids
            .iter()
            .zip(&self.max_speed)
            .map(|(g, &c)| g.dx_step() / c)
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
            let courant = speed * dt / g.dx_step();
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
