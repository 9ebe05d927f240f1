"""The Reymond (2009) closed-form tube law (docs/pinn.md)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch


@dataclass(frozen=True)
class Reymond:
    """Constants of ``A(P) = A_ref + C_d g(P)``, ``C_d = A_ref / (rho PWV^2)``; pressures in Pa."""

    a: float
    b: float
    p_m_pa: float
    p_w_pa: float
    p_ref_pa: float

    def g(self, p: torch.Tensor) -> torch.Tensor:
        """``a (P - P_ref) + b P_w (atan((P - P_m)/P_w) - atan((P_ref - P_m)/P_w))``, Pa."""
        z_ref = math.atan((self.p_ref_pa - self.p_m_pa) / self.p_w_pa)
        return self.a * (p - self.p_ref_pa) + self.b * self.p_w_pa * (torch.atan((p - self.p_m_pa) / self.p_w_pa) - z_ref)

    def g_prime(self, p: torch.Tensor) -> torch.Tensor:
        """``a + b / (1 + ((P - P_m)/P_w)^2)``: dA/dP over C_d."""
        z = (p - self.p_m_pa) / self.p_w_pa
        return self.a + self.b / (1.0 + z * z)

    def area(self, a_ref: torch.Tensor, pwv: torch.Tensor, rho: float, p: torch.Tensor) -> torch.Tensor:
        """Lumen area (m^2) at pressure ``p`` (Pa) for reference area ``a_ref`` and PWV (m/s)."""
        compliance = a_ref / (rho * pwv * pwv)
        return a_ref + compliance * self.g(p)


def reference_area(r_proximal: torch.Tensor, r_distal: torch.Tensor, xi: torch.Tensor) -> torch.Tensor:
    """``A_ref = pi r(xi)^2`` with the radius linear from proximal (xi = 0) to distal (xi = 1)."""
    r = r_proximal + (r_distal - r_proximal) * xi
    return math.pi * r * r
