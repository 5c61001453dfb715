"""Robot files referencing a URDF (patterns, renames, fixed joints, package:// paths, derived
data) and the robot checks the graph loader makes on every node's params."""
from __future__ import annotations

import math
import re
import sys
from pathlib import Path

import numpy as np
import pytest

from secact.model import RobotModelError, load_robot, load_urdf
from secact.model.derive import (DeriveRule, carried_inertia_and_load, derive_hardware,
                                  mass_matrix, span_poses)
from secact.robotnames import name_errors

from conftest import run_cli

ROBOTS = Path(__file__).resolve().parent / "robots"
sys.path.insert(0, str(ROBOTS))
from graphs import write_graph  # noqa: E402

DUAL_URDF = ROBOTS / "dual_arm.urdf"


def _robot(tmp_path, text, name="r.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_pattern_then_exact_then_derived(tmp_path):
    p = _robot(tmp_path, f"""
urdf: {DUAL_URDF}
defaults: {{hardware: {{kp: 10}}}}
joints:
  "*_elbow": {{hardware: {{kp: 500, kd: 20}}}}
  left_elbow: {{hardware: {{kd: 30}}, limits: {{acceleration: 7}}}}
""")
    m = load_robot(p)
    le, re_ = m.joint_index("left_elbow"), m.joint_index("right_elbow")
    assert (m.hw_kp[le], m.hw_kd[le]) == (500, 30)       # field by field: pattern kp, exact kd
    assert (m.hw_kp[re_], m.hw_kd[re_]) == (500, 20)
    assert m.acceleration_limit[le] == 7
    # the acceleration limit nobody gave is derived: 0.5 x effort / carried inertia
    I, _ = carried_inertia_and_load(m)
    assert m.acceleration_limit[re_] == pytest.approx(0.5 * m.effort_limit[re_] / I[re_])
    # a joint with only kp (from defaults) gets kd by the damping rule, not 0
    h = m.joint_index("head_pan")
    assert m.hw_kp[h] == 10 and m.hw_kd[h] > 0


def test_derived_gains_follow_the_stated_rule():
    bare = load_urdf(ROBOTS / "plain_arm.urdf")
    rule = DeriveRule()
    m, derived = derive_hardware(bare, rule=rule)
    assert set(derived) == {"kp", "kd", "acceleration limit"}
    M = mass_matrix(bare)
    Ie = 1 / np.diag(np.linalg.inv(M))
    _, load = carried_inertia_and_load(bare)
    w, wmax = 2 * math.pi * rule.bandwidth_hz, 2 * math.pi * rule.max_bandwidth_hz
    kp = np.minimum(np.maximum(Ie * w * w, load / rule.max_sag), Ie * wmax * wmax)
    # kd damps the geometric mean of the reference pose's effective inertia and the heaviest
    # of the span poses' (each joint at +-90 deg): the base yaw moves ~70x more inertia with the
    # arm stretched out than upright
    heavy = np.max([1 / np.diag(np.linalg.inv(mass_matrix(bare, q))) for q in span_poses(bare)],
                   axis=0)
    heavy = np.maximum(heavy, Ie)
    kd = 2 * np.sqrt(kp * np.sqrt(Ie * heavy))
    # but no more derivative gain than a cycle of delay at 1 kHz holds with the check's gain
    # margin (kd dt / Ie <= 0.25), kp then lowered so that the capped kd keeps the damping
    kd_max = rule.derivative_share * Ie * rule.rate_hz
    capped = kd > kd_max
    kp = np.where(capped, np.minimum(kp, (kd_max / 2) ** 2 / np.sqrt(Ie * heavy)), kp)
    kd = np.minimum(kd, kd_max)
    assert np.allclose(m.hw_kp, kp) and np.allclose(m.hw_kd, kd)
    assert capped.any() and np.allclose(m.hw_kd[capped] / (Ie[capped] * rule.rate_hz), 0.25)
    b = bare.joint_index("base_yaw")
    assert heavy[b] > 20 * Ie[b]
    # the upright shoulder holds the arm: its gain comes from the gravity load, not bandwidth
    # (unless the delay's cap lowered it)
    s = bare.joint_index("shoulder")
    assert m.hw_kp[s] == pytest.approx(min(load[s] / rule.max_sag, kp[s])) and \
        m.hw_kp[s] > Ie[s] * w * w
    # a bandwidth asked for in the robot file changes the gains
    # (a slower one, below the delay's cap: the base yaw has no gravity load, kp = Ie w^2)
    slower, _ = derive_hardware(bare, rule=DeriveRule(bandwidth_hz=2.0))
    b = bare.joint_index("base_yaw")
    assert slower.hw_kp[b] == pytest.approx(Ie[b] * (2 * math.pi * 2.0) ** 2)


def test_fixed_takes_patterns_as_joints_does(tmp_path):
    p = _robot(tmp_path, f"urdf: {DUAL_URDF}\nfixed: ['*_gripper_finger1_joint']\n")
    m = load_robot(p)
    assert m.dof == 15 and not m.mimic_joints     # both grippers, their mimics with them
    assert not any("gripper" in n for n in m.joint_names)
    bad = _robot(tmp_path, f"urdf: {DUAL_URDF}\nfixed: ['*_grippr_*']\n", "bad.yaml")
    with pytest.raises(RobotModelError, match=r"bad.yaml:2: fixed: pattern '\*_grippr_\*' "
                                              r"matches no movable joint"):
        load_robot(bad)


def test_rename_and_fixed_joints(tmp_path):
    p = _robot(tmp_path, f"""
urdf: {DUAL_URDF}
rename: {{left_gripper_finger1_joint: lg, head_pan: neck}}
fixed: {{neck: 0.5, lg: 0.02}}
""")
    m = load_robot(p)
    assert "neck" not in m.joint_names and "lg" not in m.joint_names and m.dof == 15
    # the left gripper's mimic finger is fixed with it; the right one still follows its master
    assert [j.name for j in m.mimic_joints] == ["right_gripper_finger2_joint"]
    # the head, fixed at 0.5 rad, is part of the base now: its frame is turned by 0.5 about z
    body, R, _ = m.resolve_link("head")
    assert body == m.base_link and R[1, 0] == pytest.approx(math.sin(0.5))
    # the mimic finger fixed at its own value: multiplier 1, axis -y -> 0.02 m along -y
    _, _, p1 = m.resolve_link("left_finger1")
    _, _, p2 = m.resolve_link("left_finger2")
    assert p1[1] - p2[1] == pytest.approx(0.02 + 0.02 + 0.02)


def test_a_recording_by_the_urdf_names_reads_through_rename_and_fixed(tmp_path):
    """A clip recorded on the robot names its joints as the URDF does. Where the robot file
    renames one, its column is read by the new name; a joint the file holds fixed has its
    column dropped; each with a note (they had been refused as "not a joint of the robot",
    with a did-you-mean to another joint). A clip with both names of one joint is refused."""
    from secact.plugins.sources.motion import MotionFileError, load_motion, robot_motion_kwargs
    p = _robot(tmp_path, f"""
urdf: {DUAL_URDF}
rename: {{left_elbow: l_elbow, head_pan: neck}}
fixed: [neck]
""")
    m = load_robot(p)     # (gains derived: the model is rebuilt, and keeps what was renamed)
    assert m.renamed == {"left_elbow": "l_elbow", "head_pan": "neck"}
    assert m.held_fixed == {"neck": 0.0, "head_pan": 0.0}
    clip = tmp_path / "clip.csv"
    clip.write_text("time,left_elbow,head_pan\n0,-0.5,0.3\n1,-1.0,0.3\n2,-0.5,0.3\n")
    notes: list = []
    traj = load_motion(clip, 100.0, missing="zero", notes=notes, **robot_motion_kwargs(m))
    i = m.joint_names.index("l_elbow")
    assert traj.q[0, i] == pytest.approx(-0.5) and traj.q[100, i] == pytest.approx(-1.0)
    assert "read left_elbow as l_elbow (the robot file renames it: rename:)" in notes
    assert "ignored head_pan: the robot file holds it fixed at 0 (fixed:)" in notes
    assert not any("the robot lacks" in n for n in notes)
    clip.write_text("time,left_elbow,l_elbow\n0,-0.5,-0.5\n1,-1.0,-1.0\n")
    with pytest.raises(MotionFileError, match="'left_elbow' and 'l_elbow' are one joint"):
        load_motion(clip, 100.0, missing="zero", **robot_motion_kwargs(m))


def test_a_mimic_column_off_its_relation_is_noted_with_the_figure():
    """A recording lists a mimic joint's column; the robot moves that joint by its relation
    (here finger2 = 1 x finger1 + 0), so the column is dropped. One that agrees (a recording
    of the robot) is dropped with the usual note alone; one that disagrees (columns paired
    wrongly) gets a note with how far off it is, where, and in metres for a prismatic joint."""
    from secact.plugins.sources.motion import load_motion, robot_motion_kwargs
    m = load_robot(DUAL_URDF, derive=True)
    tmp = Path(__import__("tempfile").mkdtemp())
    clip = tmp / "grip.csv"
    head = "time,right_gripper_finger1_joint,right_gripper_finger2_joint\n"
    for rows, off in (("0,0.01,0.01\n1,0.02,0.02\n2,0.01,0.01\n", None),
                      ("0,0.01,0.01\n1,0.03,0.0\n2,0.01,0.01\n", "0.03 m")):
        clip.write_text(head + rows)
        notes: list = []
        load_motion(clip, 100.0, missing="zero", notes=notes, **robot_motion_kwargs(m))
        assert any("ignored right_gripper_finger2_joint: a mimic joint" in n for n in notes)
        said = [n for n in notes if "off its mimic relation" in n]
        if off is None:
            assert not said, said
        else:
            assert len(said) == 1 and said[0].startswith(
                f"right_gripper_finger2_joint's column is up to {off} off its mimic relation "
                f"(right_gripper_finger2_joint = 1 x right_gripper_finger1_joint + 0; at t = 1 s)")


def test_a_package_url_found_only_through_the_environment_is_told_apart(tmp_path,
                                                                         monkeypatch):
    """Graphs over a robot file whose ``urdf: package://...`` resolves only through
    ROS_PACKAGE_PATH need that variable wherever they run (design says so in their headers); a
    package checked out beside the robot file needs nothing."""
    from secact.model.rospath import environment_needed
    pkg = tmp_path / "ws" / "src" / "arm_description" / "urdf"
    pkg.mkdir(parents=True)
    (pkg / "arm.urdf").write_text(DUAL_URDF.read_text())
    lab = tmp_path / "lab"
    lab.mkdir()
    ref = "package://arm_description/urdf/arm.urdf"
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(tmp_path / "ws" / "src"))
    assert environment_needed(ref, str(lab)) == "ROS_PACKAGE_PATH"
    import os
    assert os.environ["ROS_PACKAGE_PATH"] == str(tmp_path / "ws" / "src")   # left as it was
    assert environment_needed(ref, str(tmp_path / "ws" / "src")) is None    # beside the file
    assert environment_needed("arm.urdf", str(lab)) is None
    monkeypatch.delenv("ROS_PACKAGE_PATH")
    assert environment_needed(ref, str(lab)) is None        # not found at all: loading says so


@pytest.mark.parametrize("text, expected", [
    ("joints: {'left_elbw': {hardware: {kp: 1}}}", "joints: 'left_elbw': not a movable joint of the URDF; did you mean 'left_elbow'"),
    ("joints: {'*_ebow': {hardware: {kp: 1}}}", "pattern '*_ebow' matches no joint"),
    ("joints: {left_gripper_finger2_joint: {hardware: {kp: 1}}}", "a mimic joint follows its master"),
    ("rename: {head_pam: neck}", "rename: no joint 'head_pam' in the URDF; did you mean 'head_pan'"),
    ("fixed: {left_elbow: 1.0}", "fixed: 'left_elbow' at 1 is outside its limits [-2.4, 0.1]"),
    ("fixed: [left_gripper_finger2_joint]", "is a mimic of 'left_gripper_finger1_joint'"),
    ("derive: {bandwith_hz: 5}", "derive: unknown key 'bandwith_hz'"),
    ("joints: {left_gripper_finger1_joint: {limits: {upper: '3 deg'}}}",
     "limits.upper: '3 deg' is an angle, but left_gripper_finger1_joint is a prismatic joint"),
    ("joints: {head_pan: {hardware: {kp: 1}}}\nrename: {head_pan: neck}",
     "joints: 'head_pan': renamed 'neck' by rename: (configure it by that name)"),
    ("joints: {head_pan: {hardware: {kp: 1}}}\nfixed: [head_pan]",
     "joints: 'head_pan': held fixed by fixed:"),
    ("joints: {left_elbow: {hardware: {kp: 1, armature: 0.1, rotor_inertia: 0.1}}}", "give one of armature"),
])
def test_hardware_file_errors_name_file_line_and_key(tmp_path, text, expected):
    p = _robot(tmp_path, f"urdf: {DUAL_URDF}\n{text}\n")
    with pytest.raises(RobotModelError) as e:
        load_robot(p)
    msg = str(e.value)
    assert msg.startswith(f"{p}:2: ") and expected in msg, msg


def test_package_urls_resolve_like_ros(tmp_path, monkeypatch):
    share = tmp_path / "install" / "share" / "my_robot_description" / "urdf"
    share.mkdir(parents=True)
    (share / "arm.urdf").write_text(DUAL_URDF.read_text())
    text = "urdf: package://my_robot_description/urdf/arm.urdf\n"
    lab = tmp_path / "lab"
    lab.mkdir()
    p = _robot(lab, text)
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    with pytest.raises(RobotModelError, match=r"r.yaml:1: urdf: package://my_robot_description/"
                                              r"urdf/arm.urdf: package not found"):
        load_robot(p)
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(tmp_path / "install"))        # ROS 2
    assert load_robot(p).dof == 17
    monkeypatch.delenv("AMENT_PREFIX_PATH")
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(tmp_path / "install"))          # ROS 1, nested
    assert load_robot(p).dof == 17
    monkeypatch.delenv("ROS_PACKAGE_PATH")
    # a robot file inside a checkout beside the package: found by walking up
    beside = tmp_path / "install" / "share" / "lab_files"
    beside.mkdir()
    assert load_robot(_robot(beside, text)).dof == 17


def test_joint_lists_checked_at_validation(tmp_path):
    src = {"type": "keyframes", "params": {"path": str(ROBOTS / "dual_arm_wave.yaml"),
                                           "missing": "zero", "rest": {"left_elbw": -0.1}}}
    g = write_graph(tmp_path / "g.yaml", ROBOTS / "dual_arm.yaml", src, {"type": "sil", "params": {
        "passive": ["left_wirst_pitch", "left_*"], "passive_damping": {"lft_*": 0.1},
        "gain_overrides": {"right_elbow": 0.2}, "kp": {"rigth_elbow": 5.0},
        "virtual_objects": [{"links": ["left_tol"], "mass": 1.0}]}})
    r = run_cli("check", str(g))
    assert r.code == 2
    lines = [ln for ln in r.err.splitlines() if "g.yaml:" in ln]
    want = ["nodes.source.params.rest.left_elbw: 'left_elbw' is not a joint of robot 'dual_arm'; "
            "did you mean 'left_elbow'?",
            "nodes.technique.params.passive[0]: 'left_wirst_pitch' is not a joint of robot "
            "'dual_arm'; did you mean 'left_wrist_pitch'?",
            "nodes.technique.params.passive_damping.lft_*: pattern 'lft_*' matches no joint",
            "nodes.technique.params.kp.rigth_elbow: 'rigth_elbow' is not a joint of robot "
            "'dual_arm'; did you mean 'right_elbow'?",
            "nodes.technique.params.virtual_objects[0].links[0]: 'left_tol' is not a link of "
            "robot 'dual_arm'; did you mean 'left_tool'?"]
    for w in want:
        assert any(w in ln for ln in lines), (w, lines)
    assert len(lines) == len(want), lines       # 'left_*' and 'right_elbow' are fine


def test_third_party_schema_annotation():
    """A third party's node type gets the check by annotating its schema."""
    model = load_robot(ROBOTS / "dual_arm.yaml")
    schema = {"type": "object", "properties": {
        "watch": {"type": "array", "items": {"type": "string"}, "x-joints": "items"},
        "offsets": {"type": "object", "x-joints": "keys"},
        "nested": {"type": "array", "items": {"type": "object", "properties": {
            "joint": {"type": "string"}, "pair": {"type": "array", "x-joints": "items"}}}}}}
    params = {"watch": ["left_elbow", "left_elbo"], "offsets": {"head_pan": 1.0},
              "nested": [{"pair": ["right_gripper", "*_wrist_*"]}, {"pair": ["x"]}]}
    errs = dict(name_errors(schema, params, model))
    assert set(errs) == {("watch", 1), ("offsets", "head_pan"), ("nested", 1, "pair", 0)}
    assert "did you mean 'left_elbow'" in errs[("watch", 1)]


def test_robot_data_a_node_needs_is_a_validation_error(tmp_path):
    robot = _robot(tmp_path, f"""
urdf: {ROBOTS / 'plain_arm.urdf'}
derive: false
joints:
  "*": {{hardware: {{kp: 100, kd: 5}}}}
  wrist: {{limits: {{acceleration: 10}}}}
  elbow: {{hardware: {{kp: 0}}}}
""")
    g = write_graph(tmp_path / "g.yaml", robot, {"type": "sine", "params": {"joints": ["shoulder"]}})
    r = run_cli("check", str(g))
    assert r.code == 2
    assert ("nodes.driver.type: node type 'robot_driver' needs an acceleration limit for every "
            "joint; robot 'plain_arm'") in r.err
    assert "has none for base_yaw, shoulder, elbow:" in r.err and "Traceback" not in r.err
    assert ("nodes.emulator.type: node type 'robot_emulator' needs a hardware kp for every "
            "joint; robot 'plain_arm'") in r.err and "has a zero or negative one for elbow (0): give hardware.kp" in r.err


def test_bad_robot_file_is_reported_once_at_defaults_robot(tmp_path):
    robot = _robot(tmp_path, f"urdf: {DUAL_URDF}\nrename: {{nope: x}}\n")
    g = write_graph(tmp_path / "g.yaml", robot, {"type": "sine", "params": {}})
    r = run_cli("check", str(g))
    assert r.code == 2
    assert r.err.count("rename: no joint 'nope'") == 1 and "defaults.robot" in r.err


PLANAR = Path(__file__).resolve().parent / "urdf" / "planar2.urdf"


@pytest.mark.parametrize("inertia, mass, mended, how", [
    # CAD rounding: izz 2.5 % above ixx + iyy
    ('ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.00205"', "2.0",
     np.diag([0.001, 0.001, 0.002]), "triangle inequality missed by 2.4 %"),
    # a point mass whose entries are float noise (one slightly negative)
    ('ixx="1e-30" ixy="2.4e-35" ixz="-3e-33" iyy="1e-31" iyz="0" izz="-2e-30"', "2.0",
     np.zeros((3, 3)), "float noise"),
    # a placeholder tensor on a one-milligram antenna: not physical, and it moves nothing
    ('ixx="2.4e-08" ixy="6.1e-08" ixz="1.2e-08" iyy="2.8e-08" iyz="7.7e-09" izz="3.8e-08"',
     "0.000001", np.zeros((3, 3)), "on a body of 1e-06 kg: a point mass"),
])
def test_urdf_inertia_a_cad_export_rounds_is_mended_once_with_a_warning(tmp_path, caplog,
                                                                         inertia, mass, mended,
                                                                         how):
    """Real URDFs carry exports' rounding: a triangle inequality missed by a few percent, point
    masses at float noise, junk tensors on milligram frames. They load (one warning naming the
    link and its line); a tensor that is wrong on a real body is still refused."""
    text = PLANAR.read_text().replace(
        '<mass value="2.0"/>\n      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" '
        'izz="0.002"/>', f'<mass value="{mass}"/>\n      <inertia {inertia}/>')
    path = tmp_path / "cad.urdf"
    path.write_text(text)
    caplog.set_level("WARNING", logger="secact.model")
    model = load_robot(path, derive=True)
    load_robot(path, derive=True)
    said = [r.getMessage() for r in caplog.records if "inertia mended" in r.getMessage()]
    assert len(said) == 1 and "link2 (" in said[0] and "cad.urdf:" in said[0] and how in said[0]
    assert np.allclose(model.links["link2"].inertia, mended, atol=1e-15)
    assert run_cli("check", str(write_graph(
        tmp_path / "g.yaml", path, {"type": "hold", "params": {}}))).code != 2


def test_urdf_inertia_wrong_on_a_real_body_is_still_refused(tmp_path):
    text = PLANAR.read_text().replace('izz="0.002"', 'izz="0.01"')
    path = tmp_path / "placeholder.urdf"
    path.write_text(text)
    r = run_cli("check", str(write_graph(tmp_path / "g.yaml", path,
                                         {"type": "hold", "params": {}})))
    assert r.code == 2 and "triangle inequality" in r.err and "real inertia" in r.err
    # named at the URDF's line of that link, directly and through a robot file over it
    from secact.model.validate import check_robot_file
    link = re.search(r"link '([^']+)': principal moments", r.err).group(1)
    line = next(i for i, t in enumerate(text.splitlines(), 1) if f'<link name="{link}"' in t)
    assert check_robot_file(path).startswith(f"{path}:{line}: link '{link}': principal")
    robot = _robot(tmp_path, f"urdf: {path}\n")
    assert check_robot_file(robot).startswith(f"{robot}: {path}:{line}: link '{link}'")


@pytest.mark.parametrize("urdf", ["dual_arm.urdf", "humanoid29.urdf", "plain_arm.urdf"])
def test_derived_gains_of_a_bare_urdf_pass_the_check(tmp_path, urdf):
    """A URDF used as it is (no hardware data) gets gains the product's own check admits at its
    reference pose: before the delay's cap on kd, the two humanoids' light distal joints failed
    it (gain margins 2.6-3.6 dB at 1 kHz with a cycle of delay)."""
    g = write_graph(tmp_path / "g.yaml", ROBOTS / urdf, {"type": "hold", "params": {}},
                    duration=0.1)
    r = run_cli("check", str(g))
    assert r.code == 0, r.err[-1500:]
    assert "stability check: PASS" in r.out + r.err


def _elbow_folded(tmp_path) -> Path:
    """The plain arm with an elbow whose range excludes 0 (it bends one way only)."""
    text = (ROBOTS / "plain_arm.urdf").read_text()
    old = '<limit lower="-2.2" upper="2.2" effort="30" velocity="2.5"/>'
    assert old in text
    path = tmp_path / "folded.urdf"
    path.write_text(text.replace(old, '<limit lower="0.5" upper="2.2" effort="30" velocity="2.5"/>'))
    return path


def test_a_hold_keeps_a_joint_whose_zero_is_outside_its_range_inside_it(tmp_path):
    """Holding 0 on a joint whose range excludes it had the driver clamp every tick and the
    check judge the loop at a pose the robot cannot take (a bare Kinova URDF failed it so). The
    unlisted joint is held just inside its range, and the check and the run use that pose."""
    from secact.graph import load_graph
    from secact.host import Host
    from secact.scheduler import Runner
    g = write_graph(tmp_path / "g.yaml", _elbow_folded(tmp_path), {"type": "hold", "params": {}},
                    duration=0.3, npz=tmp_path / "hold.npz")
    registry = Host().registry
    graph = load_graph(g, registry)
    result = Runner(graph, registry, record=str(tmp_path / "g.lcmlog")).run()
    assert result.counters["driver"].get("clamped_position", 0) == 0
    data = np.load(tmp_path / "hold.npz")
    elbow = data["state_q"][:, list(data["state_names"]).index("elbow")]
    assert np.allclose(elbow, 0.6, atol=0.02)   # 0.5 + a tenth of the range, at most 0.1
    r = run_cli("check", str(g))
    assert r.code == 0 and "stability check: PASS" in r.out + r.err


def test_a_hold_pose_beyond_the_range_is_refused_at_its_key(tmp_path):
    g = write_graph(tmp_path / "g.yaml", _elbow_folded(tmp_path),
                    {"type": "hold", "params": {"pose": {"elbow": 90}}}, duration=0.1)
    r = run_cli("check", str(g))
    assert r.code == 2
    assert "pose.elbow" in r.err and "outside its range [0.5, 2.2]" in r.err
    assert "as degrees it fits: 1.571 rad" in r.err


def _placeholder_inertia(tmp_path) -> Path:
    """planar2 with a tensor 50 % past the triangle inequality on a 2 kg link."""
    text = PLANAR.read_text().replace('izz="0.002"', 'izz="0.008"', 1)
    path = tmp_path / "placeholder.urdf"
    path.write_text(text)
    return path


def test_balance_inertia_is_the_robot_files_way_past_a_placeholder_tensor(tmp_path):
    """A tensor far past the triangle inequality is refused with the way out named; a robot
    file's ``balance_inertia: true`` takes it (moments set to their mean, as MuJoCo's
    balanceinertia), and nothing else about the link changes."""
    urdf = _placeholder_inertia(tmp_path)
    r = run_cli("check", str(write_graph(tmp_path / "g.yaml", urdf, {"type": "hold", "params": {}})))
    assert r.code == 2 and "balance_inertia: true" in r.err
    robot = _robot(tmp_path, f"urdf: {urdf}\nbalance_inertia: true\n")
    r = run_cli("check", str(write_graph(tmp_path / "g2.yaml", robot, {"type": "hold", "params": {}})))
    assert r.code == 0, r.err[-800:]
    m = load_robot(robot)
    bare = load_robot(PLANAR)
    changed = [n for n in m.links if not np.allclose(m.links[n].inertia, bare.links[n].inertia)]
    assert len(changed) == 1
    assert np.allclose(m.links[changed[0]].inertia, np.eye(3) * (0.002 + 0.002 + 0.008) / 3)
    assert m.links[changed[0]].mass == bare.links[changed[0]].mass
    bad = _robot(tmp_path, f"urdf: {urdf}\nbalance_inertia: yes please\n", name="bad.yaml")
    with pytest.raises(RobotModelError, match="bad.yaml:2.*balance_inertia: expected true or false"):
        load_robot(bad)


def test_a_urdf_range_of_zero_to_zero_is_refused_with_the_fix_a_robot_file_makes(tmp_path):
    text = PLANAR.read_text()
    import re
    first = re.search(r'lower="[^"]*" upper="[^"]*"', text).group(0)
    path = tmp_path / "unwritten.urdf"
    path.write_text(text.replace(first, 'lower="0" upper="0"', 1))
    r = run_cli("check", str(write_graph(tmp_path / "g.yaml", path, {"type": "hold", "params": {}})))
    assert r.code == 2 and "usually means the range was not written" in r.err
    name = re.search(r"joint '([^']+)': lower limit 0 must be below", r.err).group(1)
    robot = _robot(tmp_path, f"urdf: {path}\njoints: {{{name}: {{limits: {{lower: -2, upper: 2}}}}}}\n")
    r = run_cli("check", str(write_graph(tmp_path / "g2.yaml", robot, {"type": "hold", "params": {}})))
    assert r.code == 0, r.err[-800:]


def test_a_sine_beyond_a_joints_range_is_refused_at_load_naming_the_joints_that_fit(tmp_path):
    """A sine of 0.8 rad about 0 on a joint whose range starts at 0.5 had the driver refuse
    every command past its reject margin and hold the robot (exit 1 after the run); it is
    refused when the graph loads, naming the joint, its range and the joints it would fit."""
    g = write_graph(tmp_path / "g.yaml", _elbow_folded(tmp_path),
                    {"type": "sine", "params": {"amplitude": 0.8}}, duration=0.2)
    r = run_cli("check", str(g))
    assert r.code == 2 and "nodes.source.params.amplitude" in r.err
    assert "elbow [0.5, 2.2]" in r.err and "base_yaw" in r.err.split("fit:")[1]
    ok = write_graph(tmp_path / "g2.yaml", _elbow_folded(tmp_path),
                     {"type": "sine", "params": {"amplitude": 0.8, "joints": ["base_yaw", "wrist"]}},
                     duration=0.2)
    assert run_cli("check", str(ok)).code == 0


MASSLESS_TIP = """<robot name="tip">
  <link name="base"/>
  <link name="l1"><inertial><mass value="1.0"/><origin xyz="0 0 0.2"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.001"/></inertial></link>
  <link name="l2"><visual><geometry><box size="0.1 0.1 0.3"/></geometry></visual></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="50" velocity="3"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0 0 0.4"/>
    <axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="20" velocity="3"/></joint>
</robot>
"""


def test_a_joint_that_moves_only_massless_links_is_refused_with_the_fix(tmp_path):
    """A finger link without <inertial> (Romeo's, a Bravo 7's) made a joint of no inertia:
    the derived gains were for nothing and the check failed with 'spectral radius 10'. It is
    refused when the robot loads, naming the joint and the link, and ``fixed:`` takes it."""
    urdf = tmp_path / "tip.urdf"
    urdf.write_text(MASSLESS_TIP)
    r = run_cli("check", str(write_graph(tmp_path / "g.yaml", urdf, {"type": "hold", "params": {}})))
    assert r.code == 2
    assert "joint 'j2' moves only massless links (l2:" in r.err and "fixed: [j2]" in r.err
    assert "j1" not in r.err.split("moves only massless")[0].split("defaults.robot")[-1]
    robot = _robot(tmp_path, f"urdf: {urdf}\nfixed: [j2]\n")
    r = run_cli("check", str(write_graph(tmp_path / "g2.yaml", robot, {"type": "hold", "params": {}})))
    assert r.code == 0, r.err[-800:]


def test_a_gram_scale_tensor_on_a_massless_foot_frame_is_dropped_a_larger_one_refused(tmp_path,
                                                                                   caplog):
    """A foot point written as a link on a fixed joint, with a tensor and no mass (Bolt's
    FL_FOOT: principal moments up to 8.4e-7) loads with the tensor dropped; 1e-3 kg m^2 on 0 kg
    is a forgotten mass and stays refused."""
    foot = ('<link name="foot"><inertial><mass value="0"/><inertia ixx="{i}" ixy="0" ixz="0" '
            'iyy="{i}" iyz="0" izz="{i}"/></inertial></link>\n  <joint name="to_foot" '
            'type="fixed"><parent link="link2"/><child link="foot"/><origin xyz="0 0 -1"/>'
            '</joint>\n</robot>')
    caplog.set_level("WARNING", logger="secact.model")
    for i, ok in (("8.4e-07", True), ("0.001", False)):
        path = tmp_path / f"foot_{ok}.urdf"
        path.write_text(PLANAR.read_text().replace("</robot>", foot.format(i=i)))
        r = run_cli("check", str(write_graph(tmp_path / f"g_{ok}.yaml", path,
                                             {"type": "hold", "params": {}})))
        if ok:
            assert r.code == 0, r.err[-800:]
            assert any("foot (" in m.getMessage() and "on a body of 0 kg: dropped" in m.getMessage()
                       for m in caplog.records)
        else:
            assert r.code == 2 and "mass 0 kg with a non-zero inertia" in r.err
            assert "forgotten <mass>" in r.err


def test_deriving_a_bare_urdf_computes_each_pose_once(monkeypatch):
    """A mass matrix takes every body's Jacobian at one pose: the forward kinematics run once
    per pose the rule looks at (the reference and two per joint), not once per body (a
    100-joint chain took 95 s to load)."""
    from secact.model import derive, load_urdf
    from secact.model.kinematics import Kinematics
    model = load_urdf(str(Path(__file__).parent / "robots" / "humanoid29.urdf"))
    calls = []
    real = Kinematics.poses
    monkeypatch.setattr(Kinematics, "poses", lambda self, q: calls.append(1) or real(self, q))
    derive.derive_hardware(model)
    assert len(calls) <= 1 + len(derive.span_poses(model)) + 2, len(calls)
