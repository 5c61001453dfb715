"""Reading recorded motion files in the layouts labs have them.

:func:`read_recorded` gives a :class:`Recording` (names, sample times, positions, velocities
when the file has them) from:

* **matrix NPZ** (retargeted clips, motion-capture exports): ``joint_pos`` (T x n, or
  T x (7 + n) with a floating-base position xyz and quaternion first), optional ``joint_vel``
  (T x n, or T x (6 + n) with the base twist first), the names in ``joint_names`` /
  ``dof_names`` / ``names``, and the rate as ``fps``, ``dt``, or sample times ``t`` / ``time``
  / ``timestamps``;
* **column NPZ**: one 1-D array per joint plus an optional time array;
* **CSV** from ``rostopic echo -p`` of a ``sensor_msgs/JointState`` topic (names in
  ``field.name0..``, positions in ``field.position0..``, stamps in nanoseconds);
* **CSV** with a header row: a time column (``time``, ``t``, ``time_s``, ``timestamp`` in
  seconds; ``time_ms``, ``time_us``, ``time_ns``, ``%time`` ... in their units, see
  :data:`TIME_UNITS`) or a rate given by the caller; an optional floating-base prefix of 7
  columns.

Every problem is one :class:`MotionFileError` line naming the file and what was expected.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from secact.errors import InputError


class MotionFileError(InputError):
    """A motion file that cannot be used; the message names the file and the column/joint."""


#: time column / array names and the seconds per unit of each (``%time`` and
#: ``field.header.stamp``: nanoseconds, as ``rostopic echo -p`` writes them)
TIME_UNITS = {"time": 1.0, "t": 1.0, "time_s": 1.0, "timestamp": 1.0, "timestamps": 1.0,
              "time_ms": 1e-3, "t_ms": 1e-3, "time_us": 1e-6, "t_us": 1e-6, "time_ns": 1e-9,
              "t_ns": 1e-9, "timestamp_ns": 1e-9, "%time": 1e-9, "field.header.stamp": 1e-9}
TIME_KEYS = tuple(TIME_UNITS)
#: Sample times read as seconds that step by more than this (median) or span more than
#: :data:`MAX_SPAN_S` are not a recorded motion's: milli-, micro- or nanoseconds, refused with
#: the column names that say so (a longer motion would also not fit in memory at 1 kHz).
MAX_STEP_S = 5.0
MAX_SPAN_S = 3600.0
#: Time column names that do not say their unit (read as seconds). Whole-number times under
#: one of them, at least this many and stepping by 1 or more, are refused as ms or sample
#: numbers (``time_s`` says seconds and is taken as it is).
AMBIGUOUS_TIME_KEYS = ("time", "t", "timestamp", "timestamps")
WHOLE_STEPS_MIN = 20
_UNIT_NAMES = {1.0: "seconds", 1e-3: "milliseconds", 1e-6: "microseconds",
               1e-9: "nanoseconds"}
NAME_KEYS = ("joint_names", "dof_names", "names")
POS_KEYS = ("joint_pos", "dof_pos", "qpos")
VEL_KEYS = ("joint_vel", "dof_vel", "qvel")
#: floating-base columns before the joints: position xyz + orientation quaternion
BASE_POS = 7
#: floating-base velocity columns: linear + angular
BASE_VEL = 6


@dataclass
class Recording:
    """Samples of a recorded motion: ``q`` (T x n) at times ``t`` (T,, from 0), ``qd`` (T x n)
    when the file has velocities, else ``None``; ``notes`` says what was dropped or assumed."""

    names: list
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray | None
    notes: list
    #: the line of the file each sample came from (CSV; ``None`` for binary files)
    lines: list | None = None


def _times(path, n, t=None, fps=None, dt=None, frame_rate=None, rows=None,
           key=None) -> np.ndarray:
    if t is not None:
        t = np.asarray(t, dtype=float).reshape(-1)
        if len(t) != n:
            raise MotionFileError(f"{path}: the time array has {len(t)} samples, the positions "
                                  f"{n} (expected one time per sample)")
        wrong = np.flatnonzero(~np.isfinite(t))
        if wrong.size:
            i = int(wrong[0])
            where = f"{path}:{rows[i]}" if rows is not None else f"{path}: sample {i}"
            raise MotionFileError(f"{where}: {key or 'time'} {float(t[i])!r} is not a "
                                  f"finite number")
        back = np.flatnonzero(~(np.diff(t) > 0))
        if back.size:
            i = int(back[0]) + 1
            where = f"{path}:{rows[i]}" if rows is not None else f"{path}: sample {i}"
            raise MotionFileError(f"{where}: sample times must increase strictly: "
                                  f"{key or 'time'} {t[i]:g} after {t[i - 1]:g}")
        whole = n >= WHOLE_STEPS_MIN and bool(np.all(t == np.round(t)))
        t = (t - t[0]) * TIME_UNITS.get(key or "time", 1.0)
        step = float(np.median(np.diff(t)))
        if whole and step >= 1.0 and (key or "time") in AMBIGUOUS_TIME_KEYS:
            # 0, 1, 2, ... under a plain 'time': milliseconds at 1 kHz (or sample numbers), which
            # as seconds played a motion 1000x slower with exit 0
            raise MotionFileError(
                f"{path}: the sample times ({key or 'time'}) are whole numbers stepping by "
                f"{step:g} over {n} samples: read as seconds, milliseconds would play the "
                f"motion 1000x too slowly (sample numbers: by their rate); name the column "
                f"time_ms (or t_ms), give the frame_rate param for sample numbers, or name it "
                f"time_s if they are seconds")
        if step > MAX_STEP_S or t[-1] > MAX_SPAN_S:
            raise MotionFileError(
                f"{path}: the sample times ({key or 'time'}, read as "
                f"{_UNIT_NAMES.get(TIME_UNITS.get(key or 'time', 1.0), 'seconds')}) step by "
                f"{step:.4g} s and span {t[-1]:.4g} s: not a recorded motion's (at most a "
                f"{MAX_STEP_S:g} s step and {MAX_SPAN_S:g} s); times in ms, us or ns? name the "
                f"column time_ms, time_us or time_ns")
        return t
    rate = None
    if fps is not None:
        rate = float(np.asarray(fps).reshape(-1)[0])
        if not (math.isfinite(rate) and rate > 0):
            raise MotionFileError(f"{path}: 'fps' is {rate!r}: a sample rate must be a positive "
                                  f"number of samples per second")
    elif dt is not None:
        d = float(np.asarray(dt).reshape(-1)[0])
        if not (math.isfinite(d) and d > 0):
            raise MotionFileError(f"{path}: 'dt' is {d!r}: a sample period must be a positive "
                                  f"number of seconds")
        rate = 1.0 / d
    elif frame_rate:
        rate = float(frame_rate)
    if not rate or not np.isfinite(rate) or rate <= 0:
        raise MotionFileError(f"{path}: no sample times (expected a time column/array "
                              f"{', '.join(TIME_KEYS)}, 'fps' or 'dt' in the file, or the "
                              f"frame_rate param)")
    return np.arange(n) / rate


def _strip_base(path, names, q, qd, floating_base, notes):
    """Drop a 7-column floating-base prefix (and a 6- or 7-column velocity prefix)."""
    n = len(names)
    extra = q.shape[1] - n
    if floating_base is False and extra:
        raise MotionFileError(f"{path}: positions have {q.shape[1]} columns for {n} names "
                              f"(floating_base: false expects exactly {n})")
    if extra == BASE_POS:
        q = q[:, BASE_POS:]
        notes.append(f"dropped the {BASE_POS} floating-base columns (xyz + quaternion) for a "
                     f"fixed-base run")
    elif extra != 0:
        raise MotionFileError(f"{path}: positions have {q.shape[1]} columns for {n} names "
                              f"(expected {n}, or {n + BASE_POS} with a floating-base xyz + "
                              f"quaternion first)")
    elif floating_base is True:
        raise MotionFileError(f"{path}: floating_base: true, but the positions have no "
                              f"{BASE_POS} columns before the {n} joints")
    if qd is not None:
        if qd.shape[0] != q.shape[0]:
            raise MotionFileError(f"{path}: joint_vel has {qd.shape[0]} samples, joint_pos "
                                  f"{q.shape[0]}")
        ev = qd.shape[1] - n
        if ev in (BASE_VEL, BASE_POS):
            qd = qd[:, ev:]
        elif ev != 0:
            raise MotionFileError(f"{path}: joint_vel has {qd.shape[1]} columns (expected {n}, "
                                  f"or {n + BASE_VEL} with the base twist first)")
    return q, qd


def _matrix_npz(path, z, frame_rate, floating_base) -> Recording:
    notes: list = []
    pk = next(k for k in POS_KEYS if k in z.files)
    nk = next((k for k in NAME_KEYS if k in z.files), None)
    if nk is None:
        raise MotionFileError(f"{path}: '{pk}' but no joint names (expected an array "
                              f"{' / '.join(repr(k) for k in NAME_KEYS)} beside it)")
    names = [s.decode("utf-8", "replace") if isinstance(s, bytes) else str(s)
             for s in np.asarray(z[nk]).reshape(-1).tolist()]   # (bytes names: b'x' was a name)
    try:
        q = np.asarray(z[pk], dtype=float)
    except ValueError:
        raise MotionFileError(f"{path}: '{pk}' is not numeric (expected a T x n number "
                              f"array)") from None
    if q.ndim != 2 or q.shape[0] < 2:
        raise MotionFileError(f"{path}: '{pk}' has shape {q.shape} (expected T x n, T >= 2)")
    vk = next((k for k in VEL_KEYS if k in z.files), None)
    qd = np.asarray(z[vk], dtype=float) if vk else None
    if qd is not None and qd.ndim != 2:
        raise MotionFileError(f"{path}: '{vk}' has shape {qd.shape} (expected T x n)")
    for arr, key in ((q, pk), (qd, vk)):
        if arr is not None and not np.all(np.isfinite(arr)):
            i, j = (int(x[0]) for x in np.nonzero(~np.isfinite(arr)))
            raise MotionFileError(f"{path}: '{key}' holds NaN or infinity (sample {i}, column "
                                  f"{j}{f': {names[j]}' if j < len(names) else ''})")
    q, qd = _strip_base(path, names, q, qd, floating_base, notes)
    tk = next((k for k in TIME_KEYS if k in z.files), None)
    t = _times(path, len(q), t=z[tk] if tk else None, key=tk,
               fps=z["fps"] if "fps" in z.files else None,
               dt=z["dt"] if "dt" in z.files else None, frame_rate=frame_rate)
    if qd is not None:
        _check_velocities(path, vk, t, q, qd)
        notes.append(f"velocities from '{vk}'")
    return Recording(names, t, q, qd, notes)


#: Recorded velocities whose size differs from the positions' own rate of change by more than
#: this factor (either way) are not these positions' velocities (deg/s beside rad is 57x).
VELOCITY_MISMATCH = 3.0


def _check_velocities(path, key: str, t, q, qd) -> None:
    """Refuse velocities that cannot be the positions' (another unit, another clip): their RMS
    against that of the positions' numerical derivative, over the samples that move."""
    if qd.shape != q.shape or len(t) < 3:
        return  # (a shape error is the resampler's to name)
    fd = np.gradient(q, t, axis=0)
    ref, got = float(np.sqrt(np.mean(fd ** 2))), float(np.sqrt(np.mean(qd ** 2)))
    if ref < 1e-6 and got < 1e-6:
        return
    ratio = got / max(ref, 1e-12)
    if 1 / VELOCITY_MISMATCH <= ratio <= VELOCITY_MISMATCH:
        return
    hint = ("; they fit as degrees per second (drop the array, or convert it to rad/s)"
            if abs(ratio / (180 / np.pi) - 1) < 0.2 else
            "; drop the array to have them taken from the positions")
    raise MotionFileError(f"{path}: '{key}' are not the positions' velocities: their RMS "
                          f"{got:.3g} is {ratio:.3g}x that of the positions' rate of change "
                          f"({ref:.3g} rad/s){hint}")


def _column_npz(path, z, frame_rate) -> Recording:
    cols = {}
    fps = z["fps"] if "fps" in z.files else None
    dt = z["dt"] if "dt" in z.files else None
    for k in z.files:
        if k in ("fps", "dt"):   # the rate, not a joint's column
            continue
        a = np.asarray(z[k])
        if a.dtype.kind not in "biuf":
            raise MotionFileError(f"{path}: array '{k}' is not numeric (expected one number "
                                  f"array per joint, or a 'joint_pos' matrix with "
                                  f"'joint_names')")
        cols[k] = a.astype(float).reshape(-1)
    return _from_columns(path, cols, frame_rate, fps=fps, dt=dt)


def _from_columns(path, cols, frame_rate, floating_base=None, rows=None, fps=None,
                  dt=None) -> Recording:
    tk = _time_key(cols)
    if tk is None:   # 'Time', 'TIME': the time column, whatever its case
        tk = next((c for c in cols if c.lower() in TIME_UNITS), None)
        if tk is not None:
            cols = {(tk.lower() if c == tk else c): v for c, v in cols.items()}
            tk = tk.lower()
    notes: list = []
    others = [c for c in cols if c != tk and c.lower() in TIME_UNITS] if tk else []
    if others:
        # (the other had been taken for a joint the robot lacks, with a hint to map it)
        notes.append(f"two or more time columns ({tk}, {', '.join(others)}): the times are read "
                     f"from {tk}, the other(s) ignored")
        cols = {c: v for c, v in cols.items() if c not in others}
    names = [c for c in cols if c != tk]
    if not names:
        raise MotionFileError(f"{path}: no joint columns")
    lens = {len(cols[c]) for c in cols}
    if len(lens) != 1:
        raise MotionFileError(f"{path}: columns have different lengths {sorted(lens)}")
    q = np.stack([cols[c] for c in names], axis=1)
    if floating_base:
        if len(names) <= BASE_POS:
            raise MotionFileError(f"{path}: floating_base: true needs {BASE_POS} base columns "
                                  f"before the joints")
        notes.append(f"dropped the {BASE_POS} floating-base columns "
                     f"({', '.join(names[:BASE_POS])}) for a fixed-base run")
        names, q = names[BASE_POS:], q[:, BASE_POS:]
    t = _times(path, len(q), t=cols[tk] if tk else None, frame_rate=frame_rate, rows=rows,
               key=tk, fps=fps, dt=dt)
    return Recording(names, t, q, None, notes, rows)


def _time_key(names) -> str | None:
    """The time column among ``names``: of several, one whose name says its unit first (an
    epoch 'timestamp' in seconds beside a 'time_ms' from 0 resolves 10 ms steps to 1e-7 s)."""
    return next((c for c in TIME_KEYS if c in names and c not in AMBIGUOUS_TIME_KEYS),
                next((c for c in TIME_KEYS if c in names), None))


def _is_number(text: str) -> bool:
    """Whether a CSV cell is a number (Python's ``float`` also takes ``0_2``, digits with an
    underscore separator, as 2.0: refused)."""
    if "_" in text:
        return False
    try:
        float(text)
    except ValueError:
        return False
    return True


def _delimiter(header_line: str) -> str:
    """The CSV's field separator, from its header row: ``,`` unless the header has none and
    has ``;`` (spreadsheets in locales with a decimal comma) or tabs."""
    if "," not in header_line:
        for sep in (";", "\t"):
            if sep in header_line:
                return sep
    return ","


def _csv(path, frame_rate, floating_base) -> Recording:
    # one read, each row with its line in the file (comment and blank lines count, as an
    # editor shows them); utf-8-sig: a spreadsheet's byte-order mark is not part of the
    # first column's name
    raw = Path(path).read_bytes()
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = raw[:exc.start].count(b"\n") + 1
        raise MotionFileError(f"{path}:{line}: not UTF-8 text (byte 0x{raw[exc.start]:02x}); "
                              f"save the CSV as UTF-8") from None
    lines = [(n, line) for n, line in enumerate(text.splitlines(), start=1)
             if line.strip() and not line.lstrip().startswith("#")]
    if len(lines) < 3:
        raise MotionFileError(f"{path}: needs a header row of column names and >= 2 rows")
    sep = _delimiter(lines[0][1])
    numbered = [(n, next(csv.reader([line], delimiter=sep))) for n, line in lines]
    if sep == ";":   # a decimal comma goes with the semicolon
        numbered = [(n, [v.replace(",", ".") for v in r]) for n, r in numbered]
    header = [h.strip() for h in numbered[0][1]]
    if header and all(_is_number(h) for h in header if h):
        raise MotionFileError(f"{path}:{numbered[0][0]}: the first row holds numbers, not "
                              f"column names: a CSV motion starts with a header row (the time "
                              f"column, e.g. time, then the joints' names)")
    seen: dict = {}
    for i, h in enumerate(header):
        if h and h in seen:
            raise MotionFileError(f"{path}:{numbered[0][0]}: column {h!r} appears twice "
                                  f"(columns {seen[h] + 1} and {i + 1}): which one is the "
                                  f"joint's?")
        seen[h] = i
    if "field.position0" in header:
        return _joint_state_echo(path, header, numbered)
    # a trailing separator on every line (spreadsheet exports) is an empty last column
    while header and not header[-1] and all(len(r) == len(header) and not r[-1].strip()
                                             for _, r in numbered[1:]):
        header.pop()
        numbered = [(n, r[:-1]) for n, r in numbered]
    unnamed = [i for i, h in enumerate(header) if not h]
    if unnamed:
        i = unnamed[0]
        index = i == 0 and all(r and r[0].strip() == str(k) for k, (_, r) in
                               enumerate(numbered[1:min(len(numbered), 50)]))
        raise MotionFileError(
            f"{path}:{numbered[0][0]}: column {i + 1} has no name"
            + ("; its values count the rows 0, 1, 2, ...: a pandas index (write the file with "
               "to_csv(index=False), or delete the column)" if index else
               ": give it the joint's name (or the time column's), or delete it"))
    header, numbered, dropped = _text_columns(path, header, numbered, frame_rate)
    values = []
    for line, r in numbered[1:]:
        if len(r) != len(header):
            raise MotionFileError(f"{path}:{line}: {len(r)} value(s) for the {len(header)} "
                                  f"columns of the header ({', '.join(header[:6])}"
                                  f"{', ...' if len(header) > 6 else ''})")
        try:
            values.append([float(v) for v in r])
            if "_" in "".join(r):   # '0_2' is 2.0 to float(), a typo to anyone else
                raise ValueError
        except ValueError:
            col = next(i for i, v in enumerate(r) if not _is_number(v))
            raise MotionFileError(f"{path}:{line}: column {header[col]!r}: {r[col].strip()!r} "
                                  f"is not a number (expected a header row of names, then "
                                  f"numbers)") from None
    data = np.array(values, dtype=float)
    tk = _time_key(header)
    if tk is not None:
        # integer stamps (epoch nanoseconds: 1.7e18 is a double only to 256 ns) counted from
        # the first exactly, then made doubles
        c = header.index(tk)
        try:
            stamps = [int(r[c]) for _, r in numbered[1:]]
        except ValueError:
            pass
        else:
            data[:, c] = [v - stamps[0] for v in stamps]
    rec = _from_columns(path, {h: data[:, i] for i, h in enumerate(header)}, frame_rate,
                        floating_base, [line for line, _ in numbered[1:]])
    rec.notes[:0] = dropped
    return rec


def _text_columns(path, header: list, numbered: list, frame_rate) -> tuple:
    """Columns whose every value is text (a logger's readable time stamp beside its numeric
    one): left out, with a note, when the times come from another column (or ``frame_rate``);
    else refused, saying what to add. Returns the header, the rows and the notes."""
    rows = [r for _, r in numbered[1:]]
    text = [i for i, h in enumerate(header)
            if rows and all(len(r) == len(header) and r[i].strip() and not _is_number(r[i])
                            for r in rows)]
    if not text:
        return header, numbered, []
    timed = [h for i, h in enumerate(header) if i not in text and h.lower() in TIME_UNITS]
    i = text[0]
    sample = rows[0][i].strip()
    if not timed and not frame_rate:
        raise MotionFileError(
            f"{path}:{numbered[1][0]}: column {header[i]!r} holds text ({sample!r}), not "
            f"numbers, and no other column gives the sample times: add a numeric time column "
            f"(time in seconds, or time_ms), or give frame_rate")
    keep = [k for k in range(len(header)) if k not in text]
    notes = [f"ignored column(s) {', '.join(repr(header[k]) for k in text)}: text "
             f"({sample!r}), not numbers; the times are "
             + (f"read from {timed[0]!r}" if timed else f"at frame_rate {frame_rate:g}")]
    return ([header[k] for k in keep],
            [(n, [r[k] for k in keep] if len(r) == len(header) else r) for n, r in numbered],
            notes)


def _joint_state_echo(path, header: list, numbered: list) -> Recording:
    """``rostopic echo -p`` of a ``sensor_msgs/JointState`` topic (what a ROS 1 lab exports a
    bag to): the joint names in the value columns ``field.name0..``, positions in
    ``field.position0..``, velocities (when every row has them) in ``field.velocity0..``, the
    stamp in ``field.header.stamp`` (else ``%time``), in nanoseconds."""
    col = {h: i for i, h in enumerate(header)}
    n = sum(1 for h in header if h.startswith("field.position"))
    missing = [f"field.name{i}" for i in range(n) if f"field.name{i}" not in col]
    if missing:
        raise MotionFileError(f"{path}:{numbered[0][0]}: {n} position columns but no "
                              f"{missing[0]} column: which joint is each?")
    stamp = "field.header.stamp" if "field.header.stamp" in col else "%time"
    if stamp not in col:
        raise MotionFileError(f"{path}:{numbered[0][0]}: no field.header.stamp or %time column")
    first_line, first = numbered[1]
    names = [first[col[f"field.name{i}"]].strip() for i in range(n)]
    stamps, q, qd, rows = [], [], [], []
    has_vel = all(f"field.velocity{i}" in col for i in range(n))
    for line, r in numbered[1:]:
        if len(r) != len(header):
            raise MotionFileError(f"{path}:{line}: {len(r)} value(s) for the {len(header)} "
                                  f"columns of the header")
        now = [r[col[f"field.name{i}"]].strip() for i in range(n)]
        if now != names:
            raise MotionFileError(f"{path}:{line}: the joint names differ from line "
                                  f"{first_line}'s ({', '.join(names[:4])}, ...): one joint set "
                                  f"per file (export one topic of one robot)")
        try:
            stamps.append(int(r[col[stamp]]))
            q.append([float(r[col[f"field.position{i}"]]) for i in range(n)])
            vel = [r[col[f"field.velocity{i}"]].strip() for i in range(n)] if has_vel else []
            has_vel = has_vel and all(vel)
            qd.append([float(v) for v in vel] if has_vel else [])
        except ValueError as exc:
            raise MotionFileError(f"{path}:{line}: not a number ({exc})") from None
        rows.append(line)
    t = _times(path, len(q), t=np.array([v - stamps[0] for v in stamps], dtype=float),
               rows=rows, key="time_ns")
    notes = [f"read as rostopic echo -p of a JointState topic ({n} joints, stamps from {stamp})"]
    vel = np.array(qd, dtype=float) if has_vel else None
    if vel is not None:
        notes.append("velocities from field.velocity")
    return Recording(names, t, np.array(q, dtype=float), vel, notes, rows)


def _object_array(z) -> str | None:
    """The name of the first array of NPZ ``z`` that holds Python objects, from the arrays'
    headers (nothing is loaded), or ``None``."""
    fmt = np.lib.format
    for key in z.files:
        member = key if key in z.zip.namelist() else key + ".npy"
        try:
            with z.zip.open(member) as fh:
                version = fmt.read_magic(fh)
                read = (fmt.read_array_header_1_0 if version == (1, 0)
                        else fmt.read_array_header_2_0)
                if read(fh)[2].hasobject:
                    return key
        except (ValueError, KeyError, OSError):  # a header this cannot read: the load says
            continue
    return None


def read_recorded(path: Path, frame_rate: float | None = None,
                  floating_base: bool | None = None) -> Recording:
    """Read a recorded motion file (see module docstring). ``floating_base``: ``None`` detects a
    7-column prefix in a matrix NPZ by the column count; ``True`` requires one (and, for a CSV,
    drops the first 7 non-time columns); ``False`` forbids one."""
    path = Path(path)
    if path.suffix.lower() == ".npz":
        import zipfile
        if path.is_file() and not zipfile.is_zipfile(path):
            # np.load would read a .npy as one array (a traceback further on) and call a text
            # file "pickled data, load it with allow_pickle" (unsafe, and wrong)
            with open(path, "rb") as fh:
                npy = fh.read(6) == b"\x93NUMPY"
            raise MotionFileError(f"{path}: not an .npz archive"
                                  + (": a single .npy array; save it with np.savez(path, "
                                     "joint_pos=..., joint_names=..., fps=...)" if npy else
                                     " (an .npz is a zip of .npy arrays, np.savez writes one)"))
        try:
            z = np.load(path, allow_pickle=False)
        except Exception as exc:  # a truncated or non-NPZ file
            raise MotionFileError(f"{path}: cannot read as NPZ ({type(exc).__name__}: {exc})") \
                from None
        with z:
            pickled = _object_array(z)
            if pickled is not None:  # it could only be read by unpickling
                raise MotionFileError(
                    f"{path}: array '{pickled}' holds Python objects (pickled), which a motion "
                    f"file may not: save it as numbers or strings, e.g. "
                    f"np.array(names, dtype=str)")
            if any(k in z.files for k in POS_KEYS):
                return _matrix_npz(path, z, frame_rate, floating_base)
            return _column_npz(path, z, frame_rate)
    return _csv(path, frame_rate, floating_base)
