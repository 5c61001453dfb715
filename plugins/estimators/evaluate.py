"""Estimation figures against the emulator's ground truth (``SIMON_PUSH_TRUTH``), shared by
``bench/push_estimation.py`` and the tests so both judge an estimator the same way.

Per scripted push (the ground truth's contiguous non-zero stretches):

- ``corr``: Pearson correlation of the estimated and the true generalized force over the push
  and ``tail_s`` after it, all joints stacked;
- ``peak_err``: |max |tau_hat| - max |tau|| / max |tau| (generalized force, Euclidean norm);
- ``force_err``: the same for the located force's magnitude (|F_hat| at the true peak);
- ``link`` / ``link_ok``: the link the estimator names most often during the push;
- ``onset_ms``: from the push's first non-zero tick to the estimator's first tick in contact
  (confidence > 0), ``None`` if never; ``false_ticks``: ticks in contact outside every push
  window (+ ``tail_s``).
"""
from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from secact.msgs import external_force_t


@dataclass
class ForceTrack:
    """An external_force_t channel as arrays: ``tick``, ``tau`` (T x n), ``force`` (T,) the
    summed wrench magnitudes, ``link`` (T,) the first wrench's link ('' without), ``conf``."""

    tick: np.ndarray
    tau: np.ndarray
    force: np.ndarray
    link: list
    conf: np.ndarray


def read_tracks(path: str | Path, channels, prefix: str = "") -> dict:
    """``{channel: ForceTrack}`` of external_force_t channels in an LCM log."""
    import lcm
    rows = {c: [] for c in channels}
    for ev in lcm.EventLog(str(path), "r"):
        ch = ev.channel[len(prefix):] if ev.channel.startswith(prefix) else None
        if ch in rows:
            m = external_force_t.decode(ev.data)
            rows[ch].append((m.tick, list(m.tau_ext),
                             sum(float(np.linalg.norm(w.force)) for w in m.wrenches),
                             m.wrenches[0].link if m.n_wrenches else "", m.confidence))
    out = {}
    for c, r in rows.items():
        if not r:
            raise ValueError(f"{path}: no messages on {prefix + c}")
        r.sort(key=lambda x: x[0])
        out[c] = ForceTrack(np.array([x[0] for x in r]), np.array([x[1] for x in r]),
                            np.array([x[2] for x in r]), [x[3] for x in r],
                            np.array([x[4] for x in r]))
    return out


@dataclass
class PushFigures:
    """Figures of one estimator on one push (see the module doc)."""

    push: int
    true_link: str
    corr: float
    peak_err: float
    force_err: float
    link: str
    onset_ms: float | None
    false_ticks: int

    @property
    def link_ok(self) -> bool:
        """The named link is the pushed one."""
        return self.link == self.true_link

    def passes(self, corr=0.9, peak=0.15, onset_ms=20.0) -> bool:
        """The issue's targets: corr >= 0.9, peak error <= 15 %, right link, onset <= 20 ms."""
        return (self.corr >= corr and self.peak_err <= peak and self.link_ok
                and self.onset_ms is not None and 0 <= self.onset_ms <= onset_ms)


def push_windows(truth: ForceTrack):
    """(first tick, last tick, link) of each contiguous push in the ground truth."""
    on = truth.force > 0
    out, i = [], 0
    while i < len(on):
        if on[i]:
            j = i
            while j + 1 < len(on) and on[j + 1]:
                j += 1
            out.append((int(truth.tick[i]), int(truth.tick[j]), truth.link[i]))
            i = j + 1
        else:
            i += 1
    return out


def figures(truth: ForceTrack, est: ForceTrack, rate_hz: float = 1000.0,
            tail_s: float = 0.1) -> list[PushFigures]:
    """:class:`PushFigures` of ``est`` for every push in ``truth``."""
    tail = int(round(tail_s * rate_hz))
    ti = {int(t): i for i, t in enumerate(truth.tick)}
    ei = {int(t): i for i, t in enumerate(est.tick)}
    wins = push_windows(truth)
    inside = np.zeros(len(est.tick), dtype=bool)
    for a, b, _ in wins:
        inside |= (est.tick >= a) & (est.tick <= b + tail)
    false_ticks = int(np.sum((est.conf > 0) & ~inside))
    out = []
    for n, (a, b, link) in enumerate(wins):
        ticks = [t for t in range(a, b + tail + 1) if t in ti and t in ei]
        T = truth.tau[[ti[t] for t in ticks]]
        E = est.tau[[ei[t] for t in ticks]]
        corr = float(np.corrcoef(T.ravel(), E.ravel())[0, 1])
        tn, en = np.linalg.norm(T, axis=1), np.linalg.norm(E, axis=1)
        peak_err = float(abs(en.max() - tn.max()) / tn.max())
        # the located force at the true peak (the estimate lags by a few ticks: best within 10)
        kp = int(np.argmax(tn))
        win = [ei[t] for t in ticks[kp:kp + 10]]
        fmag = est.force[win] if win else np.array([0.0])
        tpeak = truth.force[ti[ticks[kp]]]
        force_err = float(np.min(np.abs(fmag - tpeak)) / tpeak)
        links = Counter(est.link[ei[t]] for t in ticks if est.link[ei[t]])
        named = links.most_common(1)[0][0] if links else ""
        onset = next((t for t in range(a - tail, b + tail + 1)
                      if t in ei and est.conf[ei[t]] > 0), None)
        onset_ms = None if onset is None else 1e3 * (onset - a) / rate_hz
        out.append(PushFigures(n, link, corr, peak_err, force_err, named, onset_ms,
                               false_ticks))
    return out


def table(results: dict) -> str:
    """``{estimator: [PushFigures]}`` as a text table, one row per push and estimator."""
    head = (f"{'push':<20} {'estimator':<22} {'corr':>6} {'|tau| peak err':>14} "
            f"{'|F| err':>8} {'link (named)':<22} {'onset':>8} {'false':>6}  ok")
    lines = [head, "-" * len(head)]
    names = list(results)
    for i in range(len(results[names[0]])):
        for est in names:
            f = results[est][i]
            onset = "never" if f.onset_ms is None else f"{f.onset_ms:.0f} ms"
            lines.append(f"{f.push}: {f.true_link:<17} {est:<22} {f.corr:6.3f} "
                         f"{100 * f.peak_err:13.1f}% {100 * f.force_err:7.1f}% "
                         f"{f.link + (' ok' if f.link_ok else ' WRONG'):<22} {onset:>8} "
                         f"{f.false_ticks:6d}  {'yes' if f.passes() else 'NO'}")
    return "\n".join(lines)


__all__ = ["ForceTrack", "PushFigures", "figures", "push_windows", "read_tracks", "table"]
