//! Three-element Windkessel outlets ([`Windkessel`]) and the one rule for rescaling their
//! resistances ([`capped_resistances`]).

/// A three-element Windkessel outlet.
#[derive(Debug, Clone, PartialEq)]
pub struct Windkessel {
    /// Index of the vessel at whose distal end it sits.
    pub vessel: usize,
    /// Label.
    pub name: String,
    /// R1, Pa s/m^3.
    pub r1_pa_s_m3: f64,
    /// R2, Pa s/m^3.
    pub r2_pa_s_m3: f64,
    /// C, m^3/Pa.
    pub c_m3_pa: f64,
    /// Id (in the full network) of the removed vessel a lumped outlet stands for.
    pub removed_root: Option<u32>,
}

impl Windkessel {
    /// Total resistance R_T = R1 + R2.
    pub fn total_resistance(&self) -> f64 {
        self.r1_pa_s_m3 + self.r2_pa_s_m3
    }

    /// Input impedance of the outlet at angular frequency `omega` (rad/s), as (re, im) in
    /// Pa s/m^3: Z = R1 + R2 / (1 + i omega R2 C).
    pub fn impedance(&self, omega: f64) -> (f64, f64) {
        let wrc = omega * self.r2_pa_s_m3 * self.c_m3_pa;
        let den = 1.0 + wrc * wrc;
        (self.r1_pa_s_m3 + self.r2_pa_s_m3 / den, -self.r2_pa_s_m3 * wrc / den)
    }
}

/// R1 of a rescaled Windkessel is capped at this fraction of its R_T (as in the source data),
/// so that R2 stays positive.
pub const R1_CAP_FRACTION: f64 = 0.9;

/// (R1, R2) of a Windkessel whose total resistance becomes `total` and whose R1 would become
/// `r1` (Pa s/m^3): R1 capped at [`R1_CAP_FRACTION`] of the total, R2 the rest. The one place
/// of this rule for every f64 rescaling (patient scaling, truncation, the classical inverse).
pub fn capped_resistances(r1: f64, total: f64) -> (f64, f64) {
    let r1 = r1.min(R1_CAP_FRACTION * total);
    (r1, total - r1)
}
