"""Whole-trajectory loading shared by the motion sources and by techniques that need the entire
primary motion before the run (eigenphysics).

:func:`load_motion` reads a keyframes YAML file, or a recorded trajectory (CSV or NPZ with named
columns at any frame rate, or a matrix layout with a names array, see :mod:`.recorded`; or a ROS 2
bag, see :mod:`.rosbag`), matches its joints to the robot by name (or a name map), and samples
it at the graph rate with q, qd and qdd taken analytically from a scipy C2 cubic spline (so qdd
is continuous: inverse dynamics of the motion has no torque steps).
"""
from __future__ import annotations

import hashlib
import logging
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from secact.errors import ConfigError, did_you_mean
from secact.yamlsrc import load_yaml, not_a_name, read_text

from .recorded import MAX_SPAN_S, MotionFileError, read_recorded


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
    #: what loading it noted (joints dropped or held, overshoots the driver clamps ...)
    notes: list = field(default_factory=list)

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


#: Keyframe files already parsed in this process: (path, inode, size, mtime) -> what
#: :func:`_read_keyframes` returned. ``secact run`` reads a graph's motion three times (the
#: validation, the source, a technique needing the whole motion); parsing is most of a load.
_KEYFRAMES: dict = {}
_KEYFRAMES_MAX = 16


def _read_keyframes(path: Path):
    """(names, times, values T x n in the file's units, bc, the line of each frame, the units)
    from a keyframes YAML file (parsed once per file version and process; the arrays returned
    are the caller's own copies)."""
    st = path.stat()
    key = (str(path.resolve()), st.st_ino, st.st_size, st.st_mtime_ns)
    hit = _KEYFRAMES.get(key)
    if hit is None:
        hit = _parse_keyframes(path)
        if len(_KEYFRAMES) >= _KEYFRAMES_MAX:
            _KEYFRAMES.pop(next(iter(_KEYFRAMES)))
        _KEYFRAMES[key] = hit
    names, times, vals, bc, rows, unit = hit
    return list(names), times.copy(), vals.copy(), bc, list(rows), unit


#: The keys of a keyframes file (``description`` for the reader, not read).
KEYFRAME_KEYS = ("joints", "times", "frames", "units", "time_scale", "description")


def _parse_keyframes(path: Path):
    """:func:`_read_keyframes` without the cache; a malformed file is refused naming its line
    and key (``frames[3]: 1 value for 2 joints``)."""
    try:  # the project's loader: size limits, YAML 1.2 floats, the line of a syntax error
        data, lines = load_yaml(path, read_text(path, "motion file"))
    except ConfigError as exc:
        raise MotionFileError(str(exc)) from None

    def bad(key_path, message):
        line = lines.line(key_path)
        where = f"{path}:{line}" if line else str(path)
        key = ".".join(str(k) if isinstance(k, str) else f"[{k}]" for k in key_path)
        return MotionFileError(f"{where}: {key.replace('.[', '[')}: {message}" if key
                               else f"{where}: {message}")

    if not isinstance(data, dict) or "joints" not in data or "times" not in data:
        raise bad((), "a keyframes file needs 'joints', 'times' and 'frames'")
    for key in data:  # a misspelt key ('unit: deg') would be ignored, and the file misread
        if key not in KEYFRAME_KEYS:
            raise bad((key,), f"unknown key of a keyframes file"
                              f"{did_you_mean(str(key), KEYFRAME_KEYS)}")
    joints, times_in = data["joints"], data["times"]
    if not isinstance(joints, list) or not joints:
        raise bad(("joints",), "a list of joint names")
    for i, n in enumerate(joints):
        if not isinstance(n, str):  # `on` read as True would name a joint "True"
            raise bad(("joints", i), not_a_name(n, "joint name"))
    names = list(joints)
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise bad(("joints",), f"joint(s) named twice: {', '.join(dup)}")
    if not isinstance(times_in, list) or any(isinstance(v, bool) or not isinstance(v, (int, float))
                                             for v in times_in):
        raise bad(("times",), "a list of numbers (seconds)")
    scale = data.get("time_scale", 1.0)
    if isinstance(scale, bool) or not isinstance(scale, (int, float)) or not scale > 0:
        raise bad(("time_scale",), f"a positive number, got {scale!r}")
    for i, v in enumerate(times_in):
        if not math.isfinite(v):
            raise bad(("times", i), f"{v!r} is not a finite number (seconds)")
        if i == 0 and v < 0:
            raise bad(("times", 0), f"{v!r}: keyframe times start at 0 or later (a frame "
                      f"before 0 would never play)")
        if i and not v > times_in[i - 1]:
            raise bad(("times", i), f"{v!r} after {times_in[i - 1]!r}: keyframe times must "
                      f"increase strictly")
    times = np.asarray(times_in, dtype=float) * float(scale)
    if times[-1] > MAX_SPAN_S:
        raise bad(("times", len(times) - 1), f"the motion would last {times[-1]:.4g} s (at most "
                  f"{MAX_SPAN_S:g} s): keyframe times are seconds, not milliseconds")
    frames = data.get("frames")
    if frames is None:
        raise bad((), "missing 'frames' (one row of joint values per time)")
    if not isinstance(frames, list) or len(frames) != len(times):
        raise bad(("frames",), f"{len(times)} rows expected (one per time), got "
                  f"{len(frames) if isinstance(frames, list) else type(frames).__name__}")
    for i, row in enumerate(frames):
        if not isinstance(row, list) or len(row) != len(names):
            n = len(row) if isinstance(row, list) else "not a list of"
            raise bad(("frames", i), f"{n} value(s) for {len(names)} joint(s) "
                      f"({', '.join(names[:6])}{', ...' if len(names) > 6 else ''})")
        for j, v in enumerate(row):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise bad(("frames", i, j), f"{names[j]}: {v!r} is not a finite number")
    unit = data.get("units", "rad")
    vals = np.asarray(frames, dtype=float)
    if unit not in ("rad", "deg"):
        raise bad(("units",), f"must be 'rad' or 'deg', got {unit!r}")
    # (degrees become radians once the columns are the robot's: a prismatic joint's are m)
    return (names, times, vals, "clamped", [lines.line(("frames", i)) for i in range(len(frames))],
            unit)


def _quintic(t, T, a, b):
    """q, qd, qdd on [0, T] of the quintic per column from state ``a = (q, qd, qdd)`` at 0 to
    ``b`` at T (C2 junctions at both ends)."""
    q0, v0, a0 = a
    q1, v1, a1 = b
    # Coefficients of q(s) = sum c_k s^k, s in [0, T] (the standard boundary-value quintic).
    c0, c1, c2 = q0, v0, a0 / 2
    M = np.array([[T ** 3, T ** 4, T ** 5], [3 * T ** 2, 4 * T ** 3, 5 * T ** 4],
                  [6 * T, 12 * T ** 2, 20 * T ** 3]])
    rhs = np.stack([q1 - (c0 + c1 * T + c2 * T * T), v1 - (c1 + 2 * c2 * T), a1 - 2 * c2])
    c3, c4, c5 = np.linalg.solve(M, rhs)
    s = t[:, None]
    q = c0 + c1 * s + c2 * s ** 2 + c3 * s ** 3 + c4 * s ** 4 + c5 * s ** 5
    qd = c1 + 2 * c2 * s + 3 * c3 * s ** 2 + 4 * c4 * s ** 3 + 5 * c5 * s ** 4
    qdd = 2 * c2 + 6 * c3 * s + 12 * c4 * s ** 2 + 20 * c5 * s ** 3
    return q, qd, qdd


def _interpolant(times, vals, vel, bc):
    """A scipy piecewise polynomial through the samples: a C2 cubic spline (``bc`` clamped:
    at rest at both ends, for keyframes; natural, for recordings), or, when the file gives
    velocities, the cubic Hermite spline matching positions and velocities at every sample
    (C1; its acceleration is piecewise linear)."""
    from scipy.interpolate import CubicHermiteSpline, CubicSpline
    if vel is not None:
        return CubicHermiteSpline(times, vals, vel, axis=0)
    return CubicSpline(times, vals, axis=0, bc_type=bc)


def _check_mimic_columns(fnames, keep, times, vals, relations, units, prismatic,
                         notes) -> None:
    """Note each dropped mimic joint's column that is further from its relation (``q =
    multiplier x q_leader + offset``, the leader's column of the same file) than a recording's
    reading error (:data:`LIMIT_TOLERANCE`, :data:`LIMIT_TOLERANCE_M` prismatic): the robot
    moves the joint by the relation, not as the file has it."""
    col = {n: i for i, n in enumerate(fnames)}
    scale = math.pi / 180.0 if units == "deg" else 1.0
    for n, (leader, mult, offset) in relations.items():
        i, k = col.get(n), col.get(leader)
        if i is None or k is None or keep[i] or not keep[k]:
            continue
        # (``prismatic`` lists the independent joints: a mimic joint is judged by its leader's
        # kind, the same in every URDF that couples a gripper's fingers)
        prism = n in prismatic or leader in prismatic
        s = 1.0 if prism else scale
        off = vals[:, i] * s - (float(mult) * vals[:, k] * s + float(offset))
        j = int(np.argmax(np.abs(off)))
        tol = LIMIT_TOLERANCE_M if prism else LIMIT_TOLERANCE
        if abs(off[j]) > tol:
            unit = "m" if prism else "rad"
            notes.append(f"{n}'s column is up to {abs(off[j]):.3g} {unit} off its mimic relation "
                         f"({n} = {float(mult):g} x {leader} + {float(offset):g}; at t = "
                         f"{float(times[j]):g} s): the robot moves it by the relation, not as the "
                         f"file has it (columns paired wrongly by a names map? another "
                         f"multiplier in the recording's robot?)")


def _map_names(path, names, name_map, robot_joints, extra, followers=None, notes=None,
               renamed=None, held_fixed=None):
    """Apply the ``names`` map (file name -> robot name); return (names, keep mask). A mimic
    joint of the robot (``followers``: mimic joint -> the joint it follows) is dropped with a
    note: a recording of the robot's joint states has it, and the robot moves it itself. So is
    a joint the robot file holds fixed (``held_fixed``: name -> value); a joint it renamed
    (``renamed``: source name -> name now) is read by its new name, with a note (a recording
    names the joints as the URDF does)."""
    name_map = dict(name_map or {})
    unknown = [k for k in name_map if k not in names]
    if unknown:
        raise MotionFileError(f"{path}: names map entry '{unknown[0]}' is not a joint/column of "
                              f"the file{did_you_mean(unknown[0], names)}")
    names = [str(name_map.get(n, n)) for n in names]
    renamed, held_fixed = dict(renamed or {}), dict(held_fixed or {})
    if robot_joints is not None and renamed:
        for i, n in enumerate(names):
            new = renamed.get(n)
            if n in robot_joints or new is None or new not in robot_joints:
                continue
            if new in names:
                raise MotionFileError(
                    f"{path}: joint/column '{n}' and '{new}' are one joint: the robot file "
                    f"renames '{n}' to '{new}' (rename:); drop one (names: {{{n}: ...}} to "
                    f"another name and extra: drop)")
            names[i] = new
            if notes is not None:
                notes.append(f"read {n} as {new} (the robot file renames it: rename:)")
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})
        raise MotionFileError(f"{path}: duplicate joint names {dup}")
    keep = np.ones(len(names), dtype=bool)
    followers = dict(followers or {})
    # joints the robot moves itself, or not at all: their columns are dropped, said why
    moved_by_robot = {**{n: f"the robot file holds it fixed at {v:g} (fixed:)"
                         for n, v in held_fixed.items()},
                      **{n: f"a mimic joint of the robot (it follows {m})"
                         for n, m in followers.items()}}
    if robot_joints is not None:
        for i, n in enumerate(names):
            if n in moved_by_robot and n not in robot_joints:
                keep[i] = False
                if notes is not None:
                    notes.append(f"ignored {n}: {moved_by_robot[n]}")
                continue
            if n not in robot_joints:
                if extra == "drop":
                    keep[i] = False
                    continue
                raise MotionFileError(f"{path}: joint/column '{n}' is not a joint of the robot"
                                      f"{did_you_mean(n, robot_joints)} (map it with 'names: "
                                      f"{{{n}: ROBOT_JOINT}}', or extra: drop)")
    return names, keep


#: A motion file's sample further than this beyond its joint's range is refused (rad): no
#: servo can follow it, and the robot driver would hold the robot (a command far beyond a
#: limit) or clamp it for the whole stretch. Less than this (a recording on the robot itself
#: reads a little past its URDF limits) is noted; the driver clamps it into the range.
LIMIT_TOLERANCE = 0.05
#: The same for a prismatic joint (m).
LIMIT_TOLERANCE_M = 0.01


def pose_inside(value: float, lo: float, hi: float) -> float:
    """``value`` moved into ``[lo, hi]`` and off its ends by 15 % of the range (at most 0.1
    rad): a pose to suggest, which no limit margin of the driver or the design (10 % of the
    range, at most 5 deg) sits on or inside."""
    m = min(0.1, 0.15 * (hi - lo)) if math.isfinite(hi - lo) else 0.1
    return float(np.clip(value, lo + m, hi - m))


def check_limits(path, fnames, times, vals, rows, robot_joints, limits, rest, units: str,
                 keyframes: bool, notes: list, prismatic: Iterable[str] = ()) -> None:
    """Refuse a motion whose file samples (``vals``, T x len(``fnames``), file rows ``rows``)
    lie more than :data:`LIMIT_TOLERANCE` (:data:`LIMIT_TOLERANCE_M` for a ``prismatic`` joint)
    outside the joint ranges ``limits = (lower, upper)`` (per joint of ``robot_joints``), naming
    the file line, the joint, the time and the value, with a hint when the values fit the
    ranges as degrees; refuse a joint the file lacks whose rest value is outside its range.
    Smaller overshoots go to ``notes``."""
    lower, upper = (np.asarray(a, dtype=float).reshape(-1) for a in limits)
    index = {n: i for i, n in enumerate(robot_joints)}
    prismatic = set(prismatic)
    tol_of = {n: LIMIT_TOLERANCE_M if n in prismatic else LIMIT_TOLERANCE for n in robot_joints}

    def unit(name):
        return "m" if name in prismatic else "rad"

    def value(name, v):
        return (f"{v:.4g} m" if name in prismatic else
                f"{v:.4g} rad ({math.degrees(v):.4g} deg)")

    def span(name, lo, hi):
        return (f"[{lo:.4g}, {hi:.4g}] m" if name in prismatic else
                f"[{lo:.4g}, {hi:.4g}] rad ([{math.degrees(lo):.1f}, {math.degrees(hi):.1f}] deg)")

    rest = dict(rest or {})
    outside = []   # every rest value outside its joint's range, all named in one error
    for j, name in enumerate(robot_joints):
        r = float(rest.get(name, 0.0))
        if name in fnames and name not in rest:
            continue   # the file moves it; rest is only the ramps' pose, 0 unless given
        if not lower[j] - tol_of[name] <= r <= upper[j] + tol_of[name]:
            outside.append((j, name, r))
        elif not lower[j] <= r <= upper[j]:
            # within the tolerance, but every tick of the run: the driver clamps each one
            notes.append(f"robot joint {name} is held at its rest value {r:g} {unit(name)}, "
                         f"{min(abs(r - lower[j]), abs(r - upper[j])):.3g} {unit(name)} outside "
                         f"its range [{lower[j]:.4g}, {upper[j]:.4g}] (the driver clamps it on "
                         f"every tick): give it a rest value inside (rest: "
                         f"{{{name}: {pose_inside(0.0, lower[j], upper[j]):.4g}}})")
    if outside:
        j, name, r = outside[0]
        held = ("is not in the file and is held at its rest value" if name not in fnames
                else "has a rest value (the ramps' pose)")
        fix = dict(rest)
        fix.update({n: float(f"{pose_inside(0.0, lower[i], upper[i]):.4g}") for i, n, _ in outside})
        fix_text = "{" + ", ".join(f"{n}: {v:g}" for n, v in fix.items()) + "}"
        more = (f"; so are {', '.join(f'{n} ({v:g} {unit(n)}, range [{lower[i]:.4g}, {upper[i]:.4g}])' for i, n, v in outside[1:])}"
                if len(outside) > 1 else "")
        raise MotionFileError(
            f"{path}: robot joint {name} {held} {r:g} {unit(name)}, outside its range "
            f"[{lower[j]:.4g}, {upper[j]:.4g}] {unit(name)}{more}: give "
            f"{'them rest values' if len(outside) > 1 else 'it a rest value'} inside the range "
            f"(rest: {fix_text})"
            + (", or add them to the file" if any(n not in fnames for _, n, _ in outside)
               else ""))
    if not len(fnames):
        return
    cols = [index[n] for n in fnames]
    lo, hi = lower[cols], upper[cols]
    tol = np.array([tol_of[n] for n in fnames])
    with np.errstate(invalid="ignore"):   # (infinite limits: continuous joints)
        beyond = np.fmax(lo - vals, vals - hi)
    worst = np.nanmax(np.where(np.isfinite(beyond), beyond, -np.inf), axis=0)
    bad = np.flatnonzero(worst > tol)
    if not bad.size:
        over = [(fnames[c], worst[c]) for c in np.flatnonzero(worst > 1e-9)]
        if over:
            notes.append("beyond the joint range by less than "
                         f"{LIMIT_TOLERANCE:g} rad ({LIMIT_TOLERANCE_M:g} m prismatic; the driver "
                         "clamps it): " + ", ".join(f"{n} {w:.3g} {unit(n)}" for n, w in over))
        return
    c = int(bad[np.argmax(worst[bad] / tol[bad])])
    i = int(np.argmax(beyond[:, c]))
    line = rows[i] if rows is not None and i < len(rows) else None
    where = f"{path}:{line}" if line else str(path)
    outside = int((beyond[:, bad] > tol[bad]).any(axis=1).sum())
    others = [fnames[b] for b in bad if b != c]
    v = float(vals[i, c])
    name = fnames[c]
    message = (f"{where}: {name} = {value(name, v)} at t = "
               f"{times[i]:g} s ({'frames[%d]' % i if keyframes else 'sample %d' % i}) is "
               f"{worst[c]:.3g} {unit(name)} beyond its range {span(name, lo[c], hi[c])}; "
               f"{outside} of {len(times)} samples are outside a joint's range"
               + (f" (also {', '.join(others[:5])}{', ...' if len(others) > 5 else ''})"
                  if others else ""))
    # degrees read as radians: values past a full turn that fit the ranges once converted
    turn = np.array([n not in prismatic for n in fnames], dtype=bool)
    as_deg = np.where(turn, np.radians(vals), vals)
    with np.errstate(invalid="ignore"):
        fits_deg = (turn.any() and np.all(~(np.fmax(lo - as_deg, as_deg - hi) > tol))
                    and np.nanmax(np.abs(vals[:, turn])) > 2 * math.pi)
    if fits_deg and keyframes:
        message += "; the values fit the ranges as degrees: add units: deg to the file"
    elif fits_deg and units == "rad":
        message += ("; the values fit the ranges as degrees: a recorded motion holds radians "
                    "unless the source's params say units: deg")
    else:
        # millimetres read as metres (a controller's export, often with degrees for the rest):
        # the prismatic columns that fit once divided, alone or with the others as degrees
        slides = [k for k, n in enumerate(fnames) if n in prismatic
                  and np.nanmax(np.abs(vals[:, k])) > 1.0]
        if slides:
            scaled = vals.copy()
            scaled[:, slides] /= 1000.0
            with np.errstate(invalid="ignore"):
                both = np.where(turn, np.radians(scaled), scaled)
                fits_mm = np.all(~(np.fmax(lo - scaled, scaled - hi) > tol))
                fits_both = turn.any() and np.all(~(np.fmax(lo - both, both - hi) > tol))
            cols = ", ".join(fnames[k] for k in slides)
            if fits_mm or fits_both:
                message += (f"; the values fit the ranges with {cols} as millimetres"
                            + (" and the other joints as degrees" if not fits_mm else "")
                            + f": a prismatic joint is read in metres, so divide its column by "
                              f"1000 in the file"
                            + ("" if fits_mm else
                               " (and add units: deg)" if keyframes else
                               " (and give units: deg)"))
    raise MotionFileError(message)


def load_motion(path, rate_hz: float, robot_joints: Sequence[str] | None = None,
                missing: str = "error", frame_rate: float | None = None,
                time_scale: float = 1.0, names: dict | None = None, extra: str = "error",
                floating_base: bool | None = None, ramp_in_s: float = 0.0,
                ramp_out_s: float = 0.0, rest: dict | None = None,
                notes: list | None = None, topic: str | None = None, units: str = "rad",
                limits: tuple | None = None, followers: dict | None = None,
                prismatic: Iterable[str] = (), renamed: dict | None = None,
                held_fixed: dict | None = None,
                mimic_relations: dict | None = None) -> Trajectory:
    """Load a motion file and sample it at ``rate_hz``.

    ``.yaml``/``.yml``: keyframes (``joints``, ``times``, ``frames`` rows, optional
    ``units: deg``), interpolated by a clamped C2 cubic spline (scipy). ``.csv``/``.npz``:
    recorded samples in any layout :func:`~.recorded.read_recorded` reads, resampled by a
    natural C2 cubic spline, or by the cubic Hermite spline through the file's velocities when
    it has them. ``names`` maps file names to robot joints; ``extra="drop"`` ignores file joints
    the robot lacks (else an error with a did-you-mean). With ``robot_joints``, the result is in
    robot order; a robot joint the file lacks is an error when ``missing="error"``, held at its
    rest value when ``missing="zero"``. ``time_scale`` stretches the motion (>1 = slower).
    ``ramp_in_s``/``ramp_out_s`` add a C2 quintic from the ``rest`` pose (joint -> value;
    default 0) into the motion's first state and from its last state back to rest. ``notes``
    (a list) receives what was dropped or assumed. ``units="deg"``: a recorded file's positions
    and velocities are in degrees (a keyframes file says so itself). ``limits`` (lower, upper
    per robot joint, with ``robot_joints``): the file's samples and the rest of the joints it
    lacks are checked against the joint ranges (:func:`check_limits`). ``followers`` (mimic
    joint -> the joint it follows): the robot's mimic joints, dropped from the file with a note.
    ``prismatic``: the robot's prismatic joints, in metres whatever ``units`` says.
    ``renamed`` (source name -> name now) and ``held_fixed`` (name -> value): what the robot
    file's ``rename:`` and ``fixed:`` did; a file column under an old name is read by the new
    one, a fixed joint's column is dropped, each with a note. ``mimic_relations`` (mimic joint
    -> (joint it follows, multiplier, offset)): a dropped mimic column that disagrees with its
    relation is noted with the figure.
    """
    path = Path(path)
    notes = [] if notes is None else notes
    if not path.exists():
        raise MotionFileError(f"motion file {path} does not exist")
    vel = None
    rows = None   # the file line of each sample, where the format has lines
    suffix = path.suffix.lower()
    if units not in ("rad", "deg"):
        raise MotionFileError(f"{path}: units must be 'rad' or 'deg', got {units!r}")
    if suffix in (".yaml", ".yml"):
        if units != "rad":
            raise MotionFileError(f"{path}: a keyframes file gives its units itself (units: "
                                  f"deg in the file), not through the node's params")
        fnames, times, vals, bc, rows, units = _read_keyframes(path)
    elif suffix in (".csv", ".npz"):
        rec = read_recorded(path, frame_rate, floating_base)
        fnames, times, vals, vel, bc = rec.names, rec.t, rec.q, rec.qd, "natural"
        rows = rec.lines
        notes.extend(rec.notes)
    elif suffix in (".db3", ".mcap") or path.is_dir():
        from .rosbag import read_bag_motion
        rec = read_bag_motion(path, topic)
        fnames, times, vals, vel, bc = rec.names, rec.t, rec.q, rec.qd, "natural"
        notes.extend(rec.notes)
    else:
        raise MotionFileError(f"{path}: unknown motion file type (expected .yaml keyframes, "
                              f".csv, .npz, or a ROS 2 bag: .db3 / .mcap / bag folder)")
    times = np.asarray(times, dtype=float) * float(time_scale)
    if vel is not None:
        vel = vel / float(time_scale)
    if len(times) < 2:
        raise MotionFileError(f"{path}: needs >= 2 samples at strictly increasing times")
    wrong = np.flatnonzero(~np.isfinite(times))
    back = np.flatnonzero(~(np.diff(times) > 0))
    if wrong.size or back.size:
        i = int(wrong[0]) if wrong.size else int(back[0]) + 1
        where = f"{path}:{rows[i]}" if rows is not None and i < len(rows) else f"{path}"
        raise MotionFileError(
            f"{where}: sample {i}: time {times[i]:g} s "
            + ("is not finite" if wrong.size else f"after {times[i - 1]:g} s")
            + ": sample times must be finite and increase strictly")
    if times[-1] - min(times[0], 0.0) > MAX_SPAN_S:
        # (also what would not fit in memory at 1 kHz: a bag whose first stamp was 0 spanned
        # 1.7e9 s and asked for 1.24 TiB)
        raise MotionFileError(
            f"{path}: the samples span {times[-1] - min(times[0], 0.0):.4g} s (at most "
            f"{MAX_SPAN_S:g} s): times in ms, us or ns read as seconds, or a stamp of 0 among "
            f"wall-clock stamps (a recording's first message before its clock was set)")
    for arr, what in ((vals, "position"), (vel, "velocity")):
        if arr is not None and not np.all(np.isfinite(arr)):
            i, j = (int(x[0]) for x in np.nonzero(~np.isfinite(arr)))
            where = f"{path}:{rows[i]}" if rows is not None and i < len(rows) else f"{path}"
            raise MotionFileError(f"{where}: NaN or infinite {what} of {fnames[j]} in sample {i} "
                                  f"(t = {times[i]:g} s)")
    robot_joints = list(robot_joints) if robot_joints is not None else None
    followers = followers or {}
    fnames, keep = _map_names(path, list(fnames), names, robot_joints, extra, followers, notes,
                              renamed, held_fixed)
    if mimic_relations and notes is not None:
        _check_mimic_columns(fnames, keep, times, vals, mimic_relations, units, prismatic,
                             notes)
    if not keep.all():
        lacks = [n for n, k in zip(fnames, keep) if not k and n not in followers
                 and n not in (held_fixed or {})]
        if lacks:
            notes.append(f"ignored {len(lacks)} joint(s) the robot lacks: {', '.join(lacks)}")
        fnames = [n for n, k in zip(fnames, keep) if k]
        if robot_joints is not None and not fnames:
            # every column dropped: what is left is the robot held at rest (missing: zero),
            # which a robot would be driven to from wherever it stands, with exit 0
            shown = ", ".join(lacks[:8]) + (", ..." if len(lacks) > 8 else "")
            joints = ", ".join(robot_joints[:8]) + (", ..." if len(robot_joints) > 8 else "")
            raise MotionFileError(
                f"{path}: none of its joint columns ({shown}) is a joint of the robot "
                f"({joints}): the motion would hold every joint at rest; map them with "
                f"names: {{{lacks[0] if lacks else 'COLUMN'}: ROBOT_JOINT, ...}}")
        vals = vals[:, keep]
        vel = vel[:, keep] if vel is not None else None
    if units == "deg":   # every column but a prismatic joint's (metres whatever the units)
        turn = np.array([0.0 if n in prismatic else 1.0 for n in fnames], dtype=bool)
        vals = np.where(turn, np.radians(vals), vals)
        vel = np.where(turn, np.radians(vel), vel) if vel is not None else None
    if robot_joints is not None:
        absent = [j for j in robot_joints if j not in fnames]
        if absent and missing == "error":
            raise MotionFileError(f"{path}: robot joint(s) {', '.join(absent)} missing from the "
                                  f"file (set missing: zero to hold them at rest)")
        if limits is not None:
            check_limits(path, fnames, times, vals, rows, robot_joints, limits, rest, units,
                         suffix in (".yaml", ".yml"), notes, prismatic)
    spline = _interpolant(times, vals, vel, bc)
    n_ticks = int(round(times[-1] * rate_hz)) + 1
    ts = np.arange(n_ticks) / float(rate_hz)
    ts_c = np.clip(ts, times[0], times[-1])
    q, qd, qdd = spline(ts_c), spline(ts_c, 1), spline(ts_c, 2)
    out_names = list(fnames)
    rest = dict(rest or {})
    if robot_joints is not None:
        idx = {n: i for i, n in enumerate(fnames)}
        full = [np.zeros((n_ticks, len(robot_joints))) for _ in range(3)]
        for j, name in enumerate(robot_joints):
            if name in idx:
                for f, src in zip(full, (q, qd, qdd)):
                    f[:, j] = src[:, idx[name]]
            else:
                full[0][:, j] = float(rest.get(name, 0.0))
        q, qd, qdd = full
        out_names = robot_joints
    if ramp_in_s > 0 or ramp_out_s > 0:
        r = np.array([float(rest.get(n, 0.0)) for n in out_names])
        z = np.zeros(len(out_names))
        parts = []
        if ramp_in_s > 0:
            tt = np.arange(int(round(ramp_in_s * rate_hz))) / float(rate_hz)
            parts.append(_quintic(tt, ramp_in_s, (r, z, z), (q[0], qd[0], qdd[0])))
        parts.append((q, qd, qdd))
        if ramp_out_s > 0:
            m = int(round(ramp_out_s * rate_hz))
            tt = np.arange(1, m + 1) / float(rate_hz)
            parts.append(_quintic(tt, ramp_out_s, (q[-1], qd[-1], qdd[-1]), (r, z, z)))
        q, qd, qdd = (np.concatenate([p[i] for p in parts]) for i in range(3))
        ts = np.arange(len(q)) / float(rate_hz)
        notes.append(f"rest ramp: {ramp_in_s:g} s in, {ramp_out_s:g} s out")
    return Trajectory(list(out_names), ts, q, qd, qdd, float(rate_hz), str(path))


MOTION_PARAMS = {
    "missing": {"enum": ["error", "zero"], "default": "error",
                "description": "robot joints absent from the file: error, or hold at rest (0)"},
    "names": {"type": "object", "additionalProperties": {"type": "string"}, "default": {},
              "x-joints": "values",
              "description": "file joint name -> robot joint name, for files that name joints "
                             "differently"},
    "extra": {"enum": ["error", "drop"], "default": "error",
              "description": "file joints the robot lacks: error, or drop them (with a note)"},
    "floating_base": {"type": ["boolean", "null"], "default": None,
                      "description": "a 7-column floating-base prefix (xyz + quaternion) before "
                                     "the joints; null: detected by the column count of a "
                                     "matrix NPZ. Dropped (fixed-base run), with a note"},
    "ramp_in_s": {"type": "number", "minimum": 0, "default": 0.0,
                  "description": "seconds of a smooth (C2) ramp from rest into the motion"},
    "ramp_out_s": {"type": "number", "minimum": 0, "default": 0.0,
                   "description": "seconds of a smooth ramp from the motion's end to rest"},
    "topic": {"type": "string", "description": "ROS 2 bag: the sensor_msgs/JointState topic "
                                               "(default: the bag's only one)"},
    "rest": {"type": "object", "additionalProperties": {"type": "number"}, "default": {},
             "x-joints": "keys",
             "description": "rest pose of the ramps and of joints the file lacks (joint -> rad; "
                            "others 0)"},
    "frame_rate": {"type": "number", "exclusiveMinimum": 0,
                   "description": "frame rate of a recorded file without a time column [Hz]"},
    "time_scale": {"type": "number", "exclusiveMinimum": 0, "default": 1.0,
                   "description": "stretch the motion in time (> 1 slower)"},
    "units": {"enum": ["rad", "deg"], "default": "rad",
              "description": "units of a recorded file's positions and velocities (a keyframes "
                             "file gives its own)"},
}


def mimic_followers(model) -> dict:
    """Mimic joint -> the joint it follows, of a robot model (empty without one)."""
    if model is None:
        return {}
    return {j.name: j.mimic[0] for j in getattr(model, "mimic_joints", ()) if j.mimic}


def robot_motion_kwargs(model) -> dict:
    """What :func:`load_motion` takes from the robot ``model`` (``None``: nothing): its joint
    order, ranges, mimic joints, prismatic joints, and the joints its robot file renamed or
    holds fixed."""
    if model is None:
        return {}
    return {"robot_joints": list(model.joint_names), "limits": (model.lower, model.upper),
            "followers": mimic_followers(model),
            "prismatic": [j.name for j in model.joints if j.is_prismatic],
            "mimic_relations": {j.name: tuple(j.mimic) for j in getattr(model, "mimic_joints", ())
                                if j.mimic},
            "renamed": dict(getattr(model, "renamed", {}) or {}),
            "held_fixed": dict(getattr(model, "held_fixed", {}) or {})}


def _param_kwargs(p) -> dict:
    """What :func:`load_motion` takes from a motion source's params."""
    return dict(missing=p.get("missing", "error"), frame_rate=p.get("frame_rate"),
                time_scale=p.get("time_scale", 1.0), names=p.get("names"),
                extra=p.get("extra", "error"), floating_base=p.get("floating_base"),
                rest=p.get("rest"), topic=p.get("topic"), units=p.get("units", "rad"))


def graph_robot(base_dir, defaults):
    """The graph's robot model (``defaults.robot``, for a node's ``validate_params``), or
    ``None`` when it names none or it does not load (the graph loader reports that once, at
    ``defaults.robot``)."""
    if not defaults.get("robot"):
        return None
    from secact.robotnames import load_graph_robot
    return load_graph_robot(Path(base_dir) / defaults["robot"])[0]


def speed_notes(traj: "Trajectory", model) -> list[str]:
    """A note when the motion moves a joint faster than its velocity limit: the driver rate-
    limits such a command (the robot lags the motion) and refuses one far beyond (it holds the
    robot, and the run ends as a fault); with the ``time_scale`` that brings it within."""
    vmax = np.asarray(getattr(model, "velocity_limit", ()), dtype=float)
    qd = np.asarray(traj.qd, dtype=float)
    if qd.ndim != 2 or qd.shape[1] != len(vmax) or not len(qd):
        return []
    with np.errstate(divide="ignore", invalid="ignore"):
        share = np.where(np.isfinite(vmax) & (vmax > 0), np.abs(qd).max(axis=0) / vmax, 0.0)
    j = int(np.argmax(share))
    if not share[j] > 1.0:
        return []
    over = [n for n, s in zip(model.joint_names, share) if s > 1.0]
    return [f"the motion moves {model.joint_names[j]} at {np.abs(qd[:, j]).max():.3g} rad/s, "
            f"{share[j]:.2g}x its velocity limit ({vmax[j]:g} rad/s)"
            + (f"; {len(over) - 1} more joint(s) over theirs" if len(over) > 1 else "")
            + f": the driver rate-limits it (the robot lags the motion) or, far beyond, holds "
              f"the robot (a fault); slow it with time_scale: {math.ceil(10 * share[j]) / 10:g}"]


def motion_file_errors(params, base_dir, defaults, path_key: str = "path") -> list:
    """``[(key path, message)]`` when the motion file of a node's params cannot be loaded (for
    ``validate_params``); robot joints from the graph's robot when it loads."""
    if not params.get(path_key):
        return []
    model = graph_robot(base_dir, defaults)
    try:
        load_motion(Path(base_dir) / Path(params[path_key]).expanduser(), 100.0,
                    **_param_kwargs(params), **robot_motion_kwargs(model))
    except MotionFileError as exc:
        return [((path_key,), str(exc))]
    return []


def load_for_node(node, path_key: str = "path") -> Trajectory:
    """:func:`load_motion` with a node's params (path relative to the graph file) and robot."""
    p = node.params
    robot = node.ctx.robot if node.ctx._robot_loader is not None else None
    notes: list = []
    traj = load_motion(node.ctx.resolve(p[path_key]), node.ctx.rate_hz, **_param_kwargs(p),
                       ramp_in_s=p.get("ramp_in_s", 0.0), ramp_out_s=p.get("ramp_out_s", 0.0),
                       notes=notes, **robot_motion_kwargs(robot))
    if robot is not None:
        notes.extend(speed_notes(traj, robot))
    traj.notes = list(notes)
    key = (str(traj.source), tuple(notes))
    if notes and key not in _NOTED:   # once per file per process (validation loads it too)
        _NOTED.add(key)
        _log.info("%s: %s", traj.source, "; ".join(notes))
    return traj


_NOTED: set = set()
_log = logging.getLogger("secact.motion")
