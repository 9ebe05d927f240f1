//! Linear (frequency-domain) transmission-line model of a network.
//!
//! Each vessel is linearised about a mean pressure P_bar: per unit length a series impedance
//! Z' = R' + i w L' (R' = rho K_R / A^2, L' = rho / A) and a shunt admittance Y' = i w C'
//! (C' = dA/dP at P_bar). Tapered vessels are cut into short uniform pieces whose ABCD
//! (transmission) matrices are multiplied, which eliminates the internal nodes exactly; what
//! remains is a nodal admittance system over the junctions only (about 100 unknowns for
//! `reymond96`), solved per harmonic. Windkessels are admittances to the venous pressure, a
//! stiffening one's C taken at its mean capacitor pressure.
//! Anastomoses need nothing special: the nodal system handles any graph.

use nalgebra::{Complex, DMatrix, DVector};

use crate::Inflow;
use crate::steady;
use crate::tree::{Tree, Windkessel};
use crate::tube_law::TubeLaw;

/// Complex number.
pub type C64 = Complex<f64>;

/// Length of the uniform pieces a tapered vessel is cut into, m.
pub const PIECE_LENGTH_M: f64 = 2e-3;

/// One short piece of a vessel with the mean state at its centre.
#[derive(Debug, Clone, Copy)]
struct Piece {
    len: f64,
    /// Mean area, compliance dA/dP, and their x-derivatives along the mean state.
    a: f64,
    c: f64,
    dadx: f64,
    dcdx: f64,
    /// Mean pressure gradient, Pa/m.
    dpdx: f64,
}

/// Transfer matrix T: (P, Q)(x + l) = T (P, Q)(x), flows in +x.
#[derive(Debug, Clone, Copy)]
struct Transfer([[C64; 2]; 2]);

impl Transfer {
    fn identity() -> Self {
        let (o, z) = (C64::new(1.0, 0.0), C64::new(0.0, 0.0));
        Self([[o, z], [z, o]])
    }
    /// `self` applied after `first`.
    fn after(&self, first: &Transfer) -> Transfer {
        let (a, b) = (&self.0, &first.0);
        let m = |i: usize, j: usize| a[i][0] * b[0][j] + a[i][1] * b[1][j];
        Transfer([[m(0, 0), m(0, 1)], [m(1, 0), m(1, 1)]])
    }
    fn apply(&self, p: C64, q: C64) -> (C64, C64) {
        (self.0[0][0] * p + self.0[0][1] * q, self.0[1][0] * p + self.0[1][1] * q)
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

/// Flow constants for the piece matrices.
#[derive(Debug, Clone, Copy)]
struct FlowConsts {
    rho: f64,
    alpha: f64,
    kr: f64,
}

impl Piece {
    /// Transfer matrix of the piece at angular frequency `omega` about mean flow `q` (m^3/s).
    ///
    /// Linearising continuity and momentum about the mean state (P_bar(x), A_bar(x), Q_bar)
    /// gives d/dx (dP, dQ) = M (dP, dQ) with
    ///   dQ' = -i w C dP,
    ///   K dP' = -(i w - 2 alpha Q A'/A^2 + K_R/A) dQ
    ///           - (-2 i w alpha Q C/A - alpha Q^2 C'/A^2 + 2 alpha Q^2 C A'/A^3 + C P'/rho - K_R Q C/A^2) dP,
    ///   K = A/rho - alpha Q^2 C / A^2.
    /// With Q = 0 this is the classical transmission line (Z' = R' + i w L', Y' = i w C').
    /// M is frozen at the piece centre and exponentiated exactly (2 x 2).
    fn transfer(&self, omega: f64, q: f64, k: FlowConsts) -> Transfer {
        let (a, c, al) = (self.a, self.c, k.alpha);
        let iw = C64::new(0.0, omega);
        let kk = a / k.rho - al * q * q * c / (a * a);
        let m12 = -(iw - 2.0 * al * q * self.dadx / (a * a) + k.kr / a) / kk;
        let m11 = -(-2.0 * iw * al * q * c / a - al * q * q * self.dcdx / (a * a)
            + 2.0 * al * q * q * c * self.dadx / (a * a * a)
            + c * self.dpdx / k.rho
            - k.kr * q * c / (a * a))
            / kk;
        let m21 = -iw * c;
        // exp(M l) = e^{tau l} (cosh(s l) I + sinh(s l)/s N), N = M - tau I (traceless),
        // s^2 = n^2 + m12 m21.
        let tau = 0.5 * m11;
        let n = m11 - tau;
        let l = self.len;
        let sl = ((n * n + m12 * m21) * l * l).sqrt();
        let (ch, sc) = (sl.cosh(), sinhc(sl) * l);
        let e = (tau * l).exp();
        Transfer([[e * (ch + sc * n), e * sc * m12], [e * sc * m21, e * (ch - sc * n)]])
    }
}

/// A network linearised about its mean pressures.
#[derive(Debug, Clone)]
pub struct LinearNetwork<'t> {
    tree: &'t Tree,
    pieces: Vec<Vec<Piece>>,
    mean_p: Vec<f64>,
    /// Mean flow through each vessel (from the DC solution), m^3/s.
    mean_q: Vec<f64>,
    /// The tree's Windkessels with C at their mean capacitor pressure (constant).
    outlets: Vec<Windkessel>,
    consts: FlowConsts,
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
    /// Linearises about the steady mean-flow solution (pressure linear between the vessel's end
    /// nodes), or about given mean pressures (Pa) at xi = 0, 1/2 and 1 of every vessel.
    pub fn new(tree: &'t Tree, mean_pressure: Option<Vec<[f64; 3]>>) -> Self {
        let profile = mean_pressure.unwrap_or_else(|| {
            let (p, _) = steady::steady_state(tree, tree.inflow.mean_m3_s());
            (0..tree.vessels.len())
                .map(|i| {
                    let (a, b) = (p[tree.proximal_node(i)], p[tree.distal_node(i)]);
                    [a, 0.5 * (a + b), b]
                })
                .collect()
        });
        // Quadratic through the mean pressures at xi = 0, 1/2, 1: small arteries lose tens of
        // mmHg along their length, and their compliance and resistance follow it.
        let at = |m: &[f64; 3], xi: f64| {
            m[0] * (1.0 - xi) * (1.0 - 2.0 * xi) + m[1] * 4.0 * xi * (1.0 - xi) + m[2] * xi * (2.0 * xi - 1.0)
        };
        let mean_p: Vec<f64> = profile.iter().map(|m| m[1]).collect();
        let consts = FlowConsts {
            rho: tree.blood.density_kg_m3,
            alpha: tree.profile.alpha,
            kr: tree.profile.friction_m2_s(&tree.blood),
        };
        let pieces = tree
            .vessels
            .iter()
            .enumerate()
            .map(|(i, v)| {
                let n = (v.length_m / PIECE_LENGTH_M).ceil().max(1.0) as usize;
                let len = v.length_m / n as f64;
                let state = |xi: f64| {
                    let s = tree.section(i, xi * v.length_m);
                    let p = at(&profile[i], xi);
                    (s.area(p), s.compliance(p), p)
                };
                (0..n)
                    .map(|k| {
                        let xi = (k as f64 + 0.5) / n as f64;
                        let h = 0.25 / n as f64;
                        let ((a, c, _), (a0, c0, p0), (a1, c1, p1)) = (state(xi), state(xi - h), state(xi + h));
                        let dx = 2.0 * h * v.length_m;
                        Piece {
                            len,
                            a,
                            c,
                            dadx: (a1 - a0) / dx,
                            dcdx: (c1 - c0) / dx,
                            dpdx: (p1 - p0) / dx,
                        }
                    })
                    .collect()
            })
            .collect();
        let outlets = tree
            .windkessels
            .iter()
            .map(|w| w.linearised(profile[w.vessel][2], tree.venous_pressure_pa))
            .collect();
        let mut net = Self {
            tree,
            pieces,
            mean_p,
            mean_q: vec![0.0; tree.vessels.len()],
            outlets,
            consts,
        };
        let (_, q) = net.solve(0.0, C64::new(tree.inflow.mean_m3_s(), 0.0), None, None);
        net.mean_q = q.iter().map(|q| q.re).collect();
        net
    }

    /// The tree.
    pub fn tree(&self) -> &Tree {
        self.tree
    }

    /// Mean pressure at each vessel's midpoint that it is linearised about, Pa.
    pub fn mean_pressure(&self) -> &[f64] {
        &self.mean_p
    }

    /// Transfer matrix of piece `k` of vessel `v`; the DC (mean) problem is the classical
    /// Poiseuille network, the harmonics are linearised about the mean flow.
    fn piece_transfer(&self, v: usize, piece: &Piece, omega: f64) -> Transfer {
        if omega == 0.0 {
            Piece { dpdx: 0.0, ..*piece }.transfer(0.0, 0.0, self.consts)
        } else {
            piece.transfer(omega, self.mean_q[v], self.consts)
        }
    }

    fn vessel_transfer(&self, v: usize, omega: f64) -> Transfer {
        self.pieces[v]
            .iter()
            .fold(Transfer::identity(), |t, p| self.piece_transfer(v, p, omega).after(&t))
    }

    /// Solves the nodal system at `omega` with flow `q_in` into the inlet node and, when
    /// `probe` is Some(vessel), with that vessel's proximal end detached onto its own node fed
    /// by a unit flow instead (for its input impedance). Returns node pressures (the detached
    /// node last) and proximal vessel flows.
    /// With `wave` = Some((n, s)), omega is the n-th harmonic and every outlet's wave
    /// correction acts as a source s P_n in series with it (a current s P_n / Z into its node).
    fn solve(&self, omega: f64, q_in: C64, probe: Option<usize>, wave: Option<(usize, f64)>) -> (Vec<C64>, Vec<C64>) {
        let tree = self.tree;
        let k = tree.nodes().len() + usize::from(probe.is_some());
        let mut y = DMatrix::<C64>::zeros(k, k);
        let mut j = DVector::<C64>::zeros(k);
        let mats: Vec<Transfer> = (0..tree.vessels.len())
            .map(|v| self.vessel_transfer(v, omega))
            .collect();
        let prox = |v: usize| if probe == Some(v) { k - 1 } else { tree.proximal_node(v) };
        for (v, t) in mats.iter().enumerate() {
            // P2 = t00 P1 + t01 Q1, Q2 = t10 P1 + t11 Q1: Q1 = (P2 - t00 P1) / t01 leaves node a,
            // -Q2 leaves node b.
            let [[t00, t01], [t10, t11]] = t.0;
            let (a, b) = (prox(v), tree.distal_node(v));
            let inv = t01.inv();
            y[(a, a)] -= t00 * inv;
            y[(a, b)] += inv;
            y[(b, a)] -= t10 - t11 * t00 * inv;
            y[(b, b)] -= t11 * inv;
        }
        for w in &self.outlets {
            let b = tree.distal_node(w.vessel);
            let z = w.impedance(omega);
            let zc = C64::new(z.0, z.1);
            y[(b, b)] += zc.inv();
            if omega == 0.0 {
                j[b] += tree.venous_pressure_pa / zc;
            }
            if let Some(source) = wave_source(w, wave) {
                j[b] += source / zc;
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
            .map(|(v, t)| (p[tree.distal_node(v)] - t.0[0][0] * p[prox(v)]) / t.0[0][1])
            .collect();
        (p.iter().copied().collect(), q)
    }

    /// One harmonic of the network's response to inflow `q_in` (complex amplitude).
    pub fn harmonic(&self, omega: f64, q_in: C64) -> Harmonic {
        let (node_p, vessel_q) = self.solve(omega, q_in, None, None);
        Harmonic {
            omega,
            node_p,
            vessel_q,
        }
    }

    /// Input impedance looking into vessel `v` at its proximal end, with the rest of the
    /// network downstream of it in place (its parents and siblings detached), Pa s/m^3.
    pub fn input_impedance(&self, v: usize, omega: f64) -> C64 {
        let (p, _) = self.solve(omega, C64::new(0.0, 0.0), Some(v), None);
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
            let (p2, q2) = self
                .piece_transfer(v, &Piece { len: step, ..*piece }, h.omega)
                .apply(p, q);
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

    /// Periodic response to an arbitrary inflow with the tree's period, the outlets' wave
    /// corrections scaled with its pulse as the forward solver scales them.
    pub fn periodic_with(&self, inflow: &Inflow, harmonics: usize) -> PeriodicSolution<'_, 't> {
        let period = inflow.period_s();
        let coeffs = fourier_coefficients(inflow, harmonics);
        let pulse = inflow.pulse_rms_m3_s();
        let hs = coeffs
            .iter()
            .enumerate()
            .map(|(n, &qn)| {
                let omega = 2.0 * std::f64::consts::PI * n as f64 / period;
                let (node_p, vessel_q) = self.solve(omega, qn, None, Some((n, pulse)));
                Harmonic {
                    omega,
                    node_p,
                    vessel_q,
                }
            })
            .collect();
        PeriodicSolution {
            net: self,
            period_s: period,
            pulse_m3_s: pulse,
            harmonics: hs,
        }
    }
}

/// Outlet `w`'s wave source at harmonic n for an inflow pulse p (`wave` = Some((n, p))), Pa;
/// None without a wave, at DC or beyond its harmonics.
fn wave_source(w: &Windkessel, wave: Option<(usize, f64)>) -> Option<C64> {
    let (n, pulse) = wave?;
    let c = w.wave.as_ref()?;
    let h = *c.harmonics.get(n.checked_sub(1)?)?;
    Some(h * c.scale(pulse))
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
    /// The inflow pulse (RMS about the mean), m^3/s (the wave corrections' scale).
    pulse_m3_s: f64,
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
                    let (p2, q2) = self
                        .net
                        .piece_transfer(
                            v,
                            &Piece {
                                len: step,
                                ..pieces[idx]
                            },
                            h.omega,
                        )
                        .apply(ps, qs);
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
        let wk = &self.net.outlets[w];
        let k = tree.distal_node(wk.vessel);
        self.harmonics
            .iter()
            .enumerate()
            .map(|(n, h)| {
                let (zr, zi) = wk.impedance(h.omega);
                if n == 0 {
                    (h.node_p[k].re - tree.venous_pressure_pa) / zr
                } else {
                    let source = wave_source(wk, Some((n, self.pulse_m3_s))).unwrap_or_default();
                    2.0 * ((h.node_p[k] - source) / C64::new(zr, zi) * C64::from_polar(1.0, h.omega * t)).re
                }
            })
            .sum()
    }

    /// Complex pressure at node `k` and flow into vessel `v` for harmonic `n`.
    pub fn node_and_flow(&self, n: usize, node: usize, v: usize) -> (C64, C64) {
        (self.harmonics[n].node_p[node], self.harmonics[n].vessel_q[v])
    }
}
