"""Robot model: SIMON, URDF loading (three shapes + broken files), YAML errors, kinematics."""
from __future__ import annotations

import math
import os
import textwrap
from pathlib import Path

import numpy as np
import pytest

from secact.model import Kinematics, RobotModelError, combine_inertial, load_robot
from fixtures_sim import SIMON, urdf


# ------------------------------------------------------------------ SIMON
def test_simon_structure():
    m = load_robot(SIMON)
    assert m.dof == 16
    assert m.joint_names[:2] == ["torso_yaw", "torso_pitch"]
    for side in ("left", "right"):
        for j in ("shoulder_x", "shoulder_y", "shoulder_z", "elbow_x", "forearm_z", "wrist_x", "wrist_y"):
            assert f"{side}_{j}" in m.joint_names
    # head and hands are fixed: merged into bodies but still addressable
    assert "head" not in m.links and "head" in m.link_names
    assert "left_hand" not in m.links and m.resolve_link("left_hand")[0] == "left_wrist_link2"
    assert 20.0 <= m.total_mass <= 30.0
    assert m.lower[m.joint_index("left_wrist_x")] <= math.radians(-40)
    # very high hardware gains; reflected rotor inertia = ratio^2 * rotor
    assert m.hw_kp[m.joint_index("left_shoulder_x")] >= 5000
    assert m.rotor_inertia[m.joint_index("left_shoulder_x")] == pytest.approx(160 ** 2 * 1.8e-5)
    assert np.all(m.coulomb_friction > 0) and np.all(m.viscous_friction > 0)
    # X joints are flexion: axis sideways (world y) at q = 0
    kin = Kinematics(m)
    axes = kin.poses(np.zeros(16))["_axes"]
    tree = [j.name for j in m.tree_joints]
    for name in ("left_shoulder_x", "right_elbow_x", "left_wrist_x"):
        a, _ = axes[tree.index(name)]
        assert abs(abs(a[1]) - 1.0) < 1e-12, name
    assert abs(axes[tree.index("torso_yaw")][0][2]) == pytest.approx(1.0)


def test_simon_zero_pose_is_passive_rest():
    """Every arm joint: the COM of everything below it is below (or on) its axis at q = 0."""
    m = load_robot(SIMON)
    kin = Kinematics(m)
    P = kin.poses(np.zeros(m.dof))
    tree = m.tree_joints
    for k, j in enumerate(tree):
        if j.name.startswith("torso"):
            continue
        a, o = P["_axes"][k]
        # bodies in the subtree of this joint
        sub, frontier = set(), {j.child}
        while frontier:
            b = frontier.pop()
            sub.add(b)
            frontier |= {jj.child for jj in tree if jj.parent == b}
        mass = sum(m.links[b].mass for b in sub)
        com = sum(m.links[b].mass * (P[b][0] @ m.links[b].com + P[b][1]) for b in sub) / mass
        g = np.array([0, 0, -1.0])
        # gravity torque about the axis vanishes and the COM hangs below
        assert abs(np.cross(com - o, g) @ a) < 1e-12, j.name
        if abs(a[2]) < 0.5:
            assert com[2] < o[2], j.name


def test_fingerprint_stable_and_sensitive():
    a, b = load_robot(SIMON), load_robot(SIMON)
    assert a.fingerprint() == b.fingerprint()
    assert len(a.fingerprint()) == 64
    c = a.with_overrides(kp={"left_*": 1.0})
    assert c.fingerprint() != a.fingerprint()
    assert c.hw_kp[c.joint_index("left_elbow_x")] == 1.0
    assert c.hw_kp[c.joint_index("right_elbow_x")] == a.hw_kp[a.joint_index("right_elbow_x")]


def test_select_joints():
    m = load_robot(SIMON)
    left = m.select_joints(["left_*"])
    assert len(left) == 7 and left == sorted(left)
    assert m.select_joints("torso_yaw") == [0]
    with pytest.raises(RobotModelError, match="did you mean 'left_elbow_x'"):
        m.select_joints(["left_elbow"])
    with pytest.raises(RobotModelError, match="left_elbw_x"):
        m.joint_index("left_elbw_x")


# ------------------------------------------------------------------ URDF
def test_urdf_planar2():
    m = load_robot(urdf("planar2.urdf"))
    assert m.dof == 2 and m.joint_names == ["j1", "j2"]
    assert m.effort_limit.tolist() == [100, 100]
    assert m.links["link2"].mass == 2.0


def test_urdf_branching_tree():
    m = load_robot(urdf("branching.urdf"))
    assert m.base_link == "world"
    # fixed joints merged: mount into world, bracket (massless) and tool_frame into their parents
    assert "mount" not in m.links and "bracket" not in m.links and "tool_frame" not in m.links
    assert m.resolve_link("tool_frame")[0] == "arm_a"
    assert set(m.joint_names) == {"spin", "arm_a_joint", "slide", "finger_left_joint"}
    spin = m.joints[m.joint_index("spin")]
    assert spin.type == "continuous" and spin.lower == -math.inf and spin.upper == math.inf
    assert spin.hardware.viscous_friction == 0.5 and spin.hardware.coulomb_friction == 0.2
    assert m.joints[m.joint_index("slide")].type == "prismatic"
    (mj,) = m.mimic_joints
    assert mj.name == "finger_right_joint" and mj.mimic == ("finger_left_joint", 1.0, 0.0)
    # the skewed axis is normalised
    assert np.linalg.norm(m.joints[m.joint_index("arm_a_joint")].axis) == pytest.approx(1.0)
    # arm_a_joint's origin is re-expressed in the turret body (bracket merged)
    j = m.joints[m.joint_index("arm_a_joint")]
    assert j.parent == "turret" and np.allclose(j.origin_xyz, [0.1, 0, 0.2])


def test_urdf_arm7():
    m = load_robot(urdf("arm7.urdf"))
    assert m.dof == 7 and m.joint_names == [f"a{i}" for i in range(1, 8)]
    assert "flange" in m.link_names
    assert m.total_mass == pytest.approx(4 + 4 + 3 + 2.7 + 1.7 + 1.8 + 0.3)


def test_urdf_broken_names_element():
    with pytest.raises(RobotModelError) as e:
        load_robot(urdf("broken_missing_link.urdf"))
    msg = str(e.value)
    assert "broken_missing_link.urdf" in msg and "'elbow'" in msg and "'forearm'" in msg
    with pytest.raises(RobotModelError) as e:
        load_robot(urdf("broken_syntax.urdf"))
    assert "broken_syntax.urdf:" in str(e.value) and "syntax" in str(e.value)
    with pytest.raises(RobotModelError, match="no such file"):
        load_robot(urdf("does_not_exist.urdf"))


def test_urdf_joint_without_limits(tmp_path):
    p = tmp_path / "nolimit.urdf"
    p.write_text('<robot name="r"><link name="a"/><link name="b"/>'
                 '<joint name="hinge" type="revolute"><parent link="a"/><child link="b"/></joint></robot>')
    with pytest.raises(RobotModelError, match=r"nolimit.urdf:1: joint 'hinge'"):
        load_robot(str(p))


def test_yaml_referencing_urdf(tmp_path):
    p = tmp_path / "arm.yaml"
    p.write_text(textwrap.dedent(f"""\
        name: arm7_lab
        urdf: {urdf('arm7.urdf')}
        defaults:
          hardware: {{kp: 100, kd: 5}}
        joints:
          a2:
            hardware: {{kp: 2000, kd: 60, motor: {{rotor_inertia: 1.0e-5, gear_ratio: 100}}}}
            limits: {{lower: "-90 deg", upper: "90 deg"}}
        """))
    m = load_robot(str(p))
    assert m.name == "arm7_lab" and m.dof == 7
    assert m.hw_kp.tolist() == [100, 2000, 100, 100, 100, 100, 100]
    assert m.rotor_inertia[1] == pytest.approx(0.1)
    assert m.lower[1] == pytest.approx(-math.pi / 2)
    # friction from the URDF <dynamics> survives when no hardware block is given
    assert m.viscous_friction[0] == 0.5
    p.write_text(f"urdf: {urdf('arm7.urdf')}\njoints:\n  a9: {{hardware: {{kp: 1}}}}\n")
    with pytest.raises(RobotModelError, match=r"arm.yaml:3: .*'a9'"):
        load_robot(str(p))


# ------------------------------------------------------------------ YAML errors
_GOOD = """\
name: two
links:
  base: {}
  upper: {mass: 1.0, com: [0, 0, -0.2], inertia: [0.01, 0.01, 0.001]}
joints:
  shoulder:
    type: revolute
    parent: base
    child: upper
    axis: [0, 1, 0]
    limits: {lower: -1, upper: 1}
"""


def _write(tmp_path, text):
    p = tmp_path / "robot.yaml"
    p.write_text(text)
    return str(p)


def test_yaml_good(tmp_path):
    m = load_robot(_write(tmp_path, _GOOD))
    assert m.dof == 1 and m.links["upper"].mass == 1.0


@pytest.mark.parametrize("old,new,pattern", [
    ("parent: base", "parent: bse", r"robot.yaml:8: joint 'shoulder': parent link 'bse'"),
    ("mass: 1.0", "mass: -1.0", r"robot.yaml:4: link 'upper': mass must be >= 0"),
    ("inertia: [0.01, 0.01, 0.001]", "inertia: [0.01, 0.01, 0.5]", r"robot.yaml:4: link 'upper' inertia"),
    ("axis: [0, 1, 0]", "axis: [0, 0, 0]", r"robot.yaml:\d+: joint 'shoulder': axis"),
    ("axis: [0, 1, 0]", "axiss: [0, 1, 0]", r"robot.yaml:10: joint 'shoulder': unknown key 'axiss'"),
    ("type: revolute", "type: ball", r"robot.yaml:\d+: joint 'shoulder': type 'ball'"),
    ("limits: {lower: -1, upper: 1}", "limits: {lower: 1, upper: -1}", r"joint 'shoulder': lower limit"),
    ("lower: -1", "lower: minus one", r"robot.yaml:11: joint 'shoulder' limits.lower"),
    ("lower: -1", "lower: .nan", r"robot.yaml:11: joint 'shoulder' limits.lower: NaN is not"),
])
def test_yaml_errors_name_file_element_line(tmp_path, old, new, pattern):
    assert old in _GOOD
    with pytest.raises(RobotModelError, match=pattern):
        load_robot(_write(tmp_path, _GOOD.replace(old, new)))


def test_yaml_syntax_and_type_errors(tmp_path):
    with pytest.raises(RobotModelError, match="robot.yaml: YAML syntax error"):
        load_robot(_write(tmp_path, "links: [unclosed\n"))
    with pytest.raises(RobotModelError, match="unknown robot file type"):
        load_robot(str(tmp_path / "robot.sdf"))
    # only safe YAML: python tags are rejected
    with pytest.raises(RobotModelError):
        load_robot(_write(tmp_path, "name: !!python/object/apply:os.system ['true']\n" + _GOOD[10:]))


# ------------------------------------------------------------------ inertia and kinematics
def test_combine_inertial_point_masses():
    m, c, I = combine_inertial(1.0, [0, 0, 1.0], np.zeros((3, 3)), 1.0, [0, 0, -1.0], np.zeros((3, 3)))
    assert m == 2.0 and np.allclose(c, 0)
    assert np.allclose(I, np.diag([2.0, 2.0, 0.0]))


@pytest.mark.parametrize("path", [urdf("branching.urdf"), urdf("arm7.urdf"), SIMON])
def test_jacobian_matches_finite_differences(path):
    m = load_robot(path)
    kin = Kinematics(m)
    rng = np.random.default_rng(0)
    q = rng.uniform(-0.5, 0.5, m.dof)
    link = m.link_names[-1]
    pt = np.array([0.01, -0.02, 0.03])
    J = kin.jacobian(link, q, pt)
    eps = 1e-6
    for i in range(m.dof):
        dq = np.zeros(m.dof)
        dq[i] = eps
        xp, xm = kin.point_world(link, q + dq, pt), kin.point_world(link, q - dq, pt)
        assert np.allclose((xp - xm) / (2 * eps), J[:3, i], atol=1e-7)
        Rp, Rm = kin.link_pose(link, q + dq)[0], kin.link_pose(link, q - dq)[0]
        W = (Rp - Rm) / (2 * eps) @ kin.link_pose(link, q)[0].T
        assert np.allclose([W[2, 1], W[0, 2], W[1, 0]], J[3:, i], atol=1e-7)


def test_placeholder_velocity_limits_are_warned_once_naming_the_joints(tmp_path, caplog):
    """solo12's URDF gives 1000 rad/s and 1000 N m on every joint: accepted silently, the
    driver's start-up ramp ran at 500 rad/s and a leg jumped 64 deg in 12 ms. Now one warning
    names them; a real robot's limits say nothing."""
    import logging
    from secact.model import load_robot
    text = (Path(__file__).parent / "urdf" / "planar2.urdf").read_text()
    import re
    fake = re.sub(r'velocity="[0-9.eE+-]+"', 'velocity="1000"', text)
    assert fake != text
    (tmp_path / "fake.urdf").write_text(fake)
    with caplog.at_level(logging.WARNING, logger="secact.model"):
        load_robot(tmp_path / "fake.urdf", derive=True)
        load_robot(tmp_path / "fake.urdf", derive=True)
    said = [r.getMessage() for r in caplog.records if "look like placeholders" in r.getMessage()]
    assert len(said) == 1 and "1000 rad/s" in said[0] and "limits: {velocity" in said[0], said
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="secact.model"):
        load_robot(Path(__file__).parent.parent / "configs" / "robots" / "simon.yaml")
    assert not [r for r in caplog.records if "placeholders" in r.getMessage()]
