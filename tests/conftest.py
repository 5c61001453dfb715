"""Shared test fixtures: the repository paths, and the plugin registry and CLI runner of the
shipped test kit (``secact.testing``, a pytest plugin)."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from secact.testing import CliResult, run_cli  # noqa: F401  (tests import them from here)

# The exudyn backend loads exudyn's fast build; a test module that imported exudyn first would
# get the regular build in this process, whose last bits differ from the fast build that the
# `secact` subprocesses of the split-process tests load. Load it the backend's way, first.
from secact.plugins.sim_exudyn.simulator import _exudyn  # noqa: E402

_exudyn()

REPO = Path(__file__).resolve().parent.parent
CONFIGS = REPO / "configs"
UDPM_URL = "udpm://239.255.76.67:7667?ttl=0"


@pytest.fixture(scope="session")
def registry(secact_registry):
    """The registry of every installed plugin (the shipped ``secact_registry`` fixture)."""
    return secact_registry


def run_cli_process(*args: str, cwd: Path | None = None, timeout: float = 120,
                    env: dict | None = None) -> subprocess.CompletedProcess:
    """Run ``python -m secact ARGS`` in a new process."""
    return subprocess.run([sys.executable, "-m", "secact", *args], cwd=cwd, timeout=timeout,
                          capture_output=True, text=True, env=env)


@pytest.fixture
def cli(secact_cli):
    """The in-process CLI runner (the shipped ``secact_cli`` fixture)."""
    return secact_cli


def record_short_run(folder: Path, graph: str, duration: float = 0.2) -> Path:
    """Record ``configs/<graph>.yaml`` for ``duration`` s into ``folder`` (its npz beside it);
    the log's path."""
    log = folder / f"{graph}.lcmlog"
    res = run_cli("run", str(CONFIGS / f"{graph}.yaml"), "--duration", str(duration),
                  "--record", str(log), "--no-progress", "--set",
                  f"nodes.log.params.path={folder / (graph + '.npz')}")
    assert res.code == 0, res.err
    return log


def run_two_sides(graph, registry, first: list, second: list, record_first: str = "") -> dict:
    """Run ``graph`` split in two: nodes ``first`` in a thread, ``second`` here, each a Runner
    on the udpm bus (spelt two ways, so that they meet on the wire as two processes do rather
    than share this process's local delivery). ``{"first"|"second": RunResult or the
    RuntimeFault it raised}``."""
    import threading

    from secact.scheduler import Runner, RuntimeFault
    out = {}

    def side(name, runner):
        try:
            out[name] = runner.run()
        except RuntimeFault as exc:
            out[name] = exc
    a = Runner(graph, registry, only=first, bus_url=UDPM_URL, record=record_first)
    b = Runner(graph, registry, only=second, record="",
               bus_url=UDPM_URL + "&recv_buf_size=2097152")
    th = threading.Thread(target=side, args=("first", a))
    th.start()
    side("second", b)
    th.join(timeout=60)
    assert not th.is_alive(), "the first side still runs"
    out["runners"] = (a, b)
    return out
