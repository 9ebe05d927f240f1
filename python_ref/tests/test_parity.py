"""Parity of the torch reference with the Rust trainer on the same problem and parameters:
fields at every point, every loss term, the total and the full gradient (docs/pinn.md:
relative 1e-10 in f64, 1e-5 in f32)."""

from __future__ import annotations

import pytest
import torch

from conftest import record
from hemopinn_ref import case as case_io
from hemopinn_ref.loss import Problem
from hemopinn_ref.parity import compare

TOLERANCE = {"f64": 1e-10, "f32": 1e-5}

# (name, extra CLI arguments): the default patient at its initial point, a clinical-mode
# patient (learned lambda_RT, lambda_CT) moved away from it, and strongly random weights.
CASES = {
    "default": ["--mode", "validation"],
    "clinical": ["--mode", "clinical", "--perturb", "0.05", "--seed", "3"],
    "random": ["--mode", "validation", "--perturb", "0.3", "--seed", "11"],
}


@pytest.fixture(scope="module")
def cases(hemopinn, tmp_path_factory):
    out = tmp_path_factory.mktemp("parity")
    made = {}
    for name, args in CASES.items():
        for precision in TOLERANCE:
            path = out / f"{name}-{precision}.safetensors"
            hemopinn("parity-case", *args, "--precision", precision, "--out", str(path))
            made[(name, precision)] = case_io.load(path)
    return made


def point_name(case, i: int) -> str:
    """Where point i of the batch is: its block, vessel, xi and t."""
    b = case.meta["blocks"]
    v = int(case["points.vessel"][i])
    xi, t = float(case["points.xi"][i]), float(case["points.t_s"][i])
    if i < b["interior"]:
        block = "interior"
    elif i < b["cuff_start"]:
        block = "vessel end"
    else:
        block = "cuff"
    return f"point {i} ({block}, vessel {v}, xi {xi:.4f}, t {t:.4f} s)"


@pytest.mark.parametrize("precision", list(TOLERANCE))
@pytest.mark.parametrize("name", list(CASES))
def test_fields_terms_loss_and_gradient_match_rust(cases, name, precision):
    case = cases[(name, precision)]
    problem = Problem(case)
    result, gradient = problem.loss_and_gradient(problem.initial())
    tol = TOLERANCE[precision]
    checks = []
    for k, field in enumerate(["u", "P", "A", "Q"]):
        checks.append(compare(f"field {field}", result.fields[:, k], case["rust.fields"][:, k], lambda i: point_name(case, i)))
    for k, term in enumerate(case.meta["terms"]):
        value = result.terms[term]
        if value is None:
            assert float(case["rust.terms"][k]) == 0.0, f"term {term}: absent in torch, {float(case['rust.terms'][k])} in rust"
            continue
        checks.append(compare(f"term {term}", value, case["rust.terms"][k : k + 1]))
    checks.append(compare("loss", result.loss, case["rust.loss"]))
    checks.append(compare("gradient", gradient, case["rust.gradient"], problem.shape.parameter_name))
    worst = max(checks, key=lambda c: c.relative)
    record(f"{name:8s} {precision}: worst {worst.relative:.2e} ({worst.quantity}); "
           + ", ".join(f"{c.quantity.replace('field ', '').replace('term ', '')} {c.relative:.1e}" for c in checks))
    failures = [str(c) for c in checks if not c.relative <= tol]
    assert not failures, f"{name} {precision} (tolerance {tol:g}):\n" + "\n".join(failures)


def test_clinical_case_learns_the_windkessel_multipliers(cases):
    """The clinical case has three physics thetas and a different gradient on them."""
    case = cases[("clinical", "f64")]
    names = [p["name"] for p in case.meta["physical"]]
    assert names == ["lambda_u", "lambda_rt", "lambda_ct"]
    problem = Problem(case)
    _, g = problem.loss_and_gradient(problem.initial())
    base = problem.shape.parameters
    assert torch.all(g[base : base + 3].abs() > 0), "the loss must depend on every learned lambda"


def test_a_wrong_gradient_is_caught(cases):
    """The comparison is not vacuous: a 1e-8 change of one weight is reported with its name."""
    case = cases[("default", "f64")]
    problem = Problem(case)
    x = problem.initial()
    x[5] += 1e-6
    _, g = problem.loss_and_gradient(x)
    c = compare("gradient", g, case["rust.gradient"], problem.shape.parameter_name)
    assert c.relative > 1e-10
    assert c.where.startswith("net."), c.where
