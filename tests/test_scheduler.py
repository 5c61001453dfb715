"""The schedulers: lockstep determinism, realtime lateness, a graph split over processes."""
from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import lcm
import numpy as np
import pytest

import types

from secact import hookimpl, msgtools
from secact.graph import load_graph
from secact.host import Host
import yaml

from secact.msgs import graph_info_t, motion_sample_t
from secact.node import Node
from secact.records import NodeType, PortSpec
from secact.scheduler import Runner, RuntimeFault

from conftest import CONFIGS, UDPM_URL, run_cli, run_cli_process, run_two_sides

DEMO = CONFIGS / "demo_pipeline.yaml"
GRAPHS = Path(__file__).parent / "graphs"


def _events(path):
    return [(e.timestamp, e.channel, e.data) for e in lcm.EventLog(str(path), "r")]


def test_lockstep_twice_gives_byte_identical_logs(tmp_path):
    for name in ("a", "b"):
        res = run_cli("run", str(DEMO), "--record", str(tmp_path / f"{name}.lcmlog"),
                      "--set", f"nodes.sink.params.path={tmp_path}/out.npz", "--no-progress")
        assert res.code == 0, res.err
    a, b = (tmp_path / "a.lcmlog").read_bytes(), (tmp_path / "b.lcmlog").read_bytes()
    assert len(a) > 10_000 and a == b
    events = _events(tmp_path / "a.lcmlog")
    channels = {c for _, c, _ in events}
    assert {"PRIMARY", "FILTERED", "SECACT_STATUS", "SECACT_GRAPH"} <= channels
    info = graph_info_t.decode(events[0][2])
    assert events[0][1] == "SECACT_GRAPH" and info.name == "demo_pipeline"
    assert yaml.safe_load(info.yaml)["nodes"]["sink"]["params"]["path"] == f"{tmp_path}/out.npz"


def test_log_plays_with_lcm_logplayer(tmp_path):
    """The recording is a standard LCM log with graph time as utime, and lcm-logplayer plays it
    onto a bus where the messages decode."""
    import shutil
    import time as _time
    prefix = f"test_logplayer_{os.getpid()}/"  # apart from any other udpm traffic on this host
    res = run_cli("run", str(DEMO), "--record", str(tmp_path / "x.lcmlog"), "--duration", "0.2",
                  "--set", f"nodes.sink.params.path={tmp_path}/x.npz", "--set",
                  f"channel_prefix={prefix}", "--no-progress")
    assert res.code == 0
    ev = [e for e in _events(tmp_path / "x.lcmlog") if e[1] == prefix + "PRIMARY"]
    assert len(ev) == 200 and ev[0][0] == 0 and ev[1][0] == 1000
    player = shutil.which("lcm-logplayer")
    assert player, "lcm-logplayer ships with the lcm wheel"
    lc = lcm.LCM(UDPM_URL)
    got = []
    lc.subscribe(prefix + "PRIMARY", lambda ch, data: got.append(motion_sample_t.decode(data)))
    proc = subprocess.Popen([player, "-s", "1", "-l", UDPM_URL, str(tmp_path / "x.lcmlog")])
    deadline = _time.time() + 20
    while len(got) < 200 and _time.time() < deadline:
        lc.handle_timeout(50)
    proc.wait(timeout=20)
    ticks = [m.tick for m in got]
    assert ticks == list(range(200)), f"missing {sorted(set(range(200)) - set(ticks))[:10]}"


def test_realtime_counts_late_ticks(tmp_path):
    proc = run_cli_process("run", str(DEMO), "--mode", "realtime", "--duration", "2",
                           "--record", str(tmp_path / "rt.lcmlog"), "--set",
                           f"nodes.sink.params.path={tmp_path}/rt.npz",
                           "--summary-json", str(tmp_path / "rt.json"), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "(realtime)" in proc.stdout and "late ticks:" in proc.stdout
    wall = float(proc.stdout.split(" in ")[1].split(" s wall")[0])
    assert 1.9 < wall < 4.0
    data = np.load(tmp_path / "rt.npz")
    # Every tick slot of the 2 s is either run or, after an overrun of more than a period,
    # skipped (and counted): the loop re-anchors instead of running late ticks back to back.
    summary = json.loads((tmp_path / "rt.json").read_text())
    ticks = data["motion_tick"]
    assert np.all(np.diff(ticks) >= 1) and ticks[0] == 0 and ticks[-1] < 2000
    assert len(ticks) + summary["lateness"]["skipped"] == 2000
    assert summary["ticks"] == len(ticks)
    # The late-tick count is published in every node's status too.
    from secact.msgs import node_status_t
    final = [node_status_t.decode(d) for _, c, d in _events(tmp_path / "rt.lcmlog")
             if c == "SECACT_STATUS"][-1]
    counts = dict(zip(final.counter_names, final.counter_values))
    printed = int(proc.stdout.split("late ticks: ")[1].split()[0])
    assert counts["late_ticks"] == printed


def test_split_over_udpm_matches_one_process(tmp_path):
    one = run_cli("run", str(DEMO), "--record", str(tmp_path / "one.lcmlog"),
                  "--set", f"nodes.sink.params.path={tmp_path}/one.npz", "--no-progress")
    assert one.code == 0
    prefix = f"test_split_{os.getpid()}/"
    common = ["--bus", UDPM_URL, "--set", f"channel_prefix={prefix}", "--no-progress"]
    src = subprocess.Popen([sys.executable, "-m", "secact", "run", str(DEMO), "--only", "source",
                            "--record", str(tmp_path / "p1.lcmlog"), *common],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    rest = run_cli_process("run", str(DEMO), "--only", "filter", "sink", "--record",
                           str(tmp_path / "p2.lcmlog"), "--set",
                           f"nodes.sink.params.path={tmp_path}/two.npz", *common)
    out, err = src.communicate(timeout=60)
    assert src.returncode == 0, err
    assert rest.returncode == 0, rest.stderr
    a, b = np.load(tmp_path / "one.npz"), np.load(tmp_path / "two.npz")
    for key in a.files:
        assert np.array_equal(a[key], b[key]), key
    # The split processes' logs hold exactly the single process's data messages.
    control = ("SECACT_STATUS", "SECACT_GRAPH")
    single = {(c, d) for _, c, d in _events(tmp_path / "one.lcmlog") if c not in control}
    split = {(c.removeprefix(prefix), d) for log in ("p1", "p2")
             for _, c, d in _events(tmp_path / f"{log}.lcmlog")
             if c.removeprefix(prefix) not in control}
    assert single == split


def test_missing_remote_process_times_out_with_a_hint(tmp_path):
    res = run_cli("run", str(DEMO), "--only", "filter", "sink", "--no-record", "--bus",
                  UDPM_URL, "--set", "clock.timeout_s=0.3", "--set",
                  f"channel_prefix=test_timeout_{os.getpid()}/", "--set",
                  f"nodes.sink.params.path={tmp_path}/x.npz", "--no-progress")
    assert res.code == 1
    assert "runtime fault" in res.err and "source" in res.err


class _Mix(Node):
    """Adds half of the previous tick's feedback to the motion (test-only node)."""

    def tick(self, k, inputs):
        q = np.asarray(inputs["motion"].q)
        if inputs["feedback"] is not None:
            assert inputs["feedback"].tick == k - 1
            q = q + 0.5 * np.asarray(inputs["feedback"].q)
        return {"motion": msgtools.motion_sample(inputs["motion"].names, q)}


def _registry_with(name, cls, inputs):
    @hookimpl
    def secact_node_types():
        return [NodeType(name, cls, "filter", {"type": "object"}, inputs=inputs,
                         outputs={"motion": PortSpec(motion_sample_t)})]
    mod = types.ModuleType(f"test_{name}")
    mod.secact_node_types = secact_node_types
    return Host(extra_plugins=[(f"test_{name}", mod)]).registry


def test_cycle_with_declared_delay_runs():
    registry = _registry_with("mix", _Mix, {"motion": PortSpec(motion_sample_t),
                                            "feedback": PortSpec(motion_sample_t)})
    graph = load_graph(GRAPHS / "loop_with_delay.yaml", registry)
    assert graph.order == ["source", "mix", "filter"]
    result = Runner(graph, registry, record="").run()
    assert result.ticks == 200 and result.late_inputs["mix"] == 0


def test_replay_feeds_a_log_back(tmp_path):
    log = tmp_path / "rec.lcmlog"
    res = run_cli("run", str(DEMO), "--record", str(log), "--set",
                  f"nodes.sink.params.path={tmp_path}/orig.npz", "--no-progress")
    assert res.code == 0
    # Replace the source by the log, and change the filter: the replayed run must see the
    # recorded primary motion and recompute the rest.
    res = run_cli("replay", str(log), str(DEMO), "--set",
                  f"nodes.sink.params.path={tmp_path}/replayed.npz", "--no-progress")
    assert res.code == 0, res.err
    a, b = np.load(tmp_path / "orig.npz"), np.load(tmp_path / "replayed.npz")
    np.testing.assert_array_equal(a["motion_q"], b["motion_q"])
    res = run_cli("replay", str(log), str(DEMO), "--replace", "filter", "--set",
                  f"nodes.sink.params.path={tmp_path}/r2.npz", "--no-progress")
    assert res.code == 0, res.err
    np.testing.assert_array_equal(a["motion_q"], np.load(tmp_path / "r2.npz")["motion_q"])


def test_replay_of_a_cut_log_runs_the_log_s_length_and_of_a_non_log_is_refused(tmp_path):
    """A log cut short (a run stopped early) replays the ticks it holds, not waiting for one
    that never comes; a file that is not a log is refused with its name, exit 2."""
    log = tmp_path / "rec.lcmlog"
    assert run_cli("run", str(DEMO), "--record", str(log), "--set",
                   f"nodes.sink.params.path={tmp_path}/o.npz", "--no-progress").code == 0
    data = log.read_bytes()
    (tmp_path / "cut.lcmlog").write_bytes(data[:len(data) // 3])
    res = run_cli("replay", str(tmp_path / "cut.lcmlog"), str(DEMO), "--set",
                  f"nodes.sink.params.path={tmp_path}/c.npz", "--no-progress")
    assert res.code == 0, res.err
    ticks = np.load(tmp_path / "c.npz")["motion_tick"]
    full = len(np.load(tmp_path / "o.npz")["motion_tick"])
    assert 0 < len(ticks) < full / 2 and list(ticks) == list(range(len(ticks)))
    (tmp_path / "junk.lcmlog").write_bytes(b"\xed\xa1\xda\x01" + b"\x00" * 7 + b"garbage" * 50)
    res = run_cli("replay", str(tmp_path / "junk.lcmlog"), str(DEMO), "--no-progress")
    assert res.code == 2 and "Traceback" not in res.err and "junk.lcmlog" in res.err, res.err


def test_a_log_of_another_graph_is_not_replayed_into_this_one(tmp_path):
    """A one-joint demo log replayed into tennis_ff ran (200 unknown joints) with exit 0, and
    overwrote tennis_ff's npz."""
    log = tmp_path / "demo.lcmlog"
    assert run_cli("run", str(DEMO), "--record", str(log), "--set",
                   f"nodes.sink.params.path={tmp_path}/o.npz", "--no-progress").code == 0
    res = run_cli("replay", str(log), str(CONFIGS / "tennis_ff.yaml"), "--no-progress",
                  "--set", f"nodes.log.params.path={tmp_path}/t.npz")
    assert res.code == 2, res.out + res.err
    assert "the log was recorded from graph 'demo_pipeline', this is graph 'tennis_ff'" in res.err
    assert not (tmp_path / "t.npz").exists()


class _Fails(Node):
    """Raises at tick 5."""

    def tick(self, k, inputs):
        if k == 5:
            raise ValueError("boom")
        return None


def test_node_fault_is_reported_with_node_and_tick(tmp_path):
    @hookimpl
    def secact_node_types():
        return [NodeType("fails", _Fails, "sink", {"type": "object"},
                         inputs={"motion": PortSpec(motion_sample_t)})]
    mod = types.ModuleType("failing")
    mod.secact_node_types = secact_node_types
    registry = Host(extra_plugins=[("failing", mod)]).registry
    graph = load_graph(DEMO, registry, sets=["nodes.sink.type=fails", "nodes.sink.params={}"])
    try:
        Runner(graph, registry, record="").run()
    except RuntimeFault as exc:
        assert ("node 'sink' (type fails from plugin failing (<embedded>)) failed at tick 5"
                in str(exc) and "boom" in str(exc))
        # The summary of what ran comes with the fault: ticks, the node named, its timing.
        assert exc.node == "sink" and exc.result is not None and not exc.result.ok
        assert exc.result.ticks == 5 and "FAULT sink (type fails" in exc.result.format()
        assert set(exc.result.node_timing) == {"source", "filter", "sink"}
    else:
        raise AssertionError("no fault raised")


def _demo_on_udpm(prefix: str, duration: float, npz: Path) -> subprocess.Popen:
    """The demo graph in one process on the udpm bus with ``prefix``, started."""
    return subprocess.Popen([sys.executable, "-m", "secact", "run", str(DEMO), "--bus", UDPM_URL,
                             "--no-record", "--no-progress", "--duration", str(duration),
                             "--set", f"channel_prefix={prefix}", "--set",
                             f"nodes.sink.params.path={npz}"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_malformed_packets_in_a_running_graph_are_counted_not_fatal(tmp_path):
    """Garbage on a channel a node reads is counted per channel; the run completes."""
    import lcm as _lcm
    prefix = f"test_garbage_{os.getpid()}/"
    proc = _demo_on_udpm(prefix, 10, tmp_path / "g.npz")
    lc = _lcm.LCM(UDPM_URL)
    import time as _time
    while proc.poll() is None:
        lc.publish(prefix + "PRIMARY", b"not a motion_sample_t")
        _time.sleep(0.002)
    out, err = proc.communicate()
    assert proc.returncode == 0, err
    assert "decode errors: PRIMARY=" in out
    assert "not a valid motion_sample_t" in err  # logged with its channel
    data = np.load(tmp_path / "g.npz")
    assert len(data["motion_tick"]) == 10000


class _StopsEarly(Node):
    """Publishes for the first 50 ticks, then falls silent; sends a final message on stop."""

    def tick(self, k, inputs):
        if k < 50:
            return {"motion": msgtools.motion_sample(["a"], [float(k)])}
        return None

    def stop(self):
        return {"motion": msgtools.motion_sample(["a"], [-1.0])}

    @classmethod
    def validate_wiring(cls, inputs, outputs):
        return [] if "motion" in outputs else [(("outputs",), "bind the 'motion' output")]


def test_latest_binding_does_not_wait_and_stop_publishes_final_outputs(tmp_path):
    @hookimpl
    def secact_node_types():
        return [NodeType("stops_early", _StopsEarly, "source", {"type": "object"},
                         outputs={"motion": PortSpec(motion_sample_t)})]
    mod = types.ModuleType("stops_early")
    mod.secact_node_types = secact_node_types
    registry = Host(extra_plugins=[("stops_early", mod)]).registry
    graph = load_graph(DEMO, registry, sets=[
        "nodes.source.type=stops_early", "nodes.source.params={}", "duration=0.2",
        "nodes.filter.inputs.motion={channel: PRIMARY, latest: true}",
        f"nodes.sink.params.path={tmp_path}/x.npz"])
    log = tmp_path / "x.lcmlog"
    Runner(graph, registry, record=str(log)).run()
    data = np.load(tmp_path / "x.npz")
    assert len(data["motion_tick"]) == 200  # the filter went on after its input fell silent
    primary = [motion_sample_t.decode(d) for _, c, d in _events(log) if c == "PRIMARY"]
    assert [m.tick for m in primary] == list(range(50)) + [200]  # the final message of stop()
    assert primary[-1].q[0] == -1.0
    bad = load_graph  # the wiring check names the node
    try:
        bad(DEMO, registry, sets=["nodes.source.type=stops_early", "nodes.source.params={}",
                                  "nodes.source.outputs={}"])
    except Exception as exc:
        assert "nodes.source.outputs: bind the 'motion' output" in str(exc)
    else:
        raise AssertionError("wiring check did not run")


def test_runs_in_one_process_do_not_see_each_others_messages(tmp_path, registry):
    """Two lockstep runs in one process: the second must not read the first's leftovers (its
    final status, a node's final output) as messages of its own ticks."""
    graph = load_graph(DEMO, registry, sets=[f"nodes.sink.params.path={tmp_path}/a.npz",
                                             "duration=0.05"])
    Runner(graph, registry, record="").run()
    graph = load_graph(DEMO, registry, sets=[f"nodes.sink.params.path={tmp_path}/b.npz",
                                             "duration=0.1", "nodes.source.params.amplitude=2"])
    Runner(graph, registry, record="").run()
    b = np.load(tmp_path / "b.npz")
    assert len(b["motion_tick"]) == 100 and list(b["motion_tick"]) == list(range(100))


def test_a_datagram_lost_in_a_lockstep_split_is_sent_again(tmp_path, monkeypatch):
    """udpm does not retransmit: the reader of a lost message asks its writer again, the writer
    sends it from memory (not recorded twice), and the split still equals one process."""
    import secact.bus as busmod
    import secact.scheduler as sched
    one = run_cli("run", str(DEMO), "--no-record", "--set",
                  f"nodes.sink.params.path={tmp_path}/one.npz", "--no-progress")
    assert one.code == 0
    prefix = f"test_resend_{os.getpid()}/"
    dropped = []

    class LossyBus(busmod.Bus):
        """Loses the first datagram of PRIMARY ticks 40 and 41, as a full socket buffer would."""

        def _send(self, wire, data):
            tick = motion_sample_t.decode(data).tick if wire == prefix + "PRIMARY" else None
            if tick in (40, 41) and tick not in dropped:
                dropped.append(tick)
                return
            super()._send(wire, data)

    monkeypatch.setattr(sched, "Bus", LossyBus)
    reg = Host().registry
    graph = load_graph(DEMO, reg, sets=[f"channel_prefix={prefix}",
                                        f"nodes.sink.params.path={tmp_path}/two.npz"])
    out = run_two_sides(graph, reg, ["source"], ["filter", "sink"],
                        record_first=str(tmp_path / "p1.lcmlog"))
    writer, reader = out["runners"]
    assert sorted(dropped) == [40, 41]
    assert reader._resend_requests >= 2 and writer._resent >= 2
    a, b = np.load(tmp_path / "one.npz"), np.load(tmp_path / "two.npz")
    for key in a.files:
        assert np.array_equal(a[key], b[key]), key
    ticks = [motion_sample_t.decode(d).tick for _, c, d in _events(tmp_path / "p1.lcmlog")
             if c == prefix + "PRIMARY"]
    assert ticks == sorted(set(ticks))  # each message recorded once


def test_an_output_nobody_takes_is_not_wanted_and_not_published(tmp_path):
    """NodeContext.output_wanted: F&F's sim_state has no reader in tennis_ff; it is wanted when
    the run records or every channel goes on a multicast bus, and is then published."""
    reg = Host().registry
    graph = load_graph(CONFIGS / "tennis_ff.yaml", reg, sets=["duration=0.02"])
    wanted = lambda **kw: Runner(graph, reg, **kw).build_nodes()["technique"].ctx.output_wanted
    assert wanted(record="")("command") and not wanted(record="")("sim_state")
    assert wanted(record=str(tmp_path / "x.lcmlog"))("sim_state")
    assert wanted(record="", bus_url=UDPM_URL)("sim_state")
    assert not wanted(record="", bus_url=UDPM_URL, wire="needed")("sim_state")
    Runner(graph, reg, record=str(tmp_path / "x.lcmlog")).run()
    channels = {e[1] for e in _events(tmp_path / "x.lcmlog")}
    assert "TECH_SIM_STATE" in channels and "TECH_COMMAND" in channels


class _Same(Node):
    """Returns one and the same message object every tick (test-only node)."""

    seen: list[int] = []  # the tick the scheduler left in the node's own object, per tick

    def start(self):
        self.msg = msgtools.motion_sample(["j1", "j2", "j3"], [0.1, 0.2, 0.3])
        _Same.seen = []

    def tick(self, k, inputs):
        _Same.seen.append(self.msg.tick)
        return {"motion": self.msg}


def test_an_object_returned_again_is_published_as_a_copy(tmp_path):
    """Stamping a re-returned object would rewrite what its readers hold: the scheduler
    publishes a copy from the second time on, so every tick's message keeps its own tick."""
    registry = _registry_with("same", _Same, {"motion": PortSpec(motion_sample_t)})
    graph = load_graph(DEMO, registry, sets=["nodes.filter.type=same", "nodes.filter.params={}",
                                             "duration=0.05", f"nodes.sink.params.path="
                                             f"{tmp_path}/x.npz"])
    runner = Runner(graph, registry, record=str(tmp_path / "x.lcmlog"))
    result = runner.run()
    assert result.ok and result.ticks == 50
    ticks = [motion_sample_t.decode(d).tick for _, c, d in _events(tmp_path / "x.lcmlog")
             if c == "FILTERED"]
    assert ticks == list(range(50))
    # the node's own object was stamped at tick 0 only; later ticks went out as copies
    assert _Same.seen == [0] * 50


def test_batched_tick_times_count_as_one_by_one():
    """Lockstep counts tick times in batches (DurationStats.add_many): the same bins, count,
    max and total as adding them one by one, also for durations beyond the fine bins."""
    import random
    from secact.timing import DurationStats
    rng = random.Random(3)
    values = [rng.expovariate(1 / 2e-5) for _ in range(3000)] + [0.0, 0.05, 3.0, 1e-9, 250.0]
    one, batched = DurationStats(), DurationStats()
    for v in values:
        one.add(v)
    batched.add_many(values[:100])
    batched.add_many([])
    batched.add_many(values[100:])
    assert (one.fine, one.coarse, one.n, one.max, one.total) == \
        (batched.fine, batched.coarse, batched.n, batched.max, batched.total)
    assert one.summary_us() == batched.summary_us()


@pytest.mark.parametrize("seed", range(6))
def test_a_percentile_is_the_upper_edge_of_the_bin_its_sample_falls_in(seed):
    """DurationStats.percentile against its definition on the sorted durations: the p-th
    percentile's sample (rank ceil(p n / 100), at least 1), its 1-us bin's upper edge, capped
    at the largest; beyond the fine bins, within 2 % of the sample."""
    import random
    from secact.timing import DurationStats
    rng = random.Random(seed)
    values = [rng.choice([rng.expovariate(1 / 150e-6), rng.uniform(0.0, 0.03), 1e-8])
              for _ in range(rng.randint(1, 2000))]
    stats = DurationStats()
    for v in values:
        stats.add(v)
    ordered = sorted(values)
    for p in (0, 0.1, 1, 37.3, 50, 99, 99.9, 100):
        sample = ordered[max(1, math.ceil(p / 100 * len(values) - 1e-9)) - 1]
        got = stats.percentile(p)
        if sample < 0.02:
            assert got == min((int(sample * 1e6) + 1) * 1e-6, max(values)), (p, sample, got)
        else:
            assert sample / 1.03 <= got <= max(values), (p, sample, got)


def test_lockstep_node_timing_counts_every_tick():
    registry = Host().registry
    runner = Runner(load_graph(DEMO, registry, sets=["duration=0.3",
                                                     "nodes.sink.params.path=/dev/null"]),
                    registry, record="")
    result = runner.run()
    assert result.ticks == 300
    assert [t.n for t in runner._timing.values()] == [300, 300, 300]
    assert set(result.node_timing) == {"source", "filter", "sink"}
    assert all(t["max"] > 0 and t["p50"] <= t["max"] for t in result.node_timing.values())


class _EvenTicks(Node):
    """Passes its input on even ticks only (test-only node)."""

    def tick(self, k, inputs):
        return {"motion": inputs["motion"]} if k % 2 == 0 else None


def test_realtime_input_missing_for_its_tick_is_the_newest_and_counted_late():
    registry = _registry_with("even", _EvenTicks, {"motion": PortSpec(motion_sample_t)})
    graph = load_graph(DEMO, registry, sets=["nodes.filter.type=even", "nodes.filter.params={}",
                                             "duration=0.1", "nodes.sink.params.path=/dev/null"])
    result = Runner(graph, registry, record="", mode="realtime").run()
    odd_ticks_run = result.ticks // 2  # about half the ticks that ran had no FILTERED message
    assert result.late_inputs["filter"] == 0
    assert 0.5 * odd_ticks_run <= result.late_inputs["sink"] <= result.ticks


def test_finite_check_finds_nan_and_infinity_in_every_float_field():
    """The generated check (one chained sum) says finite for a finite message, also one whose
    sum overflows, and not finite for NaN or +-inf in any float array element or scalar."""
    import math
    from secact.msgs import external_force_t, joint_state_t
    from secact.scheduler import _finite_check
    m = joint_state_t()
    m.n, m.names = 3, ["a", "b", "c"]
    m.q, m.qd, m.tau = [0.1, 0.2, 0.3], [1.0, 2.0, 3.0], [-1.0, 0.0, 1.0]
    check = _finite_check(joint_state_t)
    assert check(m)
    m.q = [1e308, 1e308, 0.0]  # the sum overflows to inf: element by element it is finite
    assert check(m)
    for field in ("q", "qd", "tau"):
        for i in range(3):
            for bad in (math.nan, math.inf, -math.inf):
                values = [0.5, 0.5, 0.5]
                values[i] = bad
                saved = getattr(m, field)
                setattr(m, field, values)
                assert not check(m), (field, i, bad)
                setattr(m, field, saved)
    f = external_force_t()
    f.n, f.names, f.tau_ext, f.confidence = 2, ["a", "b"], [1.0, 2.0], 1.0
    fcheck = _finite_check(external_force_t)
    assert fcheck(f)
    for bad in (math.nan, math.inf):
        f.confidence = bad  # a scalar float field
        assert not fcheck(f)
    f.confidence, f.tau_ext = 1.0, [math.inf, -math.inf]  # inf - inf: nan, found too
    assert not fcheck(f)


def test_a_node_whose_only_input_is_delayed_publishes_from_tick_1_and_its_reader_goes_on(
        tmp_path):
    """The lowpass reads its motion one tick late: at tick 0 it has none and publishes none.
    Its reader takes None for tick 0 (the writer, in this process, ran that tick) instead of
    waiting 10 s for a message that cannot come; every later tick is there, deterministic."""
    (tmp_path / "g.yaml").write_text(
        "name: lp\nduration: 0.2\nnodes:\n"
        "  source: {type: sine, params: {joints: [a, b]}, outputs: {motion: PRIMARY}}\n"
        "  filter: {type: lowpass, inputs: {motion: {channel: PRIMARY, delay: 1}},\n"
        "           outputs: {motion: FILTERED}}\n"
        f"  sink: {{type: npz_sink, params: {{path: {tmp_path}/o.npz}}, "
        "inputs: {motion: FILTERED}}\n")
    res = run_cli("run", str(tmp_path / "g.yaml"), "--no-record", "--no-progress")
    assert res.code == 0, res.err
    assert np.load(tmp_path / "o.npz")["motion_tick"].tolist() == list(range(1, 200))


class _Faulty(Node):
    """Passes its input on, faulting as the param ``fault`` says (test-only node)."""

    def tick(self, k, inputs):
        m = inputs["motion"]
        fault = self.params.get("fault")
        if k < 3 or fault is None:
            return {"motion": m}
        if fault == "skip":
            return {}
        if fault == "misspelt":
            return {"motoin": m}
        if fault == "type":
            from secact.msgs import joint_state_t
            return {"motion": joint_state_t()}
        if fault == "count":
            out = msgtools.motion_sample(m.names, m.q)
            out.n = len(m.q) + 3
            return {"motion": out}
        raise AssertionError(fault)


@pytest.mark.parametrize("fault, said", [
    ("skip", "published nothing on output 'motion' (channel 'FILTERED') at tick 3, which node "
             "'sink' reads"),
    ("misspelt", "returned output 'motoin' at tick 3, which its type does not declare; did you "
                 "mean 'motion'?"),
    ("type", "returned a joint_state_t on output 'motion' at tick 3: the port (channel "
             "'FILTERED') carries motion_sample_t"),
    ("count", "output 'motion' (channel 'FILTERED') at tick 3: names has 3 value(s) but n is 6"),
])
def test_a_writer_that_breaks_its_port_in_lockstep_is_the_node_at_fault(fault, said):
    """In lockstep a node publishes each bound output every tick, of its port's type, with
    counts that match its arrays. A node that leaves one out (or misspells the port) had given
    its readers None: a technique read that as a motion of zeros and walked the robot to the
    zero pose with exit 0. A wrong type had failed in the reader, a wrong count in the codec
    with a traceback naming no node. Each is now a runtime fault naming the writer, its port
    and the tick."""
    registry = _registry_with("faulty", _Faulty, {"motion": PortSpec(motion_sample_t)})
    graph = load_graph(DEMO, registry, sets=["nodes.filter.type=faulty",
                                             f"nodes.filter.params={{fault: {fault}}}",
                                             "duration=0.05", "nodes.sink.params.path=/dev/null"])
    with pytest.raises(RuntimeFault) as e:
        Runner(graph, registry, record="").run()
    msg = str(e.value)
    assert msg.startswith("node 'filter' (type faulty from plugin test_faulty") and said in msg, msg
    assert e.value.node == "filter"
    # the same graph without the fault runs
    ok = load_graph(DEMO, registry, sets=["nodes.filter.type=faulty", "nodes.filter.params={}",
                                          "duration=0.05", "nodes.sink.params.path=/dev/null"])
    assert Runner(ok, registry, record="").run().ticks == 50


def test_another_process_writing_a_channel_this_process_writes_is_dropped_and_a_fault(tmp_path):
    """A second robot's bridge on the same channels published ROBOT_STATE with higher tick
    numbers, and the driver took its pose for its own robot's (which then jumped there). What
    another process publishes on a channel this process writes is now dropped, counted and
    the run's fault (the channel named); garbage stays a decode error."""
    import lcm as _lcm
    from secact.msgtools import motion_sample
    prefix = f"test_foreign_{os.getpid()}/"
    proc = _demo_on_udpm(prefix, 3, tmp_path / "f.npz")
    lc = _lcm.LCM(UDPM_URL)
    rogue = motion_sample(["j1", "j2", "j3"], [9.0, 9.0, 9.0])
    import time as _time
    k = 10 ** 9
    while proc.poll() is None:
        rogue.tick = k
        k += 1
        lc.publish(prefix + "PRIMARY", rogue.encode())
        _time.sleep(0.002)
    out, err = proc.communicate()
    assert proc.returncode == 1, out + err
    assert "FAULT bus" in out and "PRIMARY (" in out and "channel_prefix" in out, out
    q = np.load(tmp_path / "f.npz")["motion_q"]
    assert np.abs(q).max() <= 0.5 + 1e-9     # the graph's own sine (amplitude 0.5), never 9


def test_a_mailbox_keeps_no_far_future_tick_and_lets_a_restarted_stream_be_the_latest():
    """A stream of forged tick numbers (1e7 .. 1e15) grew a process by 20 MB/s, and one forged
    high tick hid a channel's genuine stream for good (a restarted robot bridge, whose states
    carry no session, was never read again)."""
    from types import SimpleNamespace as M
    from secact.scheduler import FUTURE_TICKS, REORDER_TICKS, _Mailbox
    box = _Mailbox(keep=2)
    for t in range(100):
        box.put(M(tick=t))
    for t in range(10 ** 7, 10 ** 7 + 1000):
        box.put(M(tick=t))
    assert len(box.by_tick) == 100            # none of the far future ones
    assert box.latest.tick == 10 ** 7 + 999
    box.put(M(tick=150))                      # far behind the latest: a restart, or another
    assert box.latest.tick == 150             # stream, is read (and a driver sees it)
    box.put(M(tick=150 - REORDER_TICKS + 1))  # a little behind: a reordered datagram
    assert box.latest.tick == 150
    assert FUTURE_TICKS >= 4 * 32             # a lockstep peer a sync window ahead is kept


def test_a_bus_takes_a_bounded_number_of_datagrams_per_call():
    """50 kHz of decodable commands froze a loop for seconds: handle() went on while the socket
    was readable."""
    import lcm as _lcm
    from secact.bus import MAX_PER_HANDLE, Bus
    prefix = f"test_flood_{os.getpid()}/"
    bus = Bus(UDPM_URL, prefix=prefix)
    got = []
    bus.subscribe("M", motion_sample_t, got.append)
    other = _lcm.LCM(UDPM_URL)
    from secact.msgtools import motion_sample
    data = motion_sample(["j"], [0.1]).encode()
    for _ in range(3 * MAX_PER_HANDLE):
        other.publish(prefix + "M", data)
    import time as _time
    _time.sleep(0.2)
    first = bus.handle(0.0)
    assert first == MAX_PER_HANDLE and bus.overloaded == 1
    while bus.handle(0.05):
        pass
    bus.close()
    assert len(got) > MAX_PER_HANDLE


@pytest.mark.parametrize("backend", ["exudyn", "mujoco"])
def test_the_summary_names_the_simulator_backend(tmp_path, backend):
    """With `--set defaults.simulator=mujoco` nothing in the output said which backend ran."""
    res = run_cli("run", str(CONFIGS / "tennis_ff.yaml"), "--duration", "0.02", "--no-record",
                  "--set", f"defaults.simulator={backend}", "--set",
                  f"nodes.log.params.path={tmp_path}/x.npz", "--summary-json",
                  str(tmp_path / "s.json"))
    assert res.code == 0, res.err
    assert f"ticks (lockstep, simulator {backend})" in res.out.splitlines()[0]
    assert json.loads((tmp_path / "s.json").read_text())["simulator"] == backend


def test_a_technique_late_in_realtime_steps_the_ticks_it_missed_and_keeps_the_graph_clock():
    """A technique whose tick takes 2 ms in a 1 kHz realtime loop: the loop skips the ticks it
    missed, and the technique had stepped its simulation one tick per tick run: simulated time
    fell behind the graph's, and the commands were the primary motion slowed down (a probe saw
    5.6 rad/s against a 3 rad/s limit, exit 0). It now steps the ticks between, so at every
    tick it runs, its simulation is at that tick's time, and the summary says how many."""
    import dataclasses
    import time as _time
    from secact.plugins.ff.technique import FfTechnique

    trace = []

    class _SlowFf(FfTechnique):
        def control(self, k, q, qd, qdd, inputs):
            trace.append((k, self.sim.time))
            _time.sleep(0.002)
            return super().control(k, q, qd, qdd, inputs)

    base = Host().registry.node_types["ff"]

    @hookimpl
    def secact_node_types():
        return [dataclasses.replace(base, name="slow_ff", cls=_SlowFf)]
    mod = types.ModuleType("test_slow_ff")
    mod.secact_node_types = secact_node_types
    registry = Host(extra_plugins=[("test_slow_ff", mod)]).registry
    graph = load_graph(CONFIGS / "tennis_ff.yaml", registry,
                       sets=["nodes.technique.type=slow_ff", "duration=0.4",
                             "nodes.log.params.path=/dev/null"])
    result = Runner(graph, registry, record="", mode="realtime").run()
    ks = [k for k, _ in trace]
    assert max(b - a for a, b in zip(ks, ks[1:])) > 1          # the loop did skip ticks
    dt = 1.0 / graph.rate_hz
    for k, t in trace[:150]:
        assert t == pytest.approx(k * dt, abs=1e-9), (k, t)    # simulated time = graph time
    caught = result.counters["technique"]["ticks_caught_up"]
    assert caught >= ks[-1] + 1 - len(ks) - result.counters["technique"].get("ticks_lost", 0)
    assert any(f"simulation stepped {caught} tick(s) that had not run" in line
               for line in result.summaries["technique"])
