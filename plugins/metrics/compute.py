"""Motion-quality metrics of one recorded run: :func:`compute` (a decoded log) and
:func:`compute_log` (a log file), the one code path behind ``secact metrics``, the line at the
end of ``secact run`` and the ``secact report`` section.

The signals:

- the *measured* joint state (the log's measured channel, see
  :mod:`secact.plugins.report.logdata`), resampled on its ticks;
- the *reference* it is compared with: the primary motion shifted by the measured transport
  delay (:func:`.signals.transport_delay`), or, with a control log (the same graph without the
  secondary action: a baseline run, a run without the push), that run's measured state tick by
  tick;
- the *secondary motion* ``e = measured - reference`` per joint.

Per joint: secondary variance / RMS / peak-to-peak; smoothness of the measured angle (mean
squared jerk, dimensionless jerk); coordination with its coordination parent
(:func:`.chains.coordination_parents`): lag and correlation of the velocities, coherence,
dynamic share (1 - R^2 of a static fit on the parent's angle); spectrum shares below 0.5 Hz and
above 10 Hz; follow-through after the primary motion stops. Per chain: the end effector's
secondary displacement and smoothness (forward kinematics of the measured angles and of the
reference), the spatiotemporal-correspondence score
and whether the lags cascade proximal-to-distal (overlapping action).
"""
from __future__ import annotations

import math
import os
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from secact.errors import ConfigError
from secact.namematch import selected

from . import signals as sg
from .chains import chains, coordination_parents, end_effector_paths


@dataclass(frozen=True)
class Options:
    """Knobs of the metrics (the defaults are what every figure in the docs uses)."""

    #: low-pass before differentiating (jerk, velocities for lags) [Hz]
    cutoff_hz: float = sg.JERK_CUTOFF_HZ
    #: largest parent/child lag searched [s]
    max_lag_s: float = 0.3
    #: largest transport delay searched [s]
    max_delay_s: float = 0.25
    #: a joint whose secondary motion has a standard deviation below this [rad] is not paired
    #: for coordination (the lag of sensor noise means nothing)
    min_motion: float = math.radians(0.05)
    #: spectrum bands [Hz]: below = quasi-static ride / drift, above = chatter
    low_hz: float = 0.5
    high_hz: float = 10.0
    #: the primary motion has stopped once its largest joint speed stays below this share of
    #: its peak
    stop_frac: float = 0.02
    #: settled once |e - rest| stays below this share of the largest follow-through swing
    settle_frac: float = 0.1
    #: end-effector paths are computed at (at least) this rate [Hz]
    ee_rate_hz: float = 200.0


@dataclass
class JointMetrics:
    """The metrics of one joint (None where undefined: a joint that does not move, a root)."""

    joint: str
    variance: float
    rms: float
    p2p: float
    msj: float
    dimensionless_jerk: float | None
    parent: str | None = None
    lag_s: float | None = None
    xcorr: float | None = None
    coherence: float | None = None
    dynamic_share: float | None = None
    below_low: float | None = None
    above_high: float | None = None
    follow_through: dict[str, Any] | None = None


@dataclass
class ChainMetrics:
    """The metrics of one kinematic chain."""

    name: str
    joints: list[str]
    end_link: str
    ee_msj: float | None = None
    ee_dimensionless_jerk: float | None = None
    #: the end effector's secondary displacement (forward kinematics of the measured angles
    #: minus that of the reference): total variance [m^2], RMS [m], extent [m]
    ee_variance: float | None = None
    ee_rms: float | None = None
    ee_p2p: float | None = None
    stc: float | None = None
    #: (parent, child, lag [s], correlation) of every pair that moves, root first
    pairs: list[tuple[str, str, float, float]] = field(default_factory=list)

    @property
    def cascade(self) -> bool | None:
        """True when every moving pair's child follows its parent later and in phase (lag > 0,
        correlation > 0): a proximal-to-distal cascade, the overlapping action. None without
        moving pairs."""
        if not self.pairs:
            return None
        return all(lag > 0 and r > 0 for _p, _c, lag, r in self.pairs)


@dataclass
class RunMetrics:
    """Every metric of one run, and how they were obtained."""

    log: str
    label: str
    rate_hz: float
    reference: str               # "primary" or "control <log>"
    delay_s: float | None        # transport delay the primary was shifted by
    stop_s: float | None         # when the primary motion stopped (None: it did not)
    duration_s: float
    joints: dict[str, JointMetrics]
    chains: list[ChainMetrics]
    notes: list[str] = field(default_factory=list)
    #: sample times [s] and secondary motion per joint [rad] (for plots; not in :meth:`as_dict`)
    t: np.ndarray | None = field(default=None, repr=False)
    secondary: dict[str, np.ndarray] = field(default_factory=dict, repr=False)
    #: the joints the primary motion moves (by more than :data:`PRIMARY_MOVE_RAD`): what is
    #: left of them is tracking lag, not secondary action
    primary_joints: list[str] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready (NaN -> None)."""
        d = asdict(self)
        d.pop("t", None)
        d.pop("secondary", None)
        for c, cm in zip(d["chains"], self.chains):
            c["cascade"] = cm.cascade
        return _clean(d)

    def flat(self) -> dict[str, float]:
        """``{"joint.<name>.<metric>": value, "chain.<name>.<metric>": value, ...}``: numbers
        only, for use as design objectives or constraints."""
        out: dict[str, float] = {}
        for j in self.joints.values():  # asdict of a JointMetrics holds no arrays
            for k, v in asdict(j).items():
                if k == "follow_through" and v:
                    for kk, vv in v.items():
                        if isinstance(vv, (int, float)) and not isinstance(vv, bool):
                            out[f"joint.{j.joint}.follow_through.{kk}"] = float(vv)
                elif isinstance(v, (int, float)) and not isinstance(v, bool):
                    out[f"joint.{j.joint}.{k}"] = float(v)
        for c in self.chains:
            for k in ("ee_msj", "ee_dimensionless_jerk", "ee_variance", "ee_rms", "ee_p2p", "stc"):
                v = getattr(c, k)
                if v is not None:
                    out[f"chain.{c.name}.{k}"] = float(v)
            if c.cascade is not None:
                out[f"chain.{c.name}.cascade"] = float(c.cascade)
        if self.delay_s is not None:
            out["delay_s"] = self.delay_s
        return {k: v for k, v in out.items() if math.isfinite(v)}

    def most_secondary(self) -> JointMetrics | None:
        """The joint with the largest secondary motion (standard deviation), among those the
        primary motion does not move where there are any (a primary joint's tracking lag had
        been named the "most secondary" of a SIL run)."""
        js = [j for j in self.joints.values() if j.joint not in self.primary_joints] \
            or list(self.joints.values())
        return max(js, key=lambda j: j.variance) if js else None

    def summary_line(self) -> str:
        """One line for the end of ``secact run`` (``secact metrics LOG`` has the rest)."""
        ref = self.reference
        if ref.startswith("control "):
            ref = "control " + os.path.basename(ref[len("control "):])
        parts = [f"vs {ref}" + (f" (delay {1e3 * self.delay_s:.0f} ms)"
                                           if self.delay_s is not None else "")]
        top = self.most_secondary()
        if top is not None:
            s = f"most secondary {top.joint} {math.degrees(top.rms):.2f} deg RMS"
            if top.dynamic_share is not None:
                s += f", dynamic share {top.dynamic_share:.2f}"
            parts.append(s)
        ch = [c for c in self.chains if c.stc is not None]
        if ch:
            parts.append("STC " + ", ".join(
                f"{c.name} {c.stc:.2f} ({sum(lag > 0 and r > 0 for *_x, lag, r in c.pairs)}/"
                f"{len(c.pairs)} pairs cascade)" for c in ch))
        ee = [c for c in self.chains if c.ee_msj is not None]
        if ee:
            parts.append("end-effector jerk " + ", ".join(f"{c.name} {c.ee_msj:.3g}" for c in ee)
                         + " m^2/s^6")
        if top is not None and top.follow_through:
            ft = top.follow_through
            parts.append(f"follow-through {top.joint} " +
                         (f"settles in {ft['decay_time']:.2f} s" if ft["settled"] else
                          f"not settled after {ft['window']:.2f} s"))
        elif self.stop_s is None:
            parts.append("no follow-through (the primary does not stop)")
        return "motion quality: " + "; ".join(parts)


def _clean(x):
    if isinstance(x, float):
        return x if math.isfinite(x) else None
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    return x


def _grid(series) -> tuple[np.ndarray, int]:
    """Uniform ticks covering a series, and the tick step."""
    d = np.diff(series.tick)
    step = max(1, int(np.median(d))) if len(d) else 1
    return np.arange(series.tick[0], series.tick[-1] + 1, step), step


def _model(run, notes):
    if not run.robot_path:
        notes.append("no robot model known for the log: no chains, end effectors or parents")
        return None
    try:
        from secact.model import load_robot
        return load_robot(run.robot_path)
    except Exception as exc:  # a log from another machine: metrics per joint still work
        notes.append(f"robot model {run.robot_path} not loadable ({exc}): no chains")
        return None


#: A joint the primary motion moves by more than this [rad] (1 degree) is a primary joint.
PRIMARY_MOVE_RAD = math.radians(1.0)


def _finite(x: np.ndarray, names: list, ticks: np.ndarray, channel: str,
            notes: list) -> np.ndarray:
    """``x`` (samples x joints) with its NaN and infinite samples interpolated over from their
    finite neighbours (a joint without any: 0), each such joint noted with its count and
    ticks; ``x`` itself when all is finite. One NaN joint had ended metrics and report in a
    LAPACK error."""
    bad = ~np.isfinite(x)
    if not bad.any():
        return x
    x = np.array(x, dtype=float)
    idx = np.arange(len(x))
    for j in np.nonzero(bad.any(axis=0))[0]:
        b = bad[:, j]
        at = ticks[b]
        if b.all():
            x[:, j] = 0.0
            how = "no finite sample: measured as 0"
        else:
            x[b, j] = np.interp(idx[b], idx[~b], x[~b, j])
            how = "interpolated over"
        notes.append(f"{channel} {names[j]}: {int(b.sum())} NaN/infinite sample(s) at ticks "
                     f"{int(at[0])}..{int(at[-1])}, {how}")
    return x


def compute(run, control=None, joints: list[str] | None = None, options: Options = Options(),
            label: str | None = None) -> RunMetrics:
    """The metrics of a decoded run (:class:`secact.plugins.report.logdata.RunLog`), against
    ``control`` (another decoded run) if given, for the joints matching the fnmatch patterns
    ``joints`` (default all). Raises :class:`ConfigError` naming the log for a log without a
    measured state, or without a primary motion and no control."""
    o = options
    notes: list[str] = [run.truncated] if run.truncated else []
    meas = run.first("measured")
    if meas is None or len(meas) < 16 or not meas.names:
        raise ConfigError("the log holds no measured joint state (joint_state_t) to measure"
                          + (f"; {run.truncated}" if run.truncated else ""),
                          run.path)
    ticks, step = _grid(meas)
    fs = run.rate_hz / step
    names = list(meas.names)
    q = _finite(meas.at_ticks(ticks), names, ticks, meas.channel, notes)
    prim = run.first("primary")
    delay = None
    moved: list[str] = []   # with a control log: the primary is not subtracted
    stop = None
    if prim is not None and len(prim):
        speed = np.nanmax(np.abs(prim.at_ticks(ticks, "qd")), axis=1)
        stop = sg.motion_stop(speed, fs, o.stop_frac)
    if control is not None:
        cm = control.first("measured")
        if cm is None or not len(cm):
            raise ConfigError("the control log holds no measured joint state", control.path)
        missing = [n for n in names if n not in cm.names]
        if missing:
            raise ConfigError(f"the control log has no joint '{missing[0]}' of {run.path}",
                              control.path)
        ref = _finite(cm.at_ticks(ticks)[:, [cm.names.index(n) for n in names]], names, ticks,
                      f"{control.path} {cm.channel}", notes)
        if len(cm.tick) and cm.tick[-1] < ticks[-1] - step:
            # at_ticks holds its last sample: the rest would be measured against a still pose
            notes.append(f"the control log ends at tick {int(cm.tick[-1])}, the run at "
                         f"{int(ticks[-1])}: after it, the secondary motion is measured "
                         f"against the control's last pose")
        reference = f"control {control.path}"
    else:
        if prim is None or not len(prim):
            raise ConfigError("the log holds no primary motion (motion_sample_t) to subtract; "
                              "give a no-secondary control log with --control", run.path)
        cols = [prim.names.index(n) if n in prim.names else -1 for n in names]
        pq = _finite(prim.at_ticks(ticks), list(prim.names), ticks, prim.channel, notes)
        ref = np.stack([pq[:, c] if c >= 0 else np.zeros(len(ticks)) for c in cols], axis=1)
        moved = [n for n, c in zip(names, cols) if c >= 0 and np.ptp(pq[:, c]) > PRIMARY_MOVE_RAD]
        # (the primary joints the graph declares win: joints a design given --primary left
        # to the technique are where its secondary motion is)
        from secact.plugins.report.metrics import declared_primary
        declared = selected(declared_primary([run]), list(names))
        moved = declared or moved
        if any(c < 0 for c in cols):
            notes.append("joints without a primary motion are compared with 0: "
                         + ", ".join(n for n, c in zip(names, cols) if c < 0))
        delay = sg.transport_delay(ref, q, fs, o.max_delay_s)
        ref = sg.shift(ref, fs, delay)
        reference = "primary"
    e = q - ref
    sel = list(names) if not joints else selected(joints, list(names))
    if not sel:
        raise ConfigError(f"--joints {' '.join(joints)} matches none of the log's joints "
                          f"({', '.join(names[:6])}, ...)", run.path)
    model = _model(run, notes)
    parents = coordination_parents(model) if model is not None else {}
    col = {n: i for i, n in enumerate(names)}
    i_stop = None if stop is None else int(round(stop * fs))
    vel = {}  # filtered secondary velocity, for lags

    def velocity(n):
        if n not in vel:
            vel[n] = sg.derivative(sg.lowpass(e[:, col[n]], fs, o.cutoff_hz), fs)
        return vel[n]

    jm: dict[str, JointMetrics] = {}
    for n in sel:
        x = e[:, col[n]]
        st = sg.amplitude_stats(x)
        m = JointMetrics(n, st["variance"], st["rms"], st["p2p"],
                         sg.mean_squared_jerk(q[:, col[n]], fs, o.cutoff_hz),
                         sg.dimensionless_jerk(q[:, col[n]], fs, o.cutoff_hz))
        bands = sg.band_shares(x, fs, o.low_hz, o.high_hz)
        if bands is not None:
            m.below_low, m.above_high = bands
        p = parents.get(n)
        if p is not None and p in col:
            m.parent = p
            m.dynamic_share = sg.dynamic_share(x, q[:, col[p]])
            if np.std(x) >= o.min_motion and np.std(e[:, col[p]]) >= o.min_motion:
                m.lag_s, m.xcorr = sg.measured_lag(velocity(p), velocity(n), fs, o.max_lag_s)
                m.coherence = sg.coherence(e[:, col[p]], x, fs, (0.2, o.high_hz))
        if i_stop is not None and np.std(x) >= o.min_motion:  # a still joint has none
            m.follow_through = sg.follow_through(x[i_stop:], fs, o.settle_frac)
        jm[n] = m

    cms: list[ChainMetrics] = []
    if model is not None:
        chs = [c for c in chains(model) if any(j in jm for j in c.joints)]
        ee_step = max(1, int(fs // o.ee_rate_hz))
        links = [c.end_link for c in chs]
        paths = end_effector_paths(model, names, q[::ee_step], links)
        ref_paths = end_effector_paths(model, names, ref[::ee_step], links)
        for c in chs:
            cmx = ChainMetrics(c.name, [j for j in c.joints if j in jm], c.end_link)
            pth = paths[c.end_link]
            cmx.ee_msj = sg.mean_squared_jerk(pth, fs / ee_step, o.cutoff_hz)
            cmx.ee_dimensionless_jerk = sg.dimensionless_jerk(pth, fs / ee_step, o.cutoff_hz)
            disp = pth - ref_paths[c.end_link]
            cmx.ee_variance = float(np.var(disp, axis=0).sum())
            cmx.ee_rms = float(np.sqrt(np.mean((disp ** 2).sum(axis=1))))
            cmx.ee_p2p = sg.extent(disp)
            stc_pairs = []
            for j in c.joints:
                m = jm.get(j)
                if m is None or m.lag_s is None or m.parent not in c.joints:
                    continue
                cmx.pairs.append((m.parent, j, m.lag_s, m.xcorr))
                stc_pairs.append((m.xcorr, math.sqrt(m.variance)))
            cmx.stc = sg.correspondence(stc_pairs)
            cms.append(cmx)
    dur = (ticks[-1] - ticks[0]) / run.rate_hz
    return RunMetrics(run.path, label or run.technique, run.rate_hz, reference, delay, stop, dur,
                      jm, cms, notes, t=(ticks - ticks[0]) / run.rate_hz,
                      secondary={n: e[:, col[n]] for n in sel}, primary_joints=moved)


def compute_log(path: str | os.PathLike, registry=None, control: str | os.PathLike | None = None,
                joints: list[str] | None = None, options: Options = Options(),
                label: str | None = None, graph: str | None = None) -> RunMetrics:
    """:func:`compute` on the log file at ``path`` (and the control log file, if given)."""
    from secact.plugins.report.logdata import load_log
    run = load_log(path, registry, graph)
    ctl = load_log(control, registry) if control is not None else None
    return compute(run, ctl, joints, options, label)
