//! The lumped outlets from the patient's own full tree (scaling revisions 2, 4 and 5, issue
//! 20 items 1 and 2).
//!
//! A truncated tree's lumped outlet stands for a removed subtree. Its R_T must be the mean
//! pressure at the cut over the mean flow into the removed root *in the patient's full tree*
//! for the truncated tree's MAP to be the full tree's. Revision 1 scaled the built-in R_T by the
//! ratio of the subtree's DC input resistance in the scaled and the unscaled full tree, from
//! the linear network at zero frequency; that left the cohort's MAP 0.46 mmHg off on average
//! and up to 0.87 (only 15 of 50 subjects within 0.3 mmHg), because the mean flow through
//! pulsating, pressure-dependent vessels is not the linear network's. Revision 2 solved the
//! patient's scaled full tree with the nonlinear forward solver and read each cut's mean P /
//! mean Q from that solution. Revision 4 also fits R1 and C to that solution's in-situ
//! impedance at each cut, as the built-in `reymond8` was made from the unscaled tree
//! (`crate::truncate`), with a stiffening C ([`crate::outlet_fit`]): the scaling rules that
//! revision 2 kept for R1 and C left the stiff subjects' systolic pressure up to 37 mmHg low.
//! Revision 5 adds each outlet's wave correction, the part of the cut's pressure harmonics the
//! fitted three elements miss ([`crate::outlet_correction`]), which left the cuff SBP 2.4 mmHg
//! low on average.
//!
//! The solve costs 1.4-4.3 s per patient on two cores at [`OUTLET_SOLVE_DX_M`] and
//! [`OUTLET_SOLVE_TOLERANCE_MMHG`], so results are kept for the life of the process, keyed
//! by the scaled full tree and its inflow: a study or a test that builds the same patient's
//! tree twice solves it once. The solver is deterministic, so the cache never changes an
//! answer.

use std::collections::HashMap;
use std::sync::{Arc, LazyLock, Mutex};

use crate::TreeError;
use crate::outlet_fit::CutSpectrum;
use crate::solver::{Solution, Solver, SolverConfig};
use crate::tree::Tree;

/// Largest cell of the outlet solve, m, on the wave-speed grid of the reference tree (the
/// cohort's truth uses 1 mm). Measured on the first 8 cohort subjects: MAP within 0.02 mmHg of
/// the 1 mm grid's; 6 mm moved it by up to 0.25 mmHg.
pub const OUTLET_SOLVE_DX_M: f64 = 3e-3;

/// Periodicity tolerance of the outlet solve, mmHg (the cohort's truth uses 0.1).
pub const OUTLET_SOLVE_TOLERANCE_MMHG: f64 = 0.5;

/// Entries the process keeps before it starts again (each holds 16 harmonics of P and Q per
/// vessel and its key, the scaled tree's text, ~0.2 MB).
const CACHE_ENTRIES: usize = 64;

/// What flows into every vessel of a whole network's periodic solution: the pressure and
/// flow harmonics at each vessel's inlet, indexed like its vessels, and the period.
#[derive(Debug, Clone, PartialEq)]
pub struct InSitu {
    spectra: Vec<CutSpectrum>,
    period_s: f64,
    venous_pressure_pa: f64,
    pulse_m3_s: f64,
}

static CACHE: LazyLock<Mutex<HashMap<String, Arc<InSitu>>>> = LazyLock::new(|| Mutex::new(HashMap::new()));

impl InSitu {
    /// The inlet spectra of `solution`, a periodic solution of `tree`.
    pub fn of(tree: &Tree, solution: &Solution) -> Self {
        Self {
            spectra: (0..tree.vessels.len())
                .map(|i| {
                    let tr = solution.trace(i, 0.0).expect("vessel inlets are always recorded");
                    CutSpectrum::of_samples(&tr.p_pa, &tr.q_m3_s)
                })
                .collect(),
            period_s: tree.inflow.period_s(),
            venous_pressure_pa: tree.venous_pressure_pa,
            pulse_m3_s: tree.inflow.pulse_rms_m3_s(),
        }
    }

    /// The spectra of `scaled_full`'s periodic solution (a patient's full tree, with the
    /// patient's inflow), solved on the wave-speed grid of `reference_full` at
    /// [`OUTLET_SOLVE_DX_M`] and [`OUTLET_SOLVE_TOLERANCE_MMHG`]; from the process's cache
    /// when the same tree was solved before.
    pub fn solve(scaled_full: &Tree, reference_full: &Tree) -> Result<Arc<Self>, TreeError> {
        let cfg = SolverConfig {
            dx_max_m: OUTLET_SOLVE_DX_M,
            tolerance_mmhg: OUTLET_SOLVE_TOLERANCE_MMHG,
            ..SolverConfig::wave_speed_grid(reference_full)
        };
        let key = format!("{:?}|{:?}|{:?}", scaled_full.to_spec(), scaled_full.inflow, cfg);
        if let Some(hit) = CACHE.lock().expect("cache lock").get(&key) {
            return Ok(Arc::clone(hit));
        }
        let failed = |source| TreeError::OutletSolve {
            tree: scaled_full.id.clone(),
            source: Box::new(source),
        };
        let solution = Solver::new(scaled_full, &cfg)
            .map_err(failed)?
            .run_periodic(&mut |_| true)
            .map_err(failed)?;
        let found = Arc::new(Self::of(scaled_full, &solution));
        let mut cache = CACHE.lock().expect("cache lock");
        if cache.len() >= CACHE_ENTRIES {
            cache.clear();
        }
        cache.insert(key, Arc::clone(&found));
        Ok(found)
    }

    /// The mean input resistance of vessel index `i`: (mean pressure at its inlet - venous
    /// pressure) / mean flow into it, Pa s/m^3.
    pub fn resistance(&self, i: usize) -> f64 {
        let s = &self.spectra[i];
        (s.p[0].re - self.venous_pressure_pa) / s.q[0].re
    }

    /// The pressure and flow harmonics at the inlet of vessel index `i`.
    pub fn spectrum(&self, i: usize) -> &CutSpectrum {
        &self.spectra[i]
    }

    /// The inflow pulse (RMS about the mean) of the solved tree, m^3/s.
    pub fn pulse_m3_s(&self) -> f64 {
        self.pulse_m3_s
    }

    /// The period of the solution, s.
    pub fn period_s(&self) -> f64 {
        self.period_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The built-in `reymond8`'s outlets took R_T from the unscaled `reymond96` solved on the
    /// 1 mm grid to 0.1 mmHg (`hemopinn truncate --spectra nonlinear`); the coarse solve gives
    /// the same resistances to well under the 0.3 mmHg of MAP they must hold (0.3 / ~90 mmHg
    /// ~ 0.3%), and a second request is the cached result.
    #[test]
    fn coarse_solve_reproduces_the_built_in_truncations_resistances() {
        let (t96, t8) = (
            Tree::named_or_file("reymond96").unwrap(),
            Tree::named_or_file("reymond8").unwrap(),
        );
        let in_situ = InSitu::solve(&t96, &t96).unwrap();
        let mut checked = 0;
        for w in t8.windkessels.iter().filter(|w| w.removed_root.is_some()) {
            let root = w.removed_root.unwrap();
            let got = in_situ.resistance(t96.vessel_index(root).unwrap());
            let rel = got / w.total_resistance() - 1.0;
            println!(
                "{}: R_T {got:.4e} against the built-in {:.4e} ({:+.3}%)",
                w.name,
                w.total_resistance(),
                100.0 * rel
            );
            assert!(rel.abs() < 1e-3, "{}: {rel:e}", w.name);
            checked += 1;
        }
        assert_eq!(checked, 7);
        assert!(Arc::ptr_eq(&in_situ, &InSitu::solve(&t96, &t96).unwrap()));
    }

    /// A full tree whose solve fails (here a 20-litre stroke volume) is an error naming the
    /// tree and what to check, not a panic or a tree with garbage outlets.
    #[test]
    fn a_failed_outlet_solve_is_a_clear_error() {
        let mut t96 = Tree::named_or_file("reymond96").unwrap();
        let reference = t96.clone();
        t96.inflow = crate::patient::template::inflow_template(&reference.inflow, 60.0, 2e-2);
        let e = InSitu::solve(&t96, &reference).unwrap_err().to_string();
        assert!(
            e.contains("reymond96") && e.contains("lumped outlets failed") && e.contains("check"),
            "{e}"
        );
    }

    /// A mean flow that does not enter a removed root gives no resistance: an error naming the
    /// outlet.
    #[test]
    fn a_non_positive_outlet_resistance_is_a_clear_error() {
        let (t96, t8) = (
            Tree::named_or_file("reymond96").unwrap(),
            Tree::named_or_file("reymond8").unwrap(),
        );
        let p = crate::patient::Patient::default_patient();
        let s = crate::patient::scaling::Scaling::for_patient(&t96, &p, 1.0, 1.0).unwrap();
        // A flow out of every removed root.
        let backwards = CutSpectrum {
            p: vec![crate::linear::C64::new(1.3e4, 0.0); 16],
            q: vec![crate::linear::C64::new(-1e-6, 0.0); 16],
        };
        let bad = InSitu {
            spectra: vec![backwards; t96.vessels.len()],
            period_s: 1.0,
            venous_pressure_pa: 0.0,
            pulse_m3_s: 1e-4,
        };
        let e = s.apply_truncated(&t8, &t96, &bad).unwrap_err().to_string();
        assert!(
            e.contains("lumped outlet") && e.contains("r_total") && e.contains("positive mean flow"),
            "{e}"
        );
    }
}
