"""Whole-trajectory loading shared by the motion sources and by techniques that need the entire
primary motion before the run (eigenphysics).

:func:`load_motion` reads a keyframes YAML file, or a recorded trajectory (CSV or NPZ with named
columns at any frame rate), matches its joints to the robot by name, and samples it at the graph
rate with q, qd and qdd taken analytically from a C2 cubic spline (so qdd is continuous: inverse
dynamics of the motion has no torque steps).
"""
from __future__ import annotations

import csv
import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np
import yaml

from secact.errors import did_you_mean

_TIME_COLUMNS = ("time", "t", "time_s")


class MotionFileError(ValueError):
    """A motion file that cannot be used; the message names the file and the column/joint."""


@dataclass
class Trajectory:
    """A primary motion sampled at ``rate_hz``: ``q``, ``qd``, ``qdd`` are (T x n) in the order of
    ``names``; ``t`` (T,) starts at 0."""

    names: list
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    rate_hz: float
    source: str = ""

    def sample(self, k: int):
        """(q, qd, qdd) of tick ``k``; after the end the last pose is held at rest."""
        if k < len(self.t):
            return self.q[k], self.qd[k], self.qdd[k]
        z = np.zeros(len(self.names))
        return self.q[-1], z, z

    def digest(self) -> str:
        """SHA-256 of the names and the sampled arrays (for caches keyed by the trajectory)."""
        h = hashlib.sha256()
        h.update("\0".join(self.names).encode())
        for a in (self.q, self.qd, self.qdd):
            h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
        h.update(repr(self.rate_hz).encode())
        return h.hexdigest()


class CubicSpline1:
    """A C2 cubic spline through (x_i, y_i) for several columns of y at once.

    ``bc="clamped"``: zero first derivative at both ends (keyframes start and end at rest);
    ``bc="natural"``: zero second derivative at both ends (recorded data).
    """

    def __init__(self, x, y, bc: str = "clamped"):
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        if y.ndim == 1:
            y = y[:, None]
        n = len(x)
        if n < 2:
            raise ValueError("a spline needs at least two knots")
        h = np.diff(x)
        if np.any(h <= 0):
            raise ValueError("knot times must be strictly increasing")
        # Tridiagonal system for the second derivatives M_i (Thomas algorithm).
        a = np.zeros(n); b = np.zeros(n); c = np.zeros(n); d = np.zeros((n, y.shape[1]))
        dy = np.diff(y, axis=0) / h[:, None]
        for i in range(1, n - 1):
            a[i], b[i], c[i] = h[i - 1], 2 * (h[i - 1] + h[i]), h[i]
            d[i] = 6 * (dy[i] - dy[i - 1])
        if bc == "clamped":
            b[0], c[0], d[0] = 2 * h[0], h[0], 6 * dy[0]
            a[-1], b[-1], d[-1] = h[-1], 2 * h[-1], -6 * dy[-1]
        elif bc == "natural":
            b[0] = b[-1] = 1.0
        else:
            raise ValueError(f"unknown boundary condition {bc!r}")
        cp = np.zeros(n); dp = np.zeros_like(d)
        cp[0], dp[0] = c[0] / b[0], d[0] / b[0]
        for i in range(1, n):
            den = b[i] - a[i] * cp[i - 1]
            cp[i] = c[i] / den
            dp[i] = (d[i] - a[i] * dp[i - 1]) / den
        m = np.zeros_like(d)
        m[-1] = dp[-1]
        for i in range(n - 2, -1, -1):
            m[i] = dp[i] - cp[i] * m[i + 1]
        self.x, self.y, self.h, self.m = x, y, h, m

    def __call__(self, xs):
        """(value, first derivative, second derivative) at ``xs`` (clamped to the knot range)."""
        xs = np.clip(np.asarray(xs, dtype=float), self.x[0], self.x[-1])
        i = np.clip(np.searchsorted(self.x, xs, side="right") - 1, 0, len(self.x) - 2)
        h = self.h[i][:, None]
        A = (self.x[i + 1][:, None] - xs[:, None]) / h
        B = 1.0 - A
        y0, y1, m0, m1 = self.y[i], self.y[i + 1], self.m[i], self.m[i + 1]
        v = A * y0 + B * y1 + ((A ** 3 - A) * m0 + (B ** 3 - B) * m1) * h * h / 6
        dv = (y1 - y0) / h + (-(3 * A ** 2 - 1) * m0 + (3 * B ** 2 - 1) * m1) * h / 6
        ddv = A * m0 + B * m1
        return v, dv, ddv


def _read_keyframes(path: Path):
    """(names, times, values T x n, bc) from a keyframes YAML file."""
    data = yaml.safe_load(path.read_text())
    if not isinstance(data, dict) or "joints" not in data or "times" not in data:
        raise MotionFileError(f"{path}: a keyframes file needs 'joints', 'times' and 'frames'")
    names = [str(n) for n in data["joints"]]
    times = np.asarray(data["times"], dtype=float) * float(data.get("time_scale", 1.0))
    frames = data.get("frames")
    if frames is None:
        raise MotionFileError(f"{path}: missing 'frames' (one row of joint values per time)")
    unit = data.get("units", "rad")
    vals = np.asarray(frames, dtype=float)
    if vals.shape != (len(times), len(names)):
        raise MotionFileError(f"{path}: 'frames' must be {len(times)} rows x {len(names)} "
                              f"values (times x joints), got shape {vals.shape}")
    if unit == "deg":
        vals = np.radians(vals)
    elif unit != "rad":
        raise MotionFileError(f"{path}: units must be 'rad' or 'deg', got {unit!r}")
    return names, times, vals, "clamped"


def _read_recorded(path: Path, frame_rate: float | None):
    """(names, times, values, bc) from a CSV (header row) or NPZ (one array per column)."""
    if path.suffix.lower() == ".npz":
        z = np.load(path)
        cols = {k: np.asarray(z[k], dtype=float).reshape(-1) for k in z.files}
    else:
        with open(path, newline="") as f:
            rows = list(csv.reader(row for row in f if not row.lstrip().startswith("#")))
        if len(rows) < 3:
            raise MotionFileError(f"{path}: needs a header row of column names and >= 2 rows")
        header = [h.strip() for h in rows[0]]
        try:
            data = np.array([[float(v) for v in r] for r in rows[1:] if r], dtype=float)
        except ValueError as exc:
            raise MotionFileError(f"{path}: non-numeric value ({exc})") from None
        cols = {h: data[:, i] for i, h in enumerate(header)}
    tcol = next((c for c in _TIME_COLUMNS if c in cols), None)
    names = [c for c in cols if c not in _TIME_COLUMNS]
    if tcol is not None:
        times = cols[tcol]
    elif frame_rate:
        times = np.arange(len(cols[names[0]])) / float(frame_rate)
    else:
        raise MotionFileError(f"{path}: no time column ({', '.join(_TIME_COLUMNS)}) and no "
                              f"frame_rate given")
    times = times - times[0]
    vals = np.stack([cols[n] for n in names], axis=1)
    return names, times, vals, "natural"


def load_motion(path, rate_hz: float, robot_joints: Sequence[str] | None = None,
                missing: str = "error", frame_rate: float | None = None,
                time_scale: float = 1.0) -> Trajectory:
    """Load a motion file and sample it at ``rate_hz``.

    ``.yaml``/``.yml``: keyframes (``joints``, ``times``, ``frames`` rows, optional
    ``units: deg``), interpolated by a clamped C2 cubic spline. ``.csv``/``.npz``: recorded
    samples with a ``time`` column (or ``frame_rate``), resampled by a natural C2 cubic spline.
    With ``robot_joints``, the result is in robot order; a file joint the robot lacks is an error
    (with a did-you-mean); a robot joint the file lacks is an error when ``missing="error"``, held
    at 0 when ``missing="zero"``. ``time_scale`` stretches the motion in time (>1 = slower).
    """
    path = Path(path)
    if not path.exists():
        raise MotionFileError(f"motion file {path} does not exist")
    if path.suffix.lower() in (".yaml", ".yml"):
        names, times, vals, bc = _read_keyframes(path)
    elif path.suffix.lower() in (".csv", ".npz"):
        names, times, vals, bc = _read_recorded(path, frame_rate)
    else:
        raise MotionFileError(f"{path}: unknown motion file type (expected .yaml, .csv or .npz)")
    times = times * float(time_scale)
    if len(set(names)) != len(names):
        raise MotionFileError(f"{path}: duplicate joint names in {names}")
    if robot_joints is not None:
        robot_joints = list(robot_joints)
        for n in names:
            if n not in robot_joints:
                raise MotionFileError(f"{path}: joint/column '{n}' is not a joint of the robot"
                                      f"{did_you_mean(n, robot_joints)}")
        absent = [j for j in robot_joints if j not in names]
        if absent and missing == "error":
            raise MotionFileError(f"{path}: robot joint(s) {', '.join(absent)} missing from the "
                                  f"file (set missing: zero to hold them at 0)")
    spline = CubicSpline1(times, vals, bc=bc)
    n_ticks = int(round(times[-1] * rate_hz)) + 1
    ts = np.arange(n_ticks) / float(rate_hz)
    q, qd, qdd = spline(ts)
    if robot_joints is not None:
        idx = {n: i for i, n in enumerate(names)}
        full = [np.zeros((n_ticks, len(robot_joints))) for _ in range(3)]
        for j, name in enumerate(robot_joints):
            if name in idx:
                for f, src in zip(full, (q, qd, qdd)):
                    f[:, j] = src[:, idx[name]]
        q, qd, qdd = full
        names = robot_joints
    return Trajectory(list(names), ts, q, qd, qdd, float(rate_hz), str(path))


MOTION_PARAMS = {
    "missing": {"enum": ["error", "zero"], "default": "error",
                "description": "robot joints absent from the file: error, or hold at 0"},
    "frame_rate": {"type": "number", "exclusiveMinimum": 0,
                   "description": "frame rate of a recorded file without a time column [Hz]"},
    "time_scale": {"type": "number", "exclusiveMinimum": 0, "default": 1.0,
                   "description": "stretch the motion in time (> 1 slower)"},
}


def load_for_node(node, path_key: str = "path") -> Trajectory:
    """:func:`load_motion` with a node's params (path relative to the graph file) and robot."""
    p = node.params
    joints = node.ctx.robot.joint_names if node.ctx._robot_loader is not None else None
    return load_motion(node.ctx.resolve(p[path_key]), node.ctx.rate_hz, joints,
                       missing=p.get("missing", "error"), frame_rate=p.get("frame_rate"),
                       time_scale=p.get("time_scale", 1.0))
