"""Validation studies of a cohort on a Ray cluster: ``hemopinn validate`` with Ray as the engine.

    python -m hemopinn.study --cohort DIR --out DIR [--address auto|ray://HOST:PORT] [options]

Every subject not yet finished is one Ray task (one CPU; the Rust inverse runs on one thread
inside it) that returns the subject's record, or with ``--batch P`` every P subjects are one
task whose PINN trainings are evaluated as one batch (``hemopinn validate --batch``; the
records are the same); the driver writes each record to
``OUT/subjects/ID.json`` as it arrives, so an interrupted study loses only the subjects in
flight, and a rerun with the same settings skips the finished ones (records of other settings
are refused, never mixed). A task whose worker dies is retried by Ray (``--max-retries``).
At the end the driver writes the report files of ``hemopinn validate``: ``validation.json``,
``VALIDATION.md``, ``correlation.png``, ``bland_altman.png``.

Without ``--address`` the driver starts a local Ray instance (``--num-cpus`` workers, default
all cores). With ``--address`` it joins an existing cluster; every node then needs this
package installed (``pip install 'hemopinn[ray]'``); the cohort and the output folder need to be
visible to the driver only (patients travel to the tasks and records back as values).
"""

from __future__ import annotations

import argparse
import signal
import sys
import time
from pathlib import Path
from typing import Any, Callable

from . import _native

Progress = Callable[[str], None]


def _subject(patient: dict[str, Any], config: dict[str, Any]) -> dict[str, Any]:
    """One subject's record, computed on one thread (the body of a Ray task)."""
    return _native.study_subject(patient, config, threads=1)


def _batch(patients: list[dict[str, Any]], config: dict[str, Any]) -> list[dict[str, Any]]:
    """The records of subjects inverted together on one thread of compute (the body of a
    batched Ray task); a failed subject's entry is ``{"id": ID, "error": MESSAGE}``."""
    return _native.study_together(patients, config, threads=1)


def run(
    cohort: str | Path,
    out: str | Path,
    config: dict[str, Any],
    address: str | None = None,
    num_cpus: int | None = None,
    max_retries: int = 3,
    progress: Progress | None = print,
    batch: int = 1,
) -> dict[str, Any]:
    """Runs the study of ``cohort`` with ``config`` (from ``hemopinn.study_config``) into
    ``out`` and returns the report (``validation.json``) as a dict, with "computed" and
    "reused" added (the subject ids of each kind in this invocation).

    ``address``: None starts a local Ray instance with ``num_cpus`` CPUs (all when None) unless
    Ray is already initialised in this process; otherwise "auto" or "ray://HOST:PORT". Raises
    RuntimeError naming every subject that failed (the others' records are written).
    ``batch``: subjects a task inverts together (1: one subject a task).
    """
    import ray

    if batch < 1:
        raise ValueError(f"batch = {batch}: must be at least 1")
    say = progress or (lambda _msg: None)
    start = time.monotonic()
    patients = _native.study_patients(cohort)
    subjects_dir = Path(out) / "subjects"
    records: dict[str, dict[str, Any]] = {}
    reused: list[str] = []
    todo = []
    for p in patients:
        done = _native.study_finished(p, config, subjects_dir)
        if done is None:
            todo.append(p)
        else:
            records[p["id"]] = done
            reused.append(p["id"])
    say(f"{len(patients)} subjects: {len(reused)} finished earlier, {len(todo)} to run")
    failed: dict[str, str] = {}
    pending: dict[Any, str] = {}
    workers = 0
    started_here = False
    if todo:
        if not ray.is_initialized():
            started_here = True
            if address is None:
                # Records are kilobytes: a small object store (Ray's minimum is 75 MB) keeps the
                # instance light on machines with a small /dev/shm.
                ray.init(
                    num_cpus=num_cpus,
                    object_store_memory=128 * 1024**2,
                    include_dashboard=False,
                    logging_level="warning",
                )
            else:
                ray.init(address=address, logging_level="warning")
        try:
            workers = int(ray.cluster_resources().get("CPU", 0))
            remote = ray.remote(num_cpus=1, max_retries=max_retries, retry_exceptions=False)
            if batch == 1:
                task = remote(_subject)
                pending.update({task.remote(p, config): [p["id"]] for p in todo})
            else:
                task = remote(_batch)
                chunks = [todo[i : i + batch] for i in range(0, len(todo), batch)]
                pending.update({task.remote(c, config): [p["id"] for p in c] for c in chunks})
            while pending:
                ready, _ = ray.wait(list(pending), num_returns=1)
                for ref in ready:
                    sids = pending.pop(ref)
                    try:
                        got = ray.get(ref)
                    except Exception as e:  # a subject's error or a task out of retries
                        text = str(e).strip()
                        for sid in sids:
                            failed[sid] = text.splitlines()[-1] if text else repr(e)
                            say(f"{sid}: FAILED: {failed[sid]}")
                        continue
                    for record in got if batch > 1 else [got]:
                        sid = record["id"]
                        if "error" in record:
                            failed[sid] = record["error"]
                            say(f"{sid}: FAILED: {failed[sid]}")
                            continue
                        _native.study_write_record(subjects_dir, record)
                        records[sid] = record
                        estimate = record.get("pinn") or record["classical"]
                        say(
                            f"{len(records)}/{len(patients)} {sid}: CO {estimate['co_l_min']:.2f} "
                            f"vs {record['true_co_l_min']:.2f} L/min"
                        )
        except KeyboardInterrupt:
            for ref in pending:
                ray.cancel(ref, force=True)
            say(f"interrupted: {len(records)} of {len(patients)} records are written; rerun to resume")
            raise
        finally:
            if started_here:
                ray.shutdown()
    if failed:
        raise RuntimeError(
            f"{len(failed)} subjects failed (the other records are written): "
            + "; ".join(f"{k}: {v}" for k, v in sorted(failed.items()))
        )
    wall_s = time.monotonic() - start
    report = _native.study_report(
        [records[p["id"]] for p in patients], config, out, max(workers, 1), wall_s, reused
    )
    report["computed"] = [p["id"] for p in todo]
    report["reused"] = reused
    return report


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="python -m hemopinn.study",
        description="The validation study of a cohort (hemopinn validate) on a Ray cluster.",
    )
    ap.add_argument("--cohort", required=True, help="cohort folder (patients/*.toml with their [known] truth)")
    ap.add_argument("--out", required=True, help="output folder (subjects/ID.json and the report)")
    ap.add_argument("--address", default=None, help="an existing cluster: 'auto' or 'ray://HOST:PORT' (default: a local instance)")
    ap.add_argument("--num-cpus", type=int, default=None, help="CPUs of the local instance (default: all cores)")
    ap.add_argument("--max-retries", type=int, default=3, help="retries of a task whose worker died (default 3)")
    ap.add_argument("--batch", type=int, default=1, help="subjects a task inverts together, their PINN trainings as one batch (default 1)")
    ap.add_argument("--mode", default="validation", choices=["validation", "clinical"])
    ap.add_argument("--iters", type=int, default=4000, help="SSBroyden2 iterations per subject (default 4000)")
    ap.add_argument("--rprop", type=int, default=None, help="Rprop warm-up iterations (default: 0 pretrained, 100 xavier)")
    ap.add_argument("--methods", default="both", choices=["both", "classical"])
    ap.add_argument("--init", default="pretrained", choices=["pretrained", "xavier"])
    ap.add_argument("--all-iters", action="store_true", help="no stop when the answer has settled")
    ap.add_argument("--interior-points", type=int, default=None, help="interior collocation points per vessel")
    ap.add_argument("--refine-points", type=int, default=1024, help="points of the retraining of an untrusted PINN; 0: never")
    ap.add_argument("--classical-iters", type=int, default=None, help="classical optimiser budget (default by mode)")
    ap.add_argument("--radial-sd", type=float, default=None, help="clinical mode: SD of the radial beat's values, mmHg (default 2)")
    ap.add_argument("--radial", action="store_true", help="clinical mode: fit the patients' radial waveforms as well as the cuff (off by default)")
    ap.add_argument("--tree-at-prior", action="store_true", help="keep each tree fitted at the prior (no refits at the answer)")
    return ap


def main(argv: list[str] | None = None) -> int:
    """The command line; returns the exit status."""
    args = _parser().parse_args(argv)
    try:
        config = _native.study_config(
            mode=args.mode,
            iters=args.iters,
            rprop=args.rprop,
            methods=args.methods,
            init=args.init,
            all_iters=args.all_iters,
            interior_points=args.interior_points,
            refine_points=args.refine_points,
            classical_iters=args.classical_iters,
            radial=args.radial,
            radial_sd=args.radial_sd,
            tree_at_prior=args.tree_at_prior,
        )
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    # SIGTERM (a scheduler stopping the job) ends the study like Ctrl-C: finished records stay.
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    try:
        report = run(args.cohort, args.out, config, args.address, args.num_cpus, args.max_retries, batch=args.batch)
    except KeyboardInterrupt:
        return 130
    except (ValueError, RuntimeError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    pinn = report.get("pinn")
    pinn_text = f"PINN r(CO) {pinn['co']['pearson_r']:.4f}, r(cSBP) {pinn['csbp']['pearson_r']:.4f}; " if pinn else ""
    c = report["classical"]
    print(
        f"{report['subjects']} subjects in {report['total_wall_s']:.1f} s ({len(report['computed'])} computed, "
        f"{len(report['reused'])} reused): {pinn_text}classical r(CO) {c['co']['pearson_r']:.4f}, "
        f"r(cSBP) {c['csbp']['pearson_r']:.4f}; wrote {args.out}/{{VALIDATION.md, validation.json, "
        "correlation.png, bland_altman.png, subjects/}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
