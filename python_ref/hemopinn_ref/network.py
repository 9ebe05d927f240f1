"""The PINN of docs/pinn.md: one MLP for all vessels.

Input ``[cos(w t), sin(w t), ..., cos(M w t), sin(M w t), xi, e_v]`` (w = 2 pi / T, xi = x/L,
e_v a learned scalar per vessel), tanh hidden layers, a linear output layer giving
``(u_hat, p_hat)``. Parameters are one flat vector, laid out as the Rust trainer and
``model.safetensors`` lay them out: for each layer its weight ``W`` ([inputs, outputs],
row-major, ``z = a W + b``) then its bias, and last the embedding.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch


@dataclass(frozen=True)
class Shape:
    """Network shape: Fourier harmonics M, hidden layers, width, vessels."""

    harmonics: int
    layers: int
    width: int
    vessels: int

    @property
    def inputs(self) -> int:
        """Input width 2M + 2."""
        return 2 * self.harmonics + 2

    def weight_shapes(self) -> list[tuple[int, int]]:
        """(inputs, outputs) of every layer, input layer first."""
        return [(self.inputs, self.width)] + [(self.width, self.width)] * (self.layers - 1) + [(self.width, 2)]

    @property
    def parameters(self) -> int:
        """Number of trainable scalars (weights, biases, embedding)."""
        return sum(r * c + c for r, c in self.weight_shapes()) + self.vessels

    def parameter_name(self, index: int) -> str:
        """Human name of entry ``index`` of the flat vector, e.g. ``net.2.weight[3, 17]``."""
        at = 0
        for layer, (r, c) in enumerate(self.weight_shapes()):
            if index < at + r * c:
                k = index - at
                return f"net.{layer}.weight[{k // c}, {k % c}]"
            at += r * c
            if index < at + c:
                return f"net.{layer}.bias[{index - at}]"
            at += c
        if index < at + self.vessels:
            return f"net.embedding[{index - at}]"
        return f"extra[{index - at - self.vessels}]"


class Network:
    """The MLP with its parameters as views into one flat tensor."""

    def __init__(self, shape: Shape, flat: torch.Tensor):
        if flat.numel() < shape.parameters:
            raise ValueError(f"parameter vector has {flat.numel()} entries, the network needs {shape.parameters}")
        self.shape = shape
        self.layers: list[tuple[torch.Tensor, torch.Tensor]] = []
        at = 0
        for r, c in shape.weight_shapes():
            w = flat[at : at + r * c].view(r, c)
            at += r * c
            self.layers.append((w, flat[at : at + c]))
            at += c
        self.embedding = flat[at : at + shape.vessels]

    def features(self, vessel: torch.Tensor, xi: torch.Tensor, t: torch.Tensor, period: float) -> torch.Tensor:
        """The N x (2M + 2) input matrix."""
        w = 2.0 * math.pi / period
        cols = []
        for k in range(1, self.shape.harmonics + 1):
            cols.append(torch.cos(k * w * t))
            cols.append(torch.sin(k * w * t))
        cols.append(xi)
        cols.append(self.embedding[vessel])
        return torch.stack(cols, dim=1)

    def __call__(self, vessel: torch.Tensor, xi: torch.Tensor, t: torch.Tensor, period: float) -> torch.Tensor:
        """Raw outputs (u_hat, p_hat), N x 2."""
        a = self.features(vessel, xi, t, period)
        last = len(self.layers) - 1
        for i, (w, b) in enumerate(self.layers):
            a = a @ w + b
            if i < last:
                a = torch.tanh(a)
        return a
