//! What a forward solve is written as: `summary.json` ([`SolveReport`]) and `waveforms.csv`
//! ([`waveforms_csv`]) of `hemopinn simulate`.

use std::fmt::Write as _;

use serde::Serialize;

use super::{Solution, SolverConfig};
use crate::Tree;
use crate::metrics::ClinicalMetrics;
use crate::patient::Patient;
use crate::patient::scaling::Scaling;
use crate::units::{m3s_to_mls, pa_to_mmhg};

/// A forward solve's summary: the tree, the patient and scaling it was solved for, the solver
/// settings, the clinical metrics and the run's statistics.
#[derive(Debug, Clone, Serialize)]
pub struct SolveReport<'a> {
    /// Tree id.
    pub tree: &'a str,
    /// The patient the tree was scaled to (none: the tree as it is).
    pub patient: Option<&'a Patient>,
    /// The scaling.
    pub scaling: Option<&'a Scaling>,
    /// The solver settings that made it.
    pub solver: &'a SolverConfig,
    /// CO, SV, central and cuff pressures.
    pub metrics: ClinicalMetrics,
    /// Cycles run.
    pub cycles: usize,
    /// Final cycle-to-cycle RMS, mmHg.
    pub periodicity_rms_mmhg: f64,
    /// Time step, s.
    pub dt_s: f64,
    /// Steps per cycle.
    pub steps_per_cycle: usize,
    /// Cells of the grid.
    pub cells: usize,
    /// Cell updates of the whole run.
    pub cell_updates: u64,
    /// Wall time of the run, s.
    pub wall_time_s: f64,
    /// Wall time per cell update, ns.
    pub ns_per_cell_update: f64,
    /// Volume in through the root over the last cycle, ml.
    pub inflow_volume_ml: f64,
    /// Volume out through the Windkessels over the last cycle, ml.
    pub outflow_volume_ml: f64,
}

impl<'a> SolveReport<'a> {
    /// The report of `sol`, a solve of `tree` (scaled to `patient` by `scaling`) with `solver`.
    pub fn of(
        tree: &'a Tree,
        patient: Option<&'a Patient>,
        scaling: Option<&'a Scaling>,
        solver: &'a SolverConfig,
        sol: &Solution,
    ) -> Self {
        Self {
            tree: &tree.id,
            patient,
            scaling,
            solver,
            metrics: ClinicalMetrics::of(tree, sol),
            cycles: sol.cycles,
            periodicity_rms_mmhg: sol.rms_mmhg,
            dt_s: sol.dt_s,
            steps_per_cycle: sol.steps_per_cycle,
            cells: sol.total_cells(),
            cell_updates: sol.cell_updates,
            wall_time_s: sol.wall_time_s,
            ns_per_cell_update: sol.wall_time_s * 1e9 / sol.cell_updates as f64,
            inflow_volume_ml: sol.budget.inflow_m3 * 1e6,
            outflow_volume_ml: sol.budget.windkessel_m3.iter().sum::<f64>() * 1e6,
        }
    }
}

/// The long-format CSV of `sol`'s traces: one row per (vessel, site, sample).
pub fn waveforms_csv(tree: &Tree, sol: &Solution) -> String {
    let mut s = String::from("vessel_id,vessel_name,site,xi,t_s,p_mmhg,q_ml_s,u_m_s,a_m2\n");
    for (probe, trace) in sol.probes.iter().zip(&sol.traces) {
        let v = &tree.vessels[probe.vessel];
        let name = v.name.replace(',', ";");
        for (i, t) in sol.time_s.iter().enumerate() {
            let (p, q, a) = (trace.p_pa[i], trace.q_m3_s[i], trace.a_m2[i]);
            writeln!(
                s,
                "{},{},{},{},{:.6},{:.4},{:.5},{:.5},{:.6e}",
                v.id,
                name,
                probe.label,
                probe.xi,
                t,
                pa_to_mmhg(p),
                m3s_to_mls(q),
                q / a,
                a
            )
            .expect("writing to a String");
        }
    }
    s
}
