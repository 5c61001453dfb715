"""exudyn backend specifics. All real simulation.

The checks every backend shares (closed-form physics, SIMON, overrides, friction, saturation,
external forces, save/restore, divergence, ...) run for exudyn in ``test_sim_conformance.py``;
here: the plugin's hook, the end-of-step inverse dynamics of generalized-alpha, and the
internal coordinate of a mimic joint."""
from __future__ import annotations

import math

import numpy as np
import pytest

from secact.model import load_robot
from secact.simulator import SimOverrides
from secact.plugins.sim_exudyn import create_simulator, secact_simulator_backends
from fixtures_sim import SIMON, drive_mimic_master, urdf


def test_backend_hook():
    (b,) = secact_simulator_backends()
    assert b.name == "exudyn" and b.available()  # (what create returns: test_sim_conformance)


def test_inverse_dynamics_then_forward_reproduces_trajectory():
    """tau(t) = ID(q*(t)) of a smooth trajectory, applied open loop (zero gains), gives q*(t)."""
    model = load_robot(urdf("arm7.urdf"))
    ov = SimOverrides(friction=False)  # rotor inertia on: ID and simulation both include it
    h = 1e-4
    A = np.linspace(0.3, 0.1, model.dof)
    w = 2 * math.pi * 1.5

    def traj(t):
        return A * np.sin(w * t) + 0.2, A * w * np.cos(w * t), -A * w * w * np.sin(w * t)

    q0, qd0, _ = traj(0.0)
    sim = create_simulator(model, ov, dt=h, q0=q0, qd0=qd0, newton_tolerance=1e-12)
    sim.set_gains(0.0, 0.0)
    sim.set_feedforward(sim.inverse_dynamics(*traj(0.0)))
    sim.set_state(q0, qd0)  # initial accelerations consistent with the initial torque
    worst = 0.0
    for k in range(2000):  # 0.2 s
        t1 = (k + 1) * h
        # generalized-alpha satisfies the equations of motion at the end of the step
        sim.set_feedforward(sim.inverse_dynamics(*traj(t1)))
        sim.step(h)
        worst = max(worst, np.abs(sim.q - traj(t1)[0]).max())
    assert worst < 1e-6


def test_inverse_dynamics_replays_simulated_trajectory_exactly():
    """Record a PD-driven SIMON run, replay ID(q, qd, qdd) of it open loop: same motion."""
    model = load_robot(SIMON)
    ov = SimOverrides(friction=False)
    kw = dict(newton_tolerance=1e-12)
    a = create_simulator(model, ov, **kw)
    rec = []
    for k in range(300):
        t = (k + 1) * 1e-3
        a.set_targets(0.4 * np.sin(6 * t) * np.ones(model.dof))
        a.step(1e-3)
        rec.append((a.q, a.qd, a.qdd))
    b = create_simulator(model, ov, **kw)
    b.set_gains(0.0, 0.0)
    worst = 0.0
    for q, qd, qdd in rec:
        b.set_feedforward(b.inverse_dynamics(q, qd, qdd))
        b.step(1e-3)
        worst = max(worst, np.abs(b.q - q).max())
    assert worst < 1e-6


def test_mimic_slave_coordinate_follows_master():
    """The slave finger's exudyn tree coordinate follows the master (public checks: conformance)."""
    model = load_robot(urdf("branching.urdf"))
    sim = create_simulator(model)
    i = drive_mimic_master(sim, model)
    k = [j.name for j in model.tree_joints].index("finger_right_joint")
    qt = sim._mbs.systemData.GetODE2Coordinates()
    assert qt[k] == pytest.approx(sim.q[i], abs=1e-4)


def test_preset_state_then_set_state_is_the_double_set_state():
    """The technique stage's first tick: ``_preset_state`` (q, qd only, no solver
    initialisation) before the commands, ``set_state`` after them, steps exactly as two full
    ``set_state`` calls; in between q, qd and the kinematics are the new state's."""
    model = load_robot(SIMON)
    n = model.dof
    rng = np.random.default_rng(5)
    q0 = np.clip(rng.normal(0.0, 0.2, n), model.lower, model.upper)
    qd0 = rng.normal(0.0, 0.1, n)
    ov = SimOverrides(mass_scale=2.0, friction=False)
    old, new = create_simulator(model, ov), create_simulator(model, ov)
    old.set_state(q0, qd0)
    new._preset_state(q0, qd0)
    assert np.array_equal(new.q, q0) and np.array_equal(new.qd, qd0)
    link = model.joints[-1].child
    assert all(np.array_equal(x, y) for x, y in zip(new.link_pose(link), old.link_pose(link)))
    qt = q0 + 0.05
    for sim in (old, new):
        sim.set_gains(0.01 * model.hw_kp, 0.1 * model.hw_kd)
        sim.set_targets(qt, np.zeros(n))
        sim.set_feedforward(sim.gravity_torques(q0))
        sim.set_state(q0, qd0)
    for _ in range(20):
        for sim in (old, new):
            sim.step()
        assert old.q.tobytes() == new.q.tobytes() and old.qd.tobytes() == new.qd.tobytes()
    assert not np.array_equal(old.q, q0)
