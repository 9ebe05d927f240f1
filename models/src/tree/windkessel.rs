//! Three-element Windkessel outlets ([`Windkessel`]), the stiffening of a lumped outlet's
//! compliance with its pressure ([`Stiffening`]), and the one rule for rescaling their
//! resistances ([`capped_resistances`]).

use crate::linear::C64;
use crate::tube_law::ReymondConstants;

/// A three-element Windkessel outlet.
#[derive(Debug, Clone, PartialEq)]
pub struct Windkessel {
    /// Index of the vessel at whose distal end it sits.
    pub vessel: usize,
    /// Label.
    pub name: String,
    /// R1, Pa s/m^3.
    pub r1_pa_s_m3: f64,
    /// R2, Pa s/m^3.
    pub r2_pa_s_m3: f64,
    /// C, m^3/Pa (at the stiffening's reference pressure when there is one).
    pub c_m3_pa: f64,
    /// Id (in the full network) of the removed vessel a lumped outlet stands for.
    pub removed_root: Option<u32>,
    /// How C follows the capacitor pressure; `None`: C is constant.
    pub stiffening: Option<Stiffening>,
    /// The removed subtree's pressure wave beyond the three elements; `None`: none.
    pub wave: Option<WaveCorrection>,
}

/// The pressure wave a lumped outlet's three elements miss of the removed subtree (issue 20
/// item 2): the delayed reflections of the removed arteries, which no three-element
/// Windkessel carries.
///
/// The outlet's pressure is P = P_c + R1 Q + s P_w(t), P_w(t) = 2 Re sum_{n=1..N} P_n e^{i n w t}
/// (w = 2 pi / period), with s = the tree's inflow pulse (its RMS about the mean) over the one
/// it was fitted at: the inverse methods' lambda_u, and 1% for the 1%-pulsatility inflow of
/// the linear-limit tests. The harmonics are fitted so that the outlet driven by the
/// flow the removed subtree took in the patient's full tree gives back the pressure at the cut
/// ([`crate::outlet_correction::wave_for`]). It has no mean, so R_T and MAP are untouched.
#[derive(Debug, Clone, PartialEq)]
pub struct WaveCorrection {
    /// The period the harmonics belong to, s (the tree's inflow period).
    pub period_s: f64,
    /// P_1..P_N, Pa.
    pub harmonics: Vec<C64>,
    /// The tree's inflow pulse (RMS about the mean) when it was fitted, m^3/s.
    pub fitted_pulse_m3_s: f64,
}

impl WaveCorrection {
    /// P_w at time `t` (s), Pa, before the inflow scaling.
    pub fn at(&self, t: f64) -> f64 {
        let e1 = C64::from_polar(1.0, 2.0 * std::f64::consts::PI * t / self.period_s);
        let mut e = e1;
        let mut sum = 0.0;
        for p in &self.harmonics {
            sum += (p * e).re;
            e *= e1;
        }
        2.0 * sum
    }

    /// Whether the harmonics belong to a cycle of `period_s` (to 1e-9 of it; never for a NaN).
    pub fn belongs_to(&self, period_s: f64) -> bool {
        (self.period_s - period_s).abs() <= 1e-9 * period_s
    }

    /// The scaling s in a tree whose inflow pulse (RMS about the mean) is `pulse_m3_s`.
    pub fn scale(&self, pulse_m3_s: f64) -> f64 {
        pulse_m3_s / self.fitted_pulse_m3_s
    }

    /// (P_w, dP_w/dt) at time `t` (s), Pa and Pa/s, before the inflow scaling.
    pub fn value_and_rate(&self, t: f64) -> (f64, f64) {
        let w = 2.0 * std::f64::consts::PI / self.period_s;
        let e1 = C64::from_polar(1.0, w * t);
        let mut e = e1;
        let (mut p, mut rate) = (0.0, 0.0);
        for (n, h) in self.harmonics.iter().enumerate() {
            let term = h * e;
            p += term.re;
            rate += (term * C64::new(0.0, (n + 1) as f64 * w)).re;
            e *= e1;
        }
        (2.0 * p, 2.0 * rate)
    }
}

/// A lumped outlet's compliance as a function of its capacitor pressure P_c (issue 20 item 2).
///
/// The removed subtree's compliance is its arteries' walls plus its terminal beds'. The walls
/// follow the tree's Reymond law, dA/dP proportional to g'(P), which falls about 4-fold between
/// 60 and 200 mmHg; the beds' C is constant. So with f the walls' share of C at the reference
/// pressure P_r:
///
/// C(P_c) = C_r [(1 - f) + f g'(P_c) / g'(P_r)],
///
/// and the stored volume above P_r is V(P_c) = C_r [(1 - f)(P_c - P_r) + f (g(P_c) - g(P_r)) /
/// g'(P_r)] in closed form. A constant C cannot carry the systolic stiffening of a stiff,
/// hypertensive patient's removed arteries (measured: the cohort's stiff subjects' SBP 9-39
/// mmHg low, BENCHMARKS.md "What the lumped outlets miss").
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stiffening {
    /// f: the removed arteries' share of C at the reference pressure, in [0, 1].
    pub arterial_fraction: f64,
    /// P_r: the capacitor pressure at which C is the outlet's `c_m3_pa`, Pa.
    pub reference_pressure_pa: f64,
    /// The tree's tube law, whose g' the walls follow.
    pub law: ReymondConstants,
}

impl Stiffening {
    /// C(P_c) / C_r.
    pub fn factor(&self, p_c: f64) -> f64 {
        let f = self.arterial_fraction;
        (1.0 - f) + f * self.law.g_prime(p_c) / self.law.g_prime(self.reference_pressure_pa)
    }

    /// V(P_c) / C_r: the volume stored above the reference pressure per unit C_r, Pa.
    pub fn charge(&self, p_c: f64) -> f64 {
        let (f, pr) = (self.arterial_fraction, self.reference_pressure_pa);
        (1.0 - f) * (p_c - pr) + f * (self.law.g(p_c) - self.law.g(pr)) / self.law.g_prime(pr)
    }

    /// (V(b) - V(a)) / (b - a) / C_r, the secant of [`Stiffening::charge`]; the factor at the
    /// midpoint when the two (nearly) coincide.
    pub fn secant_factor(&self, a: f64, b: f64) -> f64 {
        // Below this pressure difference (Pa) the secant loses digits to cancellation and
        // equals the tangent to O(|b - a|).
        const TANGENT_BELOW_PA: f64 = 1e-3;
        if (b - a).abs() < TANGENT_BELOW_PA {
            self.factor(0.5 * (a + b))
        } else {
            (self.charge(b) - self.charge(a)) / (b - a)
        }
    }
}

impl Windkessel {
    /// Total resistance R_T = R1 + R2.
    pub fn total_resistance(&self) -> f64 {
        self.r1_pa_s_m3 + self.r2_pa_s_m3
    }

    /// The compliance at capacitor pressure `p_c` (Pa), m^3/Pa.
    pub fn compliance_at(&self, p_c: f64) -> f64 {
        self.c_m3_pa * self.stiffening.map_or(1.0, |s| s.factor(p_c))
    }

    /// The outlet linearised about a steady state at inlet pressure `p_mean` (Pa): C taken at
    /// that state's capacitor pressure, P - R1 (P - P_out) / R_T, and constant (what the
    /// frequency-domain network sees).
    pub fn linearised(&self, p_mean: f64, p_out: f64) -> Windkessel {
        let p_c = p_mean - self.r1_pa_s_m3 * (p_mean - p_out) / self.total_resistance();
        Windkessel {
            c_m3_pa: self.compliance_at(p_c),
            stiffening: None,
            ..self.clone()
        }
    }

    /// Input impedance of the outlet at angular frequency `omega` (rad/s), as (re, im) in
    /// Pa s/m^3: Z = R1 + R2 / (1 + i omega R2 C), with C at the reference pressure (see
    /// [`Windkessel::linearised`] for a stiffening outlet).
    pub fn impedance(&self, omega: f64) -> (f64, f64) {
        let wrc = omega * self.r2_pa_s_m3 * self.c_m3_pa;
        let den = 1.0 + wrc * wrc;
        (self.r1_pa_s_m3 + self.r2_pa_s_m3 / den, -self.r2_pa_s_m3 * wrc / den)
    }
}

/// R1 of a rescaled Windkessel is capped at this fraction of its R_T (as in the source data),
/// so that R2 stays positive.
pub const R1_CAP_FRACTION: f64 = 0.9;

/// (R1, R2) of a Windkessel whose total resistance becomes `total` and whose R1 would become
/// `r1` (Pa s/m^3): R1 capped at [`R1_CAP_FRACTION`] of the total, R2 the rest. The one place
/// of this rule for every f64 rescaling (patient scaling, truncation, the classical inverse).
pub fn capped_resistances(r1: f64, total: f64) -> (f64, f64) {
    let r1 = r1.min(R1_CAP_FRACTION * total);
    (r1, total - r1)
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::units::mmhg_to_pa;

    /// A stiffening with arterial fraction `f` about 95 mmHg, on Reymond's published law.
    pub(crate) fn stiffening_with(f: f64) -> Stiffening {
        Stiffening {
            arterial_fraction: f,
            reference_pressure_pa: mmhg_to_pa(95.0),
            law: ReymondConstants {
                a: 0.4,
                b: 5.0,
                p_m_pa: mmhg_to_pa(20.0),
                p_w_pa: mmhg_to_pa(30.0),
                p_ref_pa: mmhg_to_pa(100.0),
            },
        }
    }

    fn stiffening() -> Stiffening {
        stiffening_with(0.6)
    }

    /// C is the stored C at P_r, (1 - f) + f a / g'(P_r) at very high pressure where the walls'
    /// g' falls to a, and the charge is the integral of the factor (central differences).
    #[test]
    fn stiffening_factor_and_charge() {
        let s = stiffening();
        assert_eq!(s.factor(s.reference_pressure_pa), 1.0);
        assert_eq!(s.charge(s.reference_pressure_pa), 0.0);
        let g_r = s.law.g_prime(s.reference_pressure_pa);
        let high = s.factor(1e9);
        assert!((high - (0.4 + 0.6 * 0.4 / g_r)).abs() < 1e-9, "{high}");
        // Stiffer in systole, softer in diastole.
        assert!(s.factor(mmhg_to_pa(180.0)) < 0.75 && s.factor(mmhg_to_pa(60.0)) > 1.4);
        for p_mmhg in [40.0, 80.0, 120.0, 200.0] {
            let (p, h) = (mmhg_to_pa(p_mmhg), 1.0);
            let dv = (s.charge(p + h) - s.charge(p - h)) / (2.0 * h);
            assert!(
                (dv / s.factor(p) - 1.0).abs() < 1e-8,
                "{p_mmhg}: {dv} vs {}",
                s.factor(p)
            );
        }
        // The secant over a wide range is the mean factor; over a tiny one, the tangent.
        let (a, b) = (mmhg_to_pa(70.0), mmhg_to_pa(150.0));
        let mean = (0..10_000)
            .map(|k| s.factor(a + (k as f64 + 0.5) / 10_000.0 * (b - a)))
            .sum::<f64>()
            / 10_000.0;
        assert!((s.secant_factor(a, b) / mean - 1.0).abs() < 1e-8);
        assert!((s.secant_factor(a, a + 1e-4) / s.factor(a) - 1.0).abs() < 1e-7);
    }

    /// The linearised outlet takes C at the steady capacitor pressure and is constant.
    #[test]
    fn linearised_outlet_takes_c_at_the_mean_capacitor_pressure() {
        let w = Windkessel {
            vessel: 0,
            name: String::new(),
            r1_pa_s_m3: 2e8,
            r2_pa_s_m3: 1.8e9,
            c_m3_pa: 1e-9,
            removed_root: Some(27),
            stiffening: Some(stiffening()),
            wave: None,
        };
        let (p, p_out) = (mmhg_to_pa(120.0), 700.0);
        let lin = w.linearised(p, p_out);
        let p_c = p - 0.1 * (p - p_out);
        assert!(lin.stiffening.is_none());
        assert!((lin.c_m3_pa / (1e-9 * stiffening().factor(p_c)) - 1.0).abs() < 1e-12);
        assert!(lin.c_m3_pa < w.c_m3_pa);
        let constant = Windkessel { stiffening: None, ..w };
        assert_eq!(constant.linearised(p, p_out), constant);
    }
}
