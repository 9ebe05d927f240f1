//! What every clinical summary of a frozen model shares (the candle runtime's
//! `clinical::summary` and the C kernel's `hemopinn_summary_*`): the unit of its pressures, its
//! fewest samples per cycle and the sites it reads.

/// Pa per mmHg as the models crate defines it (`hemopinn_models::units::PA_PER_MMHG`: 13.5951
/// g/cm^3 x 9.80665 m/s^2 x 1 mm; a test holds them equal), so that a frozen model's summary and
/// the training summary agree digit for digit. Not taken from there: the edge runtime does not
/// depend on the models crate.
pub const PA_PER_MMHG: f64 = 133.322_387_415;

/// Fewest samples per cycle a summary accepts: 10 ms apart at 60 bpm, so that the sampled
/// maximum and minimum and the rectangle-rule SV are those of the waveform (with 1-8 samples
/// the SV came out at a third of the true one).
pub const MIN_SUMMARY_SAMPLES: usize = 100;

/// The sites a summary reads: the aortic root (CO, SV, central pressures) and the cuff.
pub const SUMMARY_SITES: [&str; 2] = ["aortic_root", "cuff"];

#[cfg(all(test, feature = "evaluate"))]
mod tests {
    #[test]
    fn mmhg_is_the_models_crates() {
        assert_eq!(super::PA_PER_MMHG, hemopinn_models::units::PA_PER_MMHG);
    }
}
