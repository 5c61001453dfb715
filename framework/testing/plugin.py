"""The pytest plugin of :mod:`secact.testing` (registered under pytest's ``pytest11`` entry
point, so it is active wherever secact is installed): fixtures for testing secact plugins.

Disable it with ``pytest -p no:secact``.
"""
from __future__ import annotations

import pytest

from . import harness, make_registry, run_cli, run_graph as _run_graph


@pytest.fixture(scope="session")
def secact_extra_plugins():
    """``(name, module)`` pairs registered in addition to the installed plugins; override this
    session fixture in a ``conftest.py`` to test a plugin module that is not installed."""
    return []


@pytest.fixture(scope="session")
def secact_registry(secact_extra_plugins):
    """The plugin registry: every installed plugin (yours once installed) plus
    ``secact_extra_plugins``."""
    return make_registry(secact_extra_plugins)


@pytest.fixture
def node_harness(secact_registry, tmp_path):
    """A factory ``node_harness(node_type, params, robot=..., simulator=..., rate_hz=...,
    base_dir=...)`` of :class:`secact.testing.NodeHarness` on ``secact_registry`` (``base_dir``
    defaults to the test's ``tmp_path``); every harness made is stopped after the test."""
    made = []

    def make(node_type, params=None, **kw):
        kw.setdefault("base_dir", tmp_path)
        h = harness(secact_registry, node_type, params, **kw)
        made.append(h)
        return h
    yield make
    for h in made:
        if h.started:
            h.node.stop()


@pytest.fixture
def run_graph(secact_registry, tmp_path):
    """A function ``run_graph(graph, sets=(), duration=None, check=True, faults_ok=False)``
    that runs a graph
    file (or mapping) in lockstep with :func:`secact.testing.run_graph`, recording into
    ``tmp_path``, and returns the :class:`secact.testing.GraphRun` (summary, messages by
    channel, log digest)."""
    count = [0]

    def run(graph, **kw):
        count[0] += 1
        kw.setdefault("record", tmp_path / f"run{count[0]}.lcmlog")
        return _run_graph(secact_registry, graph, **kw)
    return run


@pytest.fixture
def secact_cli():
    """:func:`secact.testing.run_cli`: ``secact_cli("check", "graph.yaml", cwd=...)`` gives
    the exit code, stdout and stderr."""
    return run_cli
