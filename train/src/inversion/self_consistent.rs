//! The self-consistent tree (issue 51, item 4). An inverse method searches the patient's
//! truncated tree, whose lumped outlets are fitted to the patient's full tree at the prior
//! stroke volume and multipliers. At an answer far from the prior the truncation is no
//! longer the full model's (3.5 mmHg of cuff and central SBP for a stiff 67-year-old). So the
//! tree is refitted at the answer ([`Problem::for_patient_at`]) and the patient inverted again
//! from the answer, until CO moves less than [`CO_TOLERANCE`] and cSBP less than
//! [`CSBP_TOLERANCE_MMHG`] ([`Settled`]); each round is recorded ([`Refit`]). The answer is
//! then checked against the full tree itself ([`FullTreeCheck`]).

use std::time::Instant;

use hemopinn_models::Tree;
use hemopinn_models::metrics::ClinicalMetrics;
use hemopinn_models::patient::Patient;
use hemopinn_models::patient::answer_tree::FitPoint;
use hemopinn_models::patient::scaling::patient_tree;
use hemopinn_models::solver::Solver;
use hemopinn_models::tree::builtin::REFERENCE_FULL;
use serde::{Deserialize, Serialize};

use super::assessment::assess;
use super::baseline::ClassicalFit;
use super::pinn::{PinnAnswer, train_on};
use crate::TrainError;
use crate::classical::classical_inverse_from;
use crate::problem::{Clinical, Mode, Problem};
use crate::trainer::{Evaluator, Schedule, Unmonitored};

/// Largest relative CO change of a settled refit.
pub const CO_TOLERANCE: f64 = 0.005;
/// Largest cSBP change of a settled refit, mmHg.
pub const CSBP_TOLERANCE_MMHG: f64 = 0.5;
/// Most refits before the answer is reported as not settled.
pub const MAX_REFITS: usize = 4;
/// Largest accepted difference of the full tree at the answer from the answer's cuff and
/// central SBP and DBP, mmHg (SPEC: self-consistency).
pub const FULL_TREE_TOLERANCE_MMHG: f64 = 1.0;

/// When an answer has settled: CO moved by less than `co_rel` (relative) and cSBP by less
/// than `csbp_mmhg` in the last refit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Settled {
    /// Relative CO change.
    pub co_rel: f64,
    /// cSBP change, mmHg.
    pub csbp_mmhg: f64,
    /// Most refits.
    pub max_refits: usize,
}

impl Default for Settled {
    fn default() -> Self {
        Self {
            co_rel: CO_TOLERANCE,
            csbp_mmhg: CSBP_TOLERANCE_MMHG,
            max_refits: MAX_REFITS,
        }
    }
}

/// One refit: the tree refitted at the previous answer and the answer on it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Refit {
    /// Where the tree's outlets were fitted (the previous answer).
    pub at: FitPoint,
    /// CO of the new answer, L/min.
    pub co_l_min: f64,
    /// cSBP of the new answer, mmHg.
    pub csbp_mmhg: f64,
    /// Relative CO change from the previous answer.
    pub co_change: f64,
    /// cSBP change from the previous answer, mmHg.
    pub csbp_change_mmhg: f64,
    /// Seconds of the refit and the new inverse.
    pub wall_s: f64,
}

impl Refit {
    /// One line for people: where the tree was refitted and how the answer moved.
    pub fn describe(&self) -> String {
        format!(
            "the tree refitted at SV {:.1} ml, lambda_RT {:.3}, lambda_CT {:.3}: CO {:.3} L/min ({:+.2}%), cSBP {:.2} mmHg ({:+.2}), {:.1} s",
            self.at.sv_ml,
            self.at.lambda_rt,
            self.at.lambda_ct,
            self.co_l_min,
            100.0 * self.co_change,
            self.csbp_mmhg,
            self.csbp_change_mmhg,
            self.wall_s
        )
    }

    /// Whether this refit moved the answer less than `settled` allows.
    pub fn settled(&self, settled: &Settled) -> bool {
        self.co_change.abs() < settled.co_rel && self.csbp_change_mmhg.abs() < settled.csbp_mmhg
    }
}

/// The fit point of an answer: its SV, and its multipliers in clinical mode (validation
/// mode's are the known ones the tree was built with).
pub fn fit_point(problem: &Problem, answer: &Clinical) -> FitPoint {
    let (lambda_rt, lambda_ct) = match problem.mode {
        Mode::Clinical => (answer.lambdas.rt, answer.lambdas.ct),
        Mode::Validation | Mode::Forward => problem.patient().known_lambdas(),
    };
    FitPoint {
        sv_ml: answer.sv_ml,
        lambda_rt,
        lambda_ct,
    }
}

/// The refit record of `next` after `previous`, fitted at `at`.
pub fn refit(at: FitPoint, previous: &Clinical, next: &Clinical, started: Instant) -> Refit {
    Refit {
        at,
        co_l_min: next.co_l_min,
        csbp_mmhg: next.central.sbp_mmhg,
        co_change: next.co_l_min / previous.co_l_min - 1.0,
        csbp_change_mmhg: next.central.sbp_mmhg - previous.central.sbp_mmhg,
        wall_s: started.elapsed().as_secs_f64(),
    }
}

/// The answer's refits and its check against the full tree.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SelfConsistency {
    /// The refits, in order (the first refits the prior's tree at the first answer; a
    /// refit that moved the answer less than [`Settled`] allows ends them).
    pub refits: Vec<Refit>,
    /// Whether the last refit settled (false: [`Settled::max_refits`] ran out).
    pub settled: bool,
    /// The full tree at the answer against the answer.
    pub full_tree: FullTreeCheck,
}

/// The patient's full tree (`reymond96`, patient-scaled) solved at the answer's SV and
/// multipliers, against the answer's pressures: full minus answer, mmHg.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FullTreeCheck {
    /// Cuff SBP.
    pub cuff_sbp_mmhg: f64,
    /// Cuff DBP.
    pub cuff_dbp_mmhg: f64,
    /// Central SBP.
    pub central_sbp_mmhg: f64,
    /// Central DBP.
    pub central_dbp_mmhg: f64,
}

impl FullTreeCheck {
    /// Solves the full tree of `patient` at `at` and compares it with `answer`.
    pub fn of(patient: &Patient, at: FitPoint, answer: &Clinical) -> Result<Self, TrainError> {
        let full = Tree::named_or_file(REFERENCE_FULL)?;
        let (tree, _) = patient_tree(&full, &full, patient, at.lambda_rt, at.lambda_ct, Some(at.sv_ml))?;
        let cfg = hemopinn_models::cohort::solver_config(&full);
        let solution = Solver::new(&tree, &cfg)?.run_periodic(&mut |_| true)?;
        let m = ClinicalMetrics::of(&tree, &solution);
        let cuff = m.cuff.ok_or_else(|| TrainError::UnsupportedTree {
            tree: tree.id.clone(),
            reason: "the full tree has no cuff site",
        })?;
        Ok(Self {
            cuff_sbp_mmhg: cuff.sbp_mmhg - answer.cuff.sbp_mmhg,
            cuff_dbp_mmhg: cuff.dbp_mmhg - answer.cuff.dbp_mmhg,
            central_sbp_mmhg: m.central.sbp_mmhg - answer.central.sbp_mmhg,
            central_dbp_mmhg: m.central.dbp_mmhg - answer.central.dbp_mmhg,
        })
    }

    /// The largest of the four differences in magnitude, mmHg.
    pub fn worst_mmhg(&self) -> f64 {
        [
            self.cuff_sbp_mmhg,
            self.cuff_dbp_mmhg,
            self.central_sbp_mmhg,
            self.central_dbp_mmhg,
        ]
        .iter()
        .fold(0.0_f64, |a, d| a.max(d.abs()))
    }

    /// Whether every difference is within [`FULL_TREE_TOLERANCE_MMHG`].
    pub fn within(&self) -> bool {
        self.worst_mmhg() <= FULL_TREE_TOLERANCE_MMHG
    }
}

/// An inverse method's answer on its problem.
pub trait Refittable: Sized {
    /// The problem it answers.
    fn problem(&self) -> &Problem;
    /// Its clinical outputs.
    fn clinical(&self) -> Clinical;
}

/// Refits and re-inverts until the answer settles: `invert(problem, previous)` answers on the
/// refitted `problem`, warm from the previous answer. Returns the last answer and the record.
pub fn fixed_point<A: Refittable>(
    first: A,
    settled: &Settled,
    mut invert: impl FnMut(Problem, &A) -> Result<A, TrainError>,
) -> Result<(A, SelfConsistency), TrainError> {
    let mut answer = first;
    let mut refits = Vec::new();
    let mut done = false;
    while !done && refits.len() < settled.max_refits {
        let started = Instant::now();
        let previous = answer.clinical();
        let p = answer.problem();
        let at = fit_point(p, &previous);
        let (problem, _) = Problem::for_patient_at(p.patient(), p.mode, p.settings, Some(at))?;
        let next = invert(problem, &answer)?;
        let r = refit(at, &previous, &next.clinical(), started);
        done = r.settled(settled);
        refits.push(r);
        answer = next;
    }
    let last = answer.clinical();
    let p = answer.problem();
    let full_tree = FullTreeCheck::of(p.patient(), fit_point(p, &last), &last)?;
    Ok((
        answer,
        SelfConsistency {
            refits,
            settled: done,
            full_tree,
        },
    ))
}

impl Refittable for PinnAnswer {
    fn problem(&self) -> &Problem {
        &self.fit.problem
    }
    fn clinical(&self) -> Clinical {
        self.assessment.clinical.clone()
    }
}

impl Refittable for ClassicalFit {
    fn problem(&self) -> &Problem {
        &self.problem
    }
    fn clinical(&self) -> Clinical {
        self.result.clinical.clone()
    }
}

/// Seconds of a first answer and of every refit after it.
fn total_wall_s(first_s: f64, c: &SelfConsistency) -> f64 {
    first_s + c.refits.iter().map(|r| r.wall_s).sum::<f64>()
}

/// Refits the tree of the classical answer `first` and re-inverts (clinical mode's iteration
/// warm from the previous answer, at most `max_iters` iterations) until the answer settles.
/// The answer's forward solves and wall time are those of every round (the refits' tree
/// builds included).
pub fn classical_fixed_point(
    first: ClassicalFit,
    max_iters: usize,
    settled: &Settled,
) -> Result<(ClassicalFit, SelfConsistency), TrainError> {
    let first_s = first.result.wall_s;
    let (mut fit, c) = fixed_point(first, settled, |problem, previous| {
        let mut result = classical_inverse_from(&problem.case(), max_iters, previous.result.clinical.lambdas)?;
        result.forward_solves += previous.result.forward_solves;
        Ok(ClassicalFit {
            result,
            scaling: previous.scaling.clone(),
            tree: problem.tree.id.clone(),
            problem,
        })
    })?;
    fit.result.wall_s = total_wall_s(first_s, &c);
    Ok((fit, c))
}

/// Refits the tree of the PINN answer `first` and retrains from the previous network on
/// `schedule` without its Rprop warm-up (the network starts trained, as from the pre-trained
/// network) until the answer settles. A refit's network is assessed like the first; the
/// answer's wall time is that of every round.
pub fn pinn_fixed_point(
    first: PinnAnswer,
    schedule: &Schedule,
    settled: &Settled,
    evaluator: &Evaluator,
) -> Result<(PinnAnswer, SelfConsistency), TrainError> {
    let first_s = first.wall_s;
    let warm = Schedule { rprop: 0, ..*schedule };
    let (mut refined, c) = fixed_point(first, settled, |problem, previous| {
        let x0 = previous.fit.trained.x.clone();
        let mut fit = train_on(
            problem,
            previous.fit.scaling.clone(),
            x0,
            0,
            &warm,
            &mut Unmonitored,
            evaluator,
        );
        let field = fit.trained.field_check.take();
        let started = Instant::now();
        let assessment = assess(&fit.problem, &fit.trained.x, field)?;
        fit.wall_s += started.elapsed().as_secs_f64();
        Ok(PinnAnswer {
            wall_s: fit.wall_s,
            fit,
            assessment,
            interior_points: previous.interior_points,
            rejected: previous.rejected.clone(),
        })
    })?;
    refined.wall_s = total_wall_s(first_s, &c);
    Ok((refined, c))
}
