//! Training a request's PINN ([`PinnFit`]) and its checked answer ([`PinnAnswer`]).

use std::time::Instant;

use hemopinn_models::patient::scaling::Scaling;

use super::assessment::{Assessment, Rejected};
use crate::problem::Problem;
use crate::trainer::{Evaluator, Monitor, Schedule, Trained, train_with};

/// A network trained for a request.
pub struct PinnFit {
    /// The problem it was trained on.
    pub problem: Problem,
    /// The scaling that made the problem's tree.
    pub scaling: Scaling,
    /// The training run (best iterate, stop reason, records).
    pub trained: Trained,
    /// Seconds of its training and, once assessed, of its assessment.
    pub wall_s: f64,
}

/// Trains `problem`'s PINN from `x0` on `schedule`, `done` of its iterations having been run
/// already (0 for a fresh start), its loss evaluated as `evaluator` says.
pub fn train_on(
    problem: Problem,
    scaling: Scaling,
    x0: Vec<f64>,
    done: usize,
    schedule: &Schedule,
    monitor: &mut dyn Monitor,
    evaluator: &Evaluator,
) -> PinnFit {
    let start = Instant::now();
    let trained = train_with(&problem, x0, done, schedule, monitor, evaluator);
    PinnFit {
        problem,
        scaling,
        trained,
        wall_s: start.elapsed().as_secs_f64(),
    }
}

/// A checked PINN answer, possibly from a second, refined training.
pub struct PinnAnswer {
    /// The network that gives the answer.
    pub fit: PinnFit,
    /// Its assessment.
    pub assessment: Assessment,
    /// Interior points per vessel of that network.
    pub interior_points: usize,
    /// The first network's checks, when it was not trusted and the request was trained again.
    pub rejected: Option<Rejected>,
    /// Seconds of training and assessment, both trainings counted.
    pub wall_s: f64,
}
