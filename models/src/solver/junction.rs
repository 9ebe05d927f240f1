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
fn newton(residual: impl Fn(f64) -> (f64, f64), guess: f64) -> Option<f64> {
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
