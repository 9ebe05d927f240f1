//! What an inverse learns: the mode, and the patient as that mode sees it.

use hemopinn_models::patient::Patient;
use serde::{Deserialize, Serialize};

use crate::InverseError;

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

impl Mode {
    /// The mode's name (as on the command line and in files).
    pub fn name(self) -> &'static str {
        match self {
            Self::Forward => "forward",
            Self::Validation => "validation",
            Self::Clinical => "clinical",
        }
    }

    /// `patient` as this mode's inverse sees it: in clinical mode without its `[known]` truth
    /// (a real patient has none, and a cohort subject's must not reach the inverse), else whole.
    pub fn seen(self, patient: &Patient) -> Patient {
        match self {
            Self::Clinical => patient.without_known(),
            Self::Validation | Self::Forward => patient.clone(),
        }
    }

    /// The inverse mode for `patient` when none is asked for: validation when its file gives
    /// the Windkessels (`[known]` lambda_rt and lambda_ct, as a cohort's subjects do), else
    /// clinical (a real patient: resistance and compliance unknown).
    pub fn default_for(patient: &Patient) -> Self {
        match patient.known.as_ref() {
            Some(k) if k.lambda_rt.is_some() && k.lambda_ct.is_some() => Self::Validation,
            _ => Self::Clinical,
        }
    }
}

impl std::str::FromStr for Mode {
    type Err = InverseError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "forward" => Ok(Self::Forward),
            "validation" => Ok(Self::Validation),
            "clinical" => Ok(Self::Clinical),
            other => Err(InverseError::Unknown {
                what: "mode",
                value: other.into(),
                expected: "'forward', 'validation' or 'clinical'",
            }),
        }
    }
}
