"""Torch training reference (docs/pinn.md): the same problem as ``hemopinn invert``,
trained in f64 with torch's Rprop (warm-up) and L-BFGS (strong Wolfe), reporting CO, cSBP,
the loss and the wall time.

The problem (collocation design, scales, junction plan, initial weights) is the one the Rust
trainer builds for the patient: ``hemopinn parity-case`` writes it at the initial point and
this module rebuilds every loss term from it (:mod:`hemopinn_ref.loss`). As in the Rust
trainer, the Rprop warm-up keeps the learned lambdas at their priors (their gradient is
masked: Rprop's sign steps would push a bounded lambda into the flat tail of its arctan).

Usage::

    python -m hemopinn_ref.train [--patient FILE] [--mode validation|clinical] \
        [--rprop 100] [--lbfgs 4000] [--seed 1] [--json OUT]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import torch

from . import case as case_io
from .loss import Problem
from .network import Network


def write_case(patient: str | None, mode: str, seed: int, out: Path, hemopinn: str) -> None:
    """Has the Rust CLI write the problem of ``patient`` at its initial point."""
    args = [hemopinn, "parity-case", "--mode", mode, "--seed", str(seed), "--out", str(out)]
    if patient:
        args += ["--patient", patient]
    done = subprocess.run(args, capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"hemopinn parity-case failed: {done.stderr.strip()}")


def clinical(problem: Problem, x: torch.Tensor, samples: int = 512) -> dict:
    """CO (L/min), SV (ml), central and cuff SBP/DBP (mmHg) and the lambdas at ``x``."""
    m = problem.meta
    with torch.no_grad():
        lam = problem.lambdas(x)
        lam_u = float(lam["lambda_u"])
        net = Network(problem.shape, x)
        times = torch.arange(samples, dtype=problem.dtype) * (problem.period / samples)

        def pressure(site: str) -> torch.Tensor:
            v, xi = m["sites"][site]
            vessel = torch.full((samples,), v, dtype=torch.long)
            out = net(vessel, torch.full((samples,), float(xi), dtype=problem.dtype), times, problem.period)
            pv = m["venous_pressure_pa"]
            return (pv + lam_u * (m["p_offset_pa"] - pv + m["p_scale_pa"] * out[:, 1])) / m["pa_per_mmhg"]

        central, cuff = pressure("aortic_root"), pressure("cuff")
    sv = lam_u * m["stroke_volume_m3"]
    return {
        "co_l_min": sv * 60.0 / problem.period * 1e3,
        "sv_ml": sv * 1e6,
        "central_sbp_mmhg": float(central.max()),
        "central_dbp_mmhg": float(central.min()),
        "cuff_sbp_mmhg": float(cuff.max()),
        "cuff_dbp_mmhg": float(cuff.min()),
        "lambdas": {k: (float(v) if v is not None else 1.0) for k, v in lam.items()},
    }


def train(problem: Problem, rprop: int, lbfgs: int, log=print) -> tuple[torch.Tensor, dict]:
    """Rprop warm-up then L-BFGS on the flat vector; returns the final x and a run record."""
    x = problem.initial().requires_grad_(True)
    base = problem.shape.parameters
    physics = slice(base, base + len(problem.physical))
    evaluations = 0
    start = time.perf_counter()

    def closure(mask: bool):
        def f():
            nonlocal evaluations
            evaluations += 1
            opt.zero_grad()
            loss = problem.evaluate(x).loss
            loss.backward()
            if evaluations % 500 == 0:
                lam_u = float(problem.lambdas(x.detach())["lambda_u"])
                log(f"evaluation {evaluations}: loss {float(loss.detach()):.4e}, lambda_u {lam_u:.5f}, "
                    f"{time.perf_counter() - start:.0f} s")
            if mask:
                x.grad[physics] = 0.0
            return loss

        return f

    opt = torch.optim.Rprop([x], lr=1e-2, etas=(0.5, 1.2), step_sizes=(1e-6, 50.0))
    for _ in range(rprop):
        opt.step(closure(mask=True))
    log(f"rprop: {rprop} iterations, loss {float(problem.evaluate(x.detach()).loss.detach()):.4e}")
    reason = "none"
    if lbfgs > 0:
        opt = torch.optim.LBFGS(
            [x], lr=1.0, max_iter=lbfgs, max_eval=int(lbfgs * 1.25) + 25, history_size=100,
            tolerance_grad=1e-12, tolerance_change=1e-16, line_search_fn="strong_wolfe",
        )
        opt.step(closure(mask=False))
        state = opt.state[opt._params[0]]
        iterations = state.get("n_iter", 0)
        reason = "max_iter" if iterations >= lbfgs else "converged (tolerance or evaluation budget)"
    else:
        iterations = 0
    wall = time.perf_counter() - start
    final = problem.evaluate(x.detach())
    record = {
        "rprop_iterations": rprop,
        "lbfgs_iterations": iterations,
        "evaluations": evaluations,
        "stop": reason,
        "loss": float(final.loss.detach()),
        "terms": {k: (float(v.detach()) if v is not None else None) for k, v in final.terms.items()},
        "wall_s": wall,
    }
    return x.detach(), record


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m hemopinn_ref.train", description=__doc__.split("\n\n")[0])
    ap.add_argument("--patient", help="patient file (TOML); default: the embedded default patient")
    ap.add_argument("--mode", default="validation", choices=["validation", "clinical", "forward"])
    ap.add_argument("--rprop", type=int, default=100, help="Rprop warm-up iterations (default 100)")
    ap.add_argument("--lbfgs", type=int, default=4000, help="L-BFGS iterations (default 4000)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--threads", type=int, default=0, help="torch CPU threads (0: torch's default)")
    ap.add_argument("--json", help="write the result here (atomically)")
    ap.add_argument("--hemopinn", default=os.environ.get("HEMOPINN_BIN", "hemopinn"), help="the hemopinn binary")
    args = ap.parse_args(argv)
    for name in ("rprop", "lbfgs"):
        if getattr(args, name) < 0:
            ap.error(f"--{name} {getattr(args, name)}: must be >= 0")
    if args.threads > 0:
        torch.set_num_threads(args.threads)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "problem.safetensors"
        write_case(args.patient, args.mode, args.seed, path, args.hemopinn)
        problem = Problem(case_io.load(path), dtype=torch.float64)
    print(f"patient {problem.meta['patient_id']}: mode {args.mode}, {problem.parameters} parameters, "
          f"{problem.vessel.numel()} points")
    x, record = train(problem, args.rprop, args.lbfgs)
    result = {"patient_id": problem.meta["patient_id"], "mode": args.mode, "seed": args.seed,
              **clinical(problem, x), **record}
    if not all(math.isfinite(v) for v in (result["loss"], result["co_l_min"], result["central_sbp_mmhg"])):
        print(f"training diverged: {json.dumps(result)}", file=sys.stderr)
        return 1
    print(f"{record['lbfgs_iterations']} L-BFGS iterations ({record['stop']}) in {record['wall_s']:.1f} s: "
          f"CO {result['co_l_min']:.3f} L/min, cSBP {result['central_sbp_mmhg']:.2f} mmHg, "
          f"cuff {result['cuff_sbp_mmhg']:.1f}/{result['cuff_dbp_mmhg']:.1f} mmHg, loss {record['loss']:.3e}")
    if args.json:
        out = Path(args.json)
        tmp = out.with_suffix(out.suffix + ".tmp")
        tmp.write_text(json.dumps(result, indent=2))
        tmp.replace(out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
