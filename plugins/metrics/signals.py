"""Motion-quality measures on sampled signals (numpy/scipy), independent of logs and robots.

Every function takes plain arrays sampled at ``fs`` [Hz] (rows = samples) and returns plain
floats, so each can be checked on a synthetic signal with a known answer
(``tests/test_metrics.py``). The run-level assembly is :mod:`.compute`.

Conventions: angles in rad, positions in m, times in s; a lag ``tau > 0`` means the second
signal follows the first ``tau`` later (``y(t) ~ x(t - tau)``).
"""
from __future__ import annotations

import math

import numpy as np
from scipy import signal as _sig
from scipy.integrate import trapezoid as _trapezoid

#: Default low-pass cutoff before differentiating for jerk [Hz]: joint states carry sensor
#: noise, and a third derivative of unfiltered noise measures the sensor, not the motion.
JERK_CUTOFF_HZ = 10.0


def lowpass(x, fs: float, cutoff_hz: float | None = JERK_CUTOFF_HZ, order: int = 4) -> np.ndarray:
    """Zero-phase Butterworth low-pass of ``x`` along axis 0 (no filtering when ``cutoff_hz``
    is None or at/above 0.45 ``fs``, or the signal is too short to pad)."""
    x = np.asarray(x, dtype=float)
    if cutoff_hz is None or cutoff_hz >= 0.45 * fs:
        return x
    sos = _sig.butter(order, cutoff_hz, fs=fs, output="sos")
    # Odd padding extends a signal that starts or ends at rest smoothly (odd derivatives stay
    # continuous), so a motion from rest to rest is not given a false jerk at its ends.
    padlen = min(3 * (2 * len(sos) + 1) * 10, len(x) - 1)
    if padlen < 3 * (2 * len(sos) + 1):
        return x
    return _sig.sosfiltfilt(sos, x, axis=0, padtype="odd", padlen=padlen)


def derivative(x, fs: float, n: int = 1) -> np.ndarray:
    """The ``n``-th time derivative of ``x`` along axis 0 (central differences)."""
    d = np.asarray(x, dtype=float)
    for _ in range(n):
        d = np.gradient(d, 1.0 / fs, axis=0)
    return d


# ---------------------------------------------------------------------- amplitude
def amplitude_stats(e) -> dict[str, float]:
    """Variance [unit^2], RMS (offset included) and peak-to-peak [unit] of a 1-D signal."""
    e = np.asarray(e, dtype=float)
    return {"variance": float(np.var(e)), "rms": float(np.sqrt(np.mean(e ** 2))),
            "p2p": float(np.ptp(e))}


def extent(x) -> float:
    """How far a path reaches: peak-to-peak of a 1-D signal, the largest distance between two
    of its points for a (N, d) path (on at most 600 points: the path is smooth)."""
    x = np.asarray(x, dtype=float)
    if x.ndim == 1:
        return float(np.ptp(x))
    p = x[:: max(1, len(x) // 600)]
    d = p[:, None, :] - p[None, :, :]
    return float(np.sqrt((d ** 2).sum(-1).max()))


# ---------------------------------------------------------------------- smoothness
def jerk(x, fs: float, cutoff_hz: float | None = JERK_CUTOFF_HZ) -> np.ndarray:
    """Third derivative of ``x`` after the zero-phase low-pass."""
    return derivative(lowpass(x, fs, cutoff_hz), fs, 3)


def mean_squared_jerk(x, fs: float, cutoff_hz: float | None = JERK_CUTOFF_HZ) -> float:
    """Mean over time of the squared jerk [unit^2/s^6] (summed over components of a path)."""
    j = jerk(x, fs, cutoff_hz)
    return float(np.mean(j ** 2 if j.ndim == 1 else (j ** 2).sum(axis=1)))


def dimensionless_jerk(x, fs: float, cutoff_hz: float | None = JERK_CUTOFF_HZ) -> float | None:
    """Dimensionless (normalised) jerk ``T^5 / A^2 * integral |d3x/dt3|^2 dt`` over the whole
    signal, with ``T`` its duration and ``A`` its extent (:func:`extent`): the amplitude
    normalisation of Hogan & Sternad (2009), "Sensitivity of smoothness measures to movement
    duration, amplitude, and arrests", J. Motor Behavior 41(6). Independent of duration and
    amplitude; a minimum-jerk point-to-point movement scores 720, and the score grows with every
    extra acceleration/deceleration (oscillation, arrest). None when the signal does not move."""
    x = np.asarray(x, dtype=float)
    a = extent(x)
    if not a > 1e-12 or len(x) < 8:
        return None
    j = jerk(x, fs, cutoff_hz)
    j2 = j ** 2 if j.ndim == 1 else (j ** 2).sum(axis=1)
    T = (len(x) - 1) / fs
    return float(T ** 5 / a ** 2 * _trapezoid(j2, dx=1.0 / fs))


# ---------------------------------------------------------------------- timing
def xcorr(x, y) -> tuple[np.ndarray, np.ndarray]:
    """``(lags, r)``: for every lag ``k`` [samples] the Pearson correlation of ``y[n + k]`` with
    ``x[n]`` over the samples where both exist (means removed once, globally). Normalising per
    lag by the overlap's own energies, rather than the whole signals', keeps the peak of a
    delayed copy exactly at its delay: the whole-signal normalisation favours shorter lags of a
    smooth signal, whose overlap is longer. ``x`` and ``y`` have the same length."""
    x = np.asarray(x, dtype=float) - np.mean(x)
    y = np.asarray(y, dtype=float) - np.mean(y)
    n = len(x)
    c = _sig.correlate(y, x, mode="full", method="fft")
    lags = _sig.correlation_lags(n, n, mode="full")
    cx = np.concatenate([[0.0], np.cumsum(x * x)])
    cy = np.concatenate([[0.0], np.cumsum(y * y)])
    k = np.abs(lags)
    pos = lags >= 0
    ey = np.where(pos, cy[n] - cy[k], cy[n - k])
    ex = np.where(pos, cx[n - k], cx[n] - cx[k])
    den = np.sqrt(ey * ex)
    with np.errstate(invalid="ignore", divide="ignore"):
        r = np.where(den > 0, c / np.where(den > 0, den, 1.0), 0.0)
    return lags, np.clip(r, -1.0, 1.0)


def best_lag(x, y, fs: float, max_lag_s: float, min_lag_s: float | None = None,
             absolute: bool = True) -> tuple[float, float]:
    """``(tau, r)``: the lag ``tau`` [s] in ``[min_lag_s, max_lag_s]`` (default
    ``[-max_lag_s, max_lag_s]``) at which ``y(t)`` best matches ``x(t - tau)``, and the
    correlation ``r`` there (:func:`xcorr`; ``r = 1`` for a pure delay, ``-1`` for an inverted
    copy). With ``absolute`` the peak of ``|r|`` is taken, so an anti-phase follower is found
    with ``r < 0``; else the peak of ``r``. Sub-sample lags are interpolated (parabola through
    the peak). ``(nan, 0)`` when either signal is constant."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if not (np.ptp(x) > 0 and np.ptp(y) > 0):
        return math.nan, 0.0
    lags, c = xcorr(x, y)
    lo = -max_lag_s if min_lag_s is None else min_lag_s
    sel = np.flatnonzero((lags >= round(lo * fs)) & (lags <= round(max_lag_s * fs)))
    v = np.abs(c[sel]) if absolute else c[sel]
    k = int(np.argmax(v))
    i = sel[k]
    frac = 0.0
    if 0 < k < len(sel) - 1:  # parabolic refinement on the peak (of |r| or r)
        a, b, d = v[k - 1], v[k], v[k + 1]
        den2 = a - 2 * b + d
        if den2 < 0:
            frac = float(np.clip(0.5 * (a - d) / den2, -0.5, 0.5))
    return float((lags[i] + frac) / fs), float(c[i])


def measured_lag(x, y, fs: float, max_lag_s: float) -> tuple:
    """:func:`best_lag` within ``+-max_lag_s``, or ``(None, None)`` when the best match is at
    an end of that range: the lag lies beyond the search (or there is none), and the edge is
    not a measured figure."""
    lag, r = best_lag(x, y, fs, max_lag_s)
    if lag is None or abs(lag) >= max_lag_s - 0.5 / fs:
        return None, None
    return lag, r


def transport_delay(primary, measured, fs: float, max_lag_s: float = 0.25) -> float:
    """The delay [s] (>= 0) between a commanded (primary) motion and the measured one: the lag
    maximising the summed correlation (:func:`xcorr`) of their velocities over the columns where
    the primary moves (velocities, so that offsets and slow drift do not flatten the peak).
    0 when the primary does not move."""
    p = np.asarray(primary, dtype=float).reshape(len(primary), -1)
    m = np.asarray(measured, dtype=float).reshape(len(measured), -1)
    span = np.ptp(p, axis=0)
    cols = np.flatnonzero(span > max(1e-9, 0.01 * span.max(initial=0.0)))
    if not len(cols):
        return 0.0
    total = None
    for c in cols:
        lags, r = xcorr(derivative(lowpass(p[:, c], fs), fs), derivative(lowpass(m[:, c], fs), fs))
        total = r if total is None else total + r
    sel = np.flatnonzero((lags >= 0) & (lags <= round(max_lag_s * fs)))
    return float(lags[sel[int(np.argmax(total[sel]))]] / fs)


def shift(x, fs: float, tau: float) -> np.ndarray:
    """``x(t - tau)`` on the same samples (linear interpolation, held at the first value)."""
    x = np.asarray(x, dtype=float)
    if tau == 0:
        return x.copy()
    t = np.arange(len(x)) / fs
    if x.ndim == 1:
        return np.interp(t - tau, t, x)
    return np.stack([np.interp(t - tau, t, x[:, i]) for i in range(x.shape[1])], axis=1)


def coherence(x, y, fs: float, band: tuple[float, float] = (0.2, 10.0)) -> float | None:
    """Magnitude-squared coherence of ``x`` and ``y`` (Welch, Hann, segments of a quarter of the
    signal), averaged over ``band`` [Hz] with weights ``sqrt(Pxx Pyy)`` so the frequencies where
    the two actually move count: 1 when ``y`` is a linear time-invariant response to ``x``
    (a delay, a filter), near 0 for independent motion. None for too short or constant input."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    nper = len(x) // 4
    if nper < 32 or not (np.ptp(x) > 0 and np.ptp(y) > 0):
        return None
    f, C = _sig.coherence(x, y, fs=fs, nperseg=nper, detrend="constant")
    _, pxx = _sig.welch(x, fs=fs, nperseg=nper, detrend="constant")
    _, pyy = _sig.welch(y, fs=fs, nperseg=nper, detrend="constant")
    sel = (f >= band[0]) & (f <= band[1])
    w = np.sqrt(pxx[sel] * pyy[sel])
    if not w.sum() > 0:
        return None
    return float((C[sel] * w).sum() / w.sum())


# ---------------------------------------------------------------------- spectrum, ride
def band_shares(x, fs: float, low_hz: float = 0.5, high_hz: float = 10.0) -> tuple[float, float] | None:
    """``(below, above)``: the share of the signal's power (mean removed; periodogram, Hann
    window) below ``low_hz`` (slow ride, drift) and above ``high_hz`` (chatter).
    None for a constant signal."""
    x = np.asarray(x, dtype=float)
    if not np.ptp(x) > 0 or len(x) < 8:
        return None
    f, p = _sig.periodogram(x - x.mean(), fs=fs, window="hann", detrend=False)
    tot = p.sum()
    if not tot > 0:
        return None
    return float(p[f < low_hz].sum() / tot), float(p[f > high_hz].sum() / tot)


def dynamic_share(child, parent) -> float | None:
    """``1 - R^2`` of the static (instantaneous, affine) fit ``child ~ a + b * parent``: the part
    of the child's motion that is not a quasi-static ride on the parent's angle. 0 for a pure
    static ride, near 1 for motion of its own (a swing that lags, rings or is independent).
    None when the child does not move."""
    c = np.asarray(child, dtype=float)
    p = np.asarray(parent, dtype=float)
    ss = float(((c - c.mean()) ** 2).sum())
    if not ss > 1e-18:
        return None
    A = np.stack([np.ones_like(p), p], axis=1)
    coef, *_ = np.linalg.lstsq(A, c, rcond=None)
    res = float(((c - A @ coef) ** 2).sum())
    return float(min(1.0, max(0.0, res / ss)))


# ---------------------------------------------------------------------- follow-through
def motion_stop(speed, fs: float, frac: float = 0.02, min_after_s: float = 0.2) -> float | None:
    """The time [s] after which ``speed`` (>= 0, e.g. the largest joint speed of the primary
    motion) stays below ``frac`` of its peak: when the primary motion stops. None when it never
    moves or stops less than ``min_after_s`` before the end (no follow-through to measure)."""
    s = np.asarray(speed, dtype=float)
    peak = float(np.max(s, initial=0.0))
    if not peak > 0:
        return None
    above = np.flatnonzero(s > frac * peak)
    i = int(above[-1]) + 1
    if (len(s) - 1 - i) / fs < min_after_s:
        return None
    return i / fs


def follow_through(e, fs: float, settle_frac: float = 0.1) -> dict[str, float | bool | None] | None:
    """Follow-through of a joint's secondary motion ``e`` sampled from the moment the primary
    stops to the end of the run. With ``e_f`` the rest value (mean of the last quarter) and
    ``d = e - e_f``, ``A`` the largest ``|d|`` (the follow-through swing):

    The rest value is only as good as the window is long: while the joint still rings at the
    end of the log, ``e_f`` (and with it the overshoot) is biased by the unfinished swing.

    - ``decay_time`` [s]: from the stop to the last sample with ``|d| >= settle_frac * |A|``
      (``ln(1/settle_frac) / sigma`` within half a period for a damped oscillation
      ``e^(-sigma t)``); ``settled`` is False when that is in the last tenth of the window (the
      motion has not settled before the log ends);
    - ``overshoot``: the largest swing past the rest value on the other side after ``A``, over
      ``|A|`` (``exp(-pi zeta / sqrt(1 - zeta^2))`` for a free damped oscillator of damping
      ratio ``zeta``);
    - ``residual_rms`` [unit]: RMS of ``d`` over the window, ``residual_hz`` its dominant
      frequency (from its zero crossings while it is above the settle level: exactly the
      damped frequency of a free oscillation), ``ring_ratio`` the RMS of the second half over that of the first (about 1 for
      an undamped ring, well below 1 for a decaying follow-through).

    None when the window is too short (< 16 samples)."""
    e = np.asarray(e, dtype=float)
    n = len(e)
    if n < 16:
        return None
    d = e - e[-max(1, n // 4):].mean()
    k = int(np.argmax(np.abs(d)))
    a = float(d[k])
    if not abs(a) > 0:
        return {"decay_time": 0.0, "settled": True, "overshoot": 0.0, "residual_rms": 0.0,
                "residual_hz": None, "ring_ratio": None, "window": (n - 1) / fs}
    over = float(max(0.0, np.max(-math.copysign(1.0, a) * d[k:])) / abs(a))
    big = np.flatnonzero(np.abs(d) >= settle_frac * abs(a))
    last = int(big[-1])
    settled = last < 0.9 * (n - 1)
    h = n // 2
    r1 = float(np.sqrt(np.mean(d[:h] ** 2)))
    r2 = float(np.sqrt(np.mean(d[h:] ** 2)))
    hz = _dominant_hz(d, fs, last)
    return {"decay_time": last / fs, "settled": bool(settled), "overshoot": over,
            "residual_rms": float(np.sqrt(np.mean(d ** 2))), "residual_hz": hz,
            "ring_ratio": r2 / r1 if r1 > 0 else None, "window": (n - 1) / fs}


def _dominant_hz(d, fs: float, last: int) -> float | None:
    """Frequency of an oscillation about 0 from its zero crossings up to sample ``last``
    (low-passed first so that sensor noise does not add crossings); the periodogram peak when
    it crosses fewer than 3 times."""
    x = lowpass(d, fs)[: last + 1]
    i = np.flatnonzero(np.signbit(x[:-1]) != np.signbit(x[1:]))
    if len(i) >= 3:
        tc = (i + x[i] / (x[i] - x[i + 1])) / fs   # interpolated crossing times
        return float((len(tc) - 1) / (2.0 * (tc[-1] - tc[0])))
    nfft = 1 << int(math.ceil(math.log2(8 * len(d))))  # zero padding: a finer grid
    f, p = _sig.periodogram(d, fs=fs, window="boxcar", nfft=nfft, detrend="constant")
    return float(f[1 + int(np.argmax(p[1:]))]) if len(p) > 1 else None


# ---------------------------------------------------------------------- correspondence
def correspondence(pairs) -> float | None:
    """Spatiotemporal-correspondence score of a chain from its parent/child pairs
    ``[(r, weight), ...]``: the weighted mean of ``|r|``, the peak normalised cross-correlation
    of each child's motion with its parent's at the best lag (:func:`best_lag`), weighted by the
    child's motion (RMS). 1 when every child's motion is a scaled, time-shifted copy of its
    parent's (the trajectories of coupled joints correspond in space and time), about 0 when the
    joints move independently. See :mod:`secact.plugins.metrics` for where this comes from."""
    rs = [(abs(r), w) for r, w in pairs if r is not None and w is not None and w > 0
          and math.isfinite(r)]
    if not rs:
        return None
    return float(sum(r * w for r, w in rs) / sum(w for _, w in rs))
