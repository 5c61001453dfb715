"""``robot_emulator``: a robot's hardware behind the robot protocol, simulated.

It stands where the robot's real-time PC and EtherCAT network would be: it takes the driver's
commands, runs the robot's own stiff joint servo (the hardware PID gains of the robot model,
reflected rotor inertia, Coulomb + viscous friction, torque saturation at the effort limits) in
the graph's simulator backend at the graph rate, applies scripted pushes, and publishes what the
robot's sensors would report: encoder-quantised positions, noisy velocities and noisy joint
torques from the torque sensors. The push actually applied is published on ``truth``.

Timing (one tick, ``t_k = k dt``): the state published at tick ``k`` is sampled at ``t_k``,
before the step; then the command received (from tick ``k - 1``, bind it with ``delay: 1``) and
the push at ``t_k`` are applied over ``[t_k, t_k + dt]``. So a command computed from the sample
of tick ``k`` acts from ``t_{k+1}``: one cycle of transport delay, as on the real bus, and the
``utime`` the scheduler stamps on the state is its sampling time.

Robot-side safety, as the real bridge must do it (see README, defense in depth: it trusts
nothing that comes over the bus):

- an empty command (``n = 0``), a malformed one, or none for longer than ``watchdog_s`` makes the
  robot hold the pose it had when the hold began;
- it follows one publisher session at a time (the driver's), refuses replayed and interleaved
  streams and, with a shared key configured, commands without a valid MAC;
- it enforces the robot file's limits itself: the target is clamped into the joint range, its
  step per tick to the velocity limit, the target velocity to the velocity limit and the
  feedforward to the effort limit; every clamp is counted per joint;
- the simulated joints have stops: a stiff one-sided spring-damper ``stop_margin`` beyond each
  joint limit (``stop_stiffness`` times the joint's hardware gains), counted per joint while in
  contact;
- encoders read with ``encoder_jitter`` counts of seeded jitter, so a robot at rest has a
  measured, non-zero position variance, as real encoders do.
"""
from __future__ import annotations

import math
import time
from itertools import chain
from typing import Any

import numpy as np

from secact.msgs import external_force_t, joint_command_t, joint_state_t
from secact.msgtools import external_force, wrench
from secact.node import Node
from secact.simulator import SimOverrides
from secact.simulator_base import SimulatorBase
from secact.simulator_c import Pointers

from secact.msgauth import load_key, verify

from . import limiter_c
from .protocol import SessionGate, check_names, finite
from .pushes import PUSH_SCHEMA, Push, build_pushes, load_push_file, push_errors


_BOOL = np.dtype(bool)

try:   # numpy's clip ufunc: min(max(x, lo), hi) in one call (np.clip wraps it in Python)
    from numpy._core.umath import clip as _clip
except ImportError:   # numpy 1.x
    try:
        from numpy.core.umath import clip as _clip
    except ImportError:
        def _clip(x, lo, hi, out):
            """``min(max(x, lo), hi)`` into ``out``."""
            return np.minimum(np.maximum(x, lo, out=out), hi, out=out)


def _any(mask: np.ndarray) -> bool:
    """``mask.any()`` for a boolean array, ~25x faster on short ones (numpy stores a bool as
    one byte, 0 or 1)."""
    return 1 in mask.tobytes()


class RobotEmulator(Node):
    """Emulated robot hardware (any robot file): stiff PD servo, rotor inertia, friction, saturation, encoder
    quantisation, sensor noise (seeded), scripted pushes, ground truth of the applied force."""

    NEEDS_SIMULATOR = True

    #: checked when the graph loads (secact.robotnames): a servo without gains does not hold
    ROBOT_NEEDS = ("hw_kp",)

    SCHEMA = {
        "type": "object", "additionalProperties": False,
        "properties": {
            "initial_pose": {"type": "object", "additionalProperties": {"type": "number"},
                             "default": {}, "description": "joint -> rad at t = 0 (others 0); empty: "
                                                           "the primary motion's first pose"},
            "pushes": {"type": "array", "items": PUSH_SCHEMA, "default": [],
                       "description": "scripted pushes (see pushes.py)"},
            "pushes_file": {"type": ["string", "null"], "default": None,
                            "description": "YAML file with a 'pushes:' list (relative to the "
                                           "graph); added to 'pushes'"},
            "encoder_bits": {"type": "integer", "minimum": 8, "maximum": 32, "default": 18,
                             "description": "counts per joint revolution = 2^bits"},
            "encoder_jitter": {"type": "integer", "minimum": 0, "maximum": 16, "default": 1,
                               "description": "each position reading is off by up to this "
                                              "many counts (uniform, seeded)"},
            "stop_stiffness": {"type": "number", "minimum": 0, "maximum": 100, "default": 4.0,
                               "description": "joint stops: spring and damper at the joint "
                                              "limits, as a multiple of the joint's hardware "
                                              "kp and kd (0: no stops)"},
            "stop_margin": {"type": "number", "minimum": 0, "maximum": 0.5, "default": 0.02,
                            "description": "the mechanical stops sit this far beyond the joint "
                                           "limits (rad or m), as on a real joint, whose "
                                           "software limit is inside its hard stop"},
            "velocity_noise": {"type": "number", "minimum": 0, "maximum": 10, "default": 0.002,
                               "description": "std of the measured velocity, rad/s"},
            "torque_noise": {"type": "number", "minimum": 0, "maximum": 1000, "default": 0.3,
                             "description": "std of the torque sensors, N m"},
            "seed": {"type": "integer", "minimum": 0, "default": 0},
            "watchdog_s": {"type": "number", "exclusiveMinimum": 0, "maximum": 0.2,
                           "default": 0.05,
                           "description": "robot side: hold when no command came this long "
                                          "(wall time in realtime, graph time in lockstep)"},
            "friction": {"type": "boolean", "default": True},
            "rotor_inertia": {"type": "boolean", "default": True},
            "saturate": {"type": "boolean", "default": True,
                         "description": "clip the joint torque at the effort limits"},
        },
    }

    @classmethod
    def validate_params(cls, params, base_dir, defaults):
        """Pushes (inline and from ``pushes_file``) and ``initial_pose`` must name real links
        and joints of the graph's robot; checked when the graph loads."""
        errors = push_errors(list(params.get("pushes", [])), ("pushes",))
        entries = list(params.get("pushes", []))
        pf = params.get("pushes_file")
        if pf:
            path = base_dir / pf
            if path.is_dir():
                return [(("pushes_file",), f"push file is a directory: {path}")]
            if not path.is_file():
                return [(("pushes_file",), f"push file not found: {path}")]
            try:
                file_entries = load_push_file(path)
            except (ValueError, OSError) as exc:
                return [(("pushes_file",), str(exc))]
            errors += [(("pushes_file",) + sub, msg) for sub, msg in push_errors(file_entries)]
            entries += file_entries
        robot_file = defaults.get("robot")
        if not robot_file:
            return errors + [((), "robot_emulator needs the graph's defaults.robot")]
        try:
            from secact.model import load_robot
            robot = load_robot(base_dir / robot_file)
        except Exception:
            return errors   # the graph loader reports a bad robot file itself
        for name, v in params.get("initial_pose", {}).items():
            if name not in robot.joint_names:
                errors.append((("initial_pose", name), f"no joint '{name}' in robot "
                               f"'{robot.name}'"))
                continue
            j = robot.joint_index(name)
            lo, hi = float(robot.lower[j]), float(robot.upper[j])
            if not lo <= float(v) <= hi:
                errors.append((("initial_pose", name), f"{float(v):g} rad is outside the joint's "
                               f"range [{lo:g}, {hi:g}]"))
        for i, e in enumerate(entries):
            link = e.get("link")
            if link is not None and link not in robot.frames and link not in robot.links:
                where = ("pushes", i) if i < len(params.get("pushes", [])) else ("pushes_file",)
                errors.append((where + ("link",), f"no link '{link}' in robot '{robot.name}'"))
        return errors

    # ------------------------------------------------------------------ set-up
    def start(self) -> None:
        """Build the simulated robot at ``initial_pose`` with the hardware gains."""
        p = self.params
        robot = self.ctx.robot
        self.names = list(robot.joint_names)
        self.n = robot.dof
        entries = list(p["pushes"])
        if p["pushes_file"]:
            entries += load_push_file(self.ctx.resolve(p["pushes_file"]))
        self.pushes: list[Push] = build_pushes(entries)
        self.sim = self.ctx.make_simulator(SimOverrides(
            rotor_inertia=p["rotor_inertia"], friction=p["friction"], saturate=p["saturate"]))
        q0 = np.zeros(self.n)
        if not p["initial_pose"] and self.ctx.initial_pose is not None:
            # no pose given: start where the graph's primary motion starts
            q0 = np.clip(np.asarray(self.ctx.initial_pose, dtype=float), robot.lower, robot.upper)
        for name, v in p["initial_pose"].items():
            q0[robot.joint_index(name)] = float(v)
        self.sim.set_state(q0, np.zeros(self.n))
        self.sim.set_gains(robot.hw_kp, robot.hw_kd)   # the real robot's fixed servo gains
        self.sim.set_targets(q0)
        self.sim.set_feedforward(np.zeros(self.n))
        self.rotor = robot.rotor_inertia.copy() if p["rotor_inertia"] else np.zeros(self.n)
        self.resolution = 2.0 * math.pi / (2 ** p["encoder_bits"])
        self.rng = np.random.default_rng(p["seed"])
        self.jitter = int(p["encoder_jitter"])
        self.realtime = self.ctx.mode == "realtime"
        self.lower, self.upper = robot.lower.copy(), robot.upper.copy()
        self.vmax = robot.velocity_limit.copy()
        self.effort = robot.effort_limit.copy()
        self.k_stop = p["stop_stiffness"] * np.asarray(robot.hw_kp, dtype=float)
        self.d_stop = p["stop_stiffness"] * np.asarray(robot.hw_kd, dtype=float)
        self.stop_lo = self.lower - p["stop_margin"]
        self.stop_hi = self.upper + p["stop_margin"]
        self.stop_force = False
        self.gate = SessionGate(p["watchdog_s"])
        self.key = load_key()
        self.last_msg = None
        self.target_q = q0.copy()
        self.target_qd = np.zeros(self.n)
        self.brake_v = np.zeros(self.n)
        self.amax = robot.acceleration_limit.copy()
        self.target_tick = None
        self.stop_ticks = np.zeros(self.n, dtype=int)
        self.sat_ticks = np.zeros(self.n, dtype=int)
        self.holding = True             # until the first valid command
        self.hold_q = q0.copy()
        self.ff = np.zeros(self.n)
        self.last_cmd_tick = None
        self.last_cmd_time = None
        self.active_links: set[str] = set()
        self.peak_force = 0.0
        self.saturated_ticks = 0
        # Per-tick work prepared once: the tick runs at the graph rate, where each numpy call
        # on a 16-element vector costs about a microsecond.
        n = self.n
        self._watchdog = p["watchdog_s"] + 1e-9
        self._has_stops = bool(self.k_stop.any())
        self._brake_a = np.isfinite(self.amax)
        self._step1 = self.vmax * self.ctx.dt * 1 * 1.001 + 1e-9   # _clamp at gap 1
        # a robot started outside its range may stay outside (the general bounds then apply)
        self._target_in_range = bool(np.all((self.lower <= self.target_q)
                                            & (self.target_q <= self.upper)))
        # command bounds of (q, qd, tau_ff) end to end; the q part is set per command
        self._lo3, self._hi3 = np.empty(3 * n), np.empty(3 * n)
        self._lo3[n:2 * n], self._hi3[n:2 * n] = -self.vmax, self.vmax
        self._lo3[2 * n:], self._hi3[2 * n:] = -self.effort, self.effort
        self._lo_q, self._hi_q = self._lo3[:n], self._hi3[:n]
        self._tmp, self._tmp2 = np.empty(n), np.empty(n)
        self._range_lo3 = np.concatenate([self.lower, -self.vmax, -self.effort])
        self._range_hi3 = np.concatenate([self.upper, self.vmax, self.effort])
        self._limits_finite = bool(np.isfinite(self._range_lo3).all()
                                   and np.isfinite(self._range_hi3).all())
        self._flip = False
        self._clamped = []
        for _ in range(2):
            buf = np.empty(3 * n)
            self._clamped.append((buf, buf[:n], buf[n:2 * n], buf[2 * n:]))
        # sensor sample before noise, one row per field (q in encoder counts, qd, tau); the
        # torque row is the torque sensor's reading, written after each step
        self._raw = np.empty((3, n))
        self._raw_counts, self._raw_qd, self.tau_sensor = self._raw
        self.tau_sensor[:] = self.sim.gravity_torques(q0)   # at rest: the servo holds gravity
        self._meas = np.empty((3, n))
        self._meas_q = self._meas[0]
        # the resolution as a vector: numpy takes a scalar operand ~0.2 us slower per call
        self._resolution_n = np.full(n, self.resolution)
        self._clamp_keys = tuple(
            (what, [f"{what}:{name}" for name in self.names])
            for what in ("clamped_position", "clamped_velocity", "clamped_torque"))
        self._stop_keys = [f"stop_contact:{name}" for name in self.names]
        self._sat_keys = [f"saturated:{name}" for name in self.names]
        self._zero_tau = [0.0] * n
        # graph time span in which any push acts (outside it, and with no push force still
        # set on the simulator, a tick has no push work)
        self._push_span = ((min(e.start for e in self.pushes), max(e.end for e in self.pushes))
                           if self.pushes else None)
        # Encoder jitter and sensor noise are drawn from the seeded generator in blocks of
        # NOISE_BLOCK ticks, as rows matching the sample's (counts, qd, tau): every count of the
        # block, then every velocity noise, then every torque noise (deterministic). The first
        # block is drawn now; each next one a piece per tick while the current one is read
        # (a whole block at once cost 0.25-0.4 ms in one tick in realtime: a late tick in
        # every 256). Drawn in pieces, the generator gives the very numbers of one draw.
        self._noise = np.zeros((self.NOISE_BLOCK, 3, n))
        self._noise_next = np.zeros_like(self._noise)
        self._noise_pieces = self._pieces()
        for piece in self._noise_pieces:
            self._draw_noise(self._noise, *piece)
        self._noise_row = 0
        # A backend built on secact.simulator_base is read through its own arrays (never
        # written in place, so a reference is as good as the copy the interface returns) and
        # its saturation flag; any other backend through the interface.
        self._sim_base = isinstance(self.sim, SimulatorBase)
        # the truth output costs a Jacobian per push and a message every tick: skipped when the
        # runner says that nothing reads or records it
        self._send_truth = self.ctx.output_wanted("truth")
        # the compiled no-clamp test of _clamp (limiter_c), where there is one
        self._c_inside = None
        kernel = limiter_c.kernel()
        if kernel is not None:
            ffi, lib = kernel
            fb = ffi.from_buffer
            self._c_inside = lib.secact_emu_inside
            self._c_lo3 = fb("double[]", self._range_lo3)
            self._c_hi3 = fb("double[]", self._range_hi3)
            self._c_clamped = [fb("double[]", c[0]) for c in self._clamped]
            # 1: the step bound, 2, 3: the simulator's q, qd, 4, 5: the previous target
            self._c_ptr = Pointers(ffi, 6)
            self._c_sense = lib.secact_emu_sense
            # the state's pointers: the simulator's own slots where it has them (the arrays
            # its joint law and tau_applied took), else this node's
            if self._sim_base and getattr(self.sim, "_c_lib", None) is not None:
                self._c_state = (self.sim._c_ptr, 4, 5)
            else:
                self._c_state = (self._c_ptr, 2, 3)
            rest = (fb("double[]", self.stop_lo), fb("double[]", self.stop_hi),
                    fb("double[]", self._raw), fb("double[]", self._meas))
            res_p = fb("double[]", self._resolution_n)
            # the sample's arguments for either noise block (the blocks swap, not copy)
            self._c_sense_by_block = {id(b): (res_p, fb("double[]", b)) + rest
                                      for b in (self._noise, self._noise_next)}
            self._c_sense_args = self._c_sense_by_block[id(self._noise)]
        else:
            self._c_sense = None

    #: Ticks of sensor noise in one block.
    NOISE_BLOCK = 256
    #: Rows of one kind drawn in one tick for the next block (in realtime 32 rows of counts
    #: took 50-100 us, of velocity or torque noise 25-30 us; 8 rows a fraction of that).
    NOISE_PIECE = 8

    def _pieces(self) -> list[tuple[int, int, int]]:
        """The draws that make a block, in order: (kind, first row, end row), kind 0 the
        encoder counts (none without jitter), 1 velocity, 2 torque noise."""
        b, step = self.NOISE_BLOCK, self.NOISE_PIECE
        kinds = ([0] if self.jitter else []) + [1, 2]
        return [(kind, r, min(r + step, b)) for kind in kinds for r in range(0, b, step)]

    def _draw_noise(self, block: np.ndarray, kind: int, r0: int, r1: int) -> None:
        """Rows ``r0:r1`` of one kind of ``block`` from the generator."""
        size = (r1 - r0, self.n)
        if kind == 0:
            block[r0:r1, 0] = self.rng.integers(-self.jitter, self.jitter + 1, size)
        else:
            sd = self.params["velocity_noise" if kind == 1 else "torque_noise"]
            block[r0:r1, kind] = self.rng.normal(0.0, sd, size)

    def _next_noise_block(self) -> None:
        """The drawn next block becomes the current one."""
        self._noise, self._noise_next = self._noise_next, self._noise
        if self._c_sense is not None:
            self._c_sense_args = self._c_sense_by_block[id(self._noise)]
        self._noise_row = 0

    # ------------------------------------------------------------------ commands
    def _apply_command(self, msg, now: float) -> None:
        c = self.ctx.counters
        if msg is not None and msg is not self.last_msg:
            self.last_msg = msg
            if self.key is not None and not verify(msg, self.key):
                c["unauthenticated"] += 1
                return
            refused = self.gate.admit(msg, now)
            if refused:
                c[refused] += 1
                return
            if int(msg.n) == 0:
                c["hold_requests"] += 1
                self._hold()
                self.last_cmd_time = now
                return
            # the common case decided fast; None: the full checks decide, and say why
            clamped = self._clamp(msg) if self._well_formed(msg) else None
            if clamped is None:
                why = check_names(msg, self.names)
                if why is None and not finite(msg.q, msg.qd, msg.tau_ff):
                    why = "non-finite values"
                if why is None:
                    clamped = self._clamp(msg)
                    if clamped is None:
                        why = "values are not numbers"
                if why is not None:
                    # The bridge never acts on a bad packet: hold and count.
                    c["bad_command"] += 1
                    self._hold()
                    return
            if int(msg.n_gains):
                c["gains_ignored"] += 1
            q, qd, ff = self._enforce_limits(clamped)
            self.holding = False
            self.last_cmd_time = now
            self.ff = ff
            self.sim.set_targets(q, qd)
            self.sim.set_feedforward(ff)
            c["commands"] += 1
            return
        if (not self.holding and self.last_cmd_time is not None
                and now - self.last_cmd_time > self._watchdog):
            c["watchdog_hold"] += 1
            self._hold()

    def _well_formed(self, msg) -> bool:
        """The common case, decided fast: a decoded command of the robot's joints in model
        order (its values' finiteness :meth:`_clamp` shows). ``False`` means "not shown": the
        full checks (``check_names``, ``finite``) then decide, and say why."""
        if type(msg) is not joint_command_t:
            return False
        n = self.n
        q, qd, ff = msg.q, msg.qd, msg.tau_ff
        return (msg.n == n and len(q) == n and len(qd) == n and len(ff) == n
                and msg.names == self.names)

    def _clamp(self, msg):
        """The robot's own limits, whatever the bus says: the target into the joint range (a
        robot already outside may stay where it is), its step per tick under the velocity
        limit, the target velocity and the feedforward under their limits, into the next result
        buffer. Returns ``(clamped mask or None, tick)``, or ``None`` if a value is not
        finite (or not a number). Nothing is kept: :meth:`_enforce_limits` does that."""
        n = self.n
        inside = self._c_inside
        if inside is not None and self._target_in_range:
            # The common case in one compiled call: every value strictly inside its bounds
            # (then each clip below gives the value itself) is copied into the result buffer.
            try:
                tick = int(msg.tick)
                gap = 1 if self.target_tick is None else max(1, tick - self.target_tick)
                step = self._step1 if gap == 1 else self.vmax * self.ctx.dt * gap * 1.001 + 1e-9
                ptr = self._c_ptr
                flip = self._flip   # (the target is the q part of result buffer `flip`,
                # mostly: one pointer slot per buffer)
                if inside(n, msg.q, msg.qd, msg.tau_ff, self._c_lo3, self._c_hi3,
                          ptr.get(4 + flip, self.target_q), ptr.get(1, step),
                          self._c_clamped[not flip]):
                    return None, tick
            except (TypeError, ValueError, OverflowError):
                pass   # not lists of numbers: the numpy path below says what they are
        try:
            x = np.fromiter(chain(msg.q, msg.qd, msg.tau_ff), float, 3 * n)
        except (TypeError, ValueError, OverflowError):
            return None
        prev = self.target_q
        tick = int(msg.tick)
        gap = 1 if self.target_tick is None else max(1, tick - self.target_tick)
        step = self._step1 if gap == 1 else self.vmax * self.ctx.dt * gap * 1.001 + 1e-9
        # Two result buffers taken in turn: this command's clamped values must not overwrite
        # the previous target (``prev``), and nothing keeps one longer.
        xc, qc, _, _ = self._clamped[not self._flip]
        if self._target_in_range:
            # The target's bounds are [max(lower, prev - step), min(upper, prev + step)] here:
            # clamping into the joint range (with qd and tau_ff into theirs), then into the
            # step window around prev, gives the same (the two intervals overlap at prev). The
            # clamped target stays in the range, as do the hold and the controlled stop.
            _clip(x, self._range_lo3, self._range_hi3, out=xc)
            _clip(qc, np.subtract(prev, step, out=self._tmp),
                  np.add(prev, step, out=self._tmp2), out=qc)
        else:
            # lo = max(min(lower, prev), prev - step), hi = min(max(upper, prev), prev + step)
            lo, hi, tmp = self._lo_q, self._hi_q, self._tmp
            np.minimum(self.lower, prev, out=lo)
            np.maximum(lo, np.subtract(prev, step, out=tmp), out=lo)
            np.maximum(self.upper, prev, out=hi)
            np.minimum(hi, np.add(prev, step, out=tmp), out=hi)
            np.maximum(x, self._lo3, out=xc)
            np.minimum(xc, self._hi3, out=xc)
        # With finite limits (checked at start) a nan stays nan and an inf is clamped: either
        # differs from its clamped value, so finiteness needs checking only then.
        bad = x != xc
        clamped = _any(bad)
        if (clamped or not self._limits_finite) and not bool(np.isfinite(x).all()):
            return None
        return (bad if clamped else None), tick

    def _enforce_limits(self, clamped):
        """Keep the clamped command of :meth:`_clamp` as the target, count its clamps per
        joint; returns the target ``q, qd, tau_ff``."""
        bad, tick = clamped
        self._flip = flip = not self._flip
        _, qc, qdc, ffc = self._clamped[flip]
        if bad is not None:
            counters, n, row = self.ctx.counters, self.n, -1
            for i in np.flatnonzero(bad).tolist():
                if i // n != row:
                    row = i // n
                    what, keys = self._clamp_keys[row]
                    counters[what] += 1
                counters[keys[i % n]] += 1
        self.target_q, self.target_qd, self.target_tick = qc, qdc, tick
        return qc, qdc, ffc

    def _joint_stops(self, q, qd, at_stop=None) -> None:
        """Stiff one-sided spring-damper at the joint limits (the mechanical stops), from the
        state ``q, qd`` at the start of the step; the damper only resists motion into the stop.
        ``at_stop``: whether some joint is beyond a stop, if known (``None``: found here)."""
        if not self._has_stops:
            return
        lo, hi = self.stop_lo, self.stop_hi
        if at_stop is None or at_stop:
            below, above = q < lo, q > hi
            at_stop = _any(below) or _any(above)
        if at_stop:
            tau = np.where(below, self.k_stop * (lo - q) - self.d_stop * np.minimum(qd, 0.0), 0.0)
            tau = np.where(above, self.k_stop * (hi - q) - self.d_stop * np.maximum(qd, 0.0),
                           tau)
            self.sim.set_generalized_force(tau)
            self.stop_force = True
            contact = below | above
            self.stop_ticks += contact
            self.ctx.counters["stop_contact_ticks"] += 1
            for j in np.flatnonzero(contact).tolist():
                self.ctx.counters[self._stop_keys[j]] += 1
        elif self.stop_force:
            self.sim.set_generalized_force(np.zeros(self.n))
            self.stop_force = False

    def _hold(self) -> None:
        if not self.holding:
            # A controlled stop, as a robot controller does it: the target keeps its velocity
            # and decelerates at the acceleration limit, then holds (at once if the robot file
            # gives no acceleration limit). The feedforward (gravity) is kept to avoid a jolt.
            self.holding = True
            self.hold_q = self.target_q.copy()
            self.brake_v = np.where(self._brake_a, self.target_qd, 0.0)
            if not self.brake_v.any():
                self.sim.set_targets(self.hold_q)
        self.ctx.counters["held_ticks"] += 1

    def _brake(self) -> None:
        """One tick of the robot side's controlled stop."""
        a_dt = np.where(self._brake_a, self.amax, 0.0) * self.ctx.dt
        v = self.brake_v
        v = v - np.minimum(np.maximum(v, -a_dt), a_dt)
        q = self.hold_q + v * self.ctx.dt
        inside = np.minimum(np.maximum(q, np.minimum(self.lower, self.hold_q)),
                            np.maximum(self.upper, self.hold_q))
        v = np.where(inside != q, 0.0, v)
        self.hold_q, self.brake_v = inside, v
        self.target_q = inside.copy()
        self.sim.set_targets(inside, v)

    # ------------------------------------------------------------------ pushes
    def _apply_pushes(self, t: float):
        """Set this tick's push forces on the simulator; return the wrenches applied."""
        span = self._push_span
        if not self.active_links and (span is None or not span[0] <= t < span[1]):
            return []   # no push acts now and none is left set: nothing to do (tick skips it)
        by_link: dict[str, tuple[np.ndarray, tuple]] = {}
        for push in self.pushes:
            f = push.force_vector(t)
            if not np.any(f):
                continue
            if push.link in by_link:   # several pushes on one link: add (same point assumed)
                by_link[push.link] = (by_link[push.link][0] + f, push.point)
            else:
                by_link[push.link] = (f, push.point)
        for link in self.active_links - set(by_link):
            self.sim.set_external_force(link, np.zeros(3))
        for link, (f, point) in by_link.items():
            self.sim.set_external_force(link, f, point)
            self.peak_force = max(self.peak_force, float(np.linalg.norm(f)))
        self.active_links = set(by_link)
        return [(link, f, point) for link, (f, point) in by_link.items()]

    # ------------------------------------------------------------------ tick
    def tick(self, k, inputs):
        """Publish the sensor sample at ``t_k``, then apply the command and the push over one
        step."""
        t = k * self.ctx.dt
        sim, n = self.sim, self.n
        base = self._sim_base
        q, qd = (sim._q, sim._qd) if base else (sim.q, sim.qd)
        if self._noise_row == self.NOISE_BLOCK:
            self._next_noise_block()
        row = self._noise_row
        self._noise_row = row + 1
        if row < len(self._noise_pieces):  # a piece of the next block
            self._draw_noise(self._noise_next, *self._noise_pieces[row])
        # Sensors: absolute encoders (quantised, zero = model zero, jitter in counts), velocity
        # with white noise, torque sensors at the joint output (motor + friction minus the
        # rotor's own inertia torque, i.e. what the link side feels) with white noise.
        sense = self._c_sense
        if sense is not None:
            # the same operations in one compiled call, which also tells the joint stops
            # whether a joint is beyond one
            ptr, sq, sqd = self._c_state
            res_p, noise_p, lo_p, hi_p, raw_p, meas_p = self._c_sense_args
            at_stop = sense(n, ptr.get(sq, q), ptr.get(sqd, qd), res_p, noise_p, row, lo_p, hi_p,
                            raw_p, meas_p)
            meas = self._meas
        else:
            at_stop = None
            res = self._resolution_n
            counts = np.divide(q, res, out=self._raw_counts)
            np.rint(counts, out=counts)
            np.copyto(self._raw_qd, qd)
            meas = np.add(self._raw, self._noise[row], out=self._meas)
            np.multiply(self._meas_q, res, out=self._meas_q)
        state = joint_state_t()
        state.n, state.names = n, list(self.names)
        state.q, state.qd, state.tau = meas.tolist()
        out: dict[str, Any] = {"state": state}

        # the command's time: wall clock in realtime, graph time in lockstep (the watchdog's)
        self._apply_command(inputs.get("command"), time.monotonic() if self.realtime else t)
        span = self._push_span
        applied = (self._apply_pushes(t) if self.active_links
                   or (span is not None and span[0] <= t < span[1]) else ())
        if not self._send_truth:
            pass   # nothing reads or records the truth: no Jacobians, no message
        elif applied:
            tau_ext = np.zeros(n)
            wrenches = []
            for link, f, point in applied:
                J = sim.link_jacobian(link, point)
                tau_ext += J[:3].T @ f
                wrenches.append(wrench(link, f, point))
            out["truth"] = external_force(self.names, tau_ext, wrenches, confidence=1.0)
        else:   # external_force(names, zeros, [], confidence=0.0), built directly
            truth = external_force_t()
            truth.n, truth.names, truth.tau_ext = n, list(self.names), self._zero_tau.copy()
            truth.wrenches, truth.n_wrenches, truth.confidence = [], 0, 0.0
            out["truth"] = truth
        if self.holding and self.brake_v.any():
            self._brake()
        self._joint_stops(q, qd, at_stop)
        sim.step(self.ctx.dt)
        np.subtract(sim.tau_applied, np.multiply(self.rotor, sim.qdd, out=self._tmp),
                    out=self.tau_sensor)
        # ``saturated`` is a backend extra (a method or a property), not interface.
        if base:
            sat = sim._sat if sim._sat_any else None   # (_sat_any: whether _sat has a True)
        else:
            sat = getattr(sim, "saturated", None)
            sat = sat() if callable(sat) else sat
        if sat is not None and (_any(sat) if type(sat) is np.ndarray and sat.dtype is _BOOL
                                else np.any(sat)):
            self.saturated_ticks += 1
            self.ctx.counters["saturated_ticks"] += 1
            sat = np.asarray(sat, dtype=bool)
            self.sat_ticks += sat
            for j in np.flatnonzero(sat).tolist():
                self.ctx.counters[self._sat_keys[j]] += 1
        return out

    def summary(self) -> list[str]:
        """Pushes and torque saturation, for the run summary."""
        if not hasattr(self, "pushes"):
            return []
        lines = [f"{len(self.pushes)} scripted push(es), peak force {self.peak_force:.0f} N"]
        ends = self.ctx.ticks * self.ctx.dt if self.ctx.ticks else None
        for p in self.pushes:
            late = (f" -- never applied: it starts after the run's end ({ends:g} s)"
                    if ends is not None and p.start >= ends else "")
            lines.append(f"  {p.name}: {p.force:g} N {p.profile} on {p.link} at "
                         f"{list(p.point)} along {[round(v, 3) for v in p.direction]}, "
                         f"t = {p.start:g} .. {p.end:g} s{late}")
        for what, ticks in (("torque saturated", self.sat_ticks),
                            ("against a joint stop", self.stop_ticks)):
            hit = [(self.names[j], int(ticks[j])) for j in np.flatnonzero(ticks)]
            if hit:
                lines.append(f"{what}: " + ", ".join(f"{n} {t} ticks" for n, t in hit))
        c = self.ctx.counters
        refused = {k: c[k] for k in ("clamped_position", "clamped_velocity", "clamped_torque",
                                     "foreign_session", "replayed", "unauthenticated",
                                     "bad_command") if c.get(k)}
        if refused:
            lines.append("robot side refused or clamped: " + ", ".join(
                f"{k} {v}" for k, v in refused.items()))
        return lines
