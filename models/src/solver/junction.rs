//! Junctions: any number of incoming and outgoing vessel ends, Windkessel outlets and the
//! prescribed inflow meeting at one pressure.
//!
//! Each vessel end contributes its outgoing characteristic as an affine relation
//! Q_b = q0 + m A_b(P) (see [`super::step::end_characteristic`]); Windkessel outlets are
//! affine in P (trapezoidal rule). Mass conservation,
//!   Q_in(t) + sum_incoming Q_b(P) - sum_outgoing Q_b(P) - sum_wk Q_wk(P) = 0,
//! is then one scalar equation in the common pressure P, strictly decreasing in P, solved by
//! Newton's method with a bracket. Pressure continuity holds by construction.

use crate::tube_law::ReymondTable;

/// Wall law of one vessel end, enough to evaluate A(P) and dA/dP.
#[derive(Debug, Clone, Copy)]
pub(crate) enum EndLaw {
    /// A = a_ref (1 + g(P)/k).
    Reymond { a_ref: f64, k: f64 },
    /// A = (a_ref (P - P_ext)/beta + sqrt(a_ref))^2.
    Elastic { a_ref: f64, beta: f64, p_ext: f64 },
}

/// One vessel end at a junction.
#[derive(Debug, Clone, Copy)]
pub(crate) struct EndRelation {
    /// +1 for an incoming (distal) end, -1 for an outgoing (proximal) end.
    pub sign: f64,
    pub q0: f64,
    pub m: f64,
    pub law: EndLaw,
}

/// An end's face state from a junction solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct EndFace {
    /// Area, m^2.
    pub a: f64,
    /// Static pressure, Pa.
    pub p: f64,
}

/// `faces` refilled with every end's face state at the common static pressure `p` (static
/// continuity, [`solve`]).
pub(crate) fn static_faces(ends: &[EndRelation], p: f64, reymond: Option<&ReymondTable>, faces: &mut Vec<EndFace>) {
    let g = reymond.map_or(0.0, |t| t.constants().g(p));
    faces.clear();
    faces.extend(ends.iter().map(|e| EndFace { a: e.law.area(p, g), p }));
}

impl EndLaw {
    /// Area at pressure `p`; `g` = g(p) for the Reymond law (shared by all ends of a junction).
    #[inline]
    pub fn area(&self, p: f64, g: f64) -> f64 {
        match *self {
            EndLaw::Reymond { a_ref, k } => a_ref * (1.0 + g / k),
            EndLaw::Elastic { a_ref, beta, p_ext } => {
                let s = a_ref * (p - p_ext) / beta + a_ref.sqrt();
                s * s
            }
        }
    }
}

/// Solves the junction for its pressure. `wk` holds the affine Windkessel flows (q0, q1).
/// Returns None if Newton fails (non-finite values or no convergence).
///
/// For the Reymond law every end's area is affine in y = g(P) (A = a_ref (1 + y/k)), so Newton
/// runs in y with P(y) from the table: no `atan` in the loop, and a junction without
/// Windkessels is solved exactly in one step.
pub(crate) fn solve(
    ends: &[EndRelation],
    wk: &[(f64, f64)],
    inflow: f64,
    reymond: Option<&ReymondTable>,
    p_guess: f64,
) -> Option<f64> {
    match reymond {
        Some(table) => {
            let c = table.constants();
            let residual = |y: f64| {
                let (mut f, mut df) = (inflow, 0.0);
                for e in ends {
                    if let EndLaw::Reymond { a_ref, k } = e.law {
                        f += e.sign * (e.q0 + e.m * a_ref * (1.0 + y / k));
                        df += e.sign * e.m * a_ref / k;
                    }
                }
                let p = if wk.is_empty() { 0.0 } else { table.eval(y).0 };
                if !wk.is_empty() {
                    let dp = 1.0 / c.g_prime(p);
                    for &(q0, q1) in wk {
                        f -= q0 + q1 * p;
                        df -= q1 * dp;
                    }
                }
                (f, df)
            };
            newton(residual, c.g(p_guess)).map(|y| table.eval(y).0)
        }
        None => {
            let residual = |p: f64| {
                let (mut f, mut df) = (inflow, 0.0);
                for e in ends {
                    if let EndLaw::Elastic { a_ref, beta, p_ext } = e.law {
                        let s = a_ref * (p - p_ext) / beta + a_ref.sqrt();
                        f += e.sign * (e.q0 + e.m * s * s);
                        df += e.sign * e.m * 2.0 * s * a_ref / beta;
                    }
                }
                for &(q0, q1) in wk {
                    f -= q0 + q1 * p;
                    df -= q1;
                }
                (f, df)
            };
            newton(residual, p_guess)
        }
    }
}

/// Newton's method on a strictly decreasing residual, kept inside the bracket it learns.
pub(super) fn newton(residual: impl Fn(f64) -> (f64, f64), guess: f64) -> Option<f64> {
    let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
    let mut p = guess;
    for _ in 0..60 {
        let (f, df) = residual(p);
        if !f.is_finite() || !df.is_finite() {
            return None;
        }
        if f > 0.0 {
            lo = p;
        } else {
            hi = p;
        }
        let step = if df < 0.0 { -f / df } else { f64::NAN };
        let limit = 0.5 * (p.abs() + 5000.0);
        let mut next = p + step.clamp(-limit, limit);
        if !(next > lo && next < hi && next.is_finite()) {
            next = if lo.is_finite() && hi.is_finite() {
                0.5 * (lo + hi)
            } else if lo.is_finite() {
                lo + limit
            } else {
                hi - limit
            };
        }
        if (next - p).abs() <= 1e-10 * (p.abs() + 1e3) {
            return Some(next);
        }
        p = next;
    }
    None
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use crate::tube_law::{ElasticSection, ReymondConstants, ReymondSection, Section, TubeLaw};
    use crate::units::mmhg_to_pa;

    const RHO: f64 = 1060.0;

    fn reymond_constants() -> ReymondConstants {
        ReymondConstants {
            a: 0.4,
            b: 5.0,
            p_m_pa: mmhg_to_pa(20.0),
            p_w_pa: mmhg_to_pa(30.0),
            p_ref_pa: mmhg_to_pa(100.0),
        }
    }

    /// A wall as the junction sees it and as the tube law writes it.
    pub(crate) type EndWall = (EndLaw, Section);

    pub(crate) fn elastic(a_ref: f64, youngs_modulus_pa: f64, wall_thickness_m: f64) -> EndWall {
        let s = ElasticSection::new(a_ref, youngs_modulus_pa, wall_thickness_m, 0.0, RHO);
        let law = EndLaw::Elastic {
            a_ref,
            beta: s.beta_pa_m,
            p_ext: 0.0,
        };
        (law, Section::Elastic(s))
    }

    pub(crate) fn reymond(a_ref: f64, pwv_m_s: f64) -> EndWall {
        let s = ReymondSection {
            consts: reymond_constants(),
            a_ref_m2: a_ref,
            pwv_m_s,
            rho: RHO,
        };
        let law = EndLaw::Reymond {
            a_ref,
            k: s.stiffness_pa(),
        };
        (law, Section::Reymond(s))
    }

    /// The vessel end whose outgoing characteristic passes through the state at pressure `p`
    /// and velocity `u` (alpha = 1): Q_b = q0 + m A_b with m = u - c at an incoming (distal)
    /// end and m = u + c at an outgoing (proximal) one.
    pub(crate) fn end_through(wall: &EndWall, incoming: bool, p: f64, u: f64) -> EndRelation {
        let s = &wall.1;
        let (a, c) = (s.area(p), s.wave_speed(p));
        let m = if incoming { u - c } else { u + c };
        EndRelation {
            sign: if incoming { 1.0 } else { -1.0 },
            q0: a * u - m * a,
            m,
            law: wall.0,
        }
    }

    /// Flow through each end at junction pressure `p`, from the tube law's own A(P).
    fn flows(ends: &[EndRelation], walls: &[EndWall], p: f64) -> Vec<f64> {
        ends.iter().zip(walls).map(|(e, w)| e.q0 + e.m * w.1.area(p)).collect()
    }

    /// The root of the mass balance written with the tube law's A(P), by bisection.
    fn root_by_bisection(ends: &[EndRelation], walls: &[EndWall], wk: &[(f64, f64)]) -> f64 {
        let residual = |p: f64| {
            let q = flows(ends, walls, p);
            let vessels: f64 = ends.iter().zip(&q).map(|(e, q)| e.sign * q).sum();
            vessels - wk.iter().map(|(q0, q1)| q0 + q1 * p).sum::<f64>()
        };
        let (mut lo, mut hi) = (-5_000.0, 40_000.0);
        assert!(residual(lo) > 0.0 && residual(hi) < 0.0, "bracket");
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if residual(mid) > 0.0 { lo = mid } else { hi = mid }
        }
        0.5 * (lo + hi)
    }

    pub(crate) fn table_for(walls: &[EndWall]) -> Option<ReymondTable> {
        matches!(walls[0].0, EndLaw::Reymond { .. }).then(|| ReymondTable::new(reymond_constants()))
    }

    /// The area the junction gives an end at pressure `p` (what the solver writes to the face).
    fn end_area(e: &EndRelation, table: Option<&ReymondTable>, p: f64) -> f64 {
        e.law.area(p, table.map_or(0.0, |t| t.constants().g(p)))
    }

    #[test]
    fn one_to_two_junction_conserves_mass_and_equalises_pressure() {
        for walls in [
            [
                elastic(4e-4, 4e5, 1.5e-3),
                elastic(2.5e-4, 5e5, 1e-3),
                elastic(1.8e-4, 6e5, 8e-4),
            ],
            [reymond(4e-4, 5.0), reymond(2.5e-4, 6.0), reymond(1.8e-4, 7.0)],
        ] {
            // Three ends whose characteristics come from different states: the junction has to
            // find the one pressure at which they balance.
            let ends = [
                end_through(&walls[0], true, 12_000.0, 0.4),
                end_through(&walls[1], false, 11_000.0, 0.3),
                end_through(&walls[2], false, 11_500.0, 0.5),
            ];
            let table = table_for(&walls);
            let p = solve(&ends, &[], 0.0, table.as_ref(), 8_000.0).expect("junction converges");
            let q = flows(&ends, &walls, p);
            let net = q[0] - q[1] - q[2];
            println!("{:?}: P = {p:.6} Pa, Q = {q:?}, mass defect {net:e}", walls[0].0);
            assert!(q.iter().all(|&q| q > 0.0), "flow runs parent -> daughters: {q:?}");
            assert!(net.abs() <= 1e-10 * q[0], "mass defect {net:e} m^3/s of {:e}", q[0]);
            let root = root_by_bisection(&ends, &walls, &[]);
            assert!(
                (p - root).abs() <= 1e-6,
                "P = {p} Pa, root of the mass balance {root} Pa"
            );
            // Every end's face area is the area of its own wall at the one junction pressure.
            for (e, w) in ends.iter().zip(&walls) {
                let p_end = w.1.pressure(end_area(e, table.as_ref(), p));
                assert!((p_end - p).abs() <= 1e-6, "end pressure {p_end} Pa vs junction {p} Pa");
            }
        }
    }

    #[test]
    fn straight_junction_of_identical_vessels_passes_the_characteristic_through() {
        let (p_star, u_star) = (13_000.0, 0.5);
        for wall in [elastic(3e-4, 4e5, 1.2e-3), reymond(3e-4, 5.5)] {
            let walls = [wall, wall];
            let ends = [
                end_through(&wall, true, p_star, u_star),
                end_through(&wall, false, p_star, u_star),
            ];
            let table = table_for(&walls);
            let p = solve(&ends, &[], 0.0, table.as_ref(), 5_000.0).expect("junction converges");
            let (a_star, q_star) = (wall.1.area(p_star), wall.1.area(p_star) * u_star);
            println!("{:?}: P = {p:.9} Pa (state {p_star} Pa)", wall.0);
            assert!((p - p_star).abs() <= 1e-6, "P = {p} Pa, through state {p_star} Pa");
            for e in &ends {
                let a = end_area(e, table.as_ref(), p);
                let q = e.q0 + e.m * a;
                assert!((a / a_star - 1.0).abs() <= 1e-9, "A = {a:e} vs {a_star:e}");
                assert!((q / q_star - 1.0).abs() <= 1e-9, "Q = {q:e} vs {q_star:e}");
            }
        }
    }

    #[test]
    fn terminal_junction_balances_vessel_and_windkessel() {
        // Q_wk = (P - 1330 Pa) / 1.1e8 Pa s/m^3 - 2e-6 m^3/s, affine as the trapezoidal rule gives.
        let wk = [(-1330.0 / 1.1e8 - 2e-6, 1.0 / 1.1e8)];
        for wall in [elastic(2e-5, 8e5, 5e-4), reymond(2e-5, 8.0)] {
            let walls = [wall];
            let ends = [end_through(&wall, true, 10_000.0, 0.3)];
            let table = table_for(&walls);
            let p = solve(&ends, &wk, 0.0, table.as_ref(), 12_000.0).expect("junction converges");
            let q_vessel = flows(&ends, &walls, p)[0];
            let q_wk = wk[0].0 + wk[0].1 * p;
            println!("{:?}: P = {p:.6} Pa, Q vessel {q_vessel:e}, Q wk {q_wk:e}", wall.0);
            assert!(
                q_wk > 0.0 && (q_vessel - q_wk).abs() <= 1e-10 * q_wk,
                "{q_vessel:e} vs {q_wk:e}"
            );
            let root = root_by_bisection(&ends, &walls, &wk);
            assert!((p - root).abs() <= 1e-6, "P = {p} Pa, root {root} Pa");
        }
    }
}
