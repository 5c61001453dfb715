"""A per-tick trace of a run, to find out why a tick was late (``secact run --trace-ticks F``).

The per-node statistics of :mod:`secact.timing` say how long ticks take; they cannot say what
made one particular tick late: the tick starting late (the wake-up overshot, or the previous
tick ran over), one node's tick taking far longer than usual, or the work between the nodes (the
bus, the recorder, the status messages). The trace keeps, for every tick, when it started
relative to its slot, each local node's tick time, the time spent between nodes, how it ended
relative to its deadline and what else ran in it; all in arrays allocated before the loop, so
tracing adds a few array stores per tick and no allocation.

:func:`explain` reads a trace back and attributes each late tick to one cause; the realtime
bench prints that table.
"""
from __future__ import annotations

from pathlib import Path
from typing import Iterable

import numpy as np

#: What else ran in a tick (bits of ``TickTrace.extra``).
EXTRA_STATUS, EXTRA_PRUNE, EXTRA_GC = 1, 2, 4
EXTRA_NAMES = {EXTRA_STATUS: "status messages", EXTRA_PRUNE: "mailbox scan (tick numbers jumped)",
               EXTRA_GC: "young-generation collection"}


class TickTrace:
    """Preallocated arrays, one row per tick, filled as the loop runs (times in microseconds)."""

    #: The most memory a trace may take (its arrays are made before the loop, in full).
    MAX_BYTES = 2 << 30

    @staticmethod
    def bytes_for(ticks: int, nodes: int) -> int:
        """The memory a trace of ``ticks`` ticks of ``nodes`` nodes takes."""
        return max(int(ticks), 0) * (4 * (3 + nodes) + 2 + 8)

    def __init__(self, ticks: int, nodes: Iterable[str], period_s: float):
        self.nodes = list(nodes)
        self.period_us = period_s * 1e6
        n = max(int(ticks), 0)
        #: tick start minus its slot start (lockstep: 0); > 0 when the tick began late
        self.start = np.zeros(n, np.float32)
        #: each local node's tick time
        self.node = np.zeros((n, len(self.nodes)), np.float32)
        #: the whole tick (nodes, publishing, delivery, bookkeeping)
        self.total = np.zeros(n, np.float32)
        #: tick end minus its deadline (> 0: late); NaN where the loop has no deadline
        self.end = np.full(n, np.nan, np.float32)
        #: bit mask of EXTRA_* work done in the tick
        self.extra = np.zeros(n, np.uint8)
        #: 1 for the ticks that ran (skipped ticks stay 0)
        self.ran = np.zeros(n, np.uint8)
        #: when the tick ended, CLOCK_MONOTONIC seconds (``time.perf_counter`` on Linux); NaN
        #: in lockstep. Lines a late tick up with what else on the machine happened then.
        self.ended_at = np.full(n, np.nan, np.float64)

    def mark(self, k: int, start_s: float, total_s: float, end_s: float | None,
             ended_at: float | None = None) -> None:
        """Tick ``k``'s start relative to its slot, its whole time and its end relative to its
        deadline (``None``: no deadline, lockstep), in seconds; ``ended_at`` the clock's
        reading at its end."""
        if 0 <= k < len(self.total):
            self.start[k] = start_s * 1e6
            self.total[k] = total_s * 1e6
            if end_s is not None:
                self.end[k] = end_s * 1e6
            if ended_at is not None:
                self.ended_at[k] = ended_at

    def arrays(self) -> dict[str, np.ndarray]:
        """The trace as :func:`load` returns it (what :func:`explain` reads)."""
        return {"nodes": np.array(self.nodes), "period_us": np.float64(self.period_us),
                "start": self.start, "node": self.node, "total": self.total, "end": self.end,
                "extra": self.extra, "ran": self.ran, "ended_at": self.ended_at}

    def save(self, path: str | Path) -> Path:
        """Write the trace as an ``.npz`` file; returns its path."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "wb") as fh:
            np.savez(fh, **self.arrays())
        return path


def load(path: str | Path) -> dict[str, np.ndarray]:
    """A trace written by :meth:`TickTrace.save`, as a dict of arrays."""
    with np.load(path, allow_pickle=False) as data:
        return {k: data[k] for k in data.files}


def explain(trace: dict[str, np.ndarray], spike: float = 3.0) -> dict:
    """Attribute every late tick of ``trace`` to one cause.

    Causes, in the order tested: ``after a late tick`` and ``woke late`` (the tick began more
    than half a period after its slot, because the tick before ran over its deadline, or
    because the wait before it overshot: wake-up latency, another task on the CPU),
    ``node <name>`` (that node's
    tick took more than ``spike`` times its median and more than 100 us over it: the largest
    such excess wins), ``between nodes`` (the tick's time outside the nodes was more than
    ``spike`` times its median: bus, recorder, status), ``<extra work>`` (the tick also did
    status messages, pruning or a collection), else ``spread`` (no single part stands out: the
    tick's parts were each somewhat slow, as when the CPU is shared).

    Returns ``{"late": n, "causes": {cause: count}, "worst": [(tick, late_us, cause), ...]}``.
    """
    ran = trace["ran"].astype(bool)
    end = trace["end"]
    late_mask = ran & np.isfinite(end) & (end > 0)
    nodes = [str(n) for n in trace["nodes"]]
    node_t = trace["node"].astype(float)
    between = trace["total"].astype(float) - node_t.sum(axis=1)
    med = np.median(node_t[ran], axis=0) if ran.any() else np.zeros(len(nodes))
    med_between = float(np.median(between[ran])) if ran.any() else 0.0
    half = 0.5 * float(trace["period_us"])
    causes: dict[str, int] = {}
    worst = []
    for k in np.flatnonzero(late_mask):
        if trace["start"][k] > half:
            # began late: because the tick before ran over its own deadline, or because the
            # wait before it overshot (wake-up latency, another task on the CPU)
            cause = ("after a late tick" if k > 0 and ran[k - 1] and end[k - 1] > 0
                     else "woke late")
        else:
            excess = node_t[k] - med
            spiking = (node_t[k] > spike * med) & (excess > 100.0)
            if spiking.any():
                cause = f"node {nodes[int(np.argmax(np.where(spiking, excess, -np.inf)))]}"
            elif between[k] > spike * med_between and between[k] - med_between > 100.0:
                cause = "between nodes"
            elif trace["extra"][k]:
                bit = next(b for b in EXTRA_NAMES if trace["extra"][k] & b)
                cause = EXTRA_NAMES[bit]
            else:
                cause = "spread"
        causes[cause] = causes.get(cause, 0) + 1
        worst.append((int(k), float(end[k]), cause))
    worst.sort(key=lambda w: -w[1])
    return {"late": int(late_mask.sum()), "causes": dict(sorted(causes.items(),
                                                                key=lambda kv: -kv[1])),
            "worst": worst[:10], "median_node_us": dict(zip(nodes, map(float, med))),
            "median_between_us": med_between}


def format_explanation(ex: dict) -> list[str]:
    """Lines for a summary: late ticks by cause and the worst few."""
    if not ex["late"]:
        return ["tick trace: no late ticks"]
    lines = ["tick trace: late ticks by cause: " + ", ".join(
        f"{c} {n}" for c, n in ex["causes"].items())]
    lines.append("tick trace: worst: " + ", ".join(
        f"tick {k} +{late / 1000:.2f} ms ({cause})" for k, late, cause in ex["worst"][:5]))
    return lines
