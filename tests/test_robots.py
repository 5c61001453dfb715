"""Robots of other shapes than SIMON, each through the whole hardware path (source -> [technique]
-> robot_driver -> robot_emulator), with the stability check `secact run` does:

* a dual-arm robot on a fixed torso with mimic-joint grippers (URDF + hardware file by pattern,
  renamed gripper joints, the head fixed for the run), keyframes motion;
* a 29-DOF humanoid, fixed base (URDF + hardware file without acceleration limits: derived),
  a recorded clip in the matrix layout with a floating-base prefix, written here;
* a bare URDF with no hardware file at all (gains and limits derived, one warning).

Each runs a baseline and one technique; no joint passes its limits in the measured state.
"""
from __future__ import annotations

import re
import sys
from pathlib import Path

import numpy as np
import pytest

from secact.model import load_robot, load_urdf

from conftest import run_cli

ROBOTS = Path(__file__).resolve().parent / "robots"
sys.path.insert(0, str(ROBOTS))
from clips import CLIP_RENAMED, write_humanoid_clip  # noqa: E402
from graphs import write_graph  # noqa: E402

DUAL = ROBOTS / "dual_arm.yaml"
HUMANOID = ROBOTS / "humanoid29.yaml"
PLAIN = ROBOTS / "plain_arm.urdf"
WAVE = ROBOTS / "dual_arm_wave.yaml"
# one encoder count of the emulator (18 bits), the resolution of the measured state
COUNT = 2 * np.pi / 2 ** 18


def _measured_inside_limits(npz, robot):
    z = np.load(npz)
    names = [str(n) for n in z["state_names"]]
    assert names == robot.joint_names
    q = z["state_q"]
    below = robot.lower - q
    above = q - robot.upper
    worst = np.maximum(below, above).max(axis=0)
    bad = [f"{n} by {w:.4f}" for n, w in zip(names, worst) if w > COUNT]
    assert not bad, f"measured joints past their limits: {bad}"
    return z


def _secondary_motion(zb, zf):
    """(joint index, technique's peak-to-peak, baseline's) of the joint the primary motion does
    not move that moves most with the technique."""
    still = np.ptp(zf["motion_q"], axis=0) < 1e-9
    ptp_f, ptp_b = np.ptp(zf["state_q"], axis=0), np.ptp(zb["state_q"], axis=0)
    k = int(np.argmax(np.where(still, ptp_f, -1)))
    return k, ptp_f[k], max(ptp_b[k], COUNT)


def _run(graph):
    r = run_cli("run", str(graph))
    assert r.code == 0, r.out + r.err
    assert "stability check" not in r.err or "FAIL" not in r.err
    return r


def test_dual_arm_model_from_hardware_file():
    m = load_robot(DUAL)
    assert m.dof == 16 and "head_pan" not in m.joint_names            # fixed for the run
    assert "left_gripper" in m.joint_names                            # renamed
    assert [j.mimic[0] for j in m.mimic_joints] == ["left_gripper", "right_gripper"]
    i = m.joint_index("right_shoulder_roll")
    assert m.hw_kp[i] == 2000 and np.isclose(m.rotor_inertia[i], 1.6e-5 * 160 ** 2)
    assert m.acceleration_limit[m.joint_index("left_elbow")] == 30     # exact over defaults
    assert m.acceleration_limit[m.joint_index("left_shoulder_yaw")] == 20
    # the fixed head is merged into the torso: its mass moves with the base now
    bare = load_urdf(ROBOTS / "dual_arm.urdf")
    assert m.total_mass == pytest.approx(bare.total_mass - 2.5)


def test_dual_arm_baseline_and_ff(tmp_path):
    robot = load_robot(DUAL)
    src = {"type": "keyframes", "params": {"path": str(WAVE), "missing": "zero"}}
    base = write_graph(tmp_path / "base.yaml", DUAL, src, duration=3.4, npz=tmp_path / "b.npz")
    done = _run(base)
    zb = _measured_inside_limits(tmp_path / "b.npz", robot)
    # the driver's tracking error per joint kind: the grippers' (prismatic) in mm, not in "deg"
    line = next(ln for ln in done.out.splitlines() if "largest |q_cmd - q_meas|" in ln)
    _, rad, _, m = re.search(r"\| ([0-9.]+) deg \((\w+)\), ([0-9.]+) mm \((\w+)\)",
                             line).group(1, 2, 3, 4)
    assert robot.joints[robot.joint_index(m)].is_prismatic, line
    assert not robot.joints[robot.joint_index(rad)].is_prismatic, line
    ff = write_graph(tmp_path / "ff.yaml", DUAL, src, {"type": "ff", "params": {
        "motion": str(WAVE), "missing": "zero", "gain_fraction": 0.05, "mass_scale": 2.0,
        "inertia_scale": 2.0, "gain_overrides": {"right_shoulder_*": 0.3, "right_elbow": 0.3}}},
        duration=3.4, npz=tmp_path / "f.npz")
    _run(ff)
    zf = _measured_inside_limits(tmp_path / "f.npz", robot)
    # the primary arm follows the wave in both runs
    i = robot.joint_index("right_shoulder_pitch")
    for z in (zb, zf):
        assert z["state_q"][:, i].min() < -1.2
    # On a fixed torso the arms do not load each other: the secondary motion is in the swinging
    # arm's own low-gain wrist, which the stiff baseline holds.
    k, f, b = _secondary_motion(zb, zf)
    assert robot.joint_names[k].startswith("right_wrist") and f > 5 * b, (robot.joint_names[k], f, b)

    # Table I for this robot: the joints the wave moves are the primary ones, the DOFs shown
    # the other joints with the most motion (the wrist found above among them)
    from secact.plugins.report import load_log
    from secact.plugins.report.metrics import table1_joints, table1_row
    runs = [load_log(base.with_suffix(".lcmlog")), load_log(ff.with_suffix(".lcmlog"))]
    dofs, primary = table1_joints(runs)
    assert set(primary) == {"right_shoulder_pitch", "right_shoulder_roll", "right_elbow",
                            "right_wrist_pitch"}   # (the grippers: held)
    assert robot.joint_names[k] in dofs and not set(dofs) & set(primary) and len(dofs) == 3
    row = table1_row(runs[1], "ff", dofs, primary)
    assert row.variance[robot.joint_names[k]] == pytest.approx(np.var(zf["state_q"][:, k]), rel=1e-3)
    r = run_cli("report", str(base.with_suffix(".lcmlog")), str(ff.with_suffix(".lcmlog")),
                "--dofs", "left_elbow,right_wrist_*", "--primary", "right_shoulder_*",
                "-o", str(tmp_path / "r.html"))
    assert r.code == 0, r.err
    page = (tmp_path / "r.html").read_text()
    assert ("Table I: secondary motion of left_elbow, right_wrist_yaw, right_wrist_pitch, "
            "right_wrist_roll, tracking of right_shoulder_*") in page


def test_humanoid_clip_matrix_layout_baseline_and_ff(tmp_path, caplog):
    robot = load_robot(HUMANOID)
    assert robot.dof == 29
    assert np.all(np.isfinite(robot.acceleration_limit))     # derived from effort and inertia
    clip = write_humanoid_clip(tmp_path / "clip.npz")
    mp = {v: k for k, v in CLIP_RENAMED.items()}
    src = {"type": "trajectory_file", "params": {"path": clip, "missing": "zero", "names": mp}}
    base = write_graph(tmp_path / "base.yaml", HUMANOID, src, duration=4.0, npz=tmp_path / "b.npz")
    _run(base)
    zb = _measured_inside_limits(tmp_path / "b.npz", robot)
    # the emulator started at the clip's first pose (no initial_pose given): knees bent at t=0
    kn = robot.joint_index("left_knee_joint")
    assert zb["state_q"][0, kn] == pytest.approx(0.35, abs=1e-3)
    ff = write_graph(tmp_path / "ff.yaml", HUMANOID, src, {"type": "ff", "params": {
        "motion": clip, "missing": "zero", "names": mp, "gain_fraction": 0.05, "mass_scale": 2.0,
        "inertia_scale": 2.0, "gain_overrides": {"right_shoulder_*": 0.3, "right_elbow_joint": 0.3,
                                                 "*_knee_joint": 0.3, "*_hip_pitch_joint": 0.3,
                                                 "waist_*": 0.3}}},
        duration=4.0, npz=tmp_path / "f.npz")
    _run(ff)
    zf = _measured_inside_limits(tmp_path / "f.npz", robot)
    i = robot.joint_index("right_shoulder_pitch_joint")
    assert np.ptp(zf["state_q"][:, i]) > 1.0                  # the primary swing is kept
    k, f, b = _secondary_motion(zb, zf)
    assert f > 5 * b, (robot.joint_names[k], f, b)


def test_bare_urdf_derives_hardware_with_one_warning(tmp_path, caplog):
    from secact.model import derive
    derive._warned.clear()
    with caplog.at_level("WARNING", logger="secact.model"):
        load_robot(PLAIN, derive=True)   # as a graph's robot is loaded
        load_robot(PLAIN, derive=True)   # again (validation, runner): still one warning
    warns = [r.getMessage() for r in caplog.records if r.name == "secact.model"]
    assert len(warns) == 1, warns
    assert "plain_arm" in warns[0] and "kp for all 4 joints" in warns[0] \
        and "acceleration limit for all 4 joints" in warns[0] and "rule:" in warns[0]
    src = {"type": "sine", "params": {"amplitude": 0.3, "frequency_hz": 0.5}}
    g = write_graph(tmp_path / "base.yaml", PLAIN, src, duration=2.0, npz=tmp_path / "b.npz")
    r = run_cli("check", str(g))
    assert r.code == 0, r.out + r.err
    r = run_cli("run", str(g))
    assert r.code == 0, r.out + r.err
    model = load_robot(PLAIN, derive=True)
    assert not np.any(load_robot(PLAIN).hw_kp)          # the bare URDF itself has no gains
    _measured_inside_limits(tmp_path / "b.npz", model)
    assert np.all(model.hw_kp > 0) and np.all(model.hw_kd > 0)
    assert np.all(np.isfinite(model.acceleration_limit))
    # (a passive wrist on this upright arm is an inverted pendulum: the check refuses SIL there)
    ff = write_graph(tmp_path / "ff.yaml", PLAIN, src, {"type": "ff", "params": {
        "gain_fraction": 0.2}}, duration=2.0, npz=tmp_path / "s.npz")
    r = run_cli("run", str(ff))
    assert r.code == 0, r.out + r.err
    _measured_inside_limits(tmp_path / "s.npz", model)


def test_derived_gains_pass_the_check_with_the_arm_stretched_out(tmp_path):
    """arm7 from its bare URDF: the base joint a1 moves ~90x more inertia with the arm swung out
    (a2 at 90 deg) than upright. Gains damped for the upright pose alone fail the check there
    (phase margin ~23 deg); the derived ones pass along a motion that swings the arm out."""
    from secact.plugins.design.graphs import graph_dict
    from secact.plugins.design.graphs import write_graph as write_design_graph
    t = np.arange(0.0, 4.0, 0.01)
    motion = tmp_path / "swing_out.csv"
    motion.write_text("time,a1,a2\n" + "\n".join(
        f"{a:.2f},{0.5 * np.sin(0.5 * np.pi * a):.5f},{1.4 * np.sin(0.25 * np.pi * a):.5f}"
        for a in t) + "\n")
    g = graph_dict("arm7_base", tmp_path, ROBOTS.parent / "urdf" / "arm7.urdf", motion, 4.0, None,
                   {"missing": "zero", "ramp_in_s": 1.0})
    path = write_design_graph(tmp_path / "base.yaml", g, [])
    r = run_cli("check", str(path))
    assert r.code == 0, r.out[-1500:] + r.err[-500:]


@pytest.mark.parametrize("joints", [["elbow"], "reversed"])
def test_a_driver_fed_commands_it_cannot_follow_ends_the_run_as_a_fault(tmp_path, joints):
    """A source that gives the driver some of the robot's joints, or all in another order: every
    command is ignored and the robot never moves. The run ends with exit 1, the fault saying
    what the driver needs, and no motion-quality claim for the robot that stood still."""
    robot = load_robot(PLAIN, derive=True)
    names = list(reversed(robot.joint_names)) if joints == "reversed" else joints
    graph = write_graph(tmp_path / "g.yaml", PLAIN, {"type": "sine", "params": {
        "joints": names, "amplitude": 0.05}}, duration=0.3)
    r = run_cli("run", str(graph))
    assert r.code == 1, r.out + r.err
    assert "the driver followed no command: all 300 it got were ignored" in r.err
    assert f"in the robot's order ({', '.join(robot.joint_names[:4])}" in r.err
    assert "motion quality: not measured (the run faulted" in r.out


def test_a_bare_urdf_at_another_servo_rate_is_pointed_to_its_derive_rate(tmp_path):
    """A bare URDF's gains are derived for a 1 kHz servo: at 500 Hz the hardware loop fails
    the check, and the refusal says how to derive them for the graph's rate; a robot file
    that does so passes and runs."""
    import yaml as _yaml
    g = write_graph(tmp_path / "g.yaml", PLAIN, {"type": "hold", "params": {}}, duration=0.2)
    doc = _yaml.safe_load(g.read_text())
    doc["clock"]["rate_hz"] = 500
    g.write_text(_yaml.safe_dump(doc, sort_keys=False))
    r = run_cli("run", str(g), "--no-record")
    assert r.code == 3, r.out + r.err
    assert ("a bare URDF's gains are derived for a 1000 Hz servo and this graph runs at 500 Hz"
            in r.err and "'derive: {rate_hz: 500}'" in r.err), r.err
    (tmp_path / "pa500.yaml").write_text(f"urdf: {PLAIN}\nderive: {{rate_hz: 500}}\n")
    doc["defaults"]["robot"] = str(tmp_path / "pa500.yaml")
    g.write_text(_yaml.safe_dump(doc, sort_keys=False))
    r = run_cli("run", str(g), "--no-record")
    assert r.code == 0, r.out + r.err


def test_a_command_faster_than_the_limits_is_said_with_how_far_the_robot_fell_behind(tmp_path):
    """A keyframe jump (1.2 rad in 10 ms): the driver rate-limits it, and its summary says how
    far its output fell behind the command (it said only "largest commanded speed 50 %")."""
    (tmp_path / "m.yaml").write_text("joints: [elbow]\ntimes: [0, 0.01]\nframes: [[0], [1.2]]\n")
    g = write_graph(tmp_path / "g.yaml", PLAIN, {"type": "keyframes", "params": {
        "path": str(tmp_path / "m.yaml"), "missing": "zero"}}, duration=0.5)
    r = run_cli("run", str(g), "--no-record")
    line = next((ln for ln in r.out.splitlines() if "rate-limited on" in ln), "")
    m = re.search(r"fell up to ([0-9.]+) deg behind its command \(elbow\)", line)
    assert m and float(m.group(1)) > 30, r.out
