//! How many iterations of each optimiser, and the rules of a run: redraws, the cuff-weight
//! continuation, the projection of the multipliers, adaptive collocation, the settled stop.

use serde::{Deserialize, Serialize};

use crate::problem::Init;
use crate::settle::{SETTLE, Settle};

/// Default SSBroyden2 iterations between collocation redraws (measured on the default patient
/// in clinical mode from the pre-trained network: 250 settled after 750 iterations, 500 after
/// 1500, with the same answer; BENCHMARKS.md "A patient in under a minute").
pub const DEFAULT_REDRAW_EVERY: usize = 250;

/// Default Rprop warm-up iterations of a run from a Xavier draw (a run from the pre-trained
/// network needs none: its fields are already near a solution).
pub const XAVIER_RPROP: usize = 100;

/// Default decades of the cuff-weight continuation: none. With lambda_u by projection the
/// continuation only delays it (its early large cuff weight bends the field to meet the reading
/// at the warm-up's lambda_u, and the projection then has nothing to correct; measured: the
/// elderly patient's lambda_u at 1.75 after 1000 iterations with 3 decades, BENCHMARKS.md).
pub const DEFAULT_CUFF_DECADES: usize = 0;

/// Default of [`Schedule::adaptive`]: off. Measured on subject_001 of the 50-subject cohort
/// (the high-PP subject whose forward re-solve fails): the radial re-solve RMS was 2.11 mmHg
/// with it against 1.97 without (BENCHMARKS.md).
pub const DEFAULT_ADAPTIVE: bool = false;

/// How many iterations of each optimiser.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Schedule {
    /// Rprop warm-up iterations.
    pub rprop: usize,
    /// SSBroyden2 iterations.
    pub ssbroyden: usize,
    /// A fresh collocation design every this many SSBroyden2 iterations (0: one design).
    #[serde(default)]
    pub redraw_every: usize,
    /// Penalty continuation: the first SSBroyden2 segment weights the cuff misfit this many
    /// decades above its final weight, every later segment one decade less, until the final
    /// weight (the cuff holds the inflow multiplier while the fields are still far from a
    /// solution, then the equations take over). Needs redraws (segments).
    #[serde(default)]
    pub cuff_decades: usize,
    /// Multipliers by projection: at the start of every SSBroyden2 segment lambda_u moves by a
    /// Gauss-Newton step on the network's cuff misfit with the forward solver's sensitivity
    /// ([`Problem::cuff_projection`](crate::problem::Problem::cuff_projection); in clinical mode all three multipliers, by a step on the
    /// posterior, [`Problem::posterior_projection`](crate::problem::Problem::posterior_projection)) and is held there while the segment trains
    /// the fields (gradients masked, inverse-Hessian rows and columns decoupled). Records
    /// without it predate it (false).
    #[serde(default)]
    pub cuff_projection: bool,
    /// Residual-based adaptive collocation: each redraw's interior points are drawn from a
    /// large pool by the PDE residual of the iterate at the redraw
    /// ([`Problem::adaptive_variant`](crate::problem::Problem::adaptive_variant)) instead of a plain Latin hypercube. Records without it
    /// predate it (false).
    #[serde(default)]
    pub adaptive: bool,
    /// Stop at a segment end once the answer has settled ([`Settle`]) and its field passes
    /// the fit, mass and re-solve checks ([`FieldCheck`](crate::check::FieldCheck)) instead of running the whole
    /// budget. Records without it predate it (false).
    #[serde(default)]
    pub stop_settled: bool,
    /// When an answer has settled, for [`Schedule::stop_settled`]. Records without it were
    /// run with [`crate::settle::SETTLE_STRICT`].
    #[serde(default = "crate::settle::settle_strict")]
    pub settle: Settle,
}

impl Default for Schedule {
    fn default() -> Self {
        Self {
            rprop: 0,
            ssbroyden: 4000,
            redraw_every: DEFAULT_REDRAW_EVERY,
            cuff_decades: DEFAULT_CUFF_DECADES,
            cuff_projection: true,
            adaptive: DEFAULT_ADAPTIVE,
            stop_settled: true,
            settle: SETTLE,
        }
    }
}

impl Schedule {
    /// The default schedule for a run that starts as `init` says: [`XAVIER_RPROP`] Rprop
    /// iterations from a Xavier draw, none from the pre-trained network.
    pub fn default_for(init: Init) -> Self {
        Self {
            rprop: match init {
                Init::Xavier => XAVIER_RPROP,
                Init::Pretrained => 0,
            },
            ..Self::default()
        }
    }

    /// The schedule a user asks for, the one rule of the command line, the study and Python:
    /// `init`'s defaults ([`Schedule::default_for`]) with `rprop` Rprop and `ssbroyden`
    /// SSBroyden2 iterations when given, a redraw every `redraw_every` SSBroyden2 iterations,
    /// and the settled stop unless `all_iters` (one design, `redraw_every` 0, has no segment
    /// ends to compare: it runs every iteration).
    pub fn asked(
        init: Init,
        rprop: Option<usize>,
        ssbroyden: Option<usize>,
        redraw_every: usize,
        all_iters: bool,
    ) -> Self {
        let defaults = Self::default_for(init);
        Self {
            rprop: rprop.unwrap_or(defaults.rprop),
            ssbroyden: ssbroyden.unwrap_or(defaults.ssbroyden),
            redraw_every,
            stop_settled: !all_iters && redraw_every > 0,
            ..defaults
        }
    }

    /// Checks that there is at least one SSBroyden2 iteration.
    pub fn validate(&self) -> Result<(), crate::TrainError> {
        if self.ssbroyden == 0 {
            return Err(crate::TrainError::setting(
                "iters (SSBroyden2 iterations)",
                0,
                "must be at least 1",
            ));
        }
        if self.cuff_decades > 0 && self.redraw_every == 0 {
            return Err(crate::TrainError::setting(
                "cuff decades",
                self.cuff_decades,
                "needs collocation redraws (the continuation steps at each redraw): set redraw_every too",
            ));
        }
        if self.stop_settled && self.redraw_every == 0 {
            return Err(crate::TrainError::setting(
                "stop when settled",
                self.stop_settled,
                "compares the answers at segment ends: set redraw_every too",
            ));
        }
        if self.adaptive && self.redraw_every == 0 {
            return Err(crate::TrainError::setting(
                "adaptive collocation",
                self.adaptive,
                "draws its designs at redraws: set redraw_every too",
            ));
        }
        Ok(())
    }

    /// Total iterations.
    pub fn total(&self) -> usize {
        self.rprop + self.ssbroyden
    }

    /// The iterations after which a fresh collocation design is drawn.
    pub fn redraw_points(&self) -> Vec<usize> {
        if self.redraw_every == 0 {
            return vec![];
        }
        (1..)
            .map(|j| self.rprop + j * self.redraw_every)
            .take_while(|&i| i < self.total())
            .collect()
    }
}
