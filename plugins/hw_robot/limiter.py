"""Per-joint command limiting for the robot driver (no bus, no simulator).

:class:`JointLimiter` turns a stream of (possibly unsafe) joint targets into a stream of
commands that respect the robot model's position, velocity, acceleration and torque limits:

1. targets are clamped into ``[lower, upper]`` (shrunk by ``position_margin``), target
   velocities into ``+-velocity_limit`` and feedforward torques into ``+-effort_limit``;
2. the commanded position then moves toward the clamped target through a second-order rate
   limiter: its velocity never exceeds ``velocity_limit`` (scaled) and its velocity never changes
   by more than ``acceleration_limit * dt`` per tick. Near the target it brakes on the
   discrete-time stopping curve, so it neither overshoots nor rings; toward a position limit
   it is never faster than it can stop from before the limit (the same curve), whatever the
   target's velocity says;
3. a hold (:meth:`JointLimiter.brake`) is a controlled stop: the velocity falls to zero at the
   acceleration limit, then the pose is held.

Why a rate limiter and not only clamping: robot hardware gains are very high, so a position
step of a few degrees in the command becomes a torque spike at the effort limit and a jerk of
the whole body. Rate limiting also gives the smooth start-up ramp from the robot's pose.

The driver calls this every tick with 16 or so joints, where a numpy call costs more than
the arithmetic it does (~0.3 us per ufunc, ~0.8 us per reduction, plus the list <-> array
conversions around them): the limiter therefore runs one loop over the joints on Python
floats, its state kept as lists, and the step's loop in C where it can be compiled
(:mod:`.limiter_c`, bit for bit the same as the Python loop). The arithmetic is the same IEEE
double operations, in the same order, as an element-wise numpy formulation, and the clamps
pick what ``np.maximum`` / ``np.minimum`` pick (the second operand on a tie, so even the sign
of a zero is the same). The array methods (:meth:`JointLimiter.step`,
:meth:`JointLimiter.brake`) wrap the list ones.
"""
from __future__ import annotations

from dataclasses import dataclass
from math import sqrt

import numpy as np

from . import limiter_c

# The ufuncs themselves: ndarray.all() goes through a Python wrapper that costs a microsecond
# per call, which adds up at 1 kHz.
_all = np.logical_and.reduce
_max, _min = np.maximum, np.minimum


@dataclass
class LimitReport:
    """Which limits acted during one :meth:`JointLimiter.step` (one bool per kind)."""

    position: bool = False
    velocity: bool = False
    torque: bool = False
    rate: bool = False


class JointLimiter:
    """Rate- and range-limits joint commands; state is the last output position and velocity.

    ``lower``/``upper``/``vmax``/``amax``/``effort`` are per-joint arrays (model order); ``dt`` is
    the tick. :meth:`reset` sets the output to a measured pose (at rest) before the first step.

    The state is :attr:`q_list` and :attr:`v_list` (lists of floats, replaced, never changed in
    place, so a caller may keep them, e.g. in a published message); :attr:`q` and :attr:`v` are
    array copies of them.
    """

    def __init__(self, lower, upper, vmax, amax, effort, dt: float, position_margin: float = 0.0):
        self.lower = np.asarray(lower, dtype=float) + position_margin
        self.upper = np.asarray(upper, dtype=float) - position_margin
        # A margin larger than half the range would invert it: keep the midpoint then.
        with np.errstate(invalid="ignore"):   # (-inf + inf of a continuous joint: never used)
            mid = 0.5 * (np.asarray(lower, dtype=float) + np.asarray(upper, dtype=float))
        bad = self.lower > self.upper
        self.lower[bad] = self.upper[bad] = mid[bad]
        self.vmax = np.asarray(vmax, dtype=float)
        self.amax = np.asarray(amax, dtype=float)
        self.effort = np.asarray(effort, dtype=float)
        self.dt = float(dt)
        self.n = n = self.vmax.size
        self.q_list: list[float] = [0.0] * n
        self.v_list: list[float] = [0.0] * n
        #: True when :attr:`q_list` was checked inside ``[lower, upper]`` as it was made (a pose
        #: set by :meth:`reset` is not: a robot may start outside its range).
        self.inside = False
        # Constants of the stopping curve and the clamp bands, computed once.
        self._adt = self.amax * self.dt
        self._nadt = -self._adt
        self._two_over_a = 2.0 / self.amax
        self._dt2 = self.dt * self.dt
        self._clamp_lo = np.concatenate([self.lower, -self.vmax, -self.effort])
        self._clamp_hi = np.concatenate([self.upper, self.vmax, self.effort])
        #: Per joint, the constants of one step as Python floats:
        #: (two_over_a, amax, adt, -adt, lower, upper).
        self._consts = list(zip(self._two_over_a.tolist(), self.amax.tolist(),
                                self._adt.tolist(), self._nadt.tolist(), self.lower.tolist(),
                                self.upper.tolist()))
        #: The model's velocity limits as a list (``step_lists``'s default).
        self.vmax_list: list[float] = self.vmax.tolist()
        kernel = limiter_c.kernel()
        self._ffi, self._lib = kernel if kernel is not None else (None, None)
        if self._lib is not None:
            ffi = self._ffi
            self._c_consts = ffi.new("double[]", [x for c in self._consts for x in c])
            self._c_vmax = ffi.new("double[]", self.vmax_list)
            self._c_q = ffi.new("double[]", max(n, 1))
            self._c_v = ffi.new("double[]", max(n, 1))

    @property
    def q(self) -> np.ndarray:
        """The output position (a copy)."""
        return np.array(self.q_list)

    @property
    def v(self) -> np.ndarray:
        """The output velocity (a copy)."""
        return np.array(self.v_list)

    def reset(self, q) -> None:
        """Start from pose ``q`` at rest (the robot's measured pose)."""
        self.q_list = np.array(q, dtype=float).reshape(-1).tolist()
        self.v_list = [0.0] * len(self.q_list)
        self.inside = False

    def hold(self) -> None:
        """Freeze the output where it is (velocity zero) at once: only for a robot at rest."""
        self.v_list = [0.0] * len(self.v_list)   # a new list: callers may hold the old one

    @property
    def moving(self) -> bool:
        """True while any joint's output velocity is non-zero (a controlled stop is under way)."""
        return any(self.v_list)

    def clamp_target(self, q, qd, tau, report: LimitReport):
        """Targets clamped into the limits; ``report`` says which clamps acted."""
        packed = np.concatenate([q, qd, tau]).astype(float)
        qc, qdc, tc, _ = self.clamp_packed(packed, report)
        return qc, qdc, tc

    def clamp_packed(self, packed: np.ndarray, report: LimitReport):
        """Clamp ``[q, qd, tau]`` stacked in one array (3n values) in place; return the three
        views and the per-value mask of what was clamped (``None`` if nothing was)."""
        n = self.vmax.size
        clamped = None
        lo, hi = self._clamp_lo, self._clamp_hi
        if not (_all(packed >= lo) and _all(packed <= hi)):
            clamped = (packed < lo) | (packed > hi)
            _min(_max(packed, lo, out=packed), hi, out=packed)
            report.position = bool(clamped[:n].any())
            report.velocity = bool(clamped[n:2 * n].any())
            report.torque = bool(clamped[2 * n:].any())
        else:
            report.position = report.velocity = report.torque = False
        return packed[:n], packed[n:2 * n], packed[2 * n:], clamped

    def step(self, q_target, qd_target, vmax=None, report: LimitReport | None = None):
        """Advance the output one tick toward ``q_target`` (already clamped, finite); return
        (q, qd) as arrays.

        ``vmax`` is a per-joint velocity limit (default: the model's); the start-up ramp passes
        less, a float in (0, 1] scales the model's.
        """
        if vmax is None:
            vm = self.vmax_list
        elif np.isscalar(vmax):
            vm = (self.vmax * float(vmax)).tolist()
        else:
            vm = np.asarray(vmax, dtype=float).tolist()
        q, v, rate = self.step_lists(np.asarray(q_target, dtype=float).tolist(),
                                     np.asarray(qd_target, dtype=float).tolist(), vm)
        if report is not None:
            report.rate = rate
        return np.array(q), np.array(v)

    def step_lists(self, q_target, qd_target, vmax):
        """:meth:`step` on sequences of floats (the driver's hot path): advance the output one
        tick toward ``q_target`` (already clamped, finite) at target velocity ``qd_target``
        under per-joint velocity limits ``vmax`` (:attr:`vmax_list` is the model's); return
        (q, qd, rate) with q and qd the limiter's new lists (keep them, do not change them)
        and ``rate`` whether any joint's output differs from its target by more than 1e-9
        (the rate limit acted)."""
        dt, dt2 = self.dt, self._dt2
        n = self.n
        lib = self._lib
        if (lib is not None and len(q_target) == n and len(qd_target) == n
                and len(vmax) == n and len(self.q_list) == n):
            try:
                flags = lib.secact_limiter_step(
                    n, q_target, qd_target, self._c_vmax if vmax is self.vmax_list else vmax,
                    self.q_list, self.v_list, self._c_consts, dt, dt2, self._c_q, self._c_v)
            except TypeError:
                flags = -1   # not lists or tuples of numbers (arrays): the Python loop
            if flags >= 0:
                unpack = self._ffi.unpack
                q_new, v_new = unpack(self._c_q, n), unpack(self._c_v, n)
                inside, rate = bool(flags & 1), bool(flags & 2)
                if not inside:
                    q_new, v_new = self._keep_inside(q_new, v_new, True)
                    rate = any(abs(qn - qt) > 1e-9 for qn, qt in zip(q_new, q_target))
                self.q_list, self.v_list, self.inside = q_new, v_new, inside
                return q_new, v_new, rate
        q_new: list[float] = []
        v_new: list[float] = []
        qa, va = q_new.append, v_new.append
        inside = True
        rate = False
        for qt, qdt, vm, qi, vi, (two_a, a, adt, nadt, lo_i, hi_i) in zip(
                q_target, qd_target, vmax, self.q_list, self.v_list, self._consts):
            e = qt - qi
            # Largest speed from which the output can still stop at the target under the
            # acceleration limit, on the discrete grid: v*dt + v^2/(2a) <= |e|. (|e| as a
            # conditional: -0.0 may stay, which the sum with dt^2 > 0 makes the same.)
            vb = (sqrt((e if e >= 0.0 else -e) * two_a + dt2) - dt) * a
            # Reach the target in one tick when that is allowed; else follow the stopping
            # curve relative to the target's own velocity (a moving target is tracked without
            # lag). Each clamp is max-then-min, the tie going to the bound as np.maximum /
            # np.minimum have it.
            lo = qdt - vb
            hi = vb + qdt
            x = e / dt
            x = x if x > lo else lo
            x = x if x < hi else hi
            # Never faster toward a position limit than the output can stop from in the
            # distance left (the same stopping curve): a target clamped at a limit while its
            # velocity still points past it had the output arrive at speed and stop in one
            # tick, 30x the acceleration limit. (A joint outside its range: no bound that way.)
            d = qi - lo_i
            if d >= 0.0:
                lo = -((sqrt(d * two_a + dt2) - dt) * a)
                x = x if x > lo else lo
            d = hi_i - qi
            if d >= 0.0:
                hi = (sqrt(d * two_a + dt2) - dt) * a
                x = x if x < hi else hi
            lo = -vm
            x = x if x > lo else lo
            x = (x if x < vm else vm) - vi                 # v_des - v
            x = x if x > nadt else nadt
            vn = vi + (x if x < adt else adt)
            qf = qi + vn * dt
            if not lo_i <= qf <= hi_i:
                inside = False
            elif not rate:
                x = qf - qt
                rate = x > 1e-9 or x < -1e-9
            qa(qf)
            va(vn)
        if not inside:
            q_new, v_new = self._keep_inside(q_new, v_new, True)
            rate = any(abs(qn - qt) > 1e-9 for qn, qt in zip(q_new, q_target))
        self.q_list, self.v_list, self.inside = q_new, v_new, inside
        return q_new, v_new, rate

    def _keep_inside(self, q_free, v_free, stepping: bool):
        # Never step past a limit; a robot that starts outside its range (after a fault) is
        # not jumped inside: the bounds widen to its pose and the target pulls it in smoothly.
        # A joint the bounds moved gets the velocity of the step it made (stepping) or none
        # (braking). Element by element what np.clip(q_free, minimum(lower, q),
        # maximum(upper, q)) and np.where give.
        dt = self.dt
        q_out, v_out = [], []
        for qf, vf, qi, (_, _, _, _, lo_i, hi_i) in zip(q_free, v_free, self.q_list,
                                                       self._consts):
            lo_b = lo_i if lo_i < qi else qi
            hi_b = hi_i if hi_i > qi else qi
            qc = qf if qf > lo_b else lo_b
            qc = qc if qc < hi_b else hi_b
            if qc != qf:
                vf = (qc - qi) / dt if stepping else 0.0
            q_out.append(qc)
            v_out.append(vf)
        return q_out, v_out

    def brake(self):
        """One tick of a controlled stop: every joint's velocity falls toward zero by at most
        ``acceleration_limit * dt``; once at rest the pose is held. Return (q, qd) as arrays."""
        q, v = self.brake_lists()
        return np.array(q), np.array(v)

    def brake_lists(self):
        """:meth:`brake` on lists: return the limiter's new (q, qd) lists (keep them, do not
        change them)."""
        dt = self.dt
        q_new: list[float] = []
        v_new: list[float] = []
        inside = True
        for qi, vi, (_, _, adt, nadt, lo_i, hi_i) in zip(self.q_list, self.v_list,
                                                         self._consts):
            x = vi if vi > nadt else nadt
            x = x if x < adt else adt
            vn = vi - x
            qn = qi + vn * dt
            if not lo_i <= qn <= hi_i:
                inside = False
            q_new.append(qn)
            v_new.append(vn)
        if not inside:
            # Braking from a target inside the range never reaches a limit (the output was on
            # its stopping curve); this only guards a robot that started outside.
            q_new, v_new = self._keep_inside(q_new, v_new, False)
        self.q_list, self.v_list, self.inside = q_new, v_new, inside
        return q_new, v_new
