"""Motion files as labs have them: matrix NPZ clips (names array, fps/dt/time, floating-base
prefix, joint_vel), CSV with a base prefix, name maps, rest ramps, one-line errors; and a ROS 2
bag (written with rosbags) run through a graph, exported to MCAP and read back with mcap."""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from secact.model import load_robot
from secact.plugins.sources import MotionFileError, load_motion

from conftest import run_cli

ROBOTS = Path(__file__).resolve().parent / "robots"
sys.path.insert(0, str(ROBOTS))
from clips import CLIP_RENAMED, humanoid_clip, write_humanoid_clip  # noqa: E402
from graphs import write_graph  # noqa: E402

HUMANOID = load_robot(ROBOTS / "humanoid29.yaml")
PLAIN = ROBOTS / "plain_arm.urdf"
MAP = {v: k for k, v in CLIP_RENAMED.items()}


def test_matrix_clip_with_floating_base_and_velocities(tmp_path):
    path = write_humanoid_clip(tmp_path / "clip.npz", fps=40.0, seconds=2.0)
    notes = []
    tr = load_motion(path, 1000.0, HUMANOID.joint_names, names=MAP, notes=notes)
    assert tr.names == HUMANOID.joint_names and len(tr.t) == 2001
    assert any("floating-base" in n for n in notes) and any("joint_vel" in n for n in notes)
    names, t, q, qd = humanoid_clip(40.0, 2.0)
    # at the clip's samples the resampled motion passes through its positions and velocities
    # (the clip is analytic, so joint_vel is exact; a dropped-prefix error would shift columns)
    for name in ("right_shoulder_pitch_joint", "left_knee_joint", "waist_yaw_joint"):
        c = names.index(CLIP_RENAMED.get(name, name))
        j = HUMANOID.joint_index(name)
        ticks = np.round(t * 1000).astype(int)
        assert np.allclose(tr.q[ticks, j], q[:, c], atol=1e-12)
        assert np.allclose(tr.qd[ticks, j], qd[:, c], atol=1e-9)
    # without the velocities (a natural spline) the velocity at the samples is only close
    z = dict(np.load(path))
    del z["joint_vel"]
    np.savez(tmp_path / "novel.npz", **z)
    tr2 = load_motion(tmp_path / "novel.npz", 1000.0, HUMANOID.joint_names, names=MAP)
    # (the elbow's clip starts accelerating; a natural spline's end condition assumes it does
    # not, so its start velocity is off where joint_vel's is exact)
    j = HUMANOID.joint_index("right_elbow_joint")
    c = names.index("right_elbow_joint")
    assert abs(tr2.qd[0, j] - qd[0, c]) > 1e-3 and abs(tr.qd[0, j] - qd[0, c]) < 1e-9
    assert np.allclose(tr2.q[:, j], tr.q[:, j], atol=2e-3)


@pytest.mark.parametrize("rate_key", ["fps", "dt", "t"])
def test_matrix_clip_rate_from_fps_dt_or_times(tmp_path, rate_key):
    names = ["left_knee_joint", "right_knee_joint"]
    t = np.arange(21) / 20.0
    q = np.stack([0.3 + 0.1 * t, 0.3 - 0.1 * t], axis=1)
    extra = {"fps": 20.0, "dt": 0.05, "t": t + 7.0}[rate_key]   # times need not start at 0
    np.savez(tmp_path / "c.npz", joint_pos=q, dof_names=np.array(names), **{rate_key: extra})
    tr = load_motion(tmp_path / "c.npz", 100.0, HUMANOID.joint_names, missing="zero")
    assert len(tr.t) == 101
    assert tr.q[-1, HUMANOID.joint_index("right_knee_joint")] == pytest.approx(0.2)


def test_csv_with_floating_base_columns_and_name_map(tmp_path):
    t = np.arange(11) / 10.0
    cols = ["time", "x", "y", "z", "qw", "qx", "qy", "qz", "knee_l", "extra_joint"]
    data = np.column_stack([t] + [np.zeros_like(t)] * 7 + [0.2 + 0.1 * t, t])
    np.savetxt(tmp_path / "m.csv", data, delimiter=",", header=",".join(cols), comments="")
    notes = []
    tr = load_motion(tmp_path / "m.csv", 100.0, HUMANOID.joint_names, missing="zero",
                     floating_base=True, names={"knee_l": "left_knee_joint"}, extra="drop",
                     notes=notes)
    assert tr.q[-1, HUMANOID.joint_index("left_knee_joint")] == pytest.approx(0.3)
    assert any("floating-base" in n for n in notes) and any("extra_joint" in n for n in notes)
    with pytest.raises(MotionFileError, match=r"m.csv: joint/column 'extra_joint' is not a joint"):
        load_motion(tmp_path / "m.csv", 100.0, HUMANOID.joint_names, missing="zero",
                    floating_base=True, names={"knee_l": "left_knee_joint"})


def test_rest_ramps_start_and_end_at_rest_and_join_smoothly(tmp_path):
    path = write_humanoid_clip(tmp_path / "clip.npz", fps=50.0, seconds=2.0)
    plain = load_motion(path, 1000.0, HUMANOID.joint_names, names=MAP)
    tr = load_motion(path, 1000.0, HUMANOID.joint_names, names=MAP, ramp_in_s=1.0,
                     ramp_out_s=0.5, rest={"left_knee_joint": 0.1})
    assert len(tr.t) == len(plain.t) + 1000 + 500
    k = HUMANOID.joint_index("left_knee_joint")
    assert tr.q[0, k] == pytest.approx(0.1) and tr.q[-1, k] == pytest.approx(0.1)
    assert np.allclose(tr.qd[[0, -1]], 0) and np.allclose(tr.qdd[[0, -1]], 0)
    assert np.allclose(tr.q[1000:1000 + len(plain.t)], plain.q)       # the clip itself untouched
    # C2 across the junctions: no jump in acceleration beyond a tick's worth of jerk
    assert np.abs(np.diff(tr.qdd, axis=0)).max() < 0.5


@pytest.mark.parametrize("arrays, expected", [
    ({"joint_pos": np.zeros((10, 36)), "joint_names": np.array(["a"] * 28), "fps": 50.0},
     "positions have 36 columns for 28 names (expected 28, or 35"),
    ({"joint_pos": np.zeros((10, 29)), "fps": 50.0}, "no joint names (expected an array"),
    ({"joint_pos": np.zeros((10, 2)), "joint_names": np.array(["left_knee_joint", "b"])},
     "no sample times"),
    ({"joint_names": np.array(["left_hip_pitch_joint"]), "q": np.zeros(5)}, "is not numeric"),
])
def test_unreadable_clip_is_one_line_naming_file_and_expectation(tmp_path, arrays, expected):
    np.savez(tmp_path / "bad.npz", **arrays)
    with pytest.raises(MotionFileError) as e:
        load_motion(tmp_path / "bad.npz", 1000.0, HUMANOID.joint_names, missing="zero")
    msg = str(e.value)
    assert "bad.npz" in msg and expected in msg and "\n" not in msg


def test_bad_clip_is_a_validation_error(tmp_path):
    np.savez(tmp_path / "bad.npz", joint_names=np.array(["left_hip_pitch_joint"]), q=np.zeros(5))
    g = write_graph(tmp_path / "g.yaml", ROBOTS / "humanoid29.yaml",
                    {"type": "trajectory_file", "params": {"path": str(tmp_path / "bad.npz")}})
    r = run_cli("check", str(g))
    assert r.code == 2 and "nodes.source.params.path" in r.err and "bad.npz" in r.err
    assert "Traceback" not in r.err


def _write_bag(path, names, t, q, qd):
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore
    ts = get_typestore(Stores.ROS2_HUMBLE)
    JS = ts.types["sensor_msgs/msg/JointState"]
    H, T = ts.types["std_msgs/msg/Header"], ts.types["builtin_interfaces/msg/Time"]
    with Writer(path, version=8) as w:
        conn = w.add_connection("/joint_states", JS.__msgtype__, typestore=ts)
        for k in range(len(t)):
            sec = int(t[k])
            msg = JS(header=H(stamp=T(sec=100 + sec, nanosec=int(round((t[k] - sec) * 1e9))),
                              frame_id=""),
                     name=list(names), position=q[k], velocity=qd[k],
                     effort=np.zeros(0))
            w.write(conn, int((100 + t[k]) * 1e9), ts.serialize_cdr(msg, JS.__msgtype__))


def test_ros2_bag_to_graph_to_mcap(tmp_path):
    names = ["shoulder", "elbow"]
    t = np.arange(0, 2.0 + 1e-9, 0.02)
    q = np.stack([0.3 * np.sin(np.pi * t), 0.2 * np.sin(np.pi * t)], axis=1)
    qd = np.stack([0.3 * np.pi * np.cos(np.pi * t), 0.2 * np.pi * np.cos(np.pi * t)], axis=1)
    bag = tmp_path / "bag"
    _write_bag(bag, names, t, q, qd)
    g = write_graph(tmp_path / "bag.yaml", PLAIN, {"type": "rosbag", "params": {
        "path": str(bag), "missing": "zero", "topic": "/joint_states"}}, duration=2.0)
    r = run_cli("run", str(g))
    assert r.code == 0, r.out + r.err
    out = tmp_path / "run.mcap"
    r = run_cli("export", str(g.with_suffix(".lcmlog")), "--mcap", str(out))
    assert r.code == 0, r.out + r.err

    from mcap.reader import make_reader
    with open(out, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        topics = {c.topic: c for c in summary.channels.values()}
        for want in ("/primary/PRIMARY", "/measured/MEASURED", "/robot_command/ROBOT_COMMAND",
                     "/push_truth/PUSH_TRUTH", "/status/driver", "/status/emulator"):
            assert want in topics, sorted(topics)
        assert all(summary.schemas[c.schema_id].encoding == "jsonschema" for c in topics.values())
        prim, meas, status = {}, [], []
        for schema, channel, message in reader.iter_messages():
            d = json.loads(message.data)
            if channel.topic == "/primary/PRIMARY":
                prim[d["tick"]] = d
            elif channel.topic == "/measured/MEASURED":
                meas.append(d)
            elif channel.topic == "/status/driver":
                status.append(d)
    # the bag's motion arrived as the primary motion, addressable by joint name
    s = prim[500]
    assert s["name"][:2] == ["base_yaw", "shoulder"] or "shoulder" in s["name"]
    assert s["joints"]["shoulder"]["position"] == pytest.approx(0.3 * np.sin(np.pi * 0.5), abs=1e-6)
    assert s["joints"]["elbow"]["velocity"] == pytest.approx(0.2 * np.pi * np.cos(np.pi * 0.5),
                                                             abs=1e-3)
    assert len(meas) >= 2000 and meas[-1]["joints"]["shoulder"]["position"] == pytest.approx(
        0.0, abs=0.05)
    assert status and "counters" in status[-1] and status[-1]["node"] == "driver"


def test_keyframes_parsed_once_per_file_version(tmp_path):
    """A keyframes file is parsed once per process (a run reads it three times), but an edited
    file is read again, and a caller changing its arrays changes no later load."""
    import os
    path = tmp_path / "kf.yaml"
    path.write_text("joints: [a, b]\ntimes: [0, 1]\nframes: [[0, 0], [0.5, -0.5]]\n")
    first = load_motion(path, 100.0)
    first.q[:] = 9.0  # the caller's own array
    again = load_motion(path, 100.0)
    assert again.q[-1].tolist() == [0.5, -0.5]
    st = path.stat()
    path.write_text("joints: [a, b]\ntimes: [0, 1]\nframes: [[0, 0], [0.25, -0.5]]\n")
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000))
    edited = load_motion(path, 100.0)
    assert edited.q[-1].tolist() == [0.25, -0.5]


@pytest.mark.parametrize("name, text, expected", [
    ("ragged.csv", "time,a,b\n# a comment\n0,0,0\n0.5,0.1\n1,0.2,0.2\n",
     r"ragged.csv:4: 2 value\(s\) for the 3 columns of the header \(time, a, b\)"),
    ("word.csv", "time,a,b\n0,0,0\n0.5,0.1,abc\n", r"word.csv:3: column 'b': 'abc' is not a number"),
    ("nan.csv", "time,a,b\n0,0,0\n0.5,nan,0\n1,0,0\n",
     r"nan.csv:3: NaN or infinite position of a in sample 1 \(t = 0.5 s\)"),
    ("short.yaml", "joints: [a, b]\ntimes: [0, 1]\nframes:\n  - [0, 0]\n  - [0.5]\n",
     r"short.yaml:5: frames\[1\]: 1 value\(s\) for 2 joint\(s\) \(a, b\)"),
    ("nan.yaml", "joints: [a, b]\ntimes: [0, 1]\nframes: [[0, 0], [0.5, .nan]]\n",
     r"nan.yaml:3: frames\[1\]\[1\]: b: nan is not a finite number"),
    ("rows.yaml", "joints: [a]\ntimes: [0, 1, 2]\nframes: [[0], [1]]\n",
     r"rows.yaml:3: frames: 3 rows expected \(one per time\), got 2"),
    ("twice.yaml", "joints: [a, a]\ntimes: [0, 1]\nframes: [[0, 0], [1, 1]]\n",
     r"twice.yaml:1: joints: joint\(s\) named twice: a"),
    ("typo.yaml", "joints: [a]\ntimes: [0, 1]\nframes: [[0], [30]]\nunit: deg\n",
     r"typo.yaml:4: unit: unknown key of a keyframes file; did you mean 'units'\?"),
    ("index.csv", ",time,a\n0,0,0\n1,0.5,0.1\n2,1,0.2\n",
     r"index.csv:1: column 1 has no name; its values count the rows .*to_csv\(index=False\)"),
    ("blank.csv", "time,,a\n0,3,0\n0.5,3,0.1\n1,3,0.2\n",
     r"blank.csv:1: column 2 has no name: give it the joint's name"),
    # keyframe times: each refused at its own key (NaN had given a scipy traceback; a time
    # before 0 was dropped unplayed; 1e7 s asked numpy for 7 GiB)
    ("nantime.yaml", "joints: [a]\ntimes: [0, .nan, 1]\nframes: [[0], [1], [2]]\n",
     r"nantime.yaml:2: times\[1\]: nan is not a finite number"),
    ("negtime.yaml", "joints: [a]\ntimes: [-0.2, 0, 0.2]\nframes: [[0.3], [0.5], [0.2]]\n",
     r"negtime.yaml:2: times\[0\]: -0.2: keyframe times start at 0 or later"),
    ("backtime.yaml", "joints: [a]\ntimes: [0, 0.3, 0.2]\nframes: [[0], [1], [2]]\n",
     r"backtime.yaml:2: times\[2\]: 0.2 after 0.3: keyframe times must increase strictly"),
    ("hugetime.yaml", "joints: [a]\ntimes: [0, 1, 1e7]\nframes: [[0], [1], [2]]\n",
     r"hugetime.yaml:2: times\[2\]: the motion would last 1e\+07 s \(at most 3600 s\)"),
    # CSV: ms at 1 kHz under 'time' played 1000x slowly; '0_2' was 2.0 to float()
    ("ms.csv", "time,a\n0,0.0000\n1,0.0005\n2,0.0010\n3,0.0015\n4,0.0020\n5,0.0025\n6,0.0030\n7,0.0035\n8,0.0040\n9,0.0045\n10,0.0050\n11,0.0055\n12,0.0060\n13,0.0065\n14,0.0070\n15,0.0075\n16,0.0080\n17,0.0085\n18,0.0090\n19,0.0095\n20,0.0100\n21,0.0105\n22,0.0110\n23,0.0115\n24,0.0120\n",
     r"ms.csv: the sample times \(time\) are whole numbers stepping by 1 over 25 samples.*"
     r"name the column time_ms"),
    ("underscore.csv", "time,a\n0,0\n0.5,0_2\n1,0.1\n",
     r"underscore.csv:3: column 'a': '0_2' is not a number"),
    # no header row had read as "column '0' appears twice"; an inf time as a 'times in ms?'
    # step; a NaN cell had no line
    ("noheader.csv", "0,0,0\n0.2,0.5,0.8\n0.4,0.1,0.1\n",
     r"noheader.csv:1: the first row holds numbers, not column names"),
    ("inftime.csv", "time,a\n0,0\n0.5,0.1\ninf,0.2\n",
     r"inftime.csv:4: time inf is not a finite number"),
    ("nancell.csv", "time,a\n0,0\n0.5,nan\n1,0.2\n",
     r"nancell.csv:3: NaN or infinite position of a in sample 1"),
])
def test_malformed_motion_names_the_line_and_the_value(tmp_path, name, text, expected):
    """A malformed motion file is refused on one line naming the file, the line (or sample)
    and the value, never with a numpy traceback."""
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(MotionFileError, match=expected):
        load_motion(path, 1000.0)


def test_whole_second_times_are_taken_when_the_column_says_seconds(tmp_path):
    """The ms guard is for an ambiguous 'time' column: 'time_s' with the same whole numbers is
    a slow motion in seconds, as written."""
    path = tmp_path / "slow.csv"
    path.write_text("time_s,a\n" + "".join(f"{k},{k / 2000:.4f}\n" for k in range(25)))
    motion = load_motion(path, 10.0)
    assert motion.t[-1] == pytest.approx(24.0)


# ---------------------------------------------------------------- joint ranges

PLAIN_MODEL = load_robot(PLAIN, derive=True)


def _plain_joint():
    """A joint of plain_arm with a finite range, and its (lower, upper)."""
    j = next(i for i in range(PLAIN_MODEL.dof) if np.isfinite(PLAIN_MODEL.upper[i])
             and PLAIN_MODEL.upper[i] - PLAIN_MODEL.lower[i] < 2 * np.pi)
    return PLAIN_MODEL.joint_names[j], PLAIN_MODEL.lower[j], PLAIN_MODEL.upper[j]


def test_a_csv_in_degrees_is_refused_at_validation_naming_line_joint_and_units(tmp_path):
    """A recorded motion written in degrees asks for poses tens of radians away: refused before
    anything runs (the driver would hold the robot for the whole stretch), at the CSV line of
    the worst sample, with the hint that the values fit as degrees; ``units: deg`` loads it."""
    name, lo, hi = _plain_joint()
    mid = 0.5 * (lo + hi)
    deg = np.degrees([mid, mid + 0.4 * (hi - mid), mid + 0.8 * (hi - mid), mid])
    text = f"time,{name}\n# recorded in degrees\n" + "".join(
        f"{0.5 * i:g},{v:.6f}\n" for i, v in enumerate(deg))
    (tmp_path / "deg.csv").write_text(text)
    worst = 2 + 1 + int(np.argmax(np.abs(deg)))   # header, comment, then the sample rows
    g = write_graph(tmp_path / "g.yaml", PLAIN,
                    {"type": "trajectory_file", "params": {"path": "deg.csv", "missing": "zero"}})
    r = run_cli("check", str(g))
    assert r.code == 2 and "Traceback" not in r.err
    assert f"deg.csv:{worst}: {name} = " in r.err and "beyond its range" in r.err
    assert "units: deg" in r.err and "nodes.source.params.path" in r.err
    # the same file declared in degrees: accepted, and the same motion as radians
    tr = load_motion(tmp_path / "deg.csv", 100.0, PLAIN_MODEL.joint_names, missing="zero",
                     units="deg", limits=(PLAIN_MODEL.lower, PLAIN_MODEL.upper))
    j = PLAIN_MODEL.joint_names.index(name)
    assert tr.q[50, j] == pytest.approx(np.radians(deg[1]), abs=1e-9)
    g2 = write_graph(tmp_path / "g2.yaml", PLAIN,
                     {"type": "trajectory_file",
                      "params": {"path": "deg.csv", "missing": "zero", "units": "deg"}})
    assert run_cli("check", str(g2)).code == 0


def test_a_keyframe_beyond_a_joint_range_names_its_frame_line(tmp_path):
    name, lo, hi = _plain_joint()
    path = tmp_path / "far.yaml"
    path.write_text(f"joints: [{name}]\ntimes: [0, 1, 2]\nframes:\n  - [{0.5 * (lo + hi)}]\n"
                    f"  - [{hi + 0.5}]\n  - [{0.5 * (lo + hi)}]\n")
    with pytest.raises(MotionFileError, match=rf"far.yaml:5: {name} = .* at t = 1 s "
                                              rf"\(frames\[1\]\) is 0.5 rad beyond its range"):
        load_motion(path, 100.0, PLAIN_MODEL.joint_names, missing="zero",
                    limits=(PLAIN_MODEL.lower, PLAIN_MODEL.upper))
    # written in degrees without saying so: the hint names the file's units key
    path.write_text(f"joints: [{name}]\ntimes: [0, 1]\nframes: [[0], [{np.degrees(hi) - 10}]]\n")
    with pytest.raises(MotionFileError, match=r"fit the ranges as degrees: add units: deg to "
                                              r"the file"):
        load_motion(path, 100.0, PLAIN_MODEL.joint_names, missing="zero",
                    limits=(PLAIN_MODEL.lower, PLAIN_MODEL.upper))
    # a little past the range (a recording on the robot itself): loaded, with a note
    path.write_text(f"joints: [{name}]\ntimes: [0, 1]\nframes: [[{hi - 0.1}], [{hi + 0.01}]]\n")
    notes = []
    load_motion(path, 100.0, PLAIN_MODEL.joint_names, missing="zero", notes=notes,
                limits=(PLAIN_MODEL.lower, PLAIN_MODEL.upper))
    assert any(name in n and "driver clamps" in n for n in notes)


def test_a_joint_the_file_lacks_held_at_a_rest_outside_its_range_is_refused(tmp_path):
    name, lo, hi = _plain_joint()
    other = next(n for n in PLAIN_MODEL.joint_names if n != name)
    path = tmp_path / "one.csv"
    path.write_text(f"time,{other}\n0,0\n1,0.1\n")
    rest = {name: hi + 1.0}
    with pytest.raises(MotionFileError, match=rf"robot joint {name} is not in the file and is "
                                              rf"held at its rest value .* \(rest: \{{{name}: "):
        load_motion(path, 100.0, PLAIN_MODEL.joint_names, missing="zero", rest=rest,
                    limits=(PLAIN_MODEL.lower, PLAIN_MODEL.upper))
    # a joint the file moves, with a rest (the ramps' pose) outside its range
    with pytest.raises(MotionFileError, match=rf"robot joint {other} has a rest value"):
        load_motion(path, 100.0, PLAIN_MODEL.joint_names, missing="zero",
                    rest={other: 100.0}, ramp_in_s=0.5,
                    limits=(PLAIN_MODEL.lower, PLAIN_MODEL.upper))


def test_every_joint_held_at_a_rest_outside_its_range_is_named_in_one_error(tmp_path):
    """A lab fixed one joint's rest, ran again, got the next joint, and so on three times: now
    every out-of-range rest is named at once, with one rest mapping that brings them all
    inside (and a rest just past a range, which the driver would clamp every tick, is
    noted)."""
    finite = [i for i in range(PLAIN_MODEL.dof) if np.isfinite(PLAIN_MODEL.upper[i])
              and PLAIN_MODEL.upper[i] - PLAIN_MODEL.lower[i] < 2 * np.pi]
    assert len(finite) >= 3
    moved, *held = [PLAIN_MODEL.joint_names[i] for i in finite[:3]]
    path = tmp_path / "one.csv"
    path.write_text(f"time,{moved}\n0,0\n1,0.1\n")
    rest = {n: float(PLAIN_MODEL.upper[PLAIN_MODEL.joint_names.index(n)] + 1.0) for n in held}
    with pytest.raises(MotionFileError) as exc:
        load_motion(path, 100.0, PLAIN_MODEL.joint_names, missing="zero", rest=rest,
                    limits=(PLAIN_MODEL.lower, PLAIN_MODEL.upper))
    msg = str(exc.value)
    assert all(n in msg for n in held) and "rest values" in msg, msg
    fix = msg.split("(rest: ")[1].split("}")[0] + "}"
    import yaml
    suggested = yaml.safe_load(fix)
    assert set(suggested) == set(held)
    for n, v in suggested.items():   # the suggestion loads
        i = PLAIN_MODEL.joint_names.index(n)
        assert PLAIN_MODEL.lower[i] < v < PLAIN_MODEL.upper[i]
    load_motion(path, 100.0, PLAIN_MODEL.joint_names, missing="zero", rest=suggested,
                limits=(PLAIN_MODEL.lower, PLAIN_MODEL.upper))
    # just past its range (inside the tolerance): loaded, the clamp on every tick noted
    i = PLAIN_MODEL.joint_names.index(held[0])
    notes = []
    load_motion(path, 100.0, PLAIN_MODEL.joint_names, missing="zero", notes=notes,
                rest={held[0]: float(PLAIN_MODEL.upper[i] + 0.01)},
                limits=(PLAIN_MODEL.lower, PLAIN_MODEL.upper))
    assert any(held[0] in n and "clamps it on every tick" in n for n in notes), notes


@pytest.mark.parametrize("name, data", [
    ("bom.csv", b"\xef\xbb\xbftime,a,b\n0,0,0\n0.5,0.25,-0.5\n1,0,0\n"),
    ("semicolon.csv", b"time;a;b\n0;0;0\n0,5;0,25;-0,5\n1;0;0\n"),
    ("tabs.csv", b"time\ta\tb\n0\t0\t0\n0.5\t0.25\t-0.5\n1\t0\t0\n"),
    ("trailing.csv", b"time,a,b,\n0,0,0,\n0.5,0.25,-0.5,\n1,0,0,\n"),
    ("crlf.csv", b"time,a,b\r\n0,0,0\r\n0.5,0.25,-0.5\r\n1,0,0\r\n"),
])
def test_spreadsheet_exports_load_as_the_plain_csv(tmp_path, name, data):
    """What spreadsheets write (a byte-order mark, ';' with decimal commas, tabs, a separator
    at every line's end, CRLF) reads as the plain CSV, the same samples."""
    (tmp_path / "plain.csv").write_text("time,a,b\n0,0,0\n0.5,0.25,-0.5\n1,0,0\n")
    (tmp_path / name).write_bytes(data)
    plain = load_motion(tmp_path / "plain.csv", 100.0)
    other = load_motion(tmp_path / name, 100.0)
    assert other.names == ["a", "b"]
    assert np.array_equal(other.q, plain.q) and np.array_equal(other.t, plain.t)


@pytest.mark.parametrize("name, data, expected", [
    ("again.csv", b"time,a\n0,0\n# same stamp twice\n1,0.2\n1,0.3\n2,0\n",
     r"again.csv:5: sample times must increase strictly: time 1 after 1"),
    ("latin1.csv", b"time,a\n0,0\n1,0.2 \xb0\n", r"latin1.csv:3: not UTF-8 text \(byte 0xb0\)"),
    ("twice.csv", b"time,a,b,a\n0,0,0,0\n1,0.2,0,0.1\n2,0,0,0\n",
     r"twice.csv:1: column 'a' appears twice \(columns 2 and 4\)"),
    # a logger's epoch nanoseconds in a column read as seconds (it allocated 738 GiB)
    ("epoch_ns.csv", b"timestamp,a\n1700000000000000000,0\n1700000000010000000,0.1\n"
     b"1700000000020000000,0\n", r"epoch_ns.csv: the sample times \(timestamp, read as "
     r"seconds\) step by 1e\+07 s.*name the column time_ms, time_us or time_ns"),
    # milliseconds at 100 Hz in a column read as seconds (the motion ran 1000x slower)
    ("ms.csv", b"time,a\n0,0\n10,0.1\n20,0\n", r"step by 10 s"),
])
def test_bad_csv_times_and_encodings_name_their_line(tmp_path, name, data, expected):
    (tmp_path / name).write_bytes(data)
    with pytest.raises(MotionFileError, match=expected):
        load_motion(tmp_path / name, 100.0)


def test_a_mimic_joint_in_a_recording_is_dropped_with_a_note(tmp_path):
    """A recording of the robot's joint states has its mimic joints too (the robot moves them
    itself): dropped with a note, where the hint to map them onto another joint was wrong."""
    robot = ROBOTS / "dual_arm.urdf"
    path = tmp_path / "states.csv"
    path.write_text("time,left_gripper_finger1_joint,left_gripper_finger2_joint\n0,0,0\n"
                    "1,0.02,0.02\n")
    g = write_graph(tmp_path / "g.yaml", robot,
                    {"type": "trajectory_file", "params": {"path": "states.csv",
                                                           "missing": "zero"}})
    r = run_cli("check", str(g))
    assert r.code != 2, r.err
    model = load_robot(robot, derive=True)
    notes = []
    tr = load_motion(path, 100.0, model.joint_names, missing="zero", notes=notes,
                     followers={j.name: j.mimic[0] for j in model.mimic_joints})
    assert "left_gripper_finger2_joint" not in tr.names
    assert any("left_gripper_finger2_joint: a mimic joint of the robot (it follows "
               "left_gripper_finger1_joint)" in n for n in notes)
    # without the robot's mimic joints it is an unknown joint, as before
    with pytest.raises(MotionFileError, match="not a joint of the robot"):
        load_motion(path, 100.0, model.joint_names, missing="zero")


@pytest.mark.parametrize("header, scale", [
    ("time_ms", 1e3), ("time_us", 1e6), ("time_ns", 1e9), ("%time", 1e9),
])
def test_a_time_column_named_for_its_unit_is_read_in_it(tmp_path, header, scale):
    """The times of a CSV whose time column says its unit (and ``rostopic echo -p``'s ``%time``
    in ns, from an epoch) give the same motion as the same samples in seconds."""
    t = np.arange(0.0, 1.0, 0.01)
    a = 0.3 * np.sin(2 * np.pi * t)
    (tmp_path / "s.csv").write_text("time,a\n" + "".join(f"{ti:.17g},{v:.17g}\n" for ti, v in zip(t, a)))
    epoch = 1_700_000_000 * 10 ** 9 if header == "%time" else 0   # exact, as a logger writes
    (tmp_path / "u.csv").write_text(f"{header},a\n" + "".join(
        f"{epoch + int(round(ti * scale))},{v:.17g}\n" for ti, v in zip(t, a)))
    plain = load_motion(tmp_path / "s.csv", 1000.0)
    other = load_motion(tmp_path / "u.csv", 1000.0)
    assert len(other.t) == len(plain.t)
    assert np.allclose(other.q, plain.q, atol=1e-9)


def test_units_deg_leaves_a_prismatic_joint_in_metres_and_its_messages_say_m(tmp_path):
    """A recording in degrees of a robot with a gripper: the revolute columns become radians,
    the finger's (a prismatic joint) stays metres; a finger past its range is refused in m with
    a prismatic joint's tolerance (1 cm, not 0.05 "rad")."""
    model = load_robot(ROBOTS / "dual_arm.urdf", derive=True)
    joints = list(model.joint_names)
    (tmp_path / "deg.csv").write_text(
        "time,left_elbow,left_gripper_finger1_joint\n0,0,0.01\n0.5,-30,0.03\n1,0,0.01\n")
    tr = load_motion(tmp_path / "deg.csv", 100.0, joints, missing="zero", units="deg",
                     limits=(model.lower, model.upper), prismatic=["left_gripper_finger1_joint"])
    e, f = joints.index("left_elbow"), joints.index("left_gripper_finger1_joint")
    assert tr.q[50, e] == pytest.approx(math.radians(-30.0))
    assert tr.q[50, f] == pytest.approx(0.03)
    (tmp_path / "far.csv").write_text(
        "time,left_elbow,left_gripper_finger1_joint\n0,0,0.01\n0.5,-30,0.065\n1,0,0.01\n")
    with pytest.raises(MotionFileError, match=r"left_gripper_finger1_joint = 0.065 m at t = 0.5 s"
                       r".* is 0.025 m beyond its range \[0, 0.04\] m;"):
        load_motion(tmp_path / "far.csv", 100.0, joints, missing="zero", units="deg",
                    limits=(model.lower, model.upper), prismatic=["left_gripper_finger1_joint"])


def _echo_csv(path, t, a, names=("a", "b"), change_at=None):
    """A ``rostopic echo -p /joint_states`` export: names in value columns, ns stamps."""
    hdr = ("%time,field.header.seq,field.header.stamp,field.header.frame_id,field.name0,"
           "field.name1,field.position0,field.position1,field.velocity0,field.velocity1,"
           "field.effort0,field.effort1")
    rows = []
    for i, (ti, v) in enumerate(zip(t, a)):
        ns = 1_700_000_000 * 10 ** 9 + int(round(ti * 1e9))
        n0 = "c" if change_at is not None and i >= change_at else names[0]
        rows.append(f"{ns + 777},{i},{ns},base,{n0},{names[1]},{v:.17g},{-v:.17g},"
                    f"{2 * v:.17g},{-2 * v:.17g},0,0")
    path.write_text(hdr + "\n" + "\n".join(rows) + "\n")
    return path


def test_a_rostopic_echo_of_joint_states_reads_as_its_joints(tmp_path):
    """What a ROS 1 lab gets from ``rostopic echo -p``: joint names in the value columns,
    positions and velocities numbered, stamps in ns from the epoch. It reads as the same
    samples in seconds from 0, the velocities taken; names that change are refused at the
    line."""
    t = np.arange(0.0, 1.0, 0.01)
    a = 0.3 * np.sin(2 * np.pi * t)
    notes = []
    tr = load_motion(_echo_csv(tmp_path / "echo.csv", t, a), 100.0, notes=notes)
    assert tr.names == ["a", "b"] and len(tr.t) == 100
    assert np.allclose(tr.q[:, 0], a, atol=1e-12) and np.allclose(tr.q[:, 1], -a, atol=1e-12)
    assert np.allclose(tr.qd[:, 0], 2 * a, atol=1e-9)     # the file's velocities, not a spline's
    assert any("rostopic echo" in n for n in notes) and any("field.velocity" in n for n in notes)
    with pytest.raises(MotionFileError, match=r"echo2.csv:42: the joint names differ from line 2"):
        load_motion(_echo_csv(tmp_path / "echo2.csv", t, a, change_at=40), 100.0)


def test_an_npz_of_python_objects_or_of_velocities_in_another_unit_is_refused(tmp_path):
    """Names saved as an object array (pandas' .values) would need unpickling: refused naming
    the array and how to save it. Velocities in deg/s beside positions in rad drove the robot
    off its motion until the driver held it: refused, saying they fit as deg/s; consistent
    velocities load."""
    t = np.linspace(0, 2, 41)
    q = np.stack([0.5 * np.sin(np.pi * t / 2)] * 2, 1)
    qd = np.stack([0.5 * np.pi / 2 * np.cos(np.pi * t / 2)] * 2, 1)
    np.savez(tmp_path / "obj.npz", joint_pos=q, joint_names=np.array(["a", "b"], dtype=object),
             fps=20.0)
    with pytest.raises(MotionFileError, match=r"obj.npz: array 'joint_names' holds Python objects"):
        load_motion(tmp_path / "obj.npz", 100.0)
    np.savez(tmp_path / "deg.npz", joint_pos=q, joint_vel=np.degrees(qd),
             joint_names=np.array(["a", "b"]), fps=20.0)
    with pytest.raises(MotionFileError, match=r"deg.npz: 'joint_vel' are not the positions' "
                                              r"velocities: .* 5[0-9.]+x .*degrees per second"):
        load_motion(tmp_path / "deg.npz", 100.0)
    np.savez(tmp_path / "ok.npz", joint_pos=q, joint_vel=qd, joint_names=np.array(["a", "b"]),
             fps=20.0)
    assert np.allclose(load_motion(tmp_path / "ok.npz", 100.0).qd[::5][:8],
                       np.interp(np.arange(0, 0.4, 0.05), t, qd[:, 0])[:, None], atol=0.02)


@pytest.mark.parametrize("times, duration, note", [
    ([5.0, 6.0], 1.0, "it starts moving at 5.0"),
    ([0.0, 4.0], 1.0, "the run ends at 1 s: 25 % of the motion ran"),
    ([0.0, 0.5], 1.0, None)])
def test_the_summary_says_what_of_the_motion_the_run_covered(tmp_path, times, duration, note):
    """Keyframes that start after the graph's end (the robot only held), or a motion longer
    than the graph (cut): said beside the source's line; a motion inside the run: nothing."""
    (tmp_path / "m.yaml").write_text(
        f"joints: [elbow]\ntimes: {times}\nframes:\n  - [0.0]\n  - [0.3]\n")
    g = write_graph(tmp_path / "g.yaml", ROBOTS / "plain_arm.urdf", {"type": "keyframes", "params": {
        "path": str(tmp_path / "m.yaml"), "missing": "zero"}}, duration=duration)
    r = run_cli("run", str(g), "--no-record")
    assert r.code == 0, r.err
    line = next(ln for ln in r.out.splitlines() if "m.yaml: " in ln and " joints, " in ln)
    assert (note in line) if note else (" -- " not in line), line


def test_npz_mistakes_are_named_for_what_they_are(tmp_path):
    """A .npy renamed .npz gave a traceback; a text file got "pickled data, load it with
    allow_pickle" (unsafe, and wrong); bytes names became "b'j1'"; NaN velocities a garbled
    RMS; fps 0 "no sample times" beside its fps; a column file with fps "different lengths"."""
    q = np.linspace(0, 0.3, 40)[:, None] * np.ones((1, 2))
    np.save(tmp_path / "a.npy", q)
    (tmp_path / "a.npy").rename(tmp_path / "npy.npz")
    (tmp_path / "text.npz").write_text("time,a\n0,0\n")
    np.savez(tmp_path / "bytes.npz", joint_pos=q, joint_names=np.array([b"a", b"b"]), fps=100.0)
    qd = np.zeros_like(q)
    qd[3, 0] = np.nan
    np.savez(tmp_path / "velnan.npz", joint_pos=q, joint_vel=qd,
             joint_names=np.array(["a", "b"]), fps=100.0)
    np.savez(tmp_path / "fps0.npz", joint_pos=q, joint_names=np.array(["a", "b"]), fps=0.0)
    np.savez(tmp_path / "cols.npz", a=q[:, 0], b=q[:, 1], fps=100.0)
    cases = {"npy.npz": "not an .npz archive: a single .npy array",
             "text.npz": "not an .npz archive (an .npz is a zip of .npy arrays",
             "velnan.npz": "'joint_vel' holds NaN or infinity (sample 3, column 0: a)",
             "fps0.npz": "'fps' is 0.0: a sample rate must be a positive number"}
    for name, words in cases.items():
        with pytest.raises(MotionFileError) as caught:
            load_motion(tmp_path / name, 100.0)
        assert words in str(caught.value), (name, str(caught.value))
    assert load_motion(tmp_path / "bytes.npz", 100.0).names == ["a", "b"]
    cols = load_motion(tmp_path / "cols.npz", 100.0)
    assert cols.names == ["a", "b"] and cols.t[-1] == pytest.approx(0.39)


def test_a_capitalised_time_column_is_the_time_and_a_joint_s_case_is_suggested(tmp_path):
    """'Time' was "no sample times" with no hint; 'Right_Shoulder_X' got 'right_shoulder_z'."""
    path = tmp_path / "case.csv"
    path.write_text("Time,a\n0,0\n0.5,0.1\n1,0.2\n")
    assert load_motion(path, 100.0).t[-1] == pytest.approx(1.0)
    from secact.errors import did_you_mean
    assert did_you_mean("Right_Shoulder_X", ["right_shoulder_z", "right_shoulder_x"]) == \
        "; did you mean 'right_shoulder_x'?"


def test_a_motion_faster_than_a_velocity_limit_gets_a_note_with_the_time_scale_that_fits():
    """A motion 5x over the elbow's velocity limit loaded with no word; the run then held the
    robot half its length. The source's summary now says so, with the time_scale to use."""
    from types import SimpleNamespace
    from secact.plugins.sources.motion import speed_notes
    model = SimpleNamespace(joint_names=["a", "b"], velocity_limit=np.array([2.0, np.inf]))
    fast = SimpleNamespace(qd=np.array([[0.0, 50.0], [-5.0, 0.0]]))
    (note,) = speed_notes(fast, model)
    assert note.startswith("the motion moves a at 5 rad/s, 2.5x its velocity limit (2 rad/s)")
    assert note.endswith("slow it with time_scale: 2.5"), note
    assert speed_notes(SimpleNamespace(qd=np.array([[1.9, 50.0]])), model) == []


def test_a_clip_none_of_whose_columns_is_a_robot_joint_is_refused(tmp_path):
    """A lab's clip names its joints J1..J4 and has a gripper column: with ``extra: drop`` every
    column is dropped, and ``missing: zero`` had filled every robot joint with its rest value:
    a motion that drives the robot from wherever it stands to rest, run with exit 0. Refused,
    naming the columns and the robot's joints, with the names map that mends it."""
    from secact.plugins.sources.motion import robot_motion_kwargs
    model = load_robot(ROBOTS / "plain_arm.urdf", derive=True)
    clip = tmp_path / "lab.csv"
    clip.write_text("time,J1,J2,gripper\n0,0.1,0.2,0\n1,0.3,0.4,0\n")
    with pytest.raises(MotionFileError) as e:
        load_motion(clip, 100.0, missing="zero", extra="drop", **robot_motion_kwargs(model))
    msg = str(e.value)
    assert msg.startswith(f"{clip}: none of its joint columns (J1, J2, gripper) is a joint of "
                          f"the robot ({', '.join(model.joint_names)})"), msg
    assert "names: {J1: ROBOT_JOINT, ...}" in msg
    # one column that is a joint: the clip loads, the rest held
    clip.write_text(f"time,J1,{model.joint_names[0]}\n0,0.1,0.2\n1,0.3,0.4\n")
    traj = load_motion(clip, 100.0, missing="zero", extra="drop", **robot_motion_kwargs(model))
    assert traj.q[-1, 0] == pytest.approx(0.4)


def test_a_text_stamp_column_and_a_second_time_column_are_left_out_with_a_note(tmp_path):
    """A lab logger writes a readable stamp beside a numeric one: the text column had been
    refused ("is not a number") with no way out but editing the file; with two time columns one
    was used unsaid and the other taken for a joint (with a hint to map it to one). Now the
    times come from the column whose name says its unit, the rest left out with a note; a
    text column with no other time column is refused saying what to add."""
    from secact.plugins.sources.recorded import read_recorded
    clip = tmp_path / "lab.csv"
    clip.write_text("timestamp,time_ms,elbow\n2025-03-04T10:00:00.000,0,0.1\n"
                    "2025-03-04T10:00:00.010,10,0.2\n2025-03-04T10:00:00.020,20,0.3\n")
    rec = read_recorded(clip)
    assert rec.names == ["elbow"] and rec.t.tolist() == pytest.approx([0.0, 0.01, 0.02])
    assert rec.notes == ["ignored column(s) 'timestamp': text ('2025-03-04T10:00:00.000'), "
                         "not numbers; the times are read from 'time_ms'"]
    clip.write_text("timestamp,time_ms,elbow\n1741082400.000,0,0.1\n1741082400.010,10,0.2\n"
                    "1741082400.020,20,0.3\n")
    rec = read_recorded(clip)
    assert rec.names == ["elbow"] and rec.t.tolist() == [0.0, 0.01, 0.02]    # exact: from ms
    assert rec.notes == ["two or more time columns (time_ms, timestamp): the times are read "
                         "from time_ms, the other(s) ignored"]
    clip.write_text("stamp,elbow\n10:00:00,0.1\n10:00:01,0.2\n10:00:02,0.3\n")
    with pytest.raises(MotionFileError, match=r"lab.csv:2: column 'stamp' holds text "
                                              r"\('10:00:00'\), not numbers, and no other column "
                                              r"gives the sample times: add a numeric time"):
        read_recorded(clip)


def test_a_prismatic_joint_recorded_in_millimetres_gets_the_hint():
    """A quill recorded in mm (150 for 0.15 m) beside joints in degrees: the degree hint needs
    every column to fit as degrees, so nothing was said. The mm reading is named now."""
    from secact.plugins.sources.motion import check_limits
    names = ["shoulder", "quill"]
    lo, hi = np.array([-2.0, 0.0]), np.array([2.0, 0.2])
    vals = np.array([[30.0, 50.0], [60.0, 150.0]])           # degrees, millimetres
    with pytest.raises(MotionFileError) as e:
        check_limits("clip.csv", names, np.array([0.0, 1.0]), vals, None, names, (lo, hi), {},
                     "rad", False, [], prismatic=["quill"])
    assert ("the values fit the ranges with quill as millimetres and the other joints as "
            "degrees: a prismatic joint is read in metres, so divide its column by 1000 in the "
            "file (and give units: deg)") in str(e.value), str(e.value)
    with pytest.raises(MotionFileError) as e:
        check_limits("clip.csv", names, np.array([0.0, 1.0]), np.array([[0.5, 50.0], [0.6, 150.0]]),
                     None, names, (lo, hi), {}, "rad", False, [], prismatic=["quill"])
    assert "with quill as millimetres: a prismatic joint is read in metres" in str(e.value)
