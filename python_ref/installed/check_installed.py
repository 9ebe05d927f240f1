"""Checks an installed ``hemopinn`` package (``pip install ./python_ref/bindings`` into a fresh
venv with nothing else; ``.ci/run`` does that and runs this file with its Python).

- the committed reference model (``models/reference/tiny``) evaluated by the runtime in f64
  and f32, which must agree to 1e-5 of each field's range, with the lambdas and period of its
  ``model.json``;
- the forward solver on the default patient: the periodic solution's CO equals the inflow's
  (mean flow into the aortic root);
- a short inverse: the classical baseline and 50 SSBroyden2 iterations of the PINN from the
  shipped pre-trained network, in validation mode, agreeing on CO within 5%;
- the study pieces of the Ray driver: ``hemopinn.study`` imports without Ray (Ray is an
  extra: ``pip install './python_ref/bindings[ray]'``) and a study's settings are those of
  ``hemopinn validate``;
- bad input is a ValueError naming the item.

Usage: python check_installed.py REPO
"""

from __future__ import annotations

import json
import pathlib
import sys

import numpy as np

import hemopinn
import hemopinn.study  # noqa: F401  (the Ray driver imports Ray only when a study runs)


def main(repo: pathlib.Path) -> None:
    tiny = repo / "models" / "reference" / "tiny"
    meta = json.loads((tiny / "model.json").read_text())
    m64 = hemopinn.Model(tiny / "model.safetensors", precision="f64")
    m32 = hemopinn.Model(tiny / "model.safetensors", precision="f32")
    assert m64.lambdas == tuple(meta["lambdas"][k] for k in ("u", "rt", "ct")), (m64.lambdas, meta["lambdas"])
    assert abs(m64.period_s - meta["period_s"]) < 1e-12
    rng = np.random.default_rng(3)
    n = 2000
    vessel = rng.integers(0, len(m64.vessel_names), n).astype(np.int64)
    x = rng.random(n) * 0.01
    t = rng.random(n) * m64.period_s
    a, b = m64.evaluate(vessel, x, t), m32.evaluate(vessel, x, t)
    for k in ("u", "P", "A", "Q"):
        assert a[k].shape == (n,) and np.all(np.isfinite(a[k])), k
        err = np.abs(a[k] - b[k]).max() / np.abs(a[k]).max()
        assert err <= 1e-5, f"{k}: f32 vs f64 {err:.2e}"
    print(f"reference model: {len(m64.vessel_names)} vessels, f32 agrees with f64 to 1e-5")

    sim = hemopinn.simulate()
    root = next(p for p in sim["probes"] if p["label"] == "aortic_root")
    co = root["Q_ml_s"].mean() * 60.0 / 1000.0
    assert abs(co - sim["metrics"]["co_l_min"]) <= 1e-9 * co, (co, sim["metrics"]["co_l_min"])
    print(f"simulate: {sim['tree']}, {len(sim['probes'])} probes, CO {co:.3f} L/min, cuff {sim['metrics']['cuff']['sbp_mmhg']:.1f}/{sim['metrics']['cuff']['dbp_mmhg']:.1f} mmHg")

    classical = hemopinn.invert(mode="validation", method="classical")
    pinn = hemopinn.invert(mode="validation", iters=50, all_iters=True)
    c, p = classical["clinical"]["co_l_min"], pinn["clinical"]["co_l_min"]
    assert pinn["pinn"]["iterations"] == 50, pinn["pinn"]["iterations"]
    assert abs(p - c) <= 0.05 * c, f"PINN CO {p:.3f} vs classical {c:.3f}"
    print(f"invert: classical CO {c:.3f} L/min, PINN (50 iterations) {p:.3f} ({100 * (p - c) / c:+.2f}%)")

    config = hemopinn.study_config(mode="clinical")
    assert config["schedule"]["ssbroyden"] == 4000 and config["refine_points"] == 1024, config
    assert config["init"] == "pretrained" and config["methods"] == "both", config
    assert not config["use_radial"] and config["prior"]["radial_sd_mmhg"] == 2.0, config
    beat = hemopinn.study_config(mode="clinical", radial=True, radial_sd=4.0)
    assert beat["use_radial"] and beat["prior"]["radial_sd_mmhg"] == 4.0, beat
    print(f"study: hemopinn.study imports; clinical defaults {config['schedule']['ssbroyden']} iterations, classical budget {config['classical_iters']}")

    for call, word in (
        (lambda: hemopinn.invert(method="sideways"), "method"),
        (lambda: hemopinn.simulate(tree="nowhere"), "tree"),
        (lambda: hemopinn.cohort(0), "n = 0"),
        (lambda: hemopinn.simulate({"age_years": 40.0}), "patient"),
        (lambda: hemopinn.study_config(mode="forward"), "forward"),
        (lambda: hemopinn.study_config(iters=0), "iters"),
        (lambda: hemopinn.study_config(radial_sd=-1.0), "radial_sd"),
        (lambda: hemopinn.study_patients("/nonexistent"), "patients/"),
    ):
        try:
            call()
        except ValueError as e:
            assert word in str(e), (word, str(e))
        else:
            raise AssertionError(f"no error for bad {word}")
    print("installed package: all checks passed")


if __name__ == "__main__":
    main(pathlib.Path(sys.argv[1]))
