"""Checks an exported hemopinn model with the reference Python tools (called by
tests/export_onnx.rs): onnx.checker (full check) on both graphs, onnxruntime's outputs against
the Rust evaluation of the same model at the points in points.json, the composite f64 atan
over a wide range, and the safetensors file and metadata read by the `safetensors` package.

Usage: python check_export.py DIR   (DIR holds model.*, points.json, atan.f64.onnx)
Prints one line per check with the measured error; exits non-zero on a failure.
"""

import json
import sys
from pathlib import Path

import numpy as np
import onnx
import onnxruntime as ort
from safetensors import safe_open

TOL = {"f32": 1e-5, "f64": 1e-12}


def ort_model(path):
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = 1
    return ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])


def main(d: Path) -> int:
    failures = []
    pts = json.loads((d / "points.json").read_text())
    vessel = np.array(pts["vessel"], dtype=np.int64)
    ref = {k: np.array(pts[k]) for k in ("u", "P", "A", "Q")}
    for name, tag, dt in (("model.onnx", "f32", np.float32), ("model.f64.onnx", "f64", np.float64)):
        model = onnx.load(str(d / name))
        onnx.checker.check_model(model, full_check=True)
        print(f"{name}: onnx.checker full_check passed (opset {model.opset_import[0].version}, IR {model.ir_version})")
        out = ort_model(d / name).run(
            None, {"vessel": vessel, "x": np.array(pts["x"], dtype=dt), "t": np.array(pts["t"], dtype=dt)}
        )
        for field, got in zip(("u", "P", "A", "Q"), out):
            assert got.dtype == dt, (name, field, got.dtype)
            want = ref[field]
            err = np.abs(got.astype(np.float64) - want) / np.abs(want).max()
            i = int(err.argmax())
            line = (
                f"{name} {field}: max relative error {err.max():.3e} over {len(want)} points "
                f"(worst at point {i}: vessel {vessel[i]}, onnxruntime {got[i]!r}, rust {want[i]!r})"
            )
            print(line)
            if not err.max() <= TOL[tag]:
                failures.append(line)
    # The composite atan of the f64 graph over a wide range, against numpy.
    z = np.concatenate(
        [
            np.linspace(-10, 10, 20001),
            np.logspace(-300, 300, 2001),
            -np.logspace(-300, 300, 2001),
            [0.0, 1.0, -1.0, np.nextafter(1.0, 2.0), np.nextafter(1.0, 0.0), 1e308, -1e308],
        ]
    )
    y = ort_model(d / "atan.f64.onnx").run(None, {"z": z})[0]
    want = np.arctan(z)
    nz = want != 0
    rel = np.abs(y[nz] - want[nz]) / np.abs(want[nz])
    line = f"composite f64 atan: max relative error {rel.max():.3e} over {len(z)} arguments in [-1e308, 1e308]"
    print(line)
    if not (rel.max() <= 1e-15 and np.all(y[~nz] == 0.0)):
        failures.append(line)
    # safetensors and its metadata.
    with safe_open(str(d / "model.safetensors"), framework="np") as f:
        meta = f.metadata()
        keys = set(f.keys())
        emb = f.get_tensor("net.embedding")
    for k in ("format", "schema_version", "tree_id", "patient_id", "units", "dtype", "summary"):
        if k not in meta:
            failures.append(f"safetensors metadata lacks '{k}'")
    if meta.get("format") != "hemopinn-frozen-model" or emb.dtype != np.float64:
        failures.append(f"safetensors: format {meta.get('format')}, embedding {emb.dtype}")
    print(f"model.safetensors: {len(keys)} tensors, metadata keys {sorted(meta)}, schema {meta.get('schema_version')}")
    for f in failures:
        print("FAILED:", f)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1])))
