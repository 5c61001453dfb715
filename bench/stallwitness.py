"""A witness of the machine's own stalls: a thread that does nothing but wake every millisecond.

A real-time loop can be late for its own reasons (a slow node, the collector, its wake-up) or
because the CPU was taken from every thread at once: the hypervisor descheduled the virtual
CPU, an interrupt storm, a long non-preemptible kernel section (on a ``preempt=none`` kernel,
another task's system call). The witness tells the two apart. One process per CPU, pinned to
it, at a SCHED_FIFO priority above the loop's, sleeps to an absolute 1 ms grid and records
every wake-up later than ``--threshold-us``: when the loop is late at the same instant as a
higher-priority thread that had nothing else to do, the stall was below the scheduler, and no
change to the loop can remove it. The bench lines its late ticks up with these records
(:func:`explain_with`).

Its cost on the loop's CPU: one wake-up per millisecond (~10-20 us of Python), measured by
running the bench with and without it (``bench_realtime.py --no-witness``).

    python bench/stallwitness.py --cpu 1 --priority 90 --seconds 10 --out w1.npz
"""
from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

PERIOD_S = 1e-3
#: Wake-ups later than this are recorded [us] (a Python wake-up's own noise is ~50 us).
THRESHOLD_US = 300.0
#: A late tick counts as the machine's stall when the witness was held off for at least this
#: share of the tick's lateness during the tick.
SHARE = 0.5


def watch(seconds: float, threshold_us: float, stop=lambda: False) -> tuple[np.ndarray, int]:
    """Wake on a 1 ms grid for ``seconds``; returns (rows of (wake time, lateness [s]) for
    the late wake-ups, number of wake-ups). A wake-up later than a whole period re-anchors
    the grid (the stall is one record, not one per missed slot)."""
    mono, sleep = time.monotonic, time.sleep
    threshold = threshold_us * 1e-6
    rows = []
    start = mono()
    due = start + PERIOD_S
    end = start + seconds
    wakes = 0
    while due < end and not stop():
        wait = due - mono()
        if wait > 0:
            sleep(wait)
        now = mono()
        wakes += 1
        late = now - due
        if late > threshold:
            rows.append((now, late))
        due = due + PERIOD_S if late < PERIOD_S else now + PERIOD_S
    return np.array(rows, dtype=np.float64).reshape(-1, 2), wakes


def _main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cpu", type=int, required=True)
    ap.add_argument("--priority", type=int, default=90, help="SCHED_FIFO priority (0: none)")
    ap.add_argument("--seconds", type=float, default=3600.0, help="at most this long (SIGTERM "
                                                                  "ends it earlier)")
    ap.add_argument("--threshold-us", type=float, default=THRESHOLD_US)
    ap.add_argument("--out", required=True, help=".npz file written at the end")
    args = ap.parse_args()
    setup = []
    try:
        os.sched_setaffinity(0, {args.cpu})
        setup.append(f"cpu {args.cpu}")
    except OSError as exc:
        setup.append(f"cpu {args.cpu} refused ({exc.strerror})")
    if args.priority:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(args.priority))
            setup.append(f"SCHED_FIFO {args.priority}")
        except OSError as exc:
            setup.append(f"SCHED_FIFO refused ({exc.strerror})")
    stopping = []
    signal.signal(signal.SIGTERM, lambda *_: stopping.append(1))
    rows, wakes = watch(args.seconds, args.threshold_us, stop=lambda: bool(stopping))
    np.savez(args.out, held=rows, wakes=np.int64(wakes), cpu=np.int64(args.cpu),
             setup=np.array("; ".join(setup)))
    return 0


class Witnesses:
    """One witness process per CPU for the duration of a ``with`` block; :attr:`records` then
    holds, per CPU, the (wake time, lateness) rows and the number of wake-ups."""

    def __init__(self, cpus, directory: Path, tag: str, priority: int = 90):
        self.cpus = list(cpus)
        self.paths = {c: Path(directory) / f"{tag}_witness_cpu{c}.npz" for c in self.cpus}
        self.priority = priority
        self.procs: list = []
        self.records: dict[int, tuple[np.ndarray, int]] = {}
        self.setup: dict[int, str] = {}

    def __enter__(self):
        for c in self.cpus:
            self.procs.append(subprocess.Popen(
                [sys.executable, __file__, "--cpu", str(c), "--priority", str(self.priority),
                 "--out", str(self.paths[c])]))
        time.sleep(0.3)   # started and on their CPUs before the run begins
        return self

    def __exit__(self, *exc):
        for p in self.procs:
            p.send_signal(signal.SIGTERM)
        for p in self.procs:
            p.wait(timeout=30)
        for c, path in self.paths.items():
            if path.exists():
                with np.load(path) as d:
                    self.records[c] = (d["held"], int(d["wakes"]))
                    self.setup[c] = str(d["setup"])
        return False

    def summary(self) -> str:
        """Per CPU: wake-ups held off >= 0.5 ms and >= 2 ms, and the longest."""
        parts = []
        for c, (rows, wakes) in sorted(self.records.items()):
            late = rows[:, 1] if len(rows) else np.zeros(0)
            parts.append(f"cpu{c} ({self.setup.get(c, '')}): {wakes} wake-ups, held >= 0.5 ms "
                         f"{int((late >= 5e-4).sum())}, >= 2 ms {int((late >= 2e-3).sum())}, "
                         f"longest {1e3 * late.max() if len(late) else 0.0:.3f} ms")
        return "stall witness: " + "; ".join(parts)


def explain_with(trace: dict, records: dict) -> dict:
    """The late ticks of a tick trace lined up with the witnesses' records: how many were
    late while a witness was held off for at least ``SHARE`` of their lateness (the machine's
    stall), the worst of those, and the worst lateness of the others."""
    end = trace.get("end")
    at = trace.get("ended_at")
    if end is None or at is None:
        return {}
    late = np.flatnonzero(np.nan_to_num(end, nan=-1.0) > 0)
    held = [rows for rows, _ in records.values() if len(rows)]
    held = np.concatenate(held) if held else np.zeros((0, 2))
    h_end, h_start = held[:, 0], held[:, 0] - held[:, 1]
    stalled, other = [], []
    for k in late.tolist():
        lateness = float(end[k]) * 1e-6
        t1 = float(at[k])
        # from the tick's slot start (realtime) or the clock message's arrival (robot-clocked)
        # to its end
        t0 = t1 - 1e-6 * (float(trace["total"][k]) + max(float(trace["start"][k]), 0.0))
        overlap = np.clip(np.minimum(h_end, t1) - np.maximum(h_start, t0), 0.0, None)
        (stalled if overlap.size and overlap.max() >= SHARE * lateness else other).append(
            lateness)
    return {"late": len(late), "stalled": len(stalled),
            "worst_stalled_ms": 1e3 * max(stalled, default=0.0),
            "worst_other_ms": 1e3 * max(other, default=0.0)}


if __name__ == "__main__":
    sys.exit(_main())
