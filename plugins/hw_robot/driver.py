"""``robot_driver``: the only node that talks to the robot (or to its emulator).

Per tick the driver

1. reads the robot's measured state (``robot_state``) and republishes it into the graph
   (``state``);
2. reads the e-stop channel (``estop``, optional): engaged means hold now, in this same tick;
3. reads the graph's command (``command``, a ``joint_command_t``, or ``motion``, a
   ``motion_sample_t`` from a primary source): it follows one publisher session at a time
   (sequence numbers must grow; another session takes over only after the followed one has been
   silent for ``watchdog_s`` or released the robot, and never one refused before), refuses messages without a valid MAC when
   a shared key is configured, checks joint names and order, finite values and plausible
   ranges, and clamps into the robot model's limits;
4. moves its output toward the command through a per-joint rate limiter (velocity and
   acceleration limits), slower at start-up, starting from the robot's measured pose;
5. holds when commands stop for longer than ``watchdog_s``, when a NaN or an absurd value
   arrives, when the robot's state goes stale, and on e-stop; a hold is a controlled stop
   (decelerating at the acceleration limit), then the pose is held;
6. sends the result to the robot (``robot_command``).

Every intervention is counted in ``ctx.counters`` (totals and per joint as ``what:joint``,
reported in the node status and the run summary). See ``README.md`` for the protocol.
"""
from __future__ import annotations

import math
import time
from operator import mul, sub
from typing import Any, Mapping

import numpy as np

from secact.msgauth import load_key, verify
from secact.msgs import joint_command_t, joint_state_t
from secact.msgtools import joint_command
from secact.node import Node

from .limiter import JointLimiter, LimitReport
from .protocol import SessionGate, check_names, estop_engaged, hold_command

_all = np.logical_and.reduce   # the ufunc: ndarray.all() costs a Python wrapper per call

# Modes of the output stage, for summaries.
INIT, WAIT, TRACK, HOLD = "init", "wait", "track", "hold"

#: A joint within this of its command has finished its start-up ramp, rad: a few encoder
#: counts, so that a robot starting at its first command does not "ramp" through its noise.
RAMP_DONE_TOL = 1e-4

#: The largest watchdog period a graph may set, s. At SIMON's 1 rad/s velocity limit a dead
#: command source moves a joint at most ~0.2 rad before the hold begins.
WATCHDOG_MAX_S = 0.2

# The fields of the two messages the driver builds every tick. It fills every slot itself
# (object.__new__, no __init__ that would set each field twice); start() checks that the
# message types still have exactly these fields.
_STATE_SLOTS = ("utime", "tick", "n", "names", "q", "qd", "tau")
_COMMAND_SLOTS = ("utime", "tick", "n", "names", "q", "qd", "tau_ff", "n_gains", "kp", "kd",
                  "session", "seq", "mac_len", "mac")
_new = object.__new__


def _check_slots(cls, slots) -> None:
    if tuple(getattr(cls, "__slots__", ())) != slots:
        raise RuntimeError(f"{cls.__name__} has the fields {list(cls.__slots__)}; the driver "
                           f"builds {list(slots)}: update robot_driver with the message type")


class RobotDriver(Node):
    """Robot hardware driver (any robot the robot file describes): limits, rate limiting,
    start-up ramp, watchdog with a controlled stop, e-stop, one command source at a time.

    Bind exactly one of ``command`` (joint_command_t) or ``motion`` (motion_sample_t); bind
    ``robot_state`` to the robot's state channel and ``robot_command`` to its command channel.
    Watchdog time is graph time in lockstep and wall time in realtime.
    """

    #: checked when the graph loads (secact.robotnames): the limiter needs both for every joint
    ROBOT_NEEDS = ("velocity_limit", "acceleration_limit")

    SCHEMA = {
        "type": "object", "additionalProperties": False,
        "properties": {
            "watchdog_s": {"type": "number", "exclusiveMinimum": 0, "maximum": WATCHDOG_MAX_S,
                           "default": 0.02,
                           "description": "hold when no valid command came for this long; at "
                                          f"most {WATCHDOG_MAX_S:g} s (a watchdog cannot be "
                                          "switched off)"},
            "state_timeout_s": {"type": "number", "exclusiveMinimum": 0,
                                "maximum": WATCHDOG_MAX_S, "default": 0.02,
                                "description": "hold when the robot state is this old"},
            "estop_timeout_s": {"type": "number", "exclusiveMinimum": 0,
                                "maximum": WATCHDOG_MAX_S, "default": 0.1,
                                "description": "e-stop channel silent this long (after its "
                                               "first message) counts as engaged"},
            "estop_latch": {"type": "boolean", "default": True,
                            "description": "an e-stop holds until the end of the run"},
            "handover": {"enum": ["silence", "never"], "default": "silence",
                         "description": "when another publisher session may take over the "
                                        "command channel: 'silence' = once the followed one "
                                        "has sent nothing valid for watchdog_s (or released "
                                        "it with an empty command); 'never' = only after an "
                                        "explicit release"},
            "startup_speed": {"type": "number", "exclusiveMinimum": 0, "maximum": 1,
                              "default": 0.5,
                              "description": "fraction of the velocity limit for the ramp from "
                                             "the robot's pose to the first command"},
            "startup_speed_max": {"type": "number", "exclusiveMinimum": 0, "maximum": 100,
                                  "default": 2.0,
                                  "description": "and at most this, rad/s (a tenth of it in "
                                                 "m/s for a prismatic joint), whatever the "
                                                 "robot's velocity limits say: a URDF's "
                                                 "placeholder 1000 rad/s made the start-up a "
                                                 "jump"},
            "velocity_scale": {"type": "number", "exclusiveMinimum": 0, "maximum": 1,
                               "default": 1.0, "description": "fraction of the model's "
                                                              "velocity limits to allow"},
            "acceleration_scale": {"type": "number", "exclusiveMinimum": 0, "maximum": 1,
                                   "default": 1.0, "description": "fraction of the model's "
                                                                  "acceleration limits"},
            "position_margin": {"type": "number", "minimum": 0, "maximum": 1.0, "default": 0.0,
                                "description": "keep commands this far inside the joint "
                                               "range, rad"},
            "reject_margin": {"type": "number", "minimum": 0, "maximum": 10.0, "default": 0.2,
                              "description": "a target beyond a joint limit by more than this "
                                             "(rad) is rejected (hold) instead of clamped"},
            "following_error": {"type": "number", "exclusiveMinimum": 0, "maximum": 10.0,
                                "default": 0.5,
                                "description": "hold (and end the run as a fault) when a joint "
                                               "stays this far from the pose sent to it, rad "
                                               "(a tenth of it in m for a prismatic joint), "
                                               "for following_error_s: the robot is not "
                                               "following (torque on its limit, a stop, a "
                                               "collision)"},
            "following_error_s": {"type": "number", "exclusiveMinimum": 0,
                                  "maximum": WATCHDOG_MAX_S, "default": 0.1,
                                  "description": "how long the following error must last, s"},
            "reject_factor": {"type": "number", "minimum": 1, "maximum": 100.0, "default": 3.0,
                              "description": "a target velocity or feedforward torque above "
                                             "this multiple of its limit is rejected (hold)"},
        },
    }

    @classmethod
    def validate_params(cls, params, base_dir, defaults):
        """The driver needs the graph's robot; its finite velocity and acceleration limits for
        every joint (the rate limiter's) are checked through ``ROBOT_NEEDS`` by the graph
        loader, on the robot as the run loads it (derived data included)."""
        if not defaults.get("robot"):
            return [((), "the driver needs the graph's defaults.robot")]
        return []

    # ------------------------------------------------------------------ set-up
    def start(self) -> None:
        """Load the limits from the robot model; nothing is sent before the robot's pose is
        known."""
        robot = self.ctx.robot
        p = self.params
        self.names = list(robot.joint_names)
        self.n = n = robot.dof
        #: the prismatic joints' indices (their tracking error is in m, the others' in rad)
        self.prismatic = [i for i, j in enumerate(robot.joints) if j.is_prismatic]
        revolute = np.ones(n, bool)
        revolute[self.prismatic] = False
        #: joint kind -> (its joints' mask, their indices), for the tracking error per kind
        self._kinds = {kind: (mask, np.flatnonzero(mask))
                       for kind, mask in (("rad", revolute), ("m", ~revolute)) if mask.any()}
        self.lower, self.upper = robot.lower.copy(), robot.upper.copy()
        self.vmax = robot.velocity_limit * p["velocity_scale"]
        self.amax = robot.acceleration_limit * p["acceleration_scale"]
        self.effort = robot.effort_limit.copy()
        for what, arr in (("velocity", self.vmax), ("acceleration", self.amax)):
            if not np.all(np.isfinite(arr) & (arr > 0)):
                bad = [self.names[i] for i in np.flatnonzero(~np.isfinite(arr))]
                raise ValueError(f"robot model has no {what} limit for joint(s) {bad}; the "
                                 f"driver needs finite limits to rate-limit")
        self.limiter = JointLimiter(self.lower, self.upper, self.vmax, self.amax, self.effort,
                                    self.ctx.dt, p["position_margin"])
        #: per joint the following error that holds the robot (rad; m for a prismatic joint)
        self.follow_bound = np.full(n, float(p["following_error"]))
        self.follow_bound[self.prismatic] *= 0.1
        self.follow_bound_rad = float(p["following_error"])
        cap = np.full(n, float(p["startup_speed_max"]))
        cap[self.prismatic] *= 0.1
        self.vmax_start = np.minimum(self.vmax * p["startup_speed"], cap)
        self.inv_vmax = 1.0 / self.vmax
        # Reject band of a command, [q, qd, tau] packed (one comparison per tick).
        m, f = p["reject_margin"], p["reject_factor"]
        self.reject_lo = np.concatenate([self.lower - m, -f * self.vmax, -f * self.effort])
        self.reject_hi = np.concatenate([self.upper + m, f * self.vmax, f * self.effort])
        self.final_lo, self.final_hi = self.lower - 1e-12, self.upper + 1e-12
        self.packed = np.empty(3 * n)
        self.zero_list = [0.0] * n
        # The hot path works on the messages' own lists with Python floats (see _read_command,
        # tick): per joint (lo, hi) of q, qd and tau_ff inside which a command needs neither a
        # rejection nor a clamp (the clamp band: it lies inside the reject band).
        lo, hi = self.limiter._clamp_lo.tolist(), self.limiter._clamp_hi.tolist()
        self.clamp_bands = list(zip(lo[:n], hi[:n], lo[n:2 * n], hi[n:2 * n], lo[2 * n:],
                                    hi[2 * n:]))
        lib = self.limiter._lib    # the compiled test where there is one (limiter_c.py)
        self._c_inside_band = self._c_band = None
        if lib is not None:
            self._c_band = self.limiter._ffi.new("double[]",
                                                 [x for b in self.clamp_bands for x in b])
            self._c_inside_band = lib.secact_inside_band
        self.vmax_list = self.limiter.vmax_list
        self.vmax_start_list = self.vmax_start.tolist()
        self.inv_vmax_list = self.inv_vmax.tolist()
        self.final_bands = list(zip(self.final_lo.tolist(), self.final_hi.tolist()))
        _check_slots(joint_state_t, _STATE_SLOTS)
        _check_slots(joint_command_t, _COMMAND_SLOTS)
        self.key = load_key()
        self.realtime = self.ctx.mode == "realtime"
        self.mode = INIT
        self.hold_reason = ""
        # Per joint: has it reached its command since start-up (or since the last hold)? Until
        # then it moves at start-up speed; a joint whose target is unreachable (too fast)
        # must not keep the others slow.
        self.ramp_done = [False] * n
        self.ramp_all = False        # every entry of ramp_done is True
        self.q_meas = None
        self.state_msg = None
        self.last_state_msg = None
        self.last_state_tick = None
        self.last_state_time = None
        self.last_cmd_msg = None
        self.last_cmd_tick = None
        self.last_cmd_time = None
        self.session = None          # the publisher session followed (see README)
        self.gate = SessionGate(p["watchdog_s"])   # remembers interleaved (rogue) sessions
        self.last_seq = 0
        self.session_time = None     # when the followed session last sent something valid
        self.released = False
        self.target = None           # (q, qd, tau_ff) after clamping
        self.tau_list = self.zero_list
        self.estopped = False
        self.estop_reason = ""
        self.last_estop_msg = None
        self.estop_session = None
        self.estop_seq = 0
        self.last_estop_time = None
        self.reject_hold = False
        self.reject_reason = ""
        #: commands of the followed stream ignored as malformed since its last valid one (the
        #: stream went on, unusable: not a stream that stopped)
        self.ignored_since_valid = 0
        self.ignored_reason = ""
        self.state_untrusted = False  # latched: a second state stream (or a restart) seen
        self.state_reason = ""
        self.follow_since = None     # when the following error went over its bound
        self.follow_hold = False     # latched: the robot did not follow (a fault)
        self.follow_reason = ""
        self.watchdog_tripped = False
        self.state_stale = False
        self.ticks_by_mode = {INIT: 0, WAIT: 0, TRACK: 0, HOLD: 0}
        self.watchdog_latency: list[float] = []   # s from the last valid command to the hold
        self.events: list[tuple[int, str]] = []   # (tick, what) of holds, handovers, resumes
        self.fresh = False
        self.max_speed_ratio = 0.0
        self.max_track_error = 0.0
        #: the first message of each warning counter (a run-end fault quotes it)
        self.first_warning: dict[str, str] = {}
        #: (largest |command - limited output| on a rate-limited tick, its joint)
        self.max_lag = (0.0, 0)
        #: the largest |q_cmd - q_meas| per joint kind: {"rad" | "m": (error, joint index)}
        self.track_error_by_kind: dict[str, tuple[float, int]] = {}

    def _now(self, k: int) -> float:
        # Graph time in lockstep keeps runs deterministic; wall time in realtime is what the
        # robot experiences when a process upstream stalls.
        return time.monotonic() if self.realtime else k * self.ctx.dt

    def _count_joints(self, what: str, mask: np.ndarray) -> None:
        c = self.ctx.counters
        for j in np.flatnonzero(mask):
            c[f"{what}:{self.names[j]}"] += 1

    def _ignore_malformed(self, why: str, followed: bool = True) -> None:
        """A command ignored as malformed (``why``): counted and said; one of the followed
        stream is also counted against it (the stream went on, unusable)."""
        self._warn("malformed", "command ignored: %s", why)
        if followed:
            self.ignored_since_valid += 1
            self.ignored_reason = why

    def _warn(self, counter: str, fmt: str, *args) -> None:
        c = self.ctx.counters
        c[counter] += 1
        if c[counter] == 1:
            self.first_warning[counter] = fmt % args
        if c[counter] <= 3:
            self.ctx.log.warning(fmt, *args)

    # ------------------------------------------------------------------ inputs
    def _read_state(self, msg, now: float) -> None:
        if msg is None or msg is self.last_state_msg or msg.tick == self.last_state_tick:
            return   # no new sample (README: a state whose tick did not change)
        self.last_state_msg = msg
        if self.last_state_tick is not None and msg.tick < self.last_state_tick:
            # The robot's tick went back: a second state stream on the channel (another
            # robot's bridge on the same bus) or a restarted bridge. Neither pose can be
            # trusted to be this robot's: hold at the pose last sent, and end as a fault.
            self.ctx.counters["state_tick_back"] += 1
            if not self.state_untrusted:
                self.state_untrusted = True
                self.state_reason = (f"the robot state's tick went back from "
                                     f"{self.last_state_tick} to {msg.tick}: a second robot "
                                     f"state stream on the channel (another robot or graph on "
                                     f"the same channels: give each its own channel_prefix) "
                                     f"or a restarted robot bridge")
                self.ctx.log.warning("%s; holding at the pose last sent", self.state_reason)
                self.events.append((int(msg.tick), "state tick back"))
            return
        self.last_state_tick = msg.tick
        why = None
        if msg.names != self.names:
            why = check_names(msg, self.names) or "joint names differ"
        else:
            q, n = msg.q, self.n
            try:
                # The sum of finite values is finite unless it overflows (then the exact test
                # below decides); a sum of floats is a float (anything else: the exact test).
                s = (sum(q) + sum(msg.qd) + sum(msg.tau)
                     if len(q) == n and len(msg.qd) == n and len(msg.tau) == n else None)
            except TypeError:
                s = None
            if type(s) is not float or s - s != 0.0:
                q = np.array(msg.q, dtype=float)
                if (q.size != n or len(msg.qd) != n or len(msg.tau) != n
                        or not all(map(math.isfinite, msg.qd))
                        or not all(map(math.isfinite, msg.tau))
                        or not _all(np.isfinite(q))):
                    why = check_names(msg, self.names) or "non-finite values"
                else:
                    q = q.tolist()
        if why is not None:
            self._warn("malformed_state", "robot state rejected: %s", why)
            return
        self.state_msg = msg
        self.q_meas = q              # a sequence of floats (the message's own)
        self.last_state_time = now

    def _authentic(self, msg) -> bool:
        """With a shared key configured, only messages with a valid MAC count."""
        if self.key is None:
            return True
        if not hasattr(msg, "mac_len") or not verify(msg, self.key):
            self._warn("unauthenticated", "refused a message without a valid MAC "
                       "(a shared key is configured)")
            return False
        return True

    def _read_estop(self, msg, now: float) -> None:
        if msg is not None and msg is not self.last_estop_msg:
            self.last_estop_msg = msg
            ok = self._authentic(msg)
            if ok and msg.session:
                # One e-stop publisher at a time; a new one after silence (a restarted
                # bridge). A replayed "released" must not release a latched stop.
                if self.estop_session is None or (
                        msg.session != self.estop_session and self.last_estop_time is not None
                        and now - self.last_estop_time > self.params["estop_timeout_s"]):
                    self.estop_session, self.estop_seq = msg.session, 0
                if msg.session != self.estop_session or msg.seq <= self.estop_seq:
                    self.ctx.counters["estop_refused"] += 1
                    ok = estop_engaged(msg)   # anyone may press it; nobody else may release
                else:
                    self.estop_seq = msg.seq
            if not ok:
                if estop_engaged(msg) and msg.session:
                    self._engage_estop(msg.message or "e-stop pressed (foreign publisher)")
            else:
                self.last_estop_time = now
                if estop_engaged(msg):
                    self._engage_estop(msg.message or "e-stop pressed")
                elif self.estopped and not self.params["estop_latch"]:
                    self.estopped = False
                    self.ctx.counters["estop_released"] += 1
        elif (self.last_estop_time is not None
              and now - self.last_estop_time > self.params["estop_timeout_s"]):
            # An e-stop channel that falls silent is treated as pressed (fail-safe).
            self._engage_estop("e-stop channel silent")

    def _engage_estop(self, reason: str) -> None:
        if not self.estopped:
            self.estopped = True
            self.estop_reason = reason
            self.ctx.counters["estop"] += 1
            self.ctx.log.warning("e-stop: %s; holding", reason)

    def _accept_session(self, msg, now: float, k: int) -> bool:
        """The session rule: follow one publisher session at a time (README "Who may
        command"). Returns whether ``msg`` may be used; counts what is refused."""
        s, seq = msg.session, msg.seq
        c = self.ctx.counters
        gate = self.gate
        if s == self.session:
            if seq <= self.last_seq:
                self._warn("replayed", "refused a command with sequence number %d <= %d "
                           "(replayed or reordered)", seq, self.last_seq)
                return False
            gate.followed_spoke()
            return True
        silent = (self.session_time is None
                  or now - self.session_time > self.params["watchdog_s"] + 1e-9)
        if self.released:
            gate.release()
        if gate.may_take_over(s, self.session is None or self.released
                              or (silent and self.params["handover"] == "silence")):
            if self.session is not None:
                c["session_handover"] += 1
                self.events.append((k, "handover"))
                self.ctx.log.warning("command source: now following publisher session %x "
                                     "(the previous one %s)", s,
                                     "released it" if self.released else "went silent")
            self.session, self.last_seq, self.released = s, 0, False
            gate.session = s
            gate.pending.clear()
            self._restart_ramp()   # a new source starts with the start-up ramp
            return True
        # A stream refused while the followed one keeps sending is a rogue, not a restarted
        # source: it must not take over when the followed one stalls.
        self._warn("foreign_session", "refused a command from publisher session %x while "
                   "following %x (interleaved stream)", s, self.session)
        return False

    def _read_command(self, inputs: Mapping[str, Any], now: float, k: int) -> None:
        msg = inputs.get("command")
        if type(msg) is list:
            # every command that came since the last tick (another process's, outside
            # lockstep): each through the session rule, so an interleaved stream is seen and
            # refused even when its messages, not the followed one's, come last
            for m in msg:
                self._take_command(m, False, now, k)
            return
        is_motion = False
        if msg is None:
            msg = inputs.get("motion")
            is_motion = msg is not None
        self._take_command(msg, is_motion, now, k)

    def _take_command(self, msg, is_motion: bool, now: float, k: int) -> None:
        """One command (or motion sample) read: the session rule, the checks, the target."""
        if msg is None or msg is self.last_cmd_msg:
            return  # nothing new: the watchdog decides
        self.last_cmd_msg = msg
        c = self.ctx.counters
        if is_motion:
            # motion_sample_t carries no session: new by tick, refused under a shared key.
            if msg.tick == self.last_cmd_tick or not self._authentic(msg):
                return
            self.last_cmd_tick = msg.tick
        else:
            if self.key is not None and not self._authentic(msg):
                return
            if int(msg.n) != 0 and msg.names != self.names:
                # before the session rule: a sender that cannot drive this robot (a mis-wired
                # one, another robot's) must not claim the session and lock the valid one out
                self._ignore_malformed(check_names(msg, self.names) or "joint names differ",
                                       self.session is not None and msg.session == self.session)
                return
            if not self._accept_session(msg, now, k):
                return
            self.last_seq = msg.seq
            self.session_time = now
            if int(msg.n) == 0:
                # The followed publisher releases the robot (explicit handover): hold.
                self.released = True
                self.target = None
                c["released"] += 1
                self.events.append((k, "released"))
                return
        if msg.names != self.names:
            self._ignore_malformed(check_names(msg, self.names) or "joint names differ")
            return
        q, qd = msg.q, msg.qd
        tau = self.zero_list if is_motion else msg.tau_ff
        if self._inside_clamp_band(q, qd, tau):
            # The common case: nothing to reject, nothing to clamp; the message's own values
            # are the target.
            if not is_motion and int(msg.n_gains) > 0:
                c["gains_ignored"] += 1   # gains are not forwarded (_check_and_clamp)
            self.target = (q, qd, tau if type(tau) is list else list(tau))
        elif not self._check_and_clamp(msg, is_motion):
            return
        self.last_cmd_time = now
        self.reject_hold = False
        self.ignored_since_valid = 0
        self.fresh = True

    def _inside_clamp_band(self, q, qd, tau) -> bool:
        """Whether every value of a command (sequences of numbers) lies inside the clamp
        band: then it needs neither a rejection nor a clamp (NaN fails every comparison)."""
        n = self.n
        try:
            if len(q) != n or len(qd) != n or len(tau) != n:
                return False
            if self._c_inside_band is not None:
                try:
                    return bool(self._c_inside_band(n, q, qd, tau, self._c_band))
                except (TypeError, OverflowError):
                    pass   # not lists or tuples of floats (arrays, huge ints): the loop below
            for a, b, t, (ql, qh, vl, vh, tl, th) in zip(q, qd, tau, self.clamp_bands):
                if not (ql <= a <= qh and vl <= b <= vh and tl <= t <= th):
                    return False
        except TypeError:
            return False   # not numbers: the exact path below says what is wrong
        return True

    def _check_and_clamp(self, msg, is_motion: bool) -> bool:
        """The exact path for a command outside the clamp band (or of odd shape): refuse a
        malformed one, hold on NaN or a value far beyond a limit, else clamp it into the limits
        (counted) and make it the target. Returns whether it became the target."""
        n = self.n
        c = self.ctx.counters
        packed = self.packed
        try:
            packed[:n] = msg.q
            packed[n:2 * n] = msg.qd
            if is_motion:
                packed[2 * n:] = 0.0
            else:
                packed[2 * n:] = msg.tau_ff
        except (ValueError, TypeError):
            self._ignore_malformed(check_names(msg, self.names) or "field lengths differ")
            return False
        # One fused test: inside the reject band (NaN fails every comparison).
        if not (_all(packed >= self.reject_lo) and _all(packed <= self.reject_hi)):
            if not np.isfinite(packed).all():
                c["nan_rejected"] += 1
                self.reject_reason = "NaN or inf in a command"
                self._count_joints("nan_rejected", ~np.isfinite(packed.reshape(3, n)).all(0))
            else:
                c["out_of_range"] += 1
                self.reject_reason = "command far beyond a limit"
                bad = (packed < self.reject_lo) | (packed > self.reject_hi)
                self._count_joints("out_of_range", bad.reshape(3, n).any(0))
            self.reject_hold = True
            return False
        if not is_motion and int(msg.n_gains) > 0:
            # The robot's real-time PC runs its own fixed PID gains; gains from the graph are not
            # forwarded (counted so a stage that expects them to act is noticed).
            c["gains_ignored"] += 1
        rep = LimitReport()
        work = packed.copy()
        q, qd, tau, clamped = self.limiter.clamp_packed(work, rep)
        if clamped is not None:
            c["clamped_position"] += rep.position
            c["clamped_velocity"] += rep.velocity
            c["clamped_torque"] += rep.torque
            for i, what in enumerate(("clamped_position", "clamped_velocity", "clamped_torque")):
                self._count_joints(what, clamped[i * n:(i + 1) * n])
        self.target = (q.tolist(), qd.tolist(), tau.tolist())
        return True

    # ------------------------------------------------------------------ tick
    def tick(self, k, inputs):
        """One driver cycle; always returns a robot command (``n = 0`` before the robot's pose
        is known) and the measured state once there is one."""
        now = time.monotonic() if self.realtime else k * self.ctx.dt
        c = self.ctx.counters
        self._read_state(inputs.get("robot_state"), now)
        estop = inputs.get("estop")
        if estop is not None or self.last_estop_time is not None:
            self._read_estop(estop, now)
        self.fresh = False
        self._read_command(inputs, now, k)
        if self.q_meas is None:
            # The robot's pose is unknown: send the empty command ("hold where you are").
            self.ticks_by_mode[INIT] += 1
            return {"robot_command": hold_command()}
        sm = self.state_msg
        st = _new(joint_state_t)
        st.utime = st.tick = 0
        st.n, st.names, st.q, st.qd, st.tau = sm.n, sm.names, sm.q, sm.qd, sm.tau
        if self.mode == INIT:
            # First measured pose: the output starts exactly there, so there is no jump.
            self.limiter.reset(self.q_meas)
            self.mode = WAIT

        reason = self._hold_reason(now)
        lim = self.limiter
        if reason:
            if self.mode != HOLD or reason != self.hold_reason:
                self.ctx.log.info("holding at tick %d: %s", k, reason)
            if self.mode != HOLD:
                c["holds"] += 1
                self.events.append((k, "hold"))
            self.mode, self.hold_reason = HOLD, reason
            # Controlled stop: decelerate at the acceleration limit, then hold the pose.
            if lim.moving:
                q_out, qd_out = lim.brake_lists()
                c["braking_ticks"] += 1
            else:
                q_out, qd_out = lim.q_list, self.zero_list
            self._restart_ramp()   # resuming later ramps at start-up speed again
            c["held_ticks"] += 1
        elif self.target is None:
            self.mode = WAIT   # pose known, no command yet (or released): stop, then hold
            q_out, qd_out = (lim.brake_lists() if lim.moving else (lim.q_list, self.zero_list))
        else:
            if self.mode == HOLD:
                c["resumed"] += 1
                self.events.append((k, "resume"))
            self.mode, self.hold_reason = TRACK, ""
            q_t, qd_t, tau_t = self.target
            if not self.fresh:
                # No new command this tick: the target stands still (a stale target velocity
                # would be extrapolated); the output brakes onto the last commanded pose.
                qd_t = self.zero_list
            all_done = self.ramp_all
            if all_done:
                vmax = self.vmax_list
            else:
                vmax = [v if d else v0 for v, v0, d in
                        zip(self.vmax_list, self.vmax_start_list, self.ramp_done)]
            q_out, qd_out, rate = lim.step_lists(q_t, qd_t, vmax)
            if not all_done:
                # Reached (to within encoder noise): full speed from now on.
                done = self.ramp_done
                for j, (a, b) in enumerate(zip(q_out, q_t)):
                    if abs(a - b) <= RAMP_DONE_TOL:
                        done[j] = True
                self.ramp_all = all(done)
            if rate:
                c["rate_limited"] += 1
                if not all_done and not self.ramp_all:
                    c["startup_ramp"] += 1
                # how far the limited output fell behind its command: the summary says it
                lag = [abs(a - b) for a, b in zip(q_t, q_out)]
                top = max(lag)
                if top > self.max_lag[0]:
                    self.max_lag = (top, lag.index(top))
            self.tau_list = tau_t
            ratio = float(max(map(abs, map(mul, qd_out, self.inv_vmax_list))))
            if ratio > self.max_speed_ratio:
                self.max_speed_ratio = ratio
        self.ticks_by_mode[self.mode] += 1
        if self.prismatic:  # m and rad apart, every tick
            over = self._note_track_error(q_out)
        else:
            err = float(max(map(abs, map(sub, self.q_meas, q_out))))
            if err > self.max_track_error:
                self.max_track_error = err
                self._note_track_error(q_out)
            over = err > self.follow_bound_rad
        if over:
            self._following_error(q_out, now, k)
        elif self.follow_since is not None:
            self.follow_since = None
        if not lim.inside:
            # The limiter checked its output against its (narrower) range as it made it; only
            # a pose it did not make (the robot's own, after reset) needs the final check.
            q_out = self._final_check(q_out)
        cmd = _new(joint_command_t)
        cmd.utime = cmd.tick = 0
        cmd.n, cmd.names = self.n, self.names
        cmd.q, cmd.qd, cmd.tau_ff = q_out, qd_out, self.tau_list
        cmd.n_gains, cmd.kp, cmd.kd = 0, [], []
        cmd.session = cmd.seq = cmd.mac_len = 0
        cmd.mac = b""
        return {"state": st, "robot_command": cmd}

    def _following_error(self, q_out, now: float, k: int) -> None:
        """A joint is beyond its following-error bound this tick: once that has lasted
        ``following_error_s``, hold the robot where it is (the pose it cannot leave, so the
        hold does not keep its motors fighting it) until the run ends, which it ends as a
        fault."""
        if self.follow_since is None or self.state_untrusted:
            self.follow_since = now
            return
        if self.follow_hold or now - self.follow_since < self.params["following_error_s"] - 1e-9:
            return
        err = np.abs(np.subtract(self.q_meas, q_out))
        j = int(np.argmax(err / self.follow_bound))
        unit = (f"{1e3 * err[j]:.0f} mm" if j in self.prismatic else
                f"{np.degrees(err[j]):.1f} deg")
        self.follow_hold = True
        self.follow_reason = (f"following error: {self.names[j]} {unit} from the pose sent to "
                              f"it for {self.params['following_error_s']:g} s (bound "
                              f"{self.params['following_error']:g} rad)")
        self.ctx.log.warning("%s at tick %d; holding where the robot is", self.follow_reason, k)
        self.ctx.counters["following_error"] += 1
        self.events.append((k, "following error"))
        self.limiter.reset(self.q_meas)

    def _restart_ramp(self) -> None:
        """Every joint moves at start-up speed again until it reaches its command."""
        if self.ramp_all or True in self.ramp_done:
            self.ramp_done = [False] * self.n
            self.ramp_all = False

    def _hold_reason(self, now: float) -> str:
        p = self.params
        if self.estopped:
            return f"e-stop ({self.estop_reason})"
        if self.state_untrusted:
            return "robot state untrusted (its tick went back)"
        if self.follow_hold:
            return self.follow_reason
        if self.reject_hold:
            return f"rejected command ({self.reject_reason})"
        if (self.last_state_time is not None
                and now - self.last_state_time > p["state_timeout_s"] + 1e-9):
            if not self.state_stale:
                self.state_stale = True
                self.ctx.counters["state_timeout"] += 1
            return "robot state stale"
        self.state_stale = False
        if self.released:
            return "command source released the robot"
        if (self.last_cmd_time is not None
                and now - self.last_cmd_time > p["watchdog_s"] + 1e-9):
            if not self.watchdog_tripped:
                self.watchdog_tripped = True
                self.ctx.counters["watchdog_hold"] += 1
                self.watchdog_latency.append(now - self.last_cmd_time)
                self.ctx.log.warning("watchdog: no valid command for %.1f ms; holding",
                                     1e3 * (now - self.last_cmd_time))
            return "watchdog (commands stopped)"
        self.watchdog_tripped = False
        return ""

    def _final_check(self, q_out: list) -> list:
        # Last line of defence: nothing non-finite or outside the range ever leaves the driver.
        # The limiter guarantees this already, so this counter staying 0 is part of the tests.
        # (NaN fails both comparisons, so one test per joint covers it.)
        for x, (lo, hi) in zip(q_out, self.final_bands):
            if not lo <= x <= hi:
                break
        else:
            return q_out
        qa = np.array(q_out, dtype=float)
        q_meas = np.array(self.q_meas, dtype=float)
        ok = np.isfinite(qa)
        inside = (qa >= self.final_lo) & (qa <= self.final_hi)
        start_outside = ~inside & ok & (np.abs(qa - q_meas) < 1e-9)
        if np.all(ok & (inside | start_outside)):
            return q_out    # the robot itself starts outside its range; we pull it in slowly
        self.ctx.counters["final_clip"] += 1
        q_safe = np.where(ok, np.clip(qa, self.lower, self.upper), q_meas)
        self.limiter.reset(q_safe)
        return q_safe.tolist()

    # ------------------------------------------------------------------ reporting
    def stop(self):
        """Leave the robot held: a last command freezes the pose last sent, at zero velocity (or,
        when the pose was never known or the output still moves, the empty "hold where you
        are" command, on which the robot side makes its own controlled stop). The robot's own
        watchdog holds it too, should this message be lost. A run that ends holding because
        the driver rejected its input is reported as a fault (``secact run`` exits 1)."""
        c = self.ctx.counters
        if getattr(self, "state_untrusted", False):
            self.ctx.report_fault(f"driver ended holding: {self.state_reason}")
        elif getattr(self, "mode", None) == HOLD and self.hold_reason == "robot state stale":
            self.ctx.report_fault(
                f"driver ended holding: the robot state stopped coming (its last "
                f"{self.params['state_timeout_s'] * 1e3:g} ms had none the driver could use; "
                f"{c['malformed_state']} refused as malformed): the robot's bridge or emulator "
                f"stopped, or sends states the driver refuses")
        if getattr(self, "ticks_by_mode", None) is not None and self.last_cmd_msg is None \
                and not self.ticks_by_mode[TRACK] and not self.ctx.run_fault:
            # (a run ending on another node's fault: that is why no command came, said there)
            self.ctx.report_fault(
                f"the driver got no command in the whole run ({sum(self.ticks_by_mode.values())}"
                f" tick(s)): nothing came on its command input; is the technique side running, "
                f"on this bus and channel_prefix, with this graph?")
        if getattr(self, "follow_hold", False):
            self.ctx.report_fault(
                f"driver ended holding: {self.follow_reason}: the robot did not follow its "
                f"commands (its torque on the effort limit, a joint stop or a collision: the "
                f"emulator's summary says which it met; a motion it can carry, or gains or "
                f"effort limits that carry it)")
        elif getattr(self, "mode", None) == HOLD and self.reject_hold:
            self.ctx.report_fault(
                f"driver ended holding: {self.hold_reason}; {c['nan_rejected']} NaN/inf and "
                f"{c['out_of_range']} out-of-range command(s) rejected")
        elif c["nan_rejected"] or c["out_of_range"]:
            # held mid-run on commands that are never normal (NaN, or far beyond a limit:
            # a motion 5x over a velocity limit was held half the run, with exit 0)
            joints = sorted({k.split(":", 1)[1] for k in c if k.startswith(
                ("nan_rejected:", "out_of_range:"))})
            self.ctx.report_fault(
                f"the driver rejected {c['nan_rejected']} NaN/inf and {c['out_of_range']} "
                f"far-beyond-a-limit command(s) during the run (joints: "
                f"{', '.join(joints[:6]) or '?'}{', ...' if len(joints) > 6 else ''}; the "
                f"band is {self.params['reject_factor']:g}x the velocity and effort limits, "
                f"{self.params['reject_margin']:g} beyond the position range) and held the "
                f"robot on them: what feeds it must stay inside the robot's limits (a motion "
                f"too fast for them: slow it, e.g. the source's time_scale)")
        elif (getattr(self, "mode", None) == HOLD and self.hold_reason.startswith("watchdog")
              and self.ignored_since_valid):
            # the commands did not stop: they came, and could not be used
            self.ctx.report_fault(
                f"driver ended holding: the {self.ignored_since_valid} command(s) that came "
                f"after the last valid one were ignored (the last: {self.ignored_reason}), so "
                f"the watchdog held the robot; what feeds the driver must give every joint "
                f"of robot '{self.ctx.robot.name}' in the robot's order")
        if c["malformed"] and not getattr(self, "ticks_by_mode", {}).get(TRACK):
            # a few ignored commands are a glitch the watchdog covers; none ever followed is
            # a graph whose commands cannot drive this robot
            names = ", ".join(self.names[:4]) + (", ..." if self.n > 4 else "")
            self.ctx.report_fault(
                f"the driver followed no command: all {c['malformed']} it got were ignored "
                f"({self.first_warning.get('malformed', 'malformed')}); what feeds it must give "
                f"every joint of robot '{self.ctx.robot.name}' in the robot's order ({names}): "
                f"a source's 'joints:' left out, or listing them all")
        if getattr(self, "q_meas", None) is None:
            return {"robot_command": hold_command()}
        if self.limiter.moving:
            # Still moving: freezing the pose here would stop it in one tick. The empty command
            # makes the robot side stop under its own acceleration limit and hold (README).
            self.ctx.counters["final_hold"] += 1
            return {"robot_command": hold_command()}
        self.limiter.hold()
        self.ctx.counters["final_hold"] += 1
        return {"robot_command": joint_command(self.names, self.limiter.q.copy(),
                                               np.zeros(self.n), np.zeros(self.n))}

    @classmethod
    def validate_wiring(cls, inputs, outputs):
        """Exactly one of ``command`` and ``motion`` must be bound."""
        bound = [p for p in ("command", "motion") if p in inputs]
        if len(bound) != 1:
            what = "neither" if not bound else "both"
            return [(("inputs",), f"bind exactly one of 'command' (joint_command_t) or "
                                  f"'motion' (motion_sample_t); {what} is bound")]
        return []

    def _note_track_error(self, q_out) -> bool:
        """Keep the largest |q_cmd - q_meas| of each joint kind and its joint (without a
        prismatic joint run only when the largest grew: rarely, after the first ticks); returns
        whether a joint is beyond its following-error bound."""
        err = np.abs(np.subtract(self.q_meas, q_out))
        for kind, (mask, index) in self._kinds.items():
            j = int(index[np.argmax(err[mask])])
            if err[j] > self.track_error_by_kind.get(kind, (0.0, 0))[0]:
                self.track_error_by_kind[kind] = (float(err[j]), j)
        return bool((err > self.follow_bound).any())

    def _track_error_line(self) -> str:
        """The largest tracking error of each joint kind, in deg and mm, with its joint."""
        parts = []
        for kind, (err, j) in sorted(self.track_error_by_kind.items(), reverse=True):
            value = f"{np.degrees(err):.2f} deg" if kind == "rad" else f"{1e3 * err:.2f} mm"
            parts.append(f"{value} ({self.names[j]})")
        return "largest |q_cmd - q_meas| " + (", ".join(parts) or "0")

    def summary(self) -> list[str]:
        """Ticks per mode and the largest speed used, for the run summary."""
        if not hasattr(self, "ticks_by_mode"):
            return []
        t = self.ticks_by_mode
        lines = [f"ticks: {t[TRACK]} tracking, {t[HOLD]} holding, {t[WAIT]} waiting for a "
                 f"command, {t[INIT]} before the robot's pose was known",
                 f"largest commanded speed {100 * self.max_speed_ratio:.0f} % of the velocity "
                 f"limit; {self._track_error_line()}"]
        lag, j = self.max_lag
        if self.ctx.counters.get("rate_limited") and lag > 0.01:
            value = (f"{1e3 * lag:.1f} mm" if j in self.prismatic else
                     f"{np.degrees(lag):.1f} deg")
            lines.append(f"rate-limited on {self.ctx.counters['rate_limited']} tick(s): the "
                         f"output fell up to {value} behind its command ({self.names[j]}): "
                         f"the command moved faster than the velocity and acceleration limits "
                         f"allow, and the robot followed it more slowly")
        wd = self.params["watchdog_s"]
        for lat in self.watchdog_latency:
            # held at its first tick past the watchdog time: far past it, the driver's own
            # loop did not run in between (the robot-side process was stopped or stalled)
            stalled = lat > wd + 2 * self.ctx.dt + 0.005
            lines.append(f"watchdog held the robot {1e3 * lat:.1f} ms after the last valid "
                         f"command (watchdog {1e3 * wd:.0f} ms"
                         + (f"; this process itself did not tick for about "
                            f"{1e3 * (lat - wd):.0f} ms of it: stopped or stalled, so it held "
                            f"at its first tick after" if stalled else "") + ")")
        if self.mode == HOLD:
            lines.append(f"ended holding: {self.hold_reason}")
        return lines

    def control_loops(self) -> list:
        """The robot's own tracking loop (hardware gains, reflected rotor inertia, one tick of
        bus delay), for the pre-deployment stability check."""
        try:
            from secact.stability import hardware_loop
        except ImportError:  # stability module not installed: nothing to declare
            return []
        return [hardware_loop(f"{self.ctx.name}.hardware", self.ctx.name, self.ctx.robot,
                              delay_ticks=1, rate_hz=self.ctx.rate_hz)]
