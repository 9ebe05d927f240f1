//! Population relations used by the patient scaling and the virtual cohort. Each function
//! names its literature source; the numbers are those of `models/data/population/` (their
//! upstream sources: `models/data/README.md`).

/// Linear interpolation in a table (clamped at the ends).
fn interp(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    if x <= xs[0] {
        return ys[0];
    }
    for i in 1..xs.len() {
        if x <= xs[i] {
            let w = (x - xs[i - 1]) / (xs[i] - xs[i - 1]);
            return ys[i - 1] + w * (ys[i] - ys[i - 1]);
        }
    }
    ys[ys.len() - 1]
}

/// Median stroke volume of European men by age, ml: Poppe et al. 2015 (Table A2a/A2b), as
/// coded in PWDB (`pwdb_literature_age_relations.csv`, row `sv_ml`): the mean of the upper and
/// lower reference lines, ((102.35 - 0.3856 age) + (42.94 - 0.1193 age)) / 2.
pub fn poppe_sv_ml(age: f64) -> f64 {
    ((102.35 - 0.3856 * age) + (42.94 - 0.1193 * age)) / 2.0
}

/// Spread (SD) of that stroke volume, ml (same row: the reference range / 3.29).
pub fn poppe_sv_sd_ml(age: f64) -> f64 {
    ((102.35 - 0.3856 * age) - (42.94 - 0.1193 * age)) / 3.29
}

/// Mean arterial pressure of men by age (mean, SD), mmHg: McEniery et al. 2005 (Table 1),
/// PWDB row `mbp_mmHg` (ages 15.5:10:85.5).
pub fn mceniery_map_mmhg(age: f64) -> (f64, f64) {
    let ages = [15.5, 25.5, 35.5, 45.5, 55.5, 65.5, 75.5, 85.5];
    let mean = [88.0, 89.0, 92.0, 95.0, 95.0, 94.0, 93.0, 92.0];
    let sd = [8.0, 8.0, 8.0, 7.0, 7.0, 7.0, 7.0, 8.0];
    (interp(&ages, &mean, age), interp(&ages, &sd, age))
}

/// Aortic region for the diameter relations.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AorticRegion {
    /// Ascending aorta and arch.
    Ascending,
    /// Descending thoracic aorta.
    DescendingThoracic,
    /// Abdominal aorta.
    Abdominal,
}

const HICKSON_AGES: [f64; 6] = [24.0, 34.0, 45.0, 57.0, 63.0, 73.0];

/// Aortic diameter by age, mm: Hickson et al. 2010 (Fig. 4, levels L1, L2, L4), digitised
/// values as coded in PWDB (rows `dia_asc_aorta_mm`, `dia_desc_thor_aorta_mm`,
/// `dia_abd_aorta_mm`): 10 + 25 x (pixel values) / scale.
pub fn hickson_aortic_diameter_mm(region: AorticRegion, age: f64) -> f64 {
    let (px, scale): ([f64; 6], f64) = match region {
        AorticRegion::Ascending => ([35.5, 38.5, 41.75, 42.0, 44.0, 44.5], 47.0),
        AorticRegion::DescendingThoracic => ([48.0, 53.5, 58.5, 58.0, 65.0, 64.5], 108.0),
        AorticRegion::Abdominal => ([29.5, 35.0, 38.0, 37.0, 42.5, 44.0], 108.0),
    };
    let d: Vec<f64> = px.iter().map(|p| 10.0 + 25.0 * p / scale).collect();
    interp(&HICKSON_AGES, &d, age)
}

/// Common carotid diameter by age, mm: Hansen et al. 1995 (Table 1, men), PWDB row
/// `dia_carotid_mm`.
pub fn hansen_carotid_diameter_mm(age: f64) -> f64 {
    interp(&[14.0, 25.0, 46.0, 60.0, 71.0], &[6.9, 7.7, 8.3, 8.2, 9.0], age)
}

/// Peripheral vascular compliance relative to age 25: McVeigh et al. 1999 (Fig. 2), PWDB row
/// `pvc_ml_per_mmHg` (mean = -0.001 age + 0.113, "used as scaling factor relative to age 25").
pub fn mcveigh_compliance_factor(age: f64) -> f64 {
    let c = |a: f64| -0.001 * a + 0.113;
    c(age) / c(25.0)
}

/// PWDB wave-speed law constants (Charlton et al. 2019, baseline subjects aged 25-75,
/// `pwdb_baseline_by_age_subjects1-6.csv`): E h / r0 = k1 exp(k2 r0) + k3(age).
const PWDB_AGES: [f64; 6] = [25.0, 35.0, 45.0, 55.0, 65.0, 75.0];
const PWDB_K3: [f64; 6] = [5.3849e5, 6.5575e5, 8.4655e5, 1.0683e6, 1.3343e6, 1.6648e6];
const PWDB_K1: f64 = 3e6;
const PWDB_K2_PER_CM: f64 = -13.5;

/// Age factor of proximal aortic stiffening relative to the peripheral arteries.
///
/// The paper uses regional data of Kimoto et al. 2003, which we do not have; as a documented
/// stand-in we take the age dependence of the PWDB wave-speed law (c ~ sqrt(E h / r0)): the
/// aorta (r0 ~ 1.2 cm, where the k3 term dominates) stiffens as sqrt(k3(age) / k3(25)), a
/// peripheral (radial or tibial sized) artery, r0 = 0.2 cm, less. The factor returned is the ratio of the two (1 at
/// age 25, 1.11 at 75); it multiplies the PWV of the aortic segments on top of the global
/// multiplier.
pub fn aortic_stiffening_factor(age: f64) -> f64 {
    let k3 = |a: f64| interp(&PWDB_AGES, &PWDB_K3, a);
    let eh = |a: f64, r_cm: f64| PWDB_K1 * (PWDB_K2_PER_CM * r_cm).exp() + k3(a);
    let ratio = |r_cm: f64| (eh(age, r_cm) / eh(25.0, r_cm)).sqrt();
    ratio(1.2) / ratio(0.2)
}

/// Reference values of cfPWV (median, 10th, 90th percentile, m/s) for a person with normal
/// blood pressure (120-129/80-84 mmHg) of this age: Reference Values for Arterial Stiffness'
/// Collaboration 2010, Table 5 (`cfPWV_reference_values_MattaceRaso2010_table5.csv`).
pub fn cfpwv_reference(age: f64) -> (f64, f64, f64) {
    let table = include_str!("../../data/population/cfPWV_reference_values_MattaceRaso2010_table5.csv");
    let category = match age {
        a if a < 30.0 => "<30",
        a if a < 40.0 => "30-39",
        a if a < 50.0 => "40-49",
        a if a < 60.0 => "50-59",
        a if a < 70.0 => "60-69",
        _ => ">=70",
    };
    for line in table.lines().skip(1) {
        // Fields: age_category, BP_category (may be quoted with commas), median, p10, p90.
        let cols: Vec<&str> = line.rsplitn(4, ',').collect();
        if line.starts_with(&format!("{category},normal(")) {
            let num = |s: &str| s.trim().parse::<f64>().expect("numeric table field");
            return (num(cols[2]), num(cols[1]), num(cols[0]));
        }
    }
    unreachable!("every age category has a 'normal' row")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relations_match_their_tables() {
        assert!(
            (poppe_sv_ml(25.0) - 66.33).abs() < 0.01,
            "PWDB subject 1 has SV 66.334 ml"
        );
        assert!(
            (hickson_aortic_diameter_mm(AorticRegion::Ascending, 24.0) - (10.0 + 25.0 * 35.5 / 47.0)).abs() < 1e-12
        );
        assert_eq!(hansen_carotid_diameter_mm(100.0), 9.0);
        assert!((mcveigh_compliance_factor(25.0) - 1.0).abs() < 1e-15);
        assert!((mcveigh_compliance_factor(75.0) - 0.038 / 0.088).abs() < 1e-12);
        assert!((aortic_stiffening_factor(25.0) - 1.0).abs() < 1e-12);
        let f75 = aortic_stiffening_factor(75.0);
        assert!((f75 - 1.107).abs() < 0.005, "{f75}");
        assert_eq!(cfpwv_reference(45.0), (7.4, 6.2, 9.0));
        assert_eq!(cfpwv_reference(25.0), (6.4, 5.7, 7.5));
        assert_eq!(cfpwv_reference(80.0), (11.1, 8.6, 15.5));
    }
}
