"""onnxruntime timing for benches/eval.rs: the model graphs in DIR at DIR/points.json, one
thread, median of 5 runs."""

import json
import sys
import time
from pathlib import Path

import numpy as np
import onnxruntime as ort

d = Path(sys.argv[1])
pts = json.loads((d / "points.json").read_text())
for name, dt in (("model.onnx", np.float32), ("model.f64.onnx", np.float64)):
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = 1
    s = ort.InferenceSession(str(d / name), opts, providers=["CPUExecutionProvider"])
    feed = {"vessel": np.array(pts["vessel"], dtype=np.int64), "x": np.array(pts["x"], dtype=dt), "t": np.array(pts["t"], dtype=dt)}
    times = []
    for _ in range(5):
        t0 = time.perf_counter()
        s.run(None, feed)
        times.append((time.perf_counter() - t0) * 1e3)
    print(f"onnxruntime {name} ({np.dtype(dt).name}, 1 thread): median {sorted(times)[2]:.1f} ms")
