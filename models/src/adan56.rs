//! ADAN56, a second external model family (issue 51): Boileau et al. 2015's benchmark 6, the
//! 56-artery reduction of Blanco et al. 2015's ADAN (IEEE Trans Biomed Eng 62:736): 77
//! segments, 31 three-element Windkessels, the linear elastic wall law
//! (`models/trees/adan56.toml`, converted from openBF's parameter set). Nothing is ever
//! calibrated on it: every subject is held out.
//!
//! A subject is the network with the person of one [`crate::cohort::draw`] (the own cohort's
//! population draws: age, heart rate, SV, MAP, cfPWV, lambda_CT), put on ADAN56's own
//! anatomy, wall law and inflow shape rather than on the patient-scaled `reymond96`:
//! - the inflow: ADAN56's aortic flow, its ejection stretched to Weissler's LVET at the drawn
//!   heart rate and scaled to the drawn SV ([`crate::patient::template::inflow_template`]);
//! - every Young's modulus times (drawn cfPWV / the base network's measured cfPWV)^2, so that
//!   the subject's wave speeds follow the Reference Values' age table (the elastic law's wave
//!   speed goes as sqrt(E));
//! - every terminal's total resistance times the one factor that carries the drawn CO at the
//!   drawn MAP, its R1 times sqrt of the modulus factor (the characteristic impedance of the
//!   stiffened artery), capped as every rescaling is ([`crate::tree::capped_resistances`]);
//! - every terminal compliance times McVeigh's age factor and the drawn lambda_CT.
//!
//! The person's sex and height are not ADAN56's to vary: like PWDB's, every subject is a man
//! of 1.70 m ([`crate::external::measure`]).

use crate::cohort::Draw;
use crate::external::{ExternalError, Measured, Measurement, Person, measure};
use crate::patient::population::mcveigh_compliance_factor;
use crate::patient::template::inflow_template;
use crate::tree::capped_resistances;
use crate::units::{M3_PER_ML, mmhg_to_pa};
use crate::{Tree, TreeError};

/// The built-in tree's id.
pub const TREE_ID: &str = "adan56";

/// The patient id of ADAN56 subject `number` (1-based).
pub fn subject_id(number: usize) -> String {
    format!("adan56_{number:03}")
}

/// The family: ADAN56 as published and its own measured cfPWV, the reference of every
/// subject's stiffness.
#[derive(Debug, Clone)]
pub struct Family {
    /// The network as published (Boileau 2015's parameters).
    pub base: Tree,
    /// cfPWV of the published network, measured foot to foot as a clinic would, m/s.
    pub base_cfpwv_m_s: f64,
}

/// A solved, measured ADAN56 subject.
#[derive(Debug, Clone)]
pub struct Adan56Subject {
    /// Its number (1-based; the draw's index plus one).
    pub number: usize,
    /// The draw it was made from.
    pub draw: Draw,
    /// The factor on every Young's modulus.
    pub stiffness_factor: f64,
    /// The factor on every terminal's total resistance.
    pub resistance_factor: f64,
    /// What was measured.
    pub measured: Measured,
}

impl Family {
    /// The built-in network, solved once at its published parameters to measure its cfPWV.
    pub fn new() -> Result<Self, ExternalError> {
        let id = || "adan56_published".to_string();
        let base = Tree::named_or_file(TREE_ID).map_err(|source| ExternalError::Tree { id: id(), source })?;
        let person = Person {
            id: id(),
            age_years: 40.0,
            hr_bpm: 60.0 / base.inflow.period_s(),
            index: 0,
        };
        let m = measure(&base, &person, &Measurement::default(), (0.0, 0.0))?;
        Ok(Self {
            base_cfpwv_m_s: m.transit.cfpwv_m_s,
            base,
        })
    }

    /// The subject tree of `d`, with the factors on the moduli and the total resistances.
    pub fn subject_tree(&self, d: &Draw) -> Result<(Tree, f64, f64), TreeError> {
        let mut spec = self.base.to_spec();
        let stiffness = (d.cfpwv_m_s / self.base_cfpwv_m_s).powi(2);
        for v in &mut spec.vessels {
            v.youngs_modulus_pa = v.youngs_modulus_pa.map(|e| e * stiffness);
        }
        let inflow = inflow_template(&self.base.inflow, d.heart_rate_bpm, d.sv_ml * M3_PER_ML);
        // The terminals in parallel carry the mean flow; the arteries' own resistance is left
        // out (Poiseuille's for ADAN56's aorta, 0.4 m of 12 mm radius, is 0.2% of theirs).
        let conductance: f64 = spec
            .windkessels
            .iter()
            .map(|w| 1.0 / (w.r1_pa_s_m3 + w.r2_pa_s_m3))
            .sum();
        let resistance = (mmhg_to_pa(d.map_mmhg) - spec.venous_pressure_pa) * conductance / inflow.mean_m3_s();
        let compliance = mcveigh_compliance_factor(d.age_years) * d.lambda_ct;
        for w in &mut spec.windkessels {
            let total = resistance * (w.r1_pa_s_m3 + w.r2_pa_s_m3);
            (w.r1_pa_s_m3, w.r2_pa_s_m3) = capped_resistances(w.r1_pa_s_m3 * stiffness.sqrt(), total);
            w.c_m3_pa *= compliance;
        }
        spec.id = format!("{TREE_ID}@{}", d.id);
        let tree = Tree::from_spec(spec, inflow)?;
        Ok((tree, stiffness, resistance))
    }

    /// Builds, solves and measures subject `number` (1-based) of draw `d`, with the cuff's
    /// device error `cuff_error_mmhg` (SBP, DBP) and the recording of `m`.
    pub fn simulate(
        &self,
        number: usize,
        d: &Draw,
        m: &Measurement,
        cuff_error_mmhg: (f64, f64),
    ) -> Result<Adan56Subject, ExternalError> {
        let id = subject_id(number);
        let (tree, stiffness_factor, resistance_factor) = self
            .subject_tree(d)
            .map_err(|source| ExternalError::Tree { id: id.clone(), source })?;
        let person = Person {
            id,
            age_years: d.age_years,
            hr_bpm: d.heart_rate_bpm,
            index: number,
        };
        Ok(Adan56Subject {
            number,
            draw: d.clone(),
            stiffness_factor,
            resistance_factor,
            measured: measure(&tree, &person, m, cuff_error_mmhg)?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cohort::draw;

    /// The published network's measured cfPWV is a young adult's, and a subject's tree carries
    /// its draw: the inflow's SV and period, the moduli's factor, the resistance that puts the
    /// mean flow at the drawn MAP.
    #[test]
    fn the_family_builds_each_draw_on_adan56() {
        let family = Family::new().unwrap();
        assert!((4.0..8.0).contains(&family.base_cfpwv_m_s), "{}", family.base_cfpwv_m_s);
        let d = &draw(3, 1)[0];
        let (tree, stiffness, resistance) = family.subject_tree(d).unwrap();
        assert_eq!(tree.vessels.len(), 77);
        assert!((tree.inflow.stroke_volume_m3() / M3_PER_ML - d.sv_ml).abs() < 1e-9 * d.sv_ml);
        assert!((tree.inflow.period_s() - 60.0 / d.heart_rate_bpm).abs() < 1e-12);
        assert!((stiffness - (d.cfpwv_m_s / family.base_cfpwv_m_s).powi(2)).abs() < 1e-12);
        let conductance: f64 = tree
            .windkessels
            .iter()
            .map(|w| 1.0 / (w.r1_pa_s_m3 + w.r2_pa_s_m3))
            .sum();
        let map = tree.inflow.mean_m3_s() / conductance;
        assert!((map - mmhg_to_pa(d.map_mmhg)).abs() < 1e-6 * map, "{map} {resistance}");
    }
}
