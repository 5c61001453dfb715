"""The robot path under attack and faults, with real processes and real LCM (udpm, ttl 0):

- >= 10,000 hostile packets on a running split graph: 0 crashes, 0 commands beyond any limit
  (acceleration included), the rogue command stream refused on both sides of the wire;
- the command source killed mid-motion: a hold (decelerated, within the acceleration limit),
  then the restarted source (a new publisher session) followed;
- a lossy link (a relay dropping 10 %): tracking goes on within the limits.

Asserted: orders of events and limits, never wall-clock latency (bench/safety_report.py prints
the latencies).
"""
from __future__ import annotations

import json
import os
import signal
import socket
import threading
import time

import numpy as np
import pytest

from secact.model import load_robot
from secact.plugins.hw_robot.hostile import (HostileSender, LossyRelay, decode_log,
                                             genuine_states, limit_violations)

import safety_split as split

MODEL = load_robot(split.ROBOT)
NAMES = MODEL.joint_names
J = {n: i for i, n in enumerate(NAMES)}
DT = 1e-3


def _stop(*procs):
    for p in procs:
        if p.poll() is None:
            p.kill()
            p.wait(timeout=10)


def test_killed_source_holds_with_a_controlled_stop_and_a_restart_is_followed(tmp_path):
    prefix = f"safety_kill_{os.getpid()}/"
    graph = split.write_graph(tmp_path, split.graph_data(duration=8.0, amplitude=0.5))
    robot = split.start(graph, ["driver", "emulator"], prefix, tmp_path / "robot.lcmlog",
                        summary=tmp_path / "robot.json")
    first = split.start(graph, ["source"], prefix, tmp_path / "first.lcmlog", duration=30.0)
    second = split.start(graph, ["source"], prefix, tmp_path / "second.lcmlog", duration=30.0,
                         gated=True)
    listener = split.Listener(prefix, "TECH_COMMAND")
    try:
        assert split.wait_for(prefix, ["ROBOT_COMMAND", "TECH_COMMAND"]), "graph did not start"
        # mid-motion: the source's sine starts when the source does (its process's own tick
        # 0), so about 1 s in the yaw moves at its fastest, up to 1.6 rad/s
        time.sleep(1.0)
        first.send_signal(signal.SIGKILL)
        first.wait(timeout=10)
        time.sleep(1.0)
        split.go(second)                     # the restart (imports done: it starts at once)
        out, err = robot.communicate(timeout=120)
    finally:
        _stop(robot, first, second)
        listener.stop()
    # The killed source is the run's only fault (it went silent without ending its run; the
    # restart, still running when the robot side ends, is not one)
    assert robot.returncode == 1, err[-2000:]
    faults = json.loads((tmp_path / "robot.json").read_text())["faults"]
    assert set(faults) == {"peer"} and len(faults["peer"]) == 1, faults
    assert f"process {socket.gethostname()}:{first.pid} running node(s) source went silent" in \
        faults["peer"][0], faults
    # Two sessions on the command channel: the killed source's and the restart's. (Their
    # times as received here: a killed process's own log loses its unflushed tail.)
    sessions = listener.sessions()
    assert len(sessions) == 2
    (_, _, t_kill), (_, t_restart, _) = sessions
    # The restart's first command as its own log has it: on a busy machine the listener (a
    # Python thread in this process) can miss the first packets, which would date the restart
    # late and count the robot's following of it as "not held".
    own = [m.utime for m in decode_log(tmp_path / "second.lcmlog", prefix, "TECH_COMMAND")
           if m.n]
    t_restart = min([t_restart, *own[:1]])
    cmds = [m for m in decode_log(tmp_path / "robot.lcmlog", prefix, "ROBOT_COMMAND") if m.n]
    assert sum(limit_violations(cmds, MODEL, DT).values()) == 0
    t = np.array([m.utime for m in cmds])
    qd = np.array([m.qd for m in cmds])
    q = np.array([m.q for m in cmds])
    speed = np.abs(qd).max(axis=1)
    # 1. moving when the source died;
    before = np.flatnonzero(t <= t_kill)
    assert speed[before[-200:]].max() > 0.1
    # 2. then a stop that ends after the source's last message; it stayed within the
    #    acceleration limit (checked above for every command: no one-tick stop);
    # (A command is stamped at its tick's start, before the bus is read: the answer to the
    # restart's first message may carry a time up to a tick before it.)
    waiting = np.flatnonzero((t < t_restart - 2000) & (speed > 0))
    rest = waiting[-1] + 1
    assert t[rest] > t_kill and np.any(speed[(t > t_kill) & (t < t[rest])] > 0)
    # 3. at rest, held, until the restarted source's first command;
    held = (t >= t[rest]) & (t < t_restart - 2000)
    why = (f"kill at {t_kill}, restart at {t_restart}, rest at {t[rest]}, "
           f"{split.summary(tmp_path / 'robot.json')}")
    assert held.sum() > 100 and np.ptp(q[held], axis=0).max() == 0, why
    # 4. then the new session is followed: the robot moves again.
    later = t > t_restart
    assert later.sum() > 500 and speed[later].max() > 0.1
    c = split.summary(tmp_path / "robot.json")
    drv = c["counters"]["driver"]
    assert drv["watchdog_hold"] >= 1 and drv["session_handover"] == 1
    assert any("held the robot" in ln for ln in c["summaries"]["driver"])


def test_hostile_packets_are_refused_and_no_limit_is_broken(tmp_path):
    prefix = f"safety_fuzz_{os.getpid()}/"
    graph = split.write_graph(tmp_path, split.graph_data(duration=9.0, watchdog_s=0.1))
    robot = split.start(graph, ["driver", "emulator"], prefix, tmp_path / "robot.lcmlog",
                        summary=tmp_path / "robot.json")
    source = split.start(graph, ["source"], prefix, tmp_path / "source.lcmlog", duration=12.0)
    try:
        assert split.wait_for(prefix, ["ROBOT_COMMAND", "TECH_COMMAND"]), "graph did not start"
        assert split.wait_following(prefix, J["torso_yaw"]), "driver does not follow the source"
        rogue = np.zeros(MODEL.dof)
        rogue[J["left_elbow_x"]] = 1.0       # the rogue's pose; the genuine source keeps it 0
        sender = HostileSender(split.UDPM_URL, prefix, NAMES,
                               ["TECH_COMMAND", "TECH_COMMAND", "ROBOT_COMMAND"], rogue,
                               noise_channels=["ROBOT_STATE"])
        sent = sender.send(12_000, duration_s=4.0)
        out, err = robot.communicate(timeout=120)
    finally:
        _stop(robot, source)
    # The rogue's commands on ROBOT_COMMAND, a channel the robot side writes, are dropped
    # before anything reads them, and the run ends as a fault saying so; nothing else faults.
    assert robot.returncode == 1, err[-2000:]
    assert "Traceback" not in err
    faults = json.loads((tmp_path / "robot.json").read_text())["faults"]
    assert set(faults) == {"bus"} and "ROBOT_COMMAND (" in faults["bus"][0], faults
    assert sum(sent.values()) >= 10_000
    assert sent["rogue"] > 1000 and sent["replay"] > 500

    cmds = decode_log(tmp_path / "robot.lcmlog", prefix, "ROBOT_COMMAND")
    assert len(cmds) > 5000
    bad = limit_violations(cmds, MODEL, DT)
    assert sum(bad.values()) == 0, bad
    # The genuine motion was followed (the yaw swings), the rogue's pose never: neither in
    # what the driver sent nor in what the robot did (the robot side refused it too).
    q = np.array([m.q for m in cmds if m.n])
    assert np.ptp(q[:, J["torso_yaw"]]) > 0.3, split.summary(tmp_path / "robot.json")
    c = split.summary(tmp_path / "robot.json")["counters"]
    assert np.abs(q[:, J["left_elbow_x"]]).max() < 1e-3, c
    meas = genuine_states(tmp_path / "robot.lcmlog", prefix)
    assert np.abs(meas[:, J["left_elbow_x"]]).max() < 0.01, c
    assert np.all(meas <= MODEL.upper + 0.05) and np.all(meas >= MODEL.lower - 0.05)

    c = split.summary(tmp_path / "robot.json")["counters"]
    drv, emu = c["driver"], c["emulator"]
    why = f"driver {drv}, emulator {emu}, sent {dict(sent)}"
    assert drv["foreign_session"] > 0 and drv["replayed"] > 0, why
    assert drv.get("session_handover", 0) == 0 and drv.get("final_clip", 0) == 0, why
    # the rogue's ROBOT_COMMANDs never reach the emulator: the bus dropped them (a channel the
    # robot side writes), so its own session rule had nothing to refuse
    assert emu.get("foreign_session", 0) == 0, why
    dropped = json.loads((tmp_path / "robot.json").read_text())["foreign_messages"]
    assert dropped.get("ROBOT_COMMAND", 0) > 10, dropped
    assert emu.get("bad_command", 0) == 0, why


def test_lossy_link_keeps_tracking_within_the_limits(tmp_path):
    pid = os.getpid()
    src, dst = f"safety_lossy_src_{pid}/", f"safety_lossy_dst_{pid}/"
    graph = split.write_graph(tmp_path, split.graph_data(duration=5.0, watchdog_s=0.1))
    relay = LossyRelay(split.UDPM_URL, src, dst, ["TECH_COMMAND"], drop=0.1).start()
    robot = split.start(graph, ["driver", "emulator"], dst, tmp_path / "robot.lcmlog",
                        summary=tmp_path / "robot.json")
    source = split.start(graph, ["source"], src, tmp_path / "source.lcmlog", duration=8.0)
    try:
        out, err = robot.communicate(timeout=120)
    finally:
        _stop(robot, source)
        relay.stop()
    assert robot.returncode == 0, err[-2000:]
    total = relay.forwarded + relay.dropped
    assert total > 1000 and 0.05 < relay.dropped / total < 0.15
    cmds = [m for m in decode_log(tmp_path / "robot.lcmlog", dst, "ROBOT_COMMAND") if m.n]
    assert sum(limit_violations(cmds, MODEL, DT).values()) == 0
    q = np.array([m.q for m in cmds])
    assert np.ptp(q[:, J["torso_yaw"]]) > 0.4          # the swing came through


def test_a_rogue_that_shadows_the_source_is_never_followed(tmp_path):
    """A rogue sending one command right after each genuine one (its own session, no forgery,
    at the genuine rate) was always the newest message on the channel: the driver, which read
    only the newest, took the genuine source for silent, handed the robot over to the rogue
    and drove the elbow to its pose. It now reads every command that came since its last
    tick: the rogue is refused as an interleaved stream, never followed, and nothing stops."""
    import lcm as _lcm
    from secact.msgs import joint_command_t
    prefix = f"safety_shadow_{os.getpid()}/"
    graph = split.write_graph(tmp_path, split.graph_data(duration=6.0, watchdog_s=0.05))
    robot = split.start(graph, ["driver", "emulator"], prefix, tmp_path / "robot.lcmlog",
                        summary=tmp_path / "robot.json")
    source = split.start(graph, ["source"], prefix, tmp_path / "source.lcmlog", duration=9.0)
    lc = _lcm.LCM(split.UDPM_URL)
    seq = [0]
    stop = threading.Event()

    def shadow(channel, data):
        m = joint_command_t.decode(data)
        if m.session == 0x5EAD0 or not m.n:
            return
        m.session, m.mac_len, m.mac = 0x5EAD0, 0, b""
        seq[0] += 1
        m.seq = seq[0]
        q = list(m.q)
        q[J["left_elbow_x"]] = 1.0
        m.q = q
        lc.publish(channel, m.encode())
    lc.subscribe(prefix + "TECH_COMMAND", shadow)

    def pump():
        while not stop.is_set():
            lc.handle_timeout(20)
    th = threading.Thread(target=pump, daemon=True)
    th.start()
    try:
        out, err = robot.communicate(timeout=120)
    finally:
        stop.set()
        _stop(robot, source)
    assert seq[0] > 1000, seq[0]
    c = split.summary(tmp_path / "robot.json")["counters"]["driver"]
    assert c.get("session_handover", 0) == 0 and c.get("foreign_session", 0) > 1000, c
    assert c.get("watchdog_hold", 0) == 0, c   # the genuine stream was seen all along
    cmds = [m for m in decode_log(tmp_path / "robot.lcmlog", prefix, "ROBOT_COMMAND") if m.n]
    q = np.array([m.q for m in cmds])
    assert np.abs(q[:, J["left_elbow_x"]]).max() < 1e-3
    assert np.ptp(q[:, J["torso_yaw"]]) > 0.3      # the genuine motion was followed
