//! What an inverse answer says of the patient: CO, SV, central and cuff pressures, the
//! multipliers and the outlets' totals ([`Clinical`]), and how its radial trace fits a measured
//! beat ([`RadialFit`]).

use hemopinn_models::Tree;
use hemopinn_models::metrics::PressureSummary;
use hemopinn_models::patient::beat::Beat;
use serde::{Deserialize, Serialize};

use crate::lambdas::Lambdas;

/// Total peripheral resistance (parallel R_T, Pa s/m^3) and total compliance (sum of C,
/// m^3/Pa; a stiffening outlet's C at its reference pressure, the mean capacitor pressure it
/// was fitted about) of `tree`'s outlets with the multipliers `l`.
pub fn outlet_totals(tree: &Tree, l: Lambdas) -> (f64, f64) {
    let conductance: f64 = tree
        .windkessels
        .iter()
        .map(|w| 1.0 / (l.rt * w.total_resistance()))
        .sum();
    (
        1.0 / conductance,
        tree.windkessels.iter().map(|w| l.ct * w.c_m3_pa).sum(),
    )
}

/// The clinical outputs of an inverse solve (the PINN's or the classical baseline's).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Clinical {
    /// Cardiac output, L/min.
    pub co_l_min: f64,
    /// Stroke volume, ml.
    pub sv_ml: f64,
    /// Heart rate, beats/min.
    pub hr_bpm: f64,
    /// Aortic root (vessel 1, x = 0) SBP, DBP, MAP, PP, mmHg.
    pub central: PressureSummary,
    /// Cuff site pressures, mmHg.
    pub cuff: PressureSummary,
    /// Estimated multipliers.
    pub lambdas: Lambdas,
    /// Total peripheral resistance of the outlets (parallel R_T), Pa s/m^3.
    pub rt_total_pa_s_m3: f64,
    /// Total outlet compliance (sum of C_T), m^3/Pa.
    pub ct_total_m3_pa: f64,
    /// The fit of the measured radial beat, when one was used (None otherwise, and in records
    /// that predate it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radial: Option<RadialFit>,
}

/// How an answer's radial trace fits the measured beat (issue 25).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RadialFit {
    /// RMS of the calibrated model beat minus the measured one over the compared phases, mmHg.
    pub rms_mmhg: f64,
    /// The model time of the recording's first sample, s.
    pub delay_s: f64,
}

impl RadialFit {
    /// The fit of a model radial trace (mmHg, uniform over the period from t = 0) to `beat`;
    /// None if the trace cannot be aligned (flat).
    pub fn of(beat: &Beat, trace_mmhg: &[f64]) -> Option<Self> {
        beat.align(trace_mmhg).map(|a| Self {
            rms_mmhg: a.rms_mmhg,
            delay_s: a.delay_s,
        })
    }
}
