//! Tests of the posterior: the prior's errors, the identifiability of the default patient,
//! the classical posterior mode against its own optimality condition, and the intervals.

use hemopinn_models::patient::Patient;

use super::*;
use crate::case::Case;
use crate::classical::{DEFAULT_CLINICAL_MAX_ITERS, classical_inverse};
use crate::lambdas::Lambdas;
use crate::mode::Mode;

fn problem(mode: Mode) -> Case {
    Case::for_patient(&Patient::default_patient(), mode, Prior::default())
        .unwrap()
        .0
}

/// The forward solver's sensitivity of `p`'s tree at the prior's multipliers.
fn at_prior(p: &Case) -> Sensitivity {
    let prior = Lambdas {
        u: 1.0,
        rt: 1.0,
        ct: 1.0,
    };
    sensitivity(&p.tree, prior, None).unwrap()
}

#[test]
fn a_prior_without_spread_is_refused_by_name() {
    for (prior, name) in [
        (
            Prior {
                log_sd_rt: 0.0,
                ..Prior::default()
            },
            "log_sd_rt",
        ),
        (
            Prior {
                cuff_sd_mmhg: f64::NAN,
                ..Prior::default()
            },
            "cuff_sd_mmhg",
        ),
        (
            Prior {
                amplification_log_sd: -0.1,
                ..Prior::default()
            },
            "amplification_log_sd",
        ),
    ] {
        let e = prior.validate().unwrap_err().to_string();
        assert!(e.contains(name), "{e}");
    }
    assert!(Prior::default().validate().is_ok());
    // The model-form terms may be 0 (none); the other SDs may not.
    let none = Prior {
        pulse_log_sd: 0.0,
        amplification_log_sd: 0.0,
        ..Prior::default()
    };
    assert_eq!(none.first_invalid(), None);
}

#[test]
fn the_cuff_cannot_tell_low_flow_and_high_resistance_from_the_prior() {
    let p = problem(Mode::Clinical);
    let s = at_prior(&p);
    // More flow or more resistance raise every pressure; more compliance lowers the SBP.
    let j = s.jacobian;
    assert!(
        j[0][0] > 0.0 && j[1][0] > 0.0 && j[0][1] > 0.0 && j[1][1] > 0.0 && j[0][2] < 0.0,
        "{j:?}"
    );
    // d ln CO / d ln lambda_u = 1 (CO is proportional to the inflow; the central difference
    // of exp gives sinh(h) / h = 1 + 1.7e-5) and CO does not depend on the outlets.
    let co = s.values[3];
    assert!(
        (j[3][0] / co - 1.0).abs() < 1e-4 && j[3][1].abs() < 1e-6 * co,
        "{:?}",
        j[3]
    );
    let id = Identifiability::of(&s, &Prior::default(), true);
    let [big, small] = id.singular_values_mmhg;
    assert!(big > small && small > 1.0, "{big} {small}");
    // The unidentified direction: more flow with less resistance (MAP ~ CO x R) ...
    let d = id.unidentified;
    assert!(d[0] > 0.3 && d[1] < -0.3, "{d:?}");
    // ... and it leaves the cuff unchanged to first order.
    for row in &j[..2] {
        let change: f64 = row.iter().zip(d).map(|(a, b)| a * b).sum();
        assert!(change.abs() < 1e-9 * big, "{change}");
    }
}

#[test]
fn the_classical_clinical_answer_is_the_posterior_mode_with_intervals_around_it() {
    let p = problem(Mode::Clinical);
    let c = classical_inverse(&p, DEFAULT_CLINICAL_MAX_ITERS).unwrap();
    assert!(c.converged, "{} solves", c.forward_solves);
    let l = c.clinical.lambdas;
    let s = sensitivity(&p.tree, l, None).unwrap();
    // Gradient of the negative log posterior at the answer, per unit ln lambda (units of
    // squared SDs): J_c^T S^-1 r + theta / sd_theta^2, with the cuff's covariance S = sd^2 I +
    // sd_g^2 PP^2 d d^T (the model-form term, d = (2/3, -1/3), PP the reading's).
    let prior = p.prior;
    assert!(
        prior.pulse_log_sd > 0.0,
        "the default posterior has the model-form term"
    );
    let theta = [l.u.ln(), l.rt.ln(), l.ct.ln()];
    let (sbp, dbp) = p.cuff_mmhg;
    let r = nalgebra::Vector2::new(s.values[0] - sbp, s.values[1] - dbp);
    let d = nalgebra::Vector2::new(2.0 / 3.0, -1.0 / 3.0) * (sbp - dbp);
    let cov =
        nalgebra::Matrix2::identity() * prior.cuff_sd_mmhg.powi(2) + d * d.transpose() * prior.pulse_log_sd.powi(2);
    let inv = cov.try_inverse().unwrap();
    let jc = nalgebra::Matrix2x3::from_fn(|i, k| s.jacobian[i][k]);
    // The prior: ln lambda_u, ln lambda_RT + ln lambda_u (the resistance follows the flow)
    // and ln lambda_CT independent, each with its SD.
    assert!(prior.resistance_follows_flow);
    let a = nalgebra::Matrix3::new(1.0, 0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 1.0);
    let w = nalgebra::Matrix3::from_diagonal(&nalgebra::Vector3::from_fn(|k, _| prior.log_sds()[k].powi(-2)));
    let precision = a.transpose() * w * a;
    assert!((precision - prior.precision()).amax() < 1e-9 * precision.amax());
    let gradient = jc.transpose() * inv * r + precision * nalgebra::Vector3::from(theta);
    let hessian = jc.transpose() * inv * jc + precision;
    // The Gauss-Newton step left to the mode, in ln lambda: under 0.1% per multiplier.
    let step = hessian.lu().solve(&gradient).unwrap();
    assert!(
        step.amax() < 1e-3,
        "step {step:?} from {l:?} (gradient {gradient:?}, converged {}, {} solves)",
        c.converged,
        c.forward_solves
    );
    // The prior keeps the answer near its centre: no multiplier runs to a bound.
    for v in [l.u, l.rt, l.ct] {
        assert!((0.6..1.7).contains(&v), "{l:?}");
    }
    let u = c.uncertainty.unwrap();
    for i in [u.co_l_min, u.central_sbp_mmhg, u.lambda_u, u.lambda_rt, u.lambda_ct] {
        assert!(i.low < i.estimate && i.estimate < i.high, "{i:?}");
    }
    assert!(u.co_l_min.covers(c.clinical.co_l_min));
    // The posterior of each multiplier is narrower than its prior (the cuff says something)
    // but not a point (two numbers cannot fix three unknowns).
    // (The prior's own SD of ln lambda_RT is sqrt(sd_u^2 + sd_RT^2): it follows the flow.)
    let [su, srt, sct] = prior.log_sds();
    let marginal = [su, su.hypot(srt), sct];
    for (k, i) in [u.lambda_u, u.lambda_rt, u.lambda_ct].iter().enumerate() {
        let half = (i.high / i.low).ln() / (2.0 * Z90);
        assert!(half < marginal[k] && half > 0.02, "multiplier {k}: posterior SD {half}");
    }
}

#[test]
fn validation_mode_intervals_follow_the_cuff_error_alone() {
    let p = problem(Mode::Validation);
    let c = classical_inverse(&p, 60).unwrap();
    let u = c.uncertainty.unwrap();
    assert_eq!((u.lambda_rt.low, u.lambda_rt.high), (1.0, 1.0));
    // Flat prior on lambda_u: SD of ln lambda_u = sd_cuff / |J_u| (J_u the cuff column).
    let s = sensitivity(&p.tree, c.clinical.lambdas, None).unwrap();
    let norm = s.jacobian[0][0].hypot(s.jacobian[1][0]);
    let expected = p.prior.cuff_sd_mmhg / norm;
    let half = (u.lambda_u.high / u.lambda_u.low).ln() / (2.0 * Z90);
    assert!((half / expected - 1.0).abs() < 1e-9, "{half} vs {expected}");
    // A wider cuff error widens every interval.
    let mut wide = p.prior;
    wide.cuff_sd_mmhg *= 2.0;
    let w = uncertainty(&s, &wide, false, (s.values[0], s.values[1])).unwrap();
    assert!(w.co_l_min.high - w.co_l_min.low > 1.9 * (u.co_l_min.high - u.co_l_min.low));
}

#[test]
fn a_radial_beat_identifies_what_the_cuff_leaves_to_the_prior() {
    use hemopinn_models::patient::waveform::RadialWaveform;
    // The truth: the default patient's tree at multipliers along the cuff's unidentified
    // direction (more flow, less resistance, more compliance), solved forward; the reading is
    // its cuff, the recording its radial site over 3 beats at 128 Hz from 0.3 s into a cycle.
    let p = problem(Mode::Clinical);
    let truth = Lambdas {
        u: 1.08,
        rt: 0.92,
        ct: 1.3,
    };
    let (m, radial) = crate::posterior::solve_with_radial(&p.tree, truth, crate::solver_settings::settings()).unwrap();
    let cuff = m.cuff.unwrap();
    let period = 60.0 / m.hr_bpm;
    let n = radial.len();
    let at = |t: f64| {
        let x = (t / period).rem_euclid(1.0) * n as f64;
        let i = (x.floor() as usize).min(n - 1);
        let w = x - i as f64;
        (1.0 - w) * radial[i] + w * radial[(i + 1) % n]
    };
    let time_s: Vec<f64> = (0..(3.0 * period * 128.0) as usize).map(|k| k as f64 / 128.0).collect();
    let pressure_mmhg = time_s.iter().map(|t| at(t + 0.3)).collect();
    let measured = Patient {
        cuff_sbp_mmhg: cuff.sbp_mmhg,
        cuff_dbp_mmhg: cuff.dbp_mmhg,
        radial_waveform: Some(RadialWaveform::from_samples(time_s, pressure_mmhg)),
        ..Patient::default_patient()
    };
    // The recording is the model's own and noise-free: stated as precise (0.25 mmHg), it
    // must pull the answer to the truth, against the prior, along the direction the cuff
    // leaves free.
    let fit = |patient: &Patient, radial_sd_mmhg: f64| {
        let prior = Prior {
            radial_sd_mmhg,
            ..Prior::default()
        };
        let (q, _) = Case::for_patient(patient, Mode::Clinical, prior).unwrap();
        (classical_inverse(&q, DEFAULT_CLINICAL_MAX_ITERS).unwrap(), q)
    };
    let (with, q) = fit(&measured, 0.25);
    let (without, _) = fit(
        &Patient {
            radial_waveform: None,
            ..measured.clone()
        },
        0.25,
    );
    // Distance from the truth in ln lambda.
    let miss = |l: Lambdas| {
        ((l.u / truth.u).ln().powi(2) + (l.rt / truth.rt).ln().powi(2) + (l.ct / truth.ct).ln().powi(2)).sqrt()
    };
    let (lw, lc) = (with.clinical.lambdas, without.clinical.lambdas);
    // Measured: 0.017 with the beat, 0.281 with the cuff alone (CO 0.3% against 9% off).
    assert!(
        miss(lw) < 0.15 * miss(lc),
        "with the beat {lw:?} ({:.3}), cuff only {lc:?} ({:.3}), truth {truth:?}",
        miss(lw),
        miss(lc)
    );
    // The beat is fitted (the same model made it: only the prior's pull is left).
    let r = with.clinical.radial.unwrap();
    assert!(r.rms_mmhg < 0.5, "radial misfit {} mmHg", r.rms_mmhg);
    assert!(without.clinical.radial.is_none());
    // A third direction is identified, and every interval narrows.
    let (iw, ic) = (with.identifiability.unwrap(), without.identifiability.unwrap());
    assert_eq!((iw.data_singular_values.len(), ic.data_singular_values.len()), (3, 2));
    assert!(
        iw.data_singular_values[2] > 1.0 / q.prior.log_sd_ct,
        "{:?}",
        iw.data_singular_values
    );
    let (uw, uc) = (with.uncertainty.unwrap(), without.uncertainty.unwrap());
    let ratio = |i: &Interval| i.high / i.low;
    for (a, b) in [
        (&uw.co_l_min, &uc.co_l_min),
        (&uw.lambda_rt, &uc.lambda_rt),
        (&uw.lambda_ct, &uc.lambda_ct),
    ] {
        assert!(ratio(a) < ratio(b), "{a:?} against {b:?}");
    }
}

#[test]
fn the_model_form_term_whitens_the_cuff_by_its_covariance_and_leaves_it_alone_at_zero() {
    use crate::posterior::{Rows, cuff_whitening};
    let reading = (128.0, 80.0);
    let j = [[3.0, 1.0, -2.0], [1.5, 2.0, 0.5]];
    let none = Prior {
        pulse_log_sd: 0.0,
        ..Prior::default()
    };
    let plain = Rows::cuff(&none, (131.0, 78.0), j, reading);
    assert!((plain.residuals[0] - 0.6).abs() < 1e-15 && (plain.residuals[1] + 0.4).abs() < 1e-15);
    // W S W^T = I: the whitening undoes the covariance sd^2 I + sd_g^2 PP^2 d d^T.
    let p = Prior::default();
    let w = nalgebra::Matrix2::from_fn(|i, k| cuff_whitening(&p, 48.0)[i][k]);
    let d = nalgebra::Vector2::new(32.0, -16.0);
    let cov = nalgebra::Matrix2::identity() * 25.0 + d * d.transpose() * p.pulse_log_sd.powi(2);
    let identity = w * cov * w.transpose();
    assert!((identity - nalgebra::Matrix2::identity()).amax() < 1e-12, "{identity}");
    // A misfit along the pulse (the model makes 10% more pulse) costs far less than one of the
    // same size in the mean, which no pulse gain explains.
    let pulse = Rows::cuff(&p, (128.0 + 3.2, 80.0 - 1.6), j, reading).cost();
    let mean = Rows::cuff(&p, (128.0 + 3.2, 80.0 + 3.2), j, reading).cost();
    assert!(pulse < 0.2 * mean, "{pulse} {mean}");
}

#[test]
fn the_cuff_misfit_in_sds_is_the_whitened_length_and_allows_more_along_a_wide_pulse() {
    use crate::posterior::cuff_misfit_sds;
    let reading = (128.0, 80.0);
    let none = Prior {
        pulse_log_sd: 0.0,
        ..Prior::default()
    };
    // No model-form term: the Euclidean length in device SDs (5 mmHg), 3-4-5.
    assert!((cuff_misfit_sds(&none, (143.0, 100.0), reading) - 5.0).abs() < 1e-12);
    let p = Prior::default();
    // Along the pulse (a 20% gain at PP 48: +6.4/-3.2 mmHg) the term explains most of it;
    // across it (+3.2/+6.4, orthogonal to the pulse direction) it explains none.
    let pulse = cuff_misfit_sds(&p, (134.4, 76.8), reading);
    let across = cuff_misfit_sds(&p, (131.2, 86.4), reading);
    assert!(pulse < 0.5 * cuff_misfit_sds(&none, (134.4, 76.8), reading), "{pulse}");
    assert!(
        (across - cuff_misfit_sds(&none, (131.2, 86.4), reading)).abs() < 1e-12,
        "{across}"
    );
    // The same relative gain at a wider pulse costs about the same (the term scales with PP;
    // the device's part does not): 0.45 SDs at PP 100 against 0.43 at PP 48.
    let wide = (160.0, 60.0);
    let gained = cuff_misfit_sds(&p, (160.0 + 0.2 * 100.0 * 2.0 / 3.0, 60.0 - 0.2 * 100.0 / 3.0), wide);
    assert!((gained - pulse).abs() < 0.05 && gained > pulse, "{gained} {pulse}");
}

#[test]
fn the_model_form_term_widens_co_and_corrects_central_sbp_along_the_pulse_gain() {
    let p = problem(Mode::Clinical);
    let s = at_prior(&p);
    let reading = (s.values[0], s.values[1]);
    let none = Prior {
        pulse_log_sd: 0.0,
        ..Prior::default()
    };
    let without = uncertainty(&s, &none, true, reading).unwrap();
    let with = uncertainty(&s, &Prior::default(), true, reading).unwrap();
    let width = |i: &crate::posterior::Interval| (i.high / i.low).ln();
    assert!(width(&with.co_l_min) > 1.3 * width(&without.co_l_min));
    assert!(without.pulse_gain.is_none() && without.central_sbp_model_form_mmhg == 0.0);
    // A reading the model meets exactly: the gain is 1 and cSBP is the model's.
    let g = with.pulse_gain.unwrap();
    assert!((g.estimate - 1.0).abs() < 1e-12 && g.low < 1.0 && g.high > 1.0, "{g:?}");
    assert!((with.central_sbp_mmhg.estimate - s.values[2]).abs() < 1e-9);
    // A reading with 20% less pulse about the same mean, at the same multipliers: the gain
    // takes most of it (the rest is left to the cuff's error), and central SBP comes down
    // with it.
    let map = s.values[1] + (s.values[0] - s.values[1]) / 3.0;
    let smaller = (map + 0.8 * (s.values[0] - map), map + 0.8 * (s.values[1] - map));
    let moved = uncertainty(&s, &Prior::default(), true, smaller).unwrap();
    let g = moved.pulse_gain.unwrap().estimate;
    assert!(g < 0.84 && g > 0.8, "{g}");
    // Central SBP is the model's pulse above the mean scaled by the gain itself (not by
    // 1 + ln g, which would take 0.78 of it).
    let expected = map + g * (s.values[2] - map);
    assert!(
        (moved.central_sbp_mmhg.estimate - expected).abs() < 1e-9 * s.values[2],
        "{moved:?}"
    );
    // The PINN's interval re-centred on its own central SBP keeps the gain's part.
    let pinn = moved.clone().with_central_sbp(s.values[2] + 1.0);
    assert!((pinn.central_sbp_mmhg.estimate - moved.central_sbp_mmhg.estimate - 1.0).abs() < 1e-9);
}

#[test]
fn the_amplification_term_widens_central_sbp_alone_in_quadrature() {
    let p = problem(Mode::Clinical);
    let s = at_prior(&p);
    // A reading with 20% less pulse than the model's: the gain is about 0.82.
    let map = s.values[1] + (s.values[0] - s.values[1]) / 3.0;
    let reading = (map + 0.8 * (s.values[0] - map), map + 0.8 * (s.values[1] - map));
    let none = Prior {
        amplification_log_sd: 0.0,
        ..Prior::default()
    };
    let without = uncertainty(&s, &none, true, reading).unwrap();
    let with = uncertainty(&s, &Prior::default(), true, reading).unwrap();
    // Nothing but the central SBP's width moves: the cuff does not see the term.
    assert_eq!(with.co_l_min, without.co_l_min);
    assert_eq!(with.lambda_ct, without.lambda_ct);
    assert_eq!(with.pulse_gain, without.pulse_gain);
    assert_eq!(with.central_sbp_mmhg.estimate, without.central_sbp_mmhg.estimate);
    // Its variance adds (sd_a g (cSBP - MAP))^2 to the half-width's square over Z90.
    let half = |i: &crate::posterior::Interval| (i.high - i.low) / (2.0 * Z90);
    let g = with.pulse_gain.unwrap().estimate;
    let added = Prior::default().amplification_log_sd * g * (s.values[2] - map);
    let expected = half(&without.central_sbp_mmhg).hypot(added);
    assert!((half(&with.central_sbp_mmhg) - expected).abs() < 1e-9, "{with:?}");
    assert!(added > 1.0, "{added}");
    // Validation mode (R and C known) has no model-form term.
    let v = uncertainty(&s, &Prior::default(), false, reading).unwrap();
    let v0 = uncertainty(&s, &none, false, reading).unwrap();
    assert_eq!(v, v0);
    // A negative or non-finite SD is refused by name.
    for bad in [-0.1, f64::INFINITY] {
        let e = Prior {
            amplification_log_sd: bad,
            ..Prior::default()
        }
        .validate()
        .unwrap_err()
        .to_string();
        assert!(e.contains("amplification_log_sd"), "{e}");
    }
}
