"""Running a graph: the lockstep, realtime and robot-clocked schedulers.

- ``lockstep``: deterministic and as fast as possible. Tick ``k`` of a node runs once the inputs
  it needs for tick ``k`` (or ``k - delay``) have arrived over the bus; message times are graph
  times, so two runs of the same graph give byte-identical logs. When ``--only`` leaves some
  nodes to other processes, the processes keep within a small window of ticks of each other
  through a sync channel, and each waits for its remote inputs by tick number.
- ``realtime``: ticks at ``rate_hz`` of the wall clock, numbered from an epoch that every
  process of a split graph agrees on at start (so tick ``k`` is the same instant everywhere).
  The loop waits for a deadline by sleeping on the bus (messages are handled as they arrive) and
  spinning for the last stretch; after an overrun of more than one period it skips to the
  current tick (counted) instead of running late ticks back to back. A node whose input for the
  tick has not arrived gets the newest older message and counts a late input; an input written
  in another process is always read that way (it cannot be waited for).
- ``robot`` (robot-clocked): the process ticks on the arrival of a message on
  ``clock.channel`` (the robot's state): its tick is that message's tick. This is the technique
  side of a robot: the robot's own 1 kHz loop is the clock. Arrival jitter is measured.

In every mode the garbage collector is paused while the loop runs, per-node tick times are
measured, and a node that faults ends the run with the summary and the node's plugin named.
"""
from __future__ import annotations

import copy
import gc
import logging
import math
import os
import socket
import struct
import sys
import time
from collections import Counter, defaultdict, deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

import lcm
import yaml

from . import rtsetup
from .bus import Bus
from .graph import Graph
from .errors import ConfigError, did_you_mean
from .host import Registry
from .msgs import graph_info_t, node_status_t
from .node import Node, NodeContext
from .peers import FAULT_PREFIX, Peers, stamp as stamp_sync
from .ticktrace import EXTRA_GC, EXTRA_PRUNE, EXTRA_STATUS, TickTrace, explain, format_explanation
from .recorder import LogRecorder, RecordError, keep_earlier_recording
from .timing import DurationStats, Lateness

log = logging.getLogger("secact.scheduler")

STATUS_CHANNEL = "SECACT_STATUS"
#: First event of every recording: the graph it was recorded from (graph_info_t).
GRAPH_CHANNEL = "SECACT_GRAPH"
SYNC_CHANNEL = "SECACT_SYNC"
#: After this many ticks, a recording run checks that its log will fit on its disk.
ROOM_CHECK_TICKS = 1000
#: How many ticks a lockstep process may run ahead of the slowest remote process.
SYNC_WINDOW = 32
#: How often a waiting lockstep process repeats its sync message, so late joiners see it.
SYNC_REPEAT_S = 0.02
#: Realtime split: every this many ticks a process announces itself on the sync channel.
SYNC_EVERY_TICKS = 20
#: Lockstep across processes: a reader that has waited this long for a remote message asks its
#: writer to send it again (a datagram lost on the way), and asks again as often while waiting.
RESEND_AFTER_S = 0.05
#: Ticks of sent messages a lockstep writer keeps per channel for such requests (more than the
#: SYNC_WINDOW a reader can lag behind).
RESEND_MEMORY = 4 * SYNC_WINDOW
#: Realtime split: a peer's epoch or start proposal further ahead than this (beyond the start
#: delay) is a clock that is off, not taken.
MAX_CLOCK_SKEW_S = 2.0
#: Robot-clocked: after this many ticks the clock's rate (its messages' time stamps) is
#: checked against the graph's, within RATE_TOLERANCE.
RATE_CHECK_TICKS = 500
RATE_TOLERANCE = 0.05
#: Robot-clocked: a gap of at most this many ticks in the clock is run through (each skipped
#: tick run at once); a larger one ends the run (RuntimeFault).
CATCH_UP_TICKS = 50
#: A reader of every message (PortSpec.every) gets at most this many per tick, the newest.
EVERY_MAX = 256
#: A mailbox keeps messages of at most this many ticks beyond its window (see _Mailbox.put).
FUTURE_TICKS = 4096
#: A message this many ticks older than a channel's latest is a restarted writer or another
#: stream (the latest from now on), not a datagram delivered out of order.
REORDER_TICKS = 64
#: Realtime split: how far ahead of its own start a process proposes the common tick-0 epoch
#: (and so how long it listens for peers starting with it; it never waits for them longer).
REALTIME_START_S = 1.0
#: Realtime wait: the last stretch before a deadline is spun, not slept. The stretch adapts
#: between these bounds to the wake-up overshoot seen (p99 ~0.3 ms on a loaded VM without
#: real-time priority, tens of us with SCHED_FIFO).
SPIN_MIN_S = 0.00003
SPIN_MAX_S = 0.0004
#: The paused collector runs a young-generation pass when this many tracked objects have
#: accumulated and the tick has this much slack.
GC_BACKLOG = 2000
GC_SLACK_S = 0.0005
GC_BACKLOG_LOCKSTEP = 20000
#: Lockstep: a node's tick times are counted into its statistics this many at a time.
TIME_BATCH = 4096


class RuntimeFault(RuntimeError):
    """A fault while running a graph (a node raised, an input never came, ...).

    ``result`` is the run's :class:`RunResult` up to the fault (its summary is printed after a
    fault too), ``node`` the node that faulted (if one did)."""

    def __init__(self, message: str, node: str | None = None):
        super().__init__(message)
        self.node = node
        self.result: RunResult | None = None


class RunInterrupted(KeyboardInterrupt):
    """The run was interrupted (Ctrl-C, or SIGTERM/SIGHUP through the CLI's handler, which
    raises this with ``signal``): raised once every node is stopped (a driver's last hold sent)
    and the recording closed, with ``result``, the run up to the interrupt."""

    def __init__(self, signal_name: str = "SIGINT"):
        super().__init__(signal_name)
        self.signal = signal_name
        self.result: "RunResult | None" = None


@dataclass
class RunResult:
    """What a run did: ticks, timing, lateness, decode errors, node counters and faults."""

    graph: str
    mode: str
    ticks: int
    wall_s: float
    late_ticks: int = 0
    #: the simulator backend of the graph's nodes (``defaults.simulator``), "" for none
    simulator: str = ""
    #: what the pre-run check could not judge (set by ``secact run``: a check the graph
    #: disabled, a technique without loops), kept with the run's summary
    check_notes: list = field(default_factory=list)
    late_inputs: dict[str, int] = field(default_factory=dict)
    decode_errors: dict[str, int] = field(default_factory=dict)
    #: calls of the bus's handle that left messages waiting (a flood, secact.bus.MAX_PER_HANDLE)
    bus_overloaded: int = 0
    #: channel -> messages another process published on a channel this process writes
    foreign_messages: dict[str, int] = field(default_factory=dict)
    counters: dict[str, dict[str, int]] = field(default_factory=dict)
    summaries: dict[str, list[str]] = field(default_factory=dict)
    record: str | None = None
    #: Where an earlier recording at ``record`` was kept (outside lockstep), else ``None``.
    record_kept: str | None = None
    rate_hz: float = 1000.0
    #: Per node: tick time ``{p50, p99, max, mean}`` in microseconds.
    node_timing: dict[str, dict[str, float]] = field(default_factory=dict)
    #: Realtime and robot-clocked: worst lateness (ms), late episodes, longest episode (ticks),
    #: ticks skipped after overruns, p99 lateness of the late ticks (ms).
    lateness: dict[str, float] = field(default_factory=dict)
    #: Robot-clocked: arrival jitter of the clock messages (us: p50, p99, max).
    clock_jitter_us: dict[str, float] = field(default_factory=dict)
    #: What the OS granted for the realtime loop, and what it refused.
    realtime_setup: list[str] = field(default_factory=list)
    #: Faults nodes reported (``ctx.report_fault``) or raised, by node.
    faults: dict[str, list[str]] = field(default_factory=dict)
    #: ``plugin (distribution) / type`` of each node, for naming a node in a fault.
    origins: dict[str, str] = field(default_factory=dict)
    #: Garbage collections that ran inside the loop (0 while it is paused).
    gc_collections: int = 0
    #: CPU time of the process over its wall time while the loop ran.
    cpu_share: float = 0.0
    #: ``--trace-ticks``: where the trace went and its late ticks by cause (ticktrace.py).
    trace_lines: list[str] = field(default_factory=list)
    #: Lockstep split: messages this process asked again after a loss, and sent again.
    resends: dict[str, int] = field(default_factory=dict)
    #: Wall time of the tick loop alone (``wall_s`` also has building, starting and stopping
    #: the nodes).
    loop_s: float = 0.0

    @property
    def realtime_factor(self) -> float:
        """Graph time over wall time (> 1 is faster than real time)."""
        return (self.ticks / self.rate_hz) / self.wall_s if self.wall_s > 0 else float("inf")

    @property
    def ok(self) -> bool:
        """No node faulted."""
        return not any(self.faults.values())

    def format(self) -> str:
        """A one-screen summary."""
        sim = f", simulator {self.simulator}" if self.simulator else ""
        lines = [f"graph {self.graph}: {self.ticks} ticks ({self.mode}{sim}) in {self.wall_s:.2f} s "
                 f"wall, {self.realtime_factor:.2f}x real time, CPU {100 * self.cpu_share:.0f} %"]
        lines += [f"  {line}" for line in self.realtime_setup]
        if self.mode != "lockstep":
            pct = 100.0 * self.late_ticks / max(self.ticks, 1)
            late = self.lateness
            lines.append(f"  late ticks: {self.late_ticks} ({pct:.3f} %)" + (
                f", worst {late.get('worst_ms', 0):.3f} ms, {int(late.get('episodes', 0))} "
                f"episode(s), longest {int(late.get('longest', 0))} tick(s), "
                f"{int(late.get('skipped', 0))} skipped" if self.late_ticks else "")
                + (f", {int(late['caught_up'])} tick(s) the clock skipped run to catch up"
                   if late.get("caught_up") else ""))
        if self.clock_jitter_us:
            j = self.clock_jitter_us
            lines.append(f"  clock arrival jitter: p50 {j['p50']:.0f} us, p99 {j['p99']:.0f} us, "
                         f"max {j['max']:.0f} us")
        late = {k: v for k, v in self.late_inputs.items() if v}
        lines.append("  late inputs: " + (", ".join(f"{k}={v}" for k, v in late.items())
                                           if late else "0"))
        if any(self.resends.values()):
            lines.append(f"  lost on the wire: asked again {self.resends.get('asked', 0)} "
                         f"time(s), sent again {self.resends.get('sent', 0)} message(s)")
        if self.decode_errors:
            lines.append("  decode errors: " + ", ".join(f"{k}={v}" for k, v in
                                                          self.decode_errors.items()))
        if self.bus_overloaded:
            lines.append(f"  bus overloaded {self.bus_overloaded} time(s): more messages "
                         f"arrived at once than a tick takes in (a flood on the bus?); the "
                         f"rest was left to the socket, which drops what it cannot hold")
        if self.node_timing:
            lines.append("  tick time per node (us, p50 / p99 / max): " + ", ".join(
                f"{n} {t['p50']:.0f}/{t['p99']:.0f}/{t['max']:.0f}"
                for n, t in self.node_timing.items()))
        for node, counts in self.counters.items():
            shown = {k: v for k, v in counts.items() if v}
            if shown:
                lines.append(f"  {node}: " + ", ".join(f"{k}={v}" for k, v in shown.items()))
        for node, extra in self.summaries.items():
            lines += [f"  {node}: {line}" for line in extra]
        for node, reasons in self.faults.items():
            for reason in reasons:
                lines.append(f"  FAULT {node} ({self.origins.get(node, '?')}): {reason}")
        lines += [f"  {line}" for line in self.trace_lines]
        if self.record:
            lines.append(f"  recorded: {self.record} (look at it: secact report {self.record})"
                         + (f"; the earlier recording there kept as {self.record_kept}"
                            if self.record_kept else ""))
        return "\n".join(lines)


class _Queue(deque):
    """The messages of one channel one reader has not read yet (see _Mailbox.add_queue)."""


class _Mailbox:
    """Messages received on one channel, by tick, plus the latest one.

    Pruning is amortised O(1): ticks are removed in order from the oldest kept one, falling back
    to a scan only when tick numbers jump (another process's numbering, a skipped stretch)."""

    __slots__ = ("by_tick", "latest", "keep", "low", "queues")

    def __init__(self, keep: int):
        self.by_tick: dict[int, Any] = {}
        self.latest: Any = None
        self.keep = keep
        self.low = 0
        #: per reader of every message (PortSpec.every), the messages not read yet
        self.queues: tuple = ()

    def add_queue(self) -> "_Queue":
        """A queue of every message put from now on (bounded: the oldest fall out)."""
        q = _Queue(maxlen=EVERY_MAX)
        self.queues = self.queues + (q,)
        return q

    def put(self, msg: Any) -> None:
        for q in self.queues:
            q.append(msg)
        tick = msg.tick
        # older ticks are pruned already (a restarted writer's); far future ones are no
        # writer of this graph's (its peers are at most a sync window ahead): kept, a stream
        # of forged tick numbers grew the process by 20 MB/s
        if self.low <= tick <= self.low + self.keep + FUTURE_TICKS:
            self.by_tick[tick] = msg
        latest = self.latest
        # A new publisher session (a restarted upstream process) is the latest at once, even
        # though its ticks start again from 0 (msgauth.py stamps sessions); so is a message
        # far behind the latest (a restarted robot bridge, whose states have no session, or
        # another stream: one forged tick number must not hide the channel for good); a
        # datagram a little older than the latest is a reordered one, and is not.
        if (latest is None or tick >= latest.tick or tick < latest.tick - REORDER_TICKS
                or getattr(msg, "session", 0) != getattr(latest, "session", 0)):
            self.latest = msg

    def prune(self, k: int) -> bool:
        """Drop the messages older than the window; True if that took a scan (tick numbers
        jumped), which a tick trace shows as extra work."""
        limit = k - self.keep
        low = self.low
        if limit <= low:
            return False
        by_tick = self.by_tick
        self.low = limit
        if limit - low == 1:  # the common case: one tick further
            by_tick.pop(low, None)
            return False
        if limit - low > 4 * len(by_tick) + 8:
            for t in [t for t in by_tick if t < limit]:
                del by_tick[t]
            return True
        pop = by_tick.pop
        for t in range(low, limit):
            pop(t, None)
        return False


_FINITE_CHECKS: dict[type, Any] = {}


class MessageShapeError(ValueError):
    """A message's count field (``n``) disagrees with the length of an array it counts."""


def _finite_check(cls):
    """A function telling whether a message of ``cls`` is free of NaN and infinity in its float
    fields (scalars and arrays; nested structs are not looked into): one generated expression,
    the sum of every field (``x - x`` is 0 only for finite ``x``), checked element by element
    only when the sum is not finite (finite terms can overflow). In the same expression each
    counted array's length is compared with its count field; one that differs raises
    :class:`MessageShapeError` (the codec would write another message, or fail)."""
    check = _FINITE_CHECKS.get(cls)
    if check is None:
        arrays, scalars = [], []
        for f, t, d in zip(getattr(cls, "__slots__", ()), getattr(cls, "__typenames__", ()),
                           getattr(cls, "__dimensions__", ())):
            if t in ("double", "float"):
                (arrays if d else scalars).append(f)
        # (array field, its count field): a count that disagrees with its array is encoded
        # wrongly (a short or empty message in the log, or a codec error)
        counted = [(f, d[0]) for f, d in zip(getattr(cls, "__slots__", ()),
                                             getattr(cls, "__dimensions__", ()))
                   if d and len(d) == 1 and isinstance(d[0], str)]
        if not arrays and not scalars and not counted:
            check = _FINITE_CHECKS[cls] = (lambda m: True)
            return check
        fields = arrays + scalars
        # The arrays' sums chained through sum's start, which begins as a float (the scalars'
        # sum, or 0.0): sum then stays on its float path, and one call per array is all
        # (an int start and ``sum(a) + sum(b)`` cost ~40 % more on 16-joint messages).
        expr = " + ".join(f"m.{f}" for f in scalars) if scalars else "0.0"
        for f in reversed(arrays):
            expr = f"sum(m.{f}, {expr})"
        same = "".join(f" and len(m.{f}) == m.{c}" for f, c in counted)
        env = {"isfinite": math.isfinite, "fields": fields, "counted": counted,
               "MessageShapeError": MessageShapeError}
        code = ("def check(m):\n"
                f"    s = {expr}\n"
                f"    if s - s == 0{same}:\n"
                "        return True\n"
                "    for f, c in counted:\n"
                "        if len(getattr(m, f)) != getattr(m, c):\n"
                "            raise MessageShapeError(\n"
                "                f'{f} has {len(getattr(m, f))} value(s) but {c} is '\n"
                "                f'{getattr(m, c)!r}: set {c} to the arrays\\' length (the codec '\n"
                "                f'writes {c} values of each)')\n"
                "    for f in fields:\n"
                "        v = getattr(m, f)\n"
                "        for x in (v if isinstance(v, (list, tuple)) else (v,)):\n"
                "            if not isfinite(x):\n"
                "                return False\n"
                "    return True\n")
        exec(compile(code, f"<finite check {cls.__name__}>", "exec"), env)
        check = _FINITE_CHECKS[cls] = env["check"]
    return check


class _Progress:
    """A plain progress bar on stderr (with the late-tick count in realtime)."""

    def __init__(self, total: int, enabled: bool, realtime: bool):
        self.total, self.enabled, self.last = total, enabled and total > 0, -1
        self.realtime = realtime
        self.t0 = time.perf_counter()

    def update(self, k: int, late_ticks: int = 0) -> None:
        if not self.enabled:
            return
        pct = (100 * (k + 1)) // self.total
        if pct == self.last:
            return
        self.last = pct
        bar = "#" * (pct // 4)
        late = f", {late_ticks} late" if self.realtime else ""
        sys.stderr.write(f"\r[{bar:<25}] {pct:3d}% {k + 1}/{self.total} ticks{late} "
                         f"{time.perf_counter() - self.t0:6.1f} s")
        if k + 1 >= self.total:
            sys.stderr.write("\n")
        sys.stderr.flush()


def _first_pose_provider(graph: Graph, nodes: dict[str, Node]):
    """``NodeContext.initial_pose``: the first pose a source node of the graph declares."""
    def first():
        for name, node in nodes.items():
            if graph.nodes[name].node_type.kind == "source":
                poses = node.primary_poses(1)
                if poses is not None and len(poses):
                    return poses[0]
        return None
    return first


class Runner:
    """Runs (a subset of) a validated graph in this process.

    ``only`` names the nodes to run here (default: all); the others are expected in other
    processes on the same bus. ``record`` overrides the graph's ``record`` path. ``replay``
    is ``(log_path, replaced_nodes)``: the outputs of ``replaced_nodes`` are read from the log
    instead of being computed. ``wire`` is ``"all"`` (every channel goes on a multicast bus, for
    observers such as ``secact view --follow``) or ``"needed"`` (only what another process of
    the graph reads, plus the status channel).
    """

    def __init__(self, graph: Graph, registry: Registry, only: Iterable[str] | None = None,
                 record: str | None = None, bus_url: str | None = None, mode: str | None = None,
                 progress: bool = False, replay: tuple[str, Iterable[str]] | None = None,
                 duration: float | None = None, wire: str = "all",
                 clock_channel: str | None = None, trace_ticks: str | None = None):
        self.graph = graph
        self.registry = registry
        self.mode = mode or graph.mode
        self.local = [n for n in graph.order if only is None or n in set(only)]
        self.replay_path, replaced = (replay if replay else (None, ()))
        self.replaced = set(replaced)
        self.local = [n for n in self.local if n not in self.replaced]
        self.remote = set(graph.nodes) - set(self.local) - self.replaced
        self.ticks = int(round((duration or graph.duration) * graph.rate_hz))
        self.period_us = 1e6 / graph.rate_hz
        self.record = record if record is not None else graph.record
        self.bus_url = bus_url or graph.bus
        self.progress = progress
        self.wire = wire
        self.clock_channel = clock_channel
        self._tick0 = 0
        self._clock_cut = ""
        self._caught_up = 0
        self._catching_up = False
        #: where to write the per-tick trace (ticktrace.py), or None
        self.trace_ticks = trace_ticks
        self._trace: TickTrace | None = None
        self.label = "+".join(self.local) if self.remote else "main"
        #: how this process is named on the sync channel (and told from its peers)
        self._process_id = f"{socket.gethostname()}:{os.getpid()}"
        #: the other processes as heard (peers.py), made when a run subscribes
        self._peers: Peers | None = None
        #: the replayed log's events by tick, read once (load_replay)
        self._replay_events: dict | None = None
        self._robot = None
        self._now_us = 0
        #: the run's recorder: its ``utime`` is set with ``_now_us`` (its tap reads it there)
        self._recorder: LogRecorder | None = None

    # ------------------------------------------------------------------ set-up
    def _load_robot(self):
        if self._robot is None:
            from .model import load_robot  # the robot model is only needed by nodes that ask
            self._robot = load_robot(self.graph.robot_path, derive=True)  # a bare URDF: derived
        return self._robot

    def _make_simulator(self, model, overrides=None):
        name = self.graph.defaults.get("simulator")
        if name is None:
            raise RuntimeFault("a node asked for a simulator but the graph sets no "
                               "defaults.simulator")
        return self.registry.simulator_backend(name).create(model, overrides)

    def _context(self, name: str) -> NodeContext:
        g = self.graph
        return NodeContext(name, g.name, g.rate_hz, g.base_dir,
                           robot_loader=self._load_robot if g.robot_path else None,
                           simulator_factory=self._make_simulator, mode=self.mode,
                           defaults=g.defaults)

    def build_nodes(self) -> dict[str, Node]:
        """Instantiate the local nodes (also used by checks that need their loops)."""
        nodes = {}
        for name in self.local:
            spec = self.graph.nodes[name]
            try:
                nodes[name] = spec.node_type.cls(self._context(name), spec.params)
            except Exception as exc:
                located = self._param_error(name, exc)
                if located is not None:
                    raise located from exc
                # (constructing is what `secact check` does too: "failed to start" had read as
                # if something had run)
                raise RuntimeFault(f"node '{name}' ({self._origin(name)}) could not be "
                                   f"constructed: {type(exc).__name__}: {exc}",
                                   node=name) from exc
        first = _first_pose_provider(self.graph, nodes)
        for name, node in nodes.items():
            node.ctx.initial_pose_provider = first
            node.ctx.ticks = self.ticks
            node.ctx.wanted_outputs = self._wanted_outputs(name)
        return nodes

    def _param_error(self, name: str, exc: Exception) -> ConfigError | None:
        """A node's constructor refusing one of its params (a ``ValueError`` or
        ``ConfigError`` whose message starts with the param's name, as ``match_joints`` words
        it: ``spring_joints: 'left_sholder_*' matches no joint ...``): the graph's error at
        that param's line, not a runtime fault (``secact check`` and ``run`` exit 2)."""
        if not isinstance(exc, (ValueError, ConfigError)):
            return None
        text = exc.message if isinstance(exc, ConfigError) else str(exc)
        key = text.split(":", 1)[0].strip()
        params = self.graph.nodes[name].params
        if ":" not in text or key not in (params or {}):
            return None
        path = ("nodes", name, "params", key)
        return self.graph.lines.error(path, text.split(":", 1)[1].strip())

    def _wanted_outputs(self, name: str) -> set[str]:
        """The output ports of node ``name`` whose channel someone takes: a reader in the graph
        (here or in another process), the recorder, or observers on a multicast bus with every
        channel on the wire."""
        g = self.graph
        everything = bool(self.record) or (not (self.bus_url or "memq").startswith("memq")
                                           and self.wire != "needed")
        read = {b.channel for spec in g.nodes.values() for b in spec.inputs.values()}
        return {port for port, ch in g.nodes[name].outputs.items() if everything or ch in read}

    # ------------------------------------------------------------------ run
    def _origin(self, name: str) -> str:
        """``type <t> from plugin <p> (<distribution> <version>)`` of a node."""
        t = self.graph.nodes[name].type
        for info in self.registry.plugins:
            if t in info.node_types:
                return (f"type {t} from plugin {info.name} ({info.distribution}"
                        f"{' ' + info.version if info.version else ''})")
        return f"type {t}"

    def _wire_channels(self) -> set[str] | None:
        """Channels that must go on the wire: all (``None``) unless ``wire="needed"``, then
        those a node in another process reads, plus the status channel."""
        if self.wire != "needed":
            return None
        g = self.graph
        read_remotely = {b.channel for n in self.remote for b in g.nodes[n].inputs.values()}
        return read_remotely | {STATUS_CHANNEL}

    def run(self) -> RunResult:
        """Run the graph for its duration; always stops every node, also after a fault.

        Raises :class:`RuntimeFault` (with ``.result``) when a node raised; a node that
        reported a fault (``ctx.report_fault``) ends the run normally with ``result.faults``."""
        g = self.graph
        bus = Bus(self.bus_url, g.channel_prefix, wire=self._wire_channels())
        # memq is shared by everything in this process: drop what an earlier run left queued
        # (a final hold, a status) before subscribing, so it cannot pass for this run's ticks.
        bus.handle(0.0)
        writer = None
        self._record_kept = None
        if self.record:
            Path(self.record).parent.mkdir(parents=True, exist_ok=True)
            if self.mode != "lockstep" or self.remote:
                # a lockstep log is made again byte for byte by running again; a run on the
                # clock (a robot's) is not, nor one part of a split graph, which also needs its
                # peers to start: an earlier log at the path is kept, not overwritten (a part
                # whose peers never came left 1 kB where a whole run's log had been)
                self._record_kept = keep_earlier_recording(Path(self.record))
            writer = LogRecorder(self.record)
            if self.mode != "lockstep":
                # a log on the wall clock from its first event: a player (lcm-logplayer)
                # paces by the timestamps, and a first event at 0 had it wait for decades
                self._now_us = int(time.time() * 1e6)
            writer.write_event(self._now_us, bus.wire_name(GRAPH_CHANNEL),
                               self._graph_info().encode())
            # the tap is the recorder's own method: it stamps events with its ``utime``, which
            # is set wherever ``_now_us`` is (no wrapping call per published message)
            writer.utime = self._now_us
            bus.add_publish_tap(writer.tap)
        self._recorder = writer
        self._end_tick = writer.end_tick if writer is not None else None
        self._companions = {"recorder writer": writer.pid} if writer is not None else {}
        nodes: dict[str, Node] = {}
        self._late_inputs: Counter[str] = Counter()
        #: node -> the last tick (graph numbering) at which a bound input of it was None in
        #: lockstep (a delayed input before its first tick, a ``latest`` one before its first
        #: message, or a writer's own such tick passed on): at that tick it may publish
        #: nothing, and its readers get None; at any other tick a bound output it left out is
        #: a fault (:meth:`_wait_input`)
        self._starved: dict[str, int] = {}
        #: node -> its publish function (``_node_publisher``), made on first use
        self._publishers: dict[str, Any] = {}
        self._entries_lockstep: bool | None = None
        self._raw_times: list[tuple[list[float], DurationStats]] = []
        self._lateness = Lateness()
        self._jitter = DurationStats()
        self._timing: dict[str, DurationStats] = {}
        self._setup_lines: list[str] = []
        self._gc_runs = 0
        started: list[str] = []
        fault: RuntimeFault | None = None
        interrupted: RunInterrupted | None = None
        nodes: dict[str, Node] = {}     # (an interrupt may come before they are built)
        t0 = time.perf_counter()
        cpu0 = time.process_time()
        try:
            self._subscribe(bus)
            nodes = self.build_nodes()
            self._timing = {n: DurationStats() for n in nodes}
            for name, node in nodes.items():
                try:
                    node.start()
                except Exception as exc:
                    raise RuntimeFault(f"node '{name}' ({self._origin(name)}) failed to start: "
                                       f"{type(exc).__name__}: {exc}", node=name) from exc
                started.append(name)
            loop_t0 = time.perf_counter()
            try:
                self._loop(bus, nodes)
            finally:
                self._loop_end = time.perf_counter()
                self._loop_s = self._loop_end - loop_t0
                self._flush_times()
        except RuntimeFault as exc:
            fault = exc
            if self.remote:
                self._publish_fault_sync(bus, str(exc))
        except KeyboardInterrupt as exc:
            # stopped from outside: the nodes are stopped below as after a fault (a driver
            # leaves the robot held), then the run up to here is said, not lost
            interrupted = exc if isinstance(exc, RunInterrupted) else RunInterrupted()
        finally:
            rtsetup.restore_normal_scheduling()
            for name in reversed(started):
                if fault is not None:
                    nodes[name].ctx.run_fault = str(fault)
                try:
                    final = nodes[name].stop()
                    if final:  # e.g. a driver's last hold command to the robot
                        self._set_clock(int(round((self._last_tick + 1) * self.period_us))
                                        if self.mode == "lockstep" else int(time.time() * 1e6))
                        self._publish_outputs(bus, nodes[name], name,
                                              g.nodes[name].outputs, final, self._last_tick + 1)
                except Exception:  # keep stopping the others: they may hold hardware
                    log.exception("node %s failed to stop cleanly", name)
            if started:
                self._publish_status(bus, nodes, self._last_tick, node_status_t.DONE)
            if writer is not None:
                try:
                    writer.close()
                except RecordError as exc:
                    fault = fault or RuntimeFault(str(exc))
            bus.handle(0.0)  # deliver (and so drop) what is still queued for this run
            bus.close()
        wall = time.perf_counter() - t0
        result = self._result(nodes, bus, wall, time.process_time() - cpu0, fault)
        if result.foreign_messages:
            result.faults.setdefault("bus", []).append(
                "another process published on channel(s) this process writes: " + ", ".join(
                    f"{c} ({n} message(s), dropped)" for c, n in result.foreign_messages.items())
                + "; a second graph or robot on the same channels (give each its own "
                  "channel_prefix), or a stale process of this graph still running")
            result.origins["bus"] = self.bus_url
        if self._clock_cut:
            result.faults.setdefault("clock", []).append(self._clock_cut)
            result.origins["clock"] = "the robot-clocked loop"
        if self.remote and self._peers is not None:
            peer_faults = self._peers.at_end(getattr(self, "_loop_end", time.perf_counter()))
            if peer_faults:
                result.faults.setdefault("peer", []).extend(peer_faults)
                result.origins["peer"] = f"the other processes of graph '{g.name}'"
        if self._trace is not None:
            try:
                path = self._trace.save(self.trace_ticks)
            except OSError as exc:  # the run itself went fine: say so, and fail its exit code
                why = f"could not write the tick trace to {self.trace_ticks}: {exc}"
                log.error("%s", why)
                result.faults.setdefault("tick trace", []).append(why)
                path = f"{self.trace_ticks} (NOT written)"
            result.trace_lines = [f"tick trace: {path}"] + format_explanation(
                explain(self._trace.arrays()))
        if fault is not None:
            fault.result = result
            raise fault
        if interrupted is not None:
            interrupted.result = result
            raise interrupted
        return result

    def _result(self, nodes, bus, wall: float, cpu: float, fault) -> RunResult:
        g = self.graph
        summaries = {}
        for n, node in nodes.items():
            try:
                summaries[n] = node.summary()
            except Exception as exc:  # a summary must not hide the run's figures
                summaries[n] = [f"summary failed: {type(exc).__name__}: {exc}"]
        faults = {n: list(node.ctx.faults) for n, node in nodes.items() if node.ctx.faults}
        if fault is not None and fault.node:
            faults.setdefault(fault.node, []).append(str(fault))
        late = self._lateness
        lateness = {}
        if self.mode != "lockstep":
            lateness = {"worst_ms": late.worst * 1e3, "episodes": late.episodes,
                        "longest": late.longest, "skipped": late.skipped,
                        "caught_up": self._caught_up,
                        "p99_ms": late.stats.percentile(99) * 1e3}
        ran = (self._last_tick + 1 if self.mode == "lockstep"
               else getattr(self, "_ticks_run", 0))
        return RunResult(g.name, self.mode, ran, wall, late.late,
                         late_inputs={n: self._late_inputs[n] for n in self.local},
                         decode_errors=dict(bus.decode_errors),
                         bus_overloaded=bus.overloaded,
                         foreign_messages=dict(bus.foreign),
                         counters={n: dict(node.ctx.counters) for n, node in nodes.items()},
                         summaries={n: lines for n, lines in summaries.items() if lines},
                         record=self.record, record_kept=self._record_kept,
                         rate_hz=g.rate_hz,
                         node_timing={n: t.summary_us()
                                      for n, t in getattr(self, "_timing", {}).items() if t.n},
                         lateness=lateness,
                         clock_jitter_us=(self._jitter.summary_us() if self._jitter.n else {}),
                         realtime_setup=self._setup_lines, faults=faults,
                         origins={n: self._origin(n) for n in self.local},
                         gc_collections=self._gc_runs,
                         loop_s=getattr(self, "_loop_s", 0.0),
                         resends={"asked": getattr(self, "_resend_requests", 0),
                                  "sent": getattr(self, "_resent", 0)},
                         cpu_share=cpu / wall if wall > 0 else 0.0,
                         simulator=str(g.defaults.get("simulator") or ""))

    def _graph_info(self) -> graph_info_t:
        g = self.graph
        info = graph_info_t()
        info.name, info.file, info.base_dir = g.name, str(g.file), str(g.base_dir)
        info.robot = str(g.robot_path.resolve()) if g.robot_path else ""
        info.yaml = yaml.safe_dump(g.data, sort_keys=False)
        info.only = ",".join(self.local) if (self.remote or self.replaced) else ""
        return info

    def _subscribe(self, bus: Bus) -> None:
        g = self.graph
        self.mailboxes: dict[str, _Mailbox] = {}
        self._written_here = {ch for ch, w in g.writers.items() if w in self.local}
        for name in self.local:
            for b in g.nodes[name].inputs.values():
                box = self.mailboxes.get(b.channel)
                if box is None:
                    box = self.mailboxes[b.channel] = _Mailbox(keep=b.delay + 1)
                    # direct: a mailbox only stores, so it can take the message inside publish;
                    # a channel written here takes nothing from other processes (a second
                    # robot's state on it had been taken for this robot's)
                    bus.subscribe(b.channel, g.channel_types[b.channel], box.put, direct=True,
                                  local_only=b.channel in self._written_here)
                box.keep = max(box.keep, b.delay + 1)
        self.remote_done: dict[str, int] = {}
        self._foreign_graphs: set[str] = set()
        #: nodes whose process has ended its loop (its last sync said so, or that it faulted)
        self.remote_finished: set[str] = set()
        #: the other processes as heard: their graph version, faults, silence (peers.py)
        self._peers = Peers(g, (self._process_id, self.label), tuple(self.local))
        if self.remote:
            def on_sync(msg):
                if msg.graph != g.name:
                    # another graph's processes on this bus (same prefix): their epoch, ticks
                    # and ends are not this graph's (another graph's "done" stopped a
                    # technique side mid-motion)
                    if msg.graph not in self._foreign_graphs:
                        self._foreign_graphs.add(msg.graph)
                        log.warning("sync channel: messages of another graph, '%s', on this "
                                    "bus (ignored; give each graph its own channel_prefix)",
                                    msg.graph)
                    return
                names = msg.message
                if names.startswith("@resend "):  # "@resend <channel> <tick>": a reader lost it
                    _, channel, tick = names.split(" ", 2)
                    if channel in self._written_here and tick.lstrip("-").isdigit():
                        self._resent += bus.resend(channel, int(tick))
                    return
                if names.startswith("@epoch "):
                    names = names.split(" ", 2)[2] if names.count(" ") >= 2 else ""
                elif names.startswith(FAULT_PREFIX):   # "@fault <nodes> <reason>"
                    names = names.split(" ", 2)[1] if names.count(" ") >= 1 else ""
                listed = [n for n in names.split(",") if n]
                self._peers.heard(msg, listed)
                for n in listed:
                    if msg.tick >= self.remote_done.get(n, -2):
                        self.remote_done[n] = msg.tick
                    if msg.state in (node_status_t.DONE, node_status_t.FAULT):
                        self.remote_finished.add(n)
                if msg.tick < 0 and msg.utime > 0 and msg.state == node_status_t.READY:
                    # a realtime start proposal (wall time)
                    self._proposals[msg.process] = msg.utime * 1e-6
                elif msg.state == node_status_t.RUNNING and msg.message.startswith("@epoch "):
                    # A realtime process already running: a joiner takes its epoch.
                    self._running_epoch = float(msg.message.split()[1]) * 1e-6
            bus.subscribe(SYNC_CHANNEL, node_status_t, on_sync)
            remote = set(self.remote)

            def on_status(msg):
                # another process's node in FAULT (a driver holding on a following error):
                # the run's fault here too, said at the end (that side may end after this one)
                if msg.state == node_status_t.FAULT and msg.graph == g.name:
                    self._peers.heard_status(msg, remote)
            bus.subscribe(STATUS_CHANNEL, node_status_t, on_status)
        self._proposals: dict[str, float] = {}
        self._proposal = 0.0
        self._epoch_wall = None
        self._running_epoch = None
        self._last_tick = -1
        self._replay = self.load_replay() if self.replay_path else {}
        self._last_sync = 0.0
        self._last_seen: dict[tuple[str, str], Any] = {}
        self._resent = 0
        self._resend_requests = 0
        if self.remote and self.mode == "lockstep":
            bus.resend_memory = RESEND_MEMORY

    def load_replay(self) -> dict[int, list[tuple[str, bytes]]]:
        """What the run replays (:meth:`_load_replay`), read from the log once: ``secact
        replay`` reads it before the run, to refuse a bad log with exit 2."""
        if self._replay_events is None:
            self._replay_events = self._load_replay()
        return self._replay_events

    def _refuse_another_graphs_log(self, data: bytes) -> None:
        """A log recorded from another graph (its graph_info event names it) is not replayed
        into this one: a one-joint demo log played into tennis_ff had run with exit 0."""
        try:
            name = graph_info_t.decode(data).name
        except ValueError:
            return   # not readable: the log's other events say what it is
        if name != self.graph.name:
            raise ConfigError(f"the log was recorded from graph '{name}', this is graph "
                              f"'{self.graph.name}' ({self.graph.file}): replay a log into "
                              f"the graph it was recorded from", str(self.replay_path))

    def _load_replay(self) -> dict[int, list[tuple[str, bytes]]]:
        """Log events of the replaced nodes' output channels, by tick (relative to the log)."""
        g = self.graph
        wanted = {g.channel_prefix + ch: ch for n in self.replaced
                  for ch in g.nodes[n].outputs.values()}
        by_tick: dict[int, list[tuple[str, bytes]]] = defaultdict(list)
        first = None
        seen = set()
        named = False   # the log's graph_info event looked at (its first event)
        try:
            for ev in lcm.EventLog(self.replay_path, "r"):
                if not named and ev.channel.endswith(GRAPH_CHANNEL):
                    named = True
                    self._refuse_another_graphs_log(ev.data)
                ch = wanted.get(ev.channel)
                if ch is None:
                    continue
                try:
                    msg = g.channel_types[ch].decode(ev.data)
                except ValueError:
                    continue
                first = msg.tick if first is None else first
                by_tick[msg.tick - first].append((ch, ev.data))
                seen.add(ch)
        except (OSError, ValueError) as exc:  # not an LCM log, or one that ends mid-event
            if not seen:
                raise ConfigError(f"not an LCM log ({exc}): give the .lcmlog a run recorded",
                                  str(self.replay_path)) from None
            log.warning("replay log %s ends in a broken event (%s): replaying what came "
                        "before it", self.replay_path, exc)
        missing = sorted(set(wanted.values()) - seen)
        if missing:
            raise RuntimeFault(f"replay log {self.replay_path} has no messages on channel(s) "
                               f"{', '.join(missing)} needed to replace node(s) "
                               f"{', '.join(sorted(self.replaced))}")
        last = max(by_tick)
        if last + 1 < self.ticks:
            # a cut log (a run stopped early): the graph runs as long as the log has messages,
            # instead of waiting for a tick that never comes
            log.warning("replay log %s holds %d tick(s), the graph %d: the run is cut to the log's",
                        self.replay_path, last + 1, self.ticks)
            self.ticks = last + 1
        return by_tick

    # ------------------------------------------------------------------ sync between processes
    def _publish_sync(self, bus: Bus, tick: int, done: bool = False) -> None:
        """This process's progress on the sync channel: its last tick (``done``: its loop has
        ended, so a process ticking on its clock stops too)."""
        names = ",".join(self.local)
        if tick >= 0 and self._epoch_wall is not None and not done:  # for later joiners
            names = f"@epoch {int(self._epoch_wall * 1e6)} " + names
        msg = self._sync_message(tick, node_status_t.DONE if done else node_status_t.RUNNING
                                 if tick >= 0 else node_status_t.READY, names)
        # Before the start, utime carries this process's proposed epoch (realtime split).
        if tick < 0 and self._proposal:
            msg.utime = int(self._proposal * 1e6)
        bus.lc.publish(bus.wire_name(SYNC_CHANNEL), msg.encode())  # not recorded
        self._last_sync = time.perf_counter()

    def _wait(self, bus: Bus, ready, what: str, lost: tuple[str, int] | None = None) -> None:
        """Handle the bus until ``ready()``; keep announcing ourselves; time out with a reason.
        ``lost``: the (channel, tick) waited for, asked again from its writer every
        ``RESEND_AFTER_S`` (udpm does not retransmit a datagram a full buffer dropped)."""
        start = time.perf_counter()
        deadline = start + self.graph.timeout_s
        asked = start
        while not ready():
            self._check_peers()
            faulted = self._peers.faulted()
            if faulted:   # what this wait is for will not come
                p = faulted[0]
                raise RuntimeFault(f"waiting for {what}: the process {p.process} running "
                                   f"node(s) {', '.join(p.nodes)} ended on a fault at its tick "
                                   f"{p.tick}: {p.fault}")
            now = time.perf_counter()
            if self.remote and now - self._last_sync > SYNC_REPEAT_S:
                self._publish_sync(bus, self._last_tick)
            if lost is not None and now - asked > RESEND_AFTER_S:
                self._ask_resend(bus, *lost)
                asked = now
            bus.handle(0.002)
            if time.perf_counter() > deadline:
                raise RuntimeFault(f"waited {self.graph.timeout_s:g} s for {what}")

    def _sync_message(self, tick: int, state: int, message: str) -> node_status_t:
        """A message of this process on the sync channel (not recorded), stamped with the
        graph's rate and wiring, which every process of the graph must share."""
        msg = node_status_t()
        msg.tick, msg.graph, msg.node = tick, self.graph.name, self.label
        msg.process = self._process_id
        msg.state, msg.message = state, message
        msg.utime = int(time.time() * 1e6)
        return stamp_sync(msg, self.graph, self._peers.digest)

    def _publish_fault_sync(self, bus: Bus, reason: str) -> None:
        """Tell the other processes that this one's run ended on a fault, and why (a peer
        waiting for its ticks stops at once, one running on reports it at its end)."""
        one_line = " ".join(reason.split())
        msg = self._sync_message(self._last_tick, node_status_t.FAULT,
                                 f"{FAULT_PREFIX}{','.join(self.local)} {one_line}"[:2000])
        try:
            bus.lc.publish(bus.wire_name(SYNC_CHANNEL), msg.encode())
        except Exception:  # telling the peers must not hide this process's own fault
            log.exception("could not tell the other processes about the fault")

    def _check_peers(self) -> None:
        """Stop on a peer that runs another version of this graph (rate or wiring)."""
        problem = self._peers.problem()
        if problem:
            raise RuntimeFault(problem)

    def _ask_resend(self, bus: Bus, channel: str, tick: int) -> None:
        msg = self._sync_message(self._last_tick, node_status_t.RUNNING,
                                 f"@resend {channel} {tick}")
        bus.lc.publish(bus.wire_name(SYNC_CHANNEL), msg.encode())
        self._resend_requests += 1

    def _remote_hint(self, channel: str) -> str:
        w = self.graph.writers.get(channel)
        if w in self.remote:
            return (f" (written by node '{w}' in another process: is `secact run "
                    f"{self.graph.file} --only {w}` running on bus {self.bus_url}?)")
        return f" (written by node '{w}')"

    # ------------------------------------------------------------------ the loop
    def _loop(self, bus: Bus, nodes: dict[str, Node]) -> None:
        g = self.graph
        clock = g.data.get("clock", {}) or {}
        self._ticks_run = 0
        #: the graph tick this process's nodes count as their tick 0 (see _run_tick)
        self._tick0 = 0
        #: why a robot-clocked process ran fewer ticks than asked (its clock stopped first)
        self._clock_cut = ""
        self._caught_up = 0     # robot-clocked: ticks the clock skipped, run to catch up
        self._status_every = max(1, int(round(g.rate_hz / g.status_hz)))
        # Outside lockstep each node's status goes out in a tick of its own, one after the
        # other (the same rate per node): all of them in one tick cost 0.2-0.3 ms, which made
        # every 100th tick late in realtime. Lockstep keeps them in one tick (its logs stay as
        # they were; it has no deadline).
        names = list(nodes)
        slots = 1 if self.mode == "lockstep" else min(len(names), self._status_every) or 1
        self._status_groups = [{n: nodes[n] for n in names[i::slots]} for i in range(slots)]
        self._progress = _Progress(self.ticks, self.progress, realtime=self.mode != "lockstep")
        self._boxes = list(self.mailboxes.values())
        # One process: outputs reach their readers as objects, no LCM in between (the
        # mailboxes take them inside publish; this delivers what other subscribers in the
        # process wait for); a split graph also has to take in what the other processes send.
        self._deliver = (lambda: bus.handle(0.0)) if self.remote else bus.dispatch_local
        self._entries_for(bus, nodes, self.mode == "lockstep")
        if self.trace_ticks:
            self._trace = TickTrace(self.ticks, nodes, 1.0 / g.rate_hz)
        if self.remote and self.mode == "lockstep":
            self._start_with_remotes(bus)
        self._publish_status(bus, nodes, -1, node_status_t.READY)
        if self.mode != "lockstep":
            self._setup_lines = rtsetup.apply(rtsetup.RealtimeRequest.from_clock(clock),
                                              self._companions).lines()
            for line in self._setup_lines:
                log.info("%s", line)
        # lockstep: a young-generation collection before the freeze, not a full one (a full
        # pass over everything the set-up imported, MuJoCo, numpy, scipy, took ~50 ms, a
        # sizeable share of a few-second run, while the set-up's own garbage is young; the
        # loop's backlog check keeps memory bounded). Realtime collects in full: before its
        # epoch, where the time is not the loop's.
        with rtsetup.gc_paused(1 if self.mode == "lockstep" else None):
            if self.remote and self.mode != "lockstep":
                # after the set-up (scheduling, memory locked, the full collection), not before
                # it: the agreed start found a process that set up first 50-80 ms behind it
                self._start_with_remotes(bus)
            if self.mode == "lockstep":
                self._loop_lockstep(bus, nodes)
            elif self.mode == "robot":
                self._loop_robot(bus, nodes, self.clock_channel or clock.get("channel"))
                if self.remote:   # the clock's process (and any other) sees this side end
                    self._publish_sync(bus, self._last_tick, done=True)
            else:
                self._loop_realtime(bus, nodes)

    def _start_with_remotes(self, bus: Bus) -> None:
        """Lockstep: wait for the other processes. Realtime: never wait for them (the robot side
        must run and hold whether or not a technique is there), but agree on the epoch of tick
        0 with those that start within ``REALTIME_START_S``: each proposes a start that far
        ahead and all take the latest proposal they heard; a process that hears one already
        running takes its epoch and joins at the current tick. Robot-clocked: nothing to agree,
        the clock channel's ticks are the ticks."""
        if self.mode == "lockstep":
            self._publish_sync(bus, -1)
            self._wait(bus, lambda: all(n in self.remote_done for n in self.remote),
                       "the other processes of this graph to start (nodes " +
                       ", ".join(sorted(self.remote)) + ")")
            self._check_peers()
            return
        if self.mode != "realtime":
            return
        self._proposal = time.time() + REALTIME_START_S
        self._publish_sync(bus, -1)
        warned: set = set()
        while True:
            self._check_peers()   # a peer of another rate or wiring: before the first tick
            now = time.time()
            if self._running_epoch is not None:  # joining a running graph: its epoch, its ticks
                if self._running_epoch <= now + MAX_CLOCK_SKEW_S:
                    self._epoch_wall = self._running_epoch
                    return
                self._skewed(warned, "a running process's epoch", self._running_epoch - now)
                self._running_epoch = None
            # a proposal further ahead than any start would be: a peer whose clock is off (the
            # run had waited an hour for a peer an hour ahead)
            for who, t in list(self._proposals.items()):
                if t > now + REALTIME_START_S + MAX_CLOCK_SKEW_S:
                    self._skewed(warned, f"process {who}'s start", t - now)
                    del self._proposals[who]
            start = max([self._proposal, *self._proposals.values()])
            now = time.time()
            if now >= start:
                break
            self._proposal = start
            if time.perf_counter() - self._last_sync > SYNC_REPEAT_S:
                self._publish_sync(bus, -1)
            bus.handle(min(SYNC_REPEAT_S, start - now))
        self._epoch_wall = start

    @staticmethod
    def _skewed(warned: set, what: str, ahead_s: float) -> None:
        """Say once that ``what`` lies ``ahead_s`` in the future and is not taken."""
        if what not in warned:
            warned.add(what)
            log.warning("realtime start: %s is %.1f s ahead of this machine's clock: not taken "
                        "(synchronise the machines' clocks: chrony or PTP)", what, ahead_s)

    def _after_gc_check(self, slack_s: float) -> bool:
        """Collect young garbage only when there is some and time to spare (the collector is
        off in the loop; the hot paths free nearly everything by reference counting). True if
        it collected."""
        if slack_s > GC_SLACK_S and gc.get_count()[0] > GC_BACKLOG:
            gc.collect(0 if gc.get_count()[1] < 10 else 1)
            self._gc_runs += 1
            return True
        return False

    def _entries_for(self, bus: Bus, nodes: dict[str, Node], lockstep: bool) -> list:
        """Per local node, in graph order, everything its tick needs bound once: ``(name, its
        tick method, its gather function, its timing, its publish function, its column in
        the trace)``; made again only if asked for the other kind of gathering."""
        if self._entries_lockstep is not lockstep:
            self._flush_times()
            self._raw_times = [([], self._timing[name]) for name in nodes] if lockstep else []
            # Lockstep: a node's tick times are kept as they come and counted into its
            # statistics in batches (nothing reads them while the loop runs); otherwise counted
            # at once (the status messages carry them).
            adds = ([raw.append for raw, _ in self._raw_times] if lockstep else
                    [self._timing[name].add for name in nodes])
            self._entries = [(name, node.tick, self._make_gather(bus, name, lockstep),
                              add, self._node_publisher(bus, node, name), i)
                             for i, ((name, node), add) in enumerate(zip(nodes.items(), adds))]
            self._entries_lockstep = lockstep
        return self._entries

    def _flush_times(self, batch: int = 0) -> None:
        """Count the tick times kept for batching into the nodes' statistics (those that have
        at least ``batch`` waiting)."""
        for raw, stats in self._raw_times:
            if len(raw) >= batch:
                stats.add_many(raw)
                raw.clear()

    def _run_tick(self, bus: Bus, nodes: dict[str, Node], k: int, lockstep: bool) -> None:
        """Every local node's tick ``k``, in graph order, with the outputs delivered between."""
        if self._replay:
            for ch, data in self._replay.get(k, ()):
                bus.publish_raw(ch, data)
            bus.handle(0.0)
        perf = time.perf_counter
        deliver = self._deliver
        trace = self._trace
        # the nodes' own tick: counted from this process's first (0 unless it joined a running
        # graph or ticks on a robot's clock), the messages keep the graph's shared numbering
        local = k - self._tick0
        row = trace.node[local] if trace is not None and local < len(trace.node) else None
        entries = (self._entries if self._entries_lockstep is lockstep
                   else self._entries_for(bus, nodes, lockstep))
        for name, tick, gather, add_time, publish, i in entries:
            inputs = gather(k)
            t = perf()
            try:
                out = tick(local, inputs)
            except Exception as exc:
                raise RuntimeFault(f"node '{name}' ({self._origin(name)}) failed at tick {local} "
                                   f"(t = {local / self.graph.rate_hz:.3f} s): "
                                   f"{type(exc).__name__}: {exc}", node=name) from exc
            d = perf() - t
            add_time(d)
            if row is not None:
                row[i] = d * 1e6
            if out:
                publish(out, k)
                deliver()
        extra = 0
        # Every tick: a mailbox drops the one message that fell out of its window, so freeing
        # old messages costs a few us per tick instead of a ~0.4 ms burst every 64 ticks.
        for box in self._boxes:
            # the common case of _Mailbox.prune inline (the window one tick further: drop
            # one message), the call being the larger part of its cost
            low = box.low
            if k - box.keep == low + 1:
                box.low = low + 1
                box.by_tick.pop(low, None)
            elif box.prune(k):
                extra |= EXTRA_PRUNE
        self._last_tick = k
        self._ticks_run += 1
        phase = self._ticks_run % self._status_every
        if phase < len(self._status_groups):
            self._publish_status(bus, self._status_groups[phase], k, node_status_t.RUNNING)
            extra |= EXTRA_STATUS
            if phase == 0 and self._raw_times:
                self._flush_times(TIME_BATCH)
        if self._end_tick is not None:
            try:
                self._end_tick()  # the tick's log events on to the recorder's writer
            except RecordError as exc:
                raise RuntimeFault(str(exc)) from exc
            if self._ticks_run == ROOM_CHECK_TICKS:   # once, on a second's worth of log
                said = self._recorder.room_warning(self._ticks_run, self.ticks)
                if said:
                    log.warning("%s", said)
        if row is not None:
            trace.extra[local] |= extra
            trace.ran[local] = 1
        if self._progress.enabled:
            self._progress.update(min(self._ticks_run, self.ticks) - 1, self._lateness.late)

    def _nonfinite(self, node: Node, name: str, port: str, k: int) -> None:
        """A message with NaN or infinity is published as it is (a reader that cannot use it
        must refuse it: the driver holds the robot), counted, and ends the run with exit 1."""
        node.ctx.counters[f"nonfinite_outputs:{port}"] += 1
        if node.ctx.counters[f"nonfinite_outputs:{port}"] == 1:
            node.ctx.report_fault(f"output '{port}' had NaN or infinite values from tick {k} "
                                  f"on (counter nonfinite_outputs:{port})")

    def _set_clock(self, utime: int) -> None:
        """The time stamped on what this tick publishes and records (graph time in lockstep,
        wall time otherwise): the runner's ``_now_us`` and the recorder's ``utime``, which
        its publish tap reads, set together."""
        self._now_us = utime
        if self._recorder is not None:
            self._recorder.utime = utime

    def _loop_lockstep(self, bus: Bus, nodes: dict[str, Node]) -> None:
        remote = bool(self.remote)
        for k in range(self.ticks):
            self._set_clock(int(round(k * self.period_us)))
            if remote:
                lo = k - SYNC_WINDOW
                self._wait(bus, lambda: min(self.remote_done[n] for n in self.remote) >= lo,
                           f"the other processes to reach tick {lo}")
            else:
                bus.handle(0.0)
            if self._trace is not None:
                began = time.perf_counter()
                self._run_tick(bus, nodes, k, True)
                self._trace.mark(k, 0.0, time.perf_counter() - began, None)
            else:
                self._run_tick(bus, nodes, k, True)
            if remote:
                self._publish_sync(bus, k)
            # (looked at every 64th tick: a graph allocates far less than the backlog that often)
            if not k & 63 and gc.get_count()[0] > GC_BACKLOG_LOCKSTEP:
                gc.collect(0)
                self._gc_runs += 1
        if remote:
            self._publish_sync(bus, self.ticks, done=True)

    def _loop_realtime(self, bus: Bus, nodes: dict[str, Node]) -> None:
        dt = 1.0 / self.graph.rate_hz
        perf = time.perf_counter
        if getattr(self, "_epoch_wall", None) is not None:  # agreed with the other processes
            epoch = perf() + (self._epoch_wall - time.time())
        else:
            epoch = perf()
            self._epoch_wall = time.time()
        late = self._lateness
        spin = SPIN_MAX_S
        bus.drain()   # what queued while this process set up and agreed on the start
        # > 0 when joining a graph that runs already (or when the set-up took longer than the
        # agreed start left): the nodes count from here and run their whole duration, so a
        # motion starts at its beginning whenever its process joins, not somewhere in it
        k = max(0, int((perf() - epoch) / dt))
        self._tick0 = t0k = k
        end = k + self.ticks
        trace = self._trace
        while k < end:
            began = perf()
            self._set_clock(int(time.time() * 1e6))
            bus.handle(0.0)
            self._run_tick(bus, nodes, k, False)
            deadline = epoch + (k + 1) * dt
            now = perf()
            if trace is not None:
                trace.mark(k - t0k, began - (deadline - dt), now - began, now - deadline, now)
            if now > deadline:
                late.overran(now - deadline)
                current = min(int((now - epoch) / dt), end)
                if current > k + 1:  # more than a period behind: skip, do not run late ticks
                    late.skipped += current - (k + 1)
                    k = current
                else:
                    k += 1
                continue
            late.on_time()
            if self._after_gc_check(deadline - now) and trace is not None:
                trace.extra[k - t0k] |= EXTRA_GC
            if self.remote and k % SYNC_EVERY_TICKS == 0:  # a restarted peer sees us running
                self._publish_sync(bus, k)
                self._check_peers()
            spin = self._wait_until(bus, deadline, spin)
            k += 1
        if self.remote:  # tells robot-clocked processes that this clock has stopped
            self._publish_sync(bus, end, done=True)

    @staticmethod
    def _wait_until(bus: Bus, deadline: float, spin: float) -> float:
        """Sleep on the bus (handling what arrives) until ``spin`` before ``deadline``, then
        spin. Returns the next spin margin: it grows when a sleep overshot (a loaded machine,
        no real-time priority) and shrinks slowly when wake-ups are punctual (SCHED_FIFO), so
        the loop spins no longer than this machine needs."""
        perf = time.perf_counter
        while True:
            now = perf()
            remaining = deadline - now
            if remaining <= 0:
                return spin
            if remaining <= spin:
                while perf() < deadline:
                    pass
                return max(SPIN_MIN_S, spin * 0.998)
            target = deadline - spin
            bus.handle(target - now)  # sleeps in select; handles what arrives
            overshoot = perf() - target
            if overshoot > 0.5 * spin:
                spin = min(SPIN_MAX_S, max(spin, 2.0 * overshoot))

    def _loop_robot(self, bus: Bus, nodes: dict[str, Node], channel: str | None) -> None:
        """Tick on the arrival of the robot's messages on ``channel``."""
        if not channel:
            raise RuntimeFault("clock mode 'robot' needs clock.channel: the channel whose "
                               "messages (the robot's state) tick this process")
        box = self.mailboxes.get(channel)
        if box is None:
            box = self.mailboxes[channel] = _Mailbox(keep=1)
            self._boxes.append(box)
            bus.subscribe(channel, self.graph.channel_types[channel], box.put, direct=True)
        perf = time.perf_counter
        dt = 1.0 / self.graph.rate_hz
        late = self._lateness
        timeout = self.graph.timeout_s
        last_k, last_t = -1, 0.0
        clock_writer = self.graph.writers.get(channel)
        first = None   # the clock's tick this process's nodes count as their tick 0
        bus.drain()    # what queued while this process set up: its first tick is the newest
        while first is None or last_k - first < self.ticks - 1:
            deadline = perf() + timeout
            while box.latest is None or box.latest.tick <= last_k:
                if clock_writer in self.remote_finished:
                    # the clock's process has ended its loop (it may have skipped some ticks)
                    self._cut_by_clock(channel, clock_writer, first, last_k)
                    return
                gone = (self._peers.gone(clock_writer)
                        if self._peers is not None and last_k >= 0 else "")
                if gone:
                    # its peer announcements stopped half a second ago: no clock will come,
                    # and waiting out clock.timeout_s only delays the verdict
                    raise RuntimeFault(f"the clock on channel '{channel}' stopped at tick "
                                       f"{last_k}: {gone}; this side stopped (it commands "
                                       f"nothing without its clock)")
                remaining = deadline - perf()
                if remaining <= 0:
                    raise RuntimeFault(f"no message on clock channel '{channel}' for "
                                       f"{timeout:g} s after tick {last_k}"
                                       + self._remote_hint(channel))
                bus.handle(min(remaining, 0.05))
            arrived = perf()
            k = int(box.latest.tick)
            if first is None:
                # The robot's clock may have run long before this process came up: the nodes
                # count from its first tick here (a motion starts at its beginning), the
                # messages keep the robot's tick numbers.
                first = self._tick0 = k
                first_utime, rate_checked = int(box.latest.utime), False
            elif not rate_checked and k - first >= RATE_CHECK_TICKS:
                rate_checked = True
                self._check_clock_rate(channel, k - first, int(box.latest.utime) - first_utime)
            if last_k >= 0:
                self._jitter.add(abs((arrived - last_t) - (k - last_k) * dt))
                if k > last_k + 1 + CATCH_UP_TICKS:
                    raise RuntimeFault(
                        f"the clock on channel '{channel}' jumped from tick {last_k} to {k} "
                        f"({k - last_k} ticks, {(k - last_k) * dt * 1e3:.0f} ms): this process "
                        f"stalled that long, or another process publishes on the channel; a "
                        f"technique cannot follow such a gap (its simulation would lag its "
                        f"motion by all of it), so this side stopped and the driver's watchdog "
                        f"holds the robot" + self._remote_hint(channel))
            if k - first >= self.ticks:   # the clock skipped past this process's last tick
                break
            self._set_clock(int(time.time() * 1e6))
            began = perf()
            # A few ticks the clock skipped (this process late, a datagram lost) are run now,
            # one after the other: every node sees each tick, so a technique's simulation keeps
            # pace with its motion (stepped once for a jump of 12 ticks, it commanded 3x the
            # velocity limit)
            # (their inputs are the newest, which came for tick k: not late inputs, nor is
            # tick k's, read again)
            gap = range(max(last_k + 1, first), k)
            self._catching_up = bool(gap)
            for gap_k in gap:
                self._caught_up += 1
                self._run_tick(bus, nodes, gap_k, False)
            last_k, last_t = k, arrived
            self._run_tick(bus, nodes, k, False)
            self._catching_up = False
            if self.remote and (k - first) % SYNC_EVERY_TICKS == 0:
                # announced as a realtime side does: the robot side tells this side's end
                # from its death (and its graph version from another)
                self._publish_sync(bus, k)
                self._check_peers()
            # Late: the robot's next sample is already here (or due) before this tick is done.
            done = perf()
            if self._trace is not None:
                self._trace.mark(k - first, began - arrived, done - began, done - arrived - dt,
                                 done)
            if done - arrived > dt:
                late.overran(done - arrived - dt)
            else:
                late.on_time()
                if self._after_gc_check(dt - (done - arrived)) and self._trace is not None:
                    self._trace.extra[k - first] |= EXTRA_GC

    def _check_clock_rate(self, channel: str, ticks: int, span_us: int) -> None:
        """The robot's ticks, by its messages' own time stamps, at this graph's rate (within
        :data:`RATE_TOLERANCE`); else a fault: a technique side at 800 Hz against a 1 kHz robot
        had played its motion 1.25x too fast, unnoticed."""
        if span_us <= 0:
            return   # no time stamps to go by
        rate = ticks / (span_us * 1e-6)
        ours = self.graph.rate_hz
        if abs(rate / ours - 1.0) > RATE_TOLERANCE:
            raise RuntimeFault(
                f"the clock on channel '{channel}' ticks at {rate:.0f} Hz by its messages' time "
                f"stamps ({ticks} ticks in {span_us / 1e3:.0f} ms), this graph at {ours:g} Hz: "
                f"both sides must run the same graph rate (clock.rate_hz); this side stopped"
                + self._remote_hint(channel))

    def _cut_by_clock(self, channel: str, writer: str, first: int | None, last: int) -> None:
        """The clock's process stopped before this one ran all its ticks: a motion cut short
        (the run did not do what was asked), said as the run's fault."""
        ran = 0 if first is None else last - first + 1
        if ran >= self.ticks:
            return
        rate = self.graph.rate_hz
        started = ("before its first tick reached this process" if first is None else
                   f"this process started at its tick {first}")
        self._clock_cut = (
            f"the clock's process (node '{writer}', channel '{channel}') stopped at its tick "
            f"{last} ({started}): this process ran {ran} of its {self.ticks} ticks "
            f"({ran / rate:.2f} of {self.ticks / rate:.2f} s), the rest of its motion never "
            f"ran; start the robot side first with a --duration at least this side's plus the "
            f"time until this side starts (it holds the robot until its end)")

    def _input_plan(self, name: str) -> tuple[tuple[str, ...], list]:
        """The node's input ports, and per bound port: (port, mailbox, delay, read the newest,
        channel)."""
        g = self.graph
        plan = []
        specs = g.nodes[name].node_type.inputs
        for port, b in g.nodes[name].inputs.items():
            remote_writer = g.writers.get(b.channel) in self.remote
            newest = b.latest or (self.mode != "lockstep" and remote_writer)
            box = self.mailboxes[b.channel]
            if newest and getattr(specs.get(port), "every", False):
                # every message since the last tick, not only the newest (a driver's session
                # rule must see an interleaved stream, not just whichever came last)
                newest = box.add_queue()
            plan.append((port, box, b.delay, newest, b.channel))
        return tuple(specs), plan

    def _make_gather(self, bus: Bus, name: str, lockstep: bool):
        """The function ``gather(k)`` that returns node ``name``'s inputs for tick ``k``: every
        input port of its type, ``None`` for an unbound one or one whose delayed tick is before
        0, else the message it reads (see :meth:`_gather`)."""
        ports, plan = self._input_plan(name)
        template: dict[str, Any] = dict.fromkeys(ports)
        if any(newest is not False for _, _, _, newest, _ in plan):
            def gather(k: int) -> dict[str, Any]:
                return self._gather(bus, name, k, lockstep, template, plan)
            return gather
        # Every input read by tick (the usual graph in one process): the tick's message from
        # its mailbox; when it is not there yet, lockstep waits for it, the other modes take
        # the newest and count a late input.
        reads = tuple((port, box.by_tick.get, delay, box, channel)
                      for port, box, delay, _, channel in plan)
        missing = self._wait_input if lockstep else self._late_input

        starved = self._starved

        def gather(k: int) -> dict[str, Any]:
            inputs = template.copy()
            for port, get, delay, box, channel in reads:
                want = k - delay
                if want >= 0:
                    msg = get(want)
                    if msg is None:
                        msg = missing(bus, name, box, channel, want)
                        if msg is None:
                            starved[name] = k
                    inputs[port] = msg
                else:
                    starved[name] = k
            return inputs
        return gather

    def _late_input(self, bus: Bus, name: str, box: "_Mailbox", channel: str, want: int):
        """Realtime: the message of tick ``want`` is not there; the newest instead, counted
        as a late input of node ``name``."""
        self._late_inputs[name] += 1
        return box.latest

    def _wait_input(self, bus: Bus, name: str, box: "_Mailbox", channel: str, want: int):
        """Lockstep: wait for the message of tick ``want`` on ``channel`` (another process
        writes it, or it is late), asking its writer again if it seems lost. A writer in this
        process has run that tick already (graph order) and published nothing on the channel:
        ``None`` if it had a bound input of ``None`` itself then (a filter whose only input is
        delayed, at tick 0), as for a delayed input before tick 0; else a runtime fault naming
        the writer and its port (in lockstep a node publishes each bound output every tick: its
        readers would take ``None`` for a motion of zeros)."""
        if channel in self._written_here:
            writer = self.graph.writers.get(channel)
            # (starved ticks come first: the delayed inputs' first ticks, a latest input
            # before its first message; a delayed reader asks of one of them later)
            if want <= self._starved.get(writer, -1):
                return None
            ports = [p for p, c in self.graph.nodes[writer].outputs.items() if c == channel]
            raise RuntimeFault(
                f"node '{writer}' ({self._origin(writer)}) published nothing on output "
                f"'{ports[0] if ports else '?'}' (channel '{channel}') at tick {want}, which "
                f"node '{name}' reads: in lockstep a node publishes each bound output every "
                f"tick (a port left out of, or misspelt in, the mapping its tick returned); "
                f"a reader that can go without it binds it with latest: true", node=writer)
        self._wait(bus, lambda: want in box.by_tick, lost=(channel, want), what=
                   f"channel '{channel}' tick {want} for node '{name}'"
                   + self._remote_hint(channel))
        return box.by_tick[want]

    def _gather(self, bus: Bus, name: str, k: int, lockstep: bool, template: dict,
                plan: list) -> dict[str, Any]:
        """Node ``name``'s inputs for tick ``k`` in general (any mode, newest reads)."""
        inputs = template.copy()
        for port, box, delay, newest, channel in plan:
            want = k - delay
            if want < 0:
                self._starved[name] = k
                continue
            if type(newest) is _Queue:
                # the messages that came since the last tick, oldest first; none came: late
                if newest:
                    inputs[port] = list(newest)
                    newest.clear()
                else:
                    inputs[port] = []
                    if not lockstep and not self._catching_up:
                        self._late_inputs[name] += 1
                continue
            msg = box.by_tick.get(want)
            if newest:
                # Not tied to this process's clock: the tick's message if it is there, else the
                # newest; a port that saw nothing new since the last tick counts as late. In
                # realtime always the newest: another process's message "of tick k" may be long
                # stale (a dead source would seem alive).
                if msg is None or not lockstep:
                    msg = box.latest
                key = (name, port)
                if (msg is not None and msg is self._last_seen.get(key) and not lockstep
                        and not self._catching_up):
                    self._late_inputs[name] += 1
                self._last_seen[key] = msg
            elif msg is None and lockstep:
                msg = self._wait_input(bus, name, box, channel, want)
            elif msg is None:
                msg = self._late_input(bus, name, box, channel, want)
            if msg is None:
                self._starved[name] = k
            inputs[port] = msg
        return inputs

    def _node_publisher(self, bus: Bus, node: Node, name: str):
        """The function ``publish(out, k)`` for the outputs ``out`` node ``name`` returns at
        tick ``k``: each message on the channel its port is bound to, with one function per
        port (:meth:`_port_publisher`); ports bound to nothing and ``None`` are skipped."""
        publish = self._publishers.get(name)
        if publish is not None:
            return publish
        ports = {port: self._port_publisher(bus, node, name, port, channel)
                 for port, channel in self.graph.nodes[name].outputs.items()
                 if channel is not None}
        get = ports.get
        declared = tuple(self.graph.nodes[name].node_type.outputs)

        def publish(out, k: int) -> None:
            for port, msg in out.items():
                if msg is not None:
                    emit = get(port)
                    if emit is not None:
                        emit(msg, k)
                    elif port not in declared:
                        raise RuntimeFault(
                            f"node '{name}' ({self._origin(name)}) returned output '{port}' "
                            f"at tick {k}, which its type does not declare"
                            f"{did_you_mean(str(port), declared)}", node=name)
        self._publishers[name] = publish
        return publish

    def _port_publisher(self, bus: Bus, node: Node, name: str, port: str, channel: str):
        """The function ``emit(msg, k)`` of one output port: count a non-finite message, copy
        one returned again (stamping it would rewrite what readers hold), stamp ``utime`` and
        tick ``k``, publish on ``channel``."""
        bus_publish = bus.publisher(channel)
        last = None          # the object the node returned last (not the copy published)
        checked = None       # the type of the last message, and its finite check
        finite = None
        ctype = self.graph.channel_types.get(channel)
        if isinstance(ctype, type):
            # first-use work done now, not in tick 0 (whose deadline it would cost in
            # realtime): the finite check generated, the codec and the recorder's event
            # header for the channel made
            checked, finite = ctype, _finite_check(ctype)
            try:
                ctype().encode()
            except Exception:  # a type whose blank instance does not encode: at first use
                pass
            if self._recorder is not None:
                self._recorder.prepare(bus.wire_name(channel))

        def emit(msg, k: int) -> None:
            nonlocal last, checked, finite
            if type(msg) is not checked:
                if isinstance(ctype, type) and type(msg) is not ctype:
                    raise RuntimeFault(
                        f"node '{name}' ({self._origin(name)}) returned a "
                        f"{type(msg).__name__} on output '{port}' at tick {k}: the port "
                        f"(channel '{channel}') carries {ctype.__name__}", node=name)
                checked, finite = type(msg), _finite_check(type(msg))
            try:
                ok = finite(msg)
            except MessageShapeError as exc:
                raise RuntimeFault(f"node '{name}' ({self._origin(name)}) output '{port}' "
                                   f"(channel '{channel}') at tick {k}: {exc}",
                                   node=name) from None
            if not ok:
                self._nonfinite(node, name, port, k)
            if msg is last:             # the same object as last tick: stamping it
                msg = copy.copy(msg)    # would rewrite what readers hold
            else:
                # (remembering the node's object, not a copy: returned on every tick, it is
                # copied on every tick, never stamped again every other one)
                last = msg
            msg.utime = self._now_us
            msg.tick = k
            try:
                bus_publish(msg)
            except (struct.error, TypeError, ValueError, AttributeError, UnicodeError) as exc:
                # a field the codec cannot write (a string where a number goes, ...): the
                # writer is the node at fault, not the bus
                raise RuntimeFault(f"node '{name}' ({self._origin(name)}) output '{port}' "
                                   f"(channel '{channel}') at tick {k}: its "
                                   f"{type(msg).__name__} does not encode: "
                                   f"{type(exc).__name__}: {exc}", node=name) from None
        return emit

    def _publish_outputs(self, bus: Bus, node: Node, name: str, outputs, out, k: int) -> None:
        """Stamp ``utime`` and tick ``k`` on a node's output messages and publish them on the
        channels its ports are bound to (the graph's ``outputs`` of the node, which
        ``outputs`` must be); a non-finite message is counted, an object returned again is
        copied first."""
        self._node_publisher(bus, node, name)(out, k)

    def _publish_status(self, bus: Bus, nodes: dict[str, Node], k: int, state: int) -> None:
        g = self.graph
        for name, node in nodes.items():
            counts = dict(node.ctx.counters)
            counts["late_inputs"] = self._late_inputs[name]
            timing = self._timing.get(name)
            # Wall-clock figures only outside lockstep: a lockstep log is byte-identical run to
            # run (the lockstep summary and --summary-json have the tick times).
            if timing is not None and timing.n and self.mode != "lockstep":
                counts["tick_p50_us"] = timing.percentile(50) * 1e6
                counts["tick_p99_us"] = timing.percentile(99) * 1e6
                counts["tick_max_us"] = timing.max * 1e6
            if self.mode != "lockstep":  # of the process running the node
                counts["late_ticks"] = self._lateness.late
                counts["late_worst_us"] = self._lateness.worst * 1e6
                counts["late_episodes"] = self._lateness.episodes
            if node.ctx.faults:
                counts["faults"] = len(node.ctx.faults)
            for b in g.nodes[name].inputs.values():
                if bus.decode_errors.get(b.channel):
                    counts[f"decode_errors:{b.channel}"] = bus.decode_errors[b.channel]
            msg = node_status_t()
            msg.utime, msg.tick = self._now_us, k
            msg.graph, msg.node, msg.process = g.name, name, self.label
            msg.state = node_status_t.FAULT if node.ctx.faults else state
            if node.ctx.faults:
                msg.message = node.ctx.faults[-1]
            msg.counter_names = list(counts)
            msg.counter_values = [int(v) for v in counts.values()]
            msg.n_counters = len(counts)
            bus.publish(STATUS_CHANNEL, msg)
