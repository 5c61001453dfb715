"""Shared helpers for the model and simulator tests (owned by the simulator tests: the backend
conformance suite and the exudyn and MuJoCo backend files)."""
from __future__ import annotations

import os

import numpy as np
import pytest

from secact.model import Joint, JointHardware, Link, RawJoint, build_model, rpy_to_matrix
from secact.simulator import SimOverrides, SimulationDiverged

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
URDF_DIR = os.path.join(HERE, "urdf")
SIMON = os.path.join(ROOT, "configs", "robots", "simon.yaml")

# the ideal rigid-body robot: no reflected rotor inertia, no friction (for closed forms)
PASSIVE = SimOverrides(rotor_inertia=False, friction=False)


def urdf(name: str) -> str:
    """Path of a test URDF."""
    return os.path.join(URDF_DIR, name)


def pendulum_model(length=1.0, mass=1.0, inertia=1e-6):
    """A single revolute joint about y with a point-like mass hanging ``length`` below."""
    links = [Link("base"), Link("bob", mass, [0, 0, -length], np.eye(3) * inertia)]
    j = Joint("swing", "revolute", "base", "bob", axis=[0, 1, 0], lower=-3, upper=3)
    return build_model("pendulum", links, [RawJoint(j, j.name, "base", "bob", np.eye(3), np.zeros(3))])


def chain_model(n=3):
    """An n-link passive chain of unit-length rods, alternating axes (y, x), for energy tests."""
    links = [Link("base")]
    raws = []
    for i in range(n):
        m = 1.0 + 0.3 * i
        I = m / 12.0 * np.diag([1.0, 1.0, 0.01])
        links.append(Link(f"l{i}", m, [0, 0, -0.5], I))
        ax = [0, 1, 0] if i % 2 == 0 else [1, 0, 0]
        j = Joint(f"j{i}", "revolute", "base" if i == 0 else f"l{i-1}", f"l{i}",
                  origin_xyz=[0, 0, 0 if i == 0 else -1.0], axis=ax, lower=-10, upper=10)
        raws.append(RawJoint(j, j.name, j.parent, j.child, np.eye(3), j.origin_xyz))
    return build_model("chain", links, raws)


def mechanical_energy(sim, model, gravity=9.81):
    """Kinetic (from the simulator's M) plus potential energy of the bodies' COMs."""
    from secact.model import Kinematics
    kin = Kinematics(model)
    q, qd = sim.q, sim.qd
    T = 0.5 * qd @ sim.mass_matrix(q) @ qd
    P = kin.poses(q)
    V = 0.0
    for name, link in model.links.items():
        if name == model.base_link:
            continue
        R, p = P[name]
        V += link.mass * gravity * (R @ link.com + p)[2]
    return T + V


@pytest.fixture
def no_cwd_writes(tmp_path, monkeypatch):
    """Run in an empty directory and fail if anything was written into it."""
    monkeypatch.chdir(tmp_path)
    yield tmp_path
    assert os.listdir(tmp_path) == [], f"files written into the working directory: {os.listdir(tmp_path)}"


def diverge_then_recover(sim, match, q_bound=None):
    """Drive a planar2 simulator (q0 = [0.1, 0]) into exponential blow-up with an absurd negative
    stiffness: ``step`` must raise :class:`SimulationDiverged` (message matching ``match``) while
    every q it returned before was finite (and within ``q_bound`` if given); it stays diverged
    until ``set_state``, after which it steps finitely again."""
    sim.set_gains([-1e7, -1e7], [0.0, 0.0])  # absurd negative stiffness: exponential blow-up
    with pytest.raises(SimulationDiverged, match=match):
        for _ in range(10000):
            sim.step(1e-3)
            assert np.all(np.isfinite(sim.q))
            if q_bound is not None:
                assert np.abs(sim.q).max() <= q_bound
    with pytest.raises(SimulationDiverged):
        sim.step(1e-3)  # stays diverged until the state is reset
    sim.set_gains(100.0, 10.0)
    sim.set_state([0.0, 0.0])
    sim.step(1e-3)
    assert np.all(np.isfinite(sim.q))


def drive_mimic_master(sim, model) -> int:
    """Drive branching.urdf's mimic master finger to 0.03 for 0.5 s under stiff PD; return its
    model index."""
    i = model.joint_index("finger_left_joint")
    q = np.zeros(model.dof)
    q[i] = 0.03
    sim.set_targets(q)
    sim.set_gains(np.full(model.dof, 500.0), np.full(model.dof, 20.0))
    for _ in range(500):
        sim.step(1e-3)
    return i
