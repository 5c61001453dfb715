"""secact check / run / tune with the stability check of the loops a graph's nodes declare."""
from __future__ import annotations

import json
import sys
from pathlib import Path

import yaml

from conftest import CONFIGS, run_cli

TENNIS_FF = str(CONFIGS / "tennis_ff.yaml")
# torso pitch far below what holds the upper body (the designed graph lists every joint's kp)
TOO_LOW = ["--set", "nodes.technique.params.kp.torso_pitch=20"]


def test_check_prints_a_table_per_loop_and_joint_and_passes():
    res = run_cli("check", TENNIS_FF)
    assert res.code == 0, res.out + res.err
    assert "loop 'technique.sim'" in res.out and "loop 'driver.hardware'" in res.out
    assert "torso_pitch" in res.out and "stability check: PASS" in res.out


def test_run_refuses_a_graph_whose_torso_cannot_hold_naming_joint_and_pose(tmp_path):
    res = run_cli("run", TENNIS_FF, *TOO_LOW, "--no-record", "--duration", "0.05")
    assert res.code == 3
    assert "stability check: FAIL" in res.err and "torso_pitch" in res.err
    assert "at pose" in res.err and "--skip-checks" in res.err


def test_skip_checks_runs_anyway_and_logs_it(tmp_path):
    res = run_cli("run", TENNIS_FF, *TOO_LOW, "--no-record", "--duration", "0.05",
                  "--skip-checks", "--no-progress",
                  "--set", f"nodes.log.params.path={tmp_path}/x.npz")
    assert res.code == 0, res.err
    assert "running anyway because of --skip-checks" in res.err


def test_tune_prints_gains_that_paste_in_and_pass(tmp_path):
    res = run_cli("tune", TENNIS_FF, *TOO_LOW)
    assert res.code == 0, res.err
    assert "paste under nodes.technique.params" in res.out and "torso_pitch:" in res.out
    assert "PASS" in res.err
    snippet = yaml.safe_load(res.out)
    # the primary joints' gains are kept (not printed): the printed entries update the maps
    graph = yaml.safe_load(open(TENNIS_FF).read())["nodes"]["technique"]["params"]
    sets = [f"nodes.technique.params.{key}={json.dumps({**graph[key], **snippet[key]})}"
            for key in ("kp", "kd")]
    args = [a for s in sets for a in ("--set", s)]
    check = run_cli("check", TENNIS_FF, *TOO_LOW, *args)
    assert check.code == 0, check.out[-2000:]
    assert "stability check: PASS" in check.out


def test_disabled_stability_check_is_skipped_and_said_as_loudly_as_skip_checks(tmp_path):
    """`checks: {stability: {enabled: false}}` ran a graph the check refuses with not one line
    about it (--skip-checks is announced); `check` said "no loops (or disabled)"."""
    res = run_cli("check", TENNIS_FF, *TOO_LOW, "--set", "checks.stability.enabled=false")
    assert res.code == 0, res.err
    assert "note: stability check DISABLED by the graph" in res.out
    assert "no feedback loops declared" not in res.out
    res = run_cli("run", TENNIS_FF, *TOO_LOW, "--set", "checks.stability.enabled=false",
                  "--no-record", "--duration", "0.02", "--set",
                  f"nodes.log.params.path={tmp_path}/x.npz", "--summary-json",
                  str(tmp_path / "s.json"))
    assert "secact: stability check DISABLED by the graph" in res.err, res.err
    notes = json.loads((tmp_path / "s.json").read_text())["check_notes"]
    assert len(notes) == 1 and "DISABLED" in notes[0], notes


def test_a_technique_that_declares_no_loop_is_said_unchecked(tmp_path):
    """A technique node owning a simulation but declaring no loop passed the check (only the
    driver's loop was judged) and diverged at tick 115."""
    import types

    from secact import hookimpl
    from secact.host import Host
    from secact.msgs import joint_command_t, motion_sample_t
    from secact.node import Node
    from secact.precheck import stability_check
    from secact.records import NodeType, PortSpec
    from secact.graph import load_graph

    class Raw(Node):
        """A technique without loops."""

        def tick(self, k, inputs):
            return None

    mod = types.ModuleType("raw_technique")

    @hookimpl
    def secact_node_types():
        return [NodeType("raw_technique", Raw, "technique", {"type": "object"},
                         inputs={"motion": PortSpec(motion_sample_t)},
                         outputs={"command": PortSpec(joint_command_t)})]
    mod.secact_node_types = secact_node_types
    reg = Host(extra_plugins=[("raw_technique", mod)]).registry
    graph = load_graph(TENNIS_FF, reg, ["nodes.technique.type=raw_technique",
                                        "nodes.technique.params={}",
                                        "nodes.technique.outputs={command: TECH_COMMAND}"])
    check = stability_check(graph, reg)
    assert check.ok and check.notes == [
        "node 'technique' is a technique but declares no feedback loop (control_loops()): the "
        "check cannot judge its simulation's stability"], check.notes
    assert stability_check(load_graph(TENNIS_FF, reg), reg).notes == []


def test_hardware_loop_is_checked_along_the_source_motion_without_a_technique():
    res = run_cli("check", str(CONFIGS / "tennis_baseline.yaml"))
    assert res.code == 0
    line = next(ln for ln in res.out.splitlines() if ln.startswith("loop 'driver.hardware'"))
    assert "50 poses" in line


def test_a_refused_hardware_loop_points_to_the_robot_file_not_tune(tmp_path):
    """`secact tune` searches a technique's simulated gains; when the loop that fails is the
    robot's own (its hardware gains), the refusal says to fix the robot file instead."""
    here = Path(__file__).resolve().parent
    sys.path.insert(0, str(here / "robots"))
    from graphs import write_graph
    robot = tmp_path / "arm7.yaml"
    robot.write_text(f"name: arm7_weak\nurdf: {here / 'urdf' / 'arm7.urdf'}\n"
                     "joints:\n  a2: {hardware: {kp: 5500, kd: 1500}}\n")   # past the delay
    g = write_graph(tmp_path / "g.yaml", robot, {"type": "hold", "params": {}}, duration=0.1)
    r = run_cli("run", str(g), "--no-record")
    assert r.code == 3 and "driver.hardware" in r.err, r.err
    assert "hardware.kp / hardware.kd) in the robot file" in r.err and "secact tune" not in r.err
