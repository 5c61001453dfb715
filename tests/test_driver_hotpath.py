"""The driver's list-based hot path does what the numpy formulation did, bit for bit, and takes
the messages in every shape the bus delivers (lists in-process, tuples decoded)."""
from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest

from secact.graph import fill_defaults
from secact.model import load_robot
from secact.msgs import joint_command_t, joint_state_t
from secact.msgtools import joint_command, joint_state
from secact.node import NodeContext
from secact.plugins.hw_robot.driver import RobotDriver
from secact.plugins.hw_robot import limiter_c
from secact.plugins.hw_robot.limiter import JointLimiter

REPO = Path(__file__).resolve().parent.parent
MODEL = load_robot(REPO / "configs" / "robots" / "simon.yaml")
NAMES = list(MODEL.joint_names)
N = MODEL.dof
DT = 1e-3


class NumpyLimiter:
    """The limiter as it was written with numpy ufuncs (the reference)."""

    def __init__(self, lower, upper, vmax, amax, dt):
        self.lower, self.upper = np.array(lower, float), np.array(upper, float)
        self.vmax, self.amax, self.dt = np.array(vmax, float), np.array(amax, float), dt
        self.q = np.zeros(self.vmax.size)
        self.v = np.zeros(self.vmax.size)

    def step(self, qt, qdt, vmax):
        dt, a = self.dt, self.amax
        e = qt - self.q
        vb = (np.sqrt(np.abs(e) * (2.0 / a) + dt * dt) - dt) * a
        tmp = np.minimum(np.maximum(e / dt, qdt - vb), vb + qdt)
        # no faster toward a position limit than the output can stop from before it
        with np.errstate(invalid="ignore"):   # (a joint outside its range: no bound that way)
            d = self.q - self.lower
            tmp = np.where(d >= 0.0, np.maximum(tmp, -((np.sqrt(d * (2.0 / a) + dt * dt) - dt)
                                                       * a)), tmp)
            d = self.upper - self.q
            tmp = np.where(d >= 0.0, np.minimum(tmp, (np.sqrt(d * (2.0 / a) + dt * dt) - dt)
                                                * a), tmp)
        tmp = np.minimum(np.maximum(tmp, -vmax), vmax) - self.v
        tmp = np.minimum(np.maximum(tmp, -(a * dt)), a * dt)
        v_new = self.v + tmp
        q_free = self.q + v_new * dt
        if not (np.all(q_free >= self.lower) and np.all(q_free <= self.upper)):
            lo_b, hi_b = np.minimum(self.lower, self.q), np.maximum(self.upper, self.q)
            q_new = np.clip(q_free, lo_b, hi_b)
            v_new = np.where(q_new != q_free, (q_new - self.q) / dt, v_new)
        else:
            q_new = q_free
        rate = bool(np.any(np.abs(q_new - qt) > 1e-9))
        self.q, self.v = q_new, v_new
        return q_new, v_new, rate

    def brake(self):
        v = self.v
        a_dt = self.amax * self.dt
        v_new = v - np.minimum(np.maximum(v, -a_dt), a_dt)
        q_new = self.q + v_new * self.dt
        if not (np.all(q_new >= self.lower) and np.all(q_new <= self.upper)):
            lo_b, hi_b = np.minimum(self.lower, self.q), np.maximum(self.upper, self.q)
            q_c = np.clip(q_new, lo_b, hi_b)
            v_new = np.where(q_c != q_new, 0.0, v_new)
            q_new = q_c
        self.q, self.v = q_new, v_new
        return q_new, v_new


def _bits(values) -> bytes:
    """The exact bits (sign of zero included)."""
    return struct.pack(f"<{len(values)}d", *values)


@pytest.mark.parametrize("compiled", [True, False], ids=["compiled", "python"])
@pytest.mark.parametrize("seed", range(6))
def test_list_limiter_is_the_numpy_limiter_bit_for_bit(seed, compiled):
    """Both loops (C where it compiles here, and Python) against the numpy formulation."""
    rng = np.random.default_rng(seed)
    n = 7
    lower, upper = -rng.uniform(0.5, 2, n), rng.uniform(0.5, 2, n)
    vmax, amax = rng.uniform(0.5, 3, n), rng.uniform(2, 30, n)
    ref = NumpyLimiter(lower, upper, vmax, amax, DT)
    lim = JointLimiter(lower, upper, vmax, amax, np.full(n, 10.0), DT)
    if compiled and lim._lib is None:
        pytest.skip(f"the compiled limiter is not available here ({limiter_c.__name__})")
    if not compiled:
        lim._lib = None
    q0 = rng.uniform(lower, upper)
    q0[0] = upper[0] + 0.3            # a robot that starts outside its range
    ref.q, ref.v = q0.copy(), np.zeros(n)
    lim.reset(q0)
    outside_steps = 0
    for k in range(3000):
        if k % 500 == 40:             # at rest after the stop: negative zeros in the state
            ref.v = np.where(ref.v == 0, -0.0, ref.v)
            ref.q = np.where(np.arange(n) == 1, -0.0, ref.q)
            lim.v_list = ref.v.tolist()
            lim.q_list = ref.q.tolist()
        if k % 500 < 40:              # a hold: the controlled stop
            qr, vr = ref.brake()
            ql, vl = lim.brake_lists()
        else:
            qt = np.clip(rng.uniform(lower, upper) if k % 97 == 0 else
                         0.5 * np.sin(k * DT * (1 + np.arange(n))), lower, upper)
            qt[1] = 0.0 if k % 3 else -0.0                   # signed zeros at the ties
            qdt = (np.zeros(n) if k % 5 == 0 else
                   np.clip(rng.normal(0, 1, n), -vmax, vmax))
            scale = np.where(np.arange(n) % 2 == 0, 1.0, 0.5) if k < 800 else np.ones(n)
            vm = vmax * scale
            qr, vr, rate_r = ref.step(qt, qdt, vm)
            ql, vl, rate_l = lim.step_lists(qt.tolist(), qdt.tolist(),
                                            lim.vmax_list if k >= 800 else vm.tolist())
            assert rate_l == rate_r, k
        outside_steps += not lim.inside
        assert _bits(ql) == _bits(qr.tolist()) and _bits(vl) == _bits(vr.tolist()), k
    assert outside_steps > 0          # the out-of-range path ran


def _driver(**params):
    ctx = NodeContext("driver", "hotpath", 1000.0, REPO, robot_loader=lambda: MODEL)
    drv = RobotDriver(ctx, fill_defaults(RobotDriver.SCHEMA, params))
    drv.start()
    return drv


def _run(drv, shape, ticks=400):
    """Drive ``drv`` with a moving command; ``shape`` turns a message's list fields into what
    the driver gets. Returns the robot commands' (q, qd, tau_ff) bits."""
    out = []
    q_robot = np.zeros(N)
    for k in range(ticks):
        q = 0.3 * np.sin(2 * np.pi * k / 500 + np.arange(N))
        qd = 0.3 * 2 * np.pi / 0.5 * np.cos(2 * np.pi * k / 500 + np.arange(N))
        cmd = joint_command(NAMES, q, qd, np.full(N, 0.5))
        cmd.tick, cmd.session, cmd.seq = k, 3, k + 1
        st = joint_state(NAMES, q_robot, np.zeros(N), np.zeros(N))
        st.tick = k
        res = drv.tick(k, {"command": shape(cmd), "robot_state": shape(st), "motion": None,
                           "estop": None})
        m = res["robot_command"]
        if m.n:
            q_robot = np.asarray(m.q)
            out.append((_bits(m.q), _bits(m.qd), _bits(m.tau_ff)))
            assert type(m.q) is list and type(m.qd) is list and type(m.tau_ff) is list
    return out


def test_lists_tuples_and_ints_give_the_same_commands():
    def as_tuples(m):
        m = type(m).decode(m.encode())      # as from another process: tuple fields
        assert type(m.q) is tuple
        return m

    def as_arrays(m):                        # a hand-built message with numpy fields
        for f in ("q", "qd", "tau", "tau_ff"):
            if hasattr(m, f):
                setattr(m, f, np.asarray(getattr(m, f)))
        return m

    ref = _run(_driver(), lambda m: m)
    assert len(ref) == 400
    assert _run(_driver(), as_tuples) == ref
    assert _run(_driver(), as_arrays) == ref


def test_a_command_outside_the_clamp_band_takes_the_exact_path():
    """One value just past a limit is clamped and counted per joint; one far past it holds."""
    drv = _driver()
    st = joint_state(NAMES, np.zeros(N))
    q = np.zeros(N)
    q[2] = MODEL.upper[2] + 0.1                       # inside reject_margin (0.2): clamped
    cmd = joint_command(NAMES, q)
    cmd.session, cmd.seq = 5, 1
    drv.tick(0, {"command": cmd, "robot_state": st, "motion": None, "estop": None})
    c = drv.ctx.counters
    assert c["clamped_position"] == 1 and c[f"clamped_position:{NAMES[2]}"] == 1
    assert drv.target[0][2] == MODEL.upper[2] and drv.mode == "track"
    q[2] = MODEL.upper[2] + 0.5                       # beyond the reject band: hold
    cmd = joint_command(NAMES, q)
    cmd.session, cmd.seq = 5, 2
    st.tick = 1
    drv.tick(1, {"command": cmd, "robot_state": st, "motion": None, "estop": None})
    assert c["out_of_range"] == 1 and drv.mode == "hold"


def test_state_checks_are_element_wise():
    """A state is refused for a NaN or an infinity anywhere; finite values are accepted even
    where their sum would overflow (the fast test's sum is only a shortcut)."""
    drv = _driver()
    huge = joint_state(NAMES, np.zeros(N), np.full(N, 1e308), np.full(N, 1e308))
    drv.tick(0, {"command": None, "robot_state": huge, "motion": None, "estop": None})
    assert drv.q_meas is not None and drv.ctx.counters["malformed_state"] == 0
    for k, field in enumerate(("q", "qd", "tau"), start=1):
        bad = joint_state(NAMES, np.zeros(N))
        getattr(bad, field)[N - 1] = float("inf") if k % 2 else float("nan")
        bad.tick = k
        drv.tick(k, {"command": None, "robot_state": bad, "motion": None, "estop": None})
        assert drv.ctx.counters["malformed_state"] == k


def test_message_types_must_have_the_fields_the_driver_builds(monkeypatch):
    monkeypatch.setattr(joint_state_t, "__slots__", joint_state_t.__slots__ + ["extra"],
                        raising=True)
    with pytest.raises(RuntimeError, match="joint_state_t has the fields"):
        _driver()
    assert joint_command_t.__slots__[-1] == "mac"
