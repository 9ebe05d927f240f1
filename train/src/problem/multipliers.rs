//! Which physics multipliers a problem learns, in the order of its parameter vector.

use hemopinn_inverse::lambdas::{LAMBDA_CT_BOUNDS, LAMBDA_RT_BOUNDS, LAMBDA_U_BOUNDS};

/// A physics parameter in the vector.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Physical {
    LambdaU,
    LambdaRt,
    LambdaCt,
}

impl Physical {
    pub(super) fn bounds(self) -> (f64, f64) {
        match self {
            Self::LambdaU => LAMBDA_U_BOUNDS,
            Self::LambdaRt => LAMBDA_RT_BOUNDS,
            Self::LambdaCt => LAMBDA_CT_BOUNDS,
        }
    }
}
