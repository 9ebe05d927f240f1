//! What to invert ([`Request`]: a patient, what is learned, the PINN's design and schedule)
//! and by which method ([`Method`]).

use hemopinn_models::patient::Patient;
use hemopinn_models::patient::scaling::Scaling;
use serde::{Deserialize, Serialize};

use crate::TrainError;
use crate::problem::{Mode, Problem, Settings};
use crate::trainer::Schedule;

/// The inverse method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// The physics-informed neural network.
    Pinn,
    /// Repeated forward solves of the same tree ([`crate::classical`]).
    Classical,
}

impl Method {
    /// The method's name (as on the command line and in files).
    pub fn name(self) -> &'static str {
        match self {
            Self::Pinn => "pinn",
            Self::Classical => "classical",
        }
    }
}

impl std::str::FromStr for Method {
    type Err = TrainError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "pinn" => Ok(Self::Pinn),
            "classical" => Ok(Self::Classical),
            other => Err(hemopinn_inverse::InverseError::Unknown {
                what: "method",
                value: other.into(),
                expected: "'pinn' or 'classical'",
            }
            .into()),
        }
    }
}

/// What to invert: a patient, what is learned, the PINN's collocation design and schedule.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Request {
    /// The patient (characteristics and cuff reading).
    pub patient: Patient,
    /// What is learned.
    pub mode: Mode,
    /// Collocation design, weights, seed, precision, backend.
    pub settings: Settings,
    /// Optimiser iterations.
    pub schedule: Schedule,
}

impl Request {
    /// The default design and schedule for `patient` in `mode`; in clinical mode the patient
    /// is kept without its `[known]` values (what clinical mode estimates stays out of the
    /// request, and so out of its run folder).
    pub fn new(patient: Patient, mode: Mode) -> Self {
        Self {
            patient: match mode {
                Mode::Clinical => patient.without_known(),
                Mode::Validation | Mode::Forward => patient,
            },
            mode,
            settings: Settings::default(),
            schedule: Schedule::default_for(Settings::default().init),
        }
    }

    /// The problem of the request (the patient-scaled `reymond8`, [`Problem::for_patient`])
    /// and the scaling that made its tree.
    pub fn problem(&self) -> Result<(Problem, Scaling), TrainError> {
        self.settings.validate()?;
        self.schedule.validate()?;
        Problem::for_patient(&self.patient, self.mode, self.settings)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::network::{Backend, Precision};

    #[test]
    fn names_on_the_command_line_are_parsed_or_named_in_the_error() {
        assert_eq!("classical".parse::<Method>().unwrap(), Method::Classical);
        assert_eq!("f32".parse::<Precision>().unwrap(), Precision::F32);
        assert_eq!("wgpu".parse::<Backend>().unwrap(), Backend::Wgpu);
        for (e, needle) in [
            ("sideways".parse::<Method>().unwrap_err(), "unknown method 'sideways'"),
            ("f16".parse::<Precision>().unwrap_err(), "unknown precision 'f16'"),
            ("cuda".parse::<Backend>().unwrap_err(), "unknown backend 'cuda'"),
        ] {
            assert!(e.to_string().contains(needle), "{e}");
        }
    }

    #[test]
    fn a_request_without_iterations_is_refused() {
        let mut request = Request::new(Patient::default_patient(), Mode::Validation);
        request.schedule.ssbroyden = 0;
        assert!(request.problem().err().unwrap().to_string().contains("iters"));
    }
}
