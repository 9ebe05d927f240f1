//! The fixed discretisation of a tree: cells per vessel, each vessel's wall constants in the
//! form the inner loop uses, the wall laws at the vessel ends, the shared Reymond table and
//! flow constants, and the probes. Built once; the evolving state lives in [`super::state`].

use super::SolverConfig;
use super::grid::{GridMode, VesselGrid};
use super::junction::EndLaw;
use super::solution::Probe;
use super::step::Flow;
use crate::tree::{LawKind, Tree, Wall};
use crate::tube_law::{ReymondTable, TubeLaw};

/// Per-vessel wall constants in the form the inner loop uses.
#[derive(Debug, Clone, Copy)]
pub(super) enum VesselLaw {
    /// Reymond law: k = rho PWV^2, Pa.
    Reymond { k: f64 },
    /// Elastic law: beta = (4/3) sqrt(pi) E h0, Pa m.
    Elastic { beta: f64 },
}

/// Runs `$body` with `$law` bound to vessel `$v`'s monomorphised point law, taken from the
/// discretisation `$disc`.
macro_rules! with_law {
    ($disc:expr, $v:expr, |$law:ident| $body:expr) => {
        match $disc.laws[$v] {
            $crate::solver::discretisation::VesselLaw::Reymond { k } => {
                let $law = $crate::solver::law::ReymondPoint {
                    table: $disc.table.as_ref().expect("Reymond tree has a table"),
                    k,
                    inv_k: 1.0 / k,
                    inv_rho: 1.0 / $disc.rho,
                };
                $body
            }
            $crate::solver::discretisation::VesselLaw::Elastic { beta } => {
                let $law = $crate::solver::law::ElasticPoint {
                    beta,
                    p_ext: $disc.p_ext,
                    rho: $disc.rho,
                };
                $body
            }
        }
    };
}
pub(super) use with_law;

/// The fixed part of a solver: everything that does not change while it runs.
pub(super) struct Discretisation {
    /// Grid of each vessel.
    pub grids: Vec<VesselGrid>,
    /// Wall constants of each vessel.
    pub laws: Vec<VesselLaw>,
    /// Wall law at each vessel's [proximal, distal] end.
    pub end_laws: Vec<[EndLaw; 2]>,
    /// The Reymond law's fast inverse (Reymond trees only).
    pub table: Option<ReymondTable>,
    /// Flow constants shared by all vessels.
    pub flow: Flow,
    /// Blood density, kg/m^3.
    pub rho: f64,
    /// External pressure of the elastic law, Pa (0 for the Reymond law).
    pub p_ext: f64,
    /// Where waveforms are recorded.
    pub probes: Vec<Probe>,
}

impl Discretisation {
    /// Cells per vessel from `cfg` (see [`GridMode`]), wall constants, end laws and the probes
    /// of every vessel's inlet, midpoint and outlet plus the tree's named sites.
    pub fn new(tree: &Tree, cfg: &SolverConfig) -> Self {
        let rho = tree.blood.density_kg_m3;
        let (table, p_ext) = match tree.law {
            LawKind::Reymond(c) => (Some(ReymondTable::new(c)), 0.0),
            LawKind::Elastic { external_pressure_pa } => (None, external_pressure_pa),
        };
        let laws: Vec<VesselLaw> = tree
            .vessels
            .iter()
            .map(|v| match v.wall {
                Wall::Reymond { pwv_m_s } => VesselLaw::Reymond {
                    k: rho * pwv_m_s * pwv_m_s,
                },
                Wall::Elastic {
                    youngs_modulus_pa,
                    wall_thickness_m,
                } => VesselLaw::Elastic {
                    beta: 4.0 / 3.0 * std::f64::consts::PI.sqrt() * youngs_modulus_pa * wall_thickness_m,
                },
            })
            .collect();
        // Reference wave speed per vessel (at the reference pressure, proximal end).
        let c_ref: Vec<f64> = (0..tree.vessels.len())
            .map(|i| {
                let s = tree.section(i, 0.0);
                s.wave_speed(tree.reference_pressure())
            })
            .collect();
        let c_min = cfg
            .wave_speed_reference_m_s
            .unwrap_or_else(|| c_ref.iter().cloned().fold(f64::INFINITY, f64::min));
        let grids: Vec<VesselGrid> = tree
            .vessels
            .iter()
            .enumerate()
            .map(|(i, v)| {
                let cells = match cfg.grid {
                    GridMode::Uniform => (v.length_m / cfg.dx_max_m).ceil(),
                    GridMode::WaveSpeed => (v.length_m / (cfg.dx_max_m * c_ref[i] / c_min)).round(),
                };
                let cells = (cells as usize).max(cfg.min_cells);
                let taper = 2.0 * (v.radius_proximal_m / v.radius_distal_m).ln().abs();
                let fine = cfg
                    .max_taper_per_cell
                    .map_or(cells, |t| cells.max((taper / t).ceil() as usize));
                // The global step stays what the original cells allowed (`local_steps`).
                let mut grid = VesselGrid::new(v, fine);
                if fine > cells {
                    grid.dx_step = v.length_m / cells as f64;
                }
                grid
            })
            .collect();
        let end_laws = grids
            .iter()
            .zip(&laws)
            .map(|(g, l)| {
                let at = |a_ref: f64| match *l {
                    VesselLaw::Reymond { k } => EndLaw::Reymond { a_ref, k },
                    VesselLaw::Elastic { beta } => EndLaw::Elastic { a_ref, beta, p_ext },
                };
                [at(g.a_ref_face[0]), at(g.a_ref_face[g.cells])]
            })
            .collect();
        let mut probes = Vec::new();
        for (i, _) in tree.vessels.iter().enumerate() {
            for (label, xi) in [("inlet", 0.0), ("mid", 0.5), ("outlet", 1.0)] {
                probes.push(Probe {
                    label: label.into(),
                    vessel: i,
                    xi,
                });
            }
        }
        for s in &tree.sites {
            probes.push(Probe {
                label: s.name.clone(),
                vessel: s.vessel,
                xi: s.xi,
            });
        }
        Self {
            grids,
            laws,
            end_laws,
            table,
            flow: Flow {
                alpha: tree.profile.alpha,
                kr: tree.profile.friction_m2_s(&tree.blood),
            },
            rho,
            p_ext,
            probes,
        }
    }
}
