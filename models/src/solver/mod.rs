//! The nonlinear 1-D forward solver.
//!
//! Each vessel is discretised by cell-centred finite volumes and advanced with the two-step
//! Lax-Wendroff scheme ([`step`]); vessel ends meet at junctions solved by Newton's method on
//! characteristics + mass + pressure ([`junction`]); outlets are three-element Windkessels
//! ([`windkessel`]); the inflow is prescribed. One global time step, limited by the CFL
//! condition, advances all vessels. Cycles are repeated until the cycle-to-cycle RMS change of
//! the pressure at every vessel midpoint falls below a tolerance.

pub mod grid;
mod junction;
mod law;
mod step;
mod windkessel;

use std::time::Instant;

use serde::{Deserialize, Serialize};

pub use grid::{GridMode, VesselGrid};

use crate::SolverError;
use crate::steady::steady_state;
use crate::tree::{LawKind, Tree, Wall};
use crate::tube_law::{ReymondTable, TubeLaw};
use crate::units::{mmhg_to_pa, pa_to_mmhg};
use junction::{EndLaw, EndRelation};
use law::{ElasticPoint, ReymondPoint};
use step::{Flow, VesselState};
use windkessel::WindkesselState;

/// Settings of the forward solver.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct SolverConfig {
    /// Target Courant number (max over cells of (|u| + c) dt / dx), in (0, 1].
    pub cfl: f64,
    /// Largest cell size, m (see [`GridMode`]).
    pub dx_max_m: f64,
    /// How cell sizes vary between vessels.
    pub grid: GridMode,
    /// Fewest cells in a vessel.
    pub min_cells: usize,
    /// For [`GridMode::WaveSpeed`]: the wave speed at which a cell is `dx_max_m` long, m/s.
    /// `None` takes the slowest vessel of the tree (dx_max there). A fixed value keeps the
    /// number of cells per wavelength of a reference network when a patient's arteries are
    /// stiffer or softer (the cohort uses the reference `reymond96`'s slowest speed).
    pub wave_speed_reference_m_s: Option<f64>,
    /// Output samples per cycle.
    pub samples_per_cycle: usize,
    /// Periodicity tolerance: cycle-to-cycle RMS of midpoint pressure, mmHg.
    pub tolerance_mmhg: f64,
    /// Fewest cycles to run.
    pub min_cycles: usize,
    /// Most cycles to run before giving up.
    pub max_cycles: usize,
    /// Warm start: first converge on a grid this many times coarser (to `warm_start_tolerance_mmhg`),
    /// then interpolate onto the real grid. 1 = start from the steady state directly.
    pub warm_start_coarsening: usize,
    /// Periodicity tolerance of the coarse warm-start run, mmHg.
    pub warm_start_tolerance_mmhg: f64,
    /// Where the first cycle starts from.
    pub initial_state: InitialState,
    /// Accelerate convergence by extrapolating the slowest transient between cycles.
    pub extrapolate: bool,
}

/// The state the first cycle starts from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum InitialState {
    /// The linear transmission-line periodic solution at t = 0 (close to the nonlinear
    /// periodic state: fewer cycles to converge).
    #[default]
    Linear,
    /// The steady mean-flow (Poiseuille) solution.
    Steady,
}

/// Fraction of a cycle the fine grid runs after a warm start before its first cycle.
const BURN_IN: f64 = 0.25;

/// Harmonics of the linear solution used for the initial state.
const LINEAR_INIT_HARMONICS: usize = 25;

impl Default for SolverConfig {
    fn default() -> Self {
        Self {
            cfl: 0.9,
            dx_max_m: 1e-3,
            grid: GridMode::Uniform,
            min_cells: 1,
            wave_speed_reference_m_s: None,
            samples_per_cycle: 500,
            tolerance_mmhg: 0.1,
            min_cycles: 2,
            max_cycles: 40,
            warm_start_coarsening: 4,
            warm_start_tolerance_mmhg: 0.2,
            initial_state: InitialState::Linear,
            extrapolate: true,
        }
    }
}

impl SolverConfig {
    fn validate(&self) -> Result<(), SolverError> {
        let bad = |field, value, expected| Err(SolverError::Config { field, value, expected });
        if !(self.cfl > 0.0 && self.cfl <= 1.0) {
            return bad("cfl", self.cfl, "must lie in (0, 1]");
        }
        if let Some(c) = self.wave_speed_reference_m_s
            && !(c > 0.0 && c.is_finite())
        {
            return bad("wave_speed_reference_m_s", c, "must be positive");
        }
        if !(self.dx_max_m > 0.0 && self.dx_max_m.is_finite()) {
            return bad("dx_max_m", self.dx_max_m, "must be positive");
        }
        if self.min_cells < 1 {
            return bad("min_cells", self.min_cells as f64, "must be at least 1");
        }
        if self.samples_per_cycle < 4 {
            return bad("samples_per_cycle", self.samples_per_cycle as f64, "must be at least 4");
        }
        if self.tolerance_mmhg.is_nan() || self.tolerance_mmhg <= 0.0 {
            return bad("tolerance_mmhg", self.tolerance_mmhg, "must be positive");
        }
        if self.warm_start_coarsening < 1 {
            return bad(
                "warm_start_coarsening",
                self.warm_start_coarsening as f64,
                "must be at least 1",
            );
        }
        if self.min_cycles < 2 || self.max_cycles < self.min_cycles {
            return bad(
                "max_cycles",
                self.max_cycles as f64,
                "need 2 <= min_cycles <= max_cycles",
            );
        }
        Ok(())
    }
}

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
    fn empty(tree: &Tree) -> Self {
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
    /// Cell updates over the whole run (sum of cells x steps).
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

/// Per-vessel wall constants in the form the inner loop uses.
#[derive(Debug, Clone, Copy)]
enum VesselLaw {
    Reymond { k: f64 },
    Elastic { beta: f64 },
}

/// Runs `$body` with `$law` bound to the vessel's monomorphised point law.
macro_rules! with_law {
    ($self:ident, $v:expr, |$law:ident| $body:expr) => {
        match $self.laws[$v] {
            VesselLaw::Reymond { k } => {
                let $law = ReymondPoint {
                    table: $self.table.as_ref().expect("Reymond tree has a table"),
                    k,
                    inv_k: 1.0 / k,
                    inv_rho: 1.0 / $self.rho,
                };
                $body
            }
            VesselLaw::Elastic { beta } => {
                let $law = ElasticPoint {
                    beta,
                    p_ext: $self.p_ext,
                    rho: $self.rho,
                };
                $body
            }
        }
    };
}

/// Forward solver for one tree.
pub struct Solver<'t> {
    tree: &'t Tree,
    cfg: SolverConfig,
    grids: Vec<VesselGrid>,
    laws: Vec<VesselLaw>,
    end_laws: Vec<[EndLaw; 2]>,
    states: Vec<VesselState>,
    wk: Vec<WindkesselState>,
    node_p: Vec<f64>,
    table: Option<ReymondTable>,
    flow: Flow,
    rho: f64,
    p_ext: f64,
    probes: Vec<Probe>,
    max_speed: Vec<f64>,
    dt: Option<(f64, usize)>,
    ends: Vec<EndRelation>,
    wk_affine: Vec<(f64, f64)>,
}

impl<'t> Solver<'t> {
    /// Builds grids and the initial state (steady mean-flow solution).
    pub fn new(tree: &'t Tree, cfg: &SolverConfig) -> Result<Self, SolverError> {
        cfg.validate()?;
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
                VesselGrid::new(v, (cells as usize).max(cfg.min_cells))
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
        let mut solver = Self {
            tree,
            cfg: cfg.clone(),
            states: grids.iter().map(|g| VesselState::new(g.cells)).collect(),
            grids,
            laws,
            end_laws,
            wk: vec![WindkesselState { p_c: 0.0, q: 0.0 }; tree.windkessels.len()],
            node_p: vec![0.0; tree.nodes().len()],
            table,
            flow: Flow {
                alpha: tree.profile.alpha,
                kr: tree.profile.friction_m2_s(&tree.blood),
            },
            rho,
            p_ext,
            probes,
            max_speed: vec![0.0; tree.vessels.len()],
            dt: None,
            ends: Vec::with_capacity(8),
            wk_affine: Vec::with_capacity(4),
        };
        solver.initialise();
        Ok(solver)
    }

    /// Sets the initial state: the linear (transmission-line) periodic solution at t = 0, or
    /// the steady mean-flow solution (see [`InitialState`]).
    fn initialise(&mut self) {
        let tree = self.tree;
        let (p_steady, q_steady) = steady_state(tree, tree.inflow.mean_m3_s());
        let net = crate::linear::LinearNetwork::new(tree, None);
        let linear = (self.cfg.initial_state == InitialState::Linear).then(|| net.periodic(LINEAR_INIT_HARMONICS));
        let node_p: Vec<f64> = match &linear {
            Some(sol) => (0..tree.nodes().len()).map(|k| sol.node_value_at(k, 0.0)).collect(),
            None => p_steady.clone(),
        };
        for (i, v) in tree.vessels.iter().enumerate() {
            let g = &self.grids[i];
            let xs: Vec<f64> = (0..g.cells).map(|c| (c as f64 + 0.5) / g.cells as f64).collect();
            let (ps, qs) = match &linear {
                Some(sol) => sol.profile_at(i, &xs, 0.0),
                None => {
                    let (p0, p1) = (p_steady[tree.proximal_node(i)], p_steady[tree.distal_node(i)]);
                    (
                        xs.iter().map(|xi| p0 + (p1 - p0) * xi).collect(),
                        vec![q_steady[i]; g.cells],
                    )
                }
            };
            let mut speed: f64 = 0.0;
            for c in 0..g.cells {
                let s = tree.section(i, xs[c] * v.length_m);
                let a = s.area(ps[c]);
                self.states[i].a[c] = a;
                self.states[i].q[c] = qs[c];
                // Initial speed estimate: wave speed 50 mmHg above, plus 1 m/s.
                speed = speed.max(s.wave_speed(ps[c] + mmhg_to_pa(50.0)) + (qs[c] / a).abs() + 1.0);
            }
            self.max_speed[i] = speed;
            let (pe, qe) = match &linear {
                Some(sol) => sol.profile_at(i, &[0.0, 1.0], 0.0),
                None => (
                    vec![p_steady[tree.proximal_node(i)], p_steady[tree.distal_node(i)]],
                    vec![q_steady[i]; 2],
                ),
            };
            for (end, x) in [0.0, v.length_m].into_iter().enumerate() {
                let a = tree.section(i, x).area(pe[end]);
                self.states[i].prev_end[end] = [a, qe[end], pe[end]];
            }
        }
        for (k, w) in tree.windkessels.iter().enumerate() {
            let p = node_p[tree.distal_node(w.vessel)];
            let q = match &linear {
                Some(sol) => sol.windkessel_flow_at(k, 0.0),
                None => (p - tree.venous_pressure_pa) / w.total_resistance(),
            };
            self.wk[k] = WindkesselState {
                p_c: p - w.r1_pa_s_m3 * q,
                q,
            };
        }
        self.node_p = node_p;
    }

    /// Grids of all vessels.
    pub fn grids(&self) -> &[VesselGrid] {
        &self.grids
    }

    fn stored_volume(&self) -> f64 {
        self.states
            .iter()
            .zip(&self.grids)
            .map(|(s, g)| s.a.iter().sum::<f64>() * g.dx)
            .sum()
    }

    /// Time step for the coming cycle and the number of steps per output sample. The step is
    /// kept from cycle to cycle (a changing step would perturb the periodic state) unless the
    /// last cycle's Courant number exceeded the target by more than 5%.
    fn choose_dt(&mut self, period: f64) -> (f64, usize) {
        if let Some((dt, m)) = self.dt {
            let courant = self
                .grids
                .iter()
                .zip(&self.max_speed)
                .map(|(g, &c)| c * dt / g.dx)
                .fold(0.0, f64::max);
            if courant <= 1.05 * self.cfg.cfl {
                return (dt, m);
            }
        }
        let chosen = self.fresh_dt(period);
        self.dt = Some(chosen);
        chosen
    }

    fn fresh_dt(&self, period: f64) -> (f64, usize) {
        let dt_cfl = self
            .grids
            .iter()
            .zip(&self.max_speed)
            .map(|(g, &c)| g.dx / c)
            .fold(f64::INFINITY, f64::min)
            * self.cfg.cfl;
        let s = self.cfg.samples_per_cycle;
        let m = ((period / (s as f64 * dt_cfl)).ceil() as usize).max(1);
        (period / (m * s) as f64, m)
    }

    /// Runs cycles until periodic. `on_cycle` is called after every cycle; returning false
    /// interrupts the run.
    pub fn run_periodic(&mut self, on_cycle: &mut dyn FnMut(&CycleReport) -> bool) -> Result<Solution, SolverError> {
        let start = Instant::now();
        let period = self.tree.inflow.period_s();
        let samples = self.cfg.samples_per_cycle;
        let n_probes = self.probes.len();
        let mid: Vec<usize> = (0..self.tree.vessels.len())
            .map(|v| {
                self.probes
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
        let cells: Vec<usize> = self.grids.iter().map(|g| g.cells).collect();
        let total_cells: usize = cells.iter().sum();
        let mut cycle = 0;
        let mut starts: Vec<Vec<f64>> = Vec::new();
        loop {
            cycle += 1;
            // Extrapolation pays off over many cycles (the coarse warm start, or a run without
            // one); after a warm start the fine run needs only two or three cycles.
            if self.cfg.extrapolate && self.cfg.warm_start_coarsening == 1 {
                self.extrapolate_slow_mode(&mut starts);
            }
            // A cycle whose Courant number exceeds 1, or that fails numerically (an instability
            // between two CFL checks), is rerun from its start with a 20% smaller time step
            // (the step is chosen from the speeds seen so far, which a stiffer systole can
            // exceed); after three retries the error is returned.
            let snapshot = self.state_vector();
            let mut retries = 0;
            let (dt, steps, traces, mut budget, speeds_before) = loop {
                let (dt, m) = self.choose_dt(period);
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
                budget.stored_start_m3 = self.stored_volume();
                let speeds_before = std::mem::replace(&mut self.max_speed, vec![0.0; self.grids.len()]);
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
                        self.set_state_vector(&snapshot);
                        self.max_speed = speeds_before.iter().map(|c| c / 0.8).collect();
                        let fresh = self.fresh_dt(period);
                        self.dt = Some(fresh);
                    }
                    Err(e) => return Err(e),
                }
            };
            if cycle == 1 && self.cfg.warm_start_coarsening == 1 {
                // The first cycle's speeds include the start-up transient; keep the estimate.
                self.max_speed
                    .iter_mut()
                    .zip(&speeds_before)
                    .for_each(|(c, b)| *c = c.max(*b));
            }
            total_steps += steps;
            cell_updates += (steps * total_cells) as u64;
            budget.stored_end_m3 = self.stored_volume();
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
                    probes: self.probes.clone(),
                    traces,
                    budget,
                });
            }
        }
    }

    /// The state as one vector (cells, boundary faces, junctions, Windkessels).
    fn state_vector(&self) -> Vec<f64> {
        let mut v = Vec::new();
        for st in &self.states {
            v.extend_from_slice(&st.a);
            v.extend_from_slice(&st.q);
            v.extend(st.prev_end.iter().flatten());
        }
        v.extend_from_slice(&self.node_p);
        v.extend(self.wk.iter().flat_map(|w| [w.p_c, w.q]));
        v
    }

    fn set_state_vector(&mut self, v: &[f64]) {
        let mut it = v.iter().copied();
        for st in &mut self.states {
            st.a.iter_mut()
                .chain(st.q.iter_mut())
                .chain(st.prev_end.iter_mut().flatten())
                .for_each(|x| *x = it.next().expect("state vector length"));
        }
        self.node_p
            .iter_mut()
            .for_each(|x| *x = it.next().expect("state vector length"));
        for w in &mut self.wk {
            w.p_c = it.next().expect("state vector length");
            w.q = it.next().expect("state vector length");
        }
    }

    /// Cycle-start extrapolation of the slowest transient. The periodic state x* is the fixed
    /// point of the one-cycle map; near it the changes d_k = x_k - x_{k-1} of the cycle-start
    /// states shrink by a nearly constant ratio r (the slow Windkessel-charging mode, r ~
    /// exp(-T / tau) with tau ~ R_total C_total ~ 1 s). Given three consecutive starts, r is
    /// estimated by least squares and the state jumps to x_k + d_k r / (1 - r) (Aitken /
    /// minimal-polynomial extrapolation of order one). Applied once per three cycles, only
    /// when 0 < r < 0.95.
    fn extrapolate_slow_mode(&mut self, starts: &mut Vec<Vec<f64>>) {
        starts.push(self.state_vector());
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
                self.set_state_vector(&next);
            }
        }
        starts.clear();
        starts.push(self.state_vector());
    }

    /// Converges the same tree on a coarser grid and interpolates its periodic state onto this
    /// grid (cells, junction pressures, Windkessel states, wave speeds). Returns the coarse
    /// run's (steps, cell updates).
    fn warm_start(&mut self) -> Result<(usize, u64), SolverError> {
        let mut cfg = self.cfg.clone();
        cfg.dx_max_m *= self.cfg.warm_start_coarsening as f64;
        cfg.min_cells = 1;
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
        let (cdt, cm) = coarse.choose_dt(sol.period_s);
        let coarse_burn = ((1.0 - BURN_IN) * (cm * cfg.samples_per_cycle) as f64).round() as usize;
        coarse.advance(0.0, cdt, coarse_burn)?;
        // Transfer pressure and flow (areas follow from this grid's own geometry).
        for v in 0..self.grids.len() {
            let (g, cg, cs) = (&self.grids[v], &coarse.grids[v], &coarse.states[v]);
            let len = self.tree.vessels[v].length_m;
            for i in 0..g.cells {
                let xi = (i as f64 + 0.5) / g.cells as f64;
                let [_, q, p] = sample_probe(cg, cs, xi);
                self.states[v].a[i] = self.tree.section(v, xi * len).area(p);
                self.states[v].q[i] = q;
            }
            for end in 0..2 {
                let [_, q, p] = cs.prev_end[end];
                let a = self.tree.section(v, end as f64 * len).area(p);
                self.states[v].prev_end[end] = [a, q, p];
            }
        }
        self.node_p.clone_from(&coarse.node_p);
        self.wk.clone_from(&coarse.wk);
        self.max_speed.clone_from(&coarse.max_speed);
        let period = sol.period_s;
        let (dt, m) = self.choose_dt(period);
        let steps = m * self.cfg.samples_per_cycle;
        let burn = steps - ((1.0 - BURN_IN) * steps as f64).round() as usize;
        self.advance((steps - burn) as f64 * dt, dt, burn)?;
        let total_cells: usize = self.grids.iter().map(|g| g.cells).sum();
        let coarse_cells: usize = coarse.grids.iter().map(|g| g.cells).sum();
        Ok((
            sol.total_steps + coarse_burn + burn,
            sol.cell_updates + (coarse_burn * coarse_cells + burn * total_cells) as u64,
        ))
    }

    /// Runs `n` steps from time `t0` without recording.
    fn advance(&mut self, t0: f64, dt: f64, n: usize) -> Result<(), SolverError> {
        let mut traces = Vec::new();
        let mut budget = VolumeBudget::empty(self.tree);
        for k in 0..n {
            self.step(t0 + k as f64 * dt, dt, 0, None, &mut traces, &mut budget)?;
        }
        Ok(())
    }

    /// One time step t^n -> t^{n+1}.
    fn step(
        &mut self,
        t: f64,
        dt: f64,
        cycle: usize,
        sample: Option<usize>,
        traces: &mut [Trace],
        budget: &mut VolumeBudget,
    ) -> Result<(), SolverError> {
        let flow = self.flow;
        for v in 0..self.grids.len() {
            with_law!(self, v, |law| step::predictor(
                &law,
                &self.grids[v],
                &mut self.states[v],
                flow,
                dt
            ));
        }
        if sample.is_some() {
            self.check_states(t, dt, cycle)?;
        }
        let t_half = t + 0.5 * dt;
        let q_in = self.tree.inflow.at(t_half);
        let p_out = self.tree.venous_pressure_pa;
        for (k, node) in self.tree.nodes().iter().enumerate() {
            self.ends.clear();
            for (&v, distal) in node
                .incoming
                .iter()
                .map(|v| (v, true))
                .chain(node.outgoing.iter().map(|v| (v, false)))
            {
                let (q0, m) = with_law!(self, v, |law| step::end_characteristic(
                    &law,
                    &self.grids[v],
                    &self.states[v],
                    flow,
                    dt,
                    distal
                ));
                let law = self.end_laws[v][distal as usize];
                self.ends.push(EndRelation {
                    sign: if distal { 1.0 } else { -1.0 },
                    q0,
                    m,
                    law,
                });
            }
            self.wk_affine.clear();
            for &w in &node.windkessels {
                self.wk_affine.push(windkessel::affine_flow(
                    &self.tree.windkessels[w],
                    &self.wk[w],
                    dt,
                    p_out,
                ));
            }
            let inflow = if node.inlet { q_in } else { 0.0 };
            let p = junction::solve(&self.ends, &self.wk_affine, inflow, self.table.as_ref(), self.node_p[k]).ok_or(
                SolverError::Junction {
                    vessel: self.tree.vessels[*node.incoming.first().or(node.outgoing.first()).unwrap()].id,
                    time_s: t_half,
                },
            )?;
            self.node_p[k] = p;
            let (mut vin, mut vout) = (inflow, 0.0);
            let g = self.table.as_ref().map_or(0.0, |t| t.constants().g(p));
            for (e, (&v, distal)) in self.ends.iter().zip(
                node.incoming
                    .iter()
                    .map(|v| (v, true))
                    .chain(node.outgoing.iter().map(|v| (v, false))),
            ) {
                let a = e.law.area(p, g);
                let q = e.q0 + e.m * a;
                let st = &mut self.states[v];
                let j = if distal { st.af.len() - 1 } else { 0 };
                st.af[j] = a;
                st.qf[j] = q;
                st.p_end[distal as usize] = p;
                if distal {
                    vin += q;
                } else {
                    vout += q;
                }
            }
            for &w in &node.windkessels {
                let q = windkessel::advance(&self.tree.windkessels[w], &mut self.wk[w], dt, p_out, p);
                budget.windkessel_m3[w] += q * dt;
                vout += q;
            }
            budget.node_in_m3[k] += vin * dt;
            budget.node_out_m3[k] += vout * dt;
        }
        budget.inflow_m3 += q_in * dt;
        if let Some(i) = sample {
            for (probe, trace) in self.probes.iter().zip(traces.iter_mut()) {
                let [a, q, p] = sample_probe(&self.grids[probe.vessel], &self.states[probe.vessel], probe.xi);
                trace.a_m2[i] = a;
                trace.q_m3_s[i] = q;
                trace.p_pa[i] = p;
            }
        }
        for v in 0..self.grids.len() {
            with_law!(self, v, |law| step::corrector(
                &law,
                &self.grids[v],
                &mut self.states[v],
                flow,
                dt
            ));
        }
        Ok(())
    }

    /// Finite, positive states and the Courant number (run at output samples).
    fn check_states(&mut self, t: f64, dt: f64, cycle: usize) -> Result<(), SolverError> {
        for v in 0..self.grids.len() {
            let (g, st) = (&self.grids[v], &self.states[v]);
            let speed = with_law!(self, v, |law| {
                use law::PointLaw;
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
                    let ct = (c2 + self.flow.alpha * (self.flow.alpha - 1.0) * u * u).sqrt();
                    speed = speed.max((self.flow.alpha * u).abs() + ct);
                }
                speed
            });
            let courant = speed * dt / g.dx;
            if courant > 1.0 {
                return Err(SolverError::Cfl {
                    vessel: self.tree.vessels[v].id,
                    courant,
                    limit: 1.0,
                    time_s: t,
                });
            }
            self.max_speed[v] = self.max_speed[v].max(speed);
        }
        Ok(())
    }
}

/// (A, Q, P) at xi along a vessel at t^n, interpolating cell centres and the boundary states
/// (the mean of the half steps either side of t^n).
fn sample_probe(g: &VesselGrid, st: &VesselState, xi: f64) -> [f64; 3] {
    let n = g.cells;
    let x = xi * g.dx * n as f64;
    let end = |e: usize| {
        let (a, b) = (st.prev_end[e], st.end_state(e));
        [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]), 0.5 * (a[2] + b[2])]
    };
    let cell = |i: usize| [st.a[i], st.q[i], st.p[i]];
    let lerp = |u: [f64; 3], v: [f64; 3], w: f64| {
        [
            u[0] + w * (v[0] - u[0]),
            u[1] + w * (v[1] - u[1]),
            u[2] + w * (v[2] - u[2]),
        ]
    };
    let pos = x / g.dx - 0.5;
    if pos <= 0.0 {
        lerp(end(0), cell(0), x / (0.5 * g.dx))
    } else if pos >= (n - 1) as f64 {
        lerp(end(1), cell(n - 1), (n as f64 * g.dx - x) / (0.5 * g.dx))
    } else {
        let i = pos.floor() as usize;
        lerp(cell(i), cell(i + 1), pos - i as f64)
    }
}
