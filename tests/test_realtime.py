"""Realtime and robot-clocked runs, split over udpm; local delivery; faults that end a run.

No assertion here depends on how fast this machine is: lateness figures are benchmarks
(bench/bench_realtime.py); these tests assert structure (a shared tick epoch, ticks taken from
the clock channel, exit codes, what the summary names).
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import types
from pathlib import Path

import lcm
import numpy as np
import pytest

from secact import hookimpl
from secact.bus import Bus
from secact.graph import load_graph
from secact.host import Host
from secact.msgs import motion_sample_t, node_status_t
from secact.node import Node
from secact.records import NodeType, PortSpec
from secact.scheduler import Runner, RuntimeFault

from conftest import run_cli, run_cli_process, run_two_sides

ROOT = Path(__file__).resolve().parents[1]
DEMO = ROOT / "configs" / "demo_pipeline.yaml"
UDPM_URL = "udpm://239.255.76.67:7667?ttl=0"


def _events(path):
    return [(ev.timestamp, ev.channel, ev.data) for ev in lcm.EventLog(str(path), "r")]


def _popen(*args):
    return subprocess.Popen([sys.executable, "-m", "secact", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def _wait_running(prefix: str, timeout: float = 30.0) -> None:
    """Until a process of the graph on ``prefix`` says on the sync channel that its realtime
    loop runs (the epoch it offers joiners), and a second more."""
    import time
    from secact.scheduler import SYNC_CHANNEL
    lc = lcm.LCM(UDPM_URL)
    seen = []
    lc.subscribe(prefix + SYNC_CHANNEL, lambda ch, data: seen.append(node_status_t.decode(data)))
    deadline = time.time() + timeout
    while not any(m.state == node_status_t.RUNNING and m.message.startswith("@epoch ")
                  for m in seen):
        assert time.time() < deadline, "the first process never said it runs"
        lc.handle_timeout(100)
    time.sleep(1.0)


def test_local_delivery_hands_over_the_object_and_records_lcm_gen_bytes():
    """In one process a subscriber gets the published object itself (no encode/decode); a
    recorder tap gets bytes equal to lcm-gen's encoding."""
    bus = Bus("memq://", prefix=f"local_{os.getpid()}/")
    got, taps = [], []
    bus.subscribe("M", motion_sample_t, got.append)
    bus.add_publish_tap(lambda ch, data: taps.append((ch, data)))
    msg = motion_sample_t()
    msg.n, msg.names, msg.q, msg.qd, msg.qdd = 1, ["j"], [0.5], [0.0], [0.0]
    bus.publish("M", msg)
    bus.handle(0.0)
    bus.close()
    assert got == [msg] and got[0] is msg
    assert taps == [(f"local_{os.getpid()}/M", motion_sample_t._lcmgen_encode(msg))]


def test_udpm_own_echo_is_dropped_but_other_processes_arrive():
    """On udpm this process's own messages come back over multicast; they are delivered once
    (as the object), while the same bytes from another process arrive decoded."""
    prefix = f"echo_{os.getpid()}/"
    bus = Bus(UDPM_URL, prefix=prefix)
    got = []
    bus.subscribe("M", motion_sample_t, got.append)
    msg = motion_sample_t()
    msg.n, msg.names, msg.q, msg.qd, msg.qdd = 1, ["j"], [0.25], [0.0], [0.0]
    bus.publish("M", msg)
    other = lcm.LCM(UDPM_URL)  # another LCM instance: as if another process sent it
    msg.tick = 7
    other.publish(prefix + "M", msg.encode())
    import time
    deadline = time.time() + 5
    while len(got) < 2 and time.time() < deadline:
        bus.handle(0.05)
    bus.handle(0.2)
    bus.close()
    assert len(got) == 2, got
    assert got[0] is msg and got[1] is not msg and got[1].tick == 7


def test_realtime_split_processes_share_the_tick_epoch(tmp_path):
    """Two processes started 0.5 s apart number their realtime ticks from one agreed epoch:
    tick k is the same wall-clock instant in both (before, each counted from its own start and
    every remote input was late)."""
    prefix = f"rt_epoch_{os.getpid()}/"
    common = ["--bus", UDPM_URL, "--set", f"channel_prefix={prefix}", "--no-progress",
              "--mode", "realtime", "--duration", "1.5"]
    first = _popen("run", str(DEMO), "--only", "source", "filter",
                   "--record", str(tmp_path / "a.lcmlog"), *common)
    import time
    time.sleep(0.5)
    second = run_cli_process("run", str(DEMO), "--only", "sink", "--record",
                             str(tmp_path / "b.lcmlog"), "--set",
                             f"nodes.sink.params.path={tmp_path}/b.npz",
                             "--summary-json", str(tmp_path / "b.json"), *common)
    out, err = first.communicate(timeout=60)
    assert first.returncode == 0, err
    assert second.returncode == 0, second.stderr

    def offsets(log, channel):
        """utime - tick * period (us) of the messages on ``channel``: the process's epoch."""
        vals = []
        for _, ch, data in _events(log):
            if ch == prefix + channel:
                m = (node_status_t if channel == "SECACT_STATUS" else motion_sample_t).decode(data)
                if m.tick >= 0:
                    vals.append(m.utime - m.tick * 1000)
        return np.array(vals, dtype=float)

    a = offsets(tmp_path / "a.lcmlog", "FILTERED")
    b = offsets(tmp_path / "b.lcmlog", "SECACT_STATUS")
    assert len(a) > 100 and len(b) > 3
    # Same epoch within a few ticks; starting 0.5 s apart without one, they differ by ~500 ms.
    assert abs(np.median(a) - np.median(b)) < 50_000, (np.median(a), np.median(b))


def test_robot_clocked_process_ticks_on_the_clock_channel(tmp_path):
    """In robot mode a process runs one tick per message on clock.channel, with that message's
    tick number; its input from the clock's process is never stale, and the jitter is shown.
    The clock's process runs longer (as the robot side does, started first): the follower runs
    its whole duration from the first clock tick it sees."""
    prefix = f"rt_robot_{os.getpid()}/"
    common = ["--bus", UDPM_URL, "--set", f"channel_prefix={prefix}", "--no-progress"]
    robot = _popen("run", str(DEMO), "--only", "source", "filter", "--mode", "realtime",
                   "--no-record", "--duration", "3.0", *common)
    follower = run_cli_process("run", str(DEMO), "--only", "sink", "--mode", "robot",
                               "--clock-channel", "FILTERED", "--no-record", "--set",
                               f"nodes.sink.params.path={tmp_path}/s.npz", "--duration", "1.5",
                               "--summary-json", str(tmp_path / "s.json"), *common)
    out, err = robot.communicate(timeout=60)
    assert robot.returncode == 0, err
    assert follower.returncode == 0, follower.stderr
    assert "(robot)" in follower.stdout and "clock arrival jitter" in follower.stdout
    summary = json.loads((tmp_path / "s.json").read_text())
    assert summary["late_inputs"]["sink"] == 0
    ticks = np.load(tmp_path / "s.npz")["motion_tick"]
    # One sink tick per tick run, each reading the newest FILTERED message, in order (a tick
    # the clock skipped, run to catch up, reads the message that came after it again).
    assert len(ticks) == summary["ticks"] and np.all(np.diff(ticks) >= 0)
    assert len(np.unique(ticks)) >= len(ticks) - summary["lateness"].get("caught_up", 0)
    # The realtime side does not wait for it: it may come up some ticks into the run, and
    # counts its 1500 ticks from there (a skipped last tick is not run).
    assert len(ticks) >= 300 and 1490 <= ticks[-1] - ticks[0] <= 1499, (ticks[0], ticks[-1])


def _clock_and_follower(prefix: str, clock_s: float, follower_s: float, tmp_path: Path,
                        *follower_sets: str):
    """The demo's source and filter in realtime (the clock) and its sink robot-clocked on
    FILTERED, started together on the udpm bus; (the clock's finished process, the
    follower's completed one)."""
    common = ["--bus", UDPM_URL, "--set", f"channel_prefix={prefix}", "--no-progress",
              "--no-record"]
    robot = _popen("run", str(DEMO), "--only", "source", "filter", "--mode", "realtime",
                   "--duration", str(clock_s), *common)
    sets = [x for kv in follower_sets for x in ("--set", kv)]
    follower = run_cli_process("run", str(DEMO), "--only", "sink", "--mode", "robot",
                               "--clock-channel", "FILTERED", "--duration", str(follower_s),
                               *sets, "--set", f"nodes.sink.params.path={tmp_path}/s.npz",
                               *common)
    robot.communicate(timeout=60)
    return robot, follower


def test_a_robot_clocked_process_whose_clock_stops_first_ends_as_a_fault(tmp_path):
    """The technique side started after the robot side, which then stopped at its duration:
    the rest of the motion never ran, and the run ended with exit 0. Now it is a fault naming
    the clock's process, the ticks run and what to start how."""
    robot, follower = _clock_and_follower(f"rt_cut_{os.getpid()}/", 1.0, 2.0, tmp_path)
    assert robot.returncode == 0
    assert follower.returncode == 1, follower.stdout + follower.stderr
    text = follower.stdout + follower.stderr
    assert "FAULT clock" in text and "the clock's process (node 'filter'" in text, text
    assert "of its 2000 ticks" in text and "--duration" in text


def test_a_robot_clocked_process_whose_clock_is_killed_stops_within_a_second(tmp_path):
    """The robot side (the clock) killed mid-run: the technique side waited out
    clock.timeout_s (10 s) before its verdict, though the robot side's announcements had
    stopped 0.5 s after the kill. It now stops when they do, naming the silent process."""
    import signal
    import time
    prefix = f"rt_clock_killed_{os.getpid()}/"
    common = ["--bus", UDPM_URL, "--set", f"channel_prefix={prefix}", "--no-progress",
              "--no-record"]
    robot = _popen("run", str(DEMO), "--only", "source", "filter", "--mode", "realtime",
                   "--duration", "20", *common)
    follower = _popen("run", str(DEMO), "--only", "sink", "--mode", "robot", "--clock-channel",
                      "FILTERED", "--duration", "15",
                      "--set", f"nodes.sink.params.path={tmp_path}/s.npz", *common)
    try:
        _wait_running(prefix)
        time.sleep(1.0)       # the follower ticks on the clock by now
        robot.send_signal(signal.SIGKILL)
        t_kill = time.time()
        out, err = follower.communicate(timeout=60)
        waited = time.time() - t_kill
    finally:
        for p in (robot, follower):
            if p.poll() is None:
                p.kill()
    text = out + err
    assert follower.returncode == 1, text
    assert "the clock on channel 'FILTERED' stopped at tick" in text, text
    assert "went silent at its tick" in text and "killed, crashed or stopped" in text, text
    assert waited < 5.0, waited      # clock.timeout_s is 10 s


def test_a_process_joining_a_running_graph_plays_its_motion_from_the_start(tmp_path):
    """A source in a process that joins a running realtime graph a second late took the shared
    tick numbers as its time, and so started its motion a second in (a robot jumped there).
    Its nodes now count from the tick it joins at; its messages keep the shared numbers."""
    prefix = f"rt_join_{os.getpid()}/"
    common = ["--bus", UDPM_URL, "--set", f"channel_prefix={prefix}", "--no-progress",
              "--mode", "realtime"]
    first = _popen("run", str(DEMO), "--only", "filter", "sink", "--no-record", "--duration",
                   "8.0", "--set", f"nodes.sink.params.path={tmp_path}/s.npz", *common)
    _wait_running(prefix)   # its loop runs: the next process joins it
    log = tmp_path / "joiner.lcmlog"
    joiner = run_cli_process("run", str(DEMO), "--only", "source", "--duration", "0.5",
                             "--record", str(log), *common)
    first.communicate(timeout=60)
    assert joiner.returncode == 0, joiner.stderr
    prim = [motion_sample_t.decode(data) for _, ch, data in _events(log)
            if ch == prefix + "PRIMARY"]
    assert len(prim) > 100
    # joined the running epoch: shared tick numbers, well past the first process's tick 0
    assert prim[0].tick > 500, prim[0].tick
    # the sine source at its own t = 0: sin(0 + phase_step * j) (the graph's params)
    first_q = np.array(prim[0].q)
    assert np.allclose(first_q, 0.5 * np.sin(0.3 * np.arange(3)), atol=0.05), first_q


def test_robot_mode_without_a_clock_channel_is_a_config_error(tmp_path):
    res = run_cli_process("run", str(DEMO), "--mode", "robot", "--no-record", "--set",
                          f"nodes.sink.params.path={tmp_path}/x.npz")
    assert res.returncode == 2 and "clock mode robot" in res.stderr
    res = run_cli_process("run", str(DEMO), "--mode", "robot", "--clock-channel", "FILTERD",
                          "--no-record", "--set", f"nodes.sink.params.path={tmp_path}/x.npz")
    assert res.returncode == 2 and "did you mean 'FILTERED'" in res.stderr


class _Complains(Node):
    """Reports a fault at tick 3 and goes on (as a driver that ended holding does)."""

    def tick(self, k, inputs):
        if k == 3:
            self.ctx.report_fault("rejected 12 commands: not finite")
        return None


class _Raises(Node):
    def tick(self, k, inputs):
        if k == 7:
            raise ZeroDivisionError("division by zero in the test node")
        return None


class _NaNs(Node):
    """Passes its motion through, with NaN in q from tick 30 on."""

    def tick(self, k, inputs):
        m = inputs["motion"]
        q = [float("nan")] * m.n if k >= 30 else list(m.q)
        from secact.msgtools import motion_sample
        return {"motion": motion_sample(m.names, q, m.qd, m.qdd)}


class _FailsToStart(Node):
    def start(self):
        raise RuntimeError("the device is not there")

    def tick(self, k, inputs):
        return None


def _faulty_module():
    @hookimpl
    def secact_node_types():
        return [NodeType("complains", _Complains, "sink", {"type": "object"},
                         inputs={"motion": PortSpec(motion_sample_t)}),
                NodeType("raises", _Raises, "sink", {"type": "object"},
                         inputs={"motion": PortSpec(motion_sample_t)}),
                NodeType("nans", _NaNs, "filter", {"type": "object"},
                         inputs={"motion": PortSpec(motion_sample_t)},
                         outputs={"motion": PortSpec(motion_sample_t)}),
                NodeType("no_start", _FailsToStart, "sink", {"type": "object"},
                         inputs={"motion": PortSpec(motion_sample_t)})]
    mod = types.ModuleType("faulty_nodes")
    mod.secact_node_types = secact_node_types
    return mod


def _registry():
    return Host(extra_plugins=[("faulty_nodes", _faulty_module())]).registry


def test_reported_fault_ends_the_run_not_ok_and_is_in_the_status():
    registry = _registry()
    graph = load_graph(DEMO, registry, sets=["nodes.sink.type=complains", "nodes.sink.params={}",
                                             "duration=0.2"])
    result = Runner(graph, registry, record="").run()
    assert not result.ok and result.faults == {"sink": ["rejected 12 commands: not finite"]}
    assert result.ticks == 200  # the run went on: the node decides whether to hold
    assert "FAULT sink (type complains from plugin faulty_nodes" in result.format()


def test_cli_exit_codes_and_traceback_for_faults(tmp_path, monkeypatch):
    """A reported fault exits 1 after the summary; a raising node exits 1 with the summary,
    its plugin named, and with -v the traceback."""
    import secact.cli
    real_host = secact.cli.Host
    monkeypatch.setattr(secact.cli, "Host", lambda **kw: real_host(
        extra_plugins=[("faulty_nodes", _faulty_module())], **kw))
    graph = tmp_path / "g.yaml"
    data = DEMO.read_text().replace("type: npz_sink", "type: complains").replace(
        "    params: {path: logs/demo_pipeline.npz}\n", "")
    graph.write_text(data)
    res = run_cli("run", str(graph), "--no-record", "--no-progress")
    assert res.code == 1, res.err
    assert "late inputs" in res.out and "FAULT sink" in res.out
    assert "reported a fault: rejected 12 commands" in res.err
    graph.write_text(data.replace("type: complains", "type: raises"))
    res = run_cli("run", str(graph), "--no-record", "--no-progress")
    assert res.code == 1 and "Traceback" not in res.err
    assert "type raises from plugin faulty_nodes" in res.err and "-v prints" in res.err
    assert "graph demo_pipeline: 7 ticks" in res.out  # the summary after the fault
    res = run_cli("-v", "run", str(graph), "--no-record", "--no-progress")
    assert res.code == 1 and "Traceback" in res.err and "ZeroDivisionError" in res.err


def test_nonfinite_output_is_counted_and_fails_the_run():
    registry = _registry()
    graph = load_graph(DEMO, registry, sets=["nodes.filter.type=nans", "nodes.filter.params={}",
                                             "duration=0.1", "nodes.sink.params.path=/dev/null"])
    result = Runner(graph, registry, record="").run()
    assert result.counters["filter"]["nonfinite_outputs:motion"] == 70
    assert result.faults == {"filter": ["output 'motion' had NaN or infinite values from tick "
                                        "30 on (counter nonfinite_outputs:motion)"]}


def test_raise_in_start_is_a_runtime_fault_naming_the_plugin():
    registry = _registry()
    graph = load_graph(DEMO, registry, sets=["nodes.sink.type=no_start", "nodes.sink.params={}"])
    try:
        Runner(graph, registry, record="").run()
    except RuntimeFault as exc:
        assert "node 'sink' (type no_start from plugin faulty_nodes" in str(exc)
        assert "failed to start: RuntimeError: the device is not there" in str(exc)
        assert exc.result is not None and exc.result.faults["sink"]
    else:
        raise AssertionError("no fault raised")


def test_a_process_joining_a_running_realtime_graph_takes_its_epoch_and_ticks(tmp_path):
    """A process started (or restarted) while the rest of the graph runs in realtime numbers its
    ticks like the running processes: it starts at the current tick, not at 0, and runs its own
    duration from there (its nodes count their ticks from its start)."""
    prefix = f"rt_join_{os.getpid()}/"
    common = ["--bus", UDPM_URL, "--set", f"channel_prefix={prefix}", "--no-progress",
              "--mode", "realtime"]
    # 8 s: the joiner starts only after the first sink's process ends, which takes seconds on a
    # loaded machine; the graph must still be running then (there is no epoch to join after).
    running = _popen("run", str(DEMO), "--only", "source", "filter", "--duration", "8",
                     "--record", str(tmp_path / "a.lcmlog"), *common)
    # The running side waits for the sink's process to start; give it one, then stop it.
    first = run_cli_process("run", str(DEMO), "--only", "sink", "--duration", "0.5",
                            "--no-record", "--set", f"nodes.sink.params.path={tmp_path}/f.npz",
                            *common)
    assert first.returncode == 0, first.stderr
    joiner = run_cli_process("run", str(DEMO), "--only", "sink", "--duration", "1",
                             "--no-record", "--set", f"nodes.sink.params.path={tmp_path}/j.npz",
                             "--summary-json", str(tmp_path / "j.json"), *common)
    out, err = running.communicate(timeout=60)
    assert running.returncode == 0, err
    assert joiner.returncode == 0, joiner.stderr
    summary = json.loads((tmp_path / "j.json").read_text())
    ticks = np.load(tmp_path / "j.npz")["motion_tick"]
    # It joined some time after the first sink's 0.5 s: its first tick is far from 0 and the
    # messages it read carry ticks of the same numbering (within a few ticks of its own); it
    # skipped none of its own ticks to get there, and ran its 1000.
    assert ticks[0] > 400 and summary["lateness"]["skipped"] < 50, (ticks[0], summary["lateness"])
    assert summary["ticks"] + summary["lateness"]["skipped"] == 1000
    assert ticks[-1] - ticks[0] < 1000 + 5


def test_kernel_preemption_is_read_from_debugfs_then_cmdline_then_config(monkeypatch):
    """The start-of-run note on the kernel's preemption model: the current model when debugfs
    says it, else preempt= on the command line, else the build's default; 'none' comes with
    what to do about it."""
    from secact import rtsetup
    files = {}
    monkeypatch.setattr(rtsetup, "_read", lambda path: files.get(path))
    monkeypatch.setattr(rtsetup, "_kernel_version", lambda: "#1 SMP PREEMPT_DYNAMIC")
    assert "unknown" in rtsetup.kernel_preemption()
    files["/proc/config.gz"] = "CONFIG_PREEMPT_BUILD=y\nCONFIG_PREEMPT_NONE=y\n"
    note = rtsetup.kernel_preemption()
    assert "'none'" in note and "preempt=full" in note and "isolcpus" in note
    files["/proc/cmdline"] = "quiet preempt=full"
    assert rtsetup.kernel_preemption() == "kernel preemption 'full'"
    files["/sys/kernel/debug/sched/preempt"] = "none (voluntary) full lazy\n"
    assert "'voluntary'" in rtsetup.kernel_preemption()
    # said by every realtime run, with a priority or without (the wake-up waits on it alike)
    assert any("kernel preemption" in line for line in
               rtsetup.apply(rtsetup.RealtimeRequest(priority=None)).lines())


@pytest.mark.skipif((os.cpu_count() or 1) < 2 or len(os.sched_getaffinity(0)) < 2,
                    reason="needs two CPUs to keep a helper process off the loop's")
def test_a_realtime_run_keeps_its_recorder_writer_off_the_loop_cpu(tmp_path):
    """With clock.cpus, the recorder's writer process is moved to the other CPUs (a write to
    disk on the loop's CPU would delay the loop's wake-up on a kernel without full preemption),
    and the start-of-run report says so. Read from the writer itself while the run goes on."""
    import textwrap
    loop_cpu = max(os.sched_getaffinity(0))
    script = textwrap.dedent(f"""
        import os, threading, time
        from secact import recorder, scheduler
        seen = {{}}
        made = recorder.LogRecorder.__init__
        def init(self, path):
            made(self, path)
            def watch():
                time.sleep(0.3)
                seen["writer"] = sorted(os.sched_getaffinity(self.pid))
                seen["loop"] = sorted(os.sched_getaffinity(threading.main_thread().native_id))
            threading.Thread(target=watch, daemon=True).start()
        recorder.LogRecorder.__init__ = init
        from secact.cli import main
        code = main(["run", {str(DEMO)!r}, "--mode", "realtime", "--no-progress",
                     "--record", {str(tmp_path / "rt.lcmlog")!r}, "--duration", "0.6",
                     "--set", "clock.cpus=[{loop_cpu}]"])
        print("SEEN", seen["writer"], seen["loop"], code)
    """)
    res = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         timeout=120, cwd=tmp_path)
    line = next((ln for ln in res.stdout.splitlines() if ln.startswith("SEEN")), None)
    assert line is not None, res.stdout[-2000:] + res.stderr[-2000:]
    assert "recorder writer on CPUs" in res.stdout + res.stderr
    writer, loop = line.split("] [")
    assert str(loop_cpu) not in writer.replace("SEEN [", "").split(", ")
    assert loop.startswith(str(loop_cpu))


@pytest.mark.skipif(len(os.sched_getaffinity(0)) < 2, reason="needs two CPUs")
def test_helper_cpus_place_the_recorder_writer_where_the_graph_says():
    """clock.helper_cpus puts the helper processes on the CPUs named, also the loop's own (a
    split graph keeps the other loop's CPU free); CPUs the machine lacks are refused with the
    process named."""
    import subprocess as sp
    from secact import rtsetup
    cpus = sorted(os.sched_getaffinity(0))
    helper = sp.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        report = rtsetup.apply(rtsetup.RealtimeRequest(helper_cpus=[cpus[0]]),
                               {"recorder writer": helper.pid})
        assert os.sched_getaffinity(helper.pid) == {cpus[0]}
        assert f"recorder writer on CPUs [{cpus[0]}]" in report.lines()[0]
        report = rtsetup.apply(rtsetup.RealtimeRequest(helper_cpus=[4096]),
                               {"recorder writer": helper.pid})
        assert any("recorder writer" in line and str(helper.pid) in line
                   for line in report.lines()[1:]), report.lines()
        assert os.sched_getaffinity(helper.pid) == {cpus[0]}
    finally:
        helper.kill()
        helper.wait()


def test_first_use_work_is_done_before_tick_0(tmp_path, monkeypatch):
    """Tick 0 runs against its deadline like any other: before it, every output channel's
    finite check exists, its bus plan is made and its recorder header is packed (generating the
    checks alone took ~1 ms of tick 0)."""
    from secact import scheduler
    from secact.recorder import LogRecorder
    registry = Host().registry
    graph = load_graph(DEMO, registry, sets=["duration=0.01",
                                             f"nodes.sink.params.path={tmp_path}/s.npz"])
    monkeypatch.setattr(scheduler, "_FINITE_CHECKS", {})
    made: list = []
    real_check = scheduler._finite_check
    monkeypatch.setattr(scheduler, "_finite_check",
                        lambda cls: made.append(cls) or real_check(cls))
    prepared_late: list = []
    real_prepare = LogRecorder.prepare

    def prepare(self, channel):
        if channel not in self._channels and ticking:
            prepared_late.append(channel)
        return real_prepare(self, channel)
    monkeypatch.setattr(LogRecorder, "prepare", prepare)
    ticking = []
    real_tick = Runner._run_tick

    def run_tick(self, bus, nodes, k, lockstep):
        if k == 0:
            ticking.append(len(made))
        return real_tick(self, bus, nodes, k, lockstep)
    monkeypatch.setattr(Runner, "_run_tick", run_tick)
    result = Runner(graph, registry, record=str(tmp_path / "r.lcmlog")).run()
    assert result.ok and ticking
    published = {graph.channel_types[ch] for spec in graph.nodes.values()
                 for ch in spec.outputs.values() if ch is not None}
    assert published and published <= set(made[:ticking[0]])   # all made before tick 0
    assert len(made) == ticking[0]   # and none generated while the ticks run
    assert prepared_late == []


def _running_status_ticks(log):
    """{tick: [node, ...]} of the RUNNING status messages in a log."""
    by_tick: dict[int, list[str]] = {}
    for _, ch, data in _events(log):
        if ch.endswith("SECACT_STATUS"):
            m = node_status_t.decode(data)
            if m.state == node_status_t.RUNNING:
                by_tick.setdefault(m.tick, []).append(m.node)
    return by_tick


@pytest.mark.parametrize("mode", ["realtime", "lockstep"])
def test_node_status_is_spread_over_ticks_outside_lockstep(tmp_path, mode):
    """Realtime: each node's status has a tick of its own, one node after the other, every node
    at the graph's status rate (all in one tick made every 100th tick late); lockstep keeps them
    in one tick, as its earlier logs have them."""
    log = tmp_path / "run.lcmlog"
    res = run_cli("run", str(DEMO), "--mode", mode, "--duration", "0.6", "--no-progress",
                  "--record", str(log), "--set", f"nodes.sink.params.path={tmp_path}/s.npz")
    assert res.code == 0, res.err
    by_tick = _running_status_ticks(log)
    nodes = load_graph(DEMO, Host().registry).nodes
    per_node = {n: sum(v.count(n) for v in by_tick.values()) for n in nodes}
    # (a realtime run on a busy machine may skip ticks: its last period may be one short)
    assert max(per_node.values()) - min(per_node.values()) <= 1, per_node
    assert min(per_node.values()) >= 4, per_node
    sizes = {len(v) for v in by_tick.values()}
    assert sizes == ({1} if mode == "realtime" else {len(nodes)}), by_tick
    if mode == "realtime":  # one node a tick, in graph order, over and over
        names = list(nodes)
        order = [by_tick[t][0] for t in sorted(by_tick)]
        first = names.index(order[0])
        assert order == [names[(first + i) % len(names)] for i in range(len(order))], order


def test_a_robot_clocked_process_runs_a_small_clock_gap_through_and_stops_on_a_large_one(
        tmp_path):
    """Stepped once for a gap in the robot's clock, a technique's simulation fell behind its
    motion and commanded 3x the velocity limit (after a 1 s stall: 20x, and the robot side
    followed it again). A gap of a few ticks is now run through tick by tick; a large one ends
    the run as a fault that says what happened."""
    import threading
    import time
    from secact.msgtools import motion_sample
    prefix = f"rt_gap_{os.getpid()}/"
    follower = _popen("run", str(DEMO), "--only", "sink", "--mode", "robot", "--clock-channel",
                      "FILTERED", "--no-record", "--no-progress", "--duration", "3",
                      "--bus", UDPM_URL, "--set", f"channel_prefix={prefix}", "--set",
                      f"nodes.sink.params.path={tmp_path}/s.npz", "--summary-json",
                      str(tmp_path / "s.json"))
    lc = lcm.LCM(UDPM_URL)
    msg = motion_sample(["j1", "j2", "j3"], [0.0, 0.0, 0.0])
    ticks = [k for k in range(3000) if not 1500 < k < 1506]   # a gap of 5
    ticks = [k for k in ticks if k <= 1800] + [2100, 2101, 2102]   # then a jump of 300

    def clock():
        time.sleep(4.0)   # the follower's start-up
        t0 = time.perf_counter()
        for i, k in enumerate(ticks):
            msg.tick = k
            lc.publish(prefix + "FILTERED", msg.encode())
            while time.perf_counter() < t0 + (i + 1) * 1e-3:
                pass
    th = threading.Thread(target=clock)
    th.start()
    out, err = follower.communicate(timeout=120)
    th.join()
    assert follower.returncode == 1, out + err
    assert "jumped from tick 1800 to 2100 (300 ticks" in out + err, out + err
    summary = json.loads((tmp_path / "s.json").read_text())
    assert summary["lateness"]["caught_up"] >= 5, summary["lateness"]


def test_a_realtime_log_is_on_the_wall_clock_from_its_first_event(tmp_path):
    """Its first events (the graph, the nodes' ready status) were stamped 0 and the rest with
    the wall clock, so lcm-logplayer, which paces by the timestamps, waited for decades."""
    import time
    log = tmp_path / "rt.lcmlog"
    t0 = time.time() * 1e6
    res = run_cli("run", str(DEMO), "--mode", "realtime", "--duration", "0.2", "--record",
                  str(log), "--no-progress", "--set", f"nodes.sink.params.path={tmp_path}/s.npz")
    assert res.code == 0, res.err
    stamps = [t for t, _, _ in _events(log)]
    assert stamps[0] >= t0 - 1e6 and stamps == sorted(stamps), stamps[:5]
    assert stamps[-1] - stamps[0] < 30e6


def test_a_robot_clocked_side_at_another_rate_than_its_clock_stops_with_a_fault(tmp_path):
    """A technique side at clock.rate_hz=800 against a 1 kHz robot played its motion 1.25x
    too fast, and nothing said so. Against a secact robot side it hears the other rate on the
    sync channel, before its first tick; against a bridge that announces nothing (a robot's
    own), the clock's time stamps give the rate after RATE_CHECK_TICKS."""
    _, follower = _clock_and_follower(f"rt_rate_{os.getpid()}/", 4.0, 2.0, tmp_path,
                                      "clock.rate_hz=800")
    text = follower.stdout + follower.stderr
    assert follower.returncode == 1, text
    assert "at 1000 Hz, this process at 800 Hz" in text, text
    # a bare bridge: 1 kHz ticks stamped with the wall clock, nothing on the sync channel
    import threading
    import time
    from secact.msgtools import motion_sample
    prefix = f"rt_rate_bare_{os.getpid()}/"
    follower = _popen("run", str(DEMO), "--only", "sink", "--mode", "robot", "--clock-channel",
                      "FILTERED", "--no-record", "--no-progress", "--duration", "3",
                      "--set", "clock.rate_hz=800", "--bus", UDPM_URL, "--set",
                      f"channel_prefix={prefix}", "--set",
                      f"nodes.sink.params.path={tmp_path}/bare.npz")
    lc = lcm.LCM(UDPM_URL)
    msg = motion_sample(["j1", "j2", "j3"], [0.0, 0.0, 0.0])
    stop = threading.Event()

    def bridge():
        time.sleep(3.0)   # the follower's start-up
        t0 = time.perf_counter()
        for k in range(8000):
            if stop.is_set():
                return
            msg.tick, msg.utime = k, int(time.time() * 1e6)
            lc.publish(prefix + "FILTERED", msg.encode())
            while time.perf_counter() < t0 + (k + 1) * 1e-3:
                pass
    th = threading.Thread(target=bridge, daemon=True)
    th.start()
    out, err = follower.communicate(timeout=120)
    stop.set()
    th.join()
    assert follower.returncode == 1, out + err
    assert "this graph at 800 Hz" in out + err, out + err


def test_a_peer_s_start_an_hour_ahead_is_not_taken(tmp_path):
    """A peer whose clock was an hour ahead proposed its start there, and the robot side waited
    for it (an hour, with no output). A proposal more than 2 s beyond the start delay is now
    not taken, and said."""
    import threading
    import time
    from secact.scheduler import SYNC_CHANNEL
    prefix = f"rt_skew_{os.getpid()}/"
    lc = lcm.LCM(UDPM_URL)
    stop = threading.Event()

    def peer():
        while not stop.is_set():
            m = node_status_t()
            m.tick, m.graph, m.node, m.process = -1, "demo_pipeline", "sink", "skewed:1"
            m.state, m.message = node_status_t.READY, "sink"
            m.utime = int((time.time() + 3600) * 1e6)
            lc.publish(prefix + SYNC_CHANNEL, m.encode())
            time.sleep(0.05)
    th = threading.Thread(target=peer, daemon=True)
    th.start()
    t0 = time.time()
    try:
        res = run_cli_process("run", str(DEMO), "--only", "source", "filter", "--mode",
                              "realtime", "--duration", "0.5", "--no-record", "--no-progress",
                              "--bus", UDPM_URL, "--set", f"channel_prefix={prefix}",
                              timeout=60)
    finally:
        stop.set()
    assert res.returncode == 0, res.stderr
    assert "ahead of this machine's clock: not taken" in res.stderr, res.stderr
    assert time.time() - t0 < 30


def test_a_side_killed_mid_run_is_a_fault_of_the_side_that_outlives_it(tmp_path):
    """The technique side killed (SIGKILL) in the middle of its motion: the robot side held the
    robot on its driver's watchdog and exited 0, as if the motion had been played. It now ends
    as a fault that names the silent process, its nodes and the tick it was last heard at. (A
    side that ended its run is not one: the joining tests' first processes exit 0.)"""
    import signal
    import time
    prefix = f"rt_killed_{os.getpid()}/"
    common = ["--bus", UDPM_URL, "--set", f"channel_prefix={prefix}", "--no-progress",
              "--no-record", "--mode", "realtime"]
    outlives = _popen("run", str(DEMO), "--only", "filter", "sink", "--duration", "6",
                      "--set", f"nodes.sink.params.path={tmp_path}/s.npz", *common)
    killed = _popen("run", str(DEMO), "--only", "source", "--duration", "5", *common)
    _wait_running(prefix)
    killed.send_signal(signal.SIGKILL)
    killed.wait(timeout=30)
    out, err = outlives.communicate(timeout=60)
    text = out + err
    assert outlives.returncode == 1, text
    assert "FAULT peer" in text, text
    assert "running node(s) source went silent at its tick" in text, text
    assert "without ending its run" in text, text


def test_sides_at_two_rates_or_with_other_wiring_stop_before_they_run(tmp_path):
    """Two realtime sides of one graph, one at 800 Hz: each played its part at its own rate,
    undetected (a robot-clocked side detects its clock's rate; two realtime sides did not).
    Every sync message now carries the graph's rate and wiring; a side that hears another
    stops with a fault naming both rates."""
    prefix = f"rt_rates_{os.getpid()}/"
    common = ["--bus", UDPM_URL, "--set", f"channel_prefix={prefix}", "--no-progress",
              "--no-record", "--mode", "realtime", "--duration", "3"]
    a = _popen("run", str(DEMO), "--only", "source", "filter", *common)
    b = run_cli_process("run", str(DEMO), "--only", "sink", "--set", "clock.rate_hz=800",
                        "--set", f"nodes.sink.params.path={tmp_path}/s.npz", *common)
    out, err = a.communicate(timeout=60)
    for code, text in ((a.returncode, out + err), (b.returncode, b.stdout + b.stderr)):
        assert code == 1, text
        assert "at 800 Hz, this process at 1000 Hz" in text or \
            "at 1000 Hz, this process at 800 Hz" in text, text


def _sync(process, node, state=node_status_t.RUNNING, tick=10, message=None, **counters):
    from secact.peers import stamp
    m = node_status_t()
    m.tick, m.graph, m.node, m.process, m.state = tick, "demo_pipeline", node, process, state
    m.message = node if message is None else message
    return m


def test_peers_tell_a_silent_a_faulted_and_a_disagreeing_process(tmp_path):
    """The rules of peers.py on messages as the sync channel carries them: its own messages
    are not a peer; a peer that said DONE, or that was heard lately, is no fault; one silent
    for PEER_SILENT_S without DONE is; a FAULT carries its reason; another rate or another
    writer of a channel is a mismatch (parameters and durations are each side's own)."""
    from secact.peers import PEER_SILENT_S, Peers, stamp, wiring_digest
    reg = Host().registry
    graph = load_graph(DEMO, reg)
    peers = Peers(graph, ("me:1", "source"))
    send = lambda m, names, now: peers.heard(stamp(m, graph, wiring_digest(graph)), names, now)
    send(_sync("me:1", "source"), ["source"], 0.0)                       # our own echo
    send(_sync("a:2", "filter"), ["filter"], 0.0)                        # goes silent
    send(_sync("b:3", "sink"), ["sink"], 0.0)
    send(_sync("b:3", "sink", node_status_t.DONE, 400), ["sink"], 0.1)   # ended its run
    send(_sync("c:4", "sink"), ["sink"], 9.9)                            # still running
    send(_sync("d:5", "sink", node_status_t.FAULT, 77,
               "@fault sink node 'sink' failed at tick 77: boom"), ["sink"], 1.0)
    faults = peers.at_end(10.0)
    assert len(faults) == 2, faults
    assert "a:2 running node(s) filter went silent at its tick 10, 10.0 s" in faults[0]
    assert "d:5 running node(s) sink ended on a fault at its tick 77: node 'sink' failed at " \
           "tick 77: boom" == faults[1].split("process ", 1)[1]
    assert not [f for f in peers.at_end(PEER_SILENT_S * 0.9) if "silent" in f]
    assert peers.problem() == ""
    # same wiring with other parameters and duration: the same digest
    other = load_graph(DEMO, reg, sets=["duration=9", "nodes.sink.params.path=/tmp/x.npz"])
    assert wiring_digest(other) == wiring_digest(graph)
    renamed = load_graph(DEMO, reg, sets=["nodes.filter.outputs.motion=SMOOTH",
                                          "nodes.sink.inputs.motion=SMOOTH"])
    assert wiring_digest(renamed) != wiring_digest(graph)
    moved = load_graph(DEMO, reg, sets=["channel_prefix=x/"])
    assert wiring_digest(moved) != wiring_digest(graph)
    peers.heard(stamp(_sync("e:6", "sink"), moved, wiring_digest(moved)), ["sink"], 10.0)
    assert "e:6 (node(s) sink) runs graph 'demo_pipeline' with other wiring" in peers.problem()
    fast = load_graph(DEMO, reg, sets=["clock.rate_hz=500"])
    p2 = Peers(graph, ("me:1", "source"))
    p2.heard(stamp(_sync("f:7", "sink"), fast, wiring_digest(fast)), ["sink"], 0.0)
    assert "runs graph 'demo_pipeline' at 500 Hz, this process at 1000 Hz" in p2.problem()
    # a message without the stamp (an older secact) is heard, not judged
    p3 = Peers(graph, ("me:1", "source"))
    p3.heard(_sync("g:8", "sink"), ["sink"], 0.0)
    assert p3.problem() == "" and p3.at_end(0.1) == []


def test_a_lockstep_side_stops_at_once_with_its_peer_s_fault(tmp_path):
    """A lockstep side whose peer raised waited the graph's whole timeout for ticks that could
    not come, then said only that it had waited. It now stops on the peer's fault message,
    with the peer's reason."""
    registry = _registry()
    graph = load_graph(DEMO, registry, sets=[f"channel_prefix=ls_fault_{os.getpid()}/",
                                             "nodes.sink.type=raises", "nodes.sink.params={}",
                                             "clock.timeout_s=60"])
    # (the timeout: 60 s, longer than the join waits, so a side that waits for it fails)
    out = run_two_sides(graph, registry, ["source", "filter"], ["sink"])
    assert "ZeroDivisionError" in str(out["second"])
    first = str(out["first"])
    assert "running node(s) sink ended on a fault at its tick" in first, first
    assert "ZeroDivisionError: division by zero in the test node" in first


def test_a_fault_a_peer_s_node_reports_is_the_fault_of_every_side(tmp_path):
    """A robot side's driver that held the robot on a following error (a fault it reports and
    runs on with) left the technique side, which ends first, at exit 0. Every side now hears
    the other processes' node status and ends with their nodes' faults, named."""
    registry = _registry()
    graph = load_graph(DEMO, registry, sets=[f"channel_prefix=ls_status_fault_{os.getpid()}/",
                                             "nodes.sink.type=complains", "nodes.sink.params={}"])
    out = run_two_sides(graph, registry, ["source", "filter"], ["sink"])
    assert out["second"].faults == {"sink": ["rejected 12 commands: not finite"]}
    faults = out["first"].faults
    assert set(faults) == {"peer"} and len(faults["peer"]) == 1, faults
    assert faults["peer"][0].startswith("node 'sink' in the process ") and faults["peer"][0] \
        .endswith("reported a fault during this run: rejected 12 commands: not finite"), faults
    assert not out["first"].ok


def test_a_robot_side_that_ended_before_its_technique_side_is_the_technique_side_s_fault():
    """A realtime technique side whose robot side ended first played the rest of its motion
    to no robot, with exit 0. A peer whose driver reads this side's commands and that ended
    its run well before this side is a fault now; a sink that ended early is none (a process
    joining a running graph for a while)."""
    from secact.peers import PEER_SILENT_S, Peers, stamp, wiring_digest
    reg = Host().registry
    graph = load_graph(ROOT / "configs" / "tennis_ff.yaml", reg)
    tech = Peers(graph, ("w:1", "source+technique+log"), ("source", "technique", "log"))
    done = _sync("r:2", "driver+emulator", node_status_t.DONE, 3000, "driver,emulator")
    tech.heard(stamp(done, graph, wiring_digest(graph)), ["driver", "emulator"], 1.0)
    assert tech.at_end(1.0 + PEER_SILENT_S * 0.5) == []
    (fault,) = tech.at_end(4.0)
    assert "running node(s) driver, emulator ended its run at its tick 3000, 3.0 s before this " \
           "process, and its driver node(s) driver read what this process sent" in fault, fault
    robot = Peers(graph, ("r:2", "driver+emulator"), ("driver", "emulator"))
    log_done = _sync("w:1", "log", node_status_t.DONE, 500, "log")
    robot.heard(stamp(log_done, graph, wiring_digest(graph)), ["log"], 1.0)
    assert robot.at_end(9.0) == []


@pytest.mark.parametrize("sig, code", [("SIGTERM", 143), ("SIGHUP", 129)])
def test_a_run_terminated_stops_its_nodes_says_its_summary_and_ends_its_log(tmp_path, sig,
                                                                           code):
    """SIGTERM (what kill, systemd, docker stop and launchers send) and SIGHUP (a closed
    terminal) had killed `secact run` outright: no node stopped (a driver's last hold never
    sent), no npz written, no summary, a log that "did not end". They now stop the run as
    Ctrl-C does, and it says so, with its summary, exit 128 + the signal's number."""
    import signal
    import time
    from secact.scheduler import STATUS_CHANNEL
    prefix = f"rt_term_{sig}_{os.getpid()}/"
    log = tmp_path / "run.lcmlog"
    proc = _popen("run", str(DEMO), "--mode", "realtime", "--duration", "30", "--no-progress",
                  "--bus", UDPM_URL, "--set", f"channel_prefix={prefix}", "--record", str(log),
                  "--set", f"nodes.sink.params.path={tmp_path}/s.npz")
    lc = lcm.LCM(UDPM_URL)
    seen = []
    lc.subscribe(prefix + STATUS_CHANNEL,
                 lambda ch, data: seen.append(node_status_t.decode(data)))
    deadline = time.time() + 30
    while not any(m.state == node_status_t.RUNNING and m.tick > 200 for m in seen):
        assert time.time() < deadline and proc.poll() is None, "the run never said it runs"
        lc.handle_timeout(100)
    proc.send_signal(getattr(signal, sig))
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == code, out + err
    assert f"secact: interrupted by {sig} after the nodes were stopped" in err, err
    assert "and the recording closed" in err
    assert "sink:" in out and (tmp_path / "s.npz").exists()        # the summary; the npz
    from secact.testing import read_log
    status = read_log(log, prefix=prefix).get(STATUS_CHANNEL, [])
    assert status and status[-1].state == node_status_t.DONE     # the log ends the run
