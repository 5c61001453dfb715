"""The other processes of a split graph, as this process hears them on the sync channel.

Each process announces itself on the sync channel (its nodes, its last tick, ``RUNNING`` /
``DONE`` / ``FAULT``) and stamps every announcement with what both sides must agree on: the
graph's rate and its wiring (which node writes which channel, with which message type). From
that this module tells

- a peer that runs another version of the graph (another rate, other wiring): a fault at
  once, before it commands anything (two sides at 800 and 1000 Hz had both run, a motion
  played 1.25x too fast);
- a peer that ended on a fault, with its reason;
- a peer that went silent without ending its run (killed, crashed or stopped): the robot side
  had held the robot on its driver's watchdog and exited 0, as if the motion had been played;
- a node of a peer that reported a fault during the run (its node status said so): a robot
  side's driver that held the robot on a following error had left the technique side, which
  ends first, at exit 0;
- a robot side (a peer whose ``driver`` node reads what this process writes) that ended its
  run well before this process: the rest of this side's commands reached no robot.

The scheduler feeds it every sync message of this graph (:meth:`Peers.heard`) and asks it for
faults (:meth:`Peers.problem` while running, :meth:`Peers.at_end` after its loop).
"""
from __future__ import annotations

import hashlib
import time
from dataclasses import dataclass, field

from .msgs import node_status_t

#: A peer not heard for this long before this process's loop ended, and which never said it
#: ended, stopped without ending its run. A running process announces itself every 20 ticks
#: (20 ms at 1 kHz): 25 announcements in a row lost is no datagram loss.
PEER_SILENT_S = 0.5
#: The counters every sync message carries (graph rate in mHz, wiring digest).
RATE_KEY, WIRING_KEY = "rate_mhz", "wiring"
#: The message of a process whose run ended on a fault: "@fault <its nodes> <reason>".
FAULT_PREFIX = "@fault "


def wiring_digest(graph) -> int:
    """A number that differs when two graphs' wiring differs: every channel with its writer
    node and message type (63 bits of a SHA-256). Parameters, durations and paths stay each
    side's own (a robot side runs longer, the sides' files live in different folders)."""
    items = sorted((ch, str(graph.writers.get(ch)), getattr(t, "__name__", str(t)))
                   for ch, t in graph.channel_types.items())
    h = hashlib.sha256(repr((graph.channel_prefix, items)).encode()).digest()
    return int.from_bytes(h[:8], "big") >> 1


def rate_mhz(graph) -> int:
    """The graph's rate in mHz, as sync messages carry it (an integer counter)."""
    return int(round(graph.rate_hz * 1000))


def stamp(msg: node_status_t, graph, digest: int) -> node_status_t:
    """Put this process's graph rate and wiring digest on a sync message."""
    msg.counter_names = [RATE_KEY, WIRING_KEY]
    msg.counter_values = [rate_mhz(graph), digest]
    msg.n_counters = 2
    return msg


@dataclass
class Peer:
    """One other process of this graph: its nodes, when and at which tick it was last heard,
    whether it said its run ended, and why if on a fault."""
    process: str
    nodes: tuple[str, ...]
    heard_at: float
    tick: int
    #: when it said its run ended (perf_counter), None while it runs
    ended_at: float | None = None
    fault: str = ""

    @property
    def ended(self) -> bool:
        """Whether it said its run ended (DONE, or FAULT)."""
        return self.ended_at is not None


@dataclass
class Peers:
    """What this process has heard of the other processes of its graph."""
    graph: object
    #: this process's own (process, label) on the sync channel: its looped-back messages
    own: tuple[str, str]
    #: the nodes this process runs (to tell a driver that reads what it writes)
    local: tuple = ()
    #: by (process, label): one process may run several parts (threads on one memq bus)
    by_process: dict[tuple[str, str], Peer] = field(default_factory=dict)
    #: the first disagreement heard (another rate or wiring), said as the run's fault
    mismatch: str = ""
    #: remote node -> (its process, the first fault its node status carried)
    node_faults: dict[str, tuple[str, str]] = field(default_factory=dict)

    def __post_init__(self):
        self.digest = wiring_digest(self.graph)
        self.rate_mhz = rate_mhz(self.graph)

    def heard(self, msg: node_status_t, names: list[str], now: float | None = None) -> None:
        """A sync message of this graph from the process running ``names``."""
        key = (msg.process, msg.node)
        if key == self.own:
            return   # our own announcement, looped back by multicast
        now = time.perf_counter() if now is None else now
        peer = self.by_process.get(key)
        if peer is None:
            peer = self.by_process[key] = Peer(msg.process, tuple(names), now, int(msg.tick))
        peer.heard_at = now
        peer.tick = max(peer.tick, int(msg.tick))
        if names:
            peer.nodes = tuple(names)
        if msg.state in (node_status_t.DONE, node_status_t.FAULT) and not peer.ended:
            peer.ended_at = now
        if msg.state == node_status_t.FAULT and not peer.fault:   # "@fault <nodes> <reason>"
            parts = msg.message.split(" ", 2)
            peer.fault = parts[2] if len(parts) == 3 and parts[2] else "no reason given"
        if not self.mismatch and msg.n_counters:
            self._compare(peer, dict(zip(msg.counter_names, msg.counter_values)))

    def _drivers_reading_here(self, nodes) -> list[str]:
        """The nodes of kind ``driver`` among ``nodes`` that read a channel this process
        writes (a robot side's driver, fed by this technique side)."""
        g = self.graph
        ours = {ch for ch, w in g.writers.items() if w in self.local}
        return [n for n in nodes if n in g.nodes and g.nodes[n].node_type.kind == "driver"
                and any(b.channel in ours for b in g.nodes[n].inputs.values())]

    def heard_status(self, msg: node_status_t, remote: set) -> None:
        """A node status message: a node of another process (in ``remote``) in state FAULT is
        kept (its first fault) for the end of the run."""
        if (msg.state == node_status_t.FAULT and msg.node in remote
                and msg.node not in self.node_faults):
            self.node_faults[msg.node] = (msg.process, msg.message or "no reason given")

    def _compare(self, peer: Peer, counters: dict) -> None:
        who = f"the process {peer.process} (node(s) {', '.join(peer.nodes) or '?'})"
        rate = counters.get(RATE_KEY)
        if rate is not None and rate != self.rate_mhz:
            self.mismatch = (f"{who} runs graph '{self.graph.name}' at {rate / 1000:g} Hz, this "
                             f"process at {self.rate_mhz / 1000:g} Hz: every process of a graph "
                             f"must run it at one rate (clock.rate_hz in the same graph file)")
        elif counters.get(WIRING_KEY, self.digest) != self.digest:
            self.mismatch = (f"{who} runs graph '{self.graph.name}' with other wiring (another "
                             f"node writes a channel, or a channel carries another message "
                             f"type): run the same graph file on every side (`secact check` it "
                             f"on each machine and compare)")

    def gone(self, node: str, now: float | None = None) -> str:
        """Why the process running ``node`` will send nothing more, or "": it went silent for
        :data:`PEER_SILENT_S` without ending its run (killed, crashed, stopped), or ended it on
        a fault. (A process that ended well is the caller's own case: its last tick came.)"""
        now = time.perf_counter() if now is None else now
        for p in self.by_process.values():
            if node not in p.nodes:
                continue
            if p.fault:
                return (f"the process {p.process} running node(s) {', '.join(p.nodes)} ended on "
                        f"a fault at its tick {p.tick}: {p.fault}")
            if not p.ended and now - p.heard_at > PEER_SILENT_S:
                return (f"the process {p.process} running node(s) {', '.join(p.nodes)} went "
                        f"silent at its tick {p.tick}, {now - p.heard_at:.1f} s ago, without "
                        f"ending its run: it was killed, crashed or stopped")
        return ""

    def problem(self) -> str:
        """The fault to stop on now, while running: a disagreeing peer, or ""."""
        return self.mismatch

    def faulted(self) -> list[Peer]:
        """Peers whose run ended on a fault."""
        return [p for p in self.by_process.values() if p.fault]

    def at_end(self, loop_end: float) -> list[str]:
        """The run's faults about its peers once this process's loop ended at ``loop_end``
        (perf_counter): those that ended on a fault; those silent for :data:`PEER_SILENT_S`
        before it without having said that their run ended; those whose ``driver`` node reads
        what this process writes and that ended their run that long before it (a robot side
        that stopped before its technique side: the rest of the motion reached no robot). A
        peer still heard at the end is running on (a robot side runs longer than its technique
        side); a sink that ended early (one joining a running graph for a while) is no fault."""
        out = []
        for p in self.by_process.values():
            nodes = ", ".join(p.nodes) or "?"
            if p.fault:
                out.append(f"the process {p.process} running node(s) {nodes} ended on a fault "
                           f"at its tick {p.tick}: {p.fault}")
            elif not p.ended and loop_end - p.heard_at > PEER_SILENT_S:
                out.append(f"the process {p.process} running node(s) {nodes} went silent at its "
                           f"tick {p.tick}, {loop_end - p.heard_at:.1f} s before this process "
                           f"ended, without ending its run: it was killed, crashed or stopped, "
                           f"and what it sent this process stopped then (a driver held the "
                           f"robot on its watchdog)")
            elif p.ended and loop_end - p.ended_at > PEER_SILENT_S:
                drivers = self._drivers_reading_here(p.nodes)
                if drivers:
                    out.append(f"the process {p.process} running node(s) {nodes} ended its run "
                               f"at its tick {p.tick}, {loop_end - p.ended_at:.1f} s before this "
                               f"process, and its driver node(s) {', '.join(drivers)} read what "
                               f"this process sent: what it sent after that reached no robot; "
                               f"start the robot side first, with a --duration longer than this "
                               f"side's by at least the time between the two starts")
        ended_on_fault = {n for p in self.by_process.values() if p.fault for n in p.nodes}
        for node, (process, why) in self.node_faults.items():
            if node not in ended_on_fault:   # (said above, with the process's own reason)
                out.append(f"node '{node}' in the process {process} reported a fault during "
                           f"this run: {why}")
        return out
