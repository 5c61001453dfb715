"""`secact design` on a lab's first robot: what it refuses before any work (outputs onto its
inputs, option values, a robot its graphs cannot run), joint names that are not patterns, and
prismatic joints judged in metres."""
from __future__ import annotations

import pytest

from conftest import run_cli

RAIL = """name: rail
links:
  base: {}
  carriage: {mass: 5.0, com: [0, 0, 0.05], inertia: [0.02, 0.02, 0.02]}
  arm: {mass: 1.0, com: [0, 0, -0.2], inertia: [0.015, 0.015, 0.001]}
defaults:
  hardware: {kp: 2000, kd: 60, rotor_inertia: 0.01}
  limits: {velocity: 2.0, acceleration: 20, effort: 200}
joints:
  rail_x:
    type: prismatic
    parent: base
    child: carriage
    origin: {xyz: [0, 0, 1.0]}
    axis: [1, 0, 0]
    limits: {lower: -0.5, upper: 0.5}
  "arm[1]":
    type: revolute
    parent: carriage
    child: arm
    axis: [0, 1, 0]
    limits: {lower: "-90 deg", upper: "90 deg"}
"""
#: The rail moves 1.5 cm out and back: less than 1 degree read as metres (1.7 cm).
MOTION = "joints: [rail_x, 'arm[1]']\ntimes: [0, 1, 2]\nframes: [[0, 0], [0.015, 0], [0, 0]]\n"


@pytest.fixture
def rail(tmp_path):
    robot, motion = tmp_path / "rail.yaml", tmp_path / "slide.yaml"
    robot.write_text(RAIL)
    motion.write_text(MOTION)
    return robot, motion


def test_a_prismatic_joint_is_primary_when_the_motion_moves_it_a_millimetre(rail, registry):
    """A 1.5 cm rail move had been judged against 1 degree read as metres: the rail was left
    at low gain and wandered 6 cm in the designed graph."""
    from secact.model import load_robot
    from secact.plugins.design.analysis import analyse_motion
    robot, motion = rail
    an = analyse_motion(load_robot(robot), motion, registry.simulator_backend("exudyn").create)
    assert an.select(an.primary) == ["rail_x"]
    assert "1 mm for a prismatic joint" in an.primary_rule
    assert "rail_x 15 mm" in an.lines()[0]


def test_a_joint_name_with_brackets_is_its_own_name(rail):
    """`arm[1]` had been read as the pattern 'arm' + one of '1', matching no joint: design
    wrote it into its kp maps and refused its own graph ("did you mean 'arm[1]'?")."""
    from secact.model import load_robot
    from secact.namematch import select
    from secact.plugins.technique_common.stage import match_joints
    model = load_robot(rail[0])
    assert model.select_joints(["arm[1]"]) == [1]
    assert list(match_joints(model.joint_names, ["arm[1]"], "kp")) == [False, True]
    assert select("arm[1]", ["arm[1]", "arm1"]) == [0]   # the name, not the class
    assert select("arm[12]", ["arm[1]", "arm1"]) == [1]  # a pattern still is one
    assert select("*", ["arm[1]", "arm1"]) == [0, 1]


def test_design_refuses_outputs_onto_its_inputs_before_any_work(rail):
    """A motion file named PREFIX_baseline.yaml had been replaced by the baseline graph, and a
    robot file named PREFIX_ff.yaml by the F&F graph (which then named itself as its robot),
    with exit 0."""
    robot, motion = rail
    d = robot.parent
    clash = d / "r_baseline.yaml"
    clash.write_text(MOTION)
    res = run_cli("design", str(robot), str(clash), "--name", "r", "-o", str(d))
    assert res.code == 2, res.err
    assert "the baseline graph would overwrite the motion file" in res.err
    assert "--name PREFIX (now 'r')" in res.err
    assert clash.read_text() == MOTION
    bot = d / "w_ff.yaml"
    bot.write_text(RAIL)
    res = run_cli("design", str(bot), str(motion), "--name", "w", "--technique", "ff",
                  "-o", str(d))
    assert res.code == 2 and "the ff graph would overwrite the robot file" in res.err, res.err
    assert bot.read_text() == RAIL
    assert not (d / "w_baseline.yaml").exists()


@pytest.mark.parametrize("option, said", [
    (["--bound", "-1"], "--bound -1: the primary joints' RMS tracking error bound"),
    (["--max-raises", "-1"], "--max-raises -1:"),
    (["--zeta", "5"], "--zeta 5: a damping ratio in (0, 1]"),
])
def test_design_refuses_options_no_design_can_meet(rail, option, said):
    robot, motion = rail
    res = run_cli("design", str(robot), str(motion), *option, "-o", str(robot.parent / "o"))
    assert res.code == 2 and res.err.startswith(f"<command line>: {said}"), res.err
    assert not (robot.parent / "o").exists()


def test_design_refuses_a_robot_its_graphs_cannot_run_at_the_robot_file(rail):
    """A robot without velocity limits had been refused at a line of the first candidate
    graph, a hidden file gone by the time it was read, after the whole analysis."""
    robot, motion = rail
    robot.write_text(RAIL.replace("velocity: 2.0, ", ""))
    res = run_cli("design", str(robot), str(motion), "-o", str(robot.parent / "o"))
    assert res.code == 2, res.err
    assert res.err.startswith(f"{robot}: the designed graphs' node type 'robot_driver' needs a "
                              f"velocity limit for every joint"), res.err
    assert ".candidate" not in res.err and "secact design:" not in res.out


def test_a_yaml_boolean_as_a_joint_name_is_refused_at_its_line(rail):
    """A joint keyed `on:` had become the joint "True" in graphs and logs, without a word."""
    robot, motion = rail
    robot.write_text(RAIL.replace('"arm[1]":', "on:"))
    res = run_cli("design", str(robot), str(motion), "-o", str(robot.parent / "o"))
    assert res.code == 2, res.err
    line = RAIL.splitlines().index('  "arm[1]":') + 1
    assert f"{robot}:{line}: joint name: key read as true" in res.err, res.err
    assert 'quote it ("on")' in res.err
