"""Checks that run before a graph starts: the loop-stability check of every feedback loop the
graph's nodes declare (:meth:`secact.node.Node.control_loops`)."""
from __future__ import annotations

import dataclasses

import numpy as np
from dataclasses import dataclass, field

from .errors import ConfigError
from .graph import Graph
from .host import Registry
from .node import Node
from .scheduler import Runner
from .stability import CheckReport, Thresholds, check_loops, tune_loops
from .stability.tune import GainParams, moved_joints


@dataclass
class PreCheck:
    """The outcome of the pre-run checks of a graph."""

    report: CheckReport | None
    #: what the check could not judge, said beside its verdict: checking switched off by the
    #: graph, a technique node that declares no loop (its simulation unchecked)
    notes: list = field(default_factory=list)
    #: the graph switched the check off (checks.stability.enabled: false)
    disabled: bool = False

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
    loops, runner, _ = collect_loops_and_nodes(graph, registry)
    return loops, runner


def collect_loops_and_nodes(graph: Graph, registry: Registry) -> tuple[list, Runner, dict]:
    """:func:`collect_loops`, and the nodes built (by name)."""
    runner = Runner(graph, registry, record="")
    nodes = runner.build_nodes()
    loops = [loop for node in nodes.values() for loop in node.control_loops()]
    sources = [node for node in nodes.values() if type(node).primary_poses is not Node.primary_poses]
    return _share_poses(loops, sources), runner, nodes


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
        line = graph.lines.line(("checks", "stability", "enabled"))
        return PreCheck(None, [f"stability check DISABLED by the graph ({graph.file}"
                               f"{f':{line}' if line else ''}: checks.stability.enabled: false): "
                               f"no loop of it is checked"], disabled=True)
    loops, runner, nodes = collect_loops_and_nodes(graph, registry)
    declaring = {lp.node for lp in loops}
    notes = [f"node '{n}' is a technique but declares no feedback loop (control_loops()): "
             f"the check cannot judge its simulation's stability" for n, node in nodes.items()
             if graph.nodes[n].node_type.kind == "technique" and n not in declaring]
    if not loops:
        return PreCheck(None, notes)
    return PreCheck(check_loops(loops, th, runner._make_simulator), notes)


def tune_plan(loops: list, nodes: dict, primary=None) -> tuple[list, dict, dict]:
    """What ``secact tune`` searches, per simulated loop: ``(reference loops, {loop: fixed
    mask}, {loop: GainParams})``. Fixed (kept as declared): passive joints, the primary joints
    (those the loop's poses, sampled along the primary motion, move by more than 1 degree, plus
    the fnmatch patterns ``primary``) and joints the node runs at (or above) the hardware gains.
    The others, the low-gain DOFs, are searched from the hardware gains down."""
    from .namematch import select
    refs, fixed, params = [], {}, {}
    for lp in loops:
        if lp.kind != "simulation":
            continue
        names = lp.joint_names
        hw_kp, hw_kd = np.asarray(lp.model.hw_kp, float), np.asarray(lp.model.hw_kd, float)
        prismatic = np.array([j.is_prismatic for j in lp.model.joints], dtype=bool)
        keep = (moved_joints(lp.pose_array(50), prismatic=prismatic) | lp.passive
                | (lp.kp >= hw_kp * (1 - 1e-9)))
        for pat in primary or ():
            hit = np.zeros(len(names), dtype=bool)
            hit[select(pat, names)] = True
            if not hit.any():
                raise ConfigError(f"--primary: '{pat}' matches no joint of loop '{lp.name}'", None)
            keep |= hit
        refs.append(lp.with_gains(kp=np.where(keep, lp.kp, hw_kp), kd=np.where(keep, lp.kd, hw_kd)))
        fixed[lp.name] = keep
        node = nodes.get(lp.node)
        params[lp.name] = getattr(type(node), "GAIN_PARAMS", None) or GainParams()
    return refs, fixed, params


def tune(graph: Graph, registry: Registry, primary=None, kd_rule: str = "auto",
         damping_target: float = 0.7):
    """The lowest gains meeting the graph's thresholds for the low-gain joints of every
    simulated (technique) loop (:func:`tune_plan` says which), searched as fractions of the
    robot's hardware gains (:class:`TuneResult`); written under the node's declared
    ``GAIN_PARAMS`` names. Hardware loops are not tuned: their gains are the robot's."""
    loops, runner, nodes = collect_loops_and_nodes(graph, registry)
    refs, fixed, params = tune_plan(loops, nodes, primary)
    if not refs:
        return None
    # Eight steps per joint (0.4 % resolution in log f over [1e-3, 1]) keep SIMON under 10 s.
    return tune_loops(refs, thresholds(graph), runner._make_simulator, fixed=fixed,
                      gain_params=params, kd_rule=kd_rule, damping_target=damping_target,
                      global_iters=10, joint_iters=6)
