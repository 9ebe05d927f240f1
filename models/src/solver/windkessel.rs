//! Three-element Windkessel outlet: R1 in series with (R2 parallel C), draining to the venous
//! pressure P_out. Its ODE, C dP_c/dt = Q - (P_c - P_out)/R2 with P = P_c + R1 Q, is the
//! paper's eq. (p4:wk3) written for the capacitor pressure, which is better conditioned; in
//! steady state it gives Q = (P - P_out)/(R1 + R2).
//!
//! The solver advances it with the trapezoidal rule between half steps, which is second order
//! and makes the outlet flow an affine function of the junction pressure. A stiffening outlet
//! (C = C(P_c), [`crate::tree::Stiffening`]) charges by the stored volume, dV(P_c)/dt = Q -
//! (P_c - P_out)/R2: over a step its C is the secant of V between P_c and P_c extrapolated
//! with the last step's rate, so the flow stays affine in the junction pressure (mass balances
//! at the node exactly) and the charge follows V to O(dt^3) per step.

use crate::tree::Windkessel;

/// Discrete state of one outlet (values at the latest half step).
#[derive(Debug, Clone, Copy)]
pub(crate) struct WindkesselState {
    /// Capacitor pressure, Pa.
    pub p_c: f64,
    /// Flow through R1, m^3/s.
    pub q: f64,
    /// dP_c/dt over the last step, Pa/s (kept for a stiffening outlet only, else 0).
    pub rate: f64,
}

/// The compliance for the coming step of `dt` from state `s`, m^3/Pa.
fn step_compliance(w: &Windkessel, s: &WindkesselState, dt: f64) -> f64 {
    match &w.stiffening {
        None => w.c_m3_pa,
        Some(st) => w.c_m3_pa * st.secant_factor(s.p_c, s.p_c + s.rate * dt),
    }
}

/// Q = q0 + q1 P for the coming half step (trapezoidal rule over dt).
pub(crate) fn affine_flow(w: &Windkessel, s: &WindkesselState, dt: f64, p_out: f64) -> (f64, f64) {
    let (r1, r2, c) = (w.r1_pa_s_m3, w.r2_pa_s_m3, step_compliance(w, s, dt));
    let d = c / dt + 0.5 / r1 + 0.5 / r2;
    let k0 = c * s.p_c / dt + 0.5 * s.q - 0.5 * s.p_c / r2 + p_out / r2;
    // P_c+ = (k0 + P / (2 R1)) / d ; Q = (P - P_c+) / R1.
    (-k0 / (d * r1), (1.0 - 0.5 / (r1 * d)) / r1)
}

/// Advances the state once the junction pressure `p` of the new half step is known.
pub(crate) fn advance(w: &Windkessel, s: &mut WindkesselState, dt: f64, p_out: f64, p: f64) -> f64 {
    let (q0, q1) = affine_flow(w, s, dt, p_out);
    let q = q0 + q1 * p;
    let p_c = p - w.r1_pa_s_m3 * q;
    if w.stiffening.is_some() {
        s.rate = (p_c - s.p_c) / dt;
    }
    s.p_c = p_c;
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
            stiffening: None,
            wave: None,
        }
    }

    #[test]
    fn steady_flow_is_pressure_over_total_resistance() {
        let w = wk();
        let p_out = 500.0;
        let p = 12000.0;
        let mut s = WindkesselState {
            p_c: p_out,
            q: 0.0,
            rate: 0.0,
        };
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
        let mut s = WindkesselState {
            p_c: 0.0,
            q: 0.0,
            rate: 0.0,
        };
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

    /// A stiffening outlet driven far from its reference pressure (60-140 mmHg at 1.25 Hz):
    /// the capacitor pressure converges at second order in the step, the steady flow is still
    /// P / R_T, and the stored volume V(P_c) balances the flows in and out.
    #[test]
    fn stiffening_outlet_converges_at_second_order() {
        use crate::units::mmhg_to_pa;
        let st = crate::tree::windkessel::tests::stiffening_with(0.8);
        let w = Windkessel {
            stiffening: Some(st),
            ..wk()
        };
        let (p_out, omega) = (500.0, 2.0 * std::f64::consts::PI * 1.25);
        let drive = |t: f64| mmhg_to_pa(100.0 + 40.0 * (omega * t).sin());
        // P_c after 4 periods with `n` steps per period, and the volume balance's defect.
        let run = |n: usize| {
            let dt = 0.8 / n as f64;
            let mut s = WindkesselState {
                p_c: mmhg_to_pa(90.0),
                q: 0.0,
                rate: 0.0,
            };
            let v0 = st.charge(s.p_c);
            let mut net = 0.0;
            for k in 0..4 * n {
                let before = s.q - (s.p_c - p_out) / w.r2_pa_s_m3;
                advance(&w, &mut s, dt, p_out, drive((k + 1) as f64 * dt));
                net += 0.5 * dt * (before + s.q - (s.p_c - p_out) / w.r2_pa_s_m3);
            }
            (
                s.p_c,
                (w.c_m3_pa * (st.charge(s.p_c) - v0) - net) / net.abs().max(1e-12),
            )
        };
        let reference = run(64_000).0;
        let errors: Vec<f64> = [500, 1000, 2000]
            .iter()
            .map(|&n| (run(n).0 - reference).abs())
            .collect();
        for pair in errors.windows(2) {
            let order = (pair[0] / pair[1]).log2();
            assert!((1.8..2.3).contains(&order), "order {order} from {errors:?}");
        }
        assert!(errors[2] < 1e-3 * mmhg_to_pa(1.0), "{errors:?}");
        // The charge follows V(P_c): the defect shrinks with the step.
        let (d1, d2) = (run(1000).1.abs(), run(4000).1.abs());
        assert!(d2 < d1 / 8.0 || d2 < 1e-9, "{d1} {d2}");
        // Steady flow through a stiffening outlet is unchanged.
        let mut s = WindkesselState {
            p_c: p_out,
            q: 0.0,
            rate: 0.0,
        };
        for _ in 0..200_000 {
            advance(&w, &mut s, 1e-4, p_out, 12000.0);
        }
        let expected = (12000.0 - p_out) / w.total_resistance();
        assert!((s.q - expected).abs() < 1e-9 * expected);
    }
}
