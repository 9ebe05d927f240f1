//! The plain-Rust f64 evaluation of a frozen model, the reference every exported format is
//! checked against: the MLP on the Fourier features, the output scaling, and A(P) by the
//! Reymond law of `hemopinn_models::tube_law::reymond` (the one implementation of the law).

use hemopinn_models::tube_law::{ReymondConstants, ReymondSection, TubeLaw};

use crate::ExportError;
use crate::model::{FrozenModel, Law};

/// u (m/s), P (Pa), A (m^2), Q (m^3/s) at one point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fields {
    /// Velocity.
    pub u: f64,
    /// Pressure.
    pub p: f64,
    /// Area.
    pub a: f64,
    /// Flow.
    pub q: f64,
}

impl From<Law> for ReymondConstants {
    fn from(c: Law) -> Self {
        ReymondConstants {
            a: c.a,
            b: c.b,
            p_m_pa: c.p_m_pa,
            p_w_pa: c.p_w_pa,
            p_ref_pa: c.p_ref_pa,
        }
    }
}

impl FrozenModel {
    /// Reference area at (vessel, x), m^2 (radius linear in x).
    pub fn reference_area(&self, vessel: usize, x_m: f64) -> f64 {
        let v = &self.vessels[vessel];
        let r = v.radius_proximal_m + (v.radius_distal_m - v.radius_proximal_m) * x_m / v.length_m;
        std::f64::consts::PI * r * r
    }

    /// Area from pressure by the closed-form Reymond law, m^2.
    pub fn area(&self, vessel: usize, x_m: f64, p_pa: f64) -> f64 {
        let section = ReymondSection {
            consts: self.law.into(),
            a_ref_m2: self.reference_area(vessel, x_m),
            pwv_m_s: self.vessels[vessel].pwv_m_s,
            rho: self.density_kg_m3,
        };
        section.area(p_pa)
    }

    /// Raw network outputs (u_hat, p_hat) at (vessel, xi, t).
    pub fn network(&self, vessel: usize, xi: f64, t_s: f64) -> [f64; 2] {
        let w = 2.0 * std::f64::consts::PI / self.period_s;
        let mut a = Vec::with_capacity(self.inputs());
        for k in 1..=self.harmonics {
            let (s, c) = (k as f64 * w * t_s).sin_cos();
            a.push(c);
            a.push(s);
        }
        a.push(xi);
        a.push(self.embedding[vessel]);
        let last = self.layers.len() - 1;
        for (l, d) in self.layers.iter().enumerate() {
            let mut z = d.bias.clone();
            for (i, ai) in a.iter().enumerate() {
                let row = &d.weight[i * d.outputs..(i + 1) * d.outputs];
                for (zj, wij) in z.iter_mut().zip(row) {
                    *zj += ai * wij;
                }
            }
            a = if l == last {
                z
            } else {
                z.into_iter().map(f64::tanh).collect()
            };
        }
        [a[0], a[1]]
    }

    /// u, P, A, Q at (vessel, x in metres, t in seconds). Errors name an out-of-range input.
    pub fn evaluate(&self, vessel: usize, x_m: f64, t_s: f64) -> Result<Fields, ExportError> {
        let v = crate::point::check_point(&self.vessels, vessel, x_m, t_s)?;
        let [uh, ph] = self.network(vessel, x_m / v.length_m, t_s);
        let u = v.u_offset_m_s + v.u_scale_m_s * uh;
        let p = self.p_offset_pa + self.p_scale_pa * ph;
        let a = self.area(vessel, x_m, p);
        Ok(Fields { u, p, a, q: u * a })
    }
}

#[cfg(test)]
mod tests {
    use crate::ExportError;
    use crate::fixture::reference_model;

    #[test]
    fn evaluation_is_periodic_and_inputs_are_checked() {
        let m = reference_model();
        let a = m.evaluate(1, 0.03, 0.2).unwrap();
        let b = m.evaluate(1, 0.03, 0.2 + m.period_s).unwrap();
        assert!((a.p - b.p).abs() < 1e-9 * a.p.abs() && (a.u - b.u).abs() < 1e-9);
        assert!((a.q - a.u * a.a).abs() < 1e-18);
        // At the reference pressure the area is the reference area.
        let p_ref = m.law.p_ref_pa;
        assert!((m.area(2, 0.0, p_ref) - m.reference_area(2, 0.0)).abs() < 1e-18);
        assert!(
            m.evaluate(3, 0.0, 0.0)
                .unwrap_err()
                .to_string()
                .contains("vessel index 3")
        );
        assert!(
            m.evaluate(0, 0.06, 0.0)
                .unwrap_err()
                .to_string()
                .contains("outside [0, 0.05]")
        );
        assert!(matches!(
            m.evaluate(0, 0.01, f64::NAN),
            Err(ExportError::Point(crate::point::PointError::Time { .. }))
        ));
    }

    /// The law as export wrote it before it used the models crate's: the same bits.
    #[test]
    fn area_is_the_closed_form_bit_for_bit() {
        let m = reference_model();
        let c = m.law;
        for (k, p) in [0.0, 5e3, 13332.2, 2e4, -3e3].into_iter().enumerate() {
            let v = k % 3;
            let g = c.a * (p - c.p_ref_pa) + c.b * c.p_w_pa * (((p - c.p_m_pa) / c.p_w_pa).atan() - c.atan_ref());
            let pwv = m.vessels[v].pwv_m_s;
            let want = m.reference_area(v, 0.01) * (1.0 + g / (m.density_kg_m3 * pwv * pwv));
            assert_eq!(m.area(v, 0.01, p).to_bits(), want.to_bits(), "P = {p}");
        }
    }
}
