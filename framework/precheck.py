"""Checks that run before a graph starts: the loop-stability check of every feedback loop the
graph's nodes declare (:meth:`secact.node.Node.control_loops`)."""
from __future__ import annotations

import dataclasses

import numpy as np
from dataclasses import dataclass

from .errors import ConfigError
from .graph import Graph
from .host import Registry
from .node import Node
from .scheduler import Runner
from .stability import CheckReport, Thresholds, check_loops, tune_loops


@dataclass
class PreCheck:
    """The outcome of the pre-run checks of a graph."""

    report: CheckReport | None

    @property
    def ok(self) -> bool:
        """True when every check passed (or there was nothing to check)."""
        return self.report is None or self.report.ok

    def failures(self) -> list[str]:
        """One line per failed check (empty when all passed)."""
        if self.ok:
            return []
        return [self.report.verdict()]


def thresholds(graph: Graph) -> Thresholds:
    """The graph's ``checks.stability`` thresholds (validated when the graph loaded)."""
    try:
        return Thresholds.from_dict(graph.checks.get("stability"))
    except ValueError as exc:
        raise ConfigError(str(exc), graph.file, graph.lines.line(("checks", "stability")),
                          ("checks", "stability")) from None


def collect_loops(graph: Graph, registry: Registry) -> tuple[list, Runner]:
    """The loops every node of the graph declares, and the runner that built the nodes (its
    simulator factory is the graph's backend)."""
    runner = Runner(graph, registry, record="")
    nodes = runner.build_nodes()
    loops = [loop for node in nodes.values() for loop in node.control_loops()]
    sources = [node for node in nodes.values() if type(node).primary_poses is not Node.primary_poses]
    return _share_poses(loops, sources), runner


def _share_poses(loops: list, sources: list) -> list:
    """Give loops that declare no poses (a driver does not know the trajectory) the poses of a
    loop on the same robot that does, else those of a source's motion: the hardware follows the
    primary motion, so its loop must be checked along it too, not only at the zero pose."""
    donors = [lp.poses for lp in loops if lp.poses is not None]
    donors += [src.primary_poses for src in sources]
    out = []
    for lp in loops:
        if lp.poses is None:
            for poses in donors:
                if _fits(poses, lp):
                    lp = dataclasses.replace(lp, poses=poses)
                    break
        out.append(lp)
    return out


def _fits(poses, loop) -> bool:
    """Whether ``poses`` (an array or a callable ``poses(n)``) gives rows for ``loop``'s robot."""
    sample = poses(2) if callable(poses) else poses
    return sample is not None and np.ndim(sample) == 2 and np.shape(sample)[1] == loop.model.dof


def stability_check(graph: Graph, registry: Registry) -> PreCheck:
    """Run the stability check of the graph's loops (skipped when ``enabled: false``)."""
    th = thresholds(graph)
    if not th.enabled:
        return PreCheck(None)
    loops, runner = collect_loops(graph, registry)
    if not loops:
        return PreCheck(None)
    return PreCheck(check_loops(loops, th, runner._make_simulator))


def tune(graph: Graph, registry: Registry):
    """The lowest gains meeting the graph's thresholds for every simulated (technique) loop,
    searched as fractions of the robot's hardware gains, so that a graph whose gains are too low
    gets gains that pass (:class:`TuneResult`). Hardware loops are not tuned: their gains are
    the robot's."""
    loops, runner = collect_loops(graph, registry)
    sim = [lp.with_gains(kp=lp.model.hw_kp, kd=lp.model.hw_kd) for lp in loops
           if lp.kind == "simulation"]
    return tune_loops(sim, thresholds(graph), runner._make_simulator) if sim else None
