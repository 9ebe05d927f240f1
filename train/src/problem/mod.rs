//! The PINN problem of one patient (SPEC section 5): the truncated tree, the collocation design,
//! the output scales, the trainable physics parameters and the loss terms, assembled as one
//! batch of tensor ops.
//!
//! Parameter vector (one flat f64 vector, the optimisers' view):
//! `[network (Shape::parameters) | physics thetas | outlet flow coefficients]`.
//! - physics thetas: none in forward mode; `theta_u` in validation mode; `theta_u, theta_RT,
//!   theta_CT` in clinical mode. Each lambda = c + h (2/pi) atan(theta) in its bounds, started at
//!   lambda = 1 (the prior).
//! - outlet flow coefficients: a node with K > 1 lumped outlets (vessel 18 of reymond8 ends in
//!   the intercostals and the thoracic aorta B) cannot split its flow from the network's fields
//!   alone. The flow into each outlet but the last is a truncated Fourier series
//!   Q_k(t) = Q_k,mean (c_0 + sum_n a_n cos n w t + b_n sin n w t) with trainable coefficients
//!   (periodic by construction); the last outlet takes the rest of the node's flow. Every outlet
//!   then has its own WK3 residual. With K = 1 the outlet's flow is the node's mass balance.
//!
//! Output scales: u = lambda_u (u_mean,v + U_v u_hat) per vessel and P = MAP + (PP/2) p_hat,
//! with the prior mean flow split from the steady (Poiseuille + R_T) solution of the tree, U_v
//! its pulsatile amplitude (the template's peak-to-mean ratio) and MAP, PP from the cuff
//! reading. The velocity scale follows the learned inflow multiplier (and the split outlets'
//! Fourier flows do too): a change of CO then moves every flow at once instead of having to be
//! re-learned by the weights (our choice; SPEC's "fixed affine scales" are fixed per lambda_u).
//!
//! Normalisation: momentum and continuity as in [`crate::physics`] (L0 = 0.1 m, U0 = 1 m/s);
//! junction mass by the prior mean inflow, the inlet by the inflow's pulsatile amplitude
//! (peak - mean); junction pressure and the cuff by PP/2; each Windkessel residual by the prior
//! mean flow into its node (the flow the node splits: a small outlet's own mean flow would make
//! the residual of the network's initial fields 1e2). Every term is a mean of
//! squares; the loss is their weighted sum (weights default 1).
//!
//! Scalings are written `mul_scalar(1 / c)`, never `div_scalar(c)`: burn 0.22's `div_scalar`
//! backward is off by ~1e-8 relative in f64 (measured: 9e-9 for c = 1.23e-4), which broke the
//! 1e-7 finite-difference check of the gradient.

use burn::tensor::{Device, Tensor};
use hemopinn_models::Tree;
use hemopinn_models::inflow::Inflow;
use hemopinn_models::metrics::PressureSummary;
use hemopinn_models::patient::Patient;
use hemopinn_models::patient::scaling::{Scaling, patient_tree};
use hemopinn_models::steady::steady_state;
use hemopinn_models::tree::LawKind;
use hemopinn_models::tube_law::{ReymondConstants, TubeLaw};
use hemopinn_models::units::mmhg_to_pa;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use serde::{Deserialize, Serialize};

use crate::boundary::{self, LAMBDA_CT_BOUNDS, LAMBDA_RT_BOUNDS, Rcr};
use crate::network::{Backend, Inputs, Net, Outputs, Points, Precision, Shape, device_for, tensor, values};
use crate::physics::{self, State, Wall};

pub mod parity;

/// R1 of a Windkessel with a learned lambda_RT is capped at this fraction of R_T, as in the
/// patient scaling, so that R2 stays positive.
pub use hemopinn_models::patient::scaling::R1_CAP_FRACTION;

/// How much denser the held-out design of [`Problem::held_out_terms`] is than the training one.
pub const HELD_OUT_DENSITY: usize = 4;

/// Bounds of lambda_u (inlet flow multiplier on the prior stroke volume): 0.2-3x the prior.
pub const LAMBDA_U_BOUNDS: (f64, f64) = (0.2, 3.0);

/// What is learned.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// Forward problem: lambda_u fixed (known inflow), Windkessels fixed, no cuff data.
    Forward,
    /// Inverse, Windkessels fixed at their given values: lambda_u learned from the cuff.
    Validation,
    /// Inverse with lambda_u, lambda_RT and lambda_CT learned from the cuff.
    Clinical,
}

impl std::str::FromStr for Mode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "forward" => Ok(Self::Forward),
            "validation" => Ok(Self::Validation),
            "clinical" => Ok(Self::Clinical),
            other => Err(format!(
                "unknown mode '{other}': expected 'forward', 'validation' or 'clinical'"
            )),
        }
    }
}

/// Weights of the loss terms.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Weights {
    /// Momentum residual.
    pub momentum: f64,
    /// Continuity residual.
    pub continuity: f64,
    /// Junction mass (nodes without lumped outlets).
    pub mass: f64,
    /// Junction pressure continuity.
    pub pressure: f64,
    /// Windkessel residuals.
    pub windkessel: f64,
    /// Inlet flow.
    pub inlet: f64,
    /// Cuff SBP/DBP.
    pub cuff: f64,
}

impl Default for Weights {
    fn default() -> Self {
        Self {
            momentum: 1.0,
            continuity: 1.0,
            mass: 1.0,
            pressure: 1.0,
            windkessel: 1.0,
            inlet: 1.0,
            cuff: 1.0,
        }
    }
}

/// Collocation design and precision.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Settings {
    /// Interior (x, t) points per vessel (Latin hypercube).
    pub interior_points: usize,
    /// Times at every vessel end (junctions, outlets, inlet), uniform over the cycle.
    pub boundary_times: usize,
    /// Times at the cuff site, uniform over the cycle.
    pub cuff_times: usize,
    /// Harmonics of the Fourier flow of split lumped outlets.
    pub outlet_harmonics: usize,
    /// Loss weights.
    pub weights: Weights,
    /// Seed of the collocation design and the network initialisation.
    pub seed: u64,
    /// Tensor precision.
    pub precision: Precision,
    /// Backend (device) of the tensors.
    #[serde(default)]
    pub backend: Backend,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            interior_points: 256,
            boundary_times: 96,
            cuff_times: 96,
            outlet_harmonics: 16,
            weights: Weights::default(),
            seed: 1,
            precision: Precision::F64,
            backend: Backend::Flex,
        }
    }
}

impl Settings {
    /// Checks the design sizes.
    pub fn validate(&self) -> Result<(), String> {
        let check = |name: &str, v: usize, min: usize| {
            if v < min {
                Err(format!("{name} = {v}: must be at least {min}"))
            } else {
                Ok(())
            }
        };
        check("interior_points", self.interior_points, 8)?;
        check("boundary_times", self.boundary_times, 8)?;
        check("cuff_times", self.cuff_times, 8)?;
        if self.backend == Backend::Wgpu && self.precision == Precision::F64 {
            return Err("backend wgpu needs precision f32 (f64 tanh is wrong on wgpu)".into());
        }
        let w = self.weights;
        for (name, v) in [
            ("momentum", w.momentum),
            ("continuity", w.continuity),
            ("mass", w.mass),
            ("pressure", w.pressure),
            ("windkessel", w.windkessel),
            ("inlet", w.inlet),
            ("cuff", w.cuff),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(format!("weight {name} = {v}: must be finite and >= 0"));
            }
        }
        Ok(())
    }
}

/// Names of the loss terms, in the order [`Problem::loss`] reports them.
pub const TERMS: [&str; 7] = [
    "momentum",
    "continuity",
    "mass",
    "pressure",
    "windkessel",
    "inlet",
    "cuff",
];

/// Fixed output scales and normalisations.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scales {
    /// Pressure offset (MAP), Pa.
    pub p_offset_pa: f64,
    /// Pressure scale (PP / 2), Pa.
    pub p_scale_pa: f64,
    /// Velocity offset per vessel (prior mean velocity), m/s.
    pub u_offset_m_s: Vec<f64>,
    /// Velocity scale per vessel (prior pulsatile amplitude), m/s.
    pub u_scale_m_s: Vec<f64>,
    /// Prior mean inflow, m^3/s.
    pub q_mean_m3_s: f64,
    /// Prior pulsatile amplitude of the inflow (peak - mean), m^3/s.
    pub q_pulse_m3_s: f64,
    /// Prior mean flow of each vessel, m^3/s.
    pub vessel_mean_m3_s: Vec<f64>,
    /// Prior mean flow into each Windkessel, m^3/s.
    pub outlet_mean_m3_s: Vec<f64>,
}

/// A physics parameter in the vector.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Physical {
    LambdaU,
    LambdaRt,
    LambdaCt,
}

impl Physical {
    fn bounds(self) -> (f64, f64) {
        match self {
            Self::LambdaU => LAMBDA_U_BOUNDS,
            Self::LambdaRt => LAMBDA_RT_BOUNDS,
            Self::LambdaCt => LAMBDA_CT_BOUNDS,
        }
    }
}

/// theta with c + h (2/pi) atan(theta) = lambda.
pub(crate) fn theta_for(lambda: f64, (min, max): (f64, f64)) -> f64 {
    let (c, h) = (0.5 * (min + max), 0.5 * (max - min));
    ((lambda - c) / h * std::f64::consts::FRAC_PI_2).tan()
}

/// lambda = c + h (2/pi) atan(theta) in the bounds (min, max).
pub(crate) fn lambda_of(theta: f64, (min, max): (f64, f64)) -> f64 {
    let (c, h) = (0.5 * (min + max), 0.5 * (max - min));
    c + h * std::f64::consts::FRAC_2_PI * theta.atan()
}

/// One outlet at a node: its Windkessel and, unless it takes the remainder, the offset of its
/// Fourier coefficients in the extra-parameter block.
#[derive(Debug, Clone)]
struct Outlet {
    windkessel: usize,
    fourier: Option<usize>,
}

/// A node's connectivity for the loss.
#[derive(Debug, Clone)]
struct NodePlan {
    incoming: Vec<usize>,
    outgoing: Vec<usize>,
    outlets: Vec<Outlet>,
}

/// Learned values at a parameter vector.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Lambdas {
    /// Inlet flow multiplier (SV / prior SV).
    pub u: f64,
    /// Terminal resistance multiplier (1 unless clinical).
    pub rt: f64,
    /// Terminal compliance multiplier (1 unless clinical).
    pub ct: f64,
}

/// Loss value, its terms (unweighted, in [`TERMS`] order) and the gradient.
#[derive(Debug, Clone)]
pub struct Evaluation {
    /// Weighted total.
    pub loss: f64,
    /// Unweighted terms (0 where a term is absent).
    pub terms: [f64; 7],
    /// Gradient with respect to the whole parameter vector.
    pub gradient: Vec<f64>,
}

/// Per-point constant tensors of the batch.
struct Batch {
    inputs: Inputs,
    points: Points,
    n_interior: usize,
    n_boundary: usize,
    cuff_start: usize,
    n_cuff: usize,
    wall: Wall,
    u_offset: Tensor<2>,
    u_scale: Tensor<2>,
    template: Tensor<2>,
    fourier: [Tensor<2>; 2],
}

/// The PINN problem of one patient.
pub struct Problem {
    /// The patient-scaled truncated tree (its inflow is the template at lambda_u = 1).
    pub tree: Tree,
    /// What is learned.
    pub mode: Mode,
    /// Network shape.
    pub shape: Shape,
    /// Collocation design.
    pub settings: Settings,
    /// Output scales and normalisations.
    pub scales: Scales,
    /// Cuff SBP, DBP targets, mmHg.
    pub cuff_mmhg: (f64, f64),
    /// lambda_u in forward mode (the known inflow over the template).
    pub forward_lambda_u: f64,
    /// The patient's id.
    pub patient_id: String,
    patient: Patient,
    law: ReymondConstants,
    cuff_site: (usize, f64),
    physical: Vec<Physical>,
    nodes: Vec<NodePlan>,
    inlet_vessel: usize,
    extra_len: usize,
    batch: Batch,
    device: Device,
}

impl Problem {
    /// Builds the problem on `tree` (patient-scaled, inflow = the template at the prior SV)
    /// for `patient`'s cuff reading. `forward_lambda_u` is the known inflow multiplier used in
    /// forward mode (ignored otherwise).
    pub fn new(
        tree: Tree,
        patient: &Patient,
        mode: Mode,
        settings: Settings,
        forward_lambda_u: f64,
    ) -> Result<Self, String> {
        settings.validate()?;
        let LawKind::Reymond(law) = tree.law else {
            return Err(format!(
                "tree '{}': the PINN supports the Reymond tube law only",
                tree.id
            ));
        };
        let nv = tree.vessels.len();
        let shape = Shape {
            vessels: nv,
            ..Shape::spec()
        };
        let cuff = tree.site("cuff").map_err(|e| e.to_string())?;
        let cuff_site = (cuff.vessel, cuff.xi);
        let period = tree.inflow.period_s();
        let (sbp, dbp) = (patient.cuff_sbp_mmhg, patient.cuff_dbp_mmhg);
        let scales = prior_scales(&tree, sbp, dbp);
        let physical = match mode {
            Mode::Forward => vec![],
            Mode::Validation => vec![Physical::LambdaU],
            Mode::Clinical => vec![Physical::LambdaU, Physical::LambdaRt, Physical::LambdaCt],
        };
        let nf = 2 * settings.outlet_harmonics + 1;
        let mut extra_len = physical.len();
        let mut nodes = Vec::new();
        for node in tree.nodes() {
            let k = node.windkessels.len();
            let outlets = node
                .windkessels
                .iter()
                .enumerate()
                .map(|(i, &w)| Outlet {
                    windkessel: w,
                    fourier: (i + 1 < k).then(|| {
                        extra_len += nf;
                        extra_len - nf
                    }),
                })
                .collect();
            nodes.push(NodePlan {
                incoming: node.incoming.clone(),
                outgoing: node.outgoing.clone(),
                outlets,
            });
        }
        let device = device_for(settings.backend)?;
        let batch = build_batch(&tree, &shape, &settings, &scales, cuff_site, law, period, &device);
        Ok(Self {
            inlet_vessel: tree.inlet_vessel,
            tree,
            mode,
            shape,
            settings,
            scales,
            cuff_mmhg: (sbp, dbp),
            forward_lambda_u,
            patient_id: patient.id.clone(),
            patient: patient.clone(),
            law,
            cuff_site,
            physical,
            nodes,
            extra_len,
            batch,
            device,
        })
    }

    /// The problem of `patient` on the built-in `reymond8` tree scaled to the patient (the
    /// multipliers computed on the full `reymond96`), with the inflow template at the prior SV.
    /// Validation and forward modes keep the Windkessels at the patient's known lambda_RT,
    /// lambda_CT (the prior when none are given); clinical mode starts from the prior. Forward
    /// mode's inflow is the known SV (or CO / HR), else the prior.
    pub fn for_patient(patient: &Patient, mode: Mode, settings: Settings) -> Result<(Self, Scaling), String> {
        let full = Tree::named_or_file("reymond96").map_err(|e| e.to_string())?;
        let base = Tree::named_or_file("reymond8").map_err(|e| e.to_string())?;
        let known = patient.known.clone().unwrap_or_default();
        let (lrt, lct) = match mode {
            Mode::Clinical => (1.0, 1.0),
            _ => (known.lambda_rt.unwrap_or(1.0), known.lambda_ct.unwrap_or(1.0)),
        };
        let (tree, scaling) = patient_tree(&full, &base, patient, lrt, lct, None).map_err(|e| e.to_string())?;
        let known_sv = known
            .sv_ml
            .or(known.co_l_min.map(|co| co * 1e3 / patient.heart_rate_bpm));
        let forward_lambda_u = known_sv.map_or(1.0, |sv| sv / scaling.sv_prior_ml);
        Ok((Self::new(tree, patient, mode, settings, forward_lambda_u)?, scaling))
    }

    /// The loss terms (unweighted, [`TERMS`] order) of `x` on an independent, denser design:
    /// another seed, [`HELD_OUT_DENSITY`] times the interior points and boundary times, and
    /// 512 cuff times. A network that satisfies the equations at the training points but not
    /// between them (a narrow spike between collocation times, which can fake the cuff
    /// maximum) shows here as terms far above the training ones.
    pub fn held_out_terms(&self, x: &[f64]) -> Result<[f64; 7], String> {
        let s = self.settings;
        let settings = Settings {
            interior_points: HELD_OUT_DENSITY * s.interior_points,
            boundary_times: HELD_OUT_DENSITY * s.boundary_times,
            cuff_times: 512,
            seed: s.seed ^ 0x0e1d_0a7b_5eed,
            ..s
        };
        let dense = Problem::new(
            self.tree.clone(),
            &self.patient,
            self.mode,
            settings,
            self.forward_lambda_u,
        )?;
        Ok(dense.evaluate(x).terms)
    }

    /// Where the physics thetas (lambda_u, lambda_RT, lambda_CT) sit in the parameter vector.
    pub fn physics_range(&self) -> std::ops::Range<usize> {
        let base = self.shape.parameters();
        base..base + self.physical.len()
    }

    /// Points in the batch (interior, vessel ends and cuff).
    pub fn points(&self) -> usize {
        self.batch.inputs.len()
    }

    /// Length of the parameter vector.
    pub fn parameters(&self) -> usize {
        self.shape.parameters() + self.extra_len
    }

    /// The initial parameter vector: Xavier network from the seed, lambdas at 1, outlet flows
    /// at their prior means.
    pub fn initial(&self) -> Vec<f64> {
        let mut x = crate::network::xavier(&self.shape, self.settings.seed);
        x.extend(self.physical.iter().map(|p| theta_for(1.0, p.bounds())));
        let nf = 2 * self.settings.outlet_harmonics + 1;
        while x.len() < self.parameters() {
            x.push(1.0);
            x.extend(std::iter::repeat_n(0.0, nf - 1));
        }
        x
    }

    /// The learned multipliers at `x`.
    pub fn lambdas(&self, x: &[f64]) -> Lambdas {
        let base = self.shape.parameters();
        let mut l = Lambdas {
            u: if self.mode == Mode::Forward {
                self.forward_lambda_u
            } else {
                1.0
            },
            rt: 1.0,
            ct: 1.0,
        };
        for (i, p) in self.physical.iter().enumerate() {
            let v = lambda_of(x[base + i], p.bounds());
            match p {
                Physical::LambdaU => l.u = v,
                Physical::LambdaRt => l.rt = v,
                Physical::LambdaCt => l.ct = v,
            }
        }
        l
    }

    /// Loss terms, weighted loss and gradient at `x`.
    pub fn evaluate(&self, x: &[f64]) -> Evaluation {
        let np = self.shape.parameters();
        let prec = self.settings.precision;
        let net = Net::new(&self.shape, &x[..np], &self.device, prec);
        let extra = (self.extra_len > 0)
            .then(|| tensor(x[np..].to_vec(), [self.extra_len, 1], &self.device, prec).require_grad());
        let out = net.forward(&self.batch.inputs);
        let terms = self.terms(&out, extra.as_ref());
        let w = self.settings.weights;
        let weights = [
            w.momentum,
            w.continuity,
            w.mass,
            w.pressure,
            w.windkessel,
            w.inlet,
            w.cuff,
        ];
        let mut total: Option<Tensor<1>> = None;
        let mut values_out = [0.0; 7];
        for (i, t) in terms.into_iter().enumerate() {
            if let Some(t) = t {
                values_out[i] = values(t.clone())[0];
                let wt = t.mul_scalar(weights[i]);
                total = Some(match total {
                    Some(s) => s + wt,
                    None => wt,
                });
            }
        }
        let total = total.expect("momentum and continuity are always present");
        let loss = values(total.clone())[0];
        let grads = total.backward();
        let mut gradient = net.gradient(&grads);
        if let Some(e) = &extra {
            let dims = e.dims();
            gradient.extend(e.grad(&grads).map(values).unwrap_or_else(|| vec![0.0; dims[0]]));
        }
        Evaluation {
            loss,
            terms: values_out,
            gradient,
        }
    }

    /// The loss terms as tensors (None where absent), in [`TERMS`] order.
    fn terms(&self, out: &Outputs, extra: Option<&Tensor<2>>) -> [Option<Tensor<1>>; 7] {
        let b = &self.batch;
        let n = b.inputs.len();
        let s = &self.scales;
        let col = |t: &Tensor<2>, k: usize| t.clone().narrow(1, k, 1);
        let (ps, po) = (s.p_scale_pa, s.p_offset_pa);
        let lambdas = self.lambda_tensors(extra);
        // u = lambda_u (u_mean,v + U_v u_hat): the velocity scale follows the inflow multiplier.
        let (u_scale, u_offset) = (
            b.u_scale.clone().mul(lambdas.u.clone()),
            b.u_offset.clone().mul(lambdas.u.clone()),
        );
        let u = [
            col(&out.value, 0).mul(u_scale.clone()) + u_offset,
            col(&out.d_dx, 0).mul(u_scale.clone()),
            col(&out.d_dt, 0).mul(u_scale),
        ];
        let p = [
            col(&out.value, 1).mul_scalar(ps).add_scalar(po),
            col(&out.d_dx, 1).mul_scalar(ps),
            col(&out.d_dt, 1).mul_scalar(ps),
        ];
        let area = physics::area(&b.wall, &p);
        // Interior residuals.
        let ni = b.n_interior;
        let head = |t: &Tensor<2>| t.clone().narrow(0, 0, ni);
        let wall_i = Wall {
            a_ref: head(&b.wall.a_ref),
            a_ref_x: head(&b.wall.a_ref_x),
            inv_k: head(&b.wall.inv_k),
            ..b.wall.clone()
        };
        let state = State {
            u: u.clone().map(|t| head(&t)),
            p: p.clone().map(|t| head(&t)),
        };
        let (mom, cont) = physics::residuals(&wall_i, &state, &area.clone().map(|t| head(&t)));
        let mut terms: [Option<Tensor<1>>; 7] = Default::default();
        terms[0] = Some(mom.square().mean());
        terms[1] = Some(cont.square().mean());
        // Boundary blocks: (Q, Q_t, P, P_t) at a vessel end.
        let nb = self.settings.boundary_times;
        let end = |v: usize, distal: bool| {
            let start = ni + (2 * v + usize::from(distal)) * nb;
            let at = |t: &Tensor<2>| t.clone().narrow(0, start, nb);
            let (uu, ut, a, at_) = (at(&u[0]), at(&u[2]), at(&area[0]), at(&area[2]));
            let q = uu.clone().mul(a.clone());
            let q_t = ut.mul(a) + uu.mul(at_);
            (q, q_t, at(&p[0]), at(&p[2]))
        };
        let q0 = s.q_mean_m3_s;
        let (mut mass, mut pressure, mut wk): (Vec<Tensor<2>>, Vec<Tensor<2>>, Vec<Tensor<2>>) =
            (vec![], vec![], vec![]);
        for node in &self.nodes {
            let ends: Vec<_> = node
                .incoming
                .iter()
                .map(|&v| (end(v, true), 1.0))
                .chain(node.outgoing.iter().map(|&v| (end(v, false), -1.0)))
                .collect();
            if ends.is_empty() {
                continue;
            }
            let p_first = ends[0].0.2.clone();
            for e in &ends[1..] {
                pressure.push((p_first.clone() - e.0.2.clone()).mul_scalar(1.0 / ps));
            }
            if node.incoming.is_empty() {
                continue; // the inlet node: the inlet term below
            }
            // Net flow into the node from its vessels, and its time derivative.
            let net_flow = |k: usize| {
                ends.iter()
                    .map(|(e, sign)| if k == 0 { e.0.clone() } else { e.1.clone() }.mul_scalar(*sign))
                    .reduce(|a, b| a + b)
                    .expect("non-empty")
            };
            let (mut rest, mut rest_t) = (net_flow(0), net_flow(1));
            if node.outlets.is_empty() {
                mass.push(rest.mul_scalar(1.0 / q0));
                continue;
            }
            let (p_node, p_node_t) = (ends[0].0.2.clone(), ends[0].0.3.clone());
            // Normalised by the node's prior inflow (the scale of the flow it splits).
            let q_node: f64 = node.incoming.iter().map(|&v| s.vessel_mean_m3_s[v]).sum();
            let nf = 2 * self.settings.outlet_harmonics + 1;
            for outlet in &node.outlets {
                let qk_mean = s.outlet_mean_m3_s[outlet.windkessel];
                let (q, q_t) = match outlet.fourier {
                    Some(off) => {
                        let c = extra.expect("outlet coefficients").clone().narrow(0, off, nf);
                        let c = c.mul(lambdas.u.clone()).mul_scalar(qk_mean);
                        let q = b.fourier[0].clone().matmul(c.clone());
                        let q_t = b.fourier[1].clone().matmul(c);
                        rest = rest - q.clone();
                        rest_t = rest_t - q_t.clone();
                        (q, q_t)
                    }
                    None => (rest.clone(), rest_t.clone()),
                };
                let rcr = self.rcr(outlet.windkessel, &lambdas);
                let r = boundary::windkessel(
                    [q, q_t],
                    [p_node.clone(), p_node_t.clone()],
                    &rcr,
                    self.tree.venous_pressure_pa,
                );
                wk.push(r.mul_scalar(1.0 / q_node));
            }
        }
        let mean_sq = |v: Vec<Tensor<2>>| (!v.is_empty()).then(|| Tensor::cat(v, 0).square().mean());
        terms[2] = mean_sq(mass);
        terms[3] = mean_sq(pressure);
        terms[4] = mean_sq(wk);
        // Inlet: Q(0, t) = lambda_u Q_tmpl(t).
        let (q_in, _, _, _) = end(self.inlet_vessel, false);
        let target = b.template.clone().mul(lambdas.u.clone());
        terms[5] = Some((q_in - target).mul_scalar(1.0 / s.q_pulse_m3_s).square().mean());
        // Cuff: ((max P - SBP)^2 + (min P - DBP)^2) / 2, in units of PP/2.
        if self.mode != Mode::Forward {
            let pc = p[0].clone().narrow(0, b.cuff_start, b.n_cuff).reshape([b.n_cuff]);
            let (sbp, dbp) = self.cuff_mmhg;
            terms[6] = Some(boundary::cuff(
                (pc - po).mul_scalar(1.0 / ps),
                (mmhg_to_pa(sbp) - po) / ps,
                (mmhg_to_pa(dbp) - po) / ps,
            ));
        }
        debug_assert_eq!(n, b.cuff_start + b.n_cuff);
        debug_assert_eq!(b.cuff_start, ni + b.n_boundary);
        terms
    }

    /// lambda tensors ([1, 1]) at the current parameters.
    fn lambda_tensors(&self, extra: Option<&Tensor<2>>) -> LambdaTensors {
        let prec = self.settings.precision;
        let constant = |v: f64| tensor(vec![v], [1, 1], &self.device, prec);
        let mut l = LambdaTensors {
            u: constant(self.forward_lambda_u),
            rt: None,
            ct: None,
        };
        for (i, p) in self.physical.iter().enumerate() {
            let (min, max) = p.bounds();
            let theta = extra.expect("physics thetas").clone().narrow(0, i, 1);
            let lam = boundary::bounded(theta.reshape([1]), min, max).reshape([1, 1]);
            match p {
                Physical::LambdaU => l.u = lam,
                Physical::LambdaRt => l.rt = Some(lam),
                Physical::LambdaCt => l.ct = Some(lam),
            }
        }
        l
    }

    /// R1, R2, C of Windkessel `w` with the multipliers (R1 = min(R1, 0.9 R_T) as in the
    /// patient scaling).
    fn rcr(&self, w: usize, l: &LambdaTensors) -> Rcr {
        let wk = &self.tree.windkessels[w];
        let prec = self.settings.precision;
        let constant = |v: f64| tensor(vec![v], [1, 1], &self.device, prec);
        let rt = wk.total_resistance();
        let (r1, r2) = match &l.rt {
            Some(lam) => {
                let total = lam.clone().mul_scalar(rt);
                let r1 = total.clone().mul_scalar(R1_CAP_FRACTION).clamp_max(wk.r1_pa_s_m3);
                (r1.clone(), total - r1)
            }
            None => (constant(wk.r1_pa_s_m3), constant(wk.r2_pa_s_m3)),
        };
        let c = match &l.ct {
            Some(lam) => lam.clone().mul_scalar(wk.c_m3_pa),
            None => constant(wk.c_m3_pa),
        };
        Rcr { r1, r2, c }
    }

    /// Physical fields at points (no gradient, f64 outputs): u (m/s), P (Pa), A (m^2), Q (m^3/s).
    pub fn fields(&self, x: &[f64], vessel: &[usize], xi: &[f64], t: &[f64]) -> Vec<[f64; 4]> {
        let np = self.shape.parameters();
        let prec = self.settings.precision;
        let pts = Points {
            vessel: vessel.to_vec(),
            xi: xi.to_vec(),
            t: t.to_vec(),
            length_m: self.tree.vessels.iter().map(|v| v.length_m).collect(),
            period_s: self.tree.inflow.period_s(),
        };
        let net = Net::new(&self.shape, &x[..np], &self.device, prec);
        let out = values(net.forward(&Inputs::new(&self.shape, &pts, &self.device, prec)).value);
        let s = &self.scales;
        let lambda_u = self.lambdas(x).u;
        (0..vessel.len())
            .map(|i| {
                let v = vessel[i];
                let u = lambda_u * (s.u_offset_m_s[v] + s.u_scale_m_s[v] * out[2 * i]);
                let p = s.p_offset_pa + s.p_scale_pa * out[2 * i + 1];
                let a = self.area(v, xi[i], p);
                [u, p, a, u * a]
            })
            .collect()
    }

    /// Area from the closed-form tube law (the models crate's section), m^2.
    pub fn area(&self, v: usize, xi: f64, p_pa: f64) -> f64 {
        self.tree.section(v, xi * self.tree.vessels[v].length_m).area(p_pa)
    }

    /// The trained network at `x` as a frozen model (lambda_u folded into the velocity scales),
    /// with `summary` carried into the files' metadata.
    pub fn freeze(&self, x: &[f64], summary: serde_json::Value) -> hemopinn_export::FrozenModel {
        use hemopinn_export::model::{Dense, FrozenModel, Law, Multipliers, VesselTable};
        let l = self.lambdas(x);
        let mut at = 0;
        let mut take = |n: usize| {
            at += n;
            x[at - n..at].to_vec()
        };
        let layers = self
            .shape
            .weight_shapes()
            .into_iter()
            .map(|(inputs, outputs)| Dense {
                inputs,
                outputs,
                weight: take(inputs * outputs),
                bias: take(outputs),
            })
            .collect();
        let embedding = take(self.shape.vessels);
        let s = &self.scales;
        let vessels = self
            .tree
            .vessels
            .iter()
            .enumerate()
            .map(|(i, v)| VesselTable {
                id: v.id,
                name: v.name.clone(),
                length_m: v.length_m,
                radius_proximal_m: v.radius_proximal_m,
                radius_distal_m: v.radius_distal_m,
                pwv_m_s: pwv(&self.tree, i),
                u_offset_m_s: l.u * s.u_offset_m_s[i],
                u_scale_m_s: l.u * s.u_scale_m_s[i],
            })
            .collect();
        let c = self.law;
        FrozenModel {
            tree_id: self.tree.id.clone(),
            patient_id: self.patient_id.clone(),
            harmonics: self.shape.harmonics,
            period_s: self.tree.inflow.period_s(),
            layers,
            embedding,
            vessels,
            p_offset_pa: s.p_offset_pa,
            p_scale_pa: s.p_scale_pa,
            density_kg_m3: self.tree.blood.density_kg_m3,
            law: Law {
                a: c.a,
                b: c.b,
                p_m_pa: c.p_m_pa,
                p_w_pa: c.p_w_pa,
                p_ref_pa: c.p_ref_pa,
            },
            lambdas: Multipliers {
                u: l.u,
                rt: l.rt,
                ct: l.ct,
            },
            sites: self
                .tree
                .sites
                .iter()
                .map(|s| (s.name.clone(), (s.vessel, s.xi)))
                .collect(),
            summary,
        }
    }

    /// The cuff site (vessel, xi).
    pub fn cuff_site(&self) -> (usize, f64) {
        self.cuff_site
    }

    /// Cardiac output for an inlet multiplier: HR x lambda_u x SV_prior, L/min.
    pub fn cardiac_output_l_min(&self, lambda_u: f64) -> f64 {
        let t = self.tree.inflow.period_s();
        lambda_u * self.tree.inflow.stroke_volume_m3() * 60.0 / t * 1e3
    }

    /// Pressure over one cycle at (vessel, xi), `samples` uniform times, Pa.
    pub fn pressure_trace(&self, x: &[f64], vessel: usize, xi: f64, samples: usize) -> Vec<f64> {
        let t = self.tree.inflow.period_s();
        let times: Vec<f64> = (0..samples).map(|k| k as f64 * t / samples as f64).collect();
        self.fields(x, &vec![vessel; samples], &vec![xi; samples], &times)
            .iter()
            .map(|f| f[1])
            .collect()
    }

    /// The clinical outputs at `x` (SPEC section 2).
    pub fn clinical(&self, x: &[f64]) -> Clinical {
        let l = self.lambdas(x);
        let summary = |p: Vec<f64>| PressureSummary::of(&p);
        let central = summary(self.pressure_trace(x, self.inlet_vessel, 0.0, 512));
        let cuff = summary(self.pressure_trace(x, self.cuff_site.0, self.cuff_site.1, 512));
        let sv_ml = l.u * self.tree.inflow.stroke_volume_m3() * 1e6;
        let conductance: f64 = self
            .tree
            .windkessels
            .iter()
            .map(|w| 1.0 / (l.rt * w.total_resistance()))
            .sum();
        Clinical {
            co_l_min: self.cardiac_output_l_min(l.u),
            sv_ml,
            hr_bpm: 60.0 / self.tree.inflow.period_s(),
            central,
            cuff,
            lambdas: l,
            rt_total_pa_s_m3: 1.0 / conductance,
            ct_total_m3_pa: self.tree.windkessels.iter().map(|w| l.ct * w.c_m3_pa).sum(),
        }
    }
}

/// The clinical outputs of a trained network.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Clinical {
    /// Cardiac output, L/min.
    pub co_l_min: f64,
    /// Stroke volume, ml.
    pub sv_ml: f64,
    /// Heart rate, beats/min.
    pub hr_bpm: f64,
    /// Aortic root (vessel 1, x = 0) SBP, DBP, MAP, PP, mmHg.
    pub central: PressureSummary,
    /// Cuff site pressures, mmHg.
    pub cuff: PressureSummary,
    /// Learned multipliers.
    pub lambdas: Lambdas,
    /// Total peripheral resistance of the outlets (parallel R_T), Pa s/m^3.
    pub rt_total_pa_s_m3: f64,
    /// Total outlet compliance (sum of C_T), m^3/Pa.
    pub ct_total_m3_pa: f64,
}

/// lambda_u and the optional clinical multipliers as [1, 1] tensors.
struct LambdaTensors {
    u: Tensor<2>,
    rt: Option<Tensor<2>>,
    ct: Option<Tensor<2>>,
}

fn pwv(tree: &Tree, v: usize) -> f64 {
    match tree.vessels[v].wall {
        hemopinn_models::tree::Wall::Reymond { pwv_m_s } => pwv_m_s,
        hemopinn_models::tree::Wall::Elastic { .. } => unreachable!("checked in Problem::new"),
    }
}

/// The prior scales of `tree` (inflow = the template at lambda_u = 1) for a cuff reading.
fn prior_scales(tree: &Tree, sbp_mmhg: f64, dbp_mmhg: f64) -> Scales {
    let inflow: &Inflow = &tree.inflow;
    let q_mean = inflow.mean_m3_s();
    let q_peak = (0..512)
        .map(|k| inflow.at(k as f64 * inflow.period_s() / 512.0))
        .fold(f64::MIN, f64::max);
    let pulsatility = (q_peak - q_mean) / q_mean;
    let (p_node, q_vessel) = steady_state(tree, q_mean);
    let (u_offset, u_scale): (Vec<f64>, Vec<f64>) = tree
        .vessels
        .iter()
        .enumerate()
        .map(|(i, v)| {
            let u = q_vessel[i] / v.area_at(0.5 * v.length_m);
            (u, u * pulsatility)
        })
        .unzip();
    let outlet_mean = tree
        .windkessels
        .iter()
        .map(|w| (p_node[tree.distal_node(w.vessel)] - tree.venous_pressure_pa) / w.total_resistance())
        .collect();
    let map = dbp_mmhg + (sbp_mmhg - dbp_mmhg) / 3.0;
    Scales {
        p_offset_pa: mmhg_to_pa(map),
        p_scale_pa: mmhg_to_pa(0.5 * (sbp_mmhg - dbp_mmhg)),
        u_offset_m_s: u_offset,
        u_scale_m_s: u_scale,
        q_mean_m3_s: q_mean,
        q_pulse_m3_s: q_peak - q_mean,
        vessel_mean_m3_s: q_vessel.clone(),
        outlet_mean_m3_s: outlet_mean,
    }
}

/// Latin hypercube in [0, 1)^2: n points, one per row and column stratum, jittered.
fn latin_hypercube(n: usize, rng: &mut rand_chacha::ChaCha8Rng) -> Vec<(f64, f64)> {
    use rand::Rng;
    let mut cols: Vec<usize> = (0..n).collect();
    cols.shuffle(rng);
    (0..n)
        .map(|i| {
            let a = (i as f64 + rng.random::<f64>()) / n as f64;
            let b = (cols[i] as f64 + rng.random::<f64>()) / n as f64;
            (a, b)
        })
        .collect()
}

#[allow(clippy::too_many_arguments)]
fn build_batch(
    tree: &Tree,
    shape: &Shape,
    settings: &Settings,
    scales: &Scales,
    cuff: (usize, f64),
    law: ReymondConstants,
    period: f64,
    device: &Device,
) -> Batch {
    let nv = tree.vessels.len();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(settings.seed ^ 0x5eed_c011_0ca7);
    let (mut vessel, mut xi, mut t) = (vec![], vec![], vec![]);
    for v in 0..nv {
        for (a, b) in latin_hypercube(settings.interior_points, &mut rng) {
            vessel.push(v);
            xi.push(a);
            t.push(b * period);
        }
    }
    let n_interior = vessel.len();
    let nb = settings.boundary_times;
    let tb: Vec<f64> = (0..nb).map(|j| (j as f64 + 0.5) * period / nb as f64).collect();
    for v in 0..nv {
        for end in [0.0, 1.0] {
            for &tj in &tb {
                vessel.push(v);
                xi.push(end);
                t.push(tj);
            }
        }
    }
    let cuff_start = vessel.len();
    for j in 0..settings.cuff_times {
        vessel.push(cuff.0);
        xi.push(cuff.1);
        t.push(j as f64 * period / settings.cuff_times as f64);
    }
    let n = vessel.len();
    let rho = tree.blood.density_kg_m3;
    let prec = settings.precision;
    let col = |f: &dyn Fn(usize) -> f64| tensor((0..n).map(f).collect(), [n, 1], device, prec);
    let wall = Wall {
        a_ref: col(&|i| tree.vessels[vessel[i]].area_at(xi[i] * tree.vessels[vessel[i]].length_m)),
        a_ref_x: col(&|i| {
            let v = &tree.vessels[vessel[i]];
            let r = v.radius_at(xi[i] * v.length_m);
            2.0 * std::f64::consts::PI * r * (v.radius_distal_m - v.radius_proximal_m) / v.length_m
        }),
        inv_k: col(&|i| 1.0 / (rho * pwv(tree, vessel[i]).powi(2))),
        law,
        rho,
        alpha: tree.profile.alpha,
        kr: tree.profile.friction_m2_s(&tree.blood),
    };
    let u_offset = col(&|i| scales.u_offset_m_s[vessel[i]]);
    let u_scale = col(&|i| scales.u_scale_m_s[vessel[i]]);
    let template = tensor(tb.iter().map(|&tj| tree.inflow.at(tj)).collect(), [nb, 1], device, prec);
    let m = settings.outlet_harmonics;
    let w = 2.0 * std::f64::consts::PI / period;
    let (mut f, mut ft) = (vec![0.0; nb * (2 * m + 1)], vec![0.0; nb * (2 * m + 1)]);
    for (j, &tj) in tb.iter().enumerate() {
        let row = j * (2 * m + 1);
        f[row] = 1.0;
        for k in 1..=m {
            let (s, c) = (k as f64 * w * tj).sin_cos();
            f[row + 2 * k - 1] = c;
            f[row + 2 * k] = s;
            ft[row + 2 * k - 1] = -(k as f64) * w * s;
            ft[row + 2 * k] = k as f64 * w * c;
        }
    }
    let pts = Points {
        vessel,
        xi,
        t,
        length_m: tree.vessels.iter().map(|v| v.length_m).collect(),
        period_s: period,
    };
    Batch {
        inputs: Inputs::new(shape, &pts, device, prec),
        points: pts,
        n_interior,
        n_boundary: 2 * nv * nb,
        cuff_start,
        n_cuff: settings.cuff_times,
        wall,
        u_offset,
        u_scale,
        template,
        fourier: [
            tensor(f, [nb, 2 * m + 1], device, prec),
            tensor(ft, [nb, 2 * m + 1], device, prec),
        ],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small(mode: Mode) -> Problem {
        let settings = Settings {
            interior_points: 12,
            boundary_times: 8,
            cuff_times: 8,
            outlet_harmonics: 2,
            ..Settings::default()
        };
        Problem::for_patient(&Patient::default_patient(), mode, settings)
            .unwrap()
            .0
    }

    #[test]
    fn gradient_matches_central_differences_in_every_mode() {
        for mode in [Mode::Forward, Mode::Validation, Mode::Clinical] {
            let p = small(mode);
            // Move off the initial point so that every term and parameter is active.
            let mut x = p.initial();
            for (i, v) in x.iter_mut().enumerate() {
                *v += 0.05 * ((i as f64) * 0.71).sin();
            }
            let e = p.evaluate(&x);
            let n = x.len();
            let h = 1e-4;
            let mut worst: f64 = 0.0;
            // Every 37th network parameter and every extra parameter (lambdas, outlet flows);
            // fourth-order central differences.
            let net = p.shape.parameters();
            for j in (0..net).step_by(37).chain(net..n) {
                let at = |d: f64| {
                    let mut y = x.clone();
                    y[j] += d;
                    p.evaluate(&y).loss
                };
                let fd = (8.0 * (at(h) - at(-h)) - (at(2.0 * h) - at(-2.0 * h))) / (12.0 * h);
                let g = e.gradient[j];
                worst = worst.max((fd - g).abs() / g.abs().max(1e-4 * e.loss));
            }
            assert!(worst <= 1e-7, "{mode:?}: worst relative gradient error {worst:e}");
        }
    }

    #[test]
    fn terms_are_order_one_at_initialisation_and_present_per_mode() {
        let p = Problem::for_patient(&Patient::default_patient(), Mode::Validation, Settings::default())
            .unwrap()
            .0;
        let e = p.evaluate(&p.initial());
        for (name, v) in TERMS.iter().zip(e.terms) {
            assert!((1e-2..=10.0).contains(&v), "{name} = {v:e} at initialisation");
        }
        // Forward mode has no cuff term; the lambdas start at the prior.
        let f = small(Mode::Forward);
        assert_eq!(f.evaluate(&f.initial()).terms[6], 0.0);
        let c = small(Mode::Clinical);
        let l = c.lambdas(&c.initial());
        assert!((l.u - 1.0).abs() < 1e-12 && (l.rt - 1.0).abs() < 1e-12 && (l.ct - 1.0).abs() < 1e-12);
        assert_eq!(c.parameters(), c.shape.parameters() + 3 + 5);
    }

    #[test]
    fn same_seed_same_loss_and_different_seed_different_design() {
        let (a, b) = (small(Mode::Validation), small(Mode::Validation));
        let (ea, eb) = (a.evaluate(&a.initial()), b.evaluate(&b.initial()));
        assert_eq!(ea.loss.to_bits(), eb.loss.to_bits());
        assert_eq!(ea.gradient, eb.gradient);
        let settings = Settings { seed: 2, ..a.settings };
        let c = Problem::for_patient(&Patient::default_patient(), Mode::Validation, settings)
            .unwrap()
            .0;
        assert_ne!(c.evaluate(&c.initial()).loss, ea.loss);
    }

    #[test]
    fn bad_settings_and_modes_are_named() {
        let s = Settings {
            interior_points: 0,
            ..Settings::default()
        };
        assert!(s.validate().unwrap_err().contains("interior_points"));
        let s = Settings {
            weights: Weights {
                cuff: f64::NAN,
                ..Weights::default()
            },
            ..Settings::default()
        };
        assert!(s.validate().unwrap_err().contains("cuff"));
        assert!("sideways".parse::<Mode>().unwrap_err().contains("'sideways'"));
        assert_eq!("clinical".parse::<Mode>().unwrap(), Mode::Clinical);
    }

    #[test]
    fn bounded_lambda_round_trips() {
        for b in [LAMBDA_U_BOUNDS, LAMBDA_RT_BOUNDS, LAMBDA_CT_BOUNDS] {
            for l in [b.0 + 1e-3, 1.0, b.1 - 1e-3] {
                assert!((lambda_of(theta_for(l, b), b) - l).abs() < 1e-9);
            }
        }
    }
}
