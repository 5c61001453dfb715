"""Running a graph the way ``secact run`` does (validation, the stability check, then a
lockstep run) and the figures ``secact design`` judges a candidate by."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

#: Drivers' counters that mean the driver changed the command (must stay 0).
CLAMPS = ("clamped_position", "clamped_velocity", "clamped_torque")
#: Margin a command keeps from each position limit: 5 degrees or 10 % of the range if smaller,
#: and at most half the primary motion's own distance to that limit.
LIMIT_MARGIN_RAD = math.radians(5.0)
#: The same for a prismatic joint: 1 cm, or 10 % of its stroke if smaller.
LIMIT_MARGIN_M = 0.01
LIMIT_MARGIN_FRACTION = 0.10
#: Share of a run's ticks a joint of the (emulated) robot may spend torque-saturated or
#: pressing a joint stop: a push's few ticks are the robot's to take, a motion held on its
#: effort limit or a stop (a joint sagging onto it) is not secondary action.
SATURATION_SHARE = 0.05


def prismatic_mask(model) -> np.ndarray:
    """Per joint whether it is prismatic (its positions in m, not rad)."""
    return np.array([j.is_prismatic for j in model.joints], dtype=bool)


def amount(value: float, prismatic: bool, digits: int = 1, per_s: bool = False) -> str:
    """A joint's position (or speed, ``per_s``) in the unit a person reads it in: degrees
    (rad/s) for a revolute joint, millimetres (m/s) for a prismatic one."""
    if per_s:
        return f"{value:.{digits + 1}f} {'m/s' if prismatic else 'rad/s'}"
    return (f"{1e3 * value:.{digits}f} mm" if prismatic else
            f"{math.degrees(value):.{digits}f} deg")


def limit_margins(model) -> np.ndarray:
    """Per joint the margin [rad, m] a command must keep from its position limits."""
    rng = np.asarray(model.upper, float) - np.asarray(model.lower, float)
    base = np.where(prismatic_mask(model), LIMIT_MARGIN_M, LIMIT_MARGIN_RAD)
    return np.minimum(base, LIMIT_MARGIN_FRACTION * rng)


@dataclass
class RunFigures:
    """What one run of a designed graph gave.

    Attributes:
        check_ok, check_line: the stability check's verdict (as ``secact run`` prints it).
        names: joint names (robot order).
        primary_rms: RMS tracking error of the primary joints, measured vs primary [rad].
        pp: per joint peak-to-peak [rad] of the measured position minus the primary motion's.
        var: per joint variance [rad^2] of the measured position.
        limit_slack: per joint the smallest distance of the command to a limit minus the
            margin [rad] (negative = too close).
        speed_slack: per joint the velocity limit minus the largest commanded speed [rad/s].
        clamps: the driver's clamp counters summed.
        ran: whether the run happened (False if the check refused it).
        check_joints: the joints the check's failures name (empty when it passed).
        check_failures: ``(joint, what failed)`` per joint of ``check_joints`` (:func:`joint_failures`).
    """

    check_ok: bool
    check_line: str
    names: list = field(default_factory=list)
    primary_rms: float = float("nan")
    pp: np.ndarray = None
    var: np.ndarray = None
    limit_slack: np.ndarray = None
    speed_slack: np.ndarray = None
    clamps: int = 0
    ran: bool = False
    t: np.ndarray = None
    q: np.ndarray = None
    check_joints: list = field(default_factory=list)
    check_failures: list = field(default_factory=list)
    #: measured minus primary position per sample (what ``pp`` is the peak to peak of)
    dev: np.ndarray = None
    #: what the run's nodes reported as faults ("node: reason")
    faults: list = field(default_factory=list)
    #: per joint of the robot that saturated, the share of the run's ticks it did
    saturated: dict = field(default_factory=dict)
    #: share of the run's ticks the robot pressed a joint stop
    stop_share: float = 0.0
    #: per joint whether it is prismatic (its figures in m, m/s)
    prismatic: np.ndarray = None

    def window_pp(self, t0: float, t1: float) -> np.ndarray:
        """Per joint the peak to peak of :attr:`dev` between ``t0`` and ``t1`` [s]."""
        sel = (self.t >= t0) & (self.t <= t1)
        if not sel.any():
            return np.zeros(len(self.names))
        d = self.dev[sel]
        return d.max(axis=0) - d.min(axis=0)

    def secondary_peak(self, mask) -> tuple:
        """(joint name, peak-to-peak [rad]) of the most-moving joint in ``mask``."""
        pp = np.where(mask, self.pp, -1.0)
        i = int(np.argmax(pp))
        return self.names[i], float(self.pp[i])

    def failures(self, primary_bound: float) -> list[str]:
        """Why this run is not acceptable (empty: it is)."""
        if not self.check_ok:
            return [self.check_line]
        out = [f"the run faulted ({f})" for f in self.faults[:2]]
        sat = {j: v for j, v in self.saturated.items() if v > SATURATION_SHARE}
        if sat:
            out.append("the robot's torque saturated on " + ", ".join(
                f"{j} {100 * v:.0f} %" for j, v in sorted(sat.items(), key=lambda kv: -kv[1])[:3])
                + f" of the run (more than {100 * SATURATION_SHARE:g} %: its effort limit "
                  f"cannot carry the motion)")
        if self.stop_share > SATURATION_SHARE:
            out.append(f"the robot pressed a joint stop {100 * self.stop_share:.0f} % of the run")
        if not np.isfinite(self.primary_rms) or self.primary_rms > primary_bound:
            out.append(f"primary RMS {self.primary_rms:.4f} rad > {primary_bound:g}")
        if self.limit_slack is not None and np.any(self.limit_slack < 0):
            j = int(np.argmin(self.limit_slack))
            out.append(f"{self.names[j]} command {amount(-self.limit_slack[j], self._prismatic(j))} "
                       f"past its limit margin")
        if self.speed_slack is not None and np.any(self.speed_slack < 0):
            j = int(np.argmin(self.speed_slack))
            out.append(f"{self.names[j]} commanded "
                       f"{amount(-self.speed_slack[j], self._prismatic(j), per_s=True)} over its "
                       f"velocity limit")
        if self.clamps:
            out.append(f"driver clamped {self.clamps} tick(s)")
        return out

    def _prismatic(self, j: int) -> bool:
        return self.prismatic is not None and bool(self.prismatic[j])

    def offending(self) -> np.ndarray:
        """Mask of the joints whose command came too near a limit or too fast."""
        bad = np.zeros(len(self.names), dtype=bool)
        if self.limit_slack is not None:
            bad |= self.limit_slack < 0
        if self.speed_slack is not None:
            bad |= self.speed_slack < 0
        return bad


class _QuietNodes:
    """The nodes' own log lines held back below CRITICAL while a candidate runs: a rejected
    candidate's ``ERROR ... driver rejected`` read as the design's failure, and its figures
    (faults included) already say what went wrong."""

    def __enter__(self):
        import logging
        self.logger = logging.getLogger("secact.node")
        self.level = self.logger.level
        self.logger.setLevel(logging.CRITICAL)
        return self

    def __exit__(self, *exc):
        self.logger.setLevel(self.level)
        return False


def joint_failures(report) -> list:
    """``(joint, what failed)`` for each joint a failing check names, ``what`` the tuple of
    its failures' kinds (:class:`secact.stability.report.Finding`), most severe first; the
    joints in the order of their most severe failures."""
    worst: dict = {}
    for f in sorted((f for f in report.failures if f.joint), key=lambda f: f.severity()):
        kinds = worst.setdefault(f.joint, [])
        if f.what not in kinds:
            kinds.append(f.what)
    return [(j, tuple(k)) for j, k in worst.items()]


def run_graph(path: Path, registry, primary_mask, npz: Path, sets=(),
              quiet: bool = False) -> RunFigures:
    """Load ``path`` (with ``--set`` style ``sets``), check it as ``secact run`` does, run it in
    lockstep without recording, log to ``npz``, and return the figures (``quiet``: the nodes'
    log lines below CRITICAL held back, as for a candidate whose figures say what failed)."""
    from secact import precheck
    from secact.graph import load_graph
    from secact.robotnames import load_graph_robot
    from secact.scheduler import Runner
    graph = load_graph(path, registry, [*sets, f"nodes.log.params.path={npz}"])
    model, _ = load_graph_robot(graph.robot_path)  # load_graph has checked it loads
    check = precheck.stability_check(graph, registry)
    line = check.report.verdict() if check.report is not None else "no loops"
    if not check.ok:
        worst = joint_failures(check.report)
        return RunFigures(False, line, check_joints=[j for j, _ in worst],
                          check_failures=worst)
    if quiet:
        with _QuietNodes():
            result = Runner(graph, registry, record="").run()
    else:
        result = Runner(graph, registry, record="").run()
    clamps = sum(result.counters.get("driver", {}).get(c, 0) for c in CLAMPS)
    faults = [f"{node}: {why}" for node, whys in result.faults.items() for why in whys]
    emu = result.counters.get("emulator", {})
    ticks = max(int(result.ticks), 1)
    saturated = {k.split(":", 1)[1]: v / ticks for k, v in emu.items()
                 if k.startswith("saturated:")}
    stop_share = emu.get("stop_contact_ticks", 0) / ticks
    z = np.load(npz)
    names = list(z["state_names"])
    order = [names.index(n) for n in model.joint_names]
    q = z["state_q"][:, order]
    mt, st = z["motion_tick"], z["state_tick"]
    mnames = list(z["motion_names"])
    mq = z["motion_q"][np.searchsorted(mt, st).clip(0, len(mt) - 1)]
    mq = mq[:, [mnames.index(n) for n in model.joint_names]]
    prim = np.asarray(primary_mask, bool)
    err = q[:, prim] - mq[:, prim]
    rms = float(np.sqrt(np.mean(err ** 2)))
    if "command_q" in z:
        cn = list(z["command_names"])
        cmd = z["command_q"][:, [cn.index(n) for n in model.joint_names]]
        cmd_qd = z["command_qd"][:, [cn.index(n) for n in model.joint_names]]
    else:
        cmd, cmd_qd = mq, np.zeros_like(mq)
    speed = np.asarray(model.velocity_limit, float) - np.abs(cmd_qd).max(axis=0)
    lo, hi = np.asarray(model.lower, float), np.asarray(model.upper, float)
    # A primary motion that itself comes nearer a limit than the margin sets that joint's margin.
    own = np.minimum(mq.min(axis=0) - lo, hi - mq.max(axis=0))
    margin = np.minimum(limit_margins(model), 0.5 * np.maximum(own, 0.0))
    slack = np.minimum(cmd.min(axis=0) - lo, hi - cmd.max(axis=0)) - margin
    # secondary motion is what the run adds to the primary motion (a ramp to rest moves a
    # secondary joint too; for a joint the primary holds still this is its own peak to peak)
    dev = q - mq
    return RunFigures(True, line, list(model.joint_names), rms, dev.max(axis=0) - dev.min(axis=0),
                      q.var(axis=0), slack, speed, int(clamps), True, st / graph.rate_hz, q,
                      dev=dev, faults=faults, saturated=saturated, stop_share=stop_share,
                      prismatic=prismatic_mask(model))
