//! What a run returns: waveforms at the probes over the last cycle ([`Solution`], [`Trace`],
//! [`Probe`]), its volume budget ([`VolumeBudget`]) and per-cycle progress ([`CycleReport`]).

use crate::tree::Tree;

/// A point where waveforms are recorded.
#[derive(Debug, Clone, PartialEq)]
pub struct Probe {
    /// Label: `inlet`, `mid`, `outlet` or a site name.
    pub label: String,
    /// Vessel index.
    pub vessel: usize,
    /// xi = x / L.
    pub xi: f64,
}

/// Waveforms at one probe over the last cycle.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Trace {
    /// Pressure, Pa.
    pub p_pa: Vec<f64>,
    /// Flow, m^3/s.
    pub q_m3_s: Vec<f64>,
    /// Area, m^2.
    pub a_m2: Vec<f64>,
}

/// Progress after each cycle.
#[derive(Debug, Clone, Copy)]
pub struct CycleReport {
    /// Cycles done.
    pub cycle: usize,
    /// Cycle-to-cycle RMS change (max over vessel midpoints), mmHg; NaN after the first cycle.
    pub rms_mmhg: f64,
    /// Time step used, s.
    pub dt_s: f64,
}

/// Volumes over the last cycle, m^3.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct VolumeBudget {
    /// Volume entering at the inlet.
    pub inflow_m3: f64,
    /// Volume leaving through each Windkessel (through R1), in tree order.
    pub windkessel_m3: Vec<f64>,
    /// Per junction: volume arriving (inflow + incoming vessel ends).
    pub node_in_m3: Vec<f64>,
    /// Per junction: volume leaving (outgoing vessel ends + Windkessels).
    pub node_out_m3: Vec<f64>,
    /// Blood volume in the vessels at the start of the cycle.
    pub stored_start_m3: f64,
    /// Blood volume in the vessels at the end of the cycle.
    pub stored_end_m3: f64,
}

impl VolumeBudget {
    /// All volumes zero, sized for `tree`.
    pub(super) fn empty(tree: &Tree) -> Self {
        Self {
            windkessel_m3: vec![0.0; tree.windkessels.len()],
            node_in_m3: vec![0.0; tree.nodes().len()],
            node_out_m3: vec![0.0; tree.nodes().len()],
            ..Default::default()
        }
    }
}

/// A periodic solution: waveforms over the last cycle plus run statistics.
#[derive(Debug, Clone)]
pub struct Solution {
    /// Period, s.
    pub period_s: f64,
    /// Cycles run.
    pub cycles: usize,
    /// Final cycle-to-cycle RMS, mmHg.
    pub rms_mmhg: f64,
    /// Time step of the last cycle, s.
    pub dt_s: f64,
    /// Time steps in the last cycle.
    pub steps_per_cycle: usize,
    /// Time steps over the whole run.
    pub total_steps: usize,
    /// Cells per vessel.
    pub cells: Vec<usize>,
    /// Cell updates over the whole run (sum of cells x local steps).
    pub cell_updates: u64,
    /// Wall time of the run, s.
    pub wall_time_s: f64,
    /// Sample times within the cycle, s (from 0).
    pub time_s: Vec<f64>,
    /// Probe definitions.
    pub probes: Vec<Probe>,
    /// Waveforms, one per probe.
    pub traces: Vec<Trace>,
    /// Volume budget of the last cycle.
    pub budget: VolumeBudget,
}

impl Solution {
    /// The trace at vessel `vessel` and position `xi` if it was recorded.
    pub fn trace(&self, vessel: usize, xi: f64) -> Option<&Trace> {
        self.probes
            .iter()
            .position(|p| p.vessel == vessel && (p.xi - xi).abs() < 1e-12)
            .map(|i| &self.traces[i])
    }

    /// The trace of a probe by label (site name) and vessel.
    pub fn trace_labelled(&self, label: &str) -> Option<&Trace> {
        self.probes
            .iter()
            .position(|p| p.label == label)
            .map(|i| &self.traces[i])
    }

    /// Total number of cells.
    pub fn total_cells(&self) -> usize {
        self.cells.iter().sum()
    }
}
