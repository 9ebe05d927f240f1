//! Two-step (Richtmyer) Lax-Wendroff finite-volume update of one vessel.
//!
//! Predictor: face states at t^{n+1/2} from the neighbouring cells,
//!   U_{j}^{*} = (U_{j-1} + U_j)/2 - dt/(2 dx) (F_j - F_{j-1}) + dt/4 (S_{j-1} + S_j),
//! boundary faces come from the junction solve; corrector:
//!   U_i^{n+1} = U_i - dt/dx (F*_{i+1} - F*_i) + dt/2 (S*_i + S*_{i+1}).
//! Second order in space and time for smooth flow; mass is conserved exactly because the mass
//! flux at a vessel end is the junction flow.

use super::grid::VesselGrid;
use super::law::PointLaw;

/// Evolving state of one vessel and its scratch space.
#[derive(Debug, Clone)]
pub(crate) struct VesselState {
    /// Cell areas at t^n, m^2.
    pub a: Vec<f64>,
    /// Cell flows at t^n, m^3/s.
    pub q: Vec<f64>,
    /// Cell pressures at t^n (filled by the predictor), Pa.
    pub p: Vec<f64>,
    f2: Vec<f64>,
    s: Vec<f64>,
    /// Face areas at t^{n+1/2}.
    pub af: Vec<f64>,
    /// Face flows at t^{n+1/2}.
    pub qf: Vec<f64>,
    /// Pressures at the two boundary faces (x = 0, x = L) at t^{n+1/2}.
    pub p_end: [f64; 2],
    /// Boundary face (A, Q, P) at the previous half step, for sampling at t^n.
    pub prev_end: [[f64; 3]; 2],
    ff2: Vec<f64>,
    fs: Vec<f64>,
}

impl VesselState {
    pub fn new(cells: usize) -> Self {
        let z = |n| vec![0.0; n];
        Self {
            a: z(cells),
            q: z(cells),
            p: z(cells),
            f2: z(cells),
            s: z(cells),
            af: z(cells + 1),
            qf: z(cells + 1),
            p_end: [0.0; 2],
            prev_end: [[0.0; 3]; 2],
            ff2: z(cells + 1),
            fs: z(cells + 1),
        }
    }

    /// Boundary face state (A, Q, P) at t^{n+1/2}; `end` 0 = proximal, 1 = distal.
    pub fn end_state(&self, end: usize) -> [f64; 3] {
        let j = if end == 0 { 0 } else { self.af.len() - 1 };
        [self.af[j], self.qf[j], self.p_end[end]]
    }

    /// Sets the boundary face state (A, Q, P) at t^{n+1/2} of the `distal` or proximal end.
    pub fn set_end(&mut self, distal: bool, [a, q, p]: [f64; 3]) {
        let j = if distal { self.af.len() - 1 } else { 0 };
        self.af[j] = a;
        self.qf[j] = q;
        self.p_end[distal as usize] = p;
    }
}

/// Flow constants shared by all vessels of a tree.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Flow {
    pub alpha: f64,
    /// Friction coefficient K_R, m^2/s.
    pub kr: f64,
}

/// Predictor: cell pressures and fluxes at t^n, interior face states at t^{n+1/2}.
pub(crate) fn predictor<L: PointLaw>(law: &L, g: &VesselGrid, st: &mut VesselState, flow: Flow, dt: f64) {
    let n = g.cells;
    let (a, q) = (&st.a[..n], &st.q[..n]);
    let (p, f2, s) = (&mut st.p[..n], &mut st.f2[..n], &mut st.s[..n]);
    let (aref, inv, tau) = (&g.a_ref_cell[..n], &g.inv_a_ref_cell[..n], &g.tau_cell[..n]);
    for i in 0..n {
        let (pi, bi) = law.p_and_b(a[i], aref[i], inv[i]);
        let inv_a = 1.0 / a[i];
        p[i] = pi;
        f2[i] = flow.alpha * q[i] * q[i] * inv_a + bi;
        s[i] = -flow.kr * q[i] * inv_a + law.taper_source(a[i], bi, aref[i], tau[i]);
    }
    let r = 0.5 * dt / g.dx;
    let h = 0.25 * dt;
    let (af, qf) = (&mut st.af[..n + 1], &mut st.qf[..n + 1]);
    for j in 1..n {
        af[j] = 0.5 * (a[j - 1] + a[j]) - r * (q[j] - q[j - 1]);
        qf[j] = 0.5 * (q[j - 1] + q[j]) - r * (f2[j] - f2[j - 1]) + h * (s[j - 1] + s[j]);
    }
}

/// Corrector: advance cells to t^{n+1} from the face states (boundary faces already set).
pub(crate) fn corrector<L: PointLaw>(law: &L, g: &VesselGrid, st: &mut VesselState, flow: Flow, dt: f64) {
    let n = g.cells;
    let (af, qf) = (&st.af[..n + 1], &st.qf[..n + 1]);
    let (ff2, fs) = (&mut st.ff2[..n + 1], &mut st.fs[..n + 1]);
    let (aref, inv, tau) = (&g.a_ref_face[..n + 1], &g.inv_a_ref_face[..n + 1], &g.tau_face[..n + 1]);
    for j in 0..=n {
        let (_, bj) = law.p_and_b(af[j], aref[j], inv[j]);
        let inv_a = 1.0 / af[j];
        ff2[j] = flow.alpha * qf[j] * qf[j] * inv_a + bj;
        fs[j] = -flow.kr * qf[j] * inv_a + law.taper_source(af[j], bj, aref[j], tau[j]);
    }
    let r = dt / g.dx;
    let h = 0.5 * dt;
    let (a, q) = (&mut st.a[..n], &mut st.q[..n]);
    for i in 0..n {
        a[i] -= r * (qf[i + 1] - qf[i]);
        q[i] += -r * (ff2[i + 1] - ff2[i]) + h * (fs[i] + fs[i + 1]);
    }
    st.prev_end = [[af[0], qf[0], st.p_end[0]], [af[n], qf[n], st.p_end[1]]];
}

/// The outgoing characteristic at a vessel end, traced back to t^n and written as the
/// affine relation Q_b = q0 + m A_b between the end's area and flow at t^n + `dt`/2 (`dt` is
/// the vessel's own step, or for a vessel meeting one in local steps twice the time to that
/// local step's half time).
///
/// Along dx/dt = lambda = alpha u +- c~ (c~^2 = c^2 + alpha (alpha - 1) u^2) the left
/// eigenvector l = (-alpha u +- c~, 1) of the flux Jacobian gives l . dU/dt = l . S', with
/// S' = (0, -K_R Q/A + c^2 dA/dx|_P) the source of the quasi-linear form. Freezing l at the
/// foot is an O(dt^2) local error, so the boundary stays second order. With `deep` (a vessel
/// meeting one in local steps) a foot beyond the end's half cell is interpolated between cell
/// centres, and l and S' are taken at the path's midpoint; otherwise the end's two cells are
/// extrapolated, as in every vessel's own step.
pub(crate) fn end_characteristic<L: PointLaw>(
    law: &L,
    g: &VesselGrid,
    st: &VesselState,
    flow: Flow,
    dt: f64,
    distal: bool,
    deep: bool,
) -> (f64, f64) {
    let n = g.cells;
    let (i0, i1) = if distal {
        (n - 1, n.saturating_sub(2))
    } else {
        (0, 1.min(n - 1))
    };
    let sign = if distal { 1.0 } else { -1.0 };
    let speed = |a: f64, q: f64, p: f64, aref: f64| {
        let u = q / a;
        let c2 = law.c2(a, p, aref);
        let ct = (c2 + flow.alpha * (flow.alpha - 1.0) * u * u).sqrt();
        (u, c2, ct)
    };
    // Foot of the characteristic: distance d = |lambda| dt/2 from the end, with cell i0's speed.
    let (u0, _, ct0) = speed(st.a[i0], st.q[i0], st.p[i0], g.a_ref_cell[i0]);
    let d = (flow.alpha * u0 + sign * ct0).abs() * 0.5 * dt;
    let ratio = |i: usize| st.a[i] * g.inv_a_ref_cell[i];
    let deep = deep && d > 0.5 * g.dx && i0 != i1;
    // (A, Q, A_ref, taper) at distance `d` from the end.
    let state_at = |d: f64| {
        if !deep || d <= 0.5 * g.dx {
            // Within the end's half cell (every vessel's own step): flow and the area ratio
            // A / A_ref are extrapolated linearly from cells i0 (centre at dx/2 from the end)
            // and i1; the reference area and taper come from the geometry (between the end
            // face and cell i0), so tapering is exact even with one cell.
            let j_end = if distal { n } else { 0 };
            let w = if i0 == i1 { 0.0 } else { (0.5 * g.dx - d) / g.dx };
            let we = d / (0.5 * g.dx);
            let aref = g.a_ref_face[j_end] + we * (g.a_ref_cell[i0] - g.a_ref_face[j_end]);
            let tau = g.tau_face[j_end] + we * (g.tau_cell[i0] - g.tau_face[j_end]);
            [
                (ratio(i0) + w * (ratio(i0) - ratio(i1))) * aref,
                st.q[i0] + w * (st.q[i0] - st.q[i1]),
                aref,
                tau,
            ]
        } else {
            // Deeper (a vessel meeting one in local steps is traced over up to twice its own
            // half step, less than one cell at its Courant number): interpolated between the
            // cell centres either side.
            let s = d / g.dx - 0.5;
            let j = (s.floor() as usize).min(n - 2);
            let f = (s - j as f64).min(1.0);
            let at = |j: usize| if distal { n - 1 - j } else { j };
            let (c0, c1) = (at(j), at(j + 1));
            let lerp = |x: &[f64]| x[c0] + f * (x[c1] - x[c0]);
            let aref = lerp(&g.a_ref_cell);
            [
                (ratio(c0) + f * (ratio(c1) - ratio(c0))) * aref,
                lerp(&st.q),
                aref,
                lerp(&g.tau_cell),
            ]
        }
    };
    let foot = state_at(d);
    // The characteristic's direction and source are taken at the foot while it lies within
    // the end's half cell; when it reaches deeper, at the path's midpoint, which keeps the
    // relation second order where the state changes across the path.
    let along = if deep { state_at(0.5 * d) } else { foot };
    let [am, qm, aref, tau] = along;
    let (pm, _) = law.p_and_b(am, aref, 1.0 / aref);
    let (u, c2, ct) = speed(am, qm, pm, aref);
    let src = -flow.kr * qm / am + c2 * law.area_slope(am, aref, tau);
    // l1 (A_b - A_f) + (Q_b - Q_f) = dt/2 src, l1 = -alpha u + sign c~.
    let l1 = -flow.alpha * u + sign * ct;
    let [af, qf, _, _] = foot;
    let q0 = qf + 0.5 * dt * src + l1 * af;
    (q0, -l1)
}
