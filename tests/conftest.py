"""Shared test fixtures: the repository paths, the plugin registry and a CLI runner."""
from __future__ import annotations

import contextlib
import io
import os
import subprocess
import sys
from pathlib import Path

import pytest

# The exudyn backend loads exudyn's fast build; a test module that imported exudyn first would
# get the regular build in this process, whose last bits differ from the fast build that the
# `secact` subprocesses of the split-process tests load. Load it the backend's way, first.
from secact.plugins.sim_exudyn.simulator import _exudyn  # noqa: E402

_exudyn()

REPO = Path(__file__).resolve().parent.parent
CONFIGS = REPO / "configs"
UDPM_URL = "udpm://239.255.76.67:7667?ttl=0"


@pytest.fixture(scope="session")
def registry():
    """The registry of every installed plugin."""
    from secact.host import Host
    return Host().registry


class CliResult:
    """Exit code and output of one CLI call."""

    def __init__(self, code: int, out: str, err: str):
        self.code, self.out, self.err = code, out, err


def run_cli(*args: str, cwd: Path | None = None) -> CliResult:
    """Run ``secact ARGS`` in this process (fast) and capture its output."""
    from secact.cli import main
    out, err = io.StringIO(), io.StringIO()
    old = os.getcwd()
    try:
        if cwd is not None:
            os.chdir(cwd)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(list(args))
    finally:
        os.chdir(old)
    return CliResult(code, out.getvalue(), err.getvalue())


def run_cli_process(*args: str, cwd: Path | None = None, timeout: float = 120,
                    env: dict | None = None) -> subprocess.CompletedProcess:
    """Run ``python -m secact ARGS`` in a new process."""
    return subprocess.run([sys.executable, "-m", "secact", *args], cwd=cwd, timeout=timeout,
                          capture_output=True, text=True, env=env)


@pytest.fixture
def cli():
    """The in-process CLI runner."""
    return run_cli
