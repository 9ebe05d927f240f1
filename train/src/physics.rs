//! The 1-D model's residuals as tensor ops, for the PINN losses (`docs/pinn.md`).
//!
//! Momentum in u = Q/A (paper eq. mom2, general profile coefficient alpha):
//!   u_t + (u/A) A_t + 2 alpha u u_x + alpha (u^2/A) A_x + P_x/rho + K_R u/A = 0,
//! which for alpha = 4/3, gamma = 2 is the paper's form (8/3, 4/3, 8 mu u / (rho R^2)); continuity
//!   A_t + u A_x + A u_x = 0,
//! with A = A_ref(x) (1 + g(P)/(rho PWV^2)) from the closed-form Reymond law (not a network
//! output), so A_t = A_P P_t and A_x = A_P P_x + A_ref'(x) (1 + g/(rho PWV^2)).
//!
//! Non-dimensional (paper App. B) with L0 = 0.1 m, U0 = 1 m/s: momentum x L0/U0^2, continuity
//! divided by A and x L0/U0. Both are O(1) for physiological fields.

use burn::tensor::Tensor;
use hemopinn_models::tube_law::ReymondConstants;

/// Length scale L0, m.
pub const L0_M: f64 = 0.1;
/// Velocity scale U0, m/s.
pub const U0_M_S: f64 = 1.0;

/// Per-point constants of the wall and the flow (N x 1 tensors and scalars).
#[derive(Clone)]
pub struct Wall {
    /// Reference area A_ref at the point, m^2.
    pub a_ref: Tensor<2>,
    /// dA_ref/dx at the point, m.
    pub a_ref_x: Tensor<2>,
    /// 1 / (rho PWV^2) at the point, 1/Pa.
    pub inv_k: Tensor<2>,
    /// Reymond law constants.
    pub law: ReymondConstants,
    /// Blood density, kg/m^3.
    pub rho: f64,
    /// Momentum-flux coefficient alpha.
    pub alpha: f64,
    /// Friction coefficient K_R, m^2/s.
    pub kr: f64,
}

/// Fields and derivatives at the points (each N x 1): velocity (m/s), pressure (Pa).
#[derive(Clone)]
pub struct State {
    /// u and its x, t derivatives.
    pub u: [Tensor<2>; 3],
    /// P and its x, t derivatives.
    pub p: [Tensor<2>; 3],
}

/// Area and its x, t derivatives from the tube law.
pub fn area(wall: &Wall, p: &[Tensor<2>; 3]) -> [Tensor<2>; 3] {
    let c = &wall.law;
    let zr = ((c.p_ref_pa - c.p_m_pa) / c.p_w_pa).atan();
    let z = (p[0].clone() - c.p_m_pa).mul_scalar(1.0 / c.p_w_pa);
    let g = (p[0].clone() - c.p_ref_pa).mul_scalar(c.a) + (z.clone().atan() - zr).mul_scalar(c.b * c.p_w_pa);
    let g_prime = (z.square() + 1.0).recip().mul_scalar(c.b) + c.a;
    let stretch = g.mul(wall.inv_k.clone()) + 1.0;
    let a = wall.a_ref.clone().mul(stretch.clone());
    let a_p = wall.a_ref.clone().mul(g_prime).mul(wall.inv_k.clone());
    let a_x = a_p.clone().mul(p[1].clone()) + wall.a_ref_x.clone().mul(stretch);
    let a_t = a_p.mul(p[2].clone());
    [a, a_x, a_t]
}

/// (momentum, continuity) residuals, non-dimensional, given the area `[A, A_x, A_t]` from
/// [`area`] (the caller needs it for the boundary terms too).
pub fn residuals(wall: &Wall, s: &State, area: &[Tensor<2>; 3]) -> (Tensor<2>, Tensor<2>) {
    let [a, a_x, a_t] = area.clone();
    let [u, u_x, u_t] = s.u.clone();
    let inv_a = a.clone().recip();
    let momentum = u_t
        + u.clone().mul(inv_a.clone()).mul(a_t.clone())
        + u.clone().mul(u_x.clone()).mul_scalar(2.0 * wall.alpha)
        + u.clone()
            .square()
            .mul(inv_a.clone())
            .mul(a_x.clone())
            .mul_scalar(wall.alpha)
        + s.p[1].clone().mul_scalar(1.0 / wall.rho)
        + u.clone().mul(inv_a.clone()).mul_scalar(wall.kr);
    let continuity = (a_t + u.mul(a_x)).mul(inv_a) + u_x;
    (
        momentum.mul_scalar(L0_M / (U0_M_S * U0_M_S)),
        continuity.mul_scalar(L0_M / U0_M_S),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::network::device;
    use burn::tensor::{DType, TensorData};
    use hemopinn_models::tube_law::{ReymondSection, TubeLaw};
    use hemopinn_models::units::mmhg_to_pa;

    fn col(v: Vec<f64>) -> Tensor<2> {
        let n = v.len();
        Tensor::from_data(TensorData::new(v, [n, 1]), (&device(), DType::F64))
    }

    fn vals(t: Tensor<2>) -> Vec<f64> {
        t.into_data().as_slice::<f64>().unwrap().to_vec()
    }

    fn consts() -> ReymondConstants {
        ReymondConstants {
            a: 0.4,
            b: 5.0,
            p_m_pa: mmhg_to_pa(20.0),
            p_w_pa: mmhg_to_pa(30.0),
            p_ref_pa: mmhg_to_pa(100.0),
        }
    }

    /// A tapered vessel: radius 6 -> 4 mm over 0.3 m, PWV 6 m/s.
    fn a_ref(x: f64) -> f64 {
        let r = 0.006 - 0.002 * x / 0.3;
        std::f64::consts::PI * r * r
    }

    #[test]
    fn residuals_match_an_independent_scalar_evaluation() {
        let (rho, pwv, alpha, kr) = (1050.0, 6.0, 4.0 / 3.0, 8.0 * std::f64::consts::PI * 4e-3 / 1050.0);
        let n = 16;
        let x: Vec<f64> = (0..n).map(|i| 0.3 * (i as f64 + 0.5) / n as f64).collect();
        let t: Vec<f64> = (0..n).map(|i| 0.05 * i as f64).collect();
        // Smooth analytic fields and their exact derivatives.
        let p = |x: f64, t: f64| 12000.0 + 2500.0 * (7.0 * t - 3.0 * x).sin();
        let (px, pt) = (
            |x: f64, t: f64| -7500.0 * (7.0 * t - 3.0 * x).cos(),
            |x: f64, t: f64| 17500.0 * (7.0 * t - 3.0 * x).cos(),
        );
        let u = |x: f64, t: f64| 0.3 + 0.2 * (5.0 * t + 2.0 * x).cos();
        let (ux, ut) = (
            |x: f64, t: f64| -0.4 * (5.0 * t + 2.0 * x).sin(),
            |x: f64, t: f64| -(5.0 * t + 2.0 * x).sin(),
        );
        let h = 1e-6;
        let wall = Wall {
            a_ref: col(x.iter().map(|&x| a_ref(x)).collect()),
            a_ref_x: col(x.iter().map(|&x| (a_ref(x + h) - a_ref(x - h)) / (2.0 * h)).collect()),
            inv_k: col(vec![1.0 / (rho * pwv * pwv); n]),
            law: consts(),
            rho,
            alpha,
            kr,
        };
        let pick = |f: &dyn Fn(f64, f64) -> f64| col(x.iter().zip(&t).map(|(&x, &t)| f(x, t)).collect());
        let state = State {
            u: [pick(&u), pick(&ux), pick(&ut)],
            p: [pick(&p), pick(&px), pick(&pt)],
        };
        let (m, c) = residuals(&wall, &state, &area(&wall, &state.p));
        let (m, c) = (vals(m), vals(c));
        for i in 0..n {
            let (xi, ti) = (x[i], t[i]);
            // A(x, t) = A(P(x, t), x) from the models crate's tube law; derivatives by differences.
            let area = |x: f64, t: f64| {
                ReymondSection {
                    consts: consts(),
                    a_ref_m2: a_ref(x),
                    pwv_m_s: pwv,
                    rho,
                }
                .area(p(x, t))
            };
            let a = area(xi, ti);
            let ax = (area(xi + h, ti) - area(xi - h, ti)) / (2.0 * h);
            let at = (area(xi, ti + h) - area(xi, ti - h)) / (2.0 * h);
            let uu = u(xi, ti);
            let mom = ut(xi, ti)
                + uu / a * at
                + 2.0 * alpha * uu * ux(xi, ti)
                + alpha * uu * uu / a * ax
                + px(xi, ti) / rho
                + kr * uu / a;
            let con = (at + uu * ax) / a + ux(xi, ti);
            assert!(
                (m[i] - mom * L0_M).abs() <= 1e-6 * (1.0 + mom.abs() * L0_M),
                "momentum at {i}: {} vs {}",
                m[i],
                mom * L0_M
            );
            assert!(
                (c[i] - con * L0_M).abs() <= 1e-6 * (1.0 + con.abs() * L0_M),
                "continuity at {i}: {} vs {}",
                c[i],
                con * L0_M
            );
        }
    }

    #[test]
    fn steady_flow_solution_has_zero_residuals() {
        // Steady flow Q in a uniform vessel: u = Q / A(P(x)), u_x = -u A_P P_x / A, and the
        // momentum balance fixes P_x = -(K_R u / A) / (1/rho - alpha u^2 A_P / A). Both
        // residuals must vanish to round-off.
        let (rho, pwv, alpha, kr) = (1050.0, 5.0, 4.0 / 3.0, 8.0 * std::f64::consts::PI * 4e-3 / 1050.0);
        let a0 = std::f64::consts::PI * 0.004f64.powi(2);
        let q = 2e-5;
        let pressures = [9000.0, 12000.0, 15000.0, 18000.0];
        let n = pressures.len();
        let sec = ReymondSection {
            consts: consts(),
            a_ref_m2: a0,
            pwv_m_s: pwv,
            rho,
        };
        let (mut u, mut ux, mut px) = (vec![], vec![], vec![]);
        for &p in &pressures {
            let (a, a_p) = (sec.area(p), sec.compliance(p));
            let uu = q / a;
            let grad = -(kr * uu / a) / (1.0 / rho - alpha * uu * uu * a_p / a);
            u.push(uu);
            ux.push(-uu * a_p * grad / a);
            px.push(grad);
        }
        let wall = Wall {
            a_ref: col(vec![a0; n]),
            a_ref_x: col(vec![0.0; n]),
            inv_k: col(vec![1.0 / (rho * pwv * pwv); n]),
            law: consts(),
            rho,
            alpha,
            kr,
        };
        let state = State {
            u: [col(u), col(ux), col(vec![0.0; n])],
            p: [col(pressures.to_vec()), col(px), col(vec![0.0; n])],
        };
        let (m, c) = residuals(&wall, &state, &area(&wall, &state.p));
        for (m, c) in vals(m).into_iter().zip(vals(c)) {
            assert!(m.abs() < 1e-12 && c.abs() < 1e-12, "momentum {m:e}, continuity {c:e}");
        }
    }
}
