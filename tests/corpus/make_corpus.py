"""The bad-input corpus: malformed graphs, robot files, push files and command lines, each with
the exit code and a fragment of the one-line message ``secact`` must give.

The cases are written here (some files are megabytes, so they are generated, not checked in):
``python tests/corpus/make_corpus.py DIR`` writes them to DIR and ``cases.yaml`` (the list of
cases) next to this file; ``python tests/corpus/make_corpus.py DIR --run`` also runs them.
``tests/test_corpus.py`` runs every case, ``bench/safety_report.py`` prints the tally.
"""
from __future__ import annotations

import contextlib
import io
import os
import signal
import sys
import tempfile
import traceback
from dataclasses import dataclass
from pathlib import Path

import yaml

HERE = Path(__file__).resolve().parent
OUT = HERE / "files"

PIPE = """\
name: corpus_pipe
duration: 0.05
clock: {mode: lockstep, rate_hz: 1000}
nodes:
  source:
    type: sine
    params: {joints: [j1, j2], amplitude: 0.5, frequency_hz: 1.0}
    outputs: {motion: PRIMARY}
  filter:
    type: lowpass
    params: {cutoff_hz: 3.0}
    inputs: {motion: PRIMARY}
    outputs: {motion: FILTERED}
  sink:
    type: npz_sink
    params: {path: /tmp/secact_corpus_never_written.npz}
    inputs: {motion: FILTERED}
"""

HW = """\
name: corpus_hw
duration: 0.05
clock: {mode: lockstep, rate_hz: 1000}
defaults: {robot: ROBOT, simulator: exudyn}
nodes:
  source:
    type: robot_command_script
    params: {}
    outputs: {command: CMD}
  driver:
    type: robot_driver
    params: {}
    inputs: {command: CMD, robot_state: ROBOT_STATE}
    outputs: {robot_command: ROBOT_COMMAND, state: MEASURED}
  emulator:
    type: robot_emulator
    params: {}
    inputs: {command: {channel: ROBOT_COMMAND, delay: 1}}
    outputs: {state: ROBOT_STATE, truth: ROBOT_PUSH_TRUTH}
"""

ROBOT = """\
name: two
links:
  base: {}
  upper: {mass: 1.0, com: [0, 0, -0.2], inertia: [0.01, 0.01, 0.001]}
  lower: {mass: 0.5, com: [0, 0, -0.1], inertia: [0.004, 0.004, 0.0005]}
joints:
  shoulder:
    type: revolute
    parent: base
    child: upper
    axis: [0, 1, 0]
    limits: {lower: -1.0, upper: 1.0, velocity: 2.0, effort: 50.0, acceleration: 20.0}
    hardware: {kp: 500.0, kd: 10.0}
  elbow:
    type: revolute
    parent: upper
    child: lower
    origin: {xyz: [0, 0, -0.4]}
    axis: [0, 1, 0]
    limits: {lower: -1.5, upper: 1.5, velocity: 3.0, effort: 30.0, acceleration: 30.0}
    hardware: {kp: 300.0, kd: 5.0}
"""

URDF = """\
<?xml version="1.0"?>
<robot name="planar2">
  <link name="base"/>
  <link name="link1">
    <inertial><origin xyz="0 0 -1.0"/><mass value="1.0"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>
  <link name="link2">
    <inertial><origin xyz="0 0 -0.5"/><mass value="2.0"/>
      <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/></inertial>
  </link>
  <joint name="j1" type="revolute">
    <parent link="base"/><child link="link1"/><origin xyz="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3.14" upper="3.14" effort="100" velocity="10"/>
  </joint>
  <joint name="j2" type="revolute">
    <parent link="link1"/><child link="link2"/><origin xyz="0 0 -1.0"/><axis xyz="0 1 0"/>
    <limit lower="-3.14" upper="3.14" effort="100" velocity="10"/>
  </joint>
</robot>
"""

CASES: list[dict] = []


def case(name: str, content, fragment: str, code: int = 2, args=(), cmd: str = "check",
         extra: dict | None = None):
    """One corpus case: ``content`` (str or bytes) written to ``files/NAME``; ``extra`` maps
    other file names to their contents (robot files, push files the graph names)."""
    CASES.append({"name": name, "content": content, "fragment": fragment, "code": code,
                  "args": list(args), "cmd": cmd, "extra": extra or {}})


def sub(text: str, old: str, new: str) -> str:
    assert old in text, old
    return text.replace(old, new, 1)


def hw(name, old, new, fragment, robot=ROBOT, **kw):
    """A driver + emulator graph on the two-joint robot with one edit."""
    g = HW.replace("ROBOT", f"{name}.robot.yaml")
    case(name + ".yaml", sub(g, old, new) if old else g, fragment,
         extra={f"{name}.robot.yaml": robot, **kw.pop("extra", {})}, **kw)


def robot(name, old, new, fragment, base=ROBOT, ext="robot.yaml"):
    """A pipeline graph that names a robot file with one edit."""
    text = sub(base, old, new) if old else new
    g = sub(PIPE, "clock: {mode: lockstep, rate_hz: 1000}\n",
            f"clock: {{mode: lockstep, rate_hz: 1000}}\ndefaults: {{robot: {name}.{ext}}}\n")
    case(name + ".yaml", g, fragment, extra={f"{name}.{ext}": text})


def build() -> None:
    """Every case."""
    # ---------------------------------------------------------------- encodings and bytes
    case("enc_utf16le.yaml", PIPE.encode("utf-16"), "UTF-16 text; save it as UTF-8")
    case("enc_utf16be.yaml", b"\xfe\xff" + PIPE.encode("utf-16-be"), "UTF-16 text")
    case("enc_utf16_nobom.yaml", PIPE.encode("utf-16-le"), "UTF-16 (no byte-order mark)")
    case("enc_utf32.yaml", PIPE.encode("utf-32"), "UTF-32 text")
    case("enc_latin1.yaml", PIPE.replace("corpus_pipe", "caf\u00e9").encode("latin-1"),
         "not UTF-8 text (byte 0xe9")
    case("enc_nul.yaml", PIPE.encode() + b"\x00\x00", "contains a NUL byte")
    case("enc_binary.yaml", bytes(range(256)) * 4, "not UTF-8 text")
    case("enc_cp1252.yaml", PIPE.replace("corpus_pipe", "\u201cpipe\u201d").encode("cp1252"),
         "not UTF-8 text")
    # Files that are not graphs at all: read without hanging, never quoted.
    for i, (path, frag) in enumerate([("/dev/zero", "not a regular file"),
                                      ("/etc/passwd", "a graph file must be a mapping"),
                                      ("/etc", "is a directory"),
                                      ("/nonexistent.yaml", "file not found")]):
        CASES.append({"name": path, "content": None, "fragment": frag, "code": 2, "args": [],
                      "cmd": "check", "extra": {}, "id": f"enc_system_{i}"})
    # ---------------------------------------------------------------- YAML structure
    case("yaml_tab.yaml", PIPE.replace("  source:", "\tsource:"), "invalid YAML")
    case("yaml_unclosed.yaml", PIPE.replace("[j1, j2]", "[j1, j2"), "invalid YAML")
    case("yaml_bad_indent.yaml", PIPE.replace("    type: lowpass", "   type: lowpass"),
         "invalid YAML")
    case("yaml_dup_top.yaml", PIPE + "duration: 1.0\n", "duplicate key 'duration'")
    case("yaml_dup_node.yaml", PIPE + "  source:\n    type: sine\n", "duplicate key 'source'")
    case("yaml_dup_param.yaml", PIPE.replace("cutoff_hz: 3.0}", "cutoff_hz: 3.0, cutoff_hz: 4}"),
         "duplicate key 'cutoff_hz'")
    case("yaml_python_object.yaml", PIPE.replace("0.05", "!!python/object/apply:os.system [ls]"),
         "could not determine a constructor")
    case("yaml_python_name.yaml", PIPE.replace("0.05", "!!python/name:os.system"),
         "could not determine a constructor")
    case("yaml_python_module.yaml", PIPE.replace("0.05", "!!python/module:os"),
         "could not determine a constructor")
    case("yaml_custom_tag.yaml", PIPE.replace("0.05", "!secret 1"),
         "could not determine a constructor")
    case("yaml_undefined_alias.yaml", PIPE.replace("0.05", "*nowhere"), "invalid YAML")
    case("yaml_recursive_alias.yaml", PIPE + "x: &a [*a]\n", "recursive alias")
    laughs = "a: &a [x, x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{chr(98 + i)}: &{chr(98 + i)} [" + ", ".join([f"*{chr(97 + i)}"] * 10) + "]\n"
        for i in range(9))
    case("yaml_billion_laughs.yaml", laughs, "aliases are repeated inside aliases")
    case("yaml_billion_laughs_in_graph.yaml", PIPE + "description: " + "&z [" +
         ", ".join(["zz"] * 10) + "]\n" + laughs.replace("a: &a", "q0: &a"), "aliases are repeated inside aliases")
    case("yaml_deep_flow.yaml", "x: " + "[" * 5000 + "]" * 5000 + "\n", "nesting deeper than")
    case("yaml_deep_map.yaml", "x: " + "{a: " * 3000 + "1" + "}" * 3000 + "\n",
         "nesting deeper than")
    case("yaml_deep_block.yaml", "".join("  " * i + f"k{i}:\n" for i in range(100)) +
         "  " * 100 + "v: 1\n", "nesting deeper than")
    case("yaml_empty.yaml", "", "a graph file must be a mapping")
    case("yaml_only_comment.yaml", "# nothing\n", "a graph file must be a mapping")
    case("yaml_top_list.yaml", "- a\n- b\n", "a graph file must be a mapping")
    case("yaml_top_scalar.yaml", "42\n", "a graph file must be a mapping")
    case("yaml_two_docs.yaml", PIPE + "---\nname: second\n", "invalid YAML")
    case("yaml_complex_key.yaml", PIPE + "? [a, b]\n: 1\n", "a key must be a plain value")
    case("yaml_huge.yaml", PIPE + "description: [" + ", ".join(["1"] * 2_500_000) + "]\n",
         "the limit is")
    # ---------------------------------------------------------------- keys that are not names
    for i, (key, frag) in enumerate([("123", "key 123 is a number, not a name"),
                                     ("~", "an empty key (null) is not a name"),
                                     ("true", "key read as true: unquoted, YAML reads"),
                                     ("1.5", "key 1.5 is a number, not a name"),
                                     ("2026-01-01", "is not a name")]):
        case(f"name_key_{i}.yaml", PIPE.replace("  sink:", f"  {key}:"), frag)
    for i, key in enumerate(["'bad name'", "'-x'", "'a.b'", "'x/y'", "''", "'é'"]):
        case(f"name_pattern_{i}.yaml", PIPE.replace("  sink:", f"  {key}:"), "is not a node name")
    case("name_graph.yaml", PIPE.replace("name: corpus_pipe", "name: 'two words'"),
         "does not match")
    # ---------------------------------------------------------------- durations and numbers
    for i, (v, frag) in enumerate([(".inf", "an infinite value"), ("-.inf", "an infinite value"),
                                   (".nan", "NaN is not a valid value"), ("-1", "minimum of 0"),
                                   ("0", "minimum of 0"), ("1.0e+12", "maximum of 86400"),
                                   ("1e12", "maximum of 86400"), ("'abc'", "not of type 'number'"),
                                   ("true", "not of type 'number'"), ("~", "not of type 'number'"),
                                   ("[1]", "not of type 'number'"), ("1e400", "an infinite value")]):
        case(f"duration_{i}.yaml", PIPE.replace("duration: 0.05", f"duration: {v}"), frag)
    for i, (k, v, frag) in enumerate([
            ("rate_hz", "0", "less than or equal to the minimum"), ("rate_hz", "-5", "minimum"),
            ("rate_hz", "1e9", "maximum of 100000"), ("rate_hz", ".inf", "an infinite value"),
            ("rate_hz", ".nan", "NaN"), ("mode", "fast", "is not one of"),
            ("timeout_s", ".inf", "an infinite value"), ("timeout_s", "0", "minimum"),
            ("timeout_s", "1e7", "maximum of 3600"), ("status_hz", "0", "minimum"),
            ("status_hz", "1e9", "maximum of 1000"), ("tick_hz", "5", "unknown key")]):
        case(f"clock_{i}.yaml", PIPE.replace("clock: {mode: lockstep, rate_hz: 1000}",
                                             f"clock: {{{k}: {v}}}"), frag)
    for i, (v, frag) in enumerate([(".inf", "an infinite value"), ("1e300", "too large"),
                                   ("-.inf", "an infinite value"), (".nan", "NaN"),
                                   ("'3'", "not of type 'number'")]):
        case(f"param_number_{i}.yaml", PIPE.replace("cutoff_hz: 3.0", f"cutoff_hz: {v}"), frag)
    case("param_amplitude_inf.yaml", PIPE.replace("amplitude: 0.5", "amplitude: .inf"),
         "an infinite value")
    case("param_list_nan.yaml", PIPE.replace("[j1, j2]", "[j1, .nan]"), "NaN")
    # ---------------------------------------------------------------- bus URLs
    for i, (v, frag) in enumerate([
            ("garbage", "unsupported LCM URL"), ("'http://example.com'", "unsupported LCM URL"),
            ("'udpm://1.2.3.4:7667?ttl=0'", "not a multicast group"),
            ("'udpm://239.255.76.67:99999?ttl=0'", "not 1..65535"),
            ("'udpm://239.255.76.67:7667?ttl=abc'", "bad ttl"),
            ("'udpm://239.255.76.67:7667?ttl=300'", "not 0..255"),
            ("'udpm://example.org:7667'", "not an IPv4 multicast address"),
            ("123", "not of type 'string'"), ("''", "unsupported LCM URL")]):
        case(f"bus_{i}.yaml", PIPE + f"bus: {v}\n", frag)
    # ---------------------------------------------------------------- record targets
    for i, (v, frag) in enumerate([
            ("/proc/secact.lcmlog", "cannot write in record folder /proc"),
            ("/etc/passwd", "is not an LCM log; refusing to overwrite"),
            ("/", "is a directory"), ("/tmp", "is a directory"),
            ("/etc/passwd/run.lcmlog", "is not a directory"),
            ("123", "not of type 'string', 'null'"), ("/dev/null", "not a regular file"),
            ("/sys/secact.lcmlog", "cannot write in record folder")]):
        case(f"record_{i}.yaml", PIPE + f"record: {v}\n", frag)
    # ---------------------------------------------------------------- nodes and wiring
    case("node_unknown_type.yaml", PIPE.replace("type: lowpass", "type: lowpas"),
         "did you mean 'lowpass'")
    case("node_missing_type.yaml", PIPE.replace("    type: lowpass\n", ""),
         "missing required key 'type'")
    case("node_unknown_param.yaml", PIPE.replace("cutoff_hz:", "cutof_hz:"),
         "did you mean 'cutoff_hz'")
    case("node_unknown_key.yaml", PIPE.replace("    type: lowpass\n",
                                                "    type: lowpass\n    param: {}\n"),
         "did you mean 'params'")
    case("node_unknown_input.yaml", PIPE.replace("inputs: {motion: PRIMARY}",
                                                  "inputs: {moton: PRIMARY}"),
         "did you mean 'motion'")
    case("node_unknown_output.yaml", PIPE.replace("outputs: {motion: PRIMARY}",
                                                   "outputs: {motoin: PRIMARY}"), "no output port")
    case("node_unbound_input.yaml", PIPE.replace("    inputs: {motion: PRIMARY}\n", ""),
         "must be bound")
    case("node_never_written.yaml", PIPE.replace("inputs: {motion: PRIMARY}",
                                                  "inputs: {motion: PRIMRY}"),
         "did you mean 'PRIMARY'")
    case("node_two_writers.yaml", PIPE.replace("outputs: {motion: FILTERED}",
                                                "outputs: {motion: PRIMARY}")
         .replace("inputs: {motion: FILTERED}", "inputs: {motion: PRIMARY}"), "already written")
    case("node_cycle.yaml", PIPE.replace("inputs: {motion: PRIMARY}", "inputs: {motion: FILTERED}"),
         "cycle with no delay")
    for i, (v, frag) in enumerate([("1000000000", "maximum of 10000"), ("-1", "minimum of 0"),
                                   ("1.5", "not of type 'integer'"), (".inf", "an infinite value"),
                                   ("'1'", "not of type 'integer'")]):
        case(f"delay_{i}.yaml", PIPE.replace("inputs: {motion: PRIMARY}",
                                             f"inputs: {{motion: {{channel: PRIMARY, delay: {v}}}}}"),
             frag)
    case("latest_string.yaml", PIPE.replace("inputs: {motion: PRIMARY}",
                                             "inputs: {motion: {channel: PRIMARY, latest: 'yes'}}"),
         "not of type 'boolean'")
    case("channel_bad_name.yaml", PIPE.replace("outputs: {motion: FILTERED}",
                                                "outputs: {motion: 'bad channel'}"),
         "does not match")
    case("channel_int.yaml", PIPE.replace("outputs: {motion: FILTERED}", "outputs: {motion: 7}"),
         "not of type 'string'")
    case("nodes_empty.yaml", PIPE.split("nodes:")[0] + "nodes: {}\n", "should be non-empty")
    case("nodes_list.yaml", PIPE.split("nodes:")[0] + "nodes: [a, b]\n", "not of type 'object'")
    case("params_list.yaml", PIPE.replace("params: {cutoff_hz: 3.0}", "params: [3.0]"),
         "not of type 'object'")
    case("missing_duration.yaml", PIPE.replace("duration: 0.05\n", ""),
         "missing required key 'duration'")
    case("missing_nodes.yaml", PIPE.split("nodes:")[0], "missing required key 'nodes'")
    case("unknown_top.yaml", PIPE + "clok: {}\n", "did you mean 'clock'")
    case("defaults_robot_missing.yaml", PIPE.replace("nodes:", "defaults: {robot: nope.yaml}\nnodes:"),
         "robot file not found")
    case("defaults_robot_dir.yaml", PIPE.replace("nodes:", "defaults: {robot: /tmp}\nnodes:"),
         "a folder, not a robot file")
    case("defaults_simulator.yaml", PIPE.replace("nodes:", "defaults: {simulator: exudin}\nnodes:"),
         "did you mean 'exudyn'")
    case("stability_key.yaml", PIPE + "checks: {stability: {min_phase_margn_deg: 30}}\n",
         "did you mean 'min_phase_margin_deg'")
    # ---------------------------------------------------------------- the hardware path
    for i, (k, v, frag) in enumerate([
            ("watchdog_s", ".inf", "an infinite value"), ("watchdog_s", "1.0e+12", "maximum of 0.2"),
            ("watchdog_s", "1e12", "maximum of 0.2"), ("watchdog_s", "0", "minimum"),
            ("watchdog_s", "-1", "minimum"), ("watchdog_s", "10", "maximum of 0.2"),
            ("watchdog_s", ".nan", "NaN"), ("state_timeout_s", ".inf", "an infinite value"),
            ("state_timeout_s", "5", "maximum of 0.2"), ("estop_timeout_s", "1e9", "maximum"),
            ("startup_speed", "2", "maximum of 1"), ("startup_speed", "0", "minimum"),
            ("velocity_scale", "0", "minimum"), ("acceleration_scale", "1.5", "maximum of 1"),
            ("reject_factor", ".nan", "NaN"), ("reject_factor", "0.5", "minimum of 1"),
            ("reject_margin", "1e300", "too large"), ("position_margin", "-1", "minimum"),
            ("handover", "always", "is not one of"), ("watchdog", "0.02", "did you mean")]):
        hw(f"driver_{i}", "    type: robot_driver\n    params: {}",
           f"    type: robot_driver\n    params: {{{k}: {v}}}", frag)
    for i, (v, frag) in enumerate([
            ("{initial_pose: {shoulder: 2.0}}", "outside the joint's range"),
            ("{initial_pose: {shoulder: -1.2}}", "outside the joint's range"),
            ("{initial_pose: {sholder: 0.1}}", "no joint 'sholder'"),
            ("{initial_pose: {shoulder: .inf}}", "an infinite value"),
            ("{encoder_bits: 64}", "maximum of 32"), ("{encoder_jitter: -1}", "minimum"),
            ("{watchdog_s: 10}", "maximum of 0.2"), ("{stop_stiffness: -1}", "minimum"),
            ("{seed: -1}", "minimum"), ("{velocity_noise: .inf}", "an infinite value"),
            ("{pushes: [{link: upper, force: 10, direction: [0, 0, 0], start: 0, duration: 0.1}]}",
             "direction has zero length"),
            ("{pushes: [{link: upper, force: -10, direction: [1, 0, 0], start: 0, duration: 0.1}]}",
             "minimum"),
            ("{pushes: [{link: upper, force: 10, direction: [1, 0, 0], start: 0, duration: 0}]}",
             "minimum"),
            ("{pushes: [{link: upper, force: 10, direction: [1, 0, 0], start: .inf, "
             "duration: 1}]}", "an infinite value"),
            ("{pushes: [{link: uper, force: 10, direction: [1, 0, 0], start: 0, duration: 1}]}",
             "no link 'uper'"),
            ("{pushes: [{link: upper, force: 1e300, direction: [1, 0, 0], start: 0, "
             "duration: 1}]}", "too large"),
            ("{pushes: [{link: upper, force: 10, direction: [1, 0], start: 0, duration: 1}]}",
             "too short"),
            ("{pushes_file: nope.yaml}", "push file not found"),
            ("{pushes_file: /etc/passwd}", "not a push file"),
            ("{pushes_file: /tmp}", "push file is a directory")]):
        hw(f"emulator_{i}", "    type: robot_emulator\n    params: {}",
           f"    type: robot_emulator\n    params: {v}", frag)
    pushes = {
        "utf16": ("pushes: []\n".encode("utf-16"), "UTF-16 text"),
        "zero": ("pushes:\n- {link: upper, force: 10, direction: [0, 0, 0], start: 0, "
                 "duration: 0.1}\n", "direction has zero length"),
        "list": ("- 1\n- 2\n", "not a push file"),
        "badkey": ("pushes:\n- {link: upper, forse: 10, direction: [1, 0, 0], start: 0, "
                   "duration: 0.1}\n", "pushes.0"),
        "yaml": ("pushes: [\n", "invalid YAML"),
        "inf": ("pushes:\n- {link: upper, force: .inf, direction: [1, 0, 0], start: 0, "
                "duration: 0.1}\n", "pushes.0.force: an infinite value is not valid here"),
        "nan": ("pushes:\n- {link: upper, force: 10, direction: [1, 0, 0], start: .nan, "
                "duration: 0.1}\n", "pushes.0.start: NaN is not a valid value"),
    }
    for k, (content, frag) in pushes.items():
        hw(f"pushfile_{k}", "    type: robot_emulator\n    params: {}",
           f"    type: robot_emulator\n    params: {{pushes_file: pushfile_{k}.pushes.yaml}}",
           frag, extra={f"pushfile_{k}.pushes.yaml": content})
    # ---------------------------------------------------------------- robots that are not physical
    R = ROBOT
    lim = "limits: {lower: -1.0, upper: 1.0, velocity: 2.0, effort: 50.0, acceleration: 20.0}"
    for i, (new, frag) in enumerate([
            (lim.replace("velocity: 2.0", "velocity: -2.0"), "velocity limit -2 must be positive"),
            (lim.replace("velocity: 2.0", "velocity: 0"), "velocity limit 0 must be positive"),
            (lim.replace("effort: 50.0", "effort: 0"), "effort limit 0 must be positive"),
            (lim.replace("effort: 50.0", "effort: -5"), "effort limit -5 must be positive"),
            (lim.replace("acceleration: 20.0", "acceleration: -1"), "acceleration limit -1"),
            (lim.replace("lower: -1.0, upper: 1.0", "lower: 1.0, upper: -1.0"), "lower limit"),
            (lim.replace("lower: -1.0, upper: 1.0", "lower: 0.5, upper: 0.5"),
             "must be below upper"),
            (lim.replace("lower: -1.0", "lower: -1e300"), "is not a physical range"),
            (lim.replace("upper: 1.0", "upper: 1e300"), "is not a physical range"),
            (lim.replace("velocity: 2.0", "velocity: 1e300"), "is not physical"),
            (lim.replace("lower: -1.0", "lower: .nan"), "NaN"),
            (lim.replace("effort: 50.0", "effort: .nan"), "NaN")]):
        robot(f"robot_limit_{i}", lim, new, frag)
    up = "upper: {mass: 1.0, com: [0, 0, -0.2], inertia: [0.01, 0.01, 0.001]}"
    for i, (new, frag) in enumerate([
            (up.replace("mass: 1.0", "mass: 0.0"), "with a non-zero inertia"),
            (up.replace("mass: 1.0", "mass: -1.0"), "mass must be >= 0"),
            (up.replace("[0.01, 0.01, 0.001]", "[0.01, 0.01, -0.001]"), "inertia"),
            (up.replace("[0.01, 0.01, 0.001]", "[0.01, 0.01, 0.5]"), "inertia"),
            (up.replace("[0.01, 0.01, 0.001]", "[0.01, 0.0, 0.0, 0.01, 0.0, -0.001]"),
             "inertia"),
            (up.replace("[0.01, 0.01, 0.001]", "[0.01, 0.02, 0.0, 0.01, 0.0, 0.001]"),
             "inertia"),
            (up.replace("mass: 1.0", "mass: .inf"), "upper"),
            (up.replace("[0.01, 0.01, 0.001]", "[.nan, 0.01, 0.001]"), "upper")]):
        robot(f"robot_link_{i}", up, new, frag)
    robot("robot_all_massless", None,
          ROBOT.replace("mass: 1.0", "mass: 0.0").replace("mass: 0.5", "mass: 0.0")
          .replace("inertia: [0.01, 0.01, 0.001]", "inertia: [0, 0, 0]")
          .replace("inertia: [0.004, 0.004, 0.0005]", "inertia: [0, 0, 0]"),
          "every moving link has zero mass")
    robot("robot_kp_negative", "hardware: {kp: 500.0, kd: 10.0}",
          "hardware: {kp: -500.0, kd: 10.0}", "kp")
    robot("robot_kd_nan", "hardware: {kp: 500.0, kd: 10.0}", "hardware: {kp: 500.0, kd: .nan}",
          "kd")
    robot("robot_parent_typo", "parent: base", "parent: bse", "parent link 'bse'")
    robot("robot_cycle", "parent: upper\n    child: lower", "parent: lower\n    child: upper",
          "already has parent")
    robot("robot_zero_axis", "axis: [0, 1, 0]", "axis: [0, 0, 0]", "axis")
    robot("robot_type", "type: revolute", "type: ball", "type 'ball'")
    robot("robot_units_deg", "name: two\n", "name: two\nunits: deg\n",
          "units: 'deg': a robot file's angles are radians")
    robot("robot_base_link_not_root", "name: two\n", "name: two\nbase_link: upper\n",
          "base_link: 'upper' is not the root of the joint tree ('base'")
    robot("robot_utf16", None, ROBOT.encode("utf-16"), "UTF-16 text")
    robot("robot_yaml_syntax", None, "links: [unclosed\n", "YAML syntax error")
    robot("robot_top_list", None, "- a\n", "expected a mapping")
    robot("robot_unknown_key", "axis: [0, 1, 0]", "axiss: [0, 1, 0]", "unknown key 'axiss'")
    # YAML 1.2 floats are numbers in robot files too: 2e1 must be read as 20.
    robot("robot_yaml12_float_bad", lim, lim.replace("velocity: 2.0", "velocity: -2e0"),
          "velocity limit -2 must be positive")
    # URDF robots
    robot("urdf_negative_mass", '<mass value="1.0"/>', '<mass value="-1.0"/>', "mass",
          base=URDF, ext="urdf")
    robot("urdf_zero_mass_inertia", '<mass value="1.0"/>', '<mass value="0"/>',
          "with a non-zero inertia", base=URDF, ext="urdf")
    robot("urdf_non_spd", 'ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"',
          'ixx="0.001" ixy="0.01" ixz="0" iyy="0.001" iyz="0" izz="0.001"', "inertia",
          base=URDF, ext="urdf")
    robot("urdf_triangle", 'ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"',
          'ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.01"', "triangle inequality",
          base=URDF, ext="urdf")
    robot("urdf_lower_gt_upper", 'lower="-3.14" upper="3.14" effort="100" velocity="10"/>\n  '
          '</joint>\n  <joint name="j2"', 'lower="3.14" upper="-3.14" effort="100" '
          'velocity="10"/>\n  </joint>\n  <joint name="j2"', "lower limit", base=URDF, ext="urdf")
    robot("urdf_huge_limit", 'lower="-3.14" upper="3.14" effort="100" velocity="10"/>\n  '
          '</joint>\n  <joint name="j2"', 'lower="-1e300" upper="1e300" effort="100" '
          'velocity="10"/>\n  </joint>\n  <joint name="j2"', "is not a physical range",
          base=URDF, ext="urdf")
    case("urdf_negative_velocity.yaml", HW.replace("ROBOT", "urdf_negative_velocity.urdf"),
         "needs a velocity limit for every joint", extra={"urdf_negative_velocity.urdf": sub(
             URDF, 'effort="100" velocity="10"/>\n  </joint>\n</robot>',
             'effort="100" velocity="-10"/>\n  </joint>\n</robot>')})
    robot("urdf_missing_link", '<child link="link2"/>', '<child link="link3"/>', "link3",
          base=URDF, ext="urdf")
    robot("urdf_comma_origin", '<origin xyz="0 0 -1.0"/><axis', '<origin xyz="0, 0, -1.0"/><axis',
          "joint 'j2': <origin xyz=\"0, 0, -1.0\"> is not 3 finite numbers", base=URDF,
          ext="urdf")
    robot("urdf_nan_axis", '<origin xyz="0 0 -1.0"/><axis xyz="0 1 0"/>',
          '<origin xyz="0 0 -1.0"/><axis xyz="0 nan 0"/>',
          "joint 'j2': <axis xyz=\"0 nan 0\"> is not 3 finite numbers", base=URDF, ext="urdf")
    robot("urdf_robot_without_name", '<robot name="planar2">', '<robot>',
          "<robot> without a name attribute", base=URDF, ext="urdf")
    robot("urdf_cycle", '<parent link="base"/><child link="link1"/>',
          '<parent link="link2"/><child link="link1"/>', "not connected to the base", base=URDF,
          ext="urdf")
    robot("urdf_syntax", "</robot>", "</robt>", "XML", base=URDF, ext="urdf")
    robot("urdf_entity_bomb", None, '<?xml version="1.0"?>\n<!DOCTYPE lolz [\n'
          '<!ENTITY lol "lol">\n' + "".join(
              f'<!ENTITY lol{i} "' + f"&lol{i - 1 if i > 1 else ''};" * 10 + '">\n'
              for i in range(1, 10)) + ']>\n<robot name="&lol9;"><link name="base"/></robot>\n',
          "entity amplification", base=URDF, ext="urdf")
    chain = ['<?xml version="1.0"?>\n<robot name="long">\n<link name="l0"/>\n']
    for i in range(1, 10001):
        chain.append(f'<link name="l{i}"><inertial><mass value="0.1"/><inertia ixx="1e-4" '
                     f'ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link>\n'
                     f'<joint name="j{i}" type="revolute"><parent link="l{i - 1}"/><child '
                     f'link="l{i}"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" '
                     f'effort="1" velocity="1"/></joint>\n')
    chain.append("</robot>\n")
    robot("urdf_10000_links", None, "".join(chain), "too deep", base=URDF, ext="urdf")
    robot("urdf_utf16", None, URDF.encode("utf-16"), "UTF-16", base=URDF, ext="urdf")
    # The driver needs acceleration limits. (A URDF has none, but with effort limits they are
    # derived for the run, with a warning: see framework/model/derive.py.)
    hw("driver_no_accel", None, None, "needs an acceleration limit for every joint",
       robot=ROBOT.replace(", acceleration: 20.0", ""))
    # ---------------------------------------------------------------- the command line
    good = "good_pipe.yaml"
    for i, (args, frag) in enumerate([
            (["--duration", "inf"], "duration must be finite"),
            (["--duration", "nan"], "duration must be finite"),
            (["--duration", "-1"], "duration must be positive"),
            (["--duration", "0"], "duration must be positive"),
            (["--duration", "1e12"], "longer than the limit"),
            (["--duration", "abc"], "is not a number"),
            (["--bus", "garbage"], "unsupported LCM URL"),
            (["--bus", "udpm://10.0.0.1:7667?ttl=0"], "not a multicast group"),
            (["--record", "/tmp"], "is a directory"),
            (["--record", "/etc/passwd"], "refusing to overwrite"),
            (["--record", "/proc/x.lcmlog"], "cannot write in record folder"),
            (["--only", "nobody"], "no node 'nobody'"),
            (["--mode", "fast"], "invalid choice"),
            (["--set", "duration=inf"], "not of type 'number'"),
            (["--set", "duration=.inf"], "an infinite value"),
            (["--set", "duration=-1"], "minimum of 0"),
            (["--set", "duration=1e12"], "maximum of 86400"),
            (["--set", "nodes.filter.params.cutoff_hz=1e400"], "an infinite value"),
            (["--set", "nodes.filter.params.cutof_hz=3"], "did you mean 'cutoff_hz'"),
            (["--set", "clock.rate_hz=0"], "minimum"),
            (["--set", "bus=garbage"], "unsupported LCM URL"),
            (["--set", "record=/etc/passwd"], "refusing to overwrite"),
            (["--set", "not an expression"], "bad override"),
            (["--set", "nodes.filter.params.cutoff_hz=[1, 2"], "a list or mapping must close")]):
        CASES.append({"name": good, "content": PIPE, "fragment": frag, "code": 2,
                      "args": args, "cmd": "run", "extra": {}, "id": f"cli_{i}"})


def write(out: Path) -> list[dict]:
    """Write every case's files into ``out``; return the cases (id, file, cmd, args, code,
    fragment)."""
    CASES.clear()
    build()
    out.mkdir(parents=True, exist_ok=True)
    manifest = []
    for c in CASES:
        for name, content in [(c["name"], c["content"]), *c["extra"].items()]:
            if content is None:      # a file of the system (/dev/zero, /etc/passwd)
                continue
            data = content if isinstance(content, bytes) else content.encode()
            (out / name).write_bytes(data)
        manifest.append({"id": c.get("id", c["name"].rsplit(".", 1)[0]), "file": c["name"],
                         "cmd": c["cmd"], "args": c["args"], "code": c["code"],
                         "fragment": c["fragment"]})
    return manifest


@dataclass
class Outcome:
    """What ``secact`` did with one case."""

    code: int | None        # exit code (None: it raised or hung)
    err: str                # stderr
    traceback: bool         # an exception escaped, or a traceback was printed
    hung: bool              # did not finish within the time limit


_HOSTS: dict = {}


def _cached_host(disable=()):
    """The plugin host, loaded once per process (loading it is most of a case's time)."""
    from secact.host import Host
    key = tuple(disable)
    if key not in _HOSTS:
        _HOSTS[key] = Host(disable=list(disable))
    return _HOSTS[key]


def run_case(case: dict, folder: Path, time_limit: int = 60) -> Outcome:
    """Run one case in this process (``secact CMD FILE ARGS`` with cwd = ``folder``; the plugin
    host is loaded once and shared by the cases)."""
    from secact import cli
    main = cli.main
    real_host, cli.Host = cli.Host, _cached_host
    out, err = io.StringIO(), io.StringIO()
    old = os.getcwd()
    code, tb, hung = None, False, False

    def on_alarm(signum, frame):
        raise TimeoutError(f"case {case['id']} ran longer than {time_limit} s")

    prev = signal.signal(signal.SIGALRM, on_alarm)
    signal.alarm(time_limit)
    try:
        os.chdir(folder)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main([case["cmd"], case["file"], *case["args"], *(
                ["--no-progress", "--no-record"] if case["cmd"] == "run"
                and "--record" not in case["args"] else [])])
    except SystemExit as exc:    # argparse
        code = exc.code if isinstance(exc.code, int) else 2
    except TimeoutError:
        hung = True
    except BaseException:   # noqa: BLE001 - the point is to catch anything that escapes
        tb = True
        err.write(traceback.format_exc())
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, prev)
        os.chdir(old)
        cli.Host = real_host
    text = err.getvalue()
    return Outcome(code, text, tb or "Traceback (most recent call last)" in text, hung)


def check(case: dict, o: Outcome) -> str | None:
    """Why the outcome is wrong for the case, or ``None``: the exit code, one line on stderr
    containing the fragment, no traceback."""
    if o.hung:
        return "hung"
    if o.traceback:
        return "traceback: " + o.err.strip().splitlines()[-1]
    if o.code != case["code"]:
        return f"exit {o.code}, expected {case['code']}: {o.err.strip()[:300]}"
    lines = [ln for ln in o.err.strip().splitlines() if not ln.startswith(("WARNING", "INFO"))]
    if len(lines) != 1:
        return f"{len(lines)} lines on stderr: {o.err.strip()[:300]}"
    if case["fragment"] not in lines[0]:
        return f"message lacks {case['fragment']!r}: {lines[0][:300]}"
    return None


def main(argv=None) -> int:
    """Write the corpus (and ``cases.yaml``); with ``--run`` run it and list the failures."""
    argv = list(sys.argv[1:] if argv is None else argv)
    run = "--run" in argv
    argv = [a for a in argv if a != "--run"]
    folder = Path(argv[0]) if argv else Path(tempfile.mkdtemp(prefix="secact-corpus-"))
    manifest = write(folder)
    (HERE / "cases.yaml").write_text(
        "# Generated by make_corpus.py: the bad-input corpus (file, command, expected exit code\n"
        "# and message fragment). Run by tests/test_corpus.py and bench/safety_report.py.\n"
        + yaml.safe_dump(manifest, sort_keys=False, width=100))
    print(f"{len(manifest)} cases in {folder}")
    if not run:
        return 0
    bad = 0
    for c in manifest:
        why = check(c, run_case(c, folder))
        if why:
            bad += 1
            print(f"{c['id']}: {why}")
    print(f"{len(manifest) - bad}/{len(manifest)} as expected")
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
