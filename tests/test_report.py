"""secact report: renders the page for short recorded runs (made here) and checks that it holds
the plots and Table I, that it is self-contained, and that Table I agrees with figures computed
independently from the runs' npz sinks."""
from __future__ import annotations

import base64
import re
from html import unescape

import numpy as np
import pytest

from conftest import CONFIGS, run_cli

DUR = "0.4"


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Short recordings: the tennis swing with SIL and without a technique, and hold_push long
    enough to include the push (it starts at 0.5 s)."""
    d = tmp_path_factory.mktemp("report")
    out = {}
    for tech in ("sil", "baseline"):
        log, npz = d / f"tennis_{tech}.lcmlog", d / f"tennis_{tech}.npz"
        r = run_cli("run", str(CONFIGS / f"tennis_{tech}.yaml"), "--duration", DUR, "--record",
                    str(log), "--no-progress", "--set", f"nodes.log.params.path={npz}")
        assert r.code == 0, r.err
        out[tech] = (log, npz)
    log = d / "hold_push.lcmlog"
    r = run_cli("run", str(CONFIGS / "hold_push.yaml"), "--duration", "0.7", "--record",
                str(log), "--no-progress")
    assert r.code == 0, r.err
    out["hold_push"] = (log, None)
    return d, out


def _report(d, logs, name, *extra):
    page = d / name
    r = run_cli("report", *map(str, logs), "-o", str(page), *extra)
    assert r.code == 0, r.err
    assert "report:" in r.out
    return page.read_text()


def _pngs(html):
    uris = re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', html)
    return [base64.b64decode(u) for u in uris]


@pytest.fixture(scope="module")
def page(runs):
    """One report over the three runs (rendering costs about a second per log)."""
    d, out = runs
    return _report(d, [out["sil"][0], out["baseline"][0], out["hold_push"][0]], "all.html")


def test_page_has_every_plot(page):
    html = page
    pngs = _pngs(html)
    # Per log: joint angles and driver interventions; the push plot for hold_push; one
    # comparison plot of the left arm; the motion-quality section's chain lags and one
    # secondary-motion plot per log; one filmstrip of the three runs; the design's trade-off for
    # each designed technique graph. All valid PNGs of some substance.
    designed = html.count('alt="design trade-off of')
    assert designed >= 1 and "Design: the trade-off of the gain search" in html
    assert len(pngs) == 3 * 2 + 1 + 1 + (1 + 3) + 1 + designed
    assert all(p.startswith(b"\x89PNG\r\n\x1a\n") and len(p) > 5000 for p in pngs)
    assert 'alt="joint angles of tennis_sil"' in html
    assert 'alt="driver interventions of tennis_sil"' in html
    assert "primary (task motion)" in html and "simulated (technique)" in html
    assert "measured (robot)" in html
    # Channel roles came from the graph recorded in the log.
    assert "graph recorded in the log" in html
    assert "TECH_SIM_STATE" in html
    # Late-input counts per node from SECACT_STATUS.
    assert "Late ticks and late inputs" in html and "<td class=\"l\">technique</td>" in html
    # Self-contained: no script, no stylesheet link, nothing fetched from anywhere.
    assert "<script" not in html and "<link" not in html
    assert not re.search(r'(src|href)="(https?:)?//', html)


def test_table1_over_several_logs_matches_the_runs(runs, page):
    d, out = runs
    html = page
    table = re.search(r'<table class="table1">(.*?)</table>', html, re.S).group(1)
    heads = re.findall(r"<th[^>]*>(.*?)</th>", table)
    assert heads[1:3] == ["sil", "baseline (tennis_baseline)"], heads
    rows = {unescape(re.sub("<[^>]+>", "", r[0])): r[1:] for r in
            (re.findall(r"<td[^>]*>(.*?)</td>", tr) for tr in re.findall(r"<tr>(.*?)</tr>", table))
            if r}
    # Independent Table I figures from the npz sink of each tennis run (SIMON_STATE, aligned
    # primary by tick), as bench/tennis_table.py computes them.
    for col, tech in enumerate(("sil", "baseline")):
        z = np.load(out[tech][1])
        names, q = list(z["state_names"]), z["state_q"]
        for dof in ("left_shoulder_x", "left_elbow_x", "left_wrist_x"):
            got = float(rows[f"{dof} variance [rad²]"][col])
            want = float(np.var(q[:, names.index(dof)]))
            assert got == pytest.approx(want, rel=2e-3, abs=1e-15), (tech, dof)
        mi = np.searchsorted(z["motion_tick"], z["state_tick"]).clip(0, len(z["motion_tick"]) - 1)
        mq, mn = z["motion_q"][mi], list(z["motion_names"])
        # the right arm's joints the primary motion moves (bench/tennis_table.py's primary
        # RMS): its held joints swing as secondary motion under a low-gain technique
        right = [n for n in names if n.startswith("right_") and np.ptp(mq[:, mn.index(n)]) > 1e-3]
        assert 0 < len(right) < 7
        err = np.stack([q[:, names.index(j)] - mq[:, mn.index(j)] for j in right], axis=1)
        got = float(rows["primary-joint RMS tracking error [rad]"][col])
        assert got == pytest.approx(float(np.sqrt(np.mean(err ** 2))), abs=6e-5), tech
    # Every log has its own section with its joint plot, plus one comparison plot.
    assert html.count('alt="joint angles of') == 3
    assert 'alt="Table I DOFs of every run"' in html
    # The push of hold_push is in the push table and plotted against its ground truth.
    push = re.search(r'<table class="push">(.*?)</table>', html, re.S).group(1)
    assert "torso_pitch" in push and "800" in push
    assert 'alt="pushes of hold_push"' in html


def test_log_without_recorded_graph_uses_graph_file_or_names(runs, tmp_path):
    """A log from another recorder (no SECACT_GRAPH event): --graph gives the roles; without
    it they are inferred from types and channel names."""
    import lcm
    d, out = runs
    src, bare = out["sil"][0], tmp_path / "bare.lcmlog"
    w = lcm.EventLog(str(bare), "w", overwrite=True)
    for ev in lcm.EventLog(str(src), "r"):
        if ev.channel != "SECACT_GRAPH":
            w.write_event(ev.timestamp, ev.channel, ev.data)
    w.close()
    from secact.plugins.report import load_log
    inferred = load_log(bare)
    assert inferred.graph_source == "inferred"
    roles = {s.channel: s.role for s in inferred.series.values()}
    assert roles["TECH_SIM_STATE"] == "simulated" and roles["PRIMARY"] == "primary"
    assert roles["MEASURED"] == "measured" and roles["ROBOT_PUSH_TRUTH"] == "push_truth"
    assert inferred.rate_hz == 1000.0  # from utime over tick
    html = _report(tmp_path, [bare], "bare_g.html", "--graph", str(CONFIGS / "tennis_sil.yaml"))
    assert "from --graph" in html and "<td class=\"l\">technique</td>" in html
    # another graph's roles are refused, naming what the log has and that graph does not
    # write (the F&F graph's roles had labelled a SIL log's run, the baseline's a technique's)
    r = run_cli("report", str(bare), "-o", str(tmp_path / "x.html"), "--graph",
                str(CONFIGS / "tennis_baseline.yaml"))
    assert r.code == 2 and "not recorded from graph" in r.err and "TECH_COMMAND" in r.err, r.err
    assert not (tmp_path / "x.html").exists()


def test_bad_input_is_one_line_exit_2(tmp_path):
    r = run_cli("report", str(tmp_path / "missing.lcmlog"))
    assert r.code == 2 and "log file not found" in r.err and r.err.count("\n") == 1
    junk = tmp_path / "junk.lcmlog"
    junk.write_bytes(b"this is not an LCM log at all" * 10)
    r = run_cli("report", str(junk))
    assert r.code == 2 and r.err.count("\n") == 1, r.err
    assert "not an LCM log (it does not start with an LCM event; a .lcmlog of 290 bytes)" \
        in r.err, r.err
    empty = tmp_path / "empty.lcmlog"
    empty.write_bytes(b"")
    r = run_cli("report", str(empty))
    assert r.code == 2 and "an empty file, not a log" in r.err, r.err


def test_a_log_cut_mid_event_is_read_up_to_it_and_said(runs, tmp_path):
    """A recording cut short (the run killed, the disk full) ends inside an event: the whole
    events before it are used, and the reader says where the log was cut, instead of passing
    a shorter run off as the whole one."""
    from secact.plugins.report.logdata import load_log
    d, out = runs
    whole = load_log(out["sil"][0])
    assert whole.truncated is None
    data = out["sil"][0].read_bytes()
    cut = tmp_path / "cut.lcmlog"
    cut.write_bytes(data[: len(data) * 2 // 3])
    part = load_log(cut)
    assert part.truncated is not None and "ends in the middle of an event" in part.truncated
    n = int(re.search(r"after event (\d+)", part.truncated).group(1))
    assert 0 < n and len(part.first("measured").tick) < len(whole.first("measured").tick)
    r = run_cli("metrics", str(cut))
    assert r.code == 0 and "note: the log ends in the middle of an event" in r.out, r.out
    # bytes overwritten in the middle: more left unread than one event holds is damage
    bad = bytearray(data)
    bad[len(data) // 4: len(data) // 4 + 100] = b"\x00" * 100
    (tmp_path / "rot.lcmlog").write_bytes(bytes(bad))
    rot = load_log(tmp_path / "rot.lcmlog")
    assert rot.truncated is not None and "the log is damaged at byte" in rot.truncated
    assert "this is corruption, not a cut" in rot.truncated


def test_logs_of_two_robots_are_refused_naming_both(runs, tmp_path):
    """Side by side, two robots' runs would set one robot's joints against another's in the
    tables and Table I: the report refuses them and says how to report them apart."""
    import sys
    from pathlib import Path
    robots = Path(__file__).resolve().parent / "robots"
    sys.path.insert(0, str(robots))
    from graphs import write_graph
    g = write_graph(tmp_path / "arm.yaml", robots / "plain_arm.urdf",
                    {"type": "hold", "params": {}}, duration=0.1)
    assert run_cli("run", str(g), "--no-progress").code == 0
    arm = tmp_path / "arm.lcmlog"
    d, out = runs
    r = run_cli("report", str(out["sil"][0]), str(arm), "-o", str(tmp_path / "x.html"))
    assert r.code == 2 and r.err.count("\n") == 1
    assert "plain_arm.urdf (4 joints" in r.err and "simon.yaml (16 joints)" in r.err
    assert f"secact report {arm}" in r.err and not (tmp_path / "x.html").exists()


def test_table1_joints_that_the_logged_robot_lacks_are_refused():
    """`secact report --dofs nojoint` printed a Table I row of dashes with exit 0."""
    from types import SimpleNamespace
    from secact.errors import ConfigError
    from secact.plugins.report.metrics import table1_joints
    measured = SimpleNamespace(names=["shoulder", "elbow"])
    run = SimpleNamespace(path="x.lcmlog", first=lambda kind: measured if kind == "measured" else None)
    with pytest.raises(ConfigError, match=r"x.lcmlog: --dofs: 'elbw' is no joint of the logged "
                                          r"robot; did you mean 'elbow'"):
        table1_joints([run], dofs=["elbw"])
    with pytest.raises(ConfigError, match=r"--primary: 'hip\*' is no joint"):
        table1_joints([run], dofs=["elbow"], primary=["hip*"])


def test_a_log_given_twice_is_noted(runs, tmp_path):
    d, out = runs
    log = str(out["sil"][0])
    r = run_cli("metrics", log, log, "--json", str(tmp_path / "m.json"))
    assert r.code == 0 and f"metrics: note: {log} is given 2 times" in r.out, r.out


def test_table1_takes_the_primary_joints_the_graphs_declare():
    """A design given --primary (shoulder, quill) leaves joints the clip moves (elbow, wrist
    roll) to the technique: their motion is the technique's secondary motion. Table I had
    taken "the joints the primary motion moves" for the primary ones: no secondary DOF left to
    show, and the secondary motion counted as 1.1 rad of tracking error. The primary joints a
    run's technique declares (primary_joints) now win; without one, the moved joints."""
    from types import SimpleNamespace
    import numpy as np
    from secact.plugins.report.metrics import table1_joints

    class _Series(SimpleNamespace):
        def __len__(self):
            return len(self.fields["q"])
    names = ["shoulder", "elbow", "quill", "wrist_roll"]
    t = np.linspace(0, 1, 50)[:, None]
    prim = _Series(names=names, fields={"q": np.hstack([t, 2 * t, 0.1 * t, 3 * t])})
    meas = _Series(names=names, fields={"q": np.hstack([t, 2.5 * t, 0.1 * t, 1 * t])})

    def run(graph):
        return SimpleNamespace(path="x.lcmlog", graph_data=graph,
                               node_kinds={"technique": "technique", "source": "source"},
                               first=lambda kind: {"measured": meas, "primary": prim}.get(kind))
    graph = {"nodes": {"source": {"type": "keyframes"},
                       "technique": {"type": "ff", "params": {"primary_joints": ["shoulder",
                                                                                 "quill"]}}}}
    dofs, primary = table1_joints([run(None), run(graph)])
    assert primary == ["shoulder", "quill"] and set(dofs) == {"elbow", "wrist_roll"}
    dofs, primary = table1_joints([run(None)])     # nothing declared: the joints it moves
    assert primary == names and dofs == []
