//! The fit of a lumped outlet's [`WaveCorrection`]: what its three elements miss of the
//! pressure at the cut, harmonic by harmonic (issue 20 item 2).
//!
//! The fitted outlet (R1, R2 and a constant or stiffening C) is driven by the flow the removed
//! subtree took in the patient's full tree, Q(t) from the cut's harmonics; its periodic
//! pressure P_wk(t) = P_c(t) + R1 Q(t) is found by integrating C(P_c) dP_c/dt = Q - (P_c -
//! P_out) / R2 (RK4, 1024 steps a cycle) until a cycle repeats. The wave's
//! harmonics are P_n - P_wk,n: the outlet with it, driven by that flow, gives back the cut's
//! pressure to [`crate::outlet_fit::FIT_HARMONICS`] harmonics.

use crate::linear::C64;
use crate::outlet_fit::{CutSpectrum, FIT_HARMONICS};
use crate::tree::{WaveCorrection, Windkessel};

/// RK4 steps per cycle of the driven outlet.
const STEPS_PER_CYCLE: usize = 1024;

/// Cycles at most before the driven outlet is taken as periodic.
const MAX_CYCLES: usize = 400;

/// Cycle-to-cycle change of the capacitor pressure at which the driven outlet is periodic, Pa.
const PERIODIC_PA: f64 = 1e-7;

/// The wave correction of outlet `w` (R1, R2, C and its stiffening already fitted) to the
/// cut's spectrum over a cycle of `period_s`, with venous pressure `p_out` (Pa), in a tree whose
/// inflow pulse (RMS about the mean) is `pulse_m3_s`.
pub fn wave_for(w: &Windkessel, cut: &CutSpectrum, period_s: f64, p_out: f64, pulse_m3_s: f64) -> WaveCorrection {
    let omega = 2.0 * std::f64::consts::PI / period_s;
    let q_at = |t: f64| {
        cut.q[0].re
            + (1..=FIT_HARMONICS)
                .map(|n| 2.0 * (cut.q[n] * C64::from_polar(1.0, n as f64 * omega * t)).re)
                .sum::<f64>()
    };
    let (r1, r2) = (w.r1_pa_s_m3, w.r2_pa_s_m3);
    let rate = |t: f64, p_c: f64| (q_at(t) - (p_c - p_out) / r2) / w.compliance_at(p_c);
    let h = period_s / STEPS_PER_CYCLE as f64;
    // Start at the mean capacitor pressure.
    let mut p_c = p_out + r2 * cut.q[0].re;
    let mut samples = vec![0.0; STEPS_PER_CYCLE];
    for _ in 0..MAX_CYCLES {
        let start = p_c;
        for (k, s) in samples.iter_mut().enumerate() {
            let t = k as f64 * h;
            *s = p_c + r1 * q_at(t);
            let k1 = rate(t, p_c);
            let k2 = rate(t + 0.5 * h, p_c + 0.5 * h * k1);
            let k3 = rate(t + 0.5 * h, p_c + 0.5 * h * k2);
            let k4 = rate(t + h, p_c + h * k3);
            p_c += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        }
        if (p_c - start).abs() < PERIODIC_PA {
            break;
        }
    }
    let m = STEPS_PER_CYCLE as f64;
    let harmonics = (1..=FIT_HARMONICS)
        .map(|n| {
            let p_wk: C64 = samples
                .iter()
                .enumerate()
                .map(|(k, &v)| v * C64::from_polar(1.0, -2.0 * std::f64::consts::PI * (n * k) as f64 / m))
                .sum::<C64>()
                / m;
            cut.p[n] - p_wk
        })
        .collect();
    WaveCorrection {
        period_s,
        harmonics,
        fitted_pulse_m3_s: pulse_m3_s,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A cut whose pressure is a constant-C outlet's response to its flow plus a known wave
    /// gives back that wave, harmonic by harmonic; with the outlet's own response alone, none.
    #[test]
    fn the_wave_is_what_the_three_elements_miss() {
        let w = Windkessel {
            vessel: 0,
            name: "test".into(),
            r1_pa_s_m3: 2.0e7,
            r2_pa_s_m3: 1.8e8,
            c_m3_pa: 4.0e-9,
            removed_root: Some(27),
            stiffening: None,
            wave: None,
        };
        let (period, p_out) = (0.9, 600.0);
        let omega = 2.0 * std::f64::consts::PI / period;
        let q: Vec<C64> = (0..=FIT_HARMONICS)
            .map(|n| C64::from_polar(4e-5 * 0.7f64.powi(n as i32), 0.9 * n as f64))
            .collect();
        let extra: Vec<C64> = (1..=FIT_HARMONICS)
            .map(|n| C64::from_polar(150.0 / n as f64, -0.4 * n as f64))
            .collect();
        let own = |n: usize| {
            let (zr, zi) = w.impedance(n as f64 * omega);
            q[n] * C64::new(zr, zi)
        };
        let p0 = C64::new(p_out + w.total_resistance() * q[0].re, 0.0);
        let cut = |with: bool| CutSpectrum {
            p: std::iter::once(p0)
                .chain((1..=FIT_HARMONICS).map(|n| own(n) + if with { extra[n - 1] } else { C64::default() }))
                .collect(),
            q: q.clone(),
        };
        let inflow = 9e-5;
        let wave = wave_for(&w, &cut(true), period, p_out, inflow);
        assert_eq!((wave.period_s, wave.fitted_pulse_m3_s), (period, inflow));
        assert_eq!(wave.harmonics.len(), FIT_HARMONICS);
        for (got, want) in wave.harmonics.iter().zip(&extra) {
            assert!((got - want).norm() < 1e-6 * want.norm().max(1.0), "{got} vs {want}");
        }
        let none = wave_for(&w, &cut(false), period, p_out, inflow);
        assert!(none.harmonics.iter().all(|h| h.norm() < 1e-4), "{:?}", none.harmonics);
        // The wave's value and rate at a time are its harmonics' synthesis and derivative.
        let t = 0.31;
        let (v, r) = wave.value_and_rate(t);
        let h = 1e-6;
        assert!((v - wave.at(t)).abs() < 1e-9);
        assert!((r - (wave.at(t + h) - wave.at(t - h)) / (2.0 * h)).abs() < 1e-4 * r.abs().max(1.0));
    }
}
