"""Shared fixtures: a small trained run, and the `slicc` CLI to compare against."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

import slicc

REPO = Path(__file__).resolve().parents[3]
# A small network and few episodes: the tests check what the bindings compute, not learning.
SMALL = {"learn.hidden": 32, "learn.batch_size": 16, "learn.replay_capacity": 2000}


@pytest.fixture(scope="session")
def cli() -> str:
    """The `slicc` binary: $SLICC_BIN, else the workspace's target/{release,debug}/slicc."""
    given = os.environ.get("SLICC_BIN")
    if given:
        assert Path(given).is_file(), f"SLICC_BIN={given} is not a file"
        return given
    for profile in ("release", "debug"):
        path = REPO / "target" / profile / "slicc"
        if path.is_file():
            return str(path)
    found = shutil.which("slicc")
    if found is None:
        pytest.skip("no slicc binary: build it (cargo build -p slicc-cli) or set SLICC_BIN")
    return found


@pytest.fixture(scope="session")
def small_run(tmp_path_factory) -> Path:
    """A SLiCC run of 20 episodes, trained through slicc.train."""
    out = tmp_path_factory.mktemp("runs") / "slicc-small"
    return slicc.train(out=out, episodes=20, seed=5, progress=False, **SMALL)


@pytest.fixture
def ctrl_c():
    """Python's own Ctrl-C handler for the test: a process started in the background by a
    non-interactive shell (`cmd &`, nohup) inherits SIGINT ignored, and Python then installs
    no handler, so an `os.kill(pid, SIGINT)` would raise nothing."""
    import signal

    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, before)
