//! The forward solver's settings for every solve the inverse methods make: the classical
//! inverse's, the projections' linearisations, the sensitivities and intervals, the physics
//! check's re-solve and the validation truth (hemopinn-train's `compare`). One setting for all of
//! them but the cuff-only projections' Jacobians, so that the PINN is checked against the same
//! solver the classical inverse fits with.
//!
//! Revision 2 (this version, [`REVISION`]) is revision 1 with the cuff-only projections'
//! Jacobians on a 2 mm grid ([`jacobian_settings`]); every check, sensitivity, interval and
//! classical solve is still revision 1's. Revision 1 is the wave-speed grid with 1 mm cells where the
//! wave is as slow as in the built-in `reymond8`'s slowest vessel, the rule the cohort's
//! readings are made with on `reymond96` ([`SolverConfig::wave_speed_grid`]): a stiffer
//! patient's tree gets longer cells (the same cells per wavelength) and the same time step,
//! instead of the uniform grid's time step set by its fastest vessel. Measured
//! (`cargo bench -p hemopinn-train --bench forward_solves`; BENCHMARKS.md, "Forward solves on
//! the wave-speed grid"): 1.9-8.8x faster than the uniform 1 mm grid on the example patients
//! (3.07 s -> 0.35 s for the stiffest, cfPWV 15.5 m/s), the worst pressure RMS over the
//! re-solve sites against a uniform 0.25 mm solve at most 0.016 mmHg, beside the re-solve
//! check's 1 mmHg. Revision 0 (records that predate the revision) was the uniform 1 mm grid,
//! [`SolverConfig::default`].

use std::sync::OnceLock;

use hemopinn_models::Tree;
use hemopinn_models::solver::SolverConfig;
use hemopinn_models::tree::builtin::REFERENCE_TRUNCATED;

/// Revision of the inverse methods' forward-solver settings this version uses. Records carry
/// it (hemopinn-train's `Settings::solver`); one made by another revision is neither resumed
/// nor mixed with this one's results.
pub const REVISION: u32 = 2;

/// The settings of every forward solve an inverse method makes but the cuff-only
/// projections' Jacobians ([`jacobian_settings`]).
pub fn settings() -> &'static SolverConfig {
    static SETTINGS: OnceLock<SolverConfig> = OnceLock::new();
    SETTINGS.get_or_init(|| {
        let reference =
            Tree::named_or_file(REFERENCE_TRUNCATED).expect("the built-in reymond8 parses (a unit test loads it)");
        SolverConfig::wave_speed_grid(&reference)
    })
}

/// Largest cell of the projections' Jacobians, m, on the same wave-speed grid ([`jacobian_settings`]).
pub const JACOBIAN_DX_M: f64 = 2e-3;

/// The settings of the forward differences a cuff-only projection steps with
/// ([`crate::posterior::Linearisation::at`]): [`settings`] with cells of [`JACOBIAN_DX_M`],
/// about a quarter of the cell updates. A difference of two solves on the same grid cancels
/// most of the grid's error, so this Jacobian stays within 1% of each row's largest derivative
/// of the central differences on [`settings`], and the direction the cuff leaves free within
/// a degree, on the default patient (a test; 1.2% and 0.15 degrees for a stiff one,
/// BENCHMARKS.md). Every value a check or a result reads, the answer's own
/// sensitivity and intervals included, is still solved with [`settings`].
pub fn jacobian_settings() -> &'static SolverConfig {
    static SETTINGS: OnceLock<SolverConfig> = OnceLock::new();
    SETTINGS.get_or_init(|| SolverConfig {
        dx_max_m: JACOBIAN_DX_M,
        ..settings().clone()
    })
}
