//! The evolving state of a solver: every vessel's cells and boundary faces, the junction
//! pressures and the Windkessel states; how it starts, how it is sampled at a probe, and its
//! flat vector form (for retries and cycle extrapolation).

use super::InitialState;
use super::grid::VesselGrid;
use super::step::VesselState;
use super::windkessel::WindkesselState;
use crate::linear::LinearNetwork;
use crate::steady::steady_state;
use crate::tree::Tree;
use crate::tube_law::TubeLaw;
use crate::units::mmhg_to_pa;

/// Harmonics of the linear solution used for the initial state.
const LINEAR_INIT_HARMONICS: usize = 25;

/// The state at t^n (cells) and the latest half step (boundary faces, junctions, Windkessels).
pub(super) struct State {
    /// Per vessel: cells, boundary faces and scratch space.
    pub vessels: Vec<VesselState>,
    /// Per Windkessel outlet.
    pub wk: Vec<WindkesselState>,
    /// Per node: the junction pressure, Pa.
    pub node_p: Vec<f64>,
}

impl State {
    /// All zero, sized for `tree` on `grids`.
    pub fn new(tree: &Tree, grids: &[VesselGrid]) -> Self {
        Self {
            vessels: grids.iter().map(|g| VesselState::new(g.cells)).collect(),
            wk: vec![
                WindkesselState {
                    p_c: 0.0,
                    q: 0.0,
                    rate: 0.0
                };
                tree.windkessels.len()
            ],
            node_p: vec![0.0; tree.nodes().len()],
        }
    }

    /// Sets the initial state: the linear (transmission-line) periodic solution at t = 0, or
    /// the steady mean-flow solution (see [`InitialState`]); `max_speed` receives each
    /// vessel's initial estimate of its fastest characteristic speed. `wave_scale`: per
    /// Windkessel, its wave correction's scale ([`Tree::wave_scales`]).
    pub fn initialise(
        &mut self,
        tree: &Tree,
        grids: &[VesselGrid],
        initial: InitialState,
        wave_scale: &[f64],
        max_speed: &mut [f64],
    ) {
        let (p_steady, q_steady) = steady_state(tree, tree.inflow.mean_m3_s());
        let net = LinearNetwork::new(tree, None);
        let linear = (initial == InitialState::Linear).then(|| net.periodic(LINEAR_INIT_HARMONICS));
        let node_p: Vec<f64> = match &linear {
            Some(sol) => (0..tree.nodes().len()).map(|k| sol.node_value_at(k, 0.0)).collect(),
            None => p_steady.clone(),
        };
        for (i, v) in tree.vessels.iter().enumerate() {
            let g = &grids[i];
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
                self.vessels[i].a[c] = a;
                self.vessels[i].q[c] = qs[c];
                // Initial speed estimate: wave speed 50 mmHg above, plus 1 m/s.
                speed = speed.max(s.wave_speed(ps[c] + mmhg_to_pa(50.0)) + (qs[c] / a).abs() + 1.0);
            }
            max_speed[i] = speed;
            let (pe, qe) = match &linear {
                Some(sol) => sol.profile_at(i, &[0.0, 1.0], 0.0),
                None => (
                    vec![p_steady[tree.proximal_node(i)], p_steady[tree.distal_node(i)]],
                    vec![q_steady[i]; 2],
                ),
            };
            for (end, x) in [0.0, v.length_m].into_iter().enumerate() {
                let a = tree.section(i, x).area(pe[end]);
                self.vessels[i].prev_end[end] = [a, qe[end], pe[end]];
            }
        }
        for (k, w) in tree.windkessels.iter().enumerate() {
            let p = node_p[tree.distal_node(w.vessel)];
            let (p, q) = match &linear {
                // The three elements see the node's pressure less the wave correction at t = 0.
                Some(sol) => (
                    p - w.wave.as_ref().map_or(0.0, |c| wave_scale[k] * c.at(0.0)),
                    sol.windkessel_flow_at(k, 0.0),
                ),
                None => (p, (p - tree.venous_pressure_pa) / w.total_resistance()),
            };
            self.wk[k] = WindkesselState {
                p_c: p - w.r1_pa_s_m3 * q,
                q,
                rate: 0.0,
            };
        }
        self.node_p = node_p;
    }

    /// Blood volume in the vessels, m^3.
    pub fn stored_volume(&self, grids: &[VesselGrid]) -> f64 {
        self.vessels
            .iter()
            .zip(grids)
            .map(|(s, g)| s.a.iter().sum::<f64>() * g.dx)
            .sum()
    }

    /// The state as one vector (cells, boundary faces, junctions, Windkessels).
    pub fn to_vector(&self) -> Vec<f64> {
        let mut v = Vec::new();
        for st in &self.vessels {
            v.extend_from_slice(&st.a);
            v.extend_from_slice(&st.q);
            v.extend(st.prev_end.iter().flatten());
        }
        v.extend_from_slice(&self.node_p);
        v.extend(self.wk.iter().flat_map(|w| [w.p_c, w.q, w.rate]));
        v
    }

    /// Sets the state from a vector of [`State::to_vector`]'s layout.
    pub fn set_from_vector(&mut self, v: &[f64]) {
        let mut it = v.iter().copied();
        for st in &mut self.vessels {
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
            w.rate = it.next().expect("state vector length");
        }
    }
}

/// (A, Q, P) at xi along a vessel at t^n, interpolating cell centres and the boundary states
/// (the mean of the half steps either side of t^n).
pub(super) fn sample_probe(g: &VesselGrid, st: &VesselState, xi: f64) -> [f64; 3] {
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
