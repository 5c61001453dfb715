"""Malformed graphs: each gives one line naming file, line and key path, exit code 2, and no
traceback."""
from __future__ import annotations

from pathlib import Path

import pytest

from conftest import run_cli, run_cli_process

BAD = Path(__file__).parent / "graphs" / "bad"
CONFIGS = Path(__file__).resolve().parents[1] / "configs"

# file -> (line, key path or None, words the message must contain)
EXPECTED = {
    "bad_bus_url.yaml": (2, "bus", "unsupported LCM URL"),
    "bad_clock_mode.yaml": (2, "clock.mode", "'fast' is not one of"),
    "bad_delay.yaml": (9, "nodes.filter.inputs.motion.delay", "minimum of 0"),
    "bad_stability_threshold.yaml": (4, "checks.stability.min_phase_margn_deg",
                                     "did you mean 'min_phase_margin_deg'"),
    "bad_node_name.yaml": (3, "nodes.my source", "is not a node name"),
    "channel_never_written.yaml": (9, "nodes.filter.inputs.motion", "did you mean 'PRIMARY'"),
    "cycle_without_delay.yaml": (5, "nodes.f1.inputs.motion", "cycle with no delay"),
    "duplicate_key.yaml": (6, "nodes.source", "duplicate key 'source'"),
    "hold_pose_unknown_joint.yaml": (7, "nodes.source.params.pose.c", "not in 'joints'"),
    "invalid_yaml.yaml": (6, None, "invalid YAML"),
    "missing_duration.yaml": (1, None, "missing required key 'duration'"),
    "missing_robot_file.yaml": (3, "defaults.robot", "robot file not found"),
    "nan_param.yaml": (7, "nodes.source.params.amplitude", "NaN is not a valid value"),
    "negative_duration.yaml": (1, "duration", "minimum of 0"),
    "param_wrong_type.yaml": (7, "nodes.source.params.frequency_hz", "not of type 'number'"),
    "two_writers.yaml": (10, "nodes.b.outputs.motion", "already written by node 'a'"),
    "type_mismatch.yaml": (10, "nodes.sink.inputs.state", "type mismatch"),
    "unbound_required_input.yaml": (3, "nodes.filter.inputs", "must be bound"),
    "unknown_input_port.yaml": (9, "nodes.filter.inputs.motoin", "did you mean 'motion'"),
    "unknown_node_type.yaml": (4, "nodes.source.type", "did you mean 'sine'"),
    "unknown_output_port.yaml": (6, "nodes.source.outputs.sample", "no output port"),
    "unknown_param.yaml": (5, "nodes.source.params.amplitud", "did you mean 'amplitude'"),
    "unknown_simulator.yaml": (3, "defaults.simulator", "unknown simulator backend 'exudin'"),
    "unknown_top_key.yaml": (2, "clok", "did you mean 'clock'"),
    # inside an input's {channel, delay} (a oneOf branch): worded as at any other level
    "input_key_typo.yaml": (9, "nodes.filter.inputs.motion.dealy", "did you mean 'delay'"),
    "input_without_channel.yaml": (9, "nodes.filter.inputs.motion",
                                   "missing required key 'channel'"),
}


def test_there_are_at_least_15_distinct_bad_graphs():
    files = sorted(p.name for p in BAD.glob("*.yaml"))
    assert len(files) >= 15
    assert set(files) == set(EXPECTED), "every bad graph needs an expectation"


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_bad_graph_gives_one_located_line(name):
    line, key, words = EXPECTED[name]
    path = BAD / name
    res = run_cli("check", str(path))
    assert res.code == 2, res.out + res.err
    lines = res.err.strip().splitlines()
    assert len(lines) == 1, res.err
    msg = lines[0]
    prefix = f"{path}:{line}:"
    assert msg.startswith(prefix), msg
    if key is not None:
        assert msg.startswith(f"{prefix} {key}:"), msg
    assert words in msg
    assert "Traceback" not in res.err


def test_bad_graph_in_a_new_process_has_no_traceback():
    proc = run_cli_process("run", str(BAD / "unknown_param.yaml"))
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert proc.stderr.strip().count("\n") == 0


def test_set_override_is_validated_like_the_file(tmp_path):
    graph = Path(__file__).parent.parent / "configs" / "demo_pipeline.yaml"
    res = run_cli("check", str(graph), "--set", "nodes.filter.params.cutoff_hz=-3")
    assert res.code == 2
    assert "nodes.filter.params.cutoff_hz" in res.err and "minimum" in res.err
    res = run_cli("check", str(graph), "--set", "nodes.filter.params.cutof_hz=3")
    assert res.code == 2 and "did you mean 'cutoff_hz'" in res.err
    res = run_cli("check", str(graph), "--set", "nodes.filter.params.cutoff_hz=7")
    assert res.code == 0, res.err
    # a misspelt node name is not a new node missing its type
    res = run_cli("check", str(graph), "--set", "nodes.filtr.params.cutoff_hz=7")
    assert res.code == 2 and "no node 'filtr' in the graph; did you mean 'filter'?" in res.err
    assert "missing required key" not in res.err


def test_malformed_set_expression():
    graph = Path(__file__).parent.parent / "configs" / "demo_pipeline.yaml"
    res = run_cli("check", str(graph), "--set", "no equals sign")
    assert res.code == 2 and "KEY.PATH=VALUE" in res.err


def test_missing_graph_file(tmp_path):
    res = run_cli("check", str(tmp_path / "nope.yaml"))
    assert res.code == 2 and "nope.yaml" in res.err and "file not found" in res.err


def test_only_names_unknown_node():
    graph = Path(__file__).parent.parent / "configs" / "demo_pipeline.yaml"
    res = run_cli("run", str(graph), "--only", "filtr", "--no-record")
    assert res.code == 2 and "did you mean 'filter'" in res.err


def test_a_very_deeply_nested_file_is_refused_not_a_crash(tmp_path):
    """Nesting far beyond the limit (300 000 flow levels, inside the size limit) is a
    ConfigError naming the file, in a process that survives: the loader composes with PyYAML's
    composer (libyaml's recurses on the C stack and segfaults at ~100 000 levels)."""
    import subprocess
    import sys
    f = tmp_path / "deep.yaml"
    f.write_text("x: " + "[" * 300_000 + "]" * 300_000 + "\n")
    code = ("from secact.yamlsrc import load_yaml\n"
            "from secact.errors import ConfigError\n"
            f"try:\n    load_yaml({str(f)!r})\n"
            "except ConfigError as exc:\n    print('REFUSED', exc)\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, (res.returncode, res.stderr[-2000:])
    assert "REFUSED" in res.stdout and "deep.yaml" in res.stdout
    assert "nesting deeper than" in res.stdout


def test_a_feedforward_read_from_a_channel_needs_its_input_bound():
    """F&F with feedforward: channel and no torque input would run every tick without its
    feedforward (exit 0): refused when the graph loads, at the node's inputs, saying what to
    bind; the node type's wiring check gets the params."""
    r = run_cli("check", str(CONFIGS / "tennis_ff.yaml"), "--set",
                "nodes.technique.params.feedforward=channel")
    assert r.code == 2, r.out + r.err
    assert "nodes.technique.inputs: feedforward: channel takes its torques from the 'torque' " \
           "input, which is not bound" in r.err


def test_a_node_that_simulates_the_robot_needs_the_graph_s_simulator():
    """Without defaults.simulator the technique and the emulator failed as they started (exit 1,
    after the stability check): refused when the graph loads, naming the backends there are."""
    r = run_cli("check", str(CONFIGS / "tennis_ff.yaml"), "--set", "defaults.simulator=")
    assert r.code == 2, r.out + r.err
    assert "nodes.technique.type: node type 'ff' simulates the robot: set defaults.simulator " \
           "(installed: exudyn" in r.err
    assert "nodes.emulator.type: node type 'robot_emulator' simulates the robot" in r.err


def test_a_long_chain_of_nodes_is_checked_and_its_cycle_found(tmp_path):
    """A chain of 1000 filters had overflowed Python's recursion limit (a traceback)."""
    import yaml
    n = 2000
    nodes = {"s": {"type": "sine", "params": {"joints": ["a"]}, "outputs": {"motion": "C0"}}}
    for i in range(n):
        nodes[f"f{i}"] = {"type": "lowpass", "inputs": {"motion": f"C{i}"},
                          "outputs": {"motion": f"C{i + 1}"}}
    path = tmp_path / "chain.yaml"
    path.write_text(yaml.safe_dump({"duration": 0.01, "nodes": nodes}))
    res = run_cli("check", str(path))
    assert res.code == 0 and f"{n + 1} nodes" in res.out, res.err[-500:]
    # the last filter feeds the first: a cycle through all of them, named at its closing input
    nodes["s"] = {"type": "sine", "params": {"joints": ["a"]}, "outputs": {"motion": "UNUSED"}}
    nodes["f0"]["inputs"] = {"motion": f"C{n}"}
    path.write_text(yaml.safe_dump({"duration": 0.01, "nodes": nodes}))
    res = run_cli("check", str(path))
    assert res.code == 2 and "cycle with no delay: f0 -> f1 -> f2" in res.err, res.err[-500:]


@pytest.mark.parametrize("expr, words", [
    ("duration=nan", "<command line>: duration: 'nan' is not of type 'number' (from --set "
                     "duration=nan)"),
    ("clck.rate_hz=10", "<command line>: clck: unknown key 'clck'; did you mean 'clock'? (from "
                        "--set clck.rate_hz=10)"),
    ("nodes.source.params.joints=[1,2", "<command line>: --set nodes.source.params.joints=[1,2: "
                                        "the value is not YAML"),
    ("nodes..type=x", "<command line>: bad override 'nodes..type=x': an empty key between two "
                      "dots"),
])
def test_a_set_override_s_error_points_at_the_command_line(expr, words):
    """`--set duration=nan` was reported at the graph's line 2, which said 1.0; an unclosed
    list became the string '[1,2' and 'not an array'."""
    res = run_cli("check", str(CONFIGS / "demo_pipeline.yaml"), "--set", expr)
    assert res.code == 2 and res.err.strip() == res.err.strip().splitlines()[0]
    assert res.err.startswith(words), res.err


def test_a_list_item_set_with_a_dot_is_told_its_brackets():
    """`--set ...joints.0=a` said "index 0 to 1" for index 0, which is in range."""
    res = run_cli("check", str(CONFIGS / "demo_pipeline.yaml"), "--set",
                  "nodes.source.params.joints.0=q")
    assert res.code == 2 and "'nodes.source.params.joints' is a list: its item 0 is written " \
        "nodes.source.params.joints[0]=..." in res.err, res.err


def test_a_merge_key_override_is_not_a_duplicate(tmp_path):
    """`<<: *defaults` then `amplitude: 0.2` is what a merge key is for; it was refused as a
    duplicate of the anchor's key. A real duplicate still is one."""
    path = tmp_path / "merge.yaml"
    path.write_text("duration: 0.01\nnodes:\n  a:\n    type: sine\n"
                    "    params: &p {joints: [j], amplitude: 0.5}\n    outputs: {motion: A}\n"
                    "  b:\n    type: sine\n    params:\n      <<: *p\n      amplitude: 0.2\n"
                    "    outputs: {motion: B}\n")
    assert run_cli("check", str(path)).code == 0
    from secact.yamlsrc import load_yaml
    data, _ = load_yaml(path)
    assert data["nodes"]["b"]["params"] == {"joints": ["j"], "amplitude": 0.2}
    path.write_text(path.read_text().replace("      amplitude: 0.2\n",
                                             "      amplitude: 0.2\n      amplitude: 0.3\n"))
    res = run_cli("check", str(path))
    assert res.code == 2 and "duplicate key 'amplitude' (first written on line 11)" in res.err


def test_a_joint_listed_twice_is_refused_where_it_is_listed():
    """A source's `joints: [torso_yaw, torso_yaw]` was accepted, and the driver refused every
    command it sent, at run time."""
    res = run_cli("check", str(CONFIGS / "tennis_ff.yaml"), "--set",
                  "nodes.technique.params.primary_joints=[right_shoulder_x, right_elbow_x, "
                  "right_shoulder_x]")
    assert res.code == 2, res.err
    assert "nodes.technique.params.primary_joints[2]: joint 'right_shoulder_x' listed twice " \
           "(at [0] and [2])" in res.err, res.err


@pytest.mark.parametrize("text, words", [
    ("duration: 1\nnodes:\n\tsrc: {type: sine}\n", ":3: invalid YAML: a tab (YAML indents "
                                                   "and separates with spaces only"),
    ("duration: 1\nnodes: {}\n---\nduration: 2\n", ":3: invalid YAML: a second document"),
])
def test_yaml_syntax_errors_are_said_in_words_a_user_acts_on(tmp_path, text, words):
    """PyYAML's "found character that cannot start any token" for a tab, and "but found
    another document" for a second document."""
    path = tmp_path / "g.yaml"
    path.write_text(text)
    res = run_cli("check", str(path))
    assert res.code == 2 and words in res.err, res.err


def test_a_misspelt_robot_file_gets_a_did_you_mean_and_a_folder_is_called_one(tmp_path):
    """'robots/simn.yaml' had no suggestion; the robots folder itself was "not found"."""
    robots = CONFIGS / "robots"
    for robot, words in ((robots / "simn.yaml", "robot file not found: "
                          f"{robots / 'simn.yaml'}; did you mean 'simon.yaml'?"),
                         (robots, f"a folder, not a robot file: {robots}; in it: simon.yaml")):
        res = run_cli("check", str(CONFIGS / "tennis_ff.yaml"), "--set",
                      f"defaults.robot={robot}")
        assert res.code == 2 and words in res.err, res.err


def test_type_errors_spell_values_as_yaml_does_and_come_in_file_order(tmp_path):
    """`amplitude: null` was reported as "None is not of type 'number'", and errors came in
    key order, not the file's."""
    path = tmp_path / "g.yaml"
    path.write_text("duration: 1\nnodes:\n  z:\n    type: sine\n    params: {joints: [a], "
                    "amplitude: null}\n    outputs: {motion: P}\n  a:\n    type: sine\n"
                    "    params: {joints: [b], frequency_hz: true}\n    outputs: {motion: Q}\n")
    res = run_cli("check", str(path))
    lines = res.err.strip().splitlines()
    assert res.code == 2 and len(lines) == 2, res.err
    assert lines[0].endswith(":5: nodes.z.params.amplitude: null is not of type 'number'")
    assert lines[1].endswith(":9: nodes.a.params.frequency_hz: true is not of type 'number'")


def test_an_empty_record_path_is_refused(tmp_path):
    """`--record ""` had silently recorded nothing."""
    res = run_cli_process("run", str(CONFIGS / "demo_pipeline.yaml"), "--record", "")
    assert res.returncode == 2 and "an empty path (--no-record records nothing)" in res.stderr


def test_a_yes_no_word_is_told_to_be_quoted_and_a_long_value_is_said_by_its_size(tmp_path):
    """`missing: no` read as false gave "false is not one of ['error', 'zero']" with no word
    why; `nodes:` written as a list printed the whole parsed list (1.9 kB) in its one line."""
    path = tmp_path / "g.yaml"
    path.write_text("duration: 1\nnodes:\n  s:\n    type: trajectory_file\n"
                    "    params: {path: m.csv, missing: no}\n    outputs: {motion: P}\n")
    res = run_cli("check", str(path))
    assert res.code == 2 and res.err.strip().endswith(
        ":5: nodes.s.params.missing: false is not one of ['error', 'zero'] (unquoted, YAML reads "
        "yes/no/on/off/true/false as a yes/no value, not a word: quote it)"), res.err
    nodes = "".join(f"  - s{i}: {{type: sine, params: {{joints: [a{i}, b{i}, c{i}]}}, "
                    f"outputs: {{motion: P{i}}}}}\n" for i in range(8))
    path.write_text("duration: 1\nnodes:\n" + nodes)
    res = run_cli("check", str(path))
    line = res.err.strip().splitlines()[0]
    assert res.code == 2 and len(line) < 250, line
    assert line.endswith("nodes: a list of 8 item(s) is not of type 'object' (a mapping is "
                         "written 'key: value' per line, without '- ')"), line


def test_a_channel_misspelt_where_it_is_written_is_said_so_not_spread_to_its_readers(tmp_path):
    """The writer's channel misspelt: each reader was told "no node writes it; did you mean
    <the typo>?", which, applied, spreads the typo. The unread written channel is named with
    its line."""
    path = tmp_path / "g.yaml"
    path.write_text("duration: 1\nnodes:\n  s:\n    type: sine\n    params: {joints: [a]}\n"
                    "    outputs:\n      motion: PRIMRY\n  k:\n    type: npz_sink\n"
                    f"    params: {{path: {tmp_path}/o.npz}}\n    inputs: {{motion: PRIMARY}}\n")
    res = run_cli("check", str(path))
    assert res.code == 2 and res.err.strip().endswith(
        ":11: nodes.k.inputs.motion: channel 'PRIMARY' is read but no node writes it; did you "
        "mean 'PRIMRY'? (node 's' writes it at line 7 and no node reads it: if that name is the "
        "misspelt one, mend it there)"), res.err
