"""The node base class that plugins derive from, and the context the runner hands each node.

A node reads its input ports for tick ``k``, computes, and returns its output messages for tick
``k``; the scheduler stamps ``utime`` and ``tick`` on them and publishes them on the bus. Nodes
never talk to each other except through the bus, so a graph split across processes behaves the
same as in one process.
"""
from __future__ import annotations

import logging
from collections import Counter
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Mapping

if TYPE_CHECKING:  # pragma: no cover
    from .model import RobotModel
    from .simulator import Simulator


class NodeContext:
    """What a node gets from the runner: its name, timing, paths, the robot model and a simulator
    factory (both from the graph's ``defaults`` unless the node's params override them)."""

    def __init__(self, name: str, graph_name: str, rate_hz: float, base_dir: Path,
                 robot_loader: Callable[[], "RobotModel"] | None = None,
                 simulator_factory: Callable[..., "Simulator"] | None = None,
                 mode: str = "lockstep", defaults: Mapping[str, Any] | None = None):
        self.name = name
        self.graph_name = graph_name
        self.rate_hz = float(rate_hz)
        self.dt = 1.0 / self.rate_hz
        self.base_dir = Path(base_dir)
        self.mode = mode
        self.defaults = dict(defaults or {})
        self.log = logging.getLogger(f"secact.node.{name}")
        #: Counters this node reports in its status and the end-of-run summary.
        self.counters: Counter[str] = Counter()
        #: How many ticks the run is to have (duration x rate), or ``None`` if not known: lets
        #: a node preallocate what it keeps per tick instead of growing it mid-run.
        self.ticks: int | None = None
        #: Faults this node reported with :meth:`report_fault` (a run with any ends with exit 1).
        self.faults: list[str] = []
        self._robot_loader = robot_loader
        self._simulator_factory = simulator_factory
        self._robot = None
        #: Set by the runner: gives the graph's first primary pose (see :attr:`initial_pose`).
        self.initial_pose_provider: Callable[[], Any] | None = None
        #: Set by the runner: the output ports whose messages someone takes (see
        #: :meth:`output_wanted`); ``None``: not known, every port is wanted.
        self.wanted_outputs: set[str] | None = None
        #: Set by the runner before :meth:`Node.stop` when the run ends on a fault (a node raised,
        #: a peer failed): its reason, else "". A node's own end-of-run verdicts can then say
        #: they follow from it instead of guessing a cause (no command came because the
        #: technique raised at tick 0, not because it was not running).
        self.run_fault: str = ""

    def output_wanted(self, port: str) -> bool:
        """Whether anything takes what this node publishes on output ``port``: a node of the
        graph reads its channel, the run records it, or it goes on a multicast bus where
        observers may follow. A node may skip building an output nobody takes (ask in
        ``start``: the answer holds for the run)."""
        return self.wanted_outputs is None or port in self.wanted_outputs

    def report_fault(self, reason: str) -> None:
        """Say that this run must not end as a success: e.g. a driver that ended holding because
        it rejected its input. The run goes on (the node decides whether to hold); at the end
        the summary lists the reason and ``secact run`` exits 1. Repeated reasons are kept once."""
        if reason not in self.faults:
            self.faults.append(reason)
            self.log.error("%s", reason)

    @property
    def initial_pose(self):
        """The first pose of the graph's primary motion (array in the robot's joint order), or
        ``None``: where a simulated or emulated robot starts when its params give no pose. The
        runner takes it from the graph's source node (``primary_poses``)."""
        return None if self.initial_pose_provider is None else self.initial_pose_provider()

    def resolve(self, path: str | Path) -> Path:
        """A path from the node's params, relative to the graph file's folder."""
        p = Path(path).expanduser()
        return p if p.is_absolute() else (self.base_dir / p)

    @property
    def robot(self) -> "RobotModel":
        """The graph's robot model (``defaults.robot``), loaded once and shared."""
        if self._robot is None:
            if self._robot_loader is None:
                raise RuntimeError(f"node '{self.name}' needs a robot model: set defaults.robot "
                                   f"in the graph")
            self._robot = self._robot_loader()
        return self._robot

    def make_simulator(self, overrides=None, model=None) -> "Simulator":
        """A new simulator of the graph's backend (``defaults.simulator``) for ``model``
        (default: the graph's robot) with :class:`secact.simulator.SimOverrides`."""
        if self._simulator_factory is None:
            raise RuntimeError(f"node '{self.name}' needs a simulator: set defaults.simulator")
        return self._simulator_factory(model if model is not None else self.robot, overrides)

    def time(self, tick: int) -> float:
        """Graph time in seconds of ``tick``."""
        return tick * self.dt


class Node:
    """Base class of every node type.

    Subclasses implement :meth:`tick`, and optionally :meth:`start`, :meth:`stop`,
    :meth:`summary` and :meth:`control_loops`. ``params`` has been validated against the node
    type's JSON schema, with schema defaults filled in.
    """

    #: True for a node type that simulates the robot (:meth:`NodeContext.make_simulator`): a
    #: graph without ``defaults.simulator`` is refused when it loads.
    NEEDS_SIMULATOR = False

    def __init__(self, ctx: NodeContext, params: Mapping[str, Any]):
        self.ctx = ctx
        self.params = dict(params)

    def start(self) -> None:
        """Called once, after every node of the graph is constructed and before tick 0."""

    def tick(self, k: int, inputs: Mapping[str, Any]) -> Mapping[str, Any] | None:
        """Compute tick ``k``.

        ``inputs`` maps each bound input port to its message for tick ``k`` (for an input
        declared with ``delay: d``, the message of tick ``k - d``, ``None`` before there is one;
        for ``latest: true`` the newest message received, which may be older or ``None``; an
        unbound optional input is ``None``). In ``realtime`` and ``robot`` modes an input whose
        tick has not arrived is the newest older message (``None`` before the first one) and
        counts as a late input; an input written by a node in another process is always read
        that way. Return a mapping of output port to message; a port left out publishes
        nothing this tick. A returned message is handed to the readers in this process as the
        object itself: build a new message every tick, do not change one after returning it.
        """
        raise NotImplementedError

    def stop(self) -> Mapping[str, Any] | None:
        """Called once after the last tick, also after a fault: leave hardware safe here.

        May return final output messages (port -> message), which are published once more
        (tick = last tick + 1): a driver sends its hold command to the robot this way."""
        return None

    @classmethod
    def validate_params(cls, params: Mapping[str, Any], base_dir: Path,
                        defaults: Mapping[str, Any]) -> list:
        """Checks of the params beyond their JSON schema (joint names in the robot model, files
        that must exist ...), run when the graph loads. ``base_dir`` is the graph's folder,
        ``defaults`` the graph's defaults. Return ``[(key_path, message)]`` with the key path
        relative to ``params``; default: nothing to check."""
        return []

    @classmethod
    def output_files(cls, params: Mapping[str, Any], base_dir: Path) -> list:
        """The files this node writes (a sink's ``.npz``), as paths: the run refuses to start
        when two outputs of it, or an output and one of its inputs (the graph file, the robot
        file, a log it replays), are one file, before anything is written. Default: none."""
        return []

    @classmethod
    def validate_wiring(cls, inputs: Mapping[str, str], outputs: Mapping[str, str],
                        params: Mapping[str, Any] | None = None) -> list:
        """Checks of how the node is bound, run when the graph loads: ``inputs`` and ``outputs``
        map bound ports to channels, ``params`` are the node's (given to an override that
        takes them: an input a param makes needed). Return ``[(key_path, message)]`` (key path
        relative to the node, e.g. ``("inputs",)``); default: nothing to check."""
        return []

    def summary(self) -> list[str]:
        """Lines for the end-of-run summary (beside the counters)."""
        return []

    def primary_poses(self, n: int):
        """Up to ``n`` poses (rows in the robot's joint order) that this node's motion goes
        through, or ``None``. Sources of a known trajectory give them, so that the stability
        check of a loop that follows the motion (the hardware's) samples it along the motion
        even where no technique declares poses. Default: ``None``."""
        return None

    def control_loops(self) -> list:
        """Feedback loops this node closes, as :class:`secact.stability.LoopSpec` records, for
        the pre-deployment stability check. Default: none."""
        return []
