"""The pyo3 module ``hemopinn`` (python_ref/bindings): the candle runtime against the torch
reference on the same exported model, the Rust trainer from Python, and bad input."""

from __future__ import annotations

import numpy as np
import pytest
import torch

import hemopinn
from conftest import REPO, record
from hemopinn_ref import case as case_io
from hemopinn_ref.model import FrozenModel

TINY = REPO / "models" / "reference" / "tiny" / "model.safetensors"

PATIENT = {
    "id": "py-patient",
    "age_years": 55.0,
    "sex": "female",
    "height_m": 1.65,
    "heart_rate_bpm": 72.0,
    "cfpwv_m_s": 9.0,
    "cuff_sbp_mmhg": 135.0,
    "cuff_dbp_mmhg": 82.0,
}


@pytest.mark.parametrize("precision,tol", [("f64", 1e-12), ("f32", 1e-5)])
def test_runtime_matches_the_torch_reference(precision, tol):
    native = hemopinn.Model(TINY, precision=precision)
    reference = FrozenModel(TINY)
    rng = np.random.default_rng(9)
    n = 4000
    vessel = rng.integers(0, len(native.vessel_names), n).astype(np.int64)
    length = reference.tables["vessel.length_m"].numpy()[vessel]
    x, t = rng.random(n) * length, rng.random(n) * 2.0 * native.period_s
    ours, theirs = native.evaluate(vessel, x, t), reference.evaluate(vessel, x, t)
    errors = {}
    for k in ("u", "P", "A", "Q"):
        assert ours[k].shape == (n,) and ours[k].dtype == np.float64
        diff = np.abs(ours[k] - theirs[k].numpy())
        i = int(diff.argmax())
        errors[k] = diff[i] / np.abs(theirs[k].numpy()).max()
        assert errors[k] <= tol, f"field {k}: {errors[k]:.3e} at vessel {vessel[i]}, x {x[i]}, t {t[i]}: {ours[k][i]!r} vs {theirs[k][i].item()!r}"
    record(f"bindings (candle {precision}) vs torch: " + ", ".join(f"{k} {v:.1e}" for k, v in errors.items()))
    assert native.lambdas == pytest.approx(tuple(reference.lambdas.values()))
    wave = native.waveform("cuff", 16)
    assert wave["t"].shape == (16,) and np.all(np.diff(wave["t"]) > 0)


def test_bad_files_and_inputs_raise_value_errors(tmp_path):
    with pytest.raises(ValueError, match="No such file"):
        hemopinn.Model(tmp_path / "missing.safetensors")
    (tmp_path / "junk.safetensors").write_bytes(b"not a model")
    with pytest.raises(ValueError):
        hemopinn.Model(tmp_path / "junk.safetensors")
    with pytest.raises(ValueError, match="precision"):
        hemopinn.Model(TINY, precision="f16")
    m = hemopinn.Model(TINY)
    with pytest.raises(ValueError, match="vessel"):
        m.evaluate(np.array([99]), np.array([0.0]), np.array([0.0]))
    with pytest.raises(ValueError, match="unknown site"):
        m.waveform("nowhere")


def test_parity_case_from_python_is_the_cli_case(hemopinn, tmp_path):
    hemopinn_module = hemopinn  # the CLI fixture
    a, b = tmp_path / "py.safetensors", tmp_path / "cli.safetensors"
    import hemopinn as native

    native.parity_case(a, None, mode="clinical", seed=3, perturb=0.05)
    hemopinn_module("parity-case", "--mode", "clinical", "--seed", "3", "--perturb", "0.05", "--out", str(b))
    assert a.read_bytes() == b.read_bytes()
    case = case_io.load(a)
    assert case.meta["mode"] == "clinical"


def test_patients_from_dicts_are_validated(tmp_path):
    bad = dict(PATIENT, age_years=500.0)
    with pytest.raises(ValueError, match="age_years"):
        hemopinn.parity_case(tmp_path / "x.safetensors", bad)
    with pytest.raises(ValueError, match="sex"):
        hemopinn.parity_case(tmp_path / "x.safetensors", {k: v for k, v in PATIENT.items() if k != "sex"})
    with pytest.raises(ValueError, match="mode"):
        hemopinn.invert(PATIENT, mode="sideways", iters=1)
    with pytest.raises(ValueError, match="patient"):
        hemopinn.invert(42, iters=1)
    assert not (tmp_path / "x.safetensors").exists()


def test_invert_from_python_is_deterministic_and_reports_the_fit():
    runs = [hemopinn.invert(PATIENT, mode="validation", iters=8, rprop=4, seed=5, init="xavier") for _ in range(2)]
    times = {k: runs[0][k] for k in ("wall_time_s", "total_wall_time_s")}
    assert runs[0] == {**runs[1], **times}, "the same seed must give the same run"
    s = runs[0]
    assert s["patient"]["id"] == "py-patient" and s["pinn"]["iterations"] == 12
    c = s["clinical"]
    assert 1.0 < c["co_l_min"] < 15.0 and 60.0 < c["central"]["sbp_mmhg"] < 250.0
    loss = s["pinn"]["loss"]
    assert np.isfinite(loss["total"]) and len(loss) == 7 + 1
    assert c["lambdas"]["rt"] == 1.0 and c["lambdas"]["ct"] == 1.0
    # Twelve iterations from a Xavier draw give no solution of the equations: the physics
    # check says so.
    physics = s["pinn"]["physics_check"]
    assert not physics["passed"] and not s["pinn"]["trusted"]
    assert physics["mass"]["worst"] > 0.005 and len(physics["resolve"]["sites"]) == 3


def _without_times(x):
    """A summary without its wall times and run id (what differs between two equal runs)."""
    if isinstance(x, dict):
        return {k: _without_times(v) for k, v in x.items() if "wall" not in k and k != "run_id"}
    if isinstance(x, list):
        return [_without_times(v) for v in x]
    return x


def test_invert_from_python_is_the_command_line_s_answer(hemopinn, tmp_path):
    """The bindings and `hemopinn invert` run one pipeline: the same options give the same
    summary, bit for bit (wall times and run ids aside), for a PINN trained again on a denser
    design after its first network failed, and for the classical method."""
    import json

    runs = {
        "pinn": (
            dict(mode="validation", init="xavier", rprop=4, iters=8, refine_points=384),
            ["--mode", "validation", "--init", "xavier", "--rprop", "4", "--iters", "8", "--refine-points", "384"],
        ),
        "classical": (
            dict(mode="validation", method="classical", tree_at_prior=True),
            ["--mode", "validation", "--method", "classical", "--tree-at-prior"],
        ),
    }
    for name, (kwargs, args) in runs.items():
        out = tmp_path / name
        hemopinn("invert", *args, "--out", str(out))
        cli = json.loads((out / "summary.json").read_text())
        py = hemopinn_module().invert(**kwargs)
        assert _without_times(py) == _without_times(cli), name
        if name == "pinn":
            # The first network (12 iterations from a Xavier draw) failed: the answer is the
            # second training's.
            assert "rejected" in py["pinn"] and py["pinn"]["settings"]["interior_points"] == 384


def test_torch_training_reference_runs_and_lowers_the_loss(hemopinn, tmp_path):
    """A short torch run (the full comparison with the Rust trainer is in BENCHMARKS.md)."""
    from conftest import hemopinn_bin
    from hemopinn_ref import train

    out = tmp_path / "torch.json"
    assert train.main(["--rprop", "10", "--lbfgs", "15", "--threads", "1", "--hemopinn", str(hemopinn_bin()), "--json", str(out)]) == 0
    import json

    r = json.loads(out.read_text())
    path = tmp_path / "case.safetensors"
    hemopinn("parity-case", "--out", str(path))
    initial = float(case_io.load(path)["rust.loss"])
    assert r["loss"] < 0.1 * initial, (r["loss"], initial)
    assert r["evaluations"] >= 25 and torch.isfinite(torch.tensor(r["co_l_min"]))


def test_cohort_and_simulate_match_the_cli(hemopinn, tmp_path):
    """The bindings' cohort is `hemopinn cohort generate` (same draws, readings and truth), and
    `simulate` on a subject's full tree reproduces its recorded cuff reading and CO."""
    import tomllib

    out = tmp_path / "cohort"
    hemopinn("cohort", "generate", "--n", "2", "--seed", "4", "--cuff-error-sd", "3", "--out", str(out))
    ours = hemopinn_module().cohort(2, seed=4, cuff_error_sd=3.0)
    assert [p["id"] for p in ours] == ["subject_001", "subject_002"]
    for p in ours:
        cli = tomllib.loads((out / "patients" / f"{p['id']}.toml").read_text())
        for key in ("age_years", "cfpwv_m_s", "cuff_sbp_mmhg", "cuff_dbp_mmhg"):
            assert p[key] == pytest.approx(cli[key], rel=1e-12), key
        assert p["known"] == pytest.approx(cli["known"], rel=1e-12)
    # The truth's central SBP carries no device error; `simulate` uses the default grid, the
    # cohort the wave-speed grid scaled to the patient: they agree within 0.5 mmHg (and the
    # sampled mean flows to 1e-4).
    first = ours[0]
    solved = hemopinn_module().simulate(first, tree="reymond96")
    csbp, truth = solved["metrics"]["central"]["sbp_mmhg"], first["known"]["csbp_mmhg"]
    assert solved["metrics"]["co_l_min"] == pytest.approx(first["known"]["co_l_min"], rel=1e-4)
    assert abs(csbp - truth) <= 0.5, (csbp, truth)
    record(
        f"bindings cohort = CLI cohort (2 subjects, seed 4, device SD 3); simulate reymond96 cSBP "
        f"{csbp:.2f} vs truth {truth:.2f} mmHg"
    )


def hemopinn_module():
    """The extension module (the name ``hemopinn`` is taken by the CLI fixture in this file)."""
    import importlib

    return importlib.import_module("hemopinn")


def test_study_config_takes_the_radial_options():
    """``study_config`` makes what ``validate --radial --radial-sd`` makes (the cuff alone by
    default); a bad SD is a ValueError naming the argument."""
    default = hemopinn.study_config(mode="clinical")
    assert not default["use_radial"] and default["prior"]["radial_sd_mmhg"] == 2.0
    beat = hemopinn.study_config(mode="clinical", radial=True, radial_sd=4.0)
    assert beat["use_radial"] and beat["prior"]["radial_sd_mmhg"] == 4.0
    assert {k: v for k, v in beat.items() if k not in ("use_radial", "prior")} == {
        k: v for k, v in default.items() if k not in ("use_radial", "prior")
    }
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="radial_sd"):
            hemopinn.study_config(mode="clinical", radial_sd=bad)


def test_study_config_takes_the_model_form_term():
    """``model_pulse_sd`` is ``--model-pulse-sd``: the default posterior has the model-form
    term, 0 removes it, a negative or non-finite SD is a ValueError naming the argument."""
    default = hemopinn.study_config(mode="clinical")
    assert default["prior"]["pulse_log_sd"] == 0.44
    assert hemopinn.study_config(mode="clinical", model_pulse_sd=0.0)["prior"]["pulse_log_sd"] == 0.0
    for bad in (-0.1, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="model_pulse_sd"):
            hemopinn.study_config(mode="clinical", model_pulse_sd=bad)
    # The central pulse's term, ``model_amplification_sd`` (``--model-amplification-sd``).
    assert default["prior"]["amplification_log_sd"] == 0.2
    none = hemopinn.study_config(mode="clinical", model_amplification_sd=0.0)
    assert none["prior"]["amplification_log_sd"] == 0.0
    for bad in (-0.1, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="model_amplification_sd"):
            hemopinn.study_config(mode="clinical", model_amplification_sd=bad)


def test_a_batch_without_threads_or_patients_is_refused(tmp_path):
    config = hemopinn.study_config(mode="clinical")
    with pytest.raises(ValueError, match="threads = 0"):
        hemopinn.study_together([PATIENT], config, threads=0)
    with pytest.raises(ValueError, match="patients is empty"):
        hemopinn.study_together([], config)
    from hemopinn import study

    with pytest.raises(ValueError, match="batch = 0: must be at least 1"):
        study.run(tmp_path / "cohort", tmp_path / "out", config, batch=0, progress=None)
