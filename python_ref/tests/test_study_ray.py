"""The Ray study driver (``hemopinn.study``, issue 21) on a local Ray instance of 2 CPUs: four
subjects with a short schedule give the records of ``hemopinn validate`` on the same subjects
and settings (wall times aside); a worker killed mid-run loses no finished subject, Ray's retry
completes the study, and a rerun recomputes nothing. Batched (``validate --batch``, Ray's
``batch``), the records are the same."""

from __future__ import annotations

import json
import os
import signal
import threading
import time
from pathlib import Path

import ray

import hemopinn as hp
from hemopinn import study

from conftest import record

# A short schedule: 50 SSBroyden2 iterations from the shipped network, no retraining, three
# classical iterations (about 15 s of one core per subject).
SHORT = dict(mode="validation", iters=50, refine_points=0, classical_iters=3, tree_at_prior=True)
CLI_SHORT = ["--iters", "50", "--refine-points", "0", "--classical-iters", "3", "--tree-at-prior"]


def _without_wall_times(value):
    """A record with its compute times (the only fields that may differ) removed."""
    if isinstance(value, dict):
        return {k: _without_wall_times(v) for k, v in value.items() if k not in ("wall_s", "total_wall_s", "mean_wall_s")}
    if isinstance(value, list):
        return [_without_wall_times(v) for v in value]
    return value


def _records(folder: Path) -> dict[str, dict]:
    return {p.stem: json.loads(p.read_text()) for p in sorted((folder / "subjects").glob("*.json"))}


def _subject_workers() -> list[int]:
    """PIDs of Ray workers now running a study task (Ray titles a busy worker by its task)."""
    pids = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            cmdline = (entry / "cmdline").read_bytes()
        except OSError:
            continue
        if cmdline.startswith(b"ray::_subject"):
            pids.append(int(entry.name))
    return pids


def _kill_a_worker_after_the_first_record(subjects: Path, killed: dict, stop: threading.Event) -> None:
    """Waits for the first finished record, keeps its text, then SIGKILLs a busy worker."""
    while not stop.is_set():
        done = sorted(subjects.glob("*.json")) if subjects.exists() else []
        busy = _subject_workers()
        if done and busy:
            killed["before"] = {p.stem: p.read_text() for p in done}
            killed["pid"] = busy[0]
            os.kill(busy[0], signal.SIGKILL)
            return
        time.sleep(0.2)


def test_a_ray_study_gives_the_records_of_validate_survives_a_killed_worker_and_resumes(hemopinn, tmp_path):
    cohort, cli_out, ray_out = tmp_path / "cohort", tmp_path / "validate", tmp_path / "ray"
    hemopinn("cohort", "generate", "--n", "4", "--seed", "1", "--out", str(cohort))

    t0 = time.monotonic()
    hemopinn("validate", "--cohort", str(cohort), "--out", str(cli_out), "--jobs", "1", *CLI_SHORT)
    cli_s = time.monotonic() - t0

    config = hp.study_config(**SHORT)
    killed: dict = {}
    stop = threading.Event()
    killer = threading.Thread(
        target=_kill_a_worker_after_the_first_record, args=(ray_out / "subjects", killed, stop), daemon=True
    )
    killer.start()
    t0 = time.monotonic()
    try:
        report = study.run(cohort, ray_out, config, num_cpus=2, progress=None)
    finally:
        stop.set()
        killer.join()
    ray_s = time.monotonic() - t0
    record(f"Ray study, 4 subjects, 2 CPUs, one worker killed: {ray_s:.1f} s (hemopinn validate --jobs 1: {cli_s:.1f} s)")

    # A worker was killed while it ran a subject, after at least one record was written.
    assert "pid" in killed, "no busy Ray worker was found to kill"
    assert not ray.is_initialized(), "the driver shuts down the instance it started"
    # The study completed: every subject computed, the report files written.
    assert report["subjects"] == 4 and sorted(report["computed"]) == sorted(_records(cli_out))
    for name in ("validation.json", "VALIDATION.md", "correlation.png", "bland_altman.png"):
        assert (ray_out / name).stat().st_size > 0, name
    # No finished subject lost: the records written before the kill are still there, unchanged.
    after = _records(ray_out)
    for sid, text in killed["before"].items():
        assert json.loads(text) == after[sid], sid

    # The records are those of `hemopinn validate` (same subjects, same settings), wall times aside.
    cli = _records(cli_out)
    assert sorted(after) == sorted(cli)
    for sid in cli:
        assert _without_wall_times(after[sid]) == _without_wall_times(cli[sid]), sid
    # The two reports agree too.
    cli_report = json.loads((cli_out / "validation.json").read_text())
    ray_report = json.loads((ray_out / "validation.json").read_text())
    for key in ("pinn", "classical", "pinn_minus_classical"):
        assert _without_wall_times(ray_report[key]) == _without_wall_times(cli_report[key]), key

    # A rerun recomputes nothing (and starts no Ray instance) and leaves the records as they are.
    mtimes = {p.name: p.stat().st_mtime_ns for p in (ray_out / "subjects").glob("*.json")}
    again = study.run(cohort, ray_out, config, num_cpus=2, progress=None)
    assert again["computed"] == [] and sorted(again["reused"]) == sorted(cli)
    assert {p.name: p.stat().st_mtime_ns for p in (ray_out / "subjects").glob("*.json")} == mtimes

    # Batched (issue 55): `hemopinn validate --batch 4` (the four PINN trainings evaluated as one
    # batch) and a Ray study of two tasks of two subjects give the same records.
    cli_batch, ray_batch = tmp_path / "validate_batch", tmp_path / "ray_batch"
    t0 = time.monotonic()
    hemopinn("validate", "--cohort", str(cohort), "--out", str(cli_batch), "--batch", "4", *CLI_SHORT)
    batch_s = time.monotonic() - t0
    t0 = time.monotonic()
    study.run(cohort, ray_batch, config, num_cpus=2, progress=None, batch=2)
    ray_batch_s = time.monotonic() - t0
    record(f"batched: hemopinn validate --batch 4 {batch_s:.1f} s, Ray batch=2 on 2 CPUs {ray_batch_s:.1f} s")
    assert "batched" in json.loads((cli_batch / "validation.json").read_text())
    for folder in (cli_batch, ray_batch):
        got = _records(folder)
        assert sorted(got) == sorted(cli), folder
        for sid in cli:
            assert _without_wall_times(got[sid]) == _without_wall_times(cli[sid]), (folder, sid)


def test_a_ray_study_refuses_records_of_other_settings(hemopinn, tmp_path):
    cohort, out = tmp_path / "cohort", tmp_path / "out"
    hemopinn("cohort", "generate", "--n", "1", "--seed", "3", "--out", str(cohort))
    patient = hp.study_patients(cohort)[0]
    config = hp.study_config(**SHORT)
    other = hp.study_config(**SHORT, methods="classical")
    # A record made with `other` (the classical baseline alone: seconds), as an earlier
    # invocation leaves it.
    rec = hp.study_subject(patient, other, threads=1)
    hp.study_write_record(out / "subjects", rec)
    try:
        study.run(cohort, out, config, num_cpus=1, progress=None)
    except ValueError as e:
        assert "other study settings" in str(e)
    else:
        raise AssertionError("a record of other settings was mixed into the study")
