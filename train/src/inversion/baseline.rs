//! The classical baseline for a request ([`invert_classical`]): repeated forward solves of
//! the request's tree (`crate::classical`).

use hemopinn_models::patient::scaling::Scaling;

use super::request::Request;
use crate::TrainError;
use crate::classical::{Classical, classical_inverse};
use crate::problem::Problem;

/// The classical baseline's answer for a request.
pub struct ClassicalFit {
    /// The problem whose tree was fitted.
    pub problem: Problem,
    /// The fitted multipliers' outputs and the optimisation's facts.
    pub result: Classical,
    /// The scaling that made the tree.
    pub scaling: Scaling,
    /// Id of the tree fitted.
    pub tree: String,
}

/// The classical baseline for `request` (its problem's tree, at most `max_iters` optimiser
/// iterations).
pub fn invert_classical(request: &Request, max_iters: usize) -> Result<ClassicalFit, TrainError> {
    if max_iters == 0 {
        return Err(TrainError::setting("classical iterations", 0, "must be at least 1"));
    }
    let (problem, scaling) = request.problem()?;
    Ok(ClassicalFit {
        result: classical_inverse(&problem.case(), max_iters)?,
        scaling,
        tree: problem.tree.id.clone(),
        problem,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::problem::Mode;
    use hemopinn_models::patient::Patient;

    #[test]
    fn a_classical_budget_of_zero_is_refused() {
        let request = Request::new(Patient::default_patient(), Mode::Validation);
        let e = invert_classical(&request, 0).err().unwrap();
        assert!(e.to_string().contains("classical iterations"), "{e}");
    }
}
