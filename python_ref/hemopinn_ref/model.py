"""An exported ``model.safetensors`` (``export/SCHEMA.md``, schema 1.x) evaluated in torch."""

from __future__ import annotations

import hashlib
import json
import struct
from pathlib import Path

import torch
from safetensors import safe_open

from .network import Network, Shape
from .tube_law import Reymond, reference_area

FORMAT = "hemopinn-frozen-model"
SCHEMA_MAJOR = 1


def content_hash(metadata: dict[str, str], data: bytes) -> str:
    """The model file's content hash (export/SCHEMA.md): SHA-256 over the metadata entries other
    than ``content_sha256``, sorted by key, each as ``key NUL value NUL``, then the data section."""
    h = hashlib.sha256()
    for k in sorted(metadata):
        if k != "content_sha256":
            h.update(k.encode() + b"\0" + metadata[k].encode() + b"\0")
    h.update(data)
    return h.hexdigest()


def verify_content_hash(path: Path) -> None:
    """Refuses a file whose content hash differs from the one recorded at export, or, at
    schema 1.1 and later, is missing (1.0 files carry none)."""
    raw = path.read_bytes()
    if len(raw) < 8:
        raise ValueError(f"{path}: not a safetensors file ({len(raw)} bytes)")
    n = struct.unpack("<Q", raw[:8])[0]
    meta = json.loads(raw[8 : 8 + n]).get("__metadata__", {})
    recorded = meta.get("content_sha256")
    minor = int((meta.get("schema_version", "1.0").split(".") + ["0"])[1] or 0)
    if recorded is None:
        if minor >= 1:
            raise ValueError(f"{path}: schema {meta.get('schema_version')} without its content_sha256")
        return
    found = content_hash(meta, raw[8 + n :])
    if found != recorded:
        raise ValueError(f"{path}: the model file is corrupt or was edited (content hash {found}, recorded {recorded})")


class FrozenModel:
    """A per-patient trained network with its vessel tables: (vessel, x, t) -> u, P, A, Q."""

    def __init__(self, path: str | Path, dtype: torch.dtype = torch.float64):
        path = Path(path)
        with safe_open(str(path), framework="pt") as f:
            meta = f.metadata() or {}
            if meta.get("format") != FORMAT:
                raise ValueError(f"{path}: not a hemopinn model (format {meta.get('format')!r}, expected {FORMAT!r})")
            major = int(meta.get("schema_version", "0").split(".")[0])
            if major != SCHEMA_MAJOR:
                raise ValueError(f"{path}: schema {meta.get('schema_version')}, this reader knows {SCHEMA_MAJOR}.x")
            verify_content_hash(path)
            t = {k: f.get_tensor(k).to(dtype) if k != "vessel.id" else f.get_tensor(k) for k in f.keys()}
        self.meta = meta
        self.dtype = dtype
        layers = sum(1 for k in t if k.startswith("net.") and k.endswith(".weight"))
        if str(layers) != meta.get("layers"):
            raise ValueError(f"{path}: {layers} weight tensors but metadata layers = {meta.get('layers')!r}")
        width = t["net.0.weight"].shape[1]
        self.shape = Shape(harmonics=int(meta["harmonics"]), layers=layers - 1, width=width, vessels=t["net.embedding"].numel())
        if t["net.0.weight"].shape[0] != self.shape.inputs:
            raise ValueError(f"{path}: net.0.weight has {t['net.0.weight'].shape[0]} rows, expected {self.shape.inputs}")
        flat = []
        for i in range(layers):
            flat += [t[f"net.{i}.weight"].reshape(-1), t[f"net.{i}.bias"]]
        flat.append(t["net.embedding"])
        self.network = Network(self.shape, torch.cat(flat))
        self.tables = t
        self.law = Reymond(*t["law.reymond"].tolist())
        self.rho = float(t["blood.density_kg_m3"][0])
        self.period = float(t["time.period_s"][0])
        self.sites = json.loads(meta.get("sites", "{}"))
        self.vessel_names = json.loads(meta.get("vessel_names", "[]"))

    @property
    def lambdas(self) -> dict[str, float]:
        """The learned (lambda_u, lambda_RT, lambda_CT)."""
        u, rt, ct = self.tables["lambda"].tolist()
        return {"lambda_u": u, "lambda_rt": rt, "lambda_ct": ct}

    def evaluate(self, vessel, x_m, t_s) -> dict[str, torch.Tensor]:
        """u (m/s), P (Pa), A (m^2), Q (m^3/s) at vessel indices (0-based), positions (m), times (s)."""
        vessel = torch.as_tensor(vessel, dtype=torch.long)
        x_m = torch.as_tensor(x_m, dtype=self.dtype)
        t_s = torch.as_tensor(t_s, dtype=self.dtype)
        nv = self.shape.vessels
        if vessel.numel() and (int(vessel.min()) < 0 or int(vessel.max()) >= nv):
            raise ValueError(f"vessel index out of range: the model has {nv} vessels (0..{nv - 1})")
        t = self.tables
        length = t["vessel.length_m"][vessel]
        xi = x_m / length
        with torch.no_grad():
            out = self.network(vessel, xi, t_s, self.period)
            u = t["vessel.u_offset_m_s"][vessel] + t["vessel.u_scale_m_s"][vessel] * out[:, 0]
            p_offset, p_scale = t["scale.pressure_pa"].tolist()
            p = p_offset + p_scale * out[:, 1]
            a_ref = reference_area(t["vessel.radius_proximal_m"][vessel], t["vessel.radius_distal_m"][vessel], xi)
            a = self.law.area(a_ref, t["vessel.pwv_m_s"][vessel], self.rho, p)
        return {"u": u, "P": p, "A": a, "Q": u * a}

    def waveform(self, site: str, samples: int = 512) -> dict[str, torch.Tensor]:
        """Fields over one cycle at a named site (``aortic_root``, ``cuff``, ...)."""
        if site not in self.sites:
            raise ValueError(f"unknown site {site!r}: the model has {sorted(self.sites)}")
        v, xi = self.sites[site]
        times = torch.arange(samples, dtype=self.dtype) * (self.period / samples)
        x = torch.full((samples,), xi * float(self.tables["vessel.length_m"][v]), dtype=self.dtype)
        return self.evaluate(torch.full((samples,), v), x, times)

    def cardiac_output_l_min(self, samples: int = 512) -> float:
        """Mean aortic-root flow, L/min."""
        q = self.waveform("aortic_root", samples)["Q"]
        return float(q.mean()) * 60.0e3


__all__ = ["FrozenModel"]
