//! Warm start: the same tree converged on a coarser grid, its periodic state interpolated onto
//! the real grid, then a short burn-in there.

use super::state::sample_probe;
use super::{GridMode, Solver};
use crate::SolverError;
use crate::tube_law::TubeLaw;

/// Fraction of a cycle the fine grid runs after a warm start before its first cycle.
const BURN_IN: f64 = 0.25;

impl Solver<'_> {
    /// Converges the same tree on a coarser grid and interpolates its periodic state onto this
    /// grid (cells, junction pressures, Windkessel states, wave speeds). Returns the coarse
    /// run's (steps, cell updates).
    pub(super) fn warm_start(&mut self) -> Result<(usize, u64), SolverError> {
        let mut cfg = self.cfg.clone();
        cfg.dx_max_m = (cfg.dx_max_m * self.cfg.warm_start_coarsening as f64).min(super::config::MAX_DX_M);
        cfg.min_cells = 1;
        // The warm start need not resolve steep tapers (the fine run does).
        cfg.max_taper_per_cell = None;
        cfg.warm_start_coarsening = 1;
        cfg.tolerance_mmhg = self.cfg.warm_start_tolerance_mmhg;
        cfg.samples_per_cycle = 50;
        cfg.max_cycles = cfg.max_cycles.max(60);
        // On the coarse grid the shortest vessels (2 mm cerebral segments) would set the time
        // step. The warm start only has to be close to the periodic state, so they are
        // lengthened to one coarse cell, with the radius scaled by (L'/L)^(1/4) to keep their
        // Poiseuille resistance; the fine run then corrects them within a few transit times.
        let mut coarse_tree = self.tree.clone();
        let c_ref: Vec<f64> = (0..self.tree.vessels.len())
            .map(|i| self.tree.section(i, 0.0).wave_speed(self.tree.reference_pressure()))
            .collect();
        let c_min = cfg
            .wave_speed_reference_m_s
            .unwrap_or_else(|| c_ref.iter().cloned().fold(f64::INFINITY, f64::min));
        for (i, v) in coarse_tree.vessels.iter_mut().enumerate() {
            let dx = match cfg.grid {
                GridMode::Uniform => cfg.dx_max_m,
                GridMode::WaveSpeed => cfg.dx_max_m * c_ref[i] / c_min,
            };
            if v.length_m < dx {
                let f = (dx / v.length_m).powf(0.25);
                v.length_m = dx;
                v.radius_proximal_m *= f;
                v.radius_distal_m *= f;
            }
        }
        let mut coarse = Solver::new(&coarse_tree, &cfg)?;
        let sol = coarse.run_periodic(&mut |_| true)?;
        // Hand over at t = (1 - BURN_IN) T: the fine grid then relaxes its own start-up
        // transient during the quiet end of diastole, before the cycles it is judged on.
        let (cdt, cm) = coarse
            .clock
            .choose(&coarse.disc.grids, &coarse.cfg, sol.period_s, coarse.tree);
        let coarse_burn = ((1.0 - BURN_IN) * (cm * cfg.samples_per_cycle) as f64).round() as usize;
        coarse.advance(0.0, cdt, coarse_burn)?;
        // Transfer pressure and flow (areas follow from this grid's own geometry).
        for v in 0..self.disc.grids.len() {
            let (g, cg, cs) = (&self.disc.grids[v], &coarse.disc.grids[v], &coarse.state.vessels[v]);
            let len = self.tree.vessels[v].length_m;
            for i in 0..g.cells {
                let xi = (i as f64 + 0.5) / g.cells as f64;
                let [_, q, p] = sample_probe(cg, cs, xi);
                self.state.vessels[v].a[i] = self.tree.section(v, xi * len).area(p);
                self.state.vessels[v].q[i] = q;
            }
            for end in 0..2 {
                let [_, q, p] = cs.prev_end[end];
                let a = self.tree.section(v, end as f64 * len).area(p);
                self.state.vessels[v].prev_end[end] = [a, q, p];
            }
        }
        self.state.node_p.clone_from(&coarse.state.node_p);
        self.state.wk.clone_from(&coarse.state.wk);
        self.clock.max_speed.clone_from(&coarse.clock.max_speed);
        let period = sol.period_s;
        let (dt, m) = self.clock.choose(&self.disc.grids, &self.cfg, period, self.tree);
        let steps = m * self.cfg.samples_per_cycle;
        let burn = steps - ((1.0 - BURN_IN) * steps as f64).round() as usize;
        self.advance((steps - burn) as f64 * dt, dt, burn)?;
        let total_cells = self.clock.updates_per_step(&self.disc.grids);
        let coarse_cells = coarse.clock.updates_per_step(&coarse.disc.grids);
        Ok((
            sol.total_steps + coarse_burn + burn,
            sol.cell_updates + (coarse_burn * coarse_cells + burn * total_cells) as u64,
        ))
    }
}
