"""Timing statistics kept while a graph runs, at O(1) cost per tick and no allocation.

- :class:`DurationStats`: a histogram of durations (a node's tick time, a tick's lateness, a
  clock message's arrival jitter) with count, max and percentiles: 1-us bins to 20 ms, 2 % bins
  beyond.
- :class:`Lateness`: late ticks of a realtime loop: how many, the worst, how many episodes
  (runs of consecutive late ticks), the longest episode and the ticks skipped after overruns.
"""
from __future__ import annotations

import math

import numpy as np

_MIN_S = 1e-7
_STEP = math.log(1.02)
_BINS = int(math.log(100.0 / _MIN_S) / _STEP) + 2
_FINE_BINS = 20_000


#: Bins summed at once while looking for a percentile's bin (a realtime status message reads
#: two percentiles per node: bin by bin they cost ~30 us each).
_WALK_BLOCK = 64


def _first_reaching(bins: list, want: float, seen: int) -> tuple[int | None, int]:
    """``(i, count)``: the first non-empty bin ``i`` at which the running count (from
    ``seen``) reaches ``want``, and the count there; ``(None, count of all)`` if none does.
    Whole blocks are summed in C until the one the count reaches ``want`` in."""
    n = len(bins)
    for b in range(0, n, _WALK_BLOCK):
        block = bins[b:b + _WALK_BLOCK]
        total = sum(block)
        if total and seen + total >= want:
            for i, c in enumerate(block, b):
                seen += c
                if c and seen >= want:
                    return i, seen
        seen += total
    return None, seen


class DurationStats:
    """Count, max, mean and percentiles of durations in seconds.

    Durations up to 20 ms fall in 1-us bins (a percentile is read to 1 us); longer ones in
    2 % log bins up to 100 s. Adding one costs a multiply and a list increment."""

    __slots__ = ("fine", "coarse", "n", "max", "total")

    def __init__(self):
        self.fine = [0] * _FINE_BINS
        self.coarse = [0] * _BINS
        self.n = 0
        self.max = 0.0
        self.total = 0.0

    def add(self, seconds: float) -> None:
        """Record one duration."""
        self.n += 1
        self.total += seconds
        if seconds > self.max:
            self.max = seconds
        i = int(seconds * 1e6)
        if 0 <= i < _FINE_BINS:
            self.fine[i] += 1
        else:
            j = int(math.log(max(seconds, _MIN_S) / _MIN_S) / _STEP) + 1
            self.coarse[j if j < _BINS else _BINS - 1] += 1

    def add_many(self, durations) -> None:
        """Record a batch of durations: the same figures as :meth:`add` on each in turn, at a
        fraction of the cost per duration (the bins counted by numpy)."""
        if not len(durations):
            return
        total = self.total
        for seconds in durations:  # in turn, as add() sums: the same total to the last bit
            total += seconds
        self.total = total
        self.n += len(durations)
        top = max(durations)
        if top > self.max:
            self.max = top
        a = np.asarray(durations, dtype=float)
        i = (a * 1e6).astype(np.int64)  # truncated toward zero, as int() does
        fine = (i >= 0) & (i < _FINE_BINS)
        counts = np.bincount(i[fine])
        bins = self.fine
        for j in np.flatnonzero(counts).tolist():
            bins[j] += int(counts[j])
        if not fine.all():
            for seconds in a[~fine].tolist():
                j = int(math.log(max(seconds, _MIN_S) / _MIN_S) / _STEP) + 1
                self.coarse[j if j < _BINS else _BINS - 1] += 1

    def percentile(self, p: float) -> float:
        """The ``p``-th percentile (0..100), in seconds (upper edge of its bin, capped at max)."""
        if self.n == 0:
            return 0.0
        want = p / 100.0 * self.n
        i, seen = _first_reaching(self.fine, want, 0)
        if i is not None:
            return min((i + 1) * 1e-6, self.max)
        i, seen = _first_reaching(self.coarse, want, seen)
        if i is not None:
            return min(_MIN_S * math.exp(i * _STEP), self.max)
        return self.max

    @property
    def mean(self) -> float:
        """Mean duration in seconds."""
        return self.total / self.n if self.n else 0.0

    def summary_us(self) -> dict[str, float]:
        """``{p50, p99, max, mean}`` in microseconds (for summaries and status counters)."""
        return {"p50": self.percentile(50) * 1e6, "p99": self.percentile(99) * 1e6,
                "max": self.max * 1e6, "mean": self.mean * 1e6}


class Lateness:
    """Late ticks of a realtime loop, their worst lateness and their episodes."""

    __slots__ = ("late", "episodes", "longest", "run", "worst", "skipped", "stats")

    def __init__(self):
        self.late = 0
        self.episodes = 0
        self.longest = 0
        self.run = 0
        self.worst = 0.0
        self.skipped = 0
        #: Lateness of the late ticks only.
        self.stats = DurationStats()

    def on_time(self) -> None:
        """A tick that ended before its deadline."""
        self.run = 0

    def overran(self, seconds: float) -> None:
        """A tick that ended ``seconds`` after its deadline."""
        self.late += 1
        if self.run == 0:
            self.episodes += 1
        self.run += 1
        if self.run > self.longest:
            self.longest = self.run
        if seconds > self.worst:
            self.worst = seconds
        self.stats.add(seconds)


__all__ = ["DurationStats", "Lateness"]
