"""A technique's simulation started in motion does not jolt on its first step: the start state
is set with the first tick's commands in place (exudyn derives its initial accelerations at
that moment), so both backends agree from the first tick."""
from __future__ import annotations

from pathlib import Path

import lcm
import numpy as np
import yaml

from secact.graph import load_graph
from secact.host import Host
from secact.msgs import joint_command_t
from secact.scheduler import Runner

ROOT = Path(__file__).resolve().parents[1]


def _first_commands(tmp_path: Path, backend: str) -> tuple[list[str], np.ndarray]:
    t = np.arange(0, 0.2, 0.01)
    names = ["right_shoulder_x", "right_elbow_x", "right_wrist_x", "left_shoulder_x"]
    # arms raised (gravity loads them) and moving from the first sample on
    q = np.column_stack([1.2 + 0.5 * t, 1.0 + 0 * t, 0.3 + 2.0 * t, 1.0 + 0 * t])
    qd = np.column_stack([np.full_like(t, 0.5), 0 * t, np.full_like(t, 2.0), 0 * t])
    np.savez(tmp_path / "moving.npz", t=t, joint_names=np.array(names), joint_pos=q,
             joint_vel=qd)
    graph = {
        "name": "first_tick", "duration": 0.03, "clock": {"mode": "lockstep", "rate_hz": 1000},
        "defaults": {"robot": str(ROOT / "configs" / "robots" / "simon.yaml"),
                     "simulator": backend},
        "nodes": {
            "source": {"type": "trajectory_file",
                       "params": {"path": "moving.npz", "missing": "zero"},
                       "outputs": {"motion": "PRIMARY"}},
            "technique": {"type": "ff", "params": {
                "motion": "moving.npz", "missing": "zero",
                "primary_joints": ["right_shoulder_x", "right_elbow_x", "right_wrist_x"]},
                          "inputs": {"motion": "PRIMARY"}, "outputs": {"command": "CMD"}}}}
    path = tmp_path / f"{backend}.yaml"
    path.write_text(yaml.safe_dump(graph))
    reg = Host().registry
    log = tmp_path / f"{backend}.lcmlog"
    Runner(load_graph(path, reg), reg, record=str(log)).run()
    msgs = [joint_command_t.decode(e.data) for e in lcm.EventLog(str(log), "r")
            if e.channel == "CMD"]
    return msgs[0].names, np.array([m.qd for m in msgs])


def test_exudyn_takes_its_first_accelerations_from_the_commands_in_force():
    """The backend contract the first tick relies on: set_state derives the accelerations from
    the commands in force, so a state set before the commands jolts (exudyn), after does not."""
    from secact.model import load_robot
    model = load_robot(ROOT / "configs" / "robots" / "simon.yaml")
    reg = Host().registry
    jolt = {}
    for order in ("state first", "commands first"):
        sim = reg.simulator_backend("exudyn").create(model, None)
        q0, qd0 = np.zeros(model.dof), np.zeros(model.dof)
        q0[model.joint_index("right_shoulder_x")], q0[model.joint_index("right_wrist_x")] = 1.2, 0.3
        qd0[model.joint_index("right_wrist_x")] = 2.0

        def commands():
            sim.set_gains(model.hw_kp, model.hw_kd)
            sim.set_targets(q0 + 0.001 * qd0, qd0)
            sim.set_feedforward(sim.gravity_torques(q0))
        if order == "state first":
            sim.set_state(q0, qd0)
            commands()
        else:
            commands()
            sim.set_state(q0, qd0)
        sim.step(0.001)
        jolt[order] = np.abs(sim.qd - qd0).max()
    assert jolt["state first"] > 1.0 and jolt["commands first"] < 0.05


def test_the_technique_sets_its_start_state_after_the_first_commands(tmp_path, monkeypatch):
    """The stage's first tick: targets and feedforward in, then the start state, then the step
    (a regression that sets the state first only would jolt exudyn, as above)."""
    from secact.plugins.sim_exudyn import simulator as exu_sim
    cls = next(c for c in vars(exu_sim).values() if isinstance(c, type)
               and c.__module__ == exu_sim.__name__ and hasattr(c, "_set_state"))
    calls = []
    for name in ("set_state", "set_targets", "set_feedforward", "step"):
        orig = getattr(cls, name)
        monkeypatch.setattr(cls, name, lambda self, *a, _o=orig, _n=name, **k:
                            (calls.append(_n), _o(self, *a, **k))[1])
    _first_commands(tmp_path, "exudyn")
    first = calls[:calls.index("step")]
    assert first[-1] == "set_state" and "set_targets" in first and "set_feedforward" in first
    assert first.index("set_feedforward") < len(first) - 1


def test_simulation_started_in_motion_agrees_across_backends_from_the_first_tick(tmp_path):
    names, qd_exu = _first_commands(tmp_path, "exudyn")
    _, qd_mj = _first_commands(tmp_path, "mujoco")
    wrist = names.index("right_wrist_x")
    # no joint jolts: every velocity within 0.5 rad/s of the other backend's, and the moving
    # wrist near its 2 rad/s
    assert np.abs(qd_exu - qd_mj).max() < 0.5
    assert abs(qd_exu[0, wrist] - 2.0) < 0.5 and abs(qd_mj[0, wrist] - 2.0) < 0.5
