//! Linear (frequency-domain) transmission-line model of a network.
//!
//! Each vessel is linearised about a mean pressure P_bar: per unit length a series impedance
//! Z' = R' + i w L' (R' = rho K_R / A^2, L' = rho / A) and a shunt admittance Y' = i w C'
//! (C' = dA/dP at P_bar). Tapered vessels are cut into short uniform pieces whose ABCD
//! (transmission) matrices are multiplied, which eliminates the internal nodes exactly; what
//! remains is a nodal admittance system over the junctions only (about 100 unknowns for
//! `reymond96`), solved per harmonic. Windkessels are admittances to the venous pressure.
//! Anastomoses need nothing special: the nodal system handles any graph.

use nalgebra::{Complex, DMatrix, DVector};

use crate::Inflow;
use crate::solver::steady;
use crate::tree::Tree;
use crate::tube_law::{Section, TubeLaw};

/// Complex number.
pub type C64 = Complex<f64>;

/// Length of the uniform pieces a tapered vessel is cut into, m.
pub const PIECE_LENGTH_M: f64 = 2e-3;

#[derive(Debug, Clone, Copy)]
struct Piece {
    len: f64,
    r: f64,
    l: f64,
    c: f64,
}

/// ABCD matrix [[a, b], [c, d]]: (P1, Q1) = M (P2, Q2), flows in +x.
#[derive(Debug, Clone, Copy)]
struct Abcd {
    a: C64,
    b: C64,
    c: C64,
    d: C64,
}

impl Abcd {
    fn identity() -> Self {
        let (o, z) = (C64::new(1.0, 0.0), C64::new(0.0, 0.0));
        Self { a: o, b: z, c: z, d: o }
    }
    fn mul(&self, o: &Abcd) -> Abcd {
        Abcd {
            a: self.a * o.a + self.b * o.c,
            b: self.a * o.b + self.b * o.d,
            c: self.c * o.a + self.d * o.c,
            d: self.c * o.b + self.d * o.d,
        }
    }
}

/// sinh(x)/x, accurate near 0.
fn sinhc(x: C64) -> C64 {
    if x.norm() < 1e-3 {
        let x2 = x * x;
        C64::new(1.0, 0.0) + x2 / 6.0 + x2 * x2 / 120.0
    } else {
        x.sinh() / x
    }
}

impl Piece {
    /// Transmission matrix of the piece at angular frequency `omega`.
    fn abcd(&self, omega: f64) -> Abcd {
        let zs = C64::new(self.r, omega * self.l) * self.len;
        let ys = C64::new(0.0, omega * self.c) * self.len;
        let g = (zs * ys).sqrt();
        let ch = g.cosh();
        let sc = sinhc(g);
        Abcd {
            a: ch,
            b: zs * sc,
            c: ys * sc,
            d: ch,
        }
    }
}

/// A network linearised about its mean pressures.
#[derive(Debug, Clone)]
pub struct LinearNetwork<'t> {
    tree: &'t Tree,
    pieces: Vec<Vec<Piece>>,
    mean_p: Vec<f64>,
}

/// Node pressures and vessel-end flows at one harmonic.
#[derive(Debug, Clone)]
pub struct Harmonic {
    /// Angular frequency, rad/s.
    pub omega: f64,
    /// Complex pressure at every node, Pa.
    pub node_p: Vec<C64>,
    /// Complex flow entering each vessel at its proximal end, m^3/s.
    pub vessel_q: Vec<C64>,
}

impl<'t> LinearNetwork<'t> {
    /// Linearises about the steady mean-flow solution (vessel mean pressure = mean of its end
    /// node pressures), or about the given per-vessel mean pressures (Pa).
    pub fn new(tree: &'t Tree, mean_pressure: Option<Vec<f64>>) -> Self {
        let mean_p = mean_pressure.unwrap_or_else(|| {
            let (p, _) = steady::steady_state(tree, tree.inflow.mean_m3_s());
            (0..tree.vessels.len())
                .map(|i| 0.5 * (p[tree.proximal_node(i)] + p[tree.distal_node(i)]))
                .collect()
        });
        let rho = tree.blood.density_kg_m3;
        let kr = tree.profile.friction_m2_s(&tree.blood);
        let pieces = tree
            .vessels
            .iter()
            .enumerate()
            .map(|(i, v)| {
                let n = (v.length_m / PIECE_LENGTH_M).ceil().max(1.0) as usize;
                let len = v.length_m / n as f64;
                (0..n)
                    .map(|k| {
                        let s = Section::of(tree, i, (k as f64 + 0.5) * len);
                        let a = s.area(mean_p[i]);
                        Piece {
                            len,
                            r: rho * kr / (a * a),
                            l: rho / a,
                            c: s.compliance(mean_p[i]),
                        }
                    })
                    .collect()
            })
            .collect();
        Self { tree, pieces, mean_p }
    }

    /// The tree.
    pub fn tree(&self) -> &Tree {
        self.tree
    }

    /// Mean pressure each vessel is linearised about, Pa.
    pub fn mean_pressure(&self) -> &[f64] {
        &self.mean_p
    }

    fn vessel_abcd(&self, v: usize, omega: f64) -> Abcd {
        self.pieces[v]
            .iter()
            .fold(Abcd::identity(), |m, p| m.mul(&p.abcd(omega)))
    }

    /// Solves the nodal system at `omega` with flow `q_in` into the inlet node and, when
    /// `probe` is Some(vessel), with that vessel's proximal end detached onto its own node fed
    /// by a unit flow instead (for its input impedance). Returns node pressures (the detached
    /// node last) and proximal vessel flows.
    fn solve(&self, omega: f64, q_in: C64, probe: Option<usize>) -> (Vec<C64>, Vec<C64>) {
        let tree = self.tree;
        let k = tree.nodes().len() + usize::from(probe.is_some());
        let mut y = DMatrix::<C64>::zeros(k, k);
        let mut j = DVector::<C64>::zeros(k);
        let mats: Vec<Abcd> = (0..tree.vessels.len()).map(|v| self.vessel_abcd(v, omega)).collect();
        let prox = |v: usize| if probe == Some(v) { k - 1 } else { tree.proximal_node(v) };
        for (v, m) in mats.iter().enumerate() {
            let (a, b) = (prox(v), tree.distal_node(v));
            let inv_b = m.b.inv();
            y[(a, a)] += m.d * inv_b;
            y[(a, b)] -= inv_b;
            y[(b, a)] -= inv_b;
            y[(b, b)] += m.a * inv_b;
        }
        for w in &tree.windkessels {
            let b = tree.distal_node(w.vessel);
            let z = crate::solver::windkessel::impedance(w, omega);
            let zc = C64::new(z.0, z.1);
            y[(b, b)] += zc.inv();
            if omega == 0.0 {
                j[b] += tree.venous_pressure_pa / zc;
            }
        }
        // A node left with nothing attached (the inlet node when probing the inlet vessel) is
        // pinned to zero so the system stays regular.
        for n in 0..k {
            if y[(n, n)] == C64::new(0.0, 0.0) {
                y[(n, n)] = C64::new(1.0, 0.0);
            }
        }
        match probe {
            Some(_) => j[k - 1] += C64::new(1.0, 0.0),
            None => {
                let inlet = tree.proximal_node(tree.inlet_vessel);
                j[inlet] += q_in;
            }
        }
        let p = y
            .lu()
            .solve(&j)
            .expect("nodal admittance matrix of a connected network is regular");
        let q = mats
            .iter()
            .enumerate()
            .map(|(v, m)| (m.d * p[prox(v)] - p[tree.distal_node(v)]) / m.b)
            .collect();
        (p.iter().copied().collect(), q)
    }

    /// One harmonic of the network's response to inflow `q_in` (complex amplitude).
    pub fn harmonic(&self, omega: f64, q_in: C64) -> Harmonic {
        let (node_p, vessel_q) = self.solve(omega, q_in, None);
        Harmonic {
            omega,
            node_p,
            vessel_q,
        }
    }

    /// Input impedance looking into vessel `v` at its proximal end, with the rest of the
    /// network downstream of it in place (its parents and siblings detached), Pa s/m^3.
    pub fn input_impedance(&self, v: usize, omega: f64) -> C64 {
        let (p, _) = self.solve(omega, C64::new(0.0, 0.0), Some(v));
        p[p.len() - 1]
    }

    /// (P, Q) at position `x_m` along vessel `v` for one harmonic (marching from the proximal
    /// end through the pieces).
    pub fn state_at(&self, h: &Harmonic, v: usize, x_m: f64) -> (C64, C64) {
        let mut p = h.node_p[self.tree.proximal_node(v)];
        let mut q = h.vessel_q[v];
        let mut x = 0.0;
        for piece in &self.pieces[v] {
            let step = piece.len.min(x_m - x);
            if step <= 0.0 {
                break;
            }
            let part = Piece { len: step, ..*piece };
            let m = part.abcd(h.omega);
            // Inverse of a reciprocal (det = 1) ABCD: (P2, Q2) = [[d, -b], [-c, a]] (P1, Q1).
            let (p2, q2) = (m.d * p - m.b * q, -m.c * p + m.a * q);
            p = p2;
            q = q2;
            x += step;
        }
        (p, q)
    }

    /// Periodic response to the tree's inflow with `harmonics` harmonics.
    pub fn periodic(&self, harmonics: usize) -> PeriodicSolution<'_, 't> {
        self.periodic_with(&self.tree.inflow, harmonics)
    }

    /// Periodic response to an arbitrary inflow with the tree's period.
    pub fn periodic_with(&self, inflow: &Inflow, harmonics: usize) -> PeriodicSolution<'_, 't> {
        let period = inflow.period_s();
        let coeffs = fourier_coefficients(inflow, harmonics);
        let hs = coeffs
            .iter()
            .enumerate()
            .map(|(n, &qn)| self.harmonic(2.0 * std::f64::consts::PI * n as f64 / period, qn))
            .collect();
        PeriodicSolution {
            net: self,
            period_s: period,
            harmonics: hs,
        }
    }
}

/// Complex Fourier coefficients c_n (n = 0..=harmonics) of a periodic inflow, with
/// Q(t) = c_0 + 2 Re sum_{n>=1} c_n e^{i n w t}; the mean c_0 is exact, the others use 4096
/// samples.
pub fn fourier_coefficients(inflow: &Inflow, harmonics: usize) -> Vec<C64> {
    let m = 4096;
    let period = inflow.period_s();
    let samples: Vec<f64> = (0..m).map(|i| inflow.at(period * i as f64 / m as f64)).collect();
    (0..=harmonics)
        .map(|n| {
            if n == 0 {
                return C64::new(inflow.mean_m3_s(), 0.0);
            }
            let s: C64 = samples
                .iter()
                .enumerate()
                .map(|(i, &q)| q * C64::from_polar(1.0, -2.0 * std::f64::consts::PI * (n * i) as f64 / m as f64))
                .sum();
            s / m as f64
        })
        .collect()
}

/// The linear periodic solution: harmonics of node pressures and vessel flows.
pub struct PeriodicSolution<'n, 't> {
    net: &'n LinearNetwork<'t>,
    /// Period, s.
    pub period_s: f64,
    /// Harmonics 0..=N.
    pub harmonics: Vec<Harmonic>,
}

impl PeriodicSolution<'_, '_> {
    /// Pressure (Pa) and flow (m^3/s) at xi along vessel `v`, at times `t`.
    pub fn waveform(&self, v: usize, xi: f64, t: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let x = xi * self.net.tree.vessels[v].length_m;
        let states: Vec<(C64, C64)> = self.harmonics.iter().map(|h| self.net.state_at(h, v, x)).collect();
        let eval = |pick: &dyn Fn(&(C64, C64)) -> C64, t: f64| {
            let mut s = pick(&states[0]).re;
            for (h, st) in self.harmonics.iter().zip(&states).skip(1) {
                s += 2.0 * (pick(st) * C64::from_polar(1.0, h.omega * t)).re;
            }
            s
        };
        (
            t.iter().map(|&t| eval(&|s| s.0, t)).collect(),
            t.iter().map(|&t| eval(&|s| s.1, t)).collect(),
        )
    }

    /// Pressure (Pa) and flow (m^3/s) at several xi along vessel `v` at one time `t`.
    pub fn profile_at(&self, v: usize, xi: &[f64], t: f64) -> (Vec<f64>, Vec<f64>) {
        let len = self.net.tree.vessels[v].length_m;
        let (mut p, mut q) = (vec![0.0; xi.len()], vec![0.0; xi.len()]);
        for (n, h) in self.harmonics.iter().enumerate() {
            let w = if n == 0 {
                C64::new(1.0, 0.0)
            } else {
                C64::from_polar(2.0, h.omega * t)
            };
            // March once through the (uniform) pieces, picking off the positions in order.
            let pieces = &self.net.pieces[v];
            let l = pieces[0].len;
            let mut order: Vec<usize> = (0..xi.len()).collect();
            order.sort_by(|&a, &b| xi[a].total_cmp(&xi[b]));
            let (mut x, mut ps, mut qs) = (0.0, h.node_p[self.net.tree.proximal_node(v)], h.vessel_q[v]);
            for &k in &order {
                let target = xi[k] * len;
                while x < target - 1e-12 * len {
                    let idx = (((x + 1e-12 * len) / l).floor() as usize).min(pieces.len() - 1);
                    let step = ((idx + 1) as f64 * l).min(len).min(target) - x;
                    let m = Piece {
                        len: step,
                        ..pieces[idx]
                    }
                    .abcd(h.omega);
                    let (p2, q2) = (m.d * ps - m.b * qs, -m.c * ps + m.a * qs);
                    ps = p2;
                    qs = q2;
                    x += step;
                }
                p[k] += (ps * w).re;
                q[k] += (qs * w).re;
            }
        }
        (p, q)
    }

    /// Pressure at node `k` at time `t`, Pa.
    pub fn node_value_at(&self, k: usize, t: f64) -> f64 {
        self.harmonics
            .iter()
            .enumerate()
            .map(|(n, h)| {
                if n == 0 {
                    h.node_p[k].re
                } else {
                    2.0 * (h.node_p[k] * C64::from_polar(1.0, h.omega * t)).re
                }
            })
            .sum()
    }

    /// Flow through Windkessel `w` (index in the tree) at time `t`, m^3/s.
    pub fn windkessel_flow_at(&self, w: usize, t: f64) -> f64 {
        let tree = self.net.tree;
        let wk = &tree.windkessels[w];
        let k = tree.distal_node(wk.vessel);
        self.harmonics
            .iter()
            .enumerate()
            .map(|(n, h)| {
                let (zr, zi) = crate::solver::windkessel::impedance(wk, h.omega);
                if n == 0 {
                    (h.node_p[k].re - tree.venous_pressure_pa) / zr
                } else {
                    2.0 * (h.node_p[k] / C64::new(zr, zi) * C64::from_polar(1.0, h.omega * t)).re
                }
            })
            .sum()
    }

    /// Complex pressure at node `k` and flow into vessel `v` for harmonic `n`.
    pub fn node_and_flow(&self, n: usize, node: usize, v: usize) -> (C64, C64) {
        (self.harmonics[n].node_p[node], self.harmonics[n].vessel_q[v])
    }
}
