//! How a training run's parameters start ([`Init`]): a Xavier draw or the shipped
//! pre-trained network (`crate::pretrained`).

use serde::{Deserialize, Serialize};

use crate::TrainError;

/// How a training run's parameters start.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Init {
    /// Xavier network from the seed, outlet flows at their prior means.
    #[default]
    Xavier,
    /// The shipped pre-trained network and its outlet flows ([`crate::pretrained::Pretrained::embedded`]).
    Pretrained,
}

impl Init {
    /// The name (as on the command line and in files).
    pub fn name(self) -> &'static str {
        match self {
            Self::Xavier => "xavier",
            Self::Pretrained => "pretrained",
        }
    }
}

impl std::str::FromStr for Init {
    type Err = TrainError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "xavier" => Ok(Self::Xavier),
            "pretrained" => Ok(Self::Pretrained),
            other => Err(hemopinn_inverse::InverseError::Unknown {
                what: "init",
                value: other.into(),
                expected: "'xavier' or 'pretrained'",
            }
            .into()),
        }
    }
}
