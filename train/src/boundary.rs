//! Boundary and data terms of the PINN loss (`docs/pinn.md`), as tensor ops: the arctan-bounded
//! physics multipliers, the three-element Windkessel residual, junction mass and pressure, the
//! inlet flow and the cuff SBP/DBP misfit. All are made non-dimensional by the caller's scales.

use burn::tensor::Tensor;
use hemopinn_models::tree::Stiffening;

/// lambda = c + h (2/pi) atan(theta) with c, h the centre and half-width of [min, max]
/// (paper, "Patient-specific parameter estimation"): maps any real theta into the bounds.
pub fn bounded(theta: Tensor<1>, min: f64, max: f64) -> Tensor<1> {
    let (c, h) = (0.5 * (min + max), 0.5 * (max - min));
    theta.atan().mul_scalar(h * 2.0 / std::f64::consts::PI).add_scalar(c)
}

/// R1, R2 and C of a three-element Windkessel as [1, 1] tensors (Pa s/m^3, Pa s/m^3, m^3/Pa),
/// so that they may carry learnable multipliers, and how C follows the capacitor pressure.
#[derive(Clone)]
pub struct Rcr {
    /// Proximal (characteristic) resistance R1.
    pub r1: Tensor<2>,
    /// Distal resistance R2.
    pub r2: Tensor<2>,
    /// Compliance C (at the stiffening's reference pressure when there is one).
    pub c: Tensor<2>,
    /// C(P_c) = C [(1 - f) + f g'(P_c) / g'(P_r)] (the forward solver's law); `None`: constant.
    pub stiffening: Option<Stiffening>,
}

/// C(P_c) / C of a stiffening outlet at capacitor pressures `p_c` (Pa, N x 1), the
/// [`Stiffening::factor`] of the forward solver as tensor ops.
fn stiffening_factor(p_c: Tensor<2>, st: &Stiffening) -> Tensor<2> {
    let law = &st.law;
    let f = st.arterial_fraction;
    let z = p_c.sub_scalar(law.p_m_pa).mul_scalar(1.0 / law.p_w_pa);
    let bump = z.clone().mul(z).add_scalar(1.0).recip().mul_scalar(law.b);
    bump.add_scalar(law.a)
        .mul_scalar(f / law.g_prime(st.reference_pressure_pa))
        .add_scalar(1.0 - f)
}

/// Three-element Windkessel residual at a terminal (`docs/pinn.md`, capacitor form):
/// R1 C Q_t - C P_t - (P - P_out)/R2 + (1 + R1/R2) Q = Q - (P_c - P_out)/R2 - C dP_c/dt with
/// P_c = P - R1 Q, in m^3/s; C = C(P_c) pointwise for a stiffening outlet. Q, Q_t, P, P_t are
/// N x 1 tensors at the terminal.
pub fn windkessel(q: [Tensor<2>; 2], p: [Tensor<2>; 2], rcr: &Rcr, p_out: f64) -> Tensor<2> {
    let [q, q_t] = q;
    let [p, p_t] = p;
    let Rcr { r1, r2, c, stiffening } = rcr.clone();
    let c = match &stiffening {
        None => c,
        Some(st) => c.mul(stiffening_factor(p.clone() - q.clone().mul(r1.clone()), st)),
    };
    let ratio = r1.clone().div(r2.clone());
    q_t.mul(r1.mul(c.clone())) - p_t.mul(c) - (p - p_out).div(r2) + q.mul(ratio.add_scalar(1.0))
}

/// Junction residuals: mass (Q_parent - sum of daughter flows) and pressure (P_parent - P_d
/// for each daughter).
pub fn junction(
    q_parent: Tensor<2>,
    p_parent: Tensor<2>,
    daughters: &[(Tensor<2>, Tensor<2>)],
) -> (Tensor<2>, Vec<Tensor<2>>) {
    let mass = daughters.iter().fold(q_parent, |acc, (q, _)| acc - q.clone());
    let pressure = daughters.iter().map(|(_, p)| p_parent.clone() - p.clone()).collect();
    (mass, pressure)
}

/// Cuff residuals [max_t P - SBP, min_t P - DBP] over the cuff-site pressures of one cycle (a
/// 1-D tensor, same units as SBP/DBP); the misfit is the mean of their squares.
pub fn cuff(p: Tensor<1>, sbp: f64, dbp: f64) -> Tensor<1> {
    let hi = p.clone().max() - sbp;
    let lo = p.min() - dbp;
    Tensor::cat(vec![hi, lo], 0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::network::device;
    use crate::problem::LAMBDA_RT_BOUNDS;
    use burn::tensor::{DType, TensorData};

    fn t1(v: Vec<f64>) -> Tensor<1> {
        let n = v.len();
        Tensor::from_data(TensorData::new(v, [n]), (&device(), DType::F64))
    }

    fn t2(v: Vec<f64>) -> Tensor<2> {
        let n = v.len();
        Tensor::from_data(TensorData::new(v, [n, 1]), (&device(), DType::F64))
    }

    fn vals<const D: usize>(t: Tensor<D>) -> Vec<f64> {
        t.into_data().as_slice::<f64>().unwrap().to_vec()
    }

    #[test]
    fn bounded_multipliers_stay_inside_and_start_at_the_centre() {
        let v = vals(bounded(
            t1(vec![-1e12, -3.0, 0.0, 3.0, 1e12]),
            LAMBDA_RT_BOUNDS.0,
            LAMBDA_RT_BOUNDS.1,
        ));
        assert!(v.iter().all(|&x| (0.2..=3.255).contains(&x)), "{v:?}");
        assert!((v[2] - 0.5 * (0.2 + 3.255)).abs() < 1e-15);
        assert!((v[0] - 0.2).abs() < 1e-9 && (v[4] - 3.255).abs() < 1e-9);
    }

    #[test]
    fn windkessel_residual_vanishes_on_exact_solutions() {
        let (r1, r2, c, p_out) = (1.2e8, 1.1e9, 1.0e-9, 700.0);
        let rcr = Rcr {
            r1: t2(vec![r1]),
            r2: t2(vec![r2]),
            c: t2(vec![c]),
            stiffening: None,
        };
        // Steady state: Q = (P - P_out)/(R1 + R2).
        let p = 13000.0;
        let q = (p - p_out) / (r1 + r2);
        let r = vals(windkessel(
            [t2(vec![q]), t2(vec![0.0])],
            [t2(vec![p]), t2(vec![0.0])],
            &rcr,
            p_out,
        ));
        assert!(r[0].abs() < 1e-18, "{}", r[0]);
        // One harmonic: P = P0 + Re(Z Q1 e^{iwt}) with Z = R1 + R2 / (1 + i w R2 C).
        let w = 2.0 * std::f64::consts::PI * 1.3;
        let (zr, zi) = {
            let d = 1.0 + (w * r2 * c).powi(2);
            (r1 + r2 / d, -r2 * w * r2 * c / d)
        };
        let q1 = 5e-5;
        let ts: Vec<f64> = (0..9).map(|k| k as f64 * 0.07).collect();
        let qv: Vec<f64> = ts.iter().map(|t| q + q1 * (w * t).cos()).collect();
        let qt: Vec<f64> = ts.iter().map(|t| -q1 * w * (w * t).sin()).collect();
        let pv: Vec<f64> = ts
            .iter()
            .map(|t| p + q1 * (zr * (w * t).cos() - zi * (w * t).sin()))
            .collect();
        let pt: Vec<f64> = ts
            .iter()
            .map(|t| -q1 * w * (zr * (w * t).sin() + zi * (w * t).cos()))
            .collect();
        let r = vals(windkessel([t2(qv), t2(qt)], [t2(pv), t2(pt)], &rcr, p_out));
        assert!(r.iter().all(|v| v.abs() < 1e-16), "{r:?}");
    }

    /// A stiffening outlet on an exact solution of C(P_c) dP_c/dt = Q - (P_c - P_out)/R2
    /// (P_c prescribed, Q and its derivative from the ODE in closed form): the residual
    /// vanishes, and the constant-C residual on the same state does not.
    #[test]
    fn stiffening_windkessel_residual_vanishes_on_exact_solutions() {
        use hemopinn_models::tube_law::ReymondConstants;
        use hemopinn_models::units::mmhg_to_pa;
        let (r1, r2, c, p_out) = (1.2e8, 1.1e9, 1.0e-9, 700.0);
        let law = ReymondConstants {
            a: 0.4,
            b: 5.0,
            p_m_pa: mmhg_to_pa(20.0),
            p_w_pa: mmhg_to_pa(30.0),
            p_ref_pa: mmhg_to_pa(100.0),
        };
        let st = Stiffening {
            arterial_fraction: 0.7,
            reference_pressure_pa: mmhg_to_pa(95.0),
            law,
        };
        let k = c * st.arterial_fraction / law.g_prime(st.reference_pressure_pa);
        let comp = |p: f64| c * st.factor(p);
        let d_comp = |p: f64| {
            let z = (p - law.p_m_pa) / law.p_w_pa;
            -2.0 * law.b * z / (law.p_w_pa * (1.0 + z * z).powi(2)) * k
        };
        let (w, p0, amp) = (2.0 * std::f64::consts::PI * 1.2, mmhg_to_pa(100.0), mmhg_to_pa(35.0));
        let ts: Vec<f64> = (0..11).map(|j| j as f64 * 0.071).collect();
        let (mut qv, mut qt, mut pv, mut pt) = (vec![], vec![], vec![], vec![]);
        for &t in &ts {
            let (pc, pc1, pc2) = (
                p0 + amp * (w * t).sin(),
                amp * w * (w * t).cos(),
                -amp * w * w * (w * t).sin(),
            );
            let q = comp(pc) * pc1 + (pc - p_out) / r2;
            let q1 = d_comp(pc) * pc1 * pc1 + comp(pc) * pc2 + pc1 / r2;
            qv.push(q);
            qt.push(q1);
            pv.push(pc + r1 * q);
            pt.push(pc1 + r1 * q1);
        }
        let scale = qv.iter().fold(0.0_f64, |m, q| m.max(q.abs()));
        let rcr = |stiffening| Rcr {
            r1: t2(vec![r1]),
            r2: t2(vec![r2]),
            c: t2(vec![c]),
            stiffening,
        };
        let res = |r: &Rcr| {
            vals(windkessel(
                [t2(qv.clone()), t2(qt.clone())],
                [t2(pv.clone()), t2(pt.clone())],
                r,
                p_out,
            ))
        };
        let stiff = res(&rcr(Some(st)));
        assert!(stiff.iter().all(|v| v.abs() < 1e-12 * scale), "{stiff:?}");
        let constant = res(&rcr(None));
        assert!(constant.iter().any(|v| v.abs() > 0.05 * scale), "{constant:?}");
    }

    #[test]
    fn junction_and_cuff_terms() {
        let (m, p) = junction(
            t2(vec![3.0]),
            t2(vec![10.0]),
            &[(t2(vec![1.0]), t2(vec![9.5])), (t2(vec![1.5]), t2(vec![10.0]))],
        );
        assert_eq!(vals(m), vec![0.5]);
        assert_eq!(p.into_iter().map(|t| vals(t)[0]).collect::<Vec<_>>(), vec![0.5, 0.0]);
        let l = vals(cuff(t1(vec![80.0, 95.0, 121.0, 100.0]), 120.0, 78.0));
        assert_eq!(l, vec![1.0, 2.0]);
    }
}
