//! Junctions under total-pressure continuity ([`super::JunctionPressure::Total`]).
//!
//! Every vessel end b meeting at the junction carries the same total pressure H:
//!   P_b + rho u_b^2 / 2 = H,  u_b = Q_b / A_b,  Q_b = q0 + m A_b (its characteristic),
//! and mass is conserved,
//!   Q_in + sum_incoming Q_b - sum_outgoing Q_b - sum_wk Q_wk(H) = 0.
//! A Windkessel at the junction stands for a removed subtree whose inlet is at rest, so it
//! sees H. Since then sum_b sign_b Q_b H = 0 without Windkessels, the junction neither makes
//! nor destroys energy flux Q (P + rho u^2 / 2), which static-pressure continuity does at
//! second order in u.
//!
//! Each end's area follows from H by a scalar Newton solve (P_b + rho u_b^2 / 2 increases with
//! A_b while the flow is subsonic: its slope is rho (c^2 -+ u c) / A); the mass balance is then
//! one equation in H, decreasing in H, solved by the same safeguarded Newton method as the
//! static junction.

use super::junction::{EndFace, EndLaw, EndRelation, newton};
use crate::tube_law::ReymondTable;

/// The variable an end's Newton solve runs in, with A and P and their slopes.
#[derive(Clone, Copy)]
struct EndPoint {
    a: f64,
    da: f64,
    p: f64,
    dp: f64,
}

/// A(z), P(z) and their slopes: z = g(P) for the Reymond law (A affine in z), z = P otherwise.
fn point(law: EndLaw, z: f64, table: Option<&ReymondTable>) -> EndPoint {
    match (law, table) {
        (EndLaw::Reymond { a_ref, k }, Some(t)) => {
            let p = t.eval(z).0;
            EndPoint {
                a: a_ref * (1.0 + z / k),
                da: a_ref / k,
                p,
                dp: 1.0 / t.constants().g_prime(p),
            }
        }
        (law, _) => {
            let (a_ref, beta, p_ext) = match law {
                EndLaw::Elastic { a_ref, beta, p_ext } => (a_ref, beta, p_ext),
                // A Reymond end without a table cannot occur: the discretisation builds one.
                EndLaw::Reymond { .. } => {
                    return EndPoint {
                        a: f64::NAN,
                        da: f64::NAN,
                        p: f64::NAN,
                        dp: f64::NAN,
                    };
                }
            };
            let s = a_ref * (z - p_ext) / beta + a_ref.sqrt();
            EndPoint {
                a: s * s,
                da: 2.0 * s * a_ref / beta,
                p: z,
                dp: 1.0,
            }
        }
    }
}

/// The end's state at total pressure `h` and dA/dH, or None if its Newton solve fails.
fn end_at(e: &EndRelation, h: f64, rho: f64, table: Option<&ReymondTable>) -> Option<(EndFace, f64)> {
    let head = |z: f64| {
        let pt = point(e.law, z, table);
        let u = e.q0 / pt.a + e.m;
        // d(rho u^2 / 2)/dz = rho u du/dA dA/dz, du/dA = -q0 / A^2.
        let slope = pt.dp - rho * u * e.q0 / (pt.a * pt.a) * pt.da;
        (pt, h - pt.p - 0.5 * rho * u * u, -slope)
    };
    let guess = match (e.law, table) {
        (EndLaw::Reymond { .. }, Some(t)) => t.constants().g(h),
        _ => h,
    };
    let z = newton(
        |z| {
            let (_, r, dr) = head(z);
            (r, dr)
        },
        guess,
    )?;
    let (pt, _, dr) = head(z);
    (dr < 0.0 && pt.a > 0.0).then_some((EndFace { a: pt.a, p: pt.p }, pt.da / -dr))
}

/// Solves the junction for its total pressure H, writing each end's face state to `faces`
/// (in the order of `ends`). `wk` holds the affine Windkessel flows (q0, q1) in H. Returns
/// None if a Newton solve fails.
pub(crate) fn solve(
    ends: &[EndRelation],
    wk: &[(f64, f64)],
    inflow: f64,
    rho: f64,
    table: Option<&ReymondTable>,
    h_guess: f64,
    faces: &mut Vec<EndFace>,
) -> Option<f64> {
    let balance = |h: f64| {
        let (mut f, mut df) = (inflow, 0.0);
        for e in ends {
            // No subsonic state of this end has total pressure h: h is below the least head
            // its characteristic reaches (at the critical area), so the root lies above h.
            // A positive residual without a slope makes Newton raise its lower bracket.
            let Some((face, da_dh)) = end_at(e, h, rho, table) else {
                return (1.0, 0.0);
            };
            f += e.sign * (e.q0 + e.m * face.a);
            df += e.sign * e.m * da_dh;
        }
        for &(q0, q1) in wk {
            f -= q0 + q1 * h;
            df -= q1;
        }
        (f, df)
    };
    let h = newton(balance, h_guess)?;
    // Newton can also stop at the edge of the heads the ends reach, where no state balances:
    // accept h only if the step it still implies is within 100 times Newton's tolerance.
    let (net, slope) = balance(h);
    if !(slope < 0.0 && (net / slope).abs() <= 1e-8 * (h.abs() + 1e3)) {
        return None;
    }
    faces.clear();
    for e in ends {
        faces.push(end_at(e, h, rho, table)?.0);
    }
    Some(h)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::junction::tests::{EndWall, elastic, end_through, reymond, table_for};
    use crate::tube_law::TubeLaw;

    const RHO: f64 = 1060.0;

    /// Energy flux Q (P + rho u^2 / 2) into the junction, W.
    fn energy_flux(ends: &[EndRelation], faces: &[EndFace]) -> f64 {
        ends.iter()
            .zip(faces)
            .map(|(e, f)| {
                let q = e.q0 + e.m * f.a;
                let u = q / f.a;
                e.sign * q * (f.p + 0.5 * RHO * u * u)
            })
            .sum()
    }

    fn bifurcation(walls: &[EndWall; 3]) -> [EndRelation; 3] {
        // Fast flow (1.2 m/s in the parent) so that rho u^2 / 2 is ~6 mmHg, not a rounding error.
        [
            end_through(&walls[0], true, 12_000.0, 1.2),
            end_through(&walls[1], false, 11_000.0, 0.9),
            end_through(&walls[2], false, 11_500.0, 1.1),
        ]
    }

    #[test]
    fn total_pressure_junction_conserves_mass_and_energy_flux() {
        for walls in [
            [
                elastic(4e-4, 4e5, 1.5e-3),
                elastic(2.5e-4, 5e5, 1e-3),
                elastic(1.8e-4, 6e5, 8e-4),
            ],
            [reymond(4e-4, 5.0), reymond(2.5e-4, 6.0), reymond(1.8e-4, 7.0)],
        ] {
            let ends = bifurcation(&walls);
            let table = table_for(&walls);
            let mut faces = Vec::new();
            let h = solve(&ends, &[], 0.0, RHO, table.as_ref(), 8_000.0, &mut faces).expect("converges");
            let q: Vec<f64> = ends.iter().zip(&faces).map(|(e, f)| e.q0 + e.m * f.a).collect();
            let net = q[0] - q[1] - q[2];
            assert!(net.abs() <= 1e-10 * q[0], "mass defect {net:e} of {:e}", q[0]);
            for (e, (f, w)) in ends.iter().zip(faces.iter().zip(&walls)) {
                let u = (e.q0 + e.m * f.a) / f.a;
                let total = f.p + 0.5 * RHO * u * u;
                assert!((total - h).abs() <= 1e-6, "end total pressure {total} Pa vs H {h} Pa");
                // The face's area is its wall's area at the face's static pressure.
                assert!((w.1.area(f.p) / f.a - 1.0).abs() <= 1e-9, "A off the tube law");
            }
            let energy = energy_flux(&ends, &faces);
            let scale = q[0] * h;
            println!(
                "{:?}: H = {h:.4} Pa, energy defect {energy:e} W of {scale:e}",
                walls[0].0
            );
            assert!(energy.abs() <= 1e-9 * scale, "energy flux defect {energy:e} W");
            // Static continuity at the same characteristics loses energy flux at O(rho u^2 Q).
            let p = crate::solver::junction::solve(&ends, &[], 0.0, table.as_ref(), 8_000.0).unwrap();
            let mut statics = Vec::new();
            crate::solver::junction::static_faces(&ends, p, table.as_ref(), &mut statics);
            let static_energy = energy_flux(&ends, &statics);
            assert!(
                static_energy.abs() > 1e3 * energy.abs().max(1e-12 * scale),
                "static continuity's energy defect {static_energy:e} W should be visible"
            );
        }
    }

    #[test]
    fn straight_junction_of_identical_vessels_is_the_same_under_both_continuities() {
        // Equal areas and flows: equal velocities, so static and total continuity coincide.
        let (p_star, u_star) = (13_000.0, 0.8);
        for wall in [elastic(3e-4, 4e5, 1.2e-3), reymond(3e-4, 5.5)] {
            let walls = [wall, wall];
            let ends = [
                end_through(&wall, true, p_star, u_star),
                end_through(&wall, false, p_star, u_star),
            ];
            let table = table_for(&walls);
            let mut faces = Vec::new();
            let h = solve(&ends, &[], 0.0, RHO, table.as_ref(), 5_000.0, &mut faces).expect("converges");
            assert!((h - (p_star + 0.5 * RHO * u_star * u_star)).abs() <= 1e-6, "H = {h}");
            for f in &faces {
                assert!((f.p - p_star).abs() <= 1e-6, "P = {} vs {p_star}", f.p);
            }
        }
    }

    #[test]
    fn windkessel_at_a_junction_sees_the_total_pressure() {
        let (p_star, u_star, r) = (10_000.0, 0.5, 1.1e8);
        for wall in [elastic(2e-5, 8e5, 5e-4), reymond(2e-5, 8.0)] {
            // A resistance that takes exactly the through state's flow at its static pressure.
            let q_star = wall.1.area(p_star) * u_star;
            let wk = [(q_star - p_star / r, 1.0 / r)];
            let walls = [wall];
            let ends = [end_through(&wall, true, p_star, u_star)];
            let table = table_for(&walls);
            let mut faces = Vec::new();
            let h = solve(&ends, &wk, 0.0, RHO, table.as_ref(), 12_000.0, &mut faces).expect("converges");
            let q = ends[0].q0 + ends[0].m * faces[0].a;
            let q_wk = wk[0].0 + wk[0].1 * h;
            let u = q / faces[0].a;
            println!("{:?}: H = {h:.4} Pa, static {:.4} Pa, u {u:.4} m/s", wall.0, faces[0].p);
            assert!((q - q_wk).abs() <= 1e-10 * q_wk, "{q:e} vs {q_wk:e}");
            assert!(
                (h - faces[0].p - 0.5 * RHO * u * u).abs() <= 1e-6,
                "H - P = rho u^2 / 2"
            );
            // The Windkessel at H takes more than q_star; the vessel's end pressure drops below p_star.
            assert!(h > p_star && faces[0].p < p_star, "H {h}, P {}", faces[0].p);
        }
    }
}
