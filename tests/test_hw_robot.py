"""SIMON driver and emulator: limits, watchdog, e-stop, start-up ramp, malformed packets, the
hold + push baseline. Real LCM (memq), real exudyn simulation, lockstep unless the test is
about wall time."""
from __future__ import annotations

import re
import types
from pathlib import Path

import lcm
import numpy as np
import pytest
import yaml

from secact import hookimpl
from secact.errors import ConfigError
from secact.graph import load_graph
from secact.host import Host
from secact.model import load_robot
from secact.msgs import external_force_t, joint_command_t, joint_state_t
from secact.node import Node
from secact.records import NodeType
from secact.scheduler import Runner, RuntimeFault

REPO = Path(__file__).resolve().parent.parent
ROBOT = REPO / "configs" / "robots" / "simon.yaml"
HOLD_PUSH = REPO / "configs" / "hold_push.yaml"
MODEL = load_robot(ROBOT)
NAMES = MODEL.joint_names
J = {n: i for i, n in enumerate(NAMES)}
DT = 1e-3


def simon_graph(command_params=None, driver_params=None, emulator_params=None, duration=0.5,
                extra_nodes=None, estop=None, mode="lockstep", source="script"):
    """A driver + emulator graph fed by ``robot_command_script`` (or ``hold``)."""
    nodes = {}
    if source == "script":
        nodes["source"] = {"type": "robot_command_script", "params": command_params or {},
                           "outputs": {"command": "CMD"}}
        driver_inputs = {"command": "CMD"}
    else:
        nodes["source"] = {"type": "hold", "outputs": {"motion": "CMD"}}
        driver_inputs = {"motion": "CMD"}
    if estop is not None:
        nodes["estop"] = {"type": "robot_estop_switch", "params": estop,
                          "outputs": {"estop": "ESTOP"}}
        driver_inputs["estop"] = "ESTOP"
    driver_inputs["robot_state"] = "SIMON_STATE"
    nodes["driver"] = {"type": "robot_driver", "params": driver_params or {},
                       "inputs": driver_inputs,
                       "outputs": {"robot_command": "SIMON_COMMAND", "state": "MEASURED"}}
    nodes["emulator"] = {"type": "robot_emulator", "params": emulator_params or {},
                         "inputs": {"command": {"channel": "SIMON_COMMAND", "delay": 1}},
                         "outputs": {"state": "SIMON_STATE", "truth": "SIMON_PUSH_TRUTH"}}
    nodes.update(extra_nodes or {})
    return {"name": "simon_test", "duration": duration,
            "clock": {"mode": mode, "rate_hz": 1000, "timeout_s": 5},
            "defaults": {"robot": str(ROBOT), "simulator": "exudyn"}, "nodes": nodes}


def run(tmp_path, data, registry=None, name="run"):
    """Write ``data`` as a graph, run it recording to tmp_path; return (result, log)."""
    registry = registry or Host().registry
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data))
    graph = load_graph(path, registry)
    log = tmp_path / f"{name}.lcmlog"
    result = Runner(graph, registry, record=str(log)).run()
    return result, log


TYPES = {"SIMON_COMMAND": joint_command_t, "CMD": joint_command_t, "SIMON_STATE": joint_state_t,
         "MEASURED": joint_state_t, "SIMON_PUSH_TRUTH": external_force_t}


def messages(log, channel, prefix=""):
    """Decoded messages of one channel of a log, in order."""
    out = []
    for ev in lcm.EventLog(str(log), "r"):
        if ev.channel == prefix + channel:
            out.append(TYPES[channel].decode(ev.data))
    return out


def commands(log):
    """(ticks, q, qd) arrays of what reached the robot (non-empty commands) while the graph ran;
    the driver's final hold on stop (tick = last tick + 1) is checked separately."""
    last = max(m.tick for m in messages(log, "SIMON_STATE"))
    msgs = [m for m in messages(log, "SIMON_COMMAND") if m.n and m.tick <= last]
    return (np.array([m.tick for m in msgs]), np.array([m.q for m in msgs]),
            np.array([m.qd for m in msgs]))


def assert_within_limits(q, qd, speed=1.0, holds=()):
    """Every command inside the range, under the velocity and acceleration limits.

    ``holds``: row indices where a hold began; a hold freezes the command at once (that is its
    point), so the step into it is exempt from the acceleration limit."""
    assert np.all(np.isfinite(q)) and np.all(np.isfinite(qd))
    assert np.all(q >= MODEL.lower - 1e-12) and np.all(q <= MODEL.upper + 1e-12)
    vmax = MODEL.velocity_limit * speed
    assert np.all(np.abs(qd) <= vmax + 1e-9)
    assert np.all(np.abs(np.diff(q, axis=0)) / DT <= vmax + 1e-6)
    acc = np.abs(np.diff(qd, axis=0)) / DT
    keep = np.ones(len(acc), dtype=bool)
    keep[[i - 1 for i in holds if i > 0]] = False
    assert np.all(acc[keep] <= MODEL.acceleration_limit + 1e-6)


# ---------------------------------------------------------------- limits


def test_commands_beyond_limits_never_reach_the_robot(tmp_path):
    faults = [
        {"at": 0.05, "kind": "beyond_limit", "joint": "torso_pitch", "value": 0.65, "ticks": 450},
        {"at": 0.55, "kind": "out_of_range", "joint": "left_elbow_x", "value": 7.0, "ticks": 5},
        {"at": 0.60, "kind": "nan", "joint": "torso_yaw", "ticks": 3},
        {"at": 0.65, "kind": "gains", "ticks": 2},
    ]
    # A sine twice beyond the elbow's velocity limit (0.6 rad at 2 Hz = 7.5 rad/s > 3.5),
    # starting where the robot is (no start-up ramp).
    params = {"pose": {"left_elbow_x": 1.2},
              "sine": {"joint": "left_elbow_x", "amplitude": 0.6, "frequency_hz": 2.0},
              "faults": faults}
    data = simon_graph(params, emulator_params={"initial_pose": {"left_elbow_x": 1.2}},
                       duration=0.8)
    result, log = run(tmp_path, data)
    c = result.counters["driver"]
    assert c["clamped_position"] == 450
    assert c["out_of_range"] == 5 and c["nan_rejected"] == 3
    # held on them mid-run: the run's fault (it had ended tracking again, exit 0)
    (why,) = result.faults["driver"]
    assert why.startswith("the driver rejected 3 NaN/inf and 5 far-beyond-a-limit command(s) "
                          "during the run (joints: left_elbow_x, torso_yaw;"), why
    assert c["gains_ignored"] == 2
    assert c["rate_limited"] > 100
    assert c.get("final_clip", 0) == 0
    ticks, q, qd = commands(log)
    assert len(ticks) == 800
    # Holds included: a hold is a controlled stop within the acceleration limit.
    assert_within_limits(q, qd)
    # The clamped target: torso pitch went to its upper limit (not to 0.65), gently.
    assert q[:, J["torso_pitch"]].max() == pytest.approx(MODEL.upper[J["torso_pitch"]], abs=1e-4)
    # During the rejected commands the robot is stopped: the speed only falls, to zero.
    held = (ticks >= 550) & (ticks < 555)
    speed = np.abs(qd[held])
    assert np.all(np.diff(speed, axis=0) <= 1e-12)
    assert c["holds"] == 2 and c["braking_ticks"] > 0
    # Per joint: the elbow was the joint out of range, the yaw the NaN.
    assert c["out_of_range:left_elbow_x"] == 5 and c["nan_rejected:torso_yaw"] == 3
    assert c["clamped_position:torso_pitch"] == 450
    # The robot's own pose stays inside the range too, up to the stiff servo's overshoot when
    # the command brakes onto the limit at full speed.
    meas = np.array([m.q for m in messages(log, "SIMON_STATE")])
    assert np.all(meas <= MODEL.upper + np.radians(1.0))
    # The emulator (robot side) never saw anything bad.
    assert result.counters["emulator"].get("bad_command", 0) == 0


def test_torque_feedforward_is_clamped(tmp_path):
    class Heavy(Node):
        def tick(self, k, inputs):
            from secact.msgtools import joint_command
            tau = np.zeros(MODEL.dof)
            tau[J["torso_pitch"]] = 400.0    # effort limit 300 N m, within reject_factor
            return {"command": joint_command(NAMES, np.zeros(MODEL.dof), tau_ff=tau)}

    reg = _registry_with("heavy", Heavy, outputs={"command": joint_command_t})
    data = simon_graph(duration=0.05)
    data["nodes"]["source"] = {"type": "heavy", "outputs": {"command": "CMD"}}
    result, log = run(tmp_path, data, reg)
    assert result.counters["driver"]["clamped_torque"] == 50
    sent = [m for m in messages(log, "SIMON_COMMAND") if m.n]
    assert max(abs(m.tau_ff[J["torso_pitch"]]) for m in sent) == pytest.approx(300.0)


# ---------------------------------------------------------------- watchdog


def test_watchdog_holds_when_the_command_source_dies(tmp_path):
    """Realtime (wall-clock watchdog): the source stops publishing after 0.15 s. Asserted: the
    order of events (last command, hold, controlled stop, rest), not the latency (that is a
    figure of bench/safety_report.py)."""
    params = {"sine": {"joint": "torso_yaw", "amplitude": 0.2, "frequency_hz": 1.0},
              "stop_after_s": 0.15}
    # 0.6 s: on a loaded machine a realtime run skips ticks after overruns, and the hold must
    # still last > 100 ticks that ran
    data = simon_graph(params, duration=0.6, mode="realtime")
    result, log = run(tmp_path, data)
    c = result.counters["driver"]
    assert c["watchdog_hold"] >= 1 and c["held_ticks"] > 100
    assert "held the robot" in "\n".join(result.summaries["driver"])
    last = messages(log, "CMD")[-1].utime
    sent = [m for m in messages(log, "SIMON_COMMAND") if m.n]
    qd = np.array([m.qd for m in sent])
    q = np.array([m.q for m in sent])
    moving = np.abs(qd).max(axis=1) > 0
    # Moving while the source ran; the last moving command came after the source's last.
    assert moving[0:100].any()
    i_rest = int(np.flatnonzero(moving)[-1]) + 1
    assert sent[i_rest].utime > last
    # From the hold on: the speed only falls (within the acceleration limit), then the pose
    # stays exactly where the stop ended.
    assert_within_limits(q, qd)
    assert len(sent) - i_rest > 100
    assert np.ptp(q[i_rest:], axis=0).max() == 0
    # The robot itself has come to rest at the held pose.
    meas = [m for m in messages(log, "SIMON_STATE") if m.utime > last + 150_000]
    assert meas and np.abs(meas[-1].qd).max() < 0.02
    assert np.abs(np.array(meas[-1].q) - q[-1]).max() < np.radians(0.2)


def test_driver_side_delay_binding_sends_the_hold_command_first(tmp_path):
    """Bound the other way round (driver reads robot_state with delay 1, emulator reads the
    command at once), the driver knows no pose at tick 0 and sends the empty hold command."""
    data = simon_graph({"pose": {"torso_yaw": 0.1}}, duration=0.1)
    data["nodes"]["driver"]["inputs"]["robot_state"] = {"channel": "SIMON_STATE", "delay": 1}
    data["nodes"]["emulator"]["inputs"]["command"] = "SIMON_COMMAND"
    result, log = run(tmp_path, data)
    sent = messages(log, "SIMON_COMMAND")
    # (The last is the final hold on stop: empty, "hold where you are", if still moving.)
    assert sent[0].n == 0 and all(m.n == 16 for m in sent[1:-1]) and sent[-1].n in (0, 16)
    assert result.counters["emulator"]["hold_requests"] == 1
    assert len(messages(log, "MEASURED")) == 99   # from tick 1, once a state is known
    ticks, q, qd = commands(log)
    assert_within_limits(q, qd, speed=0.5)


def test_watchdog_math_in_graph_time():
    """Lockstep graphs cannot lose a message (the scheduler waits), so the graph-time watchdog
    is checked on the node directly: no new command for 20 ticks -> hold on tick 21."""
    drv, emu_state = _bare_driver()
    from secact.msgtools import joint_command
    cmd = joint_command(NAMES, np.zeros(MODEL.dof))
    cmd.tick = 0
    for k in range(60):
        st = emu_state(k)
        if k < 10:
            cmd = joint_command(NAMES, np.zeros(MODEL.dof))
            cmd.tick, cmd.session, cmd.seq = k, 5, k + 1
        out = drv.tick(k, {"command": cmd, "robot_state": st, "motion": None, "estop": None})
        if k == 9 + 20:
            assert drv.mode == "track"
        if k == 9 + 21:
            assert drv.mode == "hold" and drv.ctx.counters["watchdog_hold"] == 1
    assert out["robot_command"].n == MODEL.dof
    assert drv.watchdog_latency == [pytest.approx(0.021)]


# ---------------------------------------------------------------- e-stop


def test_estop_holds_within_one_tick(tmp_path):
    params = {"sine": {"joint": "torso_yaw", "amplitude": 0.3, "frequency_hz": 1.0}}
    data = simon_graph(params, duration=0.4, estop={"press_at_s": 0.2, "release_at_s": 0.3})
    result, log = run(tmp_path, data)
    assert result.counters["driver"]["estop"] == 1
    ticks, q, qd = commands(log)
    k = int(np.flatnonzero(ticks == 200)[0])
    y = J["torso_yaw"]
    # Moving right up to the press ...
    assert abs(qd[k - 1, y]) > 0.5
    # ... braking from the very tick the e-stop arrives, at the acceleration limit (a
    # controlled stop), then held, and it stays latched after the release.
    a_dt = MODEL.acceleration_limit[y] * DT
    assert abs(qd[k, y]) == pytest.approx(abs(qd[k - 1, y]) - a_dt, abs=1e-9)
    n_stop = int(np.ceil(abs(qd[k - 1, y]) / a_dt - 1e-9))
    rest = k + int(np.flatnonzero(np.abs(qd[k:]).max(axis=1) == 0)[0])
    assert rest - k == n_stop - 1   # the tick of the press already brakes
    assert np.all(qd[rest:] == 0) and np.all(q[rest:] == q[rest])
    assert_within_limits(q, qd)
    assert "e-stop" in "\n".join(result.summaries["driver"])


def test_estop_without_latch_resumes_smoothly(tmp_path):
    params = {"sine": {"joint": "torso_yaw", "amplitude": 0.3, "frequency_hz": 1.0}}
    data = simon_graph(params, duration=0.5, driver_params={"estop_latch": False},
                       estop={"press_at_s": 0.2, "release_at_s": 0.3})
    result, log = run(tmp_path, data)
    c = result.counters["driver"]
    assert c["estop"] == 1 and c["estop_released"] == 1 and c["resumed"] == 1
    ticks, q, qd = commands(log)
    assert_within_limits(q, qd)
    assert np.any(qd[ticks > 300, J["torso_yaw"]] != 0)


# ---------------------------------------------------------------- start-up


def test_startup_far_from_the_first_command_ramps_within_the_velocity_limit(tmp_path):
    start = {"torso_yaw": -1.0, "torso_pitch": 0.4, "left_elbow_x": 1.5, "right_shoulder_x": 1.0}
    data = simon_graph({}, emulator_params={"initial_pose": start}, duration=1.6)
    result, log = run(tmp_path, data)
    ticks, q, qd = commands(log)
    meas = np.array([m.q for m in messages(log, "SIMON_STATE")])
    q0 = np.zeros(MODEL.dof)
    for name, v in start.items():
        q0[J[name]] = v
    res = 2 * np.pi / 2 ** 18
    # No jump: the first command is the robot's measured pose (quantised, one count of
    # encoder jitter) plus one tick of acceleration.
    assert np.all(np.abs(q[0] - q0) <= 2 * res + MODEL.acceleration_limit * DT * DT + 1e-12)
    speed = 0.5  # the driver's default start-up speed
    assert_within_limits(q, qd, speed)
    # The robot itself moves within its velocity limit as well (its servo may briefly run a
    # little faster than the ramp while it catches up).
    meas_qd = np.diff(meas, axis=0) / DT
    assert np.all(np.abs(meas_qd) <= MODEL.velocity_limit)
    assert np.all(np.abs(meas_qd) <= MODEL.velocity_limit * speed * 1.25 + 0.05)
    assert result.counters["driver"]["startup_ramp"] > 500
    # And it gets there: the yaw needs 1 rad at 1 rad/s.
    assert np.abs(meas[-1]).max() < np.radians(0.1)


# ---------------------------------------------------------------- malformed packets


class GarbageNode(Node):
    """Publishes raw non-LCM bytes on the command channels for some ticks (a broken sender)."""

    def start(self):
        from secact.bus import open_lcm
        self.lc = open_lcm("memq://")

    def tick(self, k, inputs):
        if 100 <= k < 110:
            self.lc.publish("CMD", b"\x00garbage, not a joint_command_t" * 3)
            self.lc.publish("SIMON_COMMAND", b"\xff\xfe truncated")
            self.ctx.counters["garbage_sent"] += 1
        return {}


def _registry_with(name, cls, outputs=None, kind="source"):
    from secact.records import PortSpec
    mod = types.ModuleType(f"test_{name}")

    @hookimpl
    def secact_node_types():
        return [NodeType(name, cls, kind, {"type": "object"},
                         outputs={p: PortSpec(t) for p, t in (outputs or {}).items()})]

    mod.secact_node_types = secact_node_types
    return Host(extra_plugins=[(f"test_{name}", mod)]).registry


def test_malformed_packets_are_counted_and_ignored(tmp_path):
    reg = _registry_with("garbage", GarbageNode, kind="sink")
    faults = [{"at": 0.2, "kind": "wrong_size", "ticks": 5},
              {"at": 0.25, "kind": "wrong_names", "ticks": 3}]
    params = {"sine": {"joint": "torso_yaw", "amplitude": 0.1, "frequency_hz": 1.0},
              "faults": faults}
    data = simon_graph(params, duration=0.4, extra_nodes={"garbage": {"type": "garbage"}})
    result, log = run(tmp_path, data, reg)
    c = result.counters["driver"]
    # Raw bytes never decode: the bus counts them per channel and drops them.
    assert result.decode_errors.get("CMD") == 10
    assert result.decode_errors.get("SIMON_COMMAND") == 10
    # Wrong size and wrong joint names: counted by the driver and ignored (shorter than the
    # watchdog, so the robot keeps following the last good command without a hold).
    assert c["malformed"] == 8
    assert c.get("holds", 0) == 0 and c.get("watchdog_hold", 0) == 0
    ticks, q, qd = commands(log)
    assert len(ticks) == 400 and list(ticks) == list(range(400))
    assert_within_limits(q, qd)
    assert result.counters["emulator"].get("bad_command", 0) == 0


def test_malformed_commands_longer_than_the_watchdog_hold(tmp_path):
    faults = [{"at": 0.1, "kind": "wrong_size", "ticks": 50}]
    result, log = run(tmp_path, simon_graph({"faults": faults}, duration=0.2))
    c = result.counters["driver"]
    assert c["malformed"] == 50 and c["watchdog_hold"] == 1 and c["resumed"] == 1
    assert not result.faults, result.faults   # the stream came back: a glitch, not a fault


@pytest.mark.parametrize("kind", ["wrong_size", "wrong_names"])
def test_a_command_stream_that_goes_bad_to_the_end_is_a_fault_not_a_watchdog_end(tmp_path,
                                                                                     kind):
    """A technique that dropped a joint from tick 50 on: every command after was ignored, the
    watchdog held the robot, and the run ended with exit 0, as if its commands had stopped at
    the end. Commands that keep coming and cannot be used are a fault."""
    faults = [{"at": 0.05, "kind": kind, "ticks": 1000}]
    result, log = run(tmp_path, simon_graph({"faults": faults}, duration=0.3))
    c = result.counters["driver"]
    assert c["malformed"] >= 240 and c["watchdog_hold"] == 1, c
    (why,) = result.faults["driver"]
    assert why.startswith("driver ended holding: the ") and "after the last valid one were " \
        "ignored (the last: " in why and "robot 'simon' in the robot's order" in why, why


def test_emulator_holds_on_a_bad_robot_command(tmp_path):
    """The robot side is defensive too: a wrong-size command on SIMON_COMMAND is not applied."""
    class BadRobotCommand(Node):
        def tick(self, k, inputs):
            from secact.msgtools import joint_command
            names = NAMES if k < 50 else NAMES[:3]
            return {"command": joint_command(names, np.full(len(names), 0.1))}

    reg = _registry_with("badcmd", BadRobotCommand, outputs={"command": joint_command_t})
    data = {"name": "robot_side", "duration": 0.1, "clock": {"mode": "lockstep"},
            "defaults": {"robot": str(ROBOT), "simulator": "exudyn"},
            "nodes": {"src": {"type": "badcmd", "outputs": {"command": "SIMON_COMMAND"}},
                      "emulator": {"type": "robot_emulator",
                                   "inputs": {"command": {"channel": "SIMON_COMMAND",
                                                          "delay": 1}},
                                   "outputs": {"state": "SIMON_STATE",
                                               "truth": "SIMON_PUSH_TRUTH"}}}}
    result, log = run(tmp_path, data, reg)
    # Ticks 50..98 arrive (the one of tick 99 would be applied after the run).
    assert result.counters["emulator"]["bad_command"] == 49


# ---------------------------------------------------------------- the baseline push


def test_hold_push_torso_deflects_a_few_degrees_and_damps(tmp_path):
    from secact.plugins.hw_robot.analysis import push_response, push_window, read_log
    registry = Host().registry
    graph = load_graph(HOLD_PUSH, registry, [])
    log = tmp_path / "hold_push.lcmlog"
    result = Runner(graph, registry, record=str(log), duration=1.3).run()
    assert result.counters["driver"].get("holds", 0) == 0
    t, names, q, qd, tau, (tt, ff) = read_log(log, "SIMON_STATE", "SIMON_PUSH_TRUTH")
    t0, t1 = push_window(tt, ff)
    assert t0 == pytest.approx(0.5, abs=2e-3) and t1 == pytest.approx(0.65, abs=2e-3)
    r = push_response(t, q[:, names.index("torso_pitch")], t0, t1, "torso_pitch")
    # The paper's baseline: "the torso deflects a maximum of four degrees ... damped after one
    # oscillation"; a backward push leans the torso back (negative pitch).
    assert -4.5 < r.peak_deg < -2.0
    assert r.oscillations <= 1.0
    assert r.damp_time < 0.4
    # Still: no other joint noticeably affected.
    others = [i for i, n in enumerate(names) if n != "torso_pitch"]
    assert np.degrees(np.abs(q[:, others]).max()) < 0.5
    # Ground truth: J^T F of a backward push 0.40 m above the pitch axis is -0.4 |F| there.
    truth = messages(log, "SIMON_PUSH_TRUTH")
    peak = max(truth, key=lambda m: m.wrenches[0].force[0] ** 2 if m.n_wrenches else 0)
    assert peak.wrenches[0].link == "torso" and peak.confidence == 1.0
    f = np.linalg.norm(peak.wrenches[0].force)
    assert f == pytest.approx(800.0, rel=1e-3)
    tau_pitch = peak.tau_ext[names.index("torso_pitch")]
    assert tau_pitch == pytest.approx(-0.4 * f, rel=0.05)
    # Torque sensors see the push: the pitch joint torque reaches the effort limit.
    assert np.abs(tau[:, names.index("torso_pitch")]).max() > 250


# ---------------------------------------------------------------- config checks, loops


def test_bad_push_link_is_a_graph_error(tmp_path):
    from secact.errors import ConfigErrors
    data = simon_graph({}, emulator_params={"pushes": [
        {"link": "tors", "direction": [1, 0, 0], "force": 10, "start": 0, "duration": 0.1}]})
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigErrors) as err:
        load_graph(path, Host().registry)
    assert "no link 'tors'" in str(err.value) and "pushes" in str(err.value)


def test_driver_declares_the_hardware_loop():
    drv, _ = _bare_driver()
    loops = drv.control_loops()
    assert len(loops) == 1
    loop = loops[0]
    assert loop.kind == "hardware" and loop.delay_ticks >= 1
    assert np.array_equal(loop.kp, MODEL.hw_kp) and np.array_equal(loop.rotor_inertia,
                                                                    MODEL.rotor_inertia)


def test_push_profiles():
    from secact.plugins.hw_robot.pushes import Push
    base = dict(link="torso", point=(0, 0, 0), direction=(1, 0, 0), force=100.0, start=1.0,
                duration=0.2)
    step, sine, ramp = (Push(profile=p, **base) for p in ("step", "half_sine", "ramp"))
    assert step.magnitude(0.99) == 0 and step.magnitude(1.0) == 100 and step.magnitude(1.2) == 0
    assert sine.magnitude(1.1) == pytest.approx(100) and sine.magnitude(1.0) == 0
    assert ramp.magnitude(1.1) == pytest.approx(50)


def test_limiter_brakes_onto_the_target_without_overshoot():
    from secact.plugins.hw_robot.limiter import JointLimiter
    lim = JointLimiter([-3], [3], [2.0], [15.0], [100], DT)
    lim.reset([0.0])
    qs, vs = [], []
    for _ in range(2000):
        q, v = lim.step(np.array([1.0]), np.array([0.0]))
        qs.append(q[0])
        vs.append(v[0])
    qs, vs = np.array(qs), np.array(vs)
    assert qs.max() <= 1.0 + 1e-12 and qs[-1] == pytest.approx(1.0, abs=1e-9)
    assert np.abs(vs).max() <= 2.0 + 1e-12
    assert np.abs(np.diff(vs)).max() / DT <= 15.0 + 1e-6


def _bare_driver():
    """A driver node outside a graph (for graph-time checks) and a state-message factory."""
    from secact.msgtools import joint_state
    from secact.node import NodeContext
    from secact.plugins.hw_robot.driver import RobotDriver
    from secact.graph import fill_defaults
    ctx = NodeContext("driver", "bare", 1000.0, REPO, robot_loader=lambda: MODEL)
    drv = RobotDriver(ctx, fill_defaults(RobotDriver.SCHEMA, {}))
    drv.start()

    def state(k):
        m = joint_state(NAMES, np.zeros(MODEL.dof))
        m.tick = k
        return m

    return drv, state


def test_stop_sends_a_final_hold_command(tmp_path):
    """When the run ends the driver's last command freezes the pose last sent at zero
    velocity, so the robot is held, not left to its own watchdog."""
    result, log = run(tmp_path, simon_graph(duration=0.3))
    sent = [m for m in messages(log, "SIMON_COMMAND") if m.n]
    last_state = max(m.tick for m in messages(log, "SIMON_STATE"))
    final, before = sent[-1], sent[-2]
    assert final.tick == last_state + 1
    assert list(final.q) == list(before.q) and not any(final.qd)
    assert result.counters["driver"]["final_hold"] == 1


def test_driver_wiring_needs_exactly_one_command_input(tmp_path):
    data = simon_graph(duration=0.1)
    data["nodes"]["driver"]["inputs"]["motion"] = "CMD"   # now both command and motion
    path = tmp_path / "both.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=r"nodes\.driver\.inputs: bind exactly one of"):
        load_graph(path, Host().registry)


def test_simon_names_are_the_robot_agnostic_nodes(registry):
    """Graphs written for SIMON keep working: ``simon_*`` are the ``robot_*`` node types."""
    for robot_name, simon_name in (("robot_driver", "simon_driver"),
                                   ("robot_emulator", "simon_emulator"),
                                   ("robot_command_script", "simon_command_script"),
                                   ("robot_estop_switch", "simon_estop_switch")):
        robot, simon = registry.node_types[robot_name], registry.node_types[simon_name]
        assert simon.cls is robot.cls
        assert simon.params_schema == robot.params_schema
        assert set(simon.inputs) == set(robot.inputs) and set(simon.outputs) == set(robot.outputs)


@pytest.mark.parametrize("key, text, why", [
    ("force", ".nan", "NaN is not a valid value"), ("start", ".nan", "NaN is not a valid value"),
    ("duration", ".inf", "an infinite value is not valid here"),
    ("force", "1.0e300", "1e\\+300 is too large to be meant")])
def test_a_push_file_with_nan_infinity_or_a_typo_s_magnitude_is_refused_at_its_key(
        tmp_path, key, text, why):
    """A schema bound never rejects NaN (every comparison with it is false): a push file's NaN
    diverged the simulation, or left the push silently unapplied, with exit 0; the push files
    share the graphs' walk (:func:`secact.yamlsrc.bad_values`), so a 1e300 N push is refused
    as a graph's 1e300 is."""
    from secact.plugins.hw_robot.pushes import load_push_file
    entry = {"link": "torso", "force": 10, "direction": [1, 0, 0], "start": 0.1, "duration": 0.1}
    entry[key] = "@"
    (tmp_path / "p.yaml").write_text("pushes:\n  - " + yaml.safe_dump(entry, default_flow_style=True)
                                     .replace("'@'", text))
    with pytest.raises(ValueError, match=rf"p.yaml: pushes\.0\.{key}: {why}"):
        load_push_file(tmp_path / "p.yaml")


def test_a_push_after_the_run_s_end_is_said_never_applied(tmp_path):
    pushes = [{"link": "torso", "force": 50, "direction": [1, 0, 0], "start": 0.05,
               "duration": 0.02}, {"link": "torso", "force": 50, "direction": [1, 0, 0],
                                   "start": 5.0, "duration": 0.1}]
    result, _ = run(tmp_path, simon_graph({}, emulator_params={"pushes": pushes}, duration=0.1))
    lines = [ln for ln in result.format().splitlines() if "scripted" in ln or "t = " in ln]
    assert any("t = 5 .. 5.1 s -- never applied: it starts after the run's end (0.1 s)" in ln
               for ln in lines), lines
    assert not any("t = 0.05 .. 0.07 s --" in ln for ln in lines), lines


@pytest.mark.parametrize("force, trips", [(3000.0, True), (800.0, False)])
def test_a_robot_that_does_not_follow_is_held_where_it_is_and_the_run_faults(tmp_path, force,
                                                                            trips):
    """A joint pushed (or sagging) far from what it is sent, beyond its torque, for longer than
    following_error_s is a robot that does not follow: the driver holds it where it is (the
    command jumps to the measured pose, so its motors stop fighting) and the run ends as a
    fault. A collapsing humanoid had run to its stop with exit 0 and a "secondary motion" of
    its collapse. The paper's push (800 N, the torso gives 4 deg) stays a push."""
    pushes = [{"link": "torso", "force": force, "point": [0.125, 0.0, 0.40],
               "direction": [1, 0, 0], "start": 0.05, "duration": 0.5}]
    result, log = run(tmp_path, simon_graph(
        {}, driver_params={"following_error": 0.2, "following_error_s": 0.05},
        emulator_params={"pushes": pushes}, duration=0.7))
    faults = result.faults.get("driver", [])
    assert bool(faults) is trips, result.format()
    assert result.counters["driver"].get("following_error", 0) == int(trips)
    if not trips:
        return
    assert "following error: torso_pitch" in faults[0] and "did not follow" in faults[0]
    state = {m.tick: m for m in messages(log, "SIMON_STATE")}
    ticks, q, _ = commands(log)
    j = J["torso_pitch"]
    # where it tripped: the first command far from the script's pose (0), which is the
    # robot's own measured pose there (pushed past its stop: the range's end, nothing beyond
    # the range leaves the driver); held there from then on
    far = np.flatnonzero(np.abs(q[:, j]) > 0.1)
    assert far.size, "the hold never moved the command to the robot's pose"
    first = int(far[0])
    measured = np.clip(state[int(ticks[first]) - 1].q[j], MODEL.lower[j], MODEL.upper[j])
    assert abs(q[first, j] - measured) < 0.02
    assert np.ptp(q[first:, j]) < 1e-9


def test_the_startup_ramp_has_a_speed_cap_of_its_own_whatever_the_limits_say(tmp_path):
    """Placeholder limits (1000 rad/s) made the start-up ramp, half the velocity limit, a jump.
    The ramp also keeps under startup_speed_max: here SIMON's limits (0.5 x 3 rad/s) against a
    cap of 0.3 rad/s, so the elbow's 1.5 rad takes 5 s, not 1."""
    start = {"left_elbow_x": 1.5}
    data = simon_graph({}, driver_params={"startup_speed_max": 0.3},
                       emulator_params={"initial_pose": start}, duration=1.0)
    result, log = run(tmp_path, data)
    ticks, q, qd = commands(log)
    j = J["left_elbow_x"]
    speed = np.abs(np.diff(q[:, j])) / DT
    assert speed.max() <= 0.3 + 1e-6, speed.max()
    assert speed.max() > 0.29            # it does ramp, at the cap
    assert 1.5 - 0.3 * 1.0 - 0.02 < q[-1, j] < 1.5 - 0.3 * 1.0 + 0.05


def test_a_command_run_into_a_position_limit_is_braked_within_the_acceleration_limit(tmp_path):
    """A sine that swings the left elbow past its lower limit: the target is clamped at the
    limit while its velocity still points past it, and the output arrived at 1.5 rad/s and
    stopped in one tick (1302 rad/s^2 against 40). It now brakes on the stopping curve before
    the limit: no command beyond any limit, the acceleration included."""
    from secact.plugins.hw_robot.hostile import limit_violations
    data = simon_graph({"sine": {"joint": "left_elbow_x", "amplitude": 0.5,
                                 "frequency_hz": 0.5}}, duration=2.0)
    result, log = run(tmp_path, data)
    cmds = [m for m in messages(log, "SIMON_COMMAND") if m.n]
    bad = limit_violations(cmds, MODEL, DT)
    assert not any(bad.values()), bad
    q = np.array([m.q for m in cmds])[:, J["left_elbow_x"]]
    assert q.min() == pytest.approx(MODEL.lower[J["left_elbow_x"]], abs=1e-3)  # it got there


def test_a_robot_state_whose_tick_goes_back_is_not_trusted_the_robot_is_held_and_it_faults():
    """Another robot's bridge on the same bus (ticks 1e9 + k) interleaved with this robot's
    (ticks k): its pose had been taken for this robot's and commanded. A state whose tick goes
    back is now ignored, the driver holds at the pose it last sent (never a pose it has not
    seen from its own robot) and the run ends as a fault naming a second stream."""
    from secact.msgtools import joint_command, joint_state
    drv, _ = _bare_driver()

    def state(k, q):
        m = joint_state(NAMES, q)
        m.tick = k
        return m
    own, other = np.zeros(MODEL.dof), np.zeros(MODEL.dof)
    other[J["left_elbow_x"]] = 1.0
    cmd = joint_command(NAMES, np.zeros(MODEL.dof))
    cmd.session, cmd.seq = 7, 0
    sent = []
    for k in range(40):
        cmd = joint_command(NAMES, np.zeros(MODEL.dof))
        cmd.session, cmd.seq, cmd.tick = 7, k + 1, k
        msg = state(10 ** 9 + k, other) if k >= 20 and k % 2 else state(k, own)
        out = drv.tick(k, {"robot_state": msg, "command": cmd})
        sent.append(list(out["robot_command"].q))
    sent = np.array(sent)
    assert np.abs(sent[:, J["left_elbow_x"]]).max() < 1e-9   # never the other robot's pose
    assert drv.ctx.counters["state_tick_back"] > 5
    drv.stop()
    assert drv.ctx.faults and "tick went back" in drv.ctx.faults[0] \
        and "channel_prefix" in drv.ctx.faults[0]
    assert drv.mode == "hold" or drv.hold_reason.startswith("robot state untrusted")


def test_a_robot_side_that_never_got_a_command_or_lost_its_robot_ends_as_a_fault(tmp_path):
    """Both ended with exit 0: a robot side whose technique side never came (0 ticks tracking),
    and a driver whose robot stopped sending its state (the bridge killed)."""
    from secact.msgtools import joint_command
    drv, state = _bare_driver()
    for k in range(30):
        drv.tick(k, {"robot_state": state(k)})
    drv.stop()
    assert any("got no command in the whole run" in f for f in drv.ctx.faults), drv.ctx.faults
    drv, state = _bare_driver()
    for k in range(100):   # commanded, then the state stops at tick 50 (timeout 20 ms)
        cmd = joint_command(NAMES, np.zeros(MODEL.dof))
        cmd.session, cmd.seq, cmd.tick = 3, k + 1, k
        drv.tick(k, {"robot_state": state(k) if k < 50 else None, "command": cmd})
    drv.stop()
    assert any("the robot state stopped coming" in f for f in drv.ctx.faults), drv.ctx.faults
    assert not any("no command" in f for f in drv.ctx.faults)


def test_a_sender_that_cannot_drive_the_robot_does_not_lock_the_valid_one_out():
    """A mis-wired sender (the joint names reversed) heard first claimed the session before
    its names were checked, and the valid technique was then refused as an interleaved
    stream for the whole run."""
    from secact.msgtools import joint_command
    drv, state = _bare_driver()
    for k in range(60):
        bad = joint_command(NAMES[::-1], np.zeros(MODEL.dof))
        bad.session, bad.seq, bad.tick = 0xBAD, k + 1, k
        good = joint_command(NAMES, np.zeros(MODEL.dof))
        good.session, good.seq, good.tick = 0x600D, k + 1, k
        drv.tick(k, {"robot_state": state(k), "command": [bad] if k < 10 else [bad, good]})
    c = drv.ctx.counters
    assert drv.session == 0x600D and c.get("foreign_session", 0) == 0, dict(c)
    assert drv.ticks_by_mode["track"] >= 49 and c["malformed"] >= 60


def test_a_watchdog_hold_after_the_driver_itself_stalled_says_so():
    """`watchdog held the robot 1001.5 ms after the last valid command (watchdog 20 ms)` was
    printed when the robot-side process itself had been stopped for a second, and read as a
    watchdog that failed."""
    from secact.msgtools import joint_command
    drv, state = _bare_driver()
    for k in list(range(20)) + list(range(1020, 1030)):   # ticks 20..1019 never ran
        cmd = joint_command(NAMES, np.zeros(MODEL.dof))
        cmd.session, cmd.seq, cmd.tick = 5, k + 1, k
        drv.tick(k, {"robot_state": state(k), "command": cmd if k < 20 else None})
    (line,) = [ln for ln in drv.summary() if ln.startswith("watchdog held")]
    assert "this process itself did not tick" in line, line
    drv, state = _bare_driver()
    for k in range(60):    # a source that stops: held in time, nothing more said
        cmd = joint_command(NAMES, np.zeros(MODEL.dof))
        cmd.session, cmd.seq, cmd.tick = 5, k + 1, k
        drv.tick(k, {"robot_state": state(k), "command": cmd if k < 20 else None})
    (line,) = [ln for ln in drv.summary() if ln.startswith("watchdog held")]
    assert "did not tick" not in line and ("20.0 ms" in line or "21.0 ms" in line), line


def test_a_run_ending_on_a_source_raising_at_tick_0_does_not_blame_the_missing_commands(
        tmp_path):
    """A command source that raised at tick 0: the driver's end-of-run verdict came first,
    "the driver got no command in the whole run ... is the technique side running?", a wrong
    lead (the real cause came last). With the run ending on a fault, the driver does not guess
    why no command came."""
    class RaisesAtOnce(Node):
        def tick(self, k, inputs):
            raise RuntimeError("the source broke")

    reg = _registry_with("raises_at_once", RaisesAtOnce, outputs={"command": joint_command_t})
    data = simon_graph(duration=0.1)
    data["nodes"]["source"] = {"type": "raises_at_once", "outputs": {"command": "CMD"}}
    path = tmp_path / "g.yaml"
    path.write_text(yaml.safe_dump(data))
    graph = load_graph(path, reg)
    with pytest.raises(RuntimeFault) as caught:
        Runner(graph, reg, record="").run()
    assert "RuntimeError: the source broke" in str(caught.value)
    assert "driver" not in caught.value.result.faults, caught.value.result.faults
    # without the run's fault the same driver does say it (the verdict is kept, not dropped)
    class Silent(Node):
        def tick(self, k, inputs):
            return None

    reg = _registry_with("silent", Silent, outputs={"command": joint_command_t})
    data["nodes"]["source"] = {"type": "silent", "outputs": {"command": "CMD"}}
    path.write_text(yaml.safe_dump(data))
    # (in realtime, as a robot side whose technique side never came: in lockstep a writer of
    # this process that publishes nothing is a fault of its own, naming it)
    result = Runner(load_graph(path, reg), reg, record="", mode="realtime").run()
    assert any("got no command in the whole run" in f for f in result.faults["driver"])
    with pytest.raises(RuntimeFault, match=r"node 'source' .* published nothing on output "
                                           r"'command' \(channel 'CMD'\) at tick 0"):
        Runner(load_graph(path, reg), reg, record="").run()
