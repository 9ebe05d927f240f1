//! The PINN problem of one patient (`docs/pinn.md`): the truncated tree, the collocation design,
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
//! re-learned by the weights (our choice; the paper's fixed affine scales are fixed per lambda_u).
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

use burn::tensor::Device;
use hemopinn_inverse::Case;
use hemopinn_models::Tree;
use hemopinn_models::patient::Patient;
use hemopinn_models::patient::answer_tree::FitPoint;
use hemopinn_models::patient::beat::Beat;
use hemopinn_models::patient::scaling::Scaling;
use hemopinn_models::tree::LawKind;
use hemopinn_models::tube_law::ReymondConstants;

use crate::TrainError;
use crate::network::{Shape, device_for};

mod adaptive;
mod describe;
mod design;
mod evaluate;
mod freeze;
mod init;
mod loss;
mod multipliers;
mod outputs;
pub mod parity;
mod projection;
mod scales;
mod settings;
mod terms;
#[cfg(test)]
mod tests;
mod together;

pub use adaptive::{ADAPTIVE_POOL_FACTOR, ADAPTIVE_UNIFORM_SHARE};
use design::{Batch, Interior, build_batch, latin_interior};
pub use evaluate::Evaluation;
pub use hemopinn_inverse::Mode;
pub use hemopinn_inverse::clinical::{Clinical, RadialFit, outlet_totals};
pub use hemopinn_inverse::lambdas::{
    LAMBDA_CT_BOUNDS, LAMBDA_RT_BOUNDS, LAMBDA_U_BOUNDS, Lambdas, lambda_of, scaled_tree, theta_for,
};
pub use init::Init;
use multipliers::Physical;
pub use scales::Scales;
use scales::prior_scales;
pub use settings::{DEFAULT_CUFF_WEIGHT, FORMULATION, Settings, Weights};
pub use terms::Terms;

/// R1 of a Windkessel with a learned lambda_RT is capped at this fraction of R_T, as in the
/// patient scaling, so that R2 stays positive.
pub use hemopinn_models::tree::R1_CAP_FRACTION;

/// How much denser the held-out design of [`Problem::held_out_terms`] is than the training one.
pub const HELD_OUT_DENSITY: usize = 4;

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

/// The PINN problem of one patient.
#[derive(Clone)]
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
    /// Clinical mode: the patient's radial beat, calibrated to the cuff, when the patient file
    /// carries a radial waveform (issue 25); None otherwise, and in the other modes.
    pub beat: Option<Beat>,
    /// The patient's id.
    pub patient_id: String,
    patient: Patient,
    law: ReymondConstants,
    cuff_site: (usize, f64),
    radial_site: Option<(usize, f64)>,
    physical: Vec<Physical>,
    nodes: Vec<NodePlan>,
    inlet_vessel: usize,
    extra_len: usize,
    batch: Batch,
    /// The batch in two parts of about equal rows ([`Batch::halves`]), for the loss on two
    /// threads.
    halves: [Batch; 2],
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
    ) -> Result<Self, TrainError> {
        Self::with_interior(tree, patient, mode, settings, forward_lambda_u, None)
    }

    /// [`Problem::new`] with the interior points given (per vessel, each vessel's count the
    /// settings' `interior_points`), or drawn from the settings' seed when `None`.
    fn with_interior(
        tree: Tree,
        patient: &Patient,
        mode: Mode,
        settings: Settings,
        forward_lambda_u: f64,
        interior: Option<Interior>,
    ) -> Result<Self, TrainError> {
        settings.validate()?;
        tree.check_wave_periods()?;
        let patient = &mode.seen(patient);
        let LawKind::Reymond(law) = tree.law else {
            return Err(TrainError::UnsupportedTree {
                tree: tree.id.clone(),
                reason: "the PINN supports the Reymond tube law only",
            });
        };
        let nv = tree.vessels.len();
        let shape = Shape {
            vessels: nv,
            ..Shape::spec()
        };
        let cuff = tree.site("cuff")?;
        let cuff_site = (cuff.vessel, cuff.xi);
        let radial_site = tree.site("radial").ok().map(|s| (s.vessel, s.xi));
        let beat = match mode {
            Mode::Clinical => patient.radial_beat()?,
            _ => None,
        };
        if beat.is_some() && radial_site.is_none() {
            return Err(TrainError::UnsupportedTree {
                tree: tree.id.clone(),
                reason: "the patient has a radial waveform but the tree has no radial site",
            });
        }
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
        let interior = interior.unwrap_or_else(|| latin_interior(nv, &settings));
        let batch = build_batch(
            &tree, &shape, &settings, &interior, &scales, cuff_site, law, period, &device,
        );
        let halves = batch.halves(batch.n_interior.min(batch.inputs.len() / 2));
        Ok(Self {
            inlet_vessel: tree.inlet_vessel,
            tree,
            mode,
            shape,
            settings,
            scales,
            cuff_mmhg: (sbp, dbp),
            forward_lambda_u,
            beat,
            patient_id: patient.id.clone(),
            patient: patient.clone(),
            law,
            cuff_site,
            radial_site,
            physical,
            nodes,
            extra_len,
            batch,
            halves,
            device,
        })
    }

    /// The problem of `patient` on the built-in `reymond8` tree scaled to the patient (the
    /// multipliers computed on the full `reymond96`), with the inflow template at the prior SV.
    /// Validation and forward modes keep the Windkessels at the patient's known lambda_RT,
    /// lambda_CT (the prior when none are given); clinical mode starts from the prior, and
    /// never sees the patient's `[known]` values. Forward mode's inflow is the known SV (or
    /// CO / HR), else the prior. The lumped outlets are fitted to the patient's full tree at
    /// the prior SV and the tree's multipliers ([`Problem::for_patient_at`] fits them
    /// elsewhere).
    pub fn for_patient(patient: &Patient, mode: Mode, settings: Settings) -> Result<(Self, Scaling), TrainError> {
        Self::for_patient_at(patient, mode, settings, None)
    }

    /// [`Problem::for_patient`] with the lumped outlets fitted to the patient's full tree at
    /// `at` (an answer's SV and multipliers, [`Case::patient_tree`]) when given; the
    /// multipliers and their prior keep their meaning.
    pub fn for_patient_at(
        patient: &Patient,
        mode: Mode,
        settings: Settings,
        at: Option<FitPoint>,
    ) -> Result<(Self, Scaling), TrainError> {
        let (tree, scaling) = Case::patient_tree(patient, mode, at)?;
        let patient = &mode.seen(patient);
        let forward_lambda_u = patient.known_sv_ml().map_or(1.0, |sv| sv / scaling.sv_prior_ml);
        Ok((Self::new(tree, patient, mode, settings, forward_lambda_u)?, scaling))
    }

    /// The loss terms (unweighted) of `x` on an independent, denser design:
    /// another seed, [`HELD_OUT_DENSITY`] times the interior points and boundary times, and
    /// 512 cuff times. A network that satisfies the equations at the training points but not
    /// between them (a narrow spike between collocation times, which can fake the cuff
    /// maximum) shows here as terms far above the training ones.
    pub fn held_out_terms(&self, x: &[f64]) -> Result<Terms<f64>, TrainError> {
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

    /// The same problem on another collocation design and with another cuff weight: draw 0 at
    /// density 1 is this problem's own design, every other draw a fresh one, `density` times
    /// the interior points and boundary times, from a seed derived from this one's.
    pub fn variant(&self, draw: u64, density: usize, cuff_weight: f64) -> Result<Self, TrainError> {
        // The design's generator (`seed_from_u64`) scrambles its seed, so neighbouring seeds
        // give unrelated designs.
        let seed = self.settings.seed ^ draw.wrapping_mul(0x9e37_79b9_7f4a_7c15);
        Problem::new(
            self.tree.clone(),
            &self.patient,
            self.mode,
            Settings {
                seed,
                interior_points: density * self.settings.interior_points,
                boundary_times: density * self.settings.boundary_times,
                weights: Weights {
                    cuff: cuff_weight,
                    ..self.settings.weights
                },
                ..self.settings
            },
            self.forward_lambda_u,
        )
    }

    /// The patient as this problem's inverse sees it (in clinical mode without `[known]`).
    pub fn patient(&self) -> &Patient {
        &self.patient
    }

    /// This problem as the methods without a network read it (its tree, mode, cuff reading,
    /// beat and prior).
    pub fn case(&self) -> Case {
        Case {
            tree: self.tree.clone(),
            mode: self.mode,
            cuff_mmhg: self.cuff_mmhg,
            beat: self.beat.clone(),
            prior: self.settings.prior,
        }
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

    /// (offset, scale) of the pressure P = offset + scale p_hat at the inflow multiplier
    /// `lambda_u`: P - P_venous follows lambda_u (module docs), Pa.
    pub fn pressure_affine(&self, lambda_u: f64) -> (f64, f64) {
        let s = &self.scales;
        let pv = self.tree.venous_pressure_pa;
        (pv + lambda_u * (s.p_offset_pa - pv), lambda_u * s.p_scale_pa)
    }

    /// The cuff site (vessel, xi).
    pub fn cuff_site(&self) -> (usize, f64) {
        self.cuff_site
    }
}

/// The patient as `mode`'s inverse sees it: in clinical mode without its `[known]` values
/// (the cardiac output and Windkessels clinical mode estimates are kept out of its reach), in
/// the other modes whole (they read the known Windkessels, and forward mode the known SV).
/// The pulse wave velocity of vessel `v` of a Reymond-law tree (checked by [`Problem::new`]), m/s.
fn pwv(tree: &Tree, v: usize) -> f64 {
    match tree.vessels[v].wall {
        hemopinn_models::tree::Wall::Reymond { pwv_m_s } => pwv_m_s,
        hemopinn_models::tree::Wall::Elastic { .. } => unreachable!("checked in Problem::new"),
    }
}
