"""Comparison of the reference with the Rust values: the maximum relative error of a
quantity, with where it occurs and both values, for test messages and reports."""

from __future__ import annotations

from dataclasses import dataclass

import torch


@dataclass
class Mismatch:
    """The largest difference of one quantity, relative to the quantity's largest magnitude."""

    quantity: str
    relative: float
    index: int
    where: str
    reference: float
    rust: float

    def __str__(self) -> str:
        return (
            f"{self.quantity}: max relative error {self.relative:.3e} at {self.where} "
            f"(torch {self.reference:.17g}, rust {self.rust:.17g})"
        )


def compare(quantity: str, reference: torch.Tensor, rust: torch.Tensor, where=lambda i: f"index {i}") -> Mismatch:
    """``max |reference - rust| / max |rust|`` (elementwise relative for a scalar)."""
    ref = reference.detach().to(torch.float64).reshape(-1)
    other = rust.detach().to(torch.float64).reshape(-1)
    if ref.shape != other.shape:
        raise ValueError(f"{quantity}: torch has {ref.numel()} values, rust {other.numel()}")
    diff = (ref - other).abs()
    i = int(torch.argmax(diff))
    scale = float(other.abs().max())
    rel = float(diff[i]) / scale if scale > 0 else float(diff[i])
    if not torch.isfinite(ref).all():
        rel = float("inf")
    return Mismatch(quantity, rel, i, where(i), float(ref[i]), float(other[i]))
