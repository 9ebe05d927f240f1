//! The forward solver's linearisation that the PINN's posterior projection steps with
//! (hemopinn-train's `Problem::posterior_projection`): the outputs at one point of the log
//! multipliers and their Jacobian there by forward differences ([`Linearisation::at`]: four
//! solves, two at a time, against the seven of a central-difference [`Sensitivity`]). The
//! projection needs the Jacobian and not the moved points on both sides, which only the
//! optimality check reads; the answer's own sensitivity, for the intervals and that check, is
//! still solved in full at the answer (hemopinn-train's `check::PhysicsCheck`).
//!
//! Secant (Broyden) updates were tried first, one or two solves in place of four (issue 19,
//! 2026-12-22): at the projection's fixed point the prior pulls the multipliers along the
//! direction the cuff leaves free, so an error of J there moves the answer, and a Jacobian
//! carried by secants from the prior's centre moved CO 0.4-0.65% away from the classical
//! answer on the stiff subjects 001, 013 and 037 (0.0-0.35% with a Jacobian at the point;
//! BENCHMARKS.md, "A stop rule and a cheaper linearisation").

use hemopinn_models::Tree;
use hemopinn_models::patient::beat::Beat;

use super::sensitivity::{LOG_STEP, Sensitivity, moved, solve_points};
use crate::InverseError;
use crate::lambdas::Lambdas;

/// The model's radial beat, aligned with the measured one, and its Jacobian.
#[derive(Debug, Clone, PartialEq)]
pub struct RadialRows {
    /// The calibrated, aligned model beat, mmHg (one value per compared phase).
    pub values: Vec<f64>,
    /// d value / d ln lambda (u, RT, CT), one row per compared phase, mmHg.
    pub jacobian: Vec<[f64; 3]>,
}

/// The forward solver's outputs at one point and their Jacobian there.
#[derive(Debug, Clone, PartialEq)]
pub struct Linearisation {
    /// Where: the multipliers.
    pub lambdas: Lambdas,
    /// Cuff SBP, cuff DBP, central SBP (mmHg) and CO (L/min) ([`super::OUTPUTS`]), solved on
    /// the grid of [`Linearisation::at`] (the Jacobian's, without a beat): no check reads them.
    pub values: [f64; 4],
    /// d output / d ln lambda: row per output, column per multiplier (u, RT, CT).
    pub jacobian: [[f64; 3]; 4],
    /// The radial beat's rows, when a measured beat was given.
    pub radial: Option<RadialRows>,
}

impl From<&Sensitivity> for Linearisation {
    fn from(s: &Sensitivity) -> Self {
        Self {
            lambdas: s.lambdas,
            values: s.values,
            jacobian: s.jacobian,
            radial: s.radial.as_ref().map(|r| RadialRows {
                values: r.values.clone(),
                jacobian: r.jacobian.clone(),
            }),
        }
    }
}

impl Linearisation {
    /// The linearisation of the forward solver on `tree` at `l` by forward differences (step
    /// [`LOG_STEP`] in each ln lambda): four solves (the point and one step along each
    /// multiplier), two at a time, on the coarser grid of
    /// [`crate::solver_settings::jacobian_settings`]. With a measured `beat` each solve's
    /// radial trace is aligned with it (the moved points near the centre's delay) and the
    /// aligned beat gets its rows too; the projection then reads the beat's values as well as
    /// its rows, so those solves keep the checks' grid ([`crate::solver_settings::settings`]).
    pub fn at(tree: &Tree, l: Lambdas, beat: Option<&Beat>) -> Result<Self, InverseError> {
        let points: Vec<Lambdas> = std::iter::once(l).chain((0..3).map(|k| moved(l, k, 1.0))).collect();
        let cfg = match beat {
            None => crate::solver_settings::jacobian_settings(),
            Some(_) => crate::solver_settings::settings(),
        };
        let (at, aligned) = solve_points(tree, &points, None, beat, cfg, "linearisation")?;
        let mut jacobian = [[0.0; 3]; 4];
        for (k, out) in at[1..].iter().enumerate() {
            for (i, row) in jacobian.iter_mut().enumerate() {
                row[k] = (out[i] - at[0][i]) / LOG_STEP;
            }
        }
        let radial = (!aligned.is_empty()).then(|| {
            let centre = &aligned[0].mmhg;
            let mut rows = vec![[0.0; 3]; centre.len()];
            for (k, a) in aligned[1..].iter().enumerate() {
                for (i, row) in rows.iter_mut().enumerate() {
                    row[k] = (a.mmhg[i] - centre[i]) / LOG_STEP;
                }
            }
            RadialRows {
                values: centre.clone(),
                jacobian: rows,
            }
        });
        Ok(Self {
            lambdas: l,
            values: at[0],
            jacobian,
            radial,
        })
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::Vector3;

    use super::*;
    use crate::case::Case;
    use crate::mode::Mode;
    use crate::posterior::Prior;
    use crate::posterior::sensitivity;
    use hemopinn_models::patient::Patient;

    /// The unit direction the cuff rows leave free.
    fn free(j: &[[f64; 3]; 4]) -> Vector3<f64> {
        Vector3::from(j[0]).cross(&Vector3::from(j[1])).normalize()
    }

    /// The cuff-only linearisation, on [`crate::solver_settings::jacobian_settings`]' grid,
    /// against the answer's central-difference sensitivity on the checks' grid.
    #[test]
    fn forward_differences_agree_with_the_central_ones_and_find_the_direction_the_cuff_leaves_free() {
        let p = Case::for_patient(&Patient::default_patient(), Mode::Clinical, Prior::default())
            .unwrap()
            .0;
        let l = Lambdas {
            u: 1.1,
            rt: 0.88,
            ct: 0.9,
        };
        let central = sensitivity(&p.tree, l, None).unwrap();
        let forward = Linearisation::at(&p.tree, l, None).unwrap();
        assert_eq!(forward.lambdas, l);
        // Solved on the Jacobian's coarser grid (measured: 0.015 mmHg, 6e-7 of CO, apart).
        for (i, (f, c)) in forward.values.iter().zip(&central.values).enumerate() {
            let tolerance = if i == 3 { 1e-5 * c } else { 0.1 };
            assert!((f - c).abs() < tolerance, "output {i}: {f} against {c}");
        }
        assert!(forward.radial.is_none());
        for (i, (f, c)) in forward.jacobian.iter().zip(&central.jacobian).enumerate() {
            // One-sided differences are off by about half a step of the curvature, on another
            // grid: within 1.5% of the row's largest derivative (measured: up to 1.0%, cuff DBP
            // against lambda_RT, since the outlets carry their waves).
            let scale = c.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for k in 0..3 {
                assert!(
                    (f[k] - c[k]).abs() < 0.015 * scale,
                    "output {i}, multiplier {k}: {f:?} against {c:?}"
                );
            }
        }
        // CO is proportional to the inflow: (e^h - 1) / h per unit CO, and no outlet moves it.
        let co = forward.values[3];
        let exact = LOG_STEP.exp_m1() / LOG_STEP * co;
        assert!((forward.jacobian[3][0] - exact).abs() < 1e-6 * co && forward.jacobian[3][1].abs() < 1e-6 * co);
        // What the projection's fixed point depends on: the direction the cuff leaves free.
        let angle = free(&forward.jacobian)
            .dot(&free(&central.jacobian))
            .abs()
            .min(1.0)
            .acos()
            .to_degrees();
        assert!(angle < 1.0, "the free direction is off by {angle:.3} degrees");
    }
}
