//! How a problem is built ([`Settings`]: collocation design, loss weights, seed, precision,
//! backend, the prior); what it learns is its [`Mode`](hemopinn_inverse::Mode).

use hemopinn_models::patient::scaling::SCALING_REVISION;
use serde::{Deserialize, Serialize};

use super::init::Init;
use super::terms::Terms;
use crate::TrainError;
use crate::network::{Backend, Precision};
use hemopinn_inverse::posterior::Prior;

/// Weights of the loss terms: 1 for every residual of the equations, [`DEFAULT_CUFF_WEIGHT`]
/// for the cuff misfit.
pub type Weights = Terms<f64>;

/// Default weight of the cuff misfit (in units of PP/2) against the equations' residuals:
/// small enough that the data cannot buy a visible violation of the equations (measured on the
/// default patient: 1e-4 left a 0.76% mean-flow defect along the brachial artery, 3e-5 0.64%,
/// 1e-5 0.30%; BENCHMARKS.md). The inflow multiplier is set by the cuff's projection at every
/// redraw ([`crate::trainer::Schedule::cuff_projection`]), not by this term's gradient.
pub const DEFAULT_CUFF_WEIGHT: f64 = 1e-5;

/// Revision of the loss formulation (the residuals' normalisations) this version builds.
/// Records and checkpoints carry it; one made by another revision is neither resumed nor mixed
/// with this one's results. 0: records written before it was kept; 1: the mass term holds each
/// vessel's cycle-mean balance as well as the junctions.
pub const FORMULATION: u32 = 1;

/// Most points of any one design block (interior points per vessel, boundary or cuff times):
/// the held-out check evaluates 4 times as many, ~2 GB of tensors at this bound.
pub const MAX_POINTS: usize = 16_384;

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
    /// The loss formulation's revision ([`FORMULATION`]; 0 in records that predate it).
    #[serde(default)]
    pub formulation: u32,
    /// How the patient's tree was built ([`SCALING_REVISION`]; 0 in records that predate it).
    #[serde(default)]
    pub scaling: u32,
    /// The inverse methods' forward-solver settings ([`crate::solver_settings::REVISION`]; 0,
    /// the uniform grid, in records that predate it).
    #[serde(default)]
    pub solver: u32,
    /// Clinical mode's prior and the cuff's measurement error (unused in the other modes;
    /// the default in records that predate it).
    #[serde(default)]
    pub prior: Prior,
    /// How a fresh run's parameters start (records that predate it started from Xavier).
    #[serde(default)]
    pub init: Init,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            interior_points: 256,
            boundary_times: 96,
            cuff_times: 96,
            outlet_harmonics: 16,
            weights: Weights {
                cuff: DEFAULT_CUFF_WEIGHT,
                ..Weights::splat(1.0)
            },
            seed: 1,
            precision: Precision::F32,
            backend: Backend::Flex,
            formulation: FORMULATION,
            scaling: SCALING_REVISION,
            solver: crate::solver_settings::REVISION,
            prior: Prior::default(),
            init: Init::Pretrained,
        }
    }
}

impl Settings {
    /// Checks the design sizes, the weights and the backend's precision.
    pub fn validate(&self) -> Result<(), TrainError> {
        let check = |name: &str, v: usize, min: usize| {
            if (min..=MAX_POINTS).contains(&v) {
                Ok(())
            } else {
                Err(TrainError::setting(
                    name,
                    v,
                    format!("must lie in [{min}, {MAX_POINTS}]"),
                ))
            }
        };
        if self.formulation != FORMULATION {
            return Err(TrainError::setting(
                "formulation",
                self.formulation,
                format!(
                    "was made by another loss formulation than this version's ({FORMULATION}); \
                     start a fresh run (results of different formulations are not mixed)"
                ),
            ));
        }
        if self.scaling != SCALING_REVISION {
            return Err(TrainError::setting(
                "scaling",
                self.scaling,
                format!(
                    "was made with another construction of the patient's tree than this version's \
                     ({SCALING_REVISION}); start a fresh run (results of different trees are not mixed)"
                ),
            ));
        }
        if self.solver != crate::solver_settings::REVISION {
            return Err(TrainError::setting(
                "solver",
                self.solver,
                format!(
                    "was made with other forward-solver settings than this version's ({}); start a \
                     fresh run (results checked against different solvers are not mixed)",
                    crate::solver_settings::REVISION
                ),
            ));
        }
        self.prior.validate()?;
        check("interior_points", self.interior_points, 8)?;
        check("boundary_times", self.boundary_times, 8)?;
        check("cuff_times", self.cuff_times, 8)?;
        if self.backend == Backend::Wgpu && self.precision == Precision::F64 {
            return Err(TrainError::Backend {
                backend: "wgpu",
                reason: "needs precision f32 (f64 tanh is wrong on wgpu)",
            });
        }
        for (name, v) in self.weights.named() {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(TrainError::setting(
                    format!("weight {name}"),
                    v,
                    "must be finite and >= 0",
                ));
            }
        }
        Ok(())
    }
}
