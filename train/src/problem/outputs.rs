//! What a trained problem gives: the physical fields at any points, pressure traces and the
//! clinical outputs (CO, SV, central and cuff pressures, multipliers, totals).

use hemopinn_inverse::clinical::{Clinical, RadialFit, outlet_totals};
use hemopinn_models::metrics::PressureSummary;
use hemopinn_models::tube_law::TubeLaw;
use hemopinn_models::units::pa_to_mmhg;

use super::Problem;
use crate::network::{Inputs, Net, Points, values};

impl Problem {
    /// Physical fields at points (no gradient, f64 outputs): u (m/s), P (Pa), A (m^2), Q (m^3/s).
    pub fn fields(&self, x: &[f64], vessel: &[usize], xi: &[f64], t: &[f64]) -> Vec<[f64; 4]> {
        let np = self.shape.parameters();
        let prec = self.settings.precision;
        let pts = Points {
            vessel: vessel.to_vec(),
            xi: xi.to_vec(),
            t: t.to_vec(),
            length_m: self.tree.vessels.iter().map(|v| v.length_m).collect(),
            period_s: self.tree.inflow.period_s(),
        };
        let net = Net::new(&self.shape, &x[..np], &self.device, prec);
        let out = values(net.forward(&Inputs::new(&self.shape, &pts, &self.device, prec)).value);
        let s = &self.scales;
        let lambda_u = self.lambdas(x).u;
        let (po, ps) = self.pressure_affine(lambda_u);
        (0..vessel.len())
            .map(|i| {
                let v = vessel[i];
                let u = lambda_u * (s.u_offset_m_s[v] + s.u_scale_m_s[v] * out[2 * i]);
                let p = po + ps * out[2 * i + 1];
                let a = self.area(v, xi[i], p);
                [u, p, a, u * a]
            })
            .collect()
    }

    /// Area from the closed-form tube law (the models crate's section), m^2.
    pub fn area(&self, v: usize, xi: f64, p_pa: f64) -> f64 {
        self.tree.section(v, xi * self.tree.vessels[v].length_m).area(p_pa)
    }

    /// Cardiac output for an inlet multiplier: HR x lambda_u x SV_prior, L/min.
    pub fn cardiac_output_l_min(&self, lambda_u: f64) -> f64 {
        let t = self.tree.inflow.period_s();
        lambda_u * self.tree.inflow.stroke_volume_m3() * 60.0 / t * 1e3
    }

    /// Pressure over one cycle at (vessel, xi), `samples` uniform times, Pa.
    pub fn pressure_trace(&self, x: &[f64], vessel: usize, xi: f64, samples: usize) -> Vec<f64> {
        let t = self.tree.inflow.period_s();
        let times: Vec<f64> = (0..samples).map(|k| k as f64 * t / samples as f64).collect();
        self.fields(x, &vec![vessel; samples], &vec![xi; samples], &times)
            .iter()
            .map(|f| f[1])
            .collect()
    }

    /// The network's radial-site pressure over one cycle (512 uniform times from 0), mmHg;
    /// empty if the tree has no radial site.
    pub fn radial_trace_mmhg(&self, x: &[f64]) -> Vec<f64> {
        self.radial_site.map_or_else(Vec::new, |(v, xi)| {
            self.pressure_trace(x, v, xi, 512).into_iter().map(pa_to_mmhg).collect()
        })
    }

    /// The clinical outputs at `x` (`docs/pinn.md`).
    pub fn clinical(&self, x: &[f64]) -> Clinical {
        let l = self.lambdas(x);
        let summary = |p: Vec<f64>| PressureSummary::of(&p);
        let central = summary(self.pressure_trace(x, self.inlet_vessel, 0.0, 512));
        let cuff = summary(self.pressure_trace(x, self.cuff_site.0, self.cuff_site.1, 512));
        let sv_ml = l.u * self.tree.inflow.stroke_volume_m3() * 1e6;
        let (rt_total_pa_s_m3, ct_total_m3_pa) = outlet_totals(&self.tree, l);
        let radial = self
            .beat
            .as_ref()
            .and_then(|b| RadialFit::of(b, &self.radial_trace_mmhg(x)));
        Clinical {
            co_l_min: self.cardiac_output_l_min(l.u),
            sv_ml,
            hr_bpm: 60.0 / self.tree.inflow.period_s(),
            central,
            cuff,
            lambdas: l,
            rt_total_pa_s_m3,
            ct_total_m3_pa,
            radial,
        }
    }
}
