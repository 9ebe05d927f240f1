//! Unit conversions. Everything inside the model is SI (Pa, m, m^3/s, s); mmHg, ml and L/min
//! appear only at the edges (files, reports).

/// One millimetre of mercury in pascal (conventional value, 13.5951 g/cm^3 x 9.80665 m/s^2).
pub const PA_PER_MMHG: f64 = 133.322_387_415;
/// One millilitre in cubic metres.
pub const M3_PER_ML: f64 = 1e-6;

/// Pascal to mmHg.
pub fn pa_to_mmhg(p_pa: f64) -> f64 {
    p_pa / PA_PER_MMHG
}

/// mmHg to pascal.
pub fn mmhg_to_pa(p_mmhg: f64) -> f64 {
    p_mmhg * PA_PER_MMHG
}

/// m^3/s to ml/s.
pub fn m3s_to_mls(q_m3_s: f64) -> f64 {
    q_m3_s / M3_PER_ML
}

/// m^3/s to L/min.
pub fn m3s_to_lmin(q_m3_s: f64) -> f64 {
    q_m3_s * 1e3 * 60.0
}
