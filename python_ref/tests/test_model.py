"""The torch evaluation of an exported ``model.safetensors`` against onnxruntime running the
same model's f64 ONNX graph (an independent implementation of SCHEMA.md), and bad files."""

from __future__ import annotations

import re
import struct

import numpy as np
import onnxruntime as ort
import pytest
import torch

from conftest import REPO, record
from hemopinn_ref.model import FrozenModel

TINY = REPO / "models" / "reference" / "tiny"


def random_points(model: FrozenModel, n: int, seed: int):
    rng = np.random.default_rng(seed)
    vessel = rng.integers(0, model.shape.vessels, n)
    length = model.tables["vessel.length_m"].numpy()[vessel]
    return vessel, rng.random(n) * length, rng.random(n) * 3.0 * model.period


@pytest.mark.parametrize("dtype,onnx_file,tol", [(torch.float64, "model.f64.onnx", 1e-12), (torch.float32, "model.onnx", 1e-5)])
def test_fields_match_onnxruntime(dtype, onnx_file, tol):
    model = FrozenModel(TINY / "model.safetensors", dtype=dtype)
    vessel, x, t = random_points(model, 5000, seed=4)
    ours = model.evaluate(vessel, x, t)
    np_dtype = np.float64 if dtype == torch.float64 else np.float32
    ort_model = ort.InferenceSession(str(TINY / onnx_file))
    theirs = ort_model.run(None, {"vessel": vessel.astype(np.int64), "x": x.astype(np_dtype), "t": t.astype(np_dtype)})
    errors = {}
    for out, value in zip(ort_model.get_outputs(), theirs):
        diff = np.abs(ours[out.name].numpy().astype(np.float64) - value)
        i = int(diff.argmax())
        errors[out.name] = diff[i] / np.abs(value).max()
        assert errors[out.name] <= tol, (
            f"field {out.name}: relative error {errors[out.name]:.3e} at vessel {vessel[i]}, x {x[i]:.4f} m, "
            f"t {t[i]:.4f} s (torch {ours[out.name][i].item()!r}, onnxruntime {value[i]!r})"
        )
    record(f"model {str(dtype).replace('torch.', '')} vs onnxruntime: " + ", ".join(f"{k} {v:.1e}" for k, v in errors.items()))


def test_sites_and_lambdas_are_read():
    model = FrozenModel(TINY / "model.safetensors")
    assert model.lambdas["lambda_u"] == pytest.approx(1.1)
    wave = model.waveform("cuff", 64)
    assert wave["P"].shape == (64,) and torch.isfinite(wave["P"]).all()
    with pytest.raises(ValueError, match="unknown site"):
        model.waveform("nowhere")
    with pytest.raises(ValueError, match="vessel index out of range"):
        model.evaluate([7], [0.0], [0.0])


def test_other_formats_are_refused(tmp_path):
    raw = (TINY / "model.safetensors").read_bytes()
    n = struct.unpack("<Q", raw[:8])[0]
    header = re.sub(rb'"schema_version":"1\.\d"', b'"schema_version":"2.0"', raw[8 : 8 + n])
    assert len(header) == n
    bad = tmp_path / "v2.safetensors"
    bad.write_bytes(raw[:8] + header + raw[8 + n :])
    with pytest.raises(ValueError, match="schema 2.0"):
        FrozenModel(bad)
    with pytest.raises(Exception):
        FrozenModel(tmp_path / "missing.safetensors")
    # A corrupted file (its last tensor bytes flipped) fails the content hash, in this reader
    # as in the Rust one.
    flipped = tmp_path / "flipped.safetensors"
    flipped.write_bytes(raw[:-32] + bytes(b ^ 0xFF for b in raw[-32:]))
    with pytest.raises(ValueError, match="corrupt"):
        FrozenModel(flipped)
