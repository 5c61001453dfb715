"""Reading a recorded run: an LCM log -> arrays per channel, and what each channel *is*.

A log alone carries channel names and bytes. To tell the primary motion from the simulated and
the measured state, :func:`load_log` uses, in this order:

1. the graph recorded into the log (``graph_info_t`` on ``SECACT_GRAPH``, written first by
   ``secact run`` when the framework has it),
2. a graph file given by the caller (``secact report --graph G``),
3. the message types and channel names alone (``PRIMARY``, ``*SIM*``, ``MEASURED``, ...).

Messages are decoded by their LCM fingerprint, so a channel needs no declared type. Time is
``tick / rate_hz`` (graph time, the same in lockstep and realtime runs).

Shared by the ``report`` and ``viewer`` plugins.
"""
from __future__ import annotations

import fnmatch
import logging
import os
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from secact import msgs
from secact.errors import ConfigError

_log = logging.getLogger("secact.logdata")

#: Channel names the scheduler uses for itself (not data of the robot).
STATUS_CHANNEL = "SECACT_STATUS"
GRAPH_CHANNEL = "SECACT_GRAPH"

#: Roles a channel can play in a report, in the order they are drawn.
ROLES = ("primary", "simulated", "measured", "technique_command", "robot_command",
         "push_truth", "push_estimate")

ROLE_LABELS = {
    "primary": "primary (task motion)",
    "simulated": "simulated (technique)",
    "measured": "measured (robot)",
    "technique_command": "technique command",
    "robot_command": "command sent to the robot",
    "push_truth": "push ground truth",
    "push_estimate": "push estimate",
}


def _fingerprints() -> dict[bytes, type]:
    """LCM fingerprint (first 8 bytes of every encoded message) -> message class."""
    return {cls._get_packed_fingerprint(): cls for cls in msgs.MESSAGE_TYPES.values()}


@dataclass
class Series:
    """All messages of one channel as arrays (rows = messages, in log order).

    ``fields`` holds the per-joint arrays of the message type: ``q``, ``qd``, ``tau`` for a
    joint state; ``q``, ``qd``, ``qdd`` for a motion sample; ``q``, ``qd``, ``tau_ff`` for a
    command; ``tau_ext``, ``force`` (summed wrench force, world frame, N) and ``confidence``
    for an external force.
    """

    channel: str
    msg_type: str
    tick: np.ndarray
    utime: np.ndarray
    names: list[str]
    fields: dict[str, np.ndarray]
    writer: str | None = None
    writer_kind: str | None = None
    role: str | None = None

    def __len__(self) -> int:
        return len(self.tick)

    def t(self, rate_hz: float) -> np.ndarray:
        """Graph time of every message [s]."""
        return self.tick / float(rate_hz)

    def joint(self, name: str, what: str = "q") -> np.ndarray | None:
        """The column of joint ``name`` in field ``what``, or None if the channel lacks it."""
        if name not in self.names or what not in self.fields:
            return None
        return self.fields[what][:, self.names.index(name)]

    def at_ticks(self, ticks: np.ndarray, what: str = "q") -> np.ndarray:
        """Rows of ``what`` aligned to ``ticks`` (the last message at or before each tick)."""
        i = np.searchsorted(self.tick, ticks, side="right") - 1
        return self.fields[what][np.clip(i, 0, len(self.tick) - 1)]


@dataclass
class NodeStatus:
    """The heartbeats of one node from ``SECACT_STATUS``: counters over time and the last ones."""

    node: str
    process: str
    ticks: list[int] = field(default_factory=list)
    counters: list[dict[str, int]] = field(default_factory=list)
    state: int = -1
    message: str = ""

    @property
    def final(self) -> dict[str, int]:
        """Counters of the last heartbeat (the totals of the run)."""
        return self.counters[-1] if self.counters else {}


@dataclass
class RunLog:
    """One recorded run, decoded: channels with roles, node status, the graph if known."""

    path: str
    name: str
    rate_hz: float
    series: dict[str, Series]
    status: dict[str, NodeStatus]
    graph_data: dict[str, Any] | None
    graph_source: str            # "log", "file" or "inferred"
    robot_path: str | None
    base_dir: str | None
    node_kinds: dict[str, str]   # node -> kind (source, technique, driver, ...)
    node_types: dict[str, str]   # node -> node type name
    undecoded: dict[str, int]
    #: Why the log ends early (a partial event at its end: a run killed, or a disk that
    #: filled, while recording), or None for a log read to its last byte.
    truncated: str | None = None
    #: The nodes the recording process ran, for one part of a graph split over processes
    #: (``--only``); empty for a whole run. :func:`merge_parts` joins the parts.
    only: list = field(default_factory=list)
    #: The logs a merged run was read from (one for a log read alone).
    parts: list = field(default_factory=list)
    #: The graph file the run was started from (as the log or ``--graph`` names it), or None.
    graph_file: str | None = None

    def role(self, role: str) -> list[Series]:
        """Channels playing ``role`` (see :data:`ROLES`), in log order."""
        return [s for s in self.series.values() if s.role == role]

    def first(self, role: str) -> Series | None:
        """The first channel playing ``role``, or None."""
        r = self.role(role)
        return r[0] if r else None

    @property
    def joint_names(self) -> list[str]:
        """Joint names, from the measured state, else any joint channel."""
        for role in ("measured", "simulated", "primary", "robot_command"):
            s = self.first(role)
            if s is not None and s.names:
                return list(s.names)
        return []

    @property
    def ticks(self) -> int:
        """Ticks covered by the log (largest tick + 1)."""
        last = [int(s.tick[-1]) for s in self.series.values() if len(s)]
        return max(last) + 1 if last else 0

    @property
    def technique(self) -> str:
        """A label for the technique of this run: the node type of its technique node(s), or
        ``baseline`` when the graph has none (the graph name when the graph is unknown)."""
        techs = sorted({self.node_types[n] for n, k in self.node_kinds.items() if k == "technique"})
        if techs:
            return "+".join(techs)
        return "baseline" if self.node_kinds else self.name


# ---------------------------------------------------------------------- decoding
#: Per message type, the per-joint fields a :class:`Series` holds.
_JOINT_FIELDS = {"joint_state_t": ("q", "qd", "tau"), "motion_sample_t": ("q", "qd", "qdd"),
                 "joint_command_t": ("q", "qd", "tau_ff"), "external_force_t": ("tau_ext",)}
#: Messages of a channel decoded before they are packed into arrays: a log is read in bounded
#: memory per message (an hour at 1 kHz is some 25 million messages).
_CHUNK = 4096


class _Channel:
    """One channel's messages while a log is read: packed into arrays every :data:`_CHUNK`
    messages, grouped by each field's length, so that the final joint count (the last message
    with names; the robot protocol's empty hold command, n = 0, may be the first or the last
    one on a robot command channel) decides at the end which rows are kept and which are NaN,
    without holding the messages."""

    def __init__(self, cls_name: str):
        self.cls_name = cls_name
        self.fields = _JOINT_FIELDS.get(cls_name, ())
        self.pending: list = []
        self.count = 0
        self.names: list[str] = []
        self.ticks: list[np.ndarray] = []
        self.utimes: list[np.ndarray] = []
        #: per field: per chunk, {length: (row indices within the chunk, rows x length)}
        self.groups: dict[str, list[dict[int, tuple]]] = {f: [] for f in self.fields}
        self.force: list[np.ndarray] = []
        self.confidence: list[np.ndarray] = []

    def add(self, m) -> None:
        """Take one decoded message."""
        names = getattr(m, "names", None)
        if names:
            self.names = list(names)
        self.pending.append(m)
        if len(self.pending) >= _CHUNK:
            self._pack()

    def _pack(self) -> None:
        rows, self.pending = self.pending, []
        if not rows:
            return
        self.count += len(rows)
        self.ticks.append(np.array([m.tick for m in rows], dtype=np.int64))
        self.utimes.append(np.array([m.utime for m in rows], dtype=np.int64))
        for f in self.fields:
            by_len: dict[int, tuple[list, list]] = {}
            for i, m in enumerate(rows):
                v = getattr(m, f)
                idx, vals = by_len.setdefault(len(v), ([], []))
                idx.append(i)
                vals.append(v)
            self.groups[f].append({n: (np.array(idx), np.array(vals, dtype=float).reshape(len(idx), n))
                                   for n, (idx, vals) in by_len.items()})
        if self.cls_name == "external_force_t":
            force = np.zeros((len(rows), 3))
            for i, m in enumerate(rows):
                for w in m.wrenches:
                    force[i] += w.force
            self.force.append(force)
            self.confidence.append(np.array([[m.confidence] for m in rows], dtype=float))

    def arrays(self) -> tuple[np.ndarray, np.ndarray, list[str], dict[str, np.ndarray]]:
        """``(tick, utime, names, fields)``; a message whose field has another length than the
        final joint count (should not happen) is a row of NaN there, so rows stay aligned with
        ticks."""
        self._pack()
        n = len(self.names)
        cat = (lambda parts, dtype: np.concatenate(parts) if parts else np.zeros(0, dtype))
        fields = {}
        for f in self.fields:
            out = np.full((self.count, n), np.nan)
            start = 0
            for chunk, ticks in zip(self.groups[f], self.ticks):
                if n in chunk:
                    idx, vals = chunk[n]
                    out[start + idx] = vals
                start += len(ticks)
            fields[f] = out
        if self.cls_name == "external_force_t":
            fields["force"] = np.concatenate(self.force) if self.force else np.zeros((0, 3))
            fields["confidence"] = (np.concatenate(self.confidence) if self.confidence
                                    else np.zeros((0, 1)))
        return cat(self.ticks, np.int64), cat(self.utimes, np.int64), self.names, fields


def _graph_structure(data: dict, registry) -> tuple[dict, dict, dict, dict]:
    """From raw graph data: node -> kind, node -> type, channel -> writer, channel -> port."""
    kinds, types, writers, ports = {}, {}, {}, {}
    for name, raw in (data.get("nodes") or {}).items():
        tname = raw.get("type", "?")
        types[name] = tname
        nt = registry.node_types.get(tname) if registry is not None else None
        kinds[name] = nt.kind if nt is not None else _guess_kind(tname)
        for port, ch in (raw.get("outputs") or {}).items():
            writers[ch] = name
            ports[ch] = port
    return kinds, types, writers, ports


def _guess_kind(type_name: str) -> str:
    """A node kind from the node type's name, for graphs whose plugins are not loaded."""
    t = type_name.lower()
    for word, kind in (("driver", "driver"), ("emulator", "emulator"), ("estimat", "estimator"),
                       ("sink", "sink"), ("sil", "technique"), ("eigen", "technique"),
                       ("ff", "technique")):
        if word in t:
            return kind
    return "source"


def _assign_roles(series: dict[str, Series], kinds: dict[str, str]) -> None:
    """Give every data channel a role, from the writer's kind where known, else its name."""
    for s in series.values():
        kind = s.writer_kind
        t = s.msg_type
        up = s.channel.upper()
        if t == "motion_sample_t":
            # The primary motion is what the sources emit; a filter's output is a processed
            # primary motion and is shown as primary too unless a source's exists.
            s.role = "primary"
        elif t == "joint_state_t":
            if kind == "technique" or (kind is None and "SIM" in up):
                s.role = "simulated"
            elif kind in ("driver", "emulator", "estimator") or kind is None:
                s.role = "measured"
        elif t == "joint_command_t":
            if kind == "driver" or (kind is None and fnmatch.fnmatch(up, "*ROBOT*")) or \
                    (kind is None and up.startswith("SIMON")):
                s.role = "robot_command"
            else:
                s.role = "technique_command"
        elif t == "external_force_t":
            if kind == "emulator" or (kind is None and "TRUTH" in up):
                s.role = "push_truth"
            else:
                s.role = "push_estimate"
    # Prefer the driver's republished state (what a real lab sees) over the emulator's raw
    # sensor channel when both exist: keep one 'measured' series first.
    measured = [s for s in series.values() if s.role == "measured"]
    if len(measured) > 1:
        rank = {"driver": 0, None: 1, "estimator": 2, "emulator": 3}
        measured.sort(key=lambda s: (rank.get(s.writer_kind, 1), "MEASURED" not in s.channel.upper()))
        for s in measured[1:]:
            s.role = "measured_raw"
    primary = [s for s in series.values() if s.role == "primary"]
    if len(primary) > 1:
        primary.sort(key=lambda s: (s.writer_kind != "source", s.channel != "PRIMARY"))
        for s in primary[1:]:
            s.role = "primary_processed"


def load_log(path: str | os.PathLike, registry=None, graph: str | None = None) -> RunLog:
    """Decode the LCM log at ``path``. ``graph`` (a graph YAML file) is used when the log holds
    no recorded graph; ``registry`` (a :class:`secact.host.Registry`) gives node kinds.
    Raises :class:`ConfigError` for a missing or unreadable log."""
    import lcm

    path = os.fspath(path)
    if not os.path.isfile(path):
        raise ConfigError("a folder, not a log file" if os.path.isdir(path) else
                          "log file not found", path)
    fps = _fingerprints()
    channels: dict[str, _Channel] = {}
    statuses: dict[str, list] = defaultdict(list)
    types: dict[str, str] = {}
    undecoded: dict[str, int] = defaultdict(int)
    graph_info = None
    try:
        log = lcm.EventLog(path, "r")
    except Exception as exc:  # lcm raises IOError with little text
        raise ConfigError(f"not an LCM log ({exc})", path) from None
    read_to, first_t, last_t, events, largest = 0, None, None, 0, 0
    try:
        for ev in log:
            # where the last whole event ends: bytes after it are an event cut short
            read_to, last_t, events = log.tell(), ev.timestamp, events + 1
            largest = max(largest, len(ev.data) + len(ev.channel) + 28)
            if first_t is None:
                first_t = ev.timestamp
            cls = fps.get(bytes(ev.data[:8]))
            if cls is None:
                undecoded[ev.channel] += 1
                continue
            try:
                m = cls.decode(ev.data)
            except Exception:
                undecoded[ev.channel] += 1
                continue
            name = cls.__name__
            if name == "graph_info_t":
                graph_info = graph_info or m
                continue
            types[ev.channel] = name
            if name == "node_status_t":  # one per status period: kept as messages
                statuses[ev.channel].append(m)
                continue
            ch = channels.get(ev.channel)
            if ch is None:
                ch = channels[ev.channel] = _Channel(name)
            ch.add(m)
    except Exception as exc:
        if not types:
            raise ConfigError(f"cannot read LCM log: {exc}", path) from None
        # A log cut short (a run killed mid-write) keeps what was read.
    finally:
        log.close()
    if not types:
        size = os.path.getsize(path)
        with open(path, "rb") as fh:
            head = fh.read(4)
        # (an LCM log starts with its event sync word 0xEDA1DA01)
        raise ConfigError("an empty file, not a log" if size == 0 else
                          "the log holds no secact messages" if head == b"\xed\xa1\xda\x01" else
                          f"not an LCM log (it does not start with an LCM event; a "
                          f"{Path(path).suffix or 'file'} of {size} bytes)", path)
    truncated = None
    size = os.path.getsize(path)
    if read_to < size:
        at = f" (t = {(last_t - first_t) / 1e6:.3f} s)" if events else ""
        if size - read_to > 2 * largest + 4096:
            # more than an event could hold: not a cut, a log damaged in the middle
            truncated = (f"the log is damaged at byte {read_to}, after event {events}{at}: the "
                         f"{size - read_to} byte(s) after it cannot be read (an event cut short "
                         f"holds at most {largest} bytes: this is corruption, not a cut); only "
                         f"the {events} events before it are used")
        else:
            truncated = (f"the log ends in the middle of an event: {size - read_to} byte(s) "
                         f"after event {events}{at} are cut short (the run killed, or the disk "
                         f"full, while recording); the {events} whole events before them are "
                         f"used")
        _log.warning("%s: %s", path, truncated)

    data, source, robot, base = None, "inferred", None, None
    if graph_info is not None:
        data = yaml.safe_load(graph_info.yaml) or {}
        source, base = "log", graph_info.base_dir or None
        robot = graph_info.robot or None
    elif graph is not None:
        if not os.path.isfile(graph):
            raise ConfigError("graph file not found", graph)
        with open(graph) as fh:
            data = yaml.safe_load(fh) or {}
        source, base = "file", str(Path(graph).resolve().parent)
    if data is not None and robot is None:
        r = (data.get("defaults") or {}).get("robot")
        if r and base:
            robot = str(Path(base, r).resolve())
    prefix = (data or {}).get("channel_prefix", "") if data else ""
    rate = float(((data or {}).get("clock") or {}).get("rate_hz", 0) or 0)
    kinds, ntypes, writers, _ = _graph_structure(data, registry) if data else ({}, {}, {}, {})
    if source == "file" and writers:
        # another graph's roles (and robot) on this log had labelled an F&F run "baseline"
        # and measured it against a robot sharing none of its joints, without a word
        logged = {w[len(prefix):] if prefix and w.startswith(prefix) else w for w in types
                  if types[w] != "node_status_t" and types[w] != "graph_info_t"}
        foreign = sorted(logged - set(writers))
        if not logged & set(writers) or foreign:
            raise ConfigError(f"not recorded from graph {graph}: the log has "
                              + (f"channel(s) {', '.join(foreign[:5])} that the graph does not "
                                 f"write" if foreign else
                                 f"none of the channels it writes "
                                 f"({', '.join(sorted(writers)[:5])})")
                              + "; give the graph the log was recorded from", path)
    elif source == "log" and graph is not None:
        _log.warning("%s: --graph %s not used: the log carries the graph it was recorded "
                     "from ('%s')", path, graph, (data or {}).get("name", "?"))

    series: dict[str, Series] = {}
    status: dict[str, NodeStatus] = {}
    for wire in types:
        ch = wire[len(prefix):] if prefix and wire.startswith(prefix) else wire
        t = types[wire]
        if t == "node_status_t":
            if ch != STATUS_CHANNEL:
                continue  # node_status_t as data (an e-stop switch) is not a heartbeat
            for m in statuses[wire]:
                st = status.get(m.node)
                if st is None:
                    st = status[m.node] = NodeStatus(m.node, m.process)
                st.ticks.append(int(m.tick))
                st.counters.append(dict(zip(m.counter_names, (int(v) for v in m.counter_values))))
                st.state, st.message = int(m.state), m.message
            continue
        tick, utime, names, fields = channels[wire].arrays()
        w = writers.get(ch)
        series[ch] = Series(ch, t, tick, utime, names, fields,
                            writer=w, writer_kind=kinds.get(w) if w else None)
    _assign_roles(series, kinds)
    if rate <= 0:
        rate = _rate_from_utime(series) or 1000.0
    name = (data or {}).get("name") or Path(path).stem
    if undecoded:   # every tool says so, not only the report (metrics, export, view had not)
        _log.warning("%s: %s event(s) could not be decoded and are left out (%s)", path,
                     sum(undecoded.values()), ", ".join(f"{c}: {n}" for c, n in
                                                        sorted(undecoded.items())))
    ended = (msgs.node_status_t.DONE, msgs.node_status_t.FAULT)
    if status and not truncated and not any(st.state in ended for st in status.values()):
        last = max((st.ticks[-1] for st in status.values() if st.ticks), default=0)
        _log.warning("%s: the run did not end: no node reported its end (the last status is of "
                     "tick %d, running): a run killed while recording", path, last)
    only = [n for n in (graph_info.only.split(",") if graph_info is not None else []) if n]
    # (the file as given on the command line, relative to where the run started: its folder
    # is the graph's base_dir)
    gfile = (os.path.join(base, os.path.basename(graph_info.file))
             if graph_info is not None and graph_info.file and base else graph)
    return RunLog(path, name, rate, series, status, data, source, robot, base, kinds, ntypes,
                  dict(undecoded), truncated, only, [path], gfile or None)


def said_twice(logs, tool: str) -> None:
    """Print a note for a log given more than once (``report L L``): each mention is measured,
    or shown, as a run of its own."""
    seen: dict = {}
    for log in logs:
        seen.setdefault(os.path.realpath(log), []).append(log)
    for same in seen.values():
        if len(same) > 1:
            print(f"{tool}: note: {same[0]} is given {len(same)} times: each is a run of its own")


def input_files(runs: list[RunLog]) -> list[tuple[str, str]]:
    """``(what, path)`` of the files a tool reading ``runs`` reads through them: the graph
    file, the robot file, its URDF and meshes, and the files the graph's node params name
    (motion, pushes). An output onto one of them is refused (a report written onto the URDF
    it drew had replaced the lab's robot description with HTML)."""
    out: list[tuple[str, str]] = []
    for run in runs:
        if run.graph_file:
            out.append(("the run's graph file", run.graph_file))
        if run.robot_path:
            out.append(("the run's robot file", run.robot_path))
            out += _robot_files(run.robot_path)
        for name, node in ((run.graph_data or {}).get("nodes") or {}).items():
            for value in _strings((node or {}).get("params")):
                p = value if os.path.isabs(value) else os.path.join(run.base_dir or ".", value)
                if os.path.isfile(p):
                    out.append((f"node '{name}''s file {value}", p))
    return out


def _strings(value):
    """Every string in a graph's params (nested mappings and lists)."""
    stack = [value]
    while stack:
        v = stack.pop()
        if isinstance(v, str):
            yield v
        elif isinstance(v, dict):
            stack.extend(v.values())
        elif isinstance(v, list):
            stack.extend(v)


def _robot_files(robot_path: str) -> list[tuple[str, str]]:
    """The URDF behind a robot file and the mesh files of its visuals (none if it does not
    load: the tool says so where it draws the robot)."""
    from secact.robotnames import load_graph_robot
    model, _ = load_graph_robot(robot_path)
    if model is None:
        return []
    from secact.model.visuals import load_visuals, urdf_path
    out = []
    urdf = urdf_path(model)
    if urdf and os.path.abspath(urdf) != os.path.abspath(robot_path):
        out.append(("the robot's URDF", urdf))
    try:
        out += [(f"the robot's mesh {v.filename}", v.path) for v in load_visuals(model)
                if getattr(v, "path", None)]
    except Exception:   # a URDF whose visuals do not parse: no meshes to protect
        pass
    return out


def merge_parts(runs: list[RunLog]) -> tuple[list[RunLog], list[str]]:
    """The logs of one graph split over processes (``secact run --only``, each recording what
    its process published) joined into one run each, the others as they are; and a line per
    join saying what was joined. Parts belong together when they recorded the same graph (name
    and wiring, :func:`_wiring`) and ran disjoint sets of its nodes; a part without its peers
    stays alone."""
    out: list[RunLog] = []
    notes: list[str] = []
    groups: dict[tuple, list[int]] = {}
    for i, r in enumerate(runs):
        if r.only and r.graph_data is not None:
            groups.setdefault(_wiring(r), []).append(i)
    joined: dict[int, RunLog] = {}
    for idx in groups.values():
        parts = [runs[i] for i in idx]
        nodes = [n for p in parts for n in p.only]
        if len(parts) < 2 or len(nodes) != len(set(nodes)):
            continue   # alone, or two recordings of one part (two runs): not one run's parts
        joined[idx[0]] = _join(parts)
        notes.append("joined the parts of one split run of " + f"'{parts[0].name}': " + " + ".join(
            f"{p.path} ({', '.join(p.only)})" for p in parts))
        for i in idx[1:]:
            joined[i] = None
    for i, r in enumerate(runs):
        j = joined.get(i, r)
        if j is not None:
            out.append(j)
    return out, notes


def _wiring(run: RunLog) -> tuple:
    """What the parts of one split run share: the graph's name, rate, channel prefix and
    its nodes' types and bindings (not their params: a side may ``--set`` those of its own
    nodes, e.g. a log's path)."""
    g = run.graph_data or {}
    nodes = {n: {k: d.get(k) for k in ("type", "inputs", "outputs")}
             for n, d in (g.get("nodes") or {}).items() if isinstance(d, dict)}
    return (run.name, (g.get("clock") or {}).get("rate_hz"), g.get("channel_prefix", ""),
            yaml.safe_dump(nodes, sort_keys=True))


def _join(parts: list[RunLog]) -> RunLog:
    """One run of ``parts`` (see :func:`merge_parts`): every part's channels and statuses."""
    first = parts[0]
    series: dict[str, Series] = {}
    status: dict[str, NodeStatus] = {}
    undecoded: dict[str, int] = defaultdict(int)
    for p in parts:
        for ch, s in p.series.items():
            # each process records what it publishes: a channel is in one part (should one be
            # in two, the longer recording of it is kept)
            if ch not in series or len(s) > len(series[ch]):
                series[ch] = s
        status.update(p.status)
        for k, v in p.undecoded.items():
            undecoded[k] += v
    _assign_roles(series, first.node_kinds)
    cut = [f"{p.path}: {p.truncated}" for p in parts if p.truncated]
    return RunLog(" + ".join(p.path for p in parts), first.name, first.rate_hz, series, status,
                  first.graph_data, first.graph_source, first.robot_path, first.base_dir,
                  first.node_kinds, first.node_types, dict(undecoded),
                  "; ".join(cut) or None, [], [p.path for p in parts], first.graph_file)


def _rate_from_utime(series: dict[str, Series]) -> float | None:
    """The tick rate from utime/tick (lockstep logs stamp graph time), for graphs not known."""
    for s in series.values():
        if len(s) > 2 and s.tick[-1] > s.tick[0]:
            dt = (s.utime[-1] - s.utime[0]) / 1e6 / (s.tick[-1] - s.tick[0])
            if dt > 0:
                return round(1.0 / dt, 3)
    return None
