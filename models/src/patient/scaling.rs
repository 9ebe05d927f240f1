//! Patient-specific scaling of the reference tree.
//!
//! From the reference (Reymond 2009) network, built for a young adult, to a patient:
//! - lengths x height / 1.75 m (the reference height);
//! - diameters of the aorta by region (Hickson 2010) and of the common carotids (Hansen 1995)
//!   x D(age) / D(25); other vessels keep their diameters (no relation in our data). The data
//!   are for men; women get the same relations (documented limitation);
//! - aortic segments' PWV x an age factor of proximal stiffening
//!   ([`super::population::aortic_stiffening_factor`]), then every PWV x one global
//!   multiplier chosen so that the full tree's carotid-to-femoral PWV equals the measured
//!   cfPWV;
//! - terminal resistances x (MAP / CO)_prior / (MAP / CO)_reference, with MAP from the cuff
//!   (one-third rule) and the prior CO = HR x SV_prior(age), SV_prior = Poppe 2015's median
//!   ([`super::population::poppe_sv_ml`]); the reference is the network with its own inflow (CO
//!   6.2 L/min) and its simulated cuff pressures. R1 follows the terminal vessel's
//!   characteristic impedance rho c / A; terminal compliances x McVeigh's age factor;
//!   the lumped outlets of a truncated tree follow their removed subtrees in the patient's full
//!   tree ([`Scaling::apply_truncated`]; R_T, R1 and a stiffening C fitted to its forward
//!   solution at each cut, [`InSitu`]);
//! - the period from HR (the inflow template, [`super::template`]).
//!
//! Optional cohort multipliers lambda_RT, lambda_CT act on top of the prior.

use super::in_situ::InSitu;
use super::population::{
    AorticRegion, aortic_stiffening_factor, hansen_carotid_diameter_mm, hickson_aortic_diameter_mm,
    mcveigh_compliance_factor, poppe_sv_ml,
};
use super::{Patient, Sex, template};
use crate::TreeError;
use crate::outlet_fit::{OutletCompliance, fit_outlet};
use crate::tree::{Tree, capped_resistances};
use crate::tube_law::TubeLaw;
use crate::units::M3_PER_ML;

/// Age of the reference network, years (a young adult; PWDB's baseline subject 1).
pub const REFERENCE_AGE: f64 = 25.0;
/// Height of the reference network, m.
pub const REFERENCE_HEIGHT_M: f64 = 1.75;
/// Heart rate of the reference inflow, beats/min (period 1 s).
pub const REFERENCE_HR_BPM: f64 = 60.0;
/// Stroke volume of the reference inflow, ml.
pub const REFERENCE_SV_ML: f64 = 103.28895;
/// Brachial (cuff site) SBP and DBP of the reference network with its own inflow, mmHg, from
/// the forward solver (`hemopinn simulate --tree reymond96`; checked by a test).
pub const REFERENCE_CUFF_MMHG: (f64, f64) = (157.61, 67.85);

pub use crate::tree::R1_CAP_FRACTION;

/// Revision of how a patient's tree is built from the reference trees. Results carry it (the
/// trainer's settings); one made by another revision is neither resumed nor mixed with this
/// one's. 0: before it was kept, a lumped outlet's R_T x the terminal resistance multiplier;
/// 1: R_T x the ratio of the removed subtree's DC input resistance in the scaled and the
/// unscaled full tree (the linear network at zero frequency, issue 20); 2: R_T = mean P / mean
/// Q at the cut in the nonlinear periodic solution of the patient's full tree
/// ([`Scaling::apply_truncated`], [`InSitu`]); 3: as 2, with the full tree's steeply
/// tapering vessels (the ophthalmic and basilar arteries) resolved in local time steps
/// ([`crate::solver::SolverConfig::max_taper_per_cell`]), which moves R_T by up to 0.05%; 4:
/// R1 and C of every lumped outlet fitted to the in-situ impedance of that solution at its cut
/// too, C stiffening with the capacitor pressure ([`crate::outlet_fit`], issue 20 item 2); 5:
/// each lumped outlet also carries the pressure at its cut that its three elements miss, a
/// [`crate::tree::WaveCorrection`] fitted to the same solution (where the reference tree's
/// outlet has one, as every built-in `reymond8` outlet does).
pub const SCALING_REVISION: u32 = 5;

/// What the scaling did, for reports.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Scaling {
    /// Length multiplier.
    pub length: f64,
    /// Diameter multipliers of the ascending aorta/arch, descending thoracic, abdominal aorta
    /// and common carotids.
    pub diameter: [f64; 4],
    /// Age factor on aortic PWV.
    pub aortic_stiffening: f64,
    /// Global PWV multiplier.
    pub stiffness: f64,
    /// Terminal resistance multiplier (prior x lambda_RT).
    pub resistance: f64,
    /// Terminal compliance multiplier (prior x lambda_CT).
    pub compliance: f64,
    /// Prior stroke volume, ml.
    pub sv_prior_ml: f64,
    /// Model cfPWV after scaling, m/s.
    pub cfpwv_m_s: f64,
}

/// Which diameter relation a vessel follows, by its name.
fn diameter_class(name: &str) -> Option<usize> {
    let n = name.to_lowercase();
    if n.contains("ascending aorta") || n.contains("aortic arch") {
        Some(0)
    } else if n.contains("thoracic aorta") {
        Some(1)
    } else if n.contains("abdominal aorta") {
        Some(2)
    } else if n.contains("common carotid") {
        Some(3)
    } else {
        None
    }
}

fn is_aortic(name: &str) -> bool {
    let n = name.to_lowercase();
    n.contains("aorta") || n.contains("aortic")
}

/// Carotid-to-femoral PWV of a tree with sites `carotid` and `femoral`: path length over the
/// sum of L_i / c_i (c at the reference pressure) along the path between the two sites.
pub fn cfpwv(tree: &Tree) -> Result<f64, TreeError> {
    let (a, b) = (tree.site("carotid")?, tree.site("femoral")?);
    let chain = |mut v: usize| {
        let mut c = vec![v];
        while let Some(&p) = tree.parents(v).first() {
            c.push(p);
            v = p;
        }
        c
    };
    let (ca, cb) = (chain(a.vessel), chain(b.vessel));
    let common = ca
        .iter()
        .position(|v| cb.contains(v))
        .expect("both chains reach the inlet");
    let junction = ca[common];
    let p_ref = tree.reference_pressure();
    let c = |v: usize| tree.section(v, 0.5 * tree.vessels[v].length_m).wave_speed(p_ref);
    let (mut length, mut time) = (0.0, 0.0);
    let mut add = |v: usize, fraction: f64| {
        let l = fraction * tree.vessels[v].length_m;
        length += l;
        time += l / c(v);
    };
    for (chain, site) in [(&ca, a), (&cb, b)] {
        for (k, &v) in chain.iter().enumerate() {
            if v == junction {
                break;
            }
            add(v, if k == 0 { site.xi } else { 1.0 });
        }
    }
    Ok(length / time)
}

impl Scaling {
    /// The multipliers for `patient`, computed on the full reference tree (which must have the
    /// `carotid` and `femoral` sites), with cohort multipliers lambda_RT, lambda_CT and the
    /// population prior stroke volume.
    pub fn for_patient(
        reference_full: &Tree,
        patient: &Patient,
        lambda_rt: f64,
        lambda_ct: f64,
    ) -> Result<Self, TreeError> {
        Self::for_patient_with_sv(
            reference_full,
            patient,
            poppe_sv_ml(patient.age_years),
            lambda_rt,
            lambda_ct,
        )
    }

    /// As [`Scaling::for_patient`] with the prior stroke volume given (ml).
    pub fn for_patient_with_sv(
        reference_full: &Tree,
        patient: &Patient,
        sv_prior_ml: f64,
        lambda_rt: f64,
        lambda_ct: f64,
    ) -> Result<Self, TreeError> {
        let d_rel = |f: &dyn Fn(f64) -> f64| f(patient.age_years) / f(REFERENCE_AGE);
        let diameter = [
            d_rel(&|a| hickson_aortic_diameter_mm(AorticRegion::Ascending, a)),
            d_rel(&|a| hickson_aortic_diameter_mm(AorticRegion::DescendingThoracic, a)),
            d_rel(&|a| hickson_aortic_diameter_mm(AorticRegion::Abdominal, a)),
            d_rel(&hansen_carotid_diameter_mm),
        ];
        let co_prior = patient.heart_rate_bpm * sv_prior_ml;
        let co_ref = REFERENCE_HR_BPM * REFERENCE_SV_ML;
        let (rs, rd) = REFERENCE_CUFF_MMHG;
        let map_ref = crate::clinic::one_third_rule_map_mmhg(rs, rd);
        let resistance = (patient.cuff_map_mmhg() / co_prior) / (map_ref / co_ref) * lambda_rt;
        let mut s = Self {
            length: patient.height_m / REFERENCE_HEIGHT_M,
            diameter,
            aortic_stiffening: aortic_stiffening_factor(patient.age_years),
            stiffness: 1.0,
            resistance,
            compliance: mcveigh_compliance_factor(patient.age_years) * lambda_ct,
            sv_prior_ml,
            cfpwv_m_s: 0.0,
        };
        // PWV enters the wave speed linearly, so one evaluation fixes the global multiplier.
        let trial = s.apply(reference_full)?;
        s.stiffness = patient.cfpwv_m_s / cfpwv(&trial)?;
        s.cfpwv_m_s = cfpwv(&s.apply(reference_full)?)?;
        Ok(s)
    }

    /// Applies the multipliers to a tree (the full reference or a truncation of it).
    pub fn apply(&self, tree: &Tree) -> Result<Tree, TreeError> {
        let mut spec = tree.to_spec();
        let mut factors = std::collections::HashMap::new();
        for v in &mut spec.vessels {
            let d = diameter_class(&v.name).map_or(1.0, |k| self.diameter[k]);
            let c = self.stiffness
                * if is_aortic(&v.name) {
                    self.aortic_stiffening
                } else {
                    1.0
                };
            v.length_m *= self.length;
            v.radius_proximal_m *= d;
            v.radius_distal_m *= d;
            if let Some(p) = v.pwv_m_s.as_mut() {
                *p *= c;
            }
            factors.insert(v.id, c / (d * d));
        }
        for w in &mut spec.windkessels {
            let rt = (w.r1_pa_s_m3 + w.r2_pa_s_m3) * self.resistance;
            // R1 tracks rho c / A of the vessel it terminates (capped as in the source data).
            (w.r1_pa_s_m3, w.r2_pa_s_m3) = capped_resistances(w.r1_pa_s_m3 * factors[&w.vessel], rt);
            w.c_m3_pa *= self.compliance;
        }
        Tree::from_spec(spec, tree.inflow.clone())
    }

    /// Applies the multipliers to `tree`, a truncation of `full`. A lumped outlet (a
    /// Windkessel with a `removed_root`) stands for a removed subtree of vessels and terminals,
    /// so it is fitted to what flows into that subtree in `in_situ`, the periodic solution of
    /// the scaled full network at the patient's inflow ([`InSitu::solve`]): R_T = the removed
    /// root's mean input resistance (the truncation's MAP is then the full tree's), R1 and C to
    /// the in-situ impedance, and C stiffening with the capacitor pressure where `tree`'s
    /// outlet does ([`crate::outlet_fit::fit_outlet`], as `crate::truncate` made the built-in
    /// outlets from the unscaled tree), and the pressure at the cut that those three elements
    /// miss where `tree`'s outlet has a wave ([`crate::outlet_correction::wave_for`]). Earlier revisions scaled the built-in R1 by rho c / A
    /// and C by the subtree's compliance ratio; measured on the 50-subject cohort, those rules
    /// left the stiff subjects' systolic pressure up to 37 mmHg low (BENCHMARKS.md). And
    /// [`Scaling::apply`] alone would scale the removed vessels' compliance as terminal
    /// compliance (the CO error of the classical inverse then correlated with cfPWV at r =
    /// 0.53) and put the patient's MAP 2-5 mmHg off the full tree's.
    pub fn apply_truncated(&self, tree: &Tree, full: &Tree, in_situ: &InSitu) -> Result<Tree, TreeError> {
        let mut out = self.apply(tree)?;
        if !has_lumped_outlets(tree) {
            return Ok(out);
        }
        let scaled = self.apply(full)?;
        for (w, w0) in out.windkessels.iter_mut().zip(&tree.windkessels) {
            let Some(root) = w0.removed_root else { continue };
            let item = || format!("lumped outlet '{}' (removed_root {root}) in {}", w0.name, full.id);
            let i = full.vessel_index(root).ok_or_else(|| TreeError::UnknownVessel {
                item: item(),
                vessel: root,
            })?;
            let rt = in_situ.resistance(i);
            if !(rt.is_finite() && rt > 0.0) {
                return Err(TreeError::Value {
                    item: item(),
                    field: "r_total",
                    value: rt,
                    expected: "the patient's full tree must carry a positive mean flow into the removed root",
                });
            }
            let compliance = match w0.stiffening {
                Some(_) => OutletCompliance::Stiffening,
                None => OutletCompliance::Constant,
            };
            let fit = fit_outlet(&scaled, i, in_situ.spectrum(i), in_situ.period_s(), compliance)?;
            (w.r1_pa_s_m3, w.r2_pa_s_m3) = capped_resistances(fit.r1, fit.r_total);
            w.c_m3_pa = fit.c;
            w.stiffening = fit.stiffening;
            // The wave is fitted to the outlet as just fitted (revision 5).
            if w0.wave.is_some() {
                w.wave = Some(crate::outlet_correction::wave_for(
                    w,
                    in_situ.spectrum(i),
                    in_situ.period_s(),
                    full.venous_pressure_pa,
                    in_situ.pulse_m3_s(),
                ));
            }
        }
        Ok(out)
    }
}

/// Whether `tree` has a lumped outlet (a Windkessel standing for a removed subtree).
fn has_lumped_outlets(tree: &Tree) -> bool {
    tree.windkessels.iter().any(|w| w.removed_root.is_some())
}

/// The patient's tree: `reference` (`reference_full` itself or a truncation of it) scaled
/// with multipliers computed on `reference_full` ([`Scaling::apply_truncated`]), with the
/// inflow template for the patient's heart rate and stroke volume `sv_ml` (the known SV if
/// given, else the prior). A truncation's lumped outlets take R_T from the forward solution of
/// the patient's full tree at that inflow ([`InSitu::solve`], cached per process).
pub fn patient_tree(
    reference_full: &Tree,
    reference: &Tree,
    patient: &Patient,
    lambda_rt: f64,
    lambda_ct: f64,
    sv_ml: Option<f64>,
) -> Result<(Tree, Scaling), TreeError> {
    let s = Scaling::for_patient(reference_full, patient, lambda_rt, lambda_ct)?;
    let sv = sv_ml.unwrap_or(s.sv_prior_ml) * M3_PER_ML;
    let inflow = template::inflow_template(&reference_full.inflow, patient.heart_rate_bpm, sv);
    let mut tree = if has_lumped_outlets(reference) {
        let mut full = s.apply(reference_full)?;
        full.inflow = inflow.clone();
        full.id = format!("{}@{}", reference_full.id, patient.id);
        let in_situ = InSitu::solve(&full, reference_full)?;
        s.apply_truncated(reference, reference_full, &in_situ)?
    } else {
        s.apply(reference)?
    };
    tree.inflow = inflow;
    tree.id = format!("{}@{}", reference.id, patient.id);
    Ok((tree, s))
}

/// [`patient_tree`] with the multipliers and stroke volume the patient file knows (its
/// `known` lambda_RT, lambda_CT and SV, or CO / HR; the prior where it has none): the tree
/// a cohort subject's truth was made on, or the forward model of a patient.
pub fn patient_tree_known(
    reference_full: &Tree,
    reference: &Tree,
    patient: &Patient,
) -> Result<(Tree, Scaling), TreeError> {
    let (lrt, lct) = patient.known_lambdas();
    patient_tree(reference_full, reference, patient, lrt, lct, patient.known_sv_ml())
}

/// A patient with the reference network's own characteristics (for tests): scaling it
/// reproduces the reference tree.
pub fn reference_patient(reference_full: &Tree) -> Patient {
    let (sbp, dbp) = REFERENCE_CUFF_MMHG;
    let mut p = Patient {
        schema_version: super::PATIENT_SCHEMA_VERSION,
        id: "reference".into(),
        age_years: REFERENCE_AGE,
        sex: Sex::Male,
        height_m: REFERENCE_HEIGHT_M,
        weight_kg: None,
        heart_rate_bpm: REFERENCE_HR_BPM,
        cfpwv_m_s: 0.0,
        cuff_sbp_mmhg: sbp,
        cuff_dbp_mmhg: dbp,
        radial_waveform: None,
        known: None,
    };
    p.cfpwv_m_s = cfpwv(reference_full).expect("reference tree has carotid and femoral sites");
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    fn full() -> Tree {
        Tree::named_or_file("reymond96").unwrap()
    }

    #[test]
    fn reference_patient_reproduces_reference_tree() {
        let t = full();
        let p = reference_patient(&t);
        let s = Scaling::for_patient_with_sv(&t, &p, REFERENCE_SV_ML, 1.0, 1.0).unwrap();
        assert!(
            (s.stiffness - 1.0).abs() < 1e-12 && (s.resistance - 1.0).abs() < 1e-12,
            "{s:?}"
        );
        let scaled = s.apply(&t).unwrap();
        for (a, b) in scaled.vessels.iter().zip(&t.vessels) {
            assert!(
                (a.length_m - b.length_m).abs() < 1e-15 && (a.radius_proximal_m - b.radius_proximal_m).abs() < 1e-15
            );
            assert_eq!(a.wall, b.wall);
        }
        for (a, b) in scaled.windkessels.iter().zip(&t.windkessels) {
            assert!((a.total_resistance() / b.total_resistance() - 1.0).abs() < 1e-12);
            assert!((a.c_m3_pa / b.c_m3_pa - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn doubling_stiffness_doubles_every_pwv() {
        let t = full();
        let p = reference_patient(&t);
        let mut s = Scaling::for_patient_with_sv(&t, &p, REFERENCE_SV_ML, 1.0, 1.0).unwrap();
        let p_ref = t.reference_pressure();
        let base = s.apply(&t).unwrap();
        s.stiffness *= 2.0;
        let stiff = s.apply(&t).unwrap();
        for v in 0..t.vessels.len() {
            let (c0, c1) = (
                base.section(v, 0.0).wave_speed(p_ref),
                stiff.section(v, 0.0).wave_speed(p_ref),
            );
            assert!((c1 / c0 - 2.0).abs() < 1e-12, "vessel {}", t.vessels[v].id);
            // Compliance goes as 1 / PWV^2.
            let (k0, k1) = (
                base.section(v, 0.0).compliance(p_ref),
                stiff.section(v, 0.0).compliance(p_ref),
            );
            assert!((k0 / k1 - 4.0).abs() < 1e-12);
        }
        assert!((cfpwv(&stiff).unwrap() / cfpwv(&base).unwrap() - 2.0).abs() < 1e-12);
    }

    #[test]
    fn scaled_tree_has_the_requested_cfpwv() {
        let t = full();
        for (age, pwv) in [(30.0, 6.0), (50.0, 8.5), (70.0, 12.0)] {
            let mut p = Patient::default_patient();
            p.age_years = age;
            p.cfpwv_m_s = pwv;
            let s = Scaling::for_patient(&t, &p, 1.0, 1.0).unwrap();
            let got = cfpwv(&s.apply(&t).unwrap()).unwrap();
            assert!((got / pwv - 1.0).abs() < 0.01, "age {age}: {got} vs {pwv}");
        }
    }

    #[test]
    fn lumped_outlet_naming_a_vessel_missing_from_the_full_tree_is_a_clear_error() {
        let (t96, t8) = (full(), Tree::named_or_file("reymond8").unwrap());
        let mut spec = t8.to_spec();
        spec.windkessels[0].removed_root = Some(9999);
        let bad = Tree::from_spec(spec, t8.inflow.clone()).unwrap();
        let e = patient_tree(&t96, &bad, &Patient::default_patient(), 1.0, 1.0, None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("removed_root") && e.contains("9999"), "{e}");
    }

    /// Total arterial compliance (vessels plus Windkessels) of a whole network.
    fn total_compliance(t: &Tree) -> f64 {
        let roots: Vec<usize> = (0..t.vessels.len())
            .filter(|&i| t.vessels.iter().all(|v| !v.daughters.contains(&i)))
            .collect();
        roots
            .iter()
            .map(|&r| t.subtree_compliance(r, t.reference_pressure()).total())
            .sum()
    }

    /// The lumped outlets' C is fitted to the patient's in-situ impedance (revision 4), which
    /// is a dynamic compliance, not the removed subtree's static one: measured (both at 100
    /// mmHg, stiffening included) +27%, +8% and -18% off the scaled full tree's for the three
    /// patients below, against +3% for the built-in tree (and a static C put the stiff
    /// subjects' SBP 27 mmHg low, BENCHMARKS.md). What must hold: it falls with the patient's
    /// stiffness as the full tree's does, and the lumped C of a stiff patient is not kept as
    /// young terminal C (Scaling::apply alone: +33%, the fault this scaling exists for).
    #[test]
    fn truncated_tree_follows_the_full_trees_compliance_under_scaling() {
        let (t96, t8) = (full(), Tree::named_or_file("reymond8").unwrap());
        let mismatch = |a: &Tree, b: &Tree| total_compliance(a) / total_compliance(b) - 1.0;
        let mut previous: Option<(f64, f64)> = None;
        for (age, pwv) in [(25.0, 5.5), (50.0, 8.0), (72.0, 15.5)] {
            let mut p = Patient::default_patient();
            p.age_years = age;
            p.cfpwv_m_s = pwv;
            let s = Scaling::for_patient(&t96, &p, 1.0, 1.0).unwrap();
            let scaled96 = s.apply(&t96).unwrap();
            let patient8 = patient_tree(&t96, &t8, &p, 1.0, 1.0, None).unwrap().0;
            let tracked = mismatch(&patient8, &scaled96);
            let plain = mismatch(&s.apply(&t8).unwrap(), &scaled96);
            let full_c = total_compliance(&scaled96);
            println!("age {age}, cfPWV {pwv}: compliance mismatch tracked {tracked:+.4}, as terminals {plain:+.4}");
            assert!(tracked.abs() < 0.35, "age {age}: {tracked}");
            if let Some((c_full, c_cut)) = previous {
                assert!(full_c < c_full && total_compliance(&patient8) < c_cut, "age {age}");
            }
            if pwv > 10.0 {
                assert!(
                    plain - tracked > 0.3,
                    "age {age}: {tracked} against {plain} as terminal C"
                );
            }
            previous = Some((full_c, total_compliance(&patient8)));
        }
    }
}
