"""The per-tick trace (``--trace-ticks``): what it records, and how it names a late tick's cause.

The attribution is checked on traces with a known answer; the recording on real runs of the
demo pipeline (lockstep: no deadline, logs unchanged by tracing; realtime: every tick that ran
has a row, the late-tick count equals the runner's).
"""
from __future__ import annotations

from pathlib import Path

import lcm
import numpy as np

from secact.graph import load_graph
from secact.host import Host
from secact.scheduler import Runner
from secact.ticktrace import EXTRA_STATUS, explain, format_explanation, load

from conftest import run_cli_process as run_cli

ROOT = Path(__file__).resolve().parents[1]
DEMO = ROOT / "configs" / "demo_pipeline.yaml"


def _trace(n=200, nodes=("a", "b"), period_us=1000.0):
    rng = np.random.default_rng(1)
    node = np.stack([rng.uniform(90, 110, n), rng.uniform(190, 210, n)], axis=1)
    total = node.sum(axis=1) + rng.uniform(40, 60, n)
    start = rng.uniform(0, 50, n)
    end = start + total - period_us
    return {"nodes": np.array(nodes), "period_us": np.float64(period_us),
            "start": start.astype(np.float32), "node": node.astype(np.float32),
            "total": total.astype(np.float32), "end": end.astype(np.float32),
            "extra": np.zeros(n, np.uint8), "ran": np.ones(n, np.uint8)}


def _late(tr, k, **parts):
    for key, value in parts.items():
        if key == "between":
            continue
        if key in ("a", "b"):
            tr["node"][k, ("a", "b").index(key)] = value
        else:
            tr[key][k] = value
    tr["total"][k] = tr["node"][k].sum() + parts.get("between", 50.0)
    tr["end"][k] = tr["start"][k] + tr["total"][k] - tr["period_us"]


def test_explain_names_each_cause_with_a_known_answer():
    tr = _trace()
    assert explain(tr)["late"] == 0
    _late(tr, 10, b=1500.0)                        # one node spiked
    _late(tr, 11, start=900.0)                     # began late because tick 10 ran over
    _late(tr, 50, start=800.0)                     # the wait overshot
    _late(tr, 80, between=1200.0)                  # publishing / delivery
    _late(tr, 120, a=250.0, b=450.0, between=120.0, start=300.0)  # all a bit slow
    _late(tr, 121, a=105.0, b=205.0, between=55.0, start=0.0)
    tr["end"][121] = 30.0                          # late by a hair, status messages in it
    tr["extra"][121] = EXTRA_STATUS
    ex = explain(tr)
    causes = {k: c for k, _, c in ex["worst"]}
    assert ex["late"] == 6
    assert causes == {10: "node b", 11: "after a late tick", 50: "woke late",
                      80: "between nodes", 120: "spread", 121: "status messages"}
    assert ex["worst"][0][0] == 10   # sorted by lateness
    lines = format_explanation(ex)
    assert "node b 1" in lines[0] and "tick 10 +" in lines[1]


def test_lockstep_trace_has_every_tick_and_leaves_the_log_unchanged(tmp_path):
    reg = Host().registry
    graph = load_graph(DEMO, reg)
    Runner(graph, reg, record=str(tmp_path / "plain.lcmlog")).run()
    res = Runner(graph, reg, record=str(tmp_path / "traced.lcmlog"),
                 trace_ticks=str(tmp_path / "t.npz")).run()
    tr = load(tmp_path / "t.npz")
    assert list(tr["nodes"]) == list(graph.order)
    assert tr["ran"].sum() == res.ticks == len(tr["ran"])
    assert (tr["node"] > 0).all() and np.isnan(tr["end"]).all()
    assert (tr["total"] >= tr["node"].sum(axis=1) * 0.999).all()
    assert any("no late ticks" in line for line in res.trace_lines)
    ev = lambda p: [(e.timestamp, e.channel, e.data) for e in lcm.EventLog(str(p), "r")]
    assert ev(tmp_path / "plain.lcmlog") == ev(tmp_path / "traced.lcmlog")


def test_realtime_trace_counts_the_late_ticks_the_runner_counts(tmp_path):
    out = tmp_path / "rt.npz"
    r = run_cli("run", str(DEMO), "--mode", "realtime", "--duration", "0.5", "--no-record",
                "--no-progress", "--trace-ticks", str(out))
    assert r.returncode == 0, r.stderr
    tr = load(out)
    ran = tr["ran"].astype(bool)
    assert ran.sum() > 0 and np.isfinite(tr["end"][ran]).all()
    late = int((tr["end"][ran] > 0).sum())
    line = next(l for l in r.stdout.splitlines() if "late ticks:" in l and "cause" not in l)
    assert line.split("late ticks: ")[1].split()[0] == str(late)
    assert f"tick trace: {out}" in r.stdout


def test_a_bad_trace_target_is_refused_before_the_run_and_a_failed_write_fails_it(tmp_path):
    other = tmp_path / "notes.txt"
    other.write_text("keep me")
    for target, words in ((tmp_path, "is a directory"), (other, "is not an .npz file")):
        r = run_cli("run", str(DEMO), "--no-record", "--trace-ticks", str(target))
        assert r.returncode == 2 and words in r.stderr and "Traceback" not in r.stderr
    assert other.read_text() == "keep me"
    reg = Host().registry
    res = Runner(load_graph(DEMO, reg, sets=["duration=0.05"]), reg, record="",
                 trace_ticks="/dev/full").run()
    assert not res.ok and "could not write the tick trace" in res.faults["tick trace"][0]


def test_stall_witness_lines_late_ticks_up_with_its_records():
    """bench/stallwitness.py's attribution: a late tick counts as the machine's stall only when
    a witness was held off for at least half its lateness inside the tick's own window (its
    slot start to its end); a hold just before that window, or a short one, does not count."""
    import importlib.util
    import pytest
    path = Path(__file__).resolve().parents[1] / "bench" / "stallwitness.py"
    spec = importlib.util.spec_from_file_location("stallwitness", path)
    sw = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(sw)
    n = 4
    trace = {"end": np.array([-500.0, 2000.0, 1500.0, 800.0], np.float32),     # us past deadline
             "total": np.array([300.0, 3000.0, 2500.0, 1800.0], np.float32),   # us
             "start": np.zeros(n, np.float32),
             "ended_at": np.array([10.001, 10.005, 10.009, 10.013])}           # s
    # tick 1 ran 10.002 .. 10.005: held 2.5 ms inside it -> the machine's stall
    # tick 2 ran 10.0065 .. 10.009: held 1.2 ms, but ending 10.0064, before it -> not
    # tick 3 ran 10.0112 .. 10.013: held 0.3 ms inside (< half of 0.8 ms) -> not
    held = np.array([[10.0048, 0.0025], [10.0064, 0.0012], [10.0125, 0.0003]])
    ex = sw.explain_with(trace, {0: (held, 1000)})
    assert ex["late"] == 3 and ex["stalled"] == 1
    assert ex["worst_stalled_ms"] == pytest.approx(2.0)
    assert ex["worst_other_ms"] == pytest.approx(1.5)
    assert sw.explain_with({"end": trace["end"]}, {}) == {}


def test_a_tick_trace_too_large_to_make_is_refused_before_the_run():
    """Its arrays are made in full before the loop: a day at 100 kHz would take 270 GiB."""
    res = run_cli("run", str(DEMO), "--trace-ticks", "/tmp/never.npz", "--duration",
                  "86400", "--set", "clock.rate_hz=100000", "--no-record")
    assert res.returncode == 2 and "--trace-ticks: a trace of 8,640,000,000 ticks takes" \
        in res.stderr
