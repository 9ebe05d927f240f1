//! The loss of a problem: the PDE residuals at the interior points, junction mass and
//! pressure, the Windkessel residual of every outlet, the inlet flow and the cuff misfit, as
//! one batch of tensor ops (normalisations: the module docs of [`super`]).

use burn::tensor::Tensor;
use hemopinn_models::units::mmhg_to_pa;

use super::design::Batch;
use super::multipliers::Physical;
use super::terms::Terms;
use super::{Mode, Problem, R1_CAP_FRACTION};
use crate::boundary::{self, Rcr};
use crate::network::{Outputs, tensor};
use crate::physics::{self, State, Wall};

impl Problem {
    /// The residuals of the loss terms on batch `b` (the problem's own or one of its
    /// halves, whose network outputs `out` are) as columns (N_k x 1, None where absent); each
    /// term is the mean of its squares (the cuff's two residuals are SBP's and DBP's). A batch
    /// without interior points has no PDE rows; one without boundary rows has only those.
    pub(super) fn residuals(&self, b: &Batch, out: &Outputs, extra: Option<&Tensor<2>>) -> Terms<Option<Tensor<2>>> {
        let n = b.inputs.len();
        let s = &self.scales;
        let col = |t: &Tensor<2>, k: usize| t.clone().narrow(1, k, 1);
        let (ps, po) = (s.p_scale_pa, s.p_offset_pa);
        let lambdas = self.lambda_tensors(extra);
        // u = lambda_u (u_mean,v + U_v u_hat): the velocity scale follows the inflow multiplier.
        let (u_scale, u_offset) = (
            b.u_scale.clone().mul(lambdas.u.clone()),
            b.u_offset.clone().mul(lambdas.u.clone()),
        );
        let u = [
            col(&out.value, 0).mul(u_scale.clone()) + u_offset,
            col(&out.d_dx, 0).mul(u_scale.clone()),
            col(&out.d_dt, 0).mul(u_scale),
        ];
        // P = P_v + lambda_u (MAP - P_v + (PP/2) p_hat): the pressure above the venous one
        // follows the inflow multiplier, as the velocity does.
        let pv = self.tree.venous_pressure_pa;
        let l = lambdas.u.clone();
        let p = [
            col(&out.value, 1)
                .mul_scalar(ps)
                .add_scalar(po - pv)
                .mul(l.clone())
                .add_scalar(pv),
            col(&out.d_dx, 1).mul_scalar(ps).mul(l.clone()),
            col(&out.d_dt, 1).mul_scalar(ps).mul(l),
        ];
        let area = physics::area(&b.wall, &p);
        // Interior residuals.
        let ni = b.n_interior;
        let head = |t: &Tensor<2>| t.clone().narrow(0, 0, ni);
        let (momentum, continuity) = if ni > 0 {
            let wall_i = Wall {
                a_ref: head(&b.wall.a_ref),
                a_ref_x: head(&b.wall.a_ref_x),
                inv_k: head(&b.wall.inv_k),
                ..b.wall.clone()
            };
            let state = State {
                u: u.clone().map(|t| head(&t)),
                p: p.clone().map(|t| head(&t)),
            };
            let (mom, cont) = physics::residuals(&wall_i, &state, &area.clone().map(|t| head(&t)));
            // Continuity in units of each vessel's prior velocity scale (mean + pulsatile
            // amplitude) instead of U0: a mean-flow defect in a small, slow vessel costs what
            // it costs in the aorta.
            let continuity = cont.mul((head(&b.u_offset).abs() + head(&b.u_scale).abs()).recip());
            (Some(mom), Some(continuity))
        } else {
            (None, None)
        };
        // Every residual of the equations in units of the flow level lambda_u: they scale with
        // it, and unscaled they would make a lower flow cheaper to fit (the low-flow basin).
        let inv = lambdas.u.clone().recip();
        let in_flow_units = |r: Option<Tensor<2>>| r.map(|r| r.mul(inv.clone()));
        if b.n_boundary == 0 {
            debug_assert_eq!(n, ni);
            return Terms {
                momentum: in_flow_units(momentum),
                continuity: in_flow_units(continuity),
                ..Terms::splat(None)
            };
        }
        // Boundary blocks: (Q, Q_t, P, P_t) at a vessel end.
        let nb = self.settings.boundary_times;
        let end_start = |v: usize, distal: bool| ni + (2 * v + usize::from(distal)) * nb;
        let end = |v: usize, distal: bool| {
            let start = end_start(v, distal);
            let at = |t: &Tensor<2>| t.clone().narrow(0, start, nb);
            let (uu, ut, a, at_) = (at(&u[0]), at(&u[2]), at(&area[0]), at(&area[2]));
            let q = uu.clone().mul(a.clone());
            let q_t = ut.mul(a) + uu.mul(at_);
            (q, q_t, at(&p[0]), at(&p[2]))
        };
        let q0 = s.q_mean_m3_s;
        let (mut mass, mut pressure, mut wk): (Vec<Tensor<2>>, Vec<Tensor<2>>, Vec<Tensor<2>>) =
            (vec![], vec![], vec![]);
        for node in &self.nodes {
            let ends: Vec<_> = node
                .incoming
                .iter()
                .map(|&v| (end(v, true), 1.0))
                .chain(node.outgoing.iter().map(|&v| (end(v, false), -1.0)))
                .collect();
            if ends.is_empty() {
                continue;
            }
            let p_first = ends[0].0.2.clone();
            for e in &ends[1..] {
                pressure.push((p_first.clone() - e.0.2.clone()).mul_scalar(1.0 / ps));
            }
            if node.incoming.is_empty() {
                continue; // the inlet node: the inlet term below
            }
            // Net flow into the node from its vessels, and its time derivative.
            let net_flow = |k: usize| {
                ends.iter()
                    .map(|(e, sign)| if k == 0 { e.0.clone() } else { e.1.clone() }.mul_scalar(*sign))
                    .reduce(|a, b| a + b)
                    .expect("non-empty")
            };
            let (mut rest, mut rest_t) = (net_flow(0), net_flow(1));
            if node.outlets.is_empty() {
                mass.push(rest.mul_scalar(1.0 / q0));
                continue;
            }
            let (p_node, p_node_t) = (ends[0].0.2.clone(), ends[0].0.3.clone());
            // Normalised by the node's prior inflow (the scale of the flow it splits).
            let q_node: f64 = node.incoming.iter().map(|&v| s.vessel_mean_m3_s[v]).sum();
            let nf = 2 * self.settings.outlet_harmonics + 1;
            for outlet in &node.outlets {
                let qk_mean = s.outlet_mean_m3_s[outlet.windkessel];
                let (q, q_t) = match outlet.fourier {
                    Some(off) => {
                        let c = extra.expect("outlet coefficients").clone().narrow(0, off, nf);
                        let c = c.mul(lambdas.u.clone()).mul_scalar(qk_mean);
                        let q = b.fourier[0].clone().matmul(c.clone());
                        let q_t = b.fourier[1].clone().matmul(c);
                        rest = rest - q.clone();
                        rest_t = rest_t - q_t.clone();
                        (q, q_t)
                    }
                    None => (rest.clone(), rest_t.clone()),
                };
                let rcr = self.rcr(outlet.windkessel, &lambdas);
                // The three elements see the node's pressure less the outlet's wave
                // correction, which scales with the inflow (lambda_u) as the solver's does.
                let p_wk = match &b.waves[outlet.windkessel] {
                    Some([w, w_t]) => [
                        p_node.clone() - w.clone().mul(lambdas.u.clone()),
                        p_node_t.clone() - w_t.clone().mul(lambdas.u.clone()),
                    ],
                    None => [p_node.clone(), p_node_t.clone()],
                };
                let r = boundary::windkessel([q, q_t], p_wk, &rcr, self.tree.venous_pressure_pa);
                wk.push(r.mul_scalar(1.0 / q_node));
            }
        }
        // Each vessel's cycle-mean balance: in a periodic field the mean flow is the same all
        // along a vessel; between two positions its change is the integral of the cycle-mean
        // continuity residual (its weak form with test function 1). One row per stretch
        // between consecutive positions (proximal end, interior stations, distal end), in
        // units of the vessel's prior mean flow: the relative defect the physics check
        // measures. Pointwise residuals at scattered points bound it only loosely in a long
        // vessel (the 0.42 m brachial artery kept 0.2-0.64% without these rows). Times
        // sqrt(boundary times): a stretch weighs what a junction's mass over the cycle does.
        let root_nb = (nb as f64).sqrt();
        // Cycle-mean Q over the nb rows from `start` (a vessel end's block or a station's).
        let mean_flow = |start: usize| {
            let at = |t: &Tensor<2>| t.clone().narrow(0, start, nb);
            at(&u[0]).mul(at(&area[0])).mean_dim(0)
        };
        for v in 0..self.tree.vessels.len() {
            let mut means = vec![mean_flow(end_start(v, false))];
            means.extend(b.stations.iter().filter(|st| st.0 == v).map(|st| mean_flow(st.1)));
            means.push(mean_flow(end_start(v, true)));
            for w in means.windows(2) {
                let change = w[1].clone() - w[0].clone();
                mass.push(change.mul_scalar(root_nb / s.vessel_mean_m3_s[v]));
            }
        }
        let column = |v: Vec<Tensor<2>>| (!v.is_empty()).then(|| Tensor::cat(v, 0));
        let (mass, pressure, windkessel) = (column(mass), column(pressure), column(wk));
        // Inlet: Q(0, t) = lambda_u Q_tmpl(t).
        let (q_in, _, _, _) = end(self.inlet_vessel, false);
        let target = b.template.clone().mul(lambdas.u.clone());
        let inlet = (q_in - target).mul_scalar(1.0 / s.q_pulse_m3_s);
        // Cuff: ((max P - SBP)^2 + (min P - DBP)^2) / 2, in units of PP/2.
        let cuff = (self.mode != Mode::Forward).then(|| {
            let pc = p[0].clone().narrow(0, b.cuff_start, b.n_cuff).reshape([b.n_cuff]);
            let (sbp, dbp) = self.cuff_mmhg;
            boundary::cuff(
                (pc - po).mul_scalar(1.0 / ps),
                (mmhg_to_pa(sbp) - po) / ps,
                (mmhg_to_pa(dbp) - po) / ps,
            )
            .reshape([2, 1])
        });
        debug_assert_eq!(n, b.cuff_start + b.n_cuff);
        debug_assert_eq!(b.cuff_start, ni + b.n_boundary + b.stations.len() * nb);
        let t = Terms {
            momentum,
            continuity,
            mass,
            pressure,
            windkessel,
            inlet: Some(inlet),
            cuff: None,
        };
        let mut t = t.map(in_flow_units);
        t.cuff = cuff;
        t
    }

    /// lambda tensors ([1, 1]) at the current parameters.
    pub(super) fn lambda_tensors(&self, extra: Option<&Tensor<2>>) -> LambdaTensors {
        let prec = self.settings.precision;
        let constant = |v: f64| tensor(vec![v], [1, 1], &self.device, prec);
        let mut l = LambdaTensors {
            u: constant(self.forward_lambda_u),
            rt: None,
            ct: None,
        };
        for (i, p) in self.physical.iter().enumerate() {
            let (min, max) = p.bounds();
            let theta = extra.expect("physics thetas").clone().narrow(0, i, 1);
            let lam = boundary::bounded(theta.reshape([1]), min, max).reshape([1, 1]);
            match p {
                Physical::LambdaU => l.u = lam,
                Physical::LambdaRt => l.rt = Some(lam),
                Physical::LambdaCt => l.ct = Some(lam),
            }
        }
        l
    }

    /// R1, R2, C of Windkessel `w` with the multipliers (R1 = min(R1, 0.9 R_T) as in the
    /// patient scaling).
    pub(super) fn rcr(&self, w: usize, l: &LambdaTensors) -> Rcr {
        let wk = &self.tree.windkessels[w];
        let prec = self.settings.precision;
        let constant = |v: f64| tensor(vec![v], [1, 1], &self.device, prec);
        let rt = wk.total_resistance();
        let (r1, r2) = match &l.rt {
            Some(lam) => {
                let total = lam.clone().mul_scalar(rt);
                let r1 = total.clone().mul_scalar(R1_CAP_FRACTION).clamp_max(wk.r1_pa_s_m3);
                (r1.clone(), total - r1)
            }
            None => (constant(wk.r1_pa_s_m3), constant(wk.r2_pa_s_m3)),
        };
        let c = match &l.ct {
            Some(lam) => lam.clone().mul_scalar(wk.c_m3_pa),
            None => constant(wk.c_m3_pa),
        };
        Rcr {
            r1,
            r2,
            c,
            stiffening: wk.stiffening,
        }
    }
}

/// lambda_u and the optional clinical multipliers as [1, 1] tensors.
pub(super) struct LambdaTensors {
    pub(super) u: Tensor<2>,
    pub(super) rt: Option<Tensor<2>>,
    pub(super) ct: Option<Tensor<2>>,
}
