//! Measurements as a clinic makes them on a simulated subject: the carotid-femoral pulse wave
//! velocity from the foot-to-foot transit time between the carotid and femoral pressure
//! traces over a path-length estimate (Van Bortel et al. 2012, J Hypertens 30:445, the expert
//! consensus on cfPWV), rather than from the model's own wave speeds.
//!
//! The foot of a pulse is found by the intersecting-tangent method (the time where the
//! tangent at the steepest point of the upstroke crosses the horizontal through the preceding
//! minimum), the method of the SphygmoCor device and of PWDB's own cfPWV.

use crate::Tree;
use crate::solver::Solution;

/// Mean arterial pressure of a cuff's (SBP, DBP) by the one-third rule, DBP + (SBP - DBP) / 3,
/// mmHg: the clinic's convention, and the one mean every part of the project takes from a
/// reading (the prior's resistance, the pulse gain, the tonometer's calibration).
pub fn one_third_rule_map_mmhg(sbp_mmhg: f64, dbp_mmhg: f64) -> f64 {
    dbp_mmhg + (sbp_mmhg - dbp_mmhg) / 3.0
}

/// The foot of the pulse in a periodic pressure trace sampled uniformly over `period_s`
/// (sample k at k T / n), s in [0, T); None for a trace without an upstroke.
pub fn foot_time_s(p: &[f64], period_s: f64) -> Option<f64> {
    let n = p.len();
    if n < 8 {
        return None;
    }
    let dt = period_s / n as f64;
    let at = |k: isize| p[k.rem_euclid(n as isize) as usize];
    // Steepest rise, by central differences.
    let (steep, slope) = (0..n as isize)
        .map(|k| (k, (at(k + 1) - at(k - 1)) / (2.0 * dt)))
        .max_by(|a, b| a.1.total_cmp(&b.1))?;
    if slope <= 0.0 {
        return None;
    }
    // The minimum of the half cycle before the steepest point.
    let (_, p_min) = (1..=n as isize / 2)
        .map(|back| (back, at(steep - back)))
        .min_by(|a, b| a.1.total_cmp(&b.1))?;
    let t = steep as f64 * dt - (at(steep) - p_min) / slope;
    Some(t.rem_euclid(period_s))
}

/// Distance along the network from the inlet to site `name` (through each vessel's first
/// parent), m.
pub fn path_from_inlet_m(tree: &Tree, name: &str) -> Result<f64, crate::TreeError> {
    let site = tree.site(name)?;
    let mut length = site.xi * tree.vessels[site.vessel].length_m;
    let mut v = site.vessel;
    while let Some(&p) = tree.parents(v).first() {
        length += tree.vessels[p].length_m;
        v = p;
    }
    Ok(length)
}

/// A cfPWV measured foot to foot.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Transit {
    /// Foot of the carotid pulse, s into the cycle.
    pub carotid_foot_s: f64,
    /// Foot of the femoral pulse, s into the cycle.
    pub femoral_foot_s: f64,
    /// The path-length estimate: inlet to femoral site minus inlet to carotid site, m (the
    /// distance the transit time is the difference of; a clinic estimates it as 0.8 x the
    /// direct carotid-femoral distance, Van Bortel 2012).
    pub path_m: f64,
    /// path / (femoral foot - carotid foot), m/s.
    pub cfpwv_m_s: f64,
}

/// The cfPWV of `solution` on `tree` (sites `carotid` and `femoral`), foot to foot; None when
/// a trace has no foot or the femoral foot does not follow the carotid one within half a
/// cycle.
pub fn foot_to_foot_cfpwv(tree: &Tree, solution: &Solution) -> Result<Option<Transit>, crate::TreeError> {
    let path_m = path_from_inlet_m(tree, "femoral")? - path_from_inlet_m(tree, "carotid")?;
    let foot = |name: &str| {
        solution
            .trace_labelled(name)
            .and_then(|t| foot_time_s(&t.p_pa, solution.period_s))
    };
    let (Some(carotid_foot_s), Some(femoral_foot_s)) = (foot("carotid"), foot("femoral")) else {
        return Ok(None);
    };
    let dt = (femoral_foot_s - carotid_foot_s).rem_euclid(solution.period_s);
    if !(dt > 0.0 && dt < 0.5 * solution.period_s && path_m > 0.0) {
        return Ok(None);
    }
    Ok(Some(Transit {
        carotid_foot_s,
        femoral_foot_s,
        path_m,
        cfpwv_m_s: path_m / dt,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A pulse with a linear upstroke from `t0` (at 80 to 120 over 50 ms), then a decay.
    fn pulse(n: usize, period: f64, t0: f64) -> Vec<f64> {
        (0..n)
            .map(|k| {
                let t = (k as f64 * period / n as f64 - t0).rem_euclid(period);
                if t < 0.05 {
                    80.0 + 800.0 * t
                } else {
                    80.0 + 40.0 * (-(t - 0.05) / 0.3).exp()
                }
            })
            .collect()
    }

    #[test]
    fn the_foot_of_a_ramp_is_where_it_leaves_the_minimum() {
        for t0 in [0.0, 0.137, 0.9] {
            let foot = foot_time_s(&pulse(1000, 1.0, t0), 1.0).unwrap();
            // The ramp's own foot is t0 (within a sample and the decay's residual above 80).
            let err = ((foot - t0 + 0.5).rem_euclid(1.0) - 0.5).abs();
            assert!(err < 3e-3, "t0 {t0}: foot {foot}");
        }
        assert_eq!(foot_time_s(&[1.0; 100], 1.0), None);
    }

    #[test]
    fn reymond96_transit_path_is_an_adults() {
        // The inlet to the femoral mid-point less the inlet to the carotid mid-point: 0.769 m
        // on the unscaled reymond96 (PWDB's subject 1: 0.738 m), a 1.75 m adult's aorta and
        // iliacs less the carotid's first half.
        let tree = Tree::named_or_file("reymond96").unwrap();
        let path = path_from_inlet_m(&tree, "femoral").unwrap() - path_from_inlet_m(&tree, "carotid").unwrap();
        assert!((0.6..0.9).contains(&path), "{path} m");
        assert!(path_from_inlet_m(&tree, "nowhere").is_err());
    }
}
