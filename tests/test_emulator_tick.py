"""The emulator's tick, driven directly (as bench/bench_emulator.py builds it): the fast checks
of a command decide exactly as the full ones, and the block-drawn sensor noise is seeded,
bounded and distributed as configured."""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "bench"))

from bench_emulator import make_emulator  # noqa: E402

from secact.msgtools import joint_command  # noqa: E402

ROBOT = REPO / "configs" / "robots" / "simon.yaml"


def _emulator(model=None, **params):
    for backend in ("mujoco", "exudyn"):
        emu, model = make_emulator(ROBOT, backend, params, model)
        if emu is not None:
            return emu, model
    pytest.skip("no simulator backend installed")


def _drive(emu, model, edit, ticks=40):
    """Tick ``emu`` with a still command at the start pose; ``edit(k, cmd)`` spoils some."""
    names, n = list(model.joint_names), model.dof
    q0 = emu.target_q.copy()
    for k in range(ticks):
        c = joint_command(names, q0, np.zeros(n), np.zeros(n))
        c.tick, c.session, c.seq = k, 3, k + 1
        edit(k, c)
        emu.tick(k, {"command": c})
    return emu.ctx.counters


@pytest.mark.parametrize("field", ["q", "qd", "tau_ff"])
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_a_non_finite_value_in_any_field_holds(field, value):
    emu, model = _emulator()

    def spoil(k, c):
        if k == 20:
            getattr(c, field)[5] = value
    c = _drive(emu, model, spoil)
    assert c["bad_command"] == 1 and c["commands"] == 39 and c["held_ticks"] == 1


def test_a_joint_without_limits_still_refuses_non_finite_values():
    """An unlimited joint (here: no effort limit) cannot clamp an inf away, so the clamp does
    not show it: the values are checked in full."""
    from secact.model import load_robot
    model = load_robot(ROBOT)
    over = 2 * float(model.effort_limit[4])
    model.effort_limit = model.effort_limit.copy()
    model.effort_limit[4] = math.inf
    emu, model = _emulator(model)
    assert not emu._limits_finite

    def spoil(k, c):
        if k == 10:
            c.tau_ff[4] = math.inf
        if k == 11:
            c.tau_ff[4] = math.nan
        if k == 12:
            c.tau_ff[4] = over    # over the former limit, now unlimited: used as it is
    c = _drive(emu, model, spoil)
    assert c["bad_command"] == 2 and c["commands"] == 38 and c["clamped_torque"] == 0


def test_finite_values_whose_sum_overflows_are_clamped_not_refused():
    """1e308 + 1e308 is inf: the fast finiteness test cannot tell, the full one accepts."""
    emu, model = _emulator()

    def big(k, c):
        if k == 20:
            c.tau_ff[2] = c.tau_ff[3] = 1e308
    c = _drive(emu, model, big)
    assert c["bad_command"] == 0 and c["commands"] == 40
    assert c["clamped_torque"] == 1
    assert c[f"clamped_torque:{model.joint_names[2]}"] == 1
    assert c[f"clamped_torque:{model.joint_names[3]}"] == 1


def test_other_sequences_are_checked_in_full():
    """A tuple of names or integer values (not what the decoder makes) go through the full
    checks: right ones are used, wrong ones refused."""
    emu, model = _emulator()
    names = list(model.joint_names)

    def odd(k, c):
        if k == 10:
            c.names = tuple(c.names)
        if k == 11:
            c.qd = [0] * len(names)
        if k == 12:
            c.names = names[1:] + names[:1]
        if k == 13:
            c.q = c.q[:-1]
    c = _drive(emu, model, odd)
    assert c["bad_command"] == 2 and c["commands"] == 38


def test_command_clamps_are_counted_per_field_and_joint():
    emu, model = _emulator()
    names = list(model.joint_names)
    vmax, effort = model.velocity_limit, model.effort_limit

    def over(k, c):
        if k == 20:
            c.q[1] = float(model.upper[1]) + 1.0
            c.qd[4], c.qd[7] = 2 * float(vmax[4]), -2 * float(vmax[7])
            c.tau_ff[0] = -2 * float(effort[0])
    c = _drive(emu, model, over)
    assert c["clamped_position"] == 1 and c[f"clamped_position:{names[1]}"] == 1
    assert c["clamped_velocity"] == 1
    assert c[f"clamped_velocity:{names[4]}"] == c[f"clamped_velocity:{names[7]}"] == 1
    assert c["clamped_torque"] == 1 and c[f"clamped_torque:{names[0]}"] == 1
    assert emu.target_q[1] < float(model.upper[1]) + 1e-9


def _noise(seed, ticks):
    emu, model = _emulator(seed=seed, encoder_jitter=2, velocity_noise=0.01, torque_noise=0.5)
    q, qd, tau = [], [], []
    for k in range(ticks):
        s = emu.tick(k, {"command": None})["state"]
        q.append(s.q)
        qd.append(s.qd)
        tau.append(s.tau)
    return emu, np.array(q), np.array(qd), np.array(tau)


def test_sensor_noise_is_seeded_and_as_configured():
    ticks = 2 * type(_emulator()[0]).NOISE_BLOCK + 37   # across refills
    emu, q, qd, tau = _noise(5, ticks)
    _, q2, qd2, tau2 = _noise(5, ticks)
    _, q3, _, _ = _noise(6, ticks)
    assert np.array_equal(q, q2) and np.array_equal(qd, qd2) and np.array_equal(tau, tau2)
    assert not np.array_equal(q, q3)
    # encoder: whole counts, off by at most the jitter from the true (held, barely moving) pose
    counts = q / emu.resolution
    assert np.allclose(counts, np.round(counts), atol=1e-6)
    spread = counts.max(axis=0) - counts.min(axis=0)
    assert spread.max() <= 4 + 2 and spread.min() >= 1
    # velocity and torque noise: the configured standard deviation (the robot holds still)
    assert 0.008 < np.std(qd - qd.mean(axis=0)) < 0.012
    dtau = np.diff(tau, axis=0)   # the true torque barely changes from tick to tick
    assert 0.4 < np.std(dtau) / math.sqrt(2) < 0.6


def test_sensor_noise_drawn_a_piece_per_tick_is_the_block_drawn_at_once():
    """The next block of sensor noise is drawn a piece per tick while the current one is read
    (no tick draws a whole block): the numbers are those of drawing each block at once, every
    count, then every velocity and every torque noise, in that order."""
    emu, model = _emulator(seed=7, encoder_jitter=2, velocity_noise=0.01, torque_noise=0.5)
    b, n = emu.NOISE_BLOCK, model.dof
    assert len(emu._noise_pieces) < b and all(r1 - r0 <= emu.NOISE_PIECE
                                               for _, r0, r1 in emu._noise_pieces)
    rng = np.random.default_rng(7)
    blocks = []
    for _ in range(3):
        blk = np.zeros((b, 3, n))
        blk[:, 0] = rng.integers(-2, 3, (b, n))
        blk[:, 1] = rng.normal(0.0, 0.01, (b, n))
        blk[:, 2] = rng.normal(0.0, 0.5, (b, n))
        blocks.append(blk)
    for k in range(2 * b + 1):   # into the third block, the second one read whole
        emu.tick(k, {"command": None})
        if k % b == 0:   # the tick that reads a block's first row
            assert np.array_equal(emu._noise, blocks[k // b]), k


def test_the_compiled_checks_and_sensor_give_the_numpy_results_bit_for_bit():
    """Commands inside, at and beyond every bound (the step window's included, signed zeros,
    non-finite values, ints), a tick gap, a joint beyond its stop: the emulator with the
    compiled command test and sensor sample and one without them set the same targets, publish
    the same readings, bit for bit, and count the same."""
    fast, model = _emulator()
    if fast._c_inside is None:
        pytest.skip("no C compiler or cffi here")
    plain, _ = _emulator()
    plain._c_inside = plain._c_sense = None
    hits = []
    inside = fast._c_inside

    def counted(*args):
        hits.append(inside(*args))
        return hits[-1]
    fast._c_inside = counted
    names, n = list(model.joint_names), model.dof
    q0 = fast.target_q.copy()
    lo, hi = model.lower, model.upper
    vmax, effort = model.velocity_limit, model.effort_limit
    rng = np.random.default_rng(5)
    step = fast._step1
    tick = 0
    for k in range(400):
        q = q0 + rng.normal(0.0, 0.3, n) * step
        qd = rng.normal(0.0, 0.3, n) * vmax
        tau = rng.normal(0.0, 0.3, n) * effort
        j = k % n
        kind = k % 11
        if kind == 1:
            q[j] = fast.target_q[j] + step[j]        # on the step window's edge
        elif kind == 2:
            qd[j] = vmax[j]                           # on a limit
        elif kind == 3:
            tau[j] = -effort[j] * 1.5                 # beyond one
        elif kind == 4:
            qd[j] = -0.0                              # a signed zero
        elif kind == 5:
            tau[j] = math.nan
        elif kind == 6:
            q[j] = float(np.clip(q0[j], lo[j], hi[j]))  # (a plain float is no different)
        elif kind == 7:
            tick += 3                                 # a gap of ticks widens the window
        c = joint_command(names, q, qd, tau)
        if kind == 8:
            c.tau_ff = [int(round(x)) for x in c.tau_ff]   # ints are numbers too
        tick += 1
        c.tick, c.session, c.seq = tick, 3, k + 1
        if k == 200:   # a joint beyond its stop for a few ticks (the stops must act alike)
            for emu in (fast, plain):
                qs = emu.sim.q
                qs[2] = emu.stop_hi[2] + 0.01
                emu.sim.set_state(qs, emu.sim.qd)
        outs = [emu.tick(k, {"command": c}) for emu in (fast, plain)]
        for f in ("q", "qd", "tau"):
            assert np.array(getattr(outs[0]["state"], f)).tobytes() == \
                np.array(getattr(outs[1]["state"], f)).tobytes(), (k, f)
        for a, b in ((fast.sim._qt, plain.sim._qt), (fast.sim._qdt, plain.sim._qdt),
                     (fast.sim._ff, plain.sim._ff)):
            assert a.tobytes() == b.tobytes(), (k, kind)
    assert dict(fast.ctx.counters) == dict(plain.ctx.counters)
    assert fast.ctx.counters["commands"] > 300 and fast.ctx.counters["clamped_torque"] > 10
    assert 150 < sum(hits) < len(hits)   # both paths were taken
    assert fast.ctx.counters["stop_contact_ticks"] > 0


def test_the_truth_is_built_only_when_something_takes_it():
    """With a push acting, the truth carries the push's joint torques when the output is
    wanted (or when nothing says), and is not built at all when nothing reads or records it;
    the push acts on the robot alike."""
    from secact.graph import fill_defaults
    from secact.plugins.hw_robot.emulator import RobotEmulator
    push = {"name": "p", "link": "torso", "point": [0.1, 0.0, 0.3], "direction": [1.0, 0.0, 0.0],
            "force": 200.0, "start": 0.005, "duration": 0.02, "profile": "half_sine"}
    states = {}
    for wanted in (None, {"state", "truth"}, {"state"}):
        emu, model = _emulator()
        ctx = emu.ctx
        ctx.counters.clear()
        ctx.wanted_outputs = wanted
        emu = RobotEmulator(ctx, fill_defaults(RobotEmulator.SCHEMA, {"pushes": [push]}))
        emu.start()
        q0 = emu.target_q.copy()
        outs = []
        for k in range(30):
            c = joint_command(list(model.joint_names), q0, np.zeros(model.dof), np.zeros(model.dof))
            c.tick, c.session, c.seq = k, 3, k + 1
            outs.append(emu.tick(k, {"command": c}))
        key = "all" if wanted is None else ",".join(sorted(wanted))
        states[key] = np.array([o["state"].q for o in outs])
        if wanted is not None and "truth" not in wanted:
            assert all("truth" not in o for o in outs)
        else:
            assert all("truth" in o for o in outs)
            assert outs[2]["truth"].confidence == 0.0
            assert outs[10]["truth"].confidence == 1.0 and np.any(outs[10]["truth"].tau_ext)
    assert np.array_equal(states["all"], states["state"])       # the push acted alike
    assert np.array_equal(states["all"], states["state,truth"])
    assert not np.array_equal(states["all"][0], states["all"][-1])
