//! The fit of one lumped outlet to what flows into the subtree it stands for: R_T from the
//! means, R1 and C from the in-situ impedance, and for a stiffening outlet (C = C(P_c),
//! [`crate::tree::Stiffening`]) its reference pressure, arterial fraction and C_r.
//!
//! Impedance fit (constant C): R1 and C (R1 + R2 = R_T held) minimise the impedance misfit over
//! the first [`FIT_HARMONICS`] harmonics weighted by n^2 |Q_n|^2, i.e. the error each harmonic
//! would make in dP/dt, which sets the systolic peak; Nelder-Mead (argmin). R1 is kept within a
//! factor 2 of the removed root's characteristic impedance rho c / A.
//!
//! Stiffening outlet (C = C_r [(1 - f) + f g'(P_c) / g'(P_r)]): P_r is the mean capacitor
//! pressure P_c = P - R1 Q at the fitted R1, f the removed subtree's arterial share of
//! compliance there, and C_r the fitted constant C over the secant factor of C(P_c) between
//! the cycle's lowest and highest P_c, so that the outlet stores the same pulse volume as the
//! fitted constant C. Linear theory (`crate::linear`) takes C at the mean P_c, which is C_r:
//! the small-pulse limit of the stiffening outlet, not the fitted constant C. Tried and not kept: the tangent C at the mean (diastolic pressure of the
//! unscaled `reymond8` 0.1 mmHg higher), and R1 and C_r refitted in the time domain with the
//! nonlinear outlet driven by the cut's flow (the cohort's worst central SBP -3.1 against
//! -2.2), and C_r = the removed subtree's static compliance at P_r (the stiff subjects' SBP
//! 27 mmHg low: the in-situ C of a stiff subtree is well below its static one; BENCHMARKS.md).

use argmin::core::{CostFunction, Executor, State};
use argmin::solver::neldermead::NelderMead;

use crate::TreeError;
use crate::linear::C64;
use crate::tree::{LawKind, Stiffening, Tree};
use crate::tube_law::TubeLaw;

/// Harmonics used for the R1, C fit.
pub const FIT_HARMONICS: usize = 15;

/// Samples per cycle of the capacitor pressure synthesised from the cut's harmonics.
const CYCLE_SAMPLES: usize = 512;

/// Whether a lumped outlet's C follows its pressure.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutletCompliance {
    /// Constant C (the three-element Windkessel of the paper).
    Constant,
    /// The removed arteries' share of C stiffens with the tree's Reymond law
    /// ([`crate::tree::Stiffening`]; the default of `hemopinn truncate`, of the built-in
    /// `reymond8` and of every patient's): f is the removed subtree's arterial share of
    /// compliance at the outlet's mean capacitor pressure, which is its reference pressure. A
    /// constant C for a tree with another tube law.
    Stiffening,
}

/// One fitted outlet.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FittedOutlet {
    /// R_T = (mean P - P_out) / mean Q, Pa s/m^3.
    pub r_total: f64,
    /// R1, Pa s/m^3.
    pub r1: f64,
    /// C (at the stiffening's reference pressure when there is one), m^3/Pa.
    pub c: f64,
    /// How C follows P_c; `None`: constant.
    pub stiffening: Option<Stiffening>,
    /// Relative weighted RMS misfit of the constant-C fit's impedance.
    pub misfit: f64,
}

/// A cut's periodic pressure and flow as harmonics 0..=[`FIT_HARMONICS`] (x(t) = x_0 + 2 Re
/// sum x_n e^{i n w t}), Pa and m^3/s.
#[derive(Debug, Clone, PartialEq)]
pub struct CutSpectrum {
    /// Pressure at the cut.
    pub p: Vec<C64>,
    /// Flow into the removed root.
    pub q: Vec<C64>,
}

impl CutSpectrum {
    /// The spectrum of one cycle of samples (uniform in time).
    pub fn of_samples(p: &[f64], q: &[f64]) -> Self {
        Self {
            p: dft(p, FIT_HARMONICS),
            q: dft(q, FIT_HARMONICS),
        }
    }
}

/// Harmonics c_0..c_n of a periodic sampled signal (x(t) = c_0 + 2 Re sum c_k e^{i k w t}).
fn dft(x: &[f64], harmonics: usize) -> Vec<C64> {
    let m = x.len();
    (0..=harmonics)
        .map(|n| {
            x.iter()
                .enumerate()
                .map(|(i, &v)| v * C64::from_polar(1.0, -2.0 * std::f64::consts::PI * (n * i) as f64 / m as f64))
                .sum::<C64>()
                / m as f64
        })
        .collect()
}

/// The signal of harmonics `c` at `samples` uniform points over one cycle.
fn synthesise(c: &[C64], samples: usize) -> Vec<f64> {
    (0..samples)
        .map(|k| {
            let phase = 2.0 * std::f64::consts::PI * k as f64 / samples as f64;
            c[0].re
                + (1..c.len())
                    .map(|n| 2.0 * (c[n] * C64::from_polar(1.0, n as f64 * phase)).re)
                    .sum::<f64>()
        })
        .collect()
}

/// Fits the outlet for removed root `root` (vessel index in `tree`, the full network) to the
/// cut's spectrum over a cycle of `period_s`. A cut without a positive mean flow, or whose flow
/// does not pulsate at every fitted harmonic, gives no outlet: an error naming it.
pub fn fit_outlet(
    tree: &Tree,
    root: usize,
    cut: &CutSpectrum,
    period_s: f64,
    compliance: OutletCompliance,
) -> Result<FittedOutlet, TreeError> {
    let item = || {
        format!(
            "lumped outlet for removed vessel {} of {}",
            tree.vessels[root].id, tree.id
        )
    };
    let bad = |field, value, expected| {
        Err(TreeError::Value {
            item: item(),
            field,
            value,
            expected,
        })
    };
    let positive = |x: f64| x.is_finite() && x > 0.0;
    let pulsatile = "the cut's flow must pulsate at each of its first 15 harmonics for R1 and C to be fitted";
    if cut.p.len() <= FIT_HARMONICS || cut.q.len() <= FIT_HARMONICS {
        return bad("harmonics", cut.q.len().min(cut.p.len()) as f64, pulsatile);
    }
    let r_total = (cut.p[0].re - tree.venous_pressure_pa) / cut.q[0].re;
    if !positive(r_total) {
        return bad(
            "r_total",
            r_total,
            "the cut must carry a positive mean flow into the removed root",
        );
    }
    if let Some(q) = cut.q[1..=FIT_HARMONICS]
        .iter()
        .chain(&cut.p[1..=FIT_HARMONICS])
        .map(|x| x.norm())
        .find(|m| !positive(*m))
    {
        return bad("harmonics", q, pulsatile);
    }
    let fit = fit_unchecked(tree, root, cut, period_s, compliance);
    if !(positive(fit.r1) && fit.misfit.is_finite()) {
        return bad("r1_pa_s_m3", fit.r1, pulsatile);
    }
    if !positive(fit.c) {
        return bad("c_m3_pa", fit.c, pulsatile);
    }
    if let Some(st) = fit.stiffening
        && !(0.0..=1.0).contains(&st.arterial_fraction)
    {
        return bad(
            "stiffening.arterial_fraction",
            st.arterial_fraction,
            "the removed subtree must have compliance at the outlet's mean pressure",
        );
    }
    Ok(fit)
}

/// [`fit_outlet`] before its result is checked.
fn fit_unchecked(
    tree: &Tree,
    root: usize,
    cut: &CutSpectrum,
    period_s: f64,
    compliance: OutletCompliance,
) -> FittedOutlet {
    let p_out = tree.venous_pressure_pa;
    let (p_hat, q_hat) = (&cut.p, &cut.q);
    let r_total = (p_hat[0].re - p_out) / q_hat[0].re;
    let omega = 2.0 * std::f64::consts::PI / period_s;
    let omegas: Vec<f64> = (1..=FIT_HARMONICS).map(|n| n as f64 * omega).collect();
    let z: Vec<C64> = (1..=FIT_HARMONICS).map(|n| p_hat[n] / q_hat[n]).collect();
    let w: Vec<f64> = (1..=FIT_HARMONICS)
        .map(|n| q_hat[n].norm_sqr() * (n * n) as f64)
        .collect();
    // Starting values: R1 = rho c / A at the removed root, C from the impedance at the first
    // harmonic, |Z(w1)| ~ R_T / sqrt(1 + (w1 R2 C)^2).
    let s = tree.section(root, 0.0);
    let z_root = s.characteristic_impedance(p_hat[0].re).min(0.5 * r_total);
    let c0 = {
        let ratio = (r_total / z[0].norm()).powi(2) - 1.0;
        (ratio.max(1e-6).sqrt() / (omegas[0] * (r_total - z_root))).max(1e-14)
    };
    let linear = ImpedanceFit {
        omegas: &omegas,
        z: &z,
        w: &w,
        r_total,
        z_root,
        c0,
    };
    let (best, misfit) = minimise(linear, vec![0.0, 0.0], 0.5);
    let (r1, c) = linear.params(&best);
    let law = match (compliance, tree.law) {
        (OutletCompliance::Stiffening, LawKind::Reymond(law)) => law,
        _ => {
            return FittedOutlet {
                r_total,
                r1,
                c,
                stiffening: None,
                misfit,
            };
        }
    };
    // The capacitor pressure over the cycle, P_c = P - R1 Q.
    let p_c = synthesise(
        &p_hat.iter().zip(q_hat).map(|(p, q)| p - q * r1).collect::<Vec<_>>(),
        CYCLE_SAMPLES,
    );
    let p_r = p_c.iter().sum::<f64>() / p_c.len() as f64;
    let (lo, hi) = p_c.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
        (lo.min(v), hi.max(v))
    });
    let st = Stiffening {
        arterial_fraction: tree.subtree_compliance(root, p_r).arterial_fraction(),
        reference_pressure_pa: p_r,
        law,
    };
    FittedOutlet {
        r_total,
        r1,
        c: c / st.secant_factor(lo, hi),
        stiffening: Some(st),
        misfit,
    }
}

/// Nelder-Mead from `start` with a simplex of size `step`: the best parameters and cost.
fn minimise(problem: ImpedanceFit, start: Vec<f64>, step: f64) -> (Vec<f64>, f64) {
    let simplex = vec![
        start.clone(),
        vec![start[0] + step, start[1]],
        vec![start[0], start[1] + step],
    ];
    let solver = NelderMead::new(simplex)
        .with_sd_tolerance(1e-12)
        .expect("valid tolerance");
    let res = Executor::new(problem, solver)
        .configure(|s| s.max_iters(2000))
        .run()
        .expect("Nelder-Mead on a finite cost does not fail");
    let best = res.state().get_best_param().cloned().unwrap_or(start);
    let cost = res.state().get_best_cost();
    (best, cost)
}

/// The constant-C fit to the in-situ impedance.
#[derive(Clone, Copy)]
struct ImpedanceFit<'a> {
    omegas: &'a [f64],
    z: &'a [C64],
    w: &'a [f64],
    r_total: f64,
    /// Characteristic impedance rho c / A of the removed root (capped at R_T / 2).
    z_root: f64,
    c0: f64,
}

impl ImpedanceFit<'_> {
    /// R1 = z_root 2^tanh(th0) stays within [z_root / 2, 2 z_root] (and below R_T / 2): an
    /// outlet whose R1 strays far from the removed root's characteristic impedance reflects
    /// high frequencies that the removed branch does not (seen for the vertebral cut, where the
    /// unconstrained fit drives R1 to 0).
    fn params(&self, th: &[f64]) -> (f64, f64) {
        let r1 = (self.z_root * 2f64.powf(th[0].tanh())).min(0.5 * self.r_total);
        (r1, self.c0 * th[1].exp())
    }
    fn misfit(&self, th: &[f64]) -> f64 {
        let (r1, c) = self.params(th);
        let r2 = self.r_total - r1;
        let (mut num, mut den) = (0.0, 0.0);
        for ((&om, &z), &w) in self.omegas.iter().zip(self.z).zip(self.w) {
            let zw = C64::new(r1, 0.0) + C64::new(r2, 0.0) / C64::new(1.0, om * r2 * c);
            num += w * (zw - z).norm_sqr();
            den += w * z.norm_sqr();
        }
        (num / den).sqrt()
    }
}

impl CostFunction for ImpedanceFit<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, th: &Self::Param) -> Result<f64, argmin::core::Error> {
        Ok(self.misfit(th))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tree::Windkessel;

    /// A cut whose flow meets an exact WK3 (R1 = 1.3 rho c / A of the root, so inside the
    /// fit's bounds): the fit recovers R_T, R1 and C; with stiffening, P_r is the mean
    /// capacitor pressure, f the subtree's arterial share there, and C_r times the pulse
    /// secant is the fitted constant C.
    #[test]
    fn fit_recovers_a_known_windkessel() {
        let tree = Tree::named_or_file("reymond96").unwrap();
        let root = tree.vessel_index(27).unwrap();
        let period = 0.9;
        let p_mean = 12500.0;
        let z_root = tree.section(root, 0.0).characteristic_impedance(p_mean);
        let truth = Windkessel {
            vessel: root,
            name: String::new(),
            r1_pa_s_m3: 1.3 * z_root,
            r2_pa_s_m3: 11.0 * z_root,
            c_m3_pa: 4e-9,
            removed_root: Some(27),
            stiffening: None,
            wave: None,
        };
        let q: Vec<C64> = (0..=FIT_HARMONICS)
            .map(|n| C64::from_polar(6e-5 * 0.6f64.powi(n as i32), 0.7 * n as f64))
            .collect();
        let p: Vec<C64> = q
            .iter()
            .enumerate()
            .map(|(n, &qn)| {
                if n == 0 {
                    C64::new(tree.venous_pressure_pa + truth.total_resistance() * qn.re, 0.0)
                } else {
                    let (zr, zi) = truth.impedance(2.0 * std::f64::consts::PI * n as f64 / period);
                    C64::new(zr, zi) * qn
                }
            })
            .collect();
        let cut = CutSpectrum { p, q };
        let fit = fit_outlet(&tree, root, &cut, period, OutletCompliance::Constant).unwrap();
        let rel = |a: f64, b: f64| (a / b - 1.0).abs();
        assert!(rel(fit.r_total, truth.total_resistance()) < 1e-12);
        assert!(
            rel(fit.r1, truth.r1_pa_s_m3) < 1e-5,
            "R1 {} vs {}",
            fit.r1,
            truth.r1_pa_s_m3
        );
        assert!(rel(fit.c, truth.c_m3_pa) < 1e-5, "C {} vs {}", fit.c, truth.c_m3_pa);
        assert!(fit.misfit < 1e-6 && fit.stiffening.is_none());
        let stiff = fit_outlet(&tree, root, &cut, period, OutletCompliance::Stiffening).unwrap();
        let st = stiff.stiffening.expect("a Reymond tree's outlet stiffens");
        assert_eq!((stiff.r1, stiff.r_total), (fit.r1, fit.r_total));
        let p_c = synthesise(
            &cut.p
                .iter()
                .zip(&cut.q)
                .map(|(p, q)| p - q * fit.r1)
                .collect::<Vec<_>>(),
            CYCLE_SAMPLES,
        );
        let mean = p_c.iter().sum::<f64>() / p_c.len() as f64;
        assert!((st.reference_pressure_pa - mean).abs() < 1e-9 * mean);
        let f = tree.subtree_compliance(root, mean).arterial_fraction();
        assert!(f > 0.0 && f < 1.0 && st.arterial_fraction == f);
        let (lo, hi) = p_c.iter().fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
        assert!(rel(stiff.c * st.secant_factor(lo, hi), fit.c) < 1e-12);
    }

    /// A cut whose flow does not pulsate at one harmonic, or flows backwards on average, is
    /// an error naming the outlet and the field, not a tree with NaN outlets.
    #[test]
    fn a_cut_that_cannot_be_fitted_is_a_clear_error() {
        let tree = Tree::named_or_file("reymond96").unwrap();
        let root = tree.vessel_index(27).unwrap();
        let q: Vec<C64> = (0..=FIT_HARMONICS)
            .map(|n| C64::new(6e-5 * 0.6f64.powi(n as i32), 0.0))
            .collect();
        let p: Vec<C64> = q.iter().map(|&qn| qn * 2e8).collect();
        let mut still = CutSpectrum {
            p: p.clone(),
            q: q.clone(),
        };
        still.q[3] = C64::new(0.0, 0.0);
        let e = fit_outlet(&tree, root, &still, 1.0, OutletCompliance::Stiffening)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("removed vessel 27") && e.contains("harmonics") && e.contains("pulsate"),
            "{e}"
        );
        let mut backwards = CutSpectrum { p, q };
        backwards.q[0] = -backwards.q[0];
        let e = fit_outlet(&tree, root, &backwards, 1.0, OutletCompliance::Constant)
            .unwrap_err()
            .to_string();
        assert!(e.contains("r_total") && e.contains("positive mean flow"), "{e}");
    }
}
