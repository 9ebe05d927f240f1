//! One time step of the whole network, t^n -> t^{n+1}: the predictor in every vessel, then at
//! every node the vessel ends' characteristics, the Windkessels and the inflow solved for the
//! junction pressure (static or total, [`super::JunctionPressure`]), then the corrector; the
//! vessels in local steps and their nodes in between (`local_steps.rs`); with the scratch space
//! the junction solves reuse.

use super::discretisation::with_law;
use super::junction::{self, EndFace, EndRelation};
use super::solution::{Trace, VolumeBudget};
use super::state::sample_probe;
use super::total_pressure;
use super::{JunctionPressure, Solver, step, windkessel};
use crate::SolverError;

/// Scratch space of the junction solves, refilled at every node.
pub(super) struct Scratch {
    /// The vessel ends meeting at the node.
    pub ends: Vec<EndRelation>,
    /// The Windkessels' affine flows (q0, q1) at the node.
    pub wk_affine: Vec<(f64, f64)>,
    /// The Windkessels' wave corrections at the node's face time, Pa.
    pub wk_wave: Vec<f64>,
    /// Each end's face state from the junction solve.
    pub faces: Vec<EndFace>,
    /// Per vessel and end: the sum of (A, Q, P) over the local steps of a node in local steps
    /// where this vessel takes one step (its face for that step is their mean).
    pub summed_faces: Vec<[[f64; 3]; 2]>,
}

impl Scratch {
    /// Empty, with room for a typical junction and `vessels` vessels' summed faces.
    pub fn new(vessels: usize) -> Self {
        Self {
            ends: Vec::with_capacity(8),
            wk_affine: Vec::with_capacity(4),
            wk_wave: Vec::with_capacity(4),
            faces: Vec::with_capacity(8),
            summed_faces: vec![[[0.0; 3]; 2]; vessels],
        }
    }
}

impl Solver<'_> {
    /// Runs `n` steps from time `t0` without recording.
    pub(super) fn advance(&mut self, t0: f64, dt: f64, n: usize) -> Result<(), SolverError> {
        let mut traces = Vec::new();
        let mut budget = VolumeBudget::empty(self.tree);
        for k in 0..n {
            self.step(t0 + k as f64 * dt, dt, 0, None, &mut traces, &mut budget)?;
        }
        Ok(())
    }

    /// One time step t^n -> t^{n+1}.
    pub(super) fn step(
        &mut self,
        t: f64,
        dt: f64,
        cycle: usize,
        sample: Option<usize>,
        traces: &mut [Trace],
        budget: &mut VolumeBudget,
    ) -> Result<(), SolverError> {
        for v in 0..self.disc.grids.len() {
            // A vessel in local steps predicts its first local step.
            self.predict(v, dt / self.clock.substeps[v] as f64);
        }
        if sample.is_some() {
            self.check_states(t, dt, cycle)?;
        }
        for k in 0..self.tree.nodes().len() {
            if self.clock.node_substeps[k] == 1 {
                self.solve_node(k, t, 0.5 * dt, dt, budget)?;
            }
        }
        for group in 0..self.clock.groups.len() {
            self.local_steps(group, t, dt, sample, traces, budget)?;
        }
        if let Some(i) = sample {
            self.sample(i, traces, 1);
        }
        for v in 0..self.disc.grids.len() {
            if self.clock.substeps[v] == 1 {
                self.correct(v, dt);
            }
        }
        Ok(())
    }

    /// Vessel `v`'s predictor over a step of `h`.
    pub(super) fn predict(&mut self, v: usize, h: f64) {
        let flow = self.disc.flow;
        with_law!(self.disc, v, |law| step::predictor(
            &law,
            &self.disc.grids[v],
            &mut self.state.vessels[v],
            flow,
            h
        ));
    }

    /// Vessel `v`'s corrector over a step of `h`.
    pub(super) fn correct(&mut self, v: usize, h: f64) {
        let flow = self.disc.flow;
        with_law!(self.disc, v, |law| step::corrector(
            &law,
            &self.disc.grids[v],
            &mut self.state.vessels[v],
            flow,
            h
        ));
    }

    /// Solves node `k` for its pressure at t + `since` over a step of `h` (the global step, or
    /// a local one at a node in local steps), and sets its vessel ends' faces, advances its
    /// Windkessels and books the volumes. A vessel in local steps traces its characteristic
    /// over its own step; any other over 2 `since` (its own step at an ordinary node); where the
    /// other takes one step across several local ones, its faces are summed for their mean.
    pub(super) fn solve_node(
        &mut self,
        k: usize,
        t: f64,
        since: f64,
        h: f64,
        budget: &mut VolumeBudget,
    ) -> Result<(), SolverError> {
        let flow = self.disc.flow;
        let node = &self.tree.nodes()[k];
        let t_face = t + since;
        let local = self.clock.node_substeps[k] > 1;
        self.scratch.ends.clear();
        for (v, distal) in node.ends() {
            let own = self.clock.substeps[v] > 1;
            let traced = if own { h } else { 2.0 * since };
            let (q0, m) = with_law!(self.disc, v, |law| step::end_characteristic(
                &law,
                &self.disc.grids[v],
                &self.state.vessels[v],
                flow,
                traced,
                distal,
                local && !own
            ));
            let law = self.disc.end_laws[v][distal as usize];
            self.scratch.ends.push(EndRelation {
                sign: if distal { 1.0 } else { -1.0 },
                q0,
                m,
                law,
            });
        }
        let p_out = self.tree.venous_pressure_pa;
        self.scratch.wk_affine.clear();
        self.scratch.wk_wave.clear();
        for &w in &node.windkessels {
            // An outlet's three elements see the junction pressure less its wave correction.
            let (q0, q1) = windkessel::affine_flow(&self.tree.windkessels[w], &self.state.wk[w], h, p_out);
            let p_w = self.wave_pressure(w, t_face);
            self.scratch.wk_affine.push((q0 - q1 * p_w, q1));
            self.scratch.wk_wave.push(p_w);
        }
        let inflow = if node.inlet { self.tree.inflow.at(t_face) } else { 0.0 };
        let total = self.cfg.junction_pressure == JunctionPressure::Total && self.scratch.ends.len() >= 2;
        let table = self.disc.table.as_ref();
        let solved = if total {
            total_pressure::solve(
                &self.scratch.ends,
                &self.scratch.wk_affine,
                inflow,
                self.disc.rho,
                table,
                self.state.node_p[k],
                &mut self.scratch.faces,
            )
        } else {
            junction::solve(
                &self.scratch.ends,
                &self.scratch.wk_affine,
                inflow,
                table,
                self.state.node_p[k],
            )
            .inspect(|&p| junction::static_faces(&self.scratch.ends, p, table, &mut self.scratch.faces))
        };
        // The Windkessels' pressure: static, or total under total-pressure continuity.
        let p = solved.ok_or(SolverError::Junction {
            vessel: self.tree.vessels[*node.incoming.first().or(node.outgoing.first()).unwrap()].id,
            time_s: t_face,
        })?;
        self.state.node_p[k] = p;
        let (mut vin, mut vout) = (inflow, 0.0);
        for ((e, face), (v, distal)) in self.scratch.ends.iter().zip(&self.scratch.faces).zip(node.ends()) {
            let q = e.q0 + e.m * face.a;
            if local && self.clock.substeps[v] == 1 {
                let sum = &mut self.scratch.summed_faces[v][distal as usize];
                for (s, x) in sum.iter_mut().zip([face.a, q, face.p]) {
                    *s += x;
                }
            } else {
                self.state.vessels[v].set_end(distal, [face.a, q, face.p]);
            }
            if distal {
                vin += q;
            } else {
                vout += q;
            }
        }
        for (&w, &p_w) in node.windkessels.iter().zip(&self.scratch.wk_wave) {
            let q = windkessel::advance(&self.tree.windkessels[w], &mut self.state.wk[w], h, p_out, p - p_w);
            budget.windkessel_m3[w] += q * h;
            vout += q;
        }
        budget.node_in_m3[k] += vin * h;
        budget.node_out_m3[k] += vout * h;
        if node.inlet {
            budget.inflow_m3 += inflow * h;
        }
        Ok(())
    }

    /// Outlet `w`'s wave correction at time `t`, scaled with the inflow, Pa (0 without one).
    fn wave_pressure(&self, w: usize, t: f64) -> f64 {
        self.tree.windkessels[w]
            .wave
            .as_ref()
            .map_or(0.0, |c| self.wave_scale[w] * c.at(t))
    }

    /// Records output sample `i` at the probes of the vessels taking `substeps` local steps
    /// (each at its t^n: cells before their first corrector, faces either side).
    pub(super) fn sample(&self, i: usize, traces: &mut [Trace], substeps: usize) {
        for (probe, trace) in self.disc.probes.iter().zip(traces.iter_mut()) {
            if self.clock.substeps[probe.vessel] != substeps {
                continue;
            }
            let [a, q, p] = sample_probe(
                &self.disc.grids[probe.vessel],
                &self.state.vessels[probe.vessel],
                probe.xi,
            );
            trace.a_m2[i] = a;
            trace.q_m3_s[i] = q;
            trace.p_pa[i] = p;
        }
    }
}
