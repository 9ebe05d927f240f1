//! The pulse gain at an answer: the model-form term's ln g given the multipliers
//! (`docs/posterior.md`, "Model-form uncertainty").
//!
//! The patient's cuff is the model's pulse scaled by g about the one-third-rule mean,
//! cuff(g) = MAP + g (cuff - MAP), with ln g ~ N(0, sd_g^2) and the device's error N(0, sd_c^2)
//! on SBP and DBP. Given the multipliers the gain's mode is the minimum in delta = ln g of
//!
//! ```text
//! f(delta) = 1/2 |MAP + e^delta p - reading|^2 / sd_c^2 + 1/2 (delta / sd_g)^2,
//! ```
//!
//! p = PP (2/3, -1/3) the model's cuff about its mean. It is solved as it stands, not at
//! delta = 0 to first order: the first-order mean is 1 - 1 / g rather than ln g (-0.40 for a
//! model that makes 1.4 times the patient's pulse, whose gain is 0.71), and the central SBP it
//! corrects by (1 + delta) was 0.60 of the model's pulse above the mean where 0.71 is right.

use hemopinn_models::clinic::one_third_rule_map_mmhg;

/// Gauss-Newton steps at most; each halves the error at worst, and the minimum is reached to
/// rounding in under ten from delta = 0 for any gain within 5 prior SDs.
const MAX_STEPS: usize = 60;

/// The gain's mode delta = ln g_hat (module docs) for the model's cuff `model` (SBP, DBP)
/// against `reading`, with device SD `cuff_sd_mmhg` and gain SD `gain_log_sd` (0: no term, 0).
pub fn gain_mode(model: (f64, f64), reading: (f64, f64), cuff_sd_mmhg: f64, gain_log_sd: f64) -> f64 {
    if gain_log_sd <= 0.0 {
        return 0.0;
    }
    let map = one_third_rule_map_mmhg(model.0, model.1);
    let p = [model.0 - map, model.1 - map];
    let (v, g2) = (cuff_sd_mmhg.powi(2), gain_log_sd.powi(2));
    let pp = p[0] * p[0] + p[1] * p[1];
    let mut delta = 0.0_f64;
    for _ in 0..MAX_STEPS {
        let e = delta.exp();
        let r = [map + e * p[0] - reading.0, map + e * p[1] - reading.1];
        let gradient = e * (p[0] * r[0] + p[1] * r[1]) / v + delta / g2;
        // Gauss-Newton's curvature: always positive, so every step descends.
        let curvature = e * e * pp / v + 1.0 / g2;
        let step = gradient / curvature;
        delta -= step;
        if step.abs() < 1e-13 {
            break;
        }
    }
    delta
}

#[cfg(test)]
mod tests {
    use super::{gain_mode, one_third_rule_map_mmhg};

    /// The (SBP, DBP) pair `p` with its pulse scaled by `g` about its one-third-rule mean.
    fn about_mean(p: (f64, f64), g: f64) -> (f64, f64) {
        let map = one_third_rule_map_mmhg(p.0, p.1);
        (map + g * (p.0 - map), map + g * (p.1 - map))
    }

    #[test]
    fn a_reading_the_gain_meets_gives_that_gain_less_the_priors_pull() {
        let model = (150.0, 80.0);
        // The model makes 1.4 times the reading's pulse: the gain is 1 / 1.4 (ln g -0.336),
        // and the prior (sd 0.44 against a device error of 5 mmHg on a 50 mmHg pulse) pulls it
        // less than 10% of that toward 0 (-0.309); the first-order estimate would give
        // 1 - 1.4 = -0.40.
        let reading = about_mean(model, 1.0 / 1.4);
        let d = gain_mode(model, reading, 5.0, 0.44);
        assert!((d - (1.0_f64 / 1.4).ln()).abs() < 0.1 * 1.4_f64.ln(), "{d}");
        assert!(d > (1.0_f64 / 1.4).ln(), "the prior pulls toward 0: {d}");
        // Its optimality: the derivative of the cost vanishes.
        let f = |d: f64| {
            let c = about_mean(model, d.exp());
            0.5 * ((c.0 - reading.0).powi(2) + (c.1 - reading.1).powi(2)) / 25.0 + 0.5 * (d / 0.44).powi(2)
        };
        let h = 1e-6;
        assert!(((f(d + h) - f(d - h)) / (2.0 * h)).abs() < 1e-7);
        // A reading the model meets: no gain; no term: no gain.
        assert!(gain_mode(model, model, 5.0, 0.44).abs() < 1e-15);
        assert_eq!(gain_mode(model, reading, 5.0, 0.0), 0.0);
    }

    #[test]
    fn a_shift_of_the_mean_alone_moves_the_gain_little() {
        // A reading 6 mmHg higher in both numbers: the pulse is the model's, and the mean's
        // residual leaks into the gain only through p . (1, 1) = PP / 3: 6 mmHg on a 50 mmHg
        // pulse, 0.072 in ln g by least squares, 0.064 with the prior's pull.
        let d = gain_mode((130.0, 80.0), (136.0, 86.0), 5.0, 0.44);
        assert!(d > 0.06 && d < 0.072, "{d}");
    }
}
