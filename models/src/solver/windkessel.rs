//! Three-element Windkessel outlet: R1 in series with (R2 parallel C), draining to the venous
//! pressure P_out. Its ODE, C dP_c/dt = Q - (P_c - P_out)/R2 with P = P_c + R1 Q, is the
//! paper's eq. (p4:wk3) written for the capacitor pressure, which is better conditioned; in
//! steady state it gives Q = (P - P_out)/(R1 + R2).
//!
//! The solver advances it with the trapezoidal rule between half steps, which is second order
//! and makes the outlet flow an affine function of the junction pressure.

use crate::tree::Windkessel;

/// Discrete state of one outlet (values at the latest half step).
#[derive(Debug, Clone, Copy)]
pub(crate) struct WindkesselState {
    /// Capacitor pressure, Pa.
    pub p_c: f64,
    /// Flow through R1, m^3/s.
    pub q: f64,
}

/// Q = q0 + q1 P for the coming half step (trapezoidal rule over dt).
pub(crate) fn affine_flow(w: &Windkessel, s: &WindkesselState, dt: f64, p_out: f64) -> (f64, f64) {
    let (r1, r2, c) = (w.r1_pa_s_m3, w.r2_pa_s_m3, w.c_m3_pa);
    let d = c / dt + 0.5 / r1 + 0.5 / r2;
    let k0 = c * s.p_c / dt + 0.5 * s.q - 0.5 * s.p_c / r2 + p_out / r2;
    // P_c+ = (k0 + P / (2 R1)) / d ; Q = (P - P_c+) / R1.
    (-k0 / (d * r1), (1.0 - 0.5 / (r1 * d)) / r1)
}

/// Advances the state once the junction pressure `p` of the new half step is known.
pub(crate) fn advance(w: &Windkessel, s: &mut WindkesselState, dt: f64, p_out: f64, p: f64) -> f64 {
    let (q0, q1) = affine_flow(w, s, dt, p_out);
    let q = q0 + q1 * p;
    s.p_c = p - w.r1_pa_s_m3 * q;
    s.q = q;
    q
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wk() -> Windkessel {
        Windkessel {
            vessel: 0,
            name: String::new(),
            r1_pa_s_m3: 1.2e8,
            r2_pa_s_m3: 1.1e9,
            c_m3_pa: 1.0e-9,
            removed_root: None,
        }
    }

    #[test]
    fn steady_flow_is_pressure_over_total_resistance() {
        let w = wk();
        let p_out = 500.0;
        let p = 12000.0;
        let mut s = WindkesselState { p_c: p_out, q: 0.0 };
        for _ in 0..200_000 {
            advance(&w, &mut s, 1e-4, p_out, p);
        }
        let expected = (p - p_out) / w.total_resistance();
        assert!((s.q - expected).abs() < 1e-9 * expected, "{} vs {}", s.q, expected);
    }

    #[test]
    fn single_harmonic_matches_analytic_impedance() {
        // Drive with P = P0 sin(w t); after the transient, Q's amplitude and phase give Z.
        let w = wk();
        let (p0, omega, dt) = (1000.0, 2.0 * std::f64::consts::PI * 3.0, 2e-5);
        let mut s = WindkesselState { p_c: 0.0, q: 0.0 };
        let n_period = (2.0 * std::f64::consts::PI / omega / dt).round() as usize;
        let (mut qs, mut qc) = (0.0, 0.0);
        for n in 0..40 * n_period {
            let t = (n as f64 + 1.0) * dt;
            let q = advance(&w, &mut s, dt, 0.0, p0 * (omega * t).sin());
            if n >= 39 * n_period {
                qs += q * (omega * t).sin();
                qc += q * (omega * t).cos();
            }
        }
        // Q = (2/N) sum q e^{-i w t} as complex amplitude relative to P = p0 sin -> P phasor p0 (-i).
        let (qs, qc) = (2.0 * qs / n_period as f64, 2.0 * qc / n_period as f64);
        // q(t) = qs sin + qc cos  <=> phasor Q = qc - i qs ; P phasor = -i p0.
        let (qr, qi) = (qc, -qs);
        let (pr, pi) = (0.0, -p0);
        let den = qr * qr + qi * qi;
        let zr = (pr * qr + pi * qi) / den;
        let zi = (pi * qr - pr * qi) / den;
        let (er, ei) = w.impedance(omega);
        let mag = (er * er + ei * ei).sqrt();
        assert!(
            ((zr - er).powi(2) + (zi - ei).powi(2)).sqrt() < 1e-4 * mag,
            "Z = {zr}+{zi}i vs {er}+{ei}i"
        );
    }
}
