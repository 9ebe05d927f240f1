"""Parity cases written by ``hemopinn parity-case`` (``train/src/problem/parity.rs``).

A case is one problem (points of every block, tree tables, scales, junction plan) at one
parameter vector, together with what the Rust implementation computed there.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import torch
from safetensors import safe_open

from .network import Shape

FORMAT = "hemopinn-parity-case"
SCHEMA_MAJOR = 1


@dataclass
class Case:
    """The tensors (f64) and the JSON description of one parity case."""

    tensors: dict[str, torch.Tensor]
    meta: dict
    path: Path

    @property
    def shape(self) -> Shape:
        """The network shape."""
        return Shape(**self.meta["shape"])

    @property
    def precision(self) -> torch.dtype:
        """The dtype the Rust side evaluated in."""
        return torch.float64 if self.meta["precision"] == "f64" else torch.float32

    def __getitem__(self, name: str) -> torch.Tensor:
        return self.tensors[name]

    def __contains__(self, name: str) -> bool:
        return name in self.tensors


def load(path: str | Path) -> Case:
    """Reads a parity case; refuses files of another format or schema major version."""
    path = Path(path)
    with safe_open(str(path), framework="pt") as f:
        header = f.metadata() or {}
        if header.get("format") != FORMAT:
            raise ValueError(f"{path}: not a parity case (format {header.get('format')!r}, expected {FORMAT!r})")
        major = int(header.get("schema_version", "0").split(".")[0])
        if major != SCHEMA_MAJOR:
            raise ValueError(f"{path}: parity-case schema {header.get('schema_version')}, this reader knows {SCHEMA_MAJOR}.x")
        tensors = {k: f.get_tensor(k) for k in f.keys()}
    return Case(tensors=tensors, meta=json.loads(header["case"]), path=path)
