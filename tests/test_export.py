"""`secact export`: every message type a log holds becomes valid JSON in the MCAP (a push's
wrenches, NaN values), and a failed export leaves an earlier file of that name as it was."""
from __future__ import annotations

import json

import lcm
import pytest

from conftest import run_cli
from secact.msgs import external_force_t, joint_state_t, wrench_t


def _state(tick: int, q: list) -> joint_state_t:
    m = joint_state_t()
    m.utime, m.tick = tick * 1000, tick
    m.names = [f"j{i}" for i in range(len(q))]
    m.n = len(q)
    m.q, m.qd, m.tau = list(q), [0.0] * len(q), [0.0] * len(q)
    return m


def _push(tick: int) -> external_force_t:
    m = external_force_t()
    m.utime, m.tick = tick * 1000, tick
    m.names, m.n, m.tau_ext = ["j0", "j1"], 2, [0.5, -0.25]
    w = wrench_t()
    w.link, w.point, w.force, w.torque = "torso", [0.1, 0.0, 0.4], [-16.0, 0.0, 0.0], [0.0] * 3
    m.wrenches, m.n_wrenches, m.confidence = [w], 1, 0.75
    return m


def _log(path, events) -> None:
    log = lcm.EventLog(str(path), "w", overwrite=True)
    for channel, msg in events:
        log.write_event(msg.utime, channel, msg.encode())
    log.close()


def _messages(path) -> dict:
    from mcap.reader import make_reader
    out: dict = {}
    with open(path, "rb") as fh:
        for schema, channel, msg in make_reader(fh).iter_messages():
            # strict JSON: a bare NaN token is refused (as Foxglove's JSON.parse refuses it)
            out.setdefault(channel.topic, []).append(
                json.loads(msg.data, parse_constant=lambda c: pytest.fail(f"{c} in JSON")))
    return out


def test_a_push_s_wrenches_and_its_confidence_are_exported(tmp_path):
    """The wrench's fields had been read with the message's confidence on each wrench: every
    log with a push failed with an AttributeError."""
    log = tmp_path / "push.lcmlog"
    _log(log, [("PUSH_TRUTH", _push(0)), ("MEASURED", _state(0, [0.0, 0.1]))])
    r = run_cli("export", str(log), "--mcap", str(tmp_path / "push.mcap"))
    assert r.code == 0, r.err
    (push,) = [v for k, v in _messages(tmp_path / "push.mcap").items() if "PUSH_TRUTH" in k]
    assert push[0]["confidence"] == 0.75
    assert push[0]["wrenches"] == [{"link": "torso", "point": [0.1, 0.0, 0.4],
                                    "force": [-16.0, 0.0, 0.0], "torque": [0.0, 0.0, 0.0]}]


def test_non_finite_values_are_null_in_the_json(tmp_path):
    log = tmp_path / "nan.lcmlog"
    _log(log, [("MEASURED", _state(0, [0.0, float("nan")])),
               ("MEASURED", _state(1, [float("inf"), 0.2]))])
    r = run_cli("export", str(log), "--mcap", str(tmp_path / "nan.mcap"))
    assert r.code == 0, r.err
    (states,) = _messages(tmp_path / "nan.mcap").values()
    assert [s["position"] for s in states] == [[0.0, None], [None, 0.2]]
    assert states[0]["joints"]["j1"]["position"] is None


def test_a_failed_export_keeps_the_earlier_file(tmp_path):
    good = tmp_path / "good.lcmlog"
    _log(good, [("MEASURED", _state(0, [0.0, 0.1]))])
    out = tmp_path / "run.mcap"
    assert run_cli("export", str(good), "--mcap", str(out)).code == 0
    before = out.read_bytes()
    empty = tmp_path / "empty.lcmlog"
    _log(empty, [])
    r = run_cli("export", str(empty), "--mcap", str(out))
    assert r.code == 2, r.err
    assert out.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir() if p.name.endswith(".part")] == []


def test_an_export_that_fails_half_way_keeps_the_earlier_file(tmp_path, monkeypatch):
    """It had left a truncated MCAP (unreadable: 'CHANNEL record has length 6e15') over a
    good 10 MB file of the same name."""
    from secact.plugins.export import mcap_writer
    log = tmp_path / "run.lcmlog"
    _log(log, [("MEASURED", _state(k, [0.0, 0.1 * k])) for k in range(50)])
    out = tmp_path / "run.mcap"
    mcap_writer.export_mcap(log, out)
    before = out.read_bytes()
    seen = []

    def failing(type_name, m, t_ns, real=mcap_writer.to_json):
        seen.append(m.tick)
        if len(seen) > 20:
            raise RuntimeError("disk full")
        return real(type_name, m, t_ns)
    monkeypatch.setattr(mcap_writer, "to_json", failing)
    with pytest.raises(RuntimeError, match="disk full"):
        mcap_writer.export_mcap(log, out)
    assert len(seen) > 20 and out.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.lcmlog", "run.mcap"]


def _status(tick: int, state: int):
    from secact.msgs import node_status_t
    m = node_status_t()
    m.utime, m.tick, m.graph, m.node, m.process, m.state = tick * 1000, tick, "g", "driver", "p", state
    m.counter_names, m.counter_values, m.n_counters, m.message = [], [], 0, ""
    return m


def test_every_tool_says_a_run_did_not_end_and_an_event_did_not_decode(tmp_path, caplog):
    """A killed run's log had read as a whole run, and a corrupted event had been dropped
    without a word by metrics, export and view (only the report said so)."""
    from secact.msgs import node_status_t
    from secact.plugins.report.logdata import load_log
    from secact.scheduler import STATUS_CHANNEL
    killed = tmp_path / "killed.lcmlog"
    _log(killed, [("MEASURED", _state(k, [0.0, 0.1])) for k in range(30)]
         + [(STATUS_CHANNEL, _status(20, node_status_t.RUNNING))])
    load_log(killed)
    assert "the run did not end: no node reported its end (the last status is of tick 20" \
        in caplog.text
    caplog.clear()
    done = tmp_path / "done.lcmlog"
    _log(done, [("MEASURED", _state(k, [0.0, 0.1])) for k in range(30)]
         + [(STATUS_CHANNEL, _status(29, node_status_t.DONE))])
    load_log(done)
    assert caplog.text == ""
    data = bytearray(done.read_bytes())
    at = data.index(b"MEASURED", len(data) // 2) + len(b"MEASURED")
    data[at:at + 8] = b"\xff" * 8   # a state's fingerprint: an event no type decodes
    bad = tmp_path / "bad.lcmlog"
    bad.write_bytes(bytes(data))
    load_log(bad)
    assert "1 event(s) could not be decoded and are left out (MEASURED: 1)" in caplog.text


def test_an_mcap_must_be_named_so(tmp_path):
    """`export --mcap report.html` had written an MCAP under an .html name without a word."""
    log = tmp_path / "run.lcmlog"
    _log(log, [("MEASURED", _state(0, [0.0, 0.1]))])
    r = run_cli("export", str(log), "--mcap", str(tmp_path / "report.html"))
    assert r.code == 2 and "--mcap: an MCAP file's name ends in .mcap" in r.err, r.err
    assert not (tmp_path / "report.html").exists()
