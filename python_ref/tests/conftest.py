"""Shared fixtures: the ``hemopinn`` binary that writes parity cases, and a report of every
measured error, printed at the end of the run."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
MEASURED: list[str] = []


def hemopinn_bin() -> Path:
    """The release ``hemopinn`` binary: $HEMOPINN_BIN, else $CARGO_TARGET_DIR or target/."""
    if "HEMOPINN_BIN" in os.environ:
        return Path(os.environ["HEMOPINN_BIN"])
    target = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    return target / "release" / "hemopinn"


@pytest.fixture(scope="session")
def hemopinn(tmp_path_factory):
    """Runs the hemopinn CLI; skips nothing: a missing binary is a failure with the fix."""
    exe = hemopinn_bin()
    if not exe.exists():
        pytest.fail(f"{exe} not found: build it with `cargo build --release -p hemopinn` or set HEMOPINN_BIN")

    def run(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run([str(exe), *args], check=True, capture_output=True, text=True)

    return run


def record(line: str) -> None:
    """Adds a measured figure to the end-of-run report."""
    MEASURED.append(line)


def pytest_terminal_summary(terminalreporter):
    if MEASURED:
        terminalreporter.section("measured parity (max relative error)")
        for line in MEASURED:
            terminalreporter.write_line(line)
