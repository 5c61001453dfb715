"""What a command writes never replaces what it reads, nor another of its outputs, and a run
that cannot do what it says is refused before it starts (exit 2, nothing written): each of
these had ended with data lost or exit 0."""
from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from conftest import record_short_run, run_cli, run_cli_process

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
DEMO = CONFIGS / "demo_pipeline.yaml"


@pytest.fixture(scope="module")
def tennis_log(tmp_path_factory):
    """A short recorded tennis_ff run (a log every offline command reads)."""
    return record_short_run(tmp_path_factory.mktemp("log"), "tennis_ff")


@pytest.mark.parametrize("args", [
    ["export", "{log}", "--mcap", "{log}"],
    ["report", "{log}", "-o", "{log}"],
    ["metrics", "{log}", "--json", "{log}"],
    ["view", "{log}", "--filmstrip", "{log}"],
])
def test_an_offline_command_never_writes_over_the_log_it_reads(tennis_log, tmp_path, args):
    """`secact export L --mcap L` had shrunk a 2.5 MB log to 12 kB, then blamed the log."""
    log = tmp_path / "copy.lcmlog"
    shutil.copy(tennis_log, log)
    before = log.read_bytes()
    res = run_cli(*[a.format(log=log) for a in args])
    assert res.code == 2, res.out + res.err
    assert "would overwrite the log, which this command reads" in res.err, res.err
    assert log.read_bytes() == before


@pytest.fixture(scope="module")
def lab_run(tmp_path_factory):
    """A tennis_ff run recorded from a copy of the configs (graph, robot, motion) in a folder
    of its own: the files the offline commands read through the log."""
    d = tmp_path_factory.mktemp("lab")
    for sub in ("robots", "motions"):
        shutil.copytree(CONFIGS / sub, d / sub)
    shutil.copy(CONFIGS / "tennis_ff.yaml", d / "tennis_ff.yaml")
    log = d / "run.lcmlog"
    res = run_cli("run", str(d / "tennis_ff.yaml"), "--duration", "0.1", "--record", str(log),
                  "--no-progress", "--set", f"nodes.log.params.path={d / 'run.npz'}")
    assert res.code == 0, res.err
    return d, log


@pytest.mark.parametrize("args, target, what", [
    (["report", "{log}", "-o", "{t}"], "robots/simon.yaml", "the run's robot file"),
    (["export", "{log}", "--mcap", "{t}"], "tennis_ff.yaml", "the run's graph file"),
    (["export", "{log}", "--mcap", "{t}"], "motions/tennis_swing.yaml", "node 'source''s file"),
    (["metrics", "{log}", "--json", "{t}"], "tennis_ff.yaml", "the run's graph file"),
])
def test_an_offline_command_never_writes_over_a_file_the_log_names(lab_run, args, target, what):
    """`secact report run.lcmlog -o labarm.urdf` had replaced the lab's URDF, which the report
    itself had drawn, with HTML (exit 0); export onto the graph file likewise."""
    d, log = lab_run
    path = d / target
    before = path.read_bytes()
    res = run_cli(*[a.format(log=log, t=path) for a in args])
    assert res.code == 2, res.out + res.err
    assert f"would overwrite {what}" in res.err, res.err
    assert path.read_bytes() == before


def test_a_run_s_outputs_may_not_be_one_file_or_an_input(tmp_path):
    """--summary-json onto --record left the summary where "recorded:" said the log was; a
    sink writing the graph file replaced the graph with a zip; a sink writing the log."""
    log = tmp_path / "r.lcmlog"
    res = run_cli("run", str(DEMO), "--record", str(log), "--summary-json", str(log),
                  "--set", f"nodes.sink.params.path={tmp_path}/s.npz", "--no-progress")
    assert res.code == 2 and "--summary-json and --record are one file" in res.err, res.err
    assert not log.exists() and not (tmp_path / "s.npz").exists()
    res = run_cli("run", str(DEMO), "--record", str(log), "--no-progress",
                  "--set", f"nodes.sink.params.path={log}")
    assert res.code == 2 and "node 'sink' output" in res.err and "--record are one file" \
        in res.err, res.err
    graph = tmp_path / "g.yaml"
    graph.write_text(DEMO.read_text().replace("logs/demo_pipeline.npz", str(graph)))
    before = graph.read_text()
    res = run_cli("check", str(graph))
    assert res.code == 2 and "exists and is not an .npz: not overwritten" in res.err, res.err
    assert graph.read_text() == before


@pytest.mark.parametrize("path, words", [
    ("", "an empty path"),
    ("{tmp}", "is a folder: give the .npz file to write in it"),
    ("{tmp}/notes.txt", "exists and is not an .npz: not overwritten"),
])
def test_a_sink_path_it_cannot_or_must_not_write_is_refused_at_load(tmp_path, path, words):
    """A folder had given a traceback, then "wrote ..." and exit 0; a text file was replaced."""
    (tmp_path / "notes.txt").write_text("my notes\n")
    res = run_cli("check", str(DEMO), "--set", f"nodes.sink.params.path={path.format(tmp=tmp_path)}")
    assert res.code == 2 and "nodes.sink.params.path" in res.err and words in res.err, res.err
    assert (tmp_path / "notes.txt").read_text() == "my notes\n"


def test_a_sink_that_cannot_write_at_the_end_or_got_nothing_faults(node_harness, tmp_path):
    """Writing failed at the end (a path validation cannot foresee): a traceback in the log,
    then "wrote ..." and exit 0. A sink that got nothing replaced a good file with an empty
    one. Both are the node's faults now, and the earlier file stays."""
    from secact.msgtools import motion_sample
    h = node_harness("npz_sink", {"path": "/proc/secact_cannot_write.npz"})
    h.tick(motion=motion_sample(["a"], [0.1]))
    h.stop()
    assert len(h.faults) == 1 and h.faults[0].startswith(
        "could not write /proc/secact_cannot_write.npz"), h.faults
    assert h.node.summary() == ["/proc/secact_cannot_write.npz NOT written (see its fault)"]
    good = tmp_path / "good.npz"
    np.savez(good, x=np.arange(3))
    before = good.read_bytes()
    h = node_harness("npz_sink", {"path": str(good)})
    h.tick()
    h.stop()
    assert h.faults and "received nothing in the whole run" in h.faults[0], h.faults
    assert good.read_bytes() == before


@pytest.mark.parametrize("args, words", [
    (["--duration", "0.0001"], "--duration 0.0001 s at 1000 Hz is not one tick"),
    (["--set", "duration=0.0001"], "duration: 0.0001 s at 1000 Hz is not one tick"),
    (["--set", "clock.rate_hz=0.001"], "duration: 2 s at 0.001 Hz is not one tick"),
    (["--only", "sink"], "--only runs sink and leaves filter, source to other processes, but "
                         "the bus memq:// is this process's own"),
    (["--mode", "robot", "--clock-channel", "PRIMARY"],
     "the clock channel 'PRIMARY' is written by node 'source', which this process runs"),
])
def test_a_run_that_cannot_do_what_it_says_is_refused_before_it_starts(tmp_path, args, words):
    """0 ticks had run with exit 0 (and replaced a log); --only on the in-process bus and a
    robot clock written by the same process had waited 10 s and exited 1."""
    log = tmp_path / "keep.lcmlog"
    res = run_cli("run", str(DEMO), *args, "--record", str(log), "--no-progress", "--set",
                  f"nodes.sink.params.path={tmp_path}/s.npz")
    assert res.code == 2, res.out + res.err
    assert words in res.err, res.err
    assert not log.exists()


def test_a_number_with_an_underscore_is_no_duration():
    """float('1_0') is 10.0: `--duration 1_0` had run 10 s."""
    res = run_cli_process("run", str(DEMO), "--duration", "1_0", "--no-record")
    assert res.returncode == 2 and "'1_0' is not a number" in res.stderr, res.stderr


def test_an_output_that_cannot_be_written_is_refused_before_the_work(tennis_log, tmp_path):
    """`report -o DIR` had computed for 10 s and then failed; `metrics --json DIR` had
    printed its whole table first."""
    for args in (["report", str(tennis_log), "-o", str(tmp_path)],
                 ["metrics", str(tennis_log), "--json", str(tmp_path)]):
        r = run_cli(*args)
        assert r.code == 2 and "a folder, not a file" in r.err, r.err
        assert "secondary" not in r.out   # nothing computed, nothing printed
    blocker = tmp_path / "file"
    blocker.write_text("x")
    r = run_cli("report", str(tennis_log), "-o", str(blocker / "r.html"))
    assert r.code == 2 and f"{blocker} is not a folder" in r.err, r.err
