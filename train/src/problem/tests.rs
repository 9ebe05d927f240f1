//! Tests of the problem: gradient against finite differences, term sizes, determinism,
//! settings errors, the multiplier map.

use super::*;
use crate::network::Precision;

/// The smallest design the tests train on, at the reference precision (the tests compare to
/// f64 rounding).
fn small_settings() -> Settings {
    Settings {
        interior_points: 12,
        boundary_times: 8,
        cuff_times: 8,
        outlet_harmonics: 2,
        precision: Precision::F64,
        ..Settings::default()
    }
}

fn small(mode: Mode) -> Problem {
    Problem::for_patient(&Patient::default_patient(), mode, small_settings())
        .unwrap()
        .0
}

#[test]
fn gradient_matches_central_differences_in_every_mode() {
    for mode in [Mode::Forward, Mode::Validation, Mode::Clinical] {
        let p = small(mode);
        // Move off the initial point so that every term and parameter is active.
        let mut x = p.initial();
        for (i, v) in x.iter_mut().enumerate() {
            *v += 0.05 * ((i as f64) * 0.71).sin();
        }
        let e = p.evaluate(&x);
        let n = x.len();
        let h = 1e-4;
        let mut worst: f64 = 0.0;
        // Every 37th network parameter and every extra parameter (lambdas, outlet flows);
        // fourth-order central differences.
        let net = p.shape.parameters();
        for j in (0..net).step_by(37).chain(net..n) {
            let at = |d: f64| {
                let mut y = x.clone();
                y[j] += d;
                p.evaluate(&y).loss
            };
            let fd = (8.0 * (at(h) - at(-h)) - (at(2.0 * h) - at(-2.0 * h))) / (12.0 * h);
            let g = e.gradient[j];
            worst = worst.max((fd - g).abs() / g.abs().max(1e-4 * e.loss));
        }
        assert!(worst <= 1e-7, "{mode:?}: worst relative gradient error {worst:e}");
    }
}

#[test]
fn the_two_halves_add_up_to_the_one_pass_loss_and_gradient() {
    for (mode, interior) in [(Mode::Clinical, 12), (Mode::Validation, 200)] {
        let settings = Settings {
            interior_points: interior,
            ..small(mode).settings
        };
        let p = Problem::for_patient(&Patient::default_patient(), mode, settings)
            .unwrap()
            .0;
        let [first, rest] = &p.halves;
        // Every row once; the first half holds interior rows only, about half the batch
        // (all the interior when it is less than half).
        assert_eq!(first.inputs.len() + rest.inputs.len(), p.points());
        assert_eq!(first.n_interior + rest.n_interior, p.batch.n_interior);
        assert_eq!(first.inputs.len(), p.batch.n_interior.min(p.points() / 2));
        let mut x = p.initial();
        for (i, v) in x.iter_mut().enumerate() {
            *v += 0.05 * ((i as f64) * 0.37).cos();
        }
        let split = p.evaluate(&x);
        let whole = p.evaluate_rows(&p.batch, &x);
        assert!((split.loss - whole.loss).abs() <= 1e-12 * whole.loss, "{mode:?}: loss");
        for ((name, a), b) in split.terms.named().zip(whole.terms.into_array()) {
            assert!((a - b).abs() <= 1e-12 * b.abs(), "{mode:?}: {name} {a:e} against {b:e}");
        }
        let norm = whole.gradient.iter().map(|g| g * g).sum::<f64>().sqrt();
        let diff = split
            .gradient
            .iter()
            .zip(&whole.gradient)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(
            diff <= 1e-12 * norm,
            "{mode:?}: gradient differs by {diff:e} (norm {norm:e})"
        );
        // The same point gives the same bits again.
        assert_eq!(p.evaluate(&x).gradient, split.gradient);
    }
}

#[test]
fn terms_are_order_one_at_initialisation_and_present_per_mode() {
    let p = Problem::for_patient(&Patient::default_patient(), Mode::Validation, Settings::default())
        .unwrap()
        .0;
    let e = p.evaluate(&p.initial());
    for (name, v) in e.terms.named() {
        assert!((1e-2..=10.0).contains(&v), "{name} = {v:e} at initialisation");
    }
    // Forward mode has no cuff term; the lambdas start at the prior.
    let f = small(Mode::Forward);
    assert_eq!(f.evaluate(&f.initial()).terms.cuff, 0.0);
    let c = small(Mode::Clinical);
    let l = c.lambdas(&c.initial());
    assert!((l.u - 1.0).abs() < 1e-12 && (l.rt - 1.0).abs() < 1e-12 && (l.ct - 1.0).abs() < 1e-12);
    assert_eq!(c.parameters(), c.shape.parameters() + 3 + 5);
}

#[test]
fn same_seed_same_loss_and_different_seed_different_design() {
    let (a, b) = (small(Mode::Validation), small(Mode::Validation));
    let (ea, eb) = (a.evaluate(&a.initial()), b.evaluate(&b.initial()));
    assert_eq!(ea.loss.to_bits(), eb.loss.to_bits());
    assert_eq!(ea.gradient, eb.gradient);
    let settings = Settings { seed: 2, ..a.settings };
    let c = Problem::for_patient(&Patient::default_patient(), Mode::Validation, settings)
        .unwrap()
        .0;
    assert_ne!(c.evaluate(&c.initial()).loss, ea.loss);
}

#[test]
fn bad_settings_and_modes_are_named() {
    let s = Settings {
        interior_points: 0,
        ..Settings::default()
    };
    assert!(s.validate().unwrap_err().to_string().contains("interior_points"));
    let s = Settings {
        weights: Weights {
            cuff: f64::NAN,
            ..Weights::splat(1.0)
        },
        ..Settings::default()
    };
    assert!(s.validate().unwrap_err().to_string().contains("cuff"));
    // A record written before a revision was kept reads it as 0 and is refused, naming why.
    let predating = |field: &str| -> Settings {
        let mut old = serde_json::to_value(Settings::default()).unwrap();
        old.as_object_mut().unwrap().remove(field);
        serde_json::from_value(old).unwrap()
    };
    // The loss formulation.
    let old = predating("formulation");
    assert_eq!(old.formulation, 0);
    assert!(old.validate().unwrap_err().to_string().contains("formulation"));
    // The patient's tree construction (issue 20's R_T).
    let old = predating("scaling");
    assert_eq!(old.scaling, 0);
    assert!(
        old.validate()
            .unwrap_err()
            .to_string()
            .contains("construction of the patient's tree")
    );
    // The inverse methods' forward solves (the uniform grid before the revision was kept).
    let old = predating("solver");
    assert_eq!(old.solver, 0);
    assert!(
        old.validate()
            .unwrap_err()
            .to_string()
            .contains("forward-solver settings")
    );
    assert!(Settings::default().validate().is_ok());
    assert!(
        "sideways"
            .parse::<Mode>()
            .unwrap_err()
            .to_string()
            .contains("'sideways'")
    );
    assert_eq!("clinical".parse::<Mode>().unwrap(), Mode::Clinical);
}

#[test]
fn a_patient_without_known_windkessels_is_inverted_in_clinical_mode() {
    let mut p = Patient::default_patient();
    assert_eq!(Mode::default_for(&p), Mode::Clinical);
    // A known SV or CO alone (a forward run's inflow) does not make the Windkessels known.
    p.known = Some(hemopinn_models::patient::Known {
        sv_ml: Some(60.0),
        lambda_rt: Some(1.1),
        ..Default::default()
    });
    assert_eq!(Mode::default_for(&p), Mode::Clinical);
    p.known.as_mut().unwrap().lambda_ct = Some(0.9);
    assert_eq!(Mode::default_for(&p), Mode::Validation);
}

#[test]
fn bounded_lambda_round_trips() {
    for b in [LAMBDA_U_BOUNDS, LAMBDA_RT_BOUNDS, LAMBDA_CT_BOUNDS] {
        for l in [b.0 + 1e-3, 1.0, b.1 - 1e-3] {
            assert!((lambda_of(theta_for(l, b), b) - l).abs() < 1e-9);
        }
    }
}

#[test]
fn cuff_projection_is_the_least_squares_fit_of_the_reading() {
    let p = small(Mode::Validation);
    let mut x = p.initial();
    for (i, v) in x.iter_mut().enumerate() {
        *v += 0.05 * ((i as f64) * 0.71).sin();
    }
    let misfit = |x: &[f64]| {
        let c = p.clinical(x).cuff;
        let (sbp, dbp) = p.cuff_mmhg;
        (c.sbp_mmhg - sbp).powi(2) + (c.dbp_mmhg - dbp).powi(2)
    };
    let y = p.cuff_projection(&x, None).unwrap();
    // Only lambda_u moves.
    let moved: Vec<usize> = (0..x.len()).filter(|&i| x[i] != y[i]).collect();
    assert_eq!(moved, vec![p.physics_range().start]);
    assert!(misfit(&y) < misfit(&x), "{} !< {}", misfit(&y), misfit(&x));
    // A minimum over lambda_u: both neighbours fit worse, and projecting again stays put.
    let at = |lambda: f64| {
        let mut z = y.clone();
        z[p.physics_range().start] = theta_for(lambda, LAMBDA_U_BOUNDS);
        misfit(&z)
    };
    let l = p.lambdas(&y).u;
    assert!(at(0.999 * l) > misfit(&y) && at(1.001 * l) > misfit(&y));
    let again = p.lambdas(&p.cuff_projection(&y, None).unwrap()).u;
    assert!((again - l).abs() < 1e-9 * l, "{again} vs {l}");
    // With a given sensitivity J the step is lambda - (J . r) / (J . J) on the field's misfit.
    let c = p.clinical(&y).cuff;
    let (sbp, dbp) = p.cuff_mmhg;
    let j = (190.0, 60.0);
    let step = (j.0 * (c.sbp_mmhg - sbp) + j.1 * (c.dbp_mmhg - dbp)) / (j.0 * j.0 + j.1 * j.1);
    let gn = p.lambdas(&p.cuff_projection(&y, Some(j)).unwrap()).u;
    assert!((gn - (l - step)).abs() < 1e-9, "{gn} vs {}", l - step);
    // Forward mode has nothing to project.
    let f = small(Mode::Forward);
    assert!(f.cuff_projection(&f.initial(), None).is_none());
}

#[test]
fn vessel_balance_rows_are_the_mean_flow_changes_between_stations() {
    use crate::network::{Net, tensor, values};
    assert_eq!(
        [0.422, 0.235, 0.1, 0.02].map(design::stations_along),
        [4, 2, 0, 0],
        "stations: ceil(L / L0) - 1"
    );
    let reference = Settings {
        precision: Precision::F64,
        ..Settings::default()
    };
    let p = Problem::for_patient(&Patient::default_patient(), Mode::Validation, reference)
        .unwrap()
        .0;
    let nb = p.settings.boundary_times;
    let b = &p.batch;
    assert_eq!(b.stations.len(), 6, "4 in the brachial artery, 2 in the radial");
    assert_eq!(b.cuff_start, b.n_interior + b.n_boundary + 6 * nb);
    // A field with non-trivial mean-flow changes along every vessel.
    let x = parity::perturbed(&p.initial(), 0.05, 5);
    let np = p.shape.parameters();
    let net = Net::new(&p.shape, &x[..np], &p.device, p.settings.precision);
    let extra = tensor(x[np..].to_vec(), [p.extra_len, 1], &p.device, p.settings.precision);
    let rows = values(p.residuals(b, &net.forward(&b.inputs), Some(&extra)).mass.unwrap());
    // Expected, independently: the cycle mean of Q (512 times) at each vessel's ends and
    // stations, from the evaluated fields.
    let period = p.tree.inflow.period_s();
    let lu = p.lambdas(&x).u;
    let mut expected = vec![];
    for v in 0..p.tree.vessels.len() {
        let n = design::stations_along(p.tree.vessels[v].length_m);
        let means: Vec<f64> = (0..=n + 1)
            .map(|k| {
                let xi = k as f64 / (n + 1) as f64;
                let t: Vec<f64> = (0..512).map(|j| j as f64 * period / 512.0).collect();
                let f = p.fields(&x, &[v; 512], &[xi; 512], &t);
                f.iter().map(|f| f[3]).sum::<f64>() / 512.0
            })
            .collect();
        for w in means.windows(2) {
            expected.push((w[1] - w[0]) * (nb as f64).sqrt() / p.scales.vessel_mean_m3_s[v] / lu);
        }
    }
    assert_eq!(expected.len(), 8 + 6);
    let got = &rows[rows.len() - expected.len()..];
    let scale = expected.iter().fold(0.0f64, |a, e| a.max(e.abs()));
    assert!(scale > 1e-2, "the perturbed field has mean-flow changes ({scale:e})");
    // The rows take the mean over the 96 boundary times, the check over 512: equal up to
    // the aliasing of the field's harmonics above 95 (measured: 4e-10 of the largest row).
    for (g, e) in got.iter().zip(&expected) {
        assert!((g - e).abs() <= 1e-8 * scale, "balance row {g:e} against {e:e}");
    }
}

#[test]
fn adaptive_designs_gather_where_the_residual_is_large_and_repeat() {
    let settings = Settings {
        interior_points: 32,
        boundary_times: 8,
        cuff_times: 8,
        outlet_harmonics: 2,
        ..Settings::default()
    };
    let p = Problem::for_patient(&Patient::default_patient(), Mode::Validation, settings)
        .unwrap()
        .0;
    let mut x = p.initial();
    for (i, v) in x.iter_mut().enumerate() {
        *v += 0.05 * ((i as f64) * 0.71).sin();
    }
    let w = p.settings.weights.cuff;
    let mean = |q: &Problem| {
        let r = q.interior_residuals(&x);
        r.iter().sum::<f64>() / r.len() as f64
    };
    // Uniform designs of five draws scatter by ~2% (measured 0.83-0.86 here); half of the
    // adaptive draw follows the residual (measured 0.95).
    let uniform = p.variant(1, 1, w).unwrap();
    let m_uniform = (1..6).map(|d| mean(&p.variant(d, 1, w).unwrap())).fold(0.0, f64::max);
    let adaptive = p.adaptive_variant(1, &x, w).unwrap();
    let m_adaptive = mean(&adaptive);
    assert!(
        m_adaptive > 1.06 * m_uniform,
        "mean |residual| {m_adaptive:e} on the adaptive design, at most {m_uniform:e} on uniform ones"
    );
    // Every vessel keeps its number of points; the design is a function of (seed, draw, x).
    assert_eq!(adaptive.points(), uniform.points());
    let interior = &adaptive.batch.points.vessel[..adaptive.batch.n_interior];
    for v in 0..p.tree.vessels.len() {
        assert_eq!(interior.iter().filter(|&&u| u == v).count(), 32, "vessel {v}");
    }
    let again = p.adaptive_variant(1, &x, w).unwrap();
    assert_eq!(again.batch.points.xi, adaptive.batch.points.xi);
    assert_eq!(again.batch.points.t, adaptive.batch.points.t);
    let other = p.adaptive_variant(2, &x, w).unwrap();
    assert_ne!(other.batch.points.xi, adaptive.batch.points.xi);
}

#[test]
fn the_posterior_projection_solves_the_linearised_normal_equations() {
    use crate::posterior::Sensitivity;
    use hemopinn_models::metrics::PressureSummary;
    let p = small(Mode::Clinical);
    let x = p.initial();
    // A made-up sensitivity: the step must solve the Gauss-Newton normal equations for it.
    let jacobian = [[150.0, 60.0, -30.0], [90.0, 70.0, 20.0], [0.0; 3], [0.0; 3]];
    let s = Sensitivity {
        lambdas: p.lambdas(&x),
        values: [0.0; 4],
        jacobian,
        moved: [[[0.0; 4]; 2]; 3],
        radial: None,
    };
    let y = p.posterior_projection(&x, &(&s).into()).unwrap();
    let (before, after) = (p.lambdas(&x), p.lambdas(&y));
    let theta0 = [before.u.ln(), before.rt.ln(), before.ct.ln()];
    let theta = [after.u.ln(), after.rt.ln(), after.ct.ln()];
    let (vessel, xi) = p.cuff_site();
    let cuff = PressureSummary::of(&p.pressure_trace(&x, vessel, xi, 512));
    let prior = p.settings.prior;
    let sd = prior.cuff_sd_mmhg;
    let (sbp, dbp) = p.cuff_mmhg;
    let moved = |i: usize| (0..3).map(|k| jacobian[i][k] * (theta[k] - theta0[k])).sum::<f64>();
    // The cuff's covariance with the model-form term: sd^2 I + sd_g^2 PP^2 d d^T, d = (2/3,
    // -1/3), PP the reading's.
    let r = nalgebra::Vector2::new(cuff.sbp_mmhg + moved(0) - sbp, cuff.dbp_mmhg + moved(1) - dbp);
    let d = nalgebra::Vector2::new(2.0 / 3.0, -1.0 / 3.0) * (sbp - dbp);
    let cov = nalgebra::Matrix2::identity() * sd * sd + d * d.transpose() * prior.pulse_log_sd.powi(2);
    let weighted = cov.try_inverse().unwrap() * r;
    let pulled = prior.precision() * nalgebra::Vector3::from(theta);
    for k in 0..3 {
        let g = jacobian[0][k] * weighted[0] + jacobian[1][k] * weighted[1] + pulled[k];
        assert!(g.abs() < 1e-6, "normal equation {k}: {g}");
    }
    // Only the three multipliers move, and validation mode has no such step.
    let np = p.shape.parameters();
    assert_eq!(x[..np], y[..np]);
    assert!(small(Mode::Validation).posterior_projection(&x, &(&s).into()).is_none());
}

#[test]
fn the_posterior_projection_takes_the_radial_rows_of_the_forward_solvers_beat() {
    use crate::posterior::{RadialSensitivity, Sensitivity};
    use hemopinn_models::metrics::PressureSummary;
    use hemopinn_models::patient::beat::BEAT_POINTS;
    use hemopinn_models::patient::waveform::RadialWaveform;
    // A recording of a smooth pulse over two beats at 200 Hz.
    let base = Patient::default_patient();
    let t_beat = base.period_s();
    let time_s: Vec<f64> = (0..(2.0 * t_beat * 200.0) as usize).map(|k| k as f64 / 200.0).collect();
    let pressure_mmhg = time_s
        .iter()
        .map(|t| {
            let s = (std::f64::consts::PI * (t / t_beat - 0.2)).sin();
            82.0 + 40.0 * (-s * s / 0.03).exp()
        })
        .collect();
    let patient = Patient {
        radial_waveform: Some(RadialWaveform::from_samples(time_s, pressure_mmhg)),
        ..base
    };
    // Without the model-form term: the cuff rows are then plain (their whitening with it is
    // the projection test's above).
    let settings = Settings {
        prior: crate::posterior::Prior {
            pulse_log_sd: 0.0,
            ..crate::posterior::Prior::default()
        },
        ..small_settings()
    };
    let p = Problem::for_patient(&patient, Mode::Clinical, settings).unwrap().0;
    let beat = p.beat.clone().expect("clinical mode reads the patient's beat");
    assert!(
        Problem::for_patient(&patient, Mode::Validation, settings)
            .unwrap()
            .0
            .beat
            .is_none()
    );
    let x = p.initial();
    let jacobian = [[150.0, 60.0, -30.0], [90.0, 70.0, 20.0], [0.0; 3], [0.0; 3]];
    // A made-up radial Jacobian that sees the direction the cuff rows leave free.
    let radial_jacobian: Vec<[f64; 3]> = (0..BEAT_POINTS)
        .map(|k| {
            let ph = k as f64 / BEAT_POINTS as f64;
            [5.0 * ph.sin(), -4.0 * ph.cos(), 8.0 * (3.0 * ph).sin()]
        })
        .collect();
    // The forward solver's aligned beat at the sensitivity's point: the radial residuals' base.
    let model: Vec<f64> = (0..BEAT_POINTS).map(|k| 90.0 + (k as f64 * 0.7).sin()).collect();
    let s = Sensitivity {
        lambdas: p.lambdas(&x),
        values: [0.0; 4],
        jacobian,
        moved: [[[0.0; 4]; 2]; 3],
        radial: Some(RadialSensitivity {
            values: model.clone(),
            delay_s: 0.0,
            rms_mmhg: 0.0,
            jacobian: radial_jacobian.clone(),
            moved_rms_mmhg: [[0.0; 2]; 3],
        }),
    };
    let y = p.posterior_projection(&x, &(&s).into()).unwrap();
    let (before, after) = (p.lambdas(&x), p.lambdas(&y));
    let theta0 = [before.u.ln(), before.rt.ln(), before.ct.ln()];
    let theta = [after.u.ln(), after.rt.ln(), after.ct.ln()];
    let d: Vec<f64> = (0..3).map(|k| theta[k] - theta0[k]).collect();
    let (vessel, xi) = p.cuff_site();
    let cuff = PressureSummary::of(&p.pressure_trace(&x, vessel, xi, 512));
    let prior = p.settings.prior;
    let (sc, sb) = (prior.cuff_sd_mmhg, prior.radial_sd_mmhg);
    let lin = |j: &[f64; 3]| (0..3).map(|k| j[k] * d[k]).sum::<f64>();
    let rc = [
        (cuff.sbp_mmhg + lin(&jacobian[0]) - p.cuff_mmhg.0) / sc,
        (cuff.dbp_mmhg + lin(&jacobian[1]) - p.cuff_mmhg.1) / sc,
    ];
    let rb: Vec<f64> = (0..BEAT_POINTS)
        .map(|i| (model[i] + lin(&radial_jacobian[i]) - beat.mmhg[i]) / sb)
        .collect();
    let pulled = prior.precision() * nalgebra::Vector3::from(theta);
    for k in 0..3 {
        let g = (jacobian[0][k] * rc[0] + jacobian[1][k] * rc[1]) / sc
            + (0..BEAT_POINTS).map(|i| radial_jacobian[i][k] * rb[i]).sum::<f64>() / sb
            + pulled[k];
        assert!(g.abs() < 1e-6, "normal equation {k} with the radial rows: {g}");
    }
    // Without the radial rows of the sensitivity the step is not defined.
    let mut bare = s.clone();
    bare.radial = None;
    assert!(p.posterior_projection(&x, &(&bare).into()).is_none());
}
