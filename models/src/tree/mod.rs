//! Arterial networks as data: the file format ([`spec`]), the validated in-memory model
//! ([`Tree`]) and its junction topology ([`Node`]).
//!
//! A network is a directed acyclic graph of vessels: each vessel's distal end feeds the
//! proximal ends of its daughters. A vessel listed by two parents (an anastomosis, e.g. the
//! basilar artery fed by both vertebrals) joins those parents at one junction, so a junction
//! may have several incoming vessels. Windkessel outlets hang at vessels' distal ends.

pub mod builtin;
mod compliance;
mod file;
mod law;
pub mod spec;
mod topology;
mod validate;
mod vessel;
pub(crate) mod windkessel;

use crate::TreeError;
use crate::inflow::Inflow;
pub use compliance::SubtreeCompliance;
pub use file::parse_spec;
pub use law::{LawKind, Wall};
pub use spec::{SCHEMA_VERSION, SiteSpec, StiffeningSpec, TreeSpec, TubeLawSpec, VesselSpec, WaveSpec, WindkesselSpec};
pub use topology::Node;
pub use vessel::{Blood, Profile, Vessel};
pub use windkessel::{R1_CAP_FRACTION, Stiffening, WaveCorrection, Windkessel, capped_resistances};

/// A named point.
#[derive(Debug, Clone, PartialEq)]
pub struct Site {
    /// Name.
    pub name: String,
    /// Vessel index.
    pub vessel: usize,
    /// xi = x / L.
    pub xi: f64,
}

/// A validated arterial network.
#[derive(Debug, Clone, PartialEq)]
pub struct Tree {
    /// Identifier.
    pub id: String,
    /// Description.
    pub description: String,
    /// Provenance.
    pub source: String,
    /// Blood.
    pub blood: Blood,
    /// Velocity profile.
    pub profile: Profile,
    /// Tube law.
    pub law: LawKind,
    /// Venous pressure behind every Windkessel, Pa.
    pub venous_pressure_pa: f64,
    /// Vessels in file order.
    pub vessels: Vec<Vessel>,
    /// Windkessel outlets.
    pub windkessels: Vec<Windkessel>,
    /// Named sites.
    pub sites: Vec<Site>,
    /// Inflow at the inlet.
    pub inflow: Inflow,
    /// Index of the inlet vessel.
    pub inlet_vessel: usize,
    /// Inflow file name as written in the tree file (kept for round trips).
    pub inflow_file: String,
    nodes: Vec<Node>,
    proximal_node: Vec<usize>,
    distal_node: Vec<usize>,
    order: Vec<usize>,
}

impl Tree {
    /// An error naming the first lumped outlet whose wave correction belongs to another period
    /// than the tree's inflow (the inflow was replaced after the tree was built).
    pub fn check_wave_periods(&self) -> Result<(), crate::SolverError> {
        let period = self.inflow.period_s();
        for w in &self.windkessels {
            if let Some(c) = &w.wave
                && !c.belongs_to(period)
            {
                return Err(crate::SolverError::WavePeriod {
                    outlet: w.name.clone(),
                    wave_period_s: c.period_s,
                    inflow_period_s: period,
                });
            }
        }
        Ok(())
    }

    /// Per Windkessel: the scale s of its wave correction at this tree's inflow pulse
    /// ([`WaveCorrection::scale`]; 1 for an outlet without one).
    pub fn wave_scales(&self) -> Vec<f64> {
        let pulse = self.inflow.pulse_rms_m3_s();
        self.windkessels
            .iter()
            .map(|w| w.wave.as_ref().map_or(1.0, |c| c.scale(pulse)))
            .collect()
    }

    /// Junctions and end points.
    pub fn nodes(&self) -> &[Node] {
        &self.nodes
    }

    /// Node at the proximal end of vessel `i`.
    pub fn proximal_node(&self, i: usize) -> usize {
        self.proximal_node[i]
    }

    /// Node at the distal end of vessel `i`.
    pub fn distal_node(&self, i: usize) -> usize {
        self.distal_node[i]
    }

    /// Vessel indices in topological order (every vessel after all its parents), inlet first.
    pub fn topological_order(&self) -> &[usize] {
        &self.order
    }

    /// Parents of vessel `i` (the incoming vessels of its proximal node).
    pub fn parents(&self, i: usize) -> &[usize] {
        &self.nodes[self.proximal_node[i]].incoming
    }

    /// Index of the vessel with file id `id`.
    pub fn vessel_index(&self, id: u32) -> Option<usize> {
        self.vessels.iter().position(|v| v.id == id)
    }

    /// A named site.
    pub fn site(&self, name: &str) -> Result<&Site, TreeError> {
        self.sites
            .iter()
            .find(|s| s.name == name)
            .ok_or_else(|| TreeError::UnknownSite {
                name: name.to_string(),
                tree: self.id.clone(),
                known: self
                    .sites
                    .iter()
                    .map(|s| s.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
            })
    }

    /// Total vessel length, m.
    pub fn total_length_m(&self) -> f64 {
        self.vessels.iter().map(|v| v.length_m).sum()
    }
}
