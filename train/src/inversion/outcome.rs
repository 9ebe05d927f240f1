//! What an inversion gives ([`Outcome`]): its summary and the answer of its method
//! ([`Answer`]).

use super::baseline::ClassicalFit;
use super::pinn::PinnAnswer;
use super::summary::Summary;

/// The answer of one method.
pub enum Answer {
    /// A checked PINN answer.
    Pinn(Box<PinnAnswer>),
    /// The classical method's answer.
    Classical(Box<ClassicalFit>),
}

/// What an inversion gives: its summary (`summary.json`) and the answer it summarises.
pub struct Outcome {
    /// The typed summary.
    pub summary: Summary,
    /// The answer.
    pub answer: Answer,
}

impl Outcome {
    /// The PINN answer (none for a classical one).
    pub fn pinn(&self) -> Option<&PinnAnswer> {
        match &self.answer {
            Answer::Pinn(a) => Some(a),
            Answer::Classical(_) => None,
        }
    }

    /// The classical answer (none for a PINN one).
    pub fn classical(&self) -> Option<&ClassicalFit> {
        match &self.answer {
            Answer::Classical(c) => Some(c),
            Answer::Pinn(_) => None,
        }
    }

    /// The PINN answer, owned (none for a classical one).
    pub fn into_pinn(self) -> Option<PinnAnswer> {
        match self.answer {
            Answer::Pinn(a) => Some(*a),
            Answer::Classical(_) => None,
        }
    }
}
