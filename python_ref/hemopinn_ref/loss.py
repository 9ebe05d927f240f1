"""The PINN loss of one patient, recomputed from a parity case (docs/pinn.md).

Derivatives in x and t come from torch autograd with ``create_graph=True`` (the Rust side
propagates tangents forward through the layers instead), and the parameter gradient from a
second backward pass. The residuals are written in the conservative (Q) form

    momentum:   Q_t + (alpha Q^2 / A)_x + (A / rho) P_x + K_R Q / A = 0
    continuity: A_t + Q_x = 0

divided by A and made non-dimensional with L0, U0 (paper App. B): momentum x L0 / (A U0^2),
continuity x L0 / (A U0). Divided by A they equal the u-form of docs/pinn.md term by term, which is
what the Rust side evaluates, so the two must agree to round-off.

The normalisations and the junction plan (which Windkessel sits where, which outlet flows are
Fourier series) come from the case: they are our choices where the paper says only "O(1)":
junction mass by the prior mean inflow, each vessel's cycle-mean balance by its prior mean
flow; the inlet by the inflow's pulsatile amplitude; junction pressure and the cuff by PP/2; each Windkessel residual by the prior mean flow into
its node. The Windkessel residual is the RCR equation of docs/pinn.md multiplied by R1 C:
``R1 C Q_t - C P_t - (P - P_out)/R2 + (1 + R1/R2) Q``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from .case import Case
from .network import Network
from .tube_law import Reymond, reference_area


def bounded(theta: torch.Tensor, bounds: tuple[float, float]) -> torch.Tensor:
    """``lambda = c + h (2/pi) atan(theta)`` with c, h the centre and half-width of the bounds."""
    lo, hi = bounds
    return 0.5 * (lo + hi) + 0.5 * (hi - lo) * (2.0 / math.pi) * torch.atan(theta)


def theta_for(lam: float, bounds: tuple[float, float]) -> float:
    """The theta at which :func:`bounded` gives ``lam``."""
    lo, hi = bounds
    return math.tan((lam - 0.5 * (lo + hi)) / (0.5 * (hi - lo)) * math.pi / 2.0)


@dataclass
class Result:
    """Loss terms (unweighted; None where absent), total and the fields at every point."""

    terms: dict[str, torch.Tensor | None]
    loss: torch.Tensor
    fields: torch.Tensor  # N x 4: u (m/s), P (Pa), A (m^2), Q (m^3/s)
    lambdas: dict[str, torch.Tensor]


class Problem:
    """The loss of a parity case's problem as a function of the flat parameter vector."""

    def __init__(self, case: Case, dtype: torch.dtype | None = None):
        self.case = case
        self.meta = m = case.meta
        self.dtype = dtype or case.precision
        self.shape = case.shape

        def f(name: str) -> torch.Tensor:
            return case[name].to(self.dtype)

        self.vessel = case["points.vessel"].long()
        self.xi = f("points.xi")
        self.t = f("points.t_s")
        self.length = f("vessel.length_m")
        self.r_prox = f("vessel.radius_proximal_m")
        self.r_dist = f("vessel.radius_distal_m")
        self.pwv = f("vessel.pwv_m_s")
        self.u_offset = f("vessel.u_offset_m_s")
        self.u_scale = f("vessel.u_scale_m_s")
        self.vessel_mean = case["vessel.mean_flow_m3_s"].tolist()
        self.outlet_mean = case["windkessel.mean_flow_m3_s"].tolist()
        self.r1 = case["windkessel.r1_pa_s_m3"].tolist()
        self.r2 = case["windkessel.r2_pa_s_m3"].tolist()
        self.c = case["windkessel.c_m3_pa"].tolist()
        self.arterial_fraction = case["windkessel.arterial_fraction"].tolist()
        self.c_reference_pa = case["windkessel.reference_pressure_pa"].tolist()
        # Each outlet's wave correction and its rate at the boundary times (schema 1.1; zero in
        # older cases and for outlets without one), before lambda_u.
        nw, nb = len(self.r1), m["blocks"]["boundary_times"]
        self.wave = f("windkessel.wave_pa") if "windkessel.wave_pa" in case else torch.zeros(nw, nb, dtype=self.dtype)
        self.wave_t = (
            f("windkessel.wave_rate_pa_s") if "windkessel.wave_rate_pa_s" in case else torch.zeros(nw, nb, dtype=self.dtype)
        )
        self.template = f("inlet.template_m3_s")
        self.law = Reymond(**m["law"])
        self.period = m["period_s"]
        self.blocks = m["blocks"]
        self.physical = [(p["name"], tuple(p["bounds"])) for p in m["physical"]]
        self.parameters = case["x"].numel()

    def initial(self) -> torch.Tensor:
        """The case's parameter vector in this problem's dtype."""
        return self.case["x"].to(self.dtype).clone()

    def lambdas(self, x: torch.Tensor) -> dict[str, torch.Tensor]:
        """lambda_u, lambda_rt, lambda_ct at ``x`` (constants where not learned)."""
        base = self.shape.parameters
        out = {
            "lambda_u": torch.tensor(self.meta["forward_lambda_u"], dtype=self.dtype),
            "lambda_rt": None,
            "lambda_ct": None,
        }
        for i, (name, bounds) in enumerate(self.physical):
            out[name] = bounded(x[base + i], bounds)
        return out

    def fourier_basis(self, times: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """[1, cos w t, sin w t, ..., cos K w t, sin K w t] and its time derivative."""
        w = 2.0 * math.pi / self.period
        cols, dcols = [torch.ones_like(times)], [torch.zeros_like(times)]
        for k in range(1, self.meta["outlet_harmonics"] + 1):
            cols += [torch.cos(k * w * times), torch.sin(k * w * times)]
            dcols += [-k * w * torch.sin(k * w * times), k * w * torch.cos(k * w * times)]
        return torch.stack(cols, 1), torch.stack(dcols, 1)

    def evaluate(self, x: torch.Tensor) -> Result:
        """Every term, the weighted loss and the fields at ``x`` (differentiable in ``x``)."""
        m = self.meta
        net = Network(self.shape, x)
        lam = self.lambdas(x)
        lu = lam["lambda_u"]
        v = self.vessel
        length = self.length[v]
        # Leaves for the space and time derivatives.
        xs = (self.xi * length).detach().requires_grad_(True)
        ts = self.t.detach().requires_grad_(True)
        xi = xs / length
        out = net(v, xi, ts, self.period)
        u = lu * (self.u_offset[v] + self.u_scale[v] * out[:, 0])
        # P - P_venous follows lambda_u, as the velocity does.
        pv = m["venous_pressure_pa"]
        p = pv + lu * (m["p_offset_pa"] - pv + m["p_scale_pa"] * out[:, 1])
        a_ref = reference_area(self.r_prox[v], self.r_dist[v], xi)
        area = self.law.area(a_ref, self.pwv[v], m["density_kg_m3"], p)
        q = u * area

        def d(y: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
            gx, gt = torch.autograd.grad(y.sum(), (xs, ts), create_graph=True)
            return gx, gt

        rho, alpha, kr = m["density_kg_m3"], m["alpha"], m["friction_m2_s"]
        p_x, p_t = d(p)
        q_x, q_t = d(q)
        _, a_t = d(area)
        flux_x, _ = d(alpha * q * q / area)
        l0, u0 = m["length_scale_m"], m["velocity_scale_m_s"]
        ni = self.blocks["interior"]
        inner = slice(0, ni)
        mom = (q_t + flux_x + area / rho * p_x + kr * q / area) / area * (l0 / (u0 * u0))
        # Continuity in units of each vessel's prior velocity scale; every residual of the
        # equations in units of the flow level lambda_u.
        cont = (a_t + q_x) / area * (l0 / u0) / (self.u_offset[v].abs() + self.u_scale[v].abs())
        terms: dict[str, torch.Tensor | None] = {name: None for name in m["terms"]}
        terms["momentum"] = ((mom[inner] / lu) ** 2).mean()
        terms["continuity"] = ((cont[inner] / lu) ** 2).mean()

        nb = self.blocks["boundary_times"]
        ps, po = m["p_scale_pa"], m["p_offset_pa"]

        def end(vessel: int, distal: bool) -> tuple[torch.Tensor, ...]:
            start = ni + (2 * vessel + int(distal)) * nb
            s = slice(start, start + nb)
            return q[s], q_t[s], p[s], p_t[s]

        tb = self.t[ni : ni + nb]
        basis, dbasis = self.fourier_basis(tb)
        nf = 2 * m["outlet_harmonics"] + 1
        base = self.shape.parameters
        mass, pressure, wk = [], [], []
        for node in m["nodes"]:
            ends = [(end(i, True), 1.0) for i in node["incoming"]] + [(end(o, False), -1.0) for o in node["outgoing"]]
            if not ends:
                continue
            p_first = ends[0][0][2]
            pressure += [(p_first - e[2]) / ps for e, _ in ends[1:]]
            if not node["incoming"]:
                continue  # the inlet node: the inlet term
            net_q = sum(sign * e[0] for e, sign in ends)
            net_q_t = sum(sign * e[1] for e, sign in ends)
            if not node["outlets"]:
                mass.append(net_q / m["q_mean_m3_s"])
                continue
            p_node, p_node_t = ends[0][0][2], ends[0][0][3]
            q_node = sum(self.vessel_mean[i] for i in node["incoming"])
            rest, rest_t = net_q, net_q_t
            for outlet in node["outlets"]:
                k = outlet["windkessel"]
                if outlet["fourier_offset"] is not None:
                    off = base + outlet["fourier_offset"]
                    coef = x[off : off + nf] * lu * self.outlet_mean[k]
                    qk, qk_t = basis @ coef, dbasis @ coef
                    rest, rest_t = rest - qk, rest_t - qk_t
                else:
                    qk, qk_t = rest, rest_t
                r1, r2, c = self.windkessel(k, lam)
                # The three elements see the node's pressure less the outlet's wave correction,
                # which scales with lambda_u.
                p_wk = p_node - lam["lambda_u"] * self.wave[k]
                p_wk_t = p_node_t - lam["lambda_u"] * self.wave_t[k]
                f = self.arterial_fraction[k]
                if f > 0.0:
                    # C(P_c) = C [(1 - f) + f g'(P_c) / g'(P_r)], P_c = P - R1 Q (stiffening outlet).
                    g_ref = self.law.g_prime(torch.tensor(self.c_reference_pa[k], dtype=self.dtype))
                    c = c * ((1.0 - f) + f * self.law.g_prime(p_wk - r1 * qk) / g_ref)
                # docs/pinn.md: Q_t = P_t/R1 + (P - P_out)/(R1 R2 C) - (1 + R1/R2) Q/(R1 C), times R1 C.
                res = r1 * c * qk_t - c * p_wk_t - (p_wk - m["venous_pressure_pa"]) / r2 + (1.0 + r1 / r2) * qk
                wk.append(res / q_node)
        # Each vessel's cycle-mean balance: the change of the mean flow over every stretch
        # between consecutive positions (proximal end, interior stations, distal end), over its
        # prior mean flow, times sqrt(boundary times): a stretch weighs a junction's cycle.
        for i in range(len(self.vessel_mean)):
            means = [end(i, False)[0].mean()]
            means += [q[start : start + nb].mean() for v, start in self.blocks["stations"] if v == i]
            means.append(end(i, True)[0].mean())
            for lo, hi in zip(means, means[1:]):
                mass.append(((hi - lo) * math.sqrt(nb) / self.vessel_mean[i]).reshape(1))
        for name, parts in (("mass", mass), ("pressure", pressure), ("windkessel", wk)):
            if parts:
                terms[name] = ((torch.cat(parts) / lu) ** 2).mean()
        q_in = end(m["inlet_vessel"], False)[0]
        terms["inlet"] = (((q_in - lu * self.template) / m["q_pulse_m3_s"] / lu) ** 2).mean()
        if m["mode"] != "forward":
            b = self.blocks
            pc = (p[b["cuff_start"] : b["cuff_start"] + b["cuff"]] - po) / ps
            sbp, dbp = (mmhg * m["pa_per_mmhg"] for mmhg in m["cuff_mmhg"])
            terms["cuff"] = 0.5 * ((pc.max() - (sbp - po) / ps) ** 2 + (pc.min() - (dbp - po) / ps) ** 2)
        loss = sum(w * terms[name] for name, w in zip(m["terms"], m["weights"]) if terms[name] is not None)
        fields = torch.stack([u, p, area, q], 1)
        return Result(terms=terms, loss=loss, fields=fields, lambdas=lam)

    def windkessel(self, k: int, lam: dict) -> tuple:
        """R1, R2, C of outlet ``k`` with the learned multipliers (R1 capped at a fraction of R_T)."""
        r1, r2, c = self.r1[k], self.r2[k], self.c[k]
        if lam["lambda_rt"] is not None:
            total = lam["lambda_rt"] * (r1 + r2)
            r1 = torch.clamp(self.meta["r1_cap_fraction"] * total, max=r1)
            r2 = total - r1
        if lam["lambda_ct"] is not None:
            c = lam["lambda_ct"] * c
        return r1, r2, c

    def loss_and_gradient(self, x: torch.Tensor) -> tuple[Result, torch.Tensor]:
        """The evaluation at ``x`` and the gradient of the weighted loss in ``x``."""
        x = x.detach().clone().requires_grad_(True)
        r = self.evaluate(x)
        (g,) = torch.autograd.grad(r.loss, x)
        return r, g
