//! The periodic driver: cycles are repeated until the cycle-to-cycle RMS change of the
//! pressure at every vessel midpoint falls below the tolerance, with retries at a smaller
//! time step and, without a warm start, extrapolation of the slowest transient.

use std::time::Instant;

use super::Solver;
use super::solution::{CycleReport, Solution, Trace, VolumeBudget};
use super::state::State;
use crate::SolverError;
use crate::units::pa_to_mmhg;

impl Solver<'_> {
    /// Runs cycles until periodic. `on_cycle` is called after every cycle; returning false
    /// interrupts the run.
    pub fn run_periodic(&mut self, on_cycle: &mut dyn FnMut(&CycleReport) -> bool) -> Result<Solution, SolverError> {
        let start = Instant::now();
        let period = self.tree.inflow.period_s();
        let samples = self.cfg.samples_per_cycle;
        let n_probes = self.disc.probes.len();
        let mid: Vec<usize> = (0..self.tree.vessels.len())
            .map(|v| {
                self.disc
                    .probes
                    .iter()
                    .position(|p| p.vessel == v && p.label == "mid")
                    .unwrap()
            })
            .collect();
        let mut prev_mid: Option<Vec<Vec<f64>>> = None;
        let (mut total_steps, mut cell_updates) = (0usize, 0u64);
        if self.cfg.warm_start_coarsening > 1 {
            let (steps, updates) = self.warm_start()?;
            total_steps += steps;
            cell_updates += updates;
        }
        let cells: Vec<usize> = self.disc.grids.iter().map(|g| g.cells).collect();
        let mut cycle = 0;
        let mut starts: Vec<Vec<f64>> = Vec::new();
        loop {
            cycle += 1;
            // Extrapolation pays off over many cycles (the coarse warm start, or a run without
            // one); after a warm start the fine run needs only two or three cycles.
            if self.cfg.extrapolate && self.cfg.warm_start_coarsening == 1 {
                extrapolate_slow_mode(&mut self.state, &mut starts);
            }
            // A cycle whose Courant number exceeds 1, or that fails numerically (an instability
            // between two CFL checks), is rerun from its start with a 20% smaller time step
            // (the step is chosen from the speeds seen so far, which a stiffer systole can
            // exceed); after three retries the error is returned.
            let snapshot = self.state.to_vector();
            let mut retries = 0;
            let (dt, steps, traces, mut budget, speeds_before) = loop {
                let (dt, m) = self.clock.choose(&self.disc.grids, &self.cfg, period, self.tree);
                let steps = m * samples;
                let mut traces = vec![
                    Trace {
                        p_pa: vec![0.0; samples],
                        q_m3_s: vec![0.0; samples],
                        a_m2: vec![0.0; samples]
                    };
                    n_probes
                ];
                let mut budget = VolumeBudget::empty(self.tree);
                budget.stored_start_m3 = self.state.stored_volume(&self.disc.grids);
                let speeds_before = std::mem::replace(&mut self.clock.max_speed, vec![0.0; self.disc.grids.len()]);
                let mut result = Ok(());
                for step in 0..steps {
                    let t = step as f64 * dt;
                    let sample = (step % m == 0).then_some(step / m);
                    result = self.step(t, dt, cycle, sample, &mut traces, &mut budget);
                    if result.is_err() {
                        break;
                    }
                }
                match result {
                    Ok(()) => break (dt, steps, traces, budget, speeds_before),
                    Err(SolverError::Cfl { .. } | SolverError::Junction { .. } | SolverError::NonFinite { .. })
                        if retries < 3 =>
                    {
                        retries += 1;
                        total_steps += steps;
                        self.state.set_from_vector(&snapshot);
                        self.clock.max_speed = speeds_before.iter().map(|c| c / 0.8).collect();
                        let fresh = self.clock.fresh(&self.disc.grids, &self.cfg, period);
                        self.clock.set(fresh, &self.disc.grids, &self.cfg, self.tree);
                    }
                    Err(e) => return Err(e),
                }
            };
            if cycle == 1 && self.cfg.warm_start_coarsening == 1 {
                // The first cycle's speeds include the start-up transient; keep the estimate.
                self.clock
                    .max_speed
                    .iter_mut()
                    .zip(&speeds_before)
                    .for_each(|(c, b)| *c = c.max(*b));
            }
            total_steps += steps;
            cell_updates += (steps * self.clock.updates_per_step(&self.disc.grids)) as u64;
            budget.stored_end_m3 = self.state.stored_volume(&self.disc.grids);
            let mid_now: Vec<Vec<f64>> = mid.iter().map(|&k| traces[k].p_pa.clone()).collect();
            let rms = match &prev_mid {
                None => f64::NAN,
                Some(prev) => prev
                    .iter()
                    .zip(&mid_now)
                    .map(|(a, b)| {
                        let ss: f64 = a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum();
                        pa_to_mmhg((ss / samples as f64).sqrt())
                    })
                    .fold(0.0, f64::max),
            };
            prev_mid = Some(mid_now);
            if !on_cycle(&CycleReport {
                cycle,
                rms_mmhg: rms,
                dt_s: dt,
            }) {
                return Err(SolverError::Interrupted { cycles: cycle });
            }
            let done = cycle >= self.cfg.min_cycles && rms < self.cfg.tolerance_mmhg;
            if done || cycle >= self.cfg.max_cycles {
                if !done {
                    return Err(SolverError::NotPeriodic {
                        cycles: cycle,
                        rms_mmhg: rms,
                        tol_mmhg: self.cfg.tolerance_mmhg,
                    });
                }
                return Ok(Solution {
                    period_s: period,
                    cycles: cycle,
                    rms_mmhg: rms,
                    dt_s: dt,
                    steps_per_cycle: steps,
                    total_steps,
                    cells,
                    cell_updates,
                    wall_time_s: start.elapsed().as_secs_f64(),
                    time_s: (0..samples).map(|i| i as f64 * period / samples as f64).collect(),
                    probes: self.disc.probes.clone(),
                    traces,
                    budget,
                });
            }
        }
    }
}

/// Cycle-start extrapolation of the slowest transient. The periodic state x* is the fixed
/// point of the one-cycle map; near it the changes d_k = x_k - x_{k-1} of the cycle-start
/// states shrink by a nearly constant ratio r (the slow Windkessel-charging mode, r ~
/// exp(-T / tau) with tau ~ R_total C_total ~ 1 s). Given three consecutive starts, r is
/// estimated by least squares and the state jumps to x_k + d_k r / (1 - r) (Aitken /
/// minimal-polynomial extrapolation of order one). Applied once per three cycles, only
/// when 0 < r < 0.95.
fn extrapolate_slow_mode(state: &mut State, starts: &mut Vec<Vec<f64>>) {
    starts.push(state.to_vector());
    if starts.len() < 3 {
        return;
    }
    let (x0, x1, x2) = (&starts[0], &starts[1], &starts[2]);
    let (mut num, mut den) = (0.0, 0.0);
    for i in 0..x2.len() {
        let (d1, d2) = (x1[i] - x0[i], x2[i] - x1[i]);
        num += d1 * d2;
        den += d1 * d1;
    }
    let r = num / den;
    if r > 0.0 && r < 0.95 {
        let f = r / (1.0 - r);
        let next: Vec<f64> = x2.iter().zip(x1).map(|(b, a)| b + f * (b - a)).collect();
        if next.iter().all(|x| x.is_finite()) {
            state.set_from_vector(&next);
        }
    }
    starts.clear();
    starts.push(state.to_vector());
}
