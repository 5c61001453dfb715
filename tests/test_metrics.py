"""Motion-quality metrics (plugin ``metrics``): every measure against a synthetic signal with a
known answer (a pure delay, a damped oscillator, a minimum-jerk movement, white noise, a static
ride), the whole library on a hand-written LCM log with known secondary motion, and the line at
the end of ``secact run`` against ``secact metrics`` on the same log (one code path)."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from conftest import CONFIGS, run_cli
from secact.plugins.metrics import signals as sg
from secact.plugins.metrics.chains import chains, coordination_parents, end_effector_paths
from secact.plugins.metrics.compute import compute_log
from secact.plugins.metrics.tables import ldlj

FS = 1000.0


def smooth_noise(n, seed, cutoff=5.0):
    """Band-limited random motion (a broadband signal whose lag is unambiguous)."""
    rng = np.random.default_rng(seed)
    return sg.lowpass(rng.standard_normal(n), FS, cutoff)


def min_jerk(t, t0, t1, a):
    """Minimum-jerk movement from 0 to ``a`` between ``t0`` and ``t1`` (rest outside)."""
    tau = np.clip((t - t0) / (t1 - t0), 0, 1)
    return a * (10 * tau ** 3 - 15 * tau ** 4 + 6 * tau ** 5)


def free_oscillation(t, a, f_hz, zeta):
    """Free response of a damped oscillator released at rest from ``a`` at t = 0."""
    w = 2 * math.pi * f_hz
    s, wd = zeta * w, w * math.sqrt(1 - zeta ** 2)
    return a * np.exp(-s * t) * (np.cos(wd * t) + s / wd * np.sin(wd * t))


# ---------------------------------------------------------------------- pure delay
def test_pure_delay_lag_correlation_coherence():
    x = smooth_noise(8000, 1)
    y = sg.shift(x, FS, 0.037)
    lag, r = sg.best_lag(x, y, FS, 0.3)
    assert lag == pytest.approx(0.037, abs=5e-4)
    assert r > 0.98
    back, _ = sg.best_lag(y, x, FS, 0.3)   # the parent follows the child: a negative lag
    assert back == pytest.approx(-0.037, abs=5e-4)
    lag_i, r_i = sg.best_lag(x, -y, FS, 0.3)  # anti-phase follower: same lag, r < 0
    assert lag_i == pytest.approx(0.037, abs=5e-4) and r_i < -0.98
    assert sg.coherence(x, y, FS, (0.2, 10.0)) > 0.85
    assert sg.correspondence([(r, 1.0), (r_i, 1.0)]) > 0.98


def test_a_lag_beyond_the_search_is_not_reported_as_the_edge():
    x = smooth_noise(8000, 2)
    assert sg.measured_lag(x, sg.shift(x, FS, 0.037), FS, 0.3)[0] == pytest.approx(0.037,
                                                                                  abs=5e-4)
    t = np.arange(6000) / FS
    bump = np.exp(-((t - 2.0) / 0.4) ** 2)     # one slow bump, a copy 0.5 s later: beyond the
    far = sg.shift(bump, FS, 0.5)              # +-0.3 s searched, best_lag gives the edge
    assert sg.best_lag(bump, far, FS, 0.3)[0] == pytest.approx(0.3, abs=2e-3)
    assert sg.measured_lag(bump, far, FS, 0.3) == (None, None)


def test_transport_delay_of_a_delayed_copy():
    t = np.arange(4000) / FS
    prim = np.stack([min_jerk(t, 0.5, 1.5, 1.0), min_jerk(t, 1.0, 2.5, -0.5), 0 * t], axis=1)
    meas = sg.shift(prim, FS, 0.012)
    assert sg.transport_delay(prim, meas, FS) == pytest.approx(0.012, abs=1e-3)
    assert sg.transport_delay(0 * prim, meas, FS) == 0.0   # no primary motion: no delay


# ---------------------------------------------------------------------- damped oscillator
@pytest.mark.parametrize("zeta,f_hz", [(0.1, 2.0), (0.25, 1.2)])
def test_damped_oscillator_follow_through(zeta, f_hz):
    t = np.arange(int(8 * FS)) / FS
    e = 0.01 + free_oscillation(t, 0.05, f_hz, zeta)       # rest at 0.01 rad
    ft = sg.follow_through(e, FS, settle_frac=0.1)
    sigma = zeta * 2 * math.pi * f_hz
    half_period = 0.5 / (f_hz * math.sqrt(1 - zeta ** 2))
    assert ft["settled"]
    assert ln10_over(sigma) - half_period - 0.01 <= ft["decay_time"] <= ln10_over(sigma) + 0.01
    assert ft["overshoot"] == pytest.approx(math.exp(-math.pi * zeta / math.sqrt(1 - zeta ** 2)),
                                            abs=0.01)
    assert ft["residual_hz"] == pytest.approx(f_hz * math.sqrt(1 - zeta ** 2), abs=0.05)
    assert ft["ring_ratio"] < 0.1
    # residual RMS: of the free response about its rest value
    assert ft["residual_rms"] == pytest.approx(np.sqrt(np.mean((e - 0.01) ** 2)), rel=0.02)


def ln10_over(sigma):
    return math.log(10) / sigma


def test_undamped_ring_does_not_settle():
    t = np.arange(int(1.0 * FS)) / FS
    e = 0.0125 * np.sin(2 * math.pi * 1.67 * t + 0.3)   # SIL's wrist: rings without decay
    ft = sg.follow_through(e, FS)
    assert not ft["settled"]
    assert ft["ring_ratio"] == pytest.approx(1.0, abs=0.3)
    assert ft["residual_hz"] == pytest.approx(1.67, abs=0.1)
    assert ft["residual_rms"] == pytest.approx(0.0125 / math.sqrt(2), rel=0.15)


def test_motion_stop():
    t = np.arange(4000) / FS
    v = np.gradient(min_jerk(t, 0.5, 3.0, 1.0), 1 / FS)
    stop = sg.motion_stop(np.abs(v), FS, frac=0.02)
    tau = 1 - 0.0359   # 30 tau^2 (1 - tau)^2 = 0.02 * 1.875 near the end
    assert stop == pytest.approx(0.5 + 2.5 * tau, abs=0.01)
    assert sg.motion_stop(np.abs(v[:2990]), FS) is None     # still moving at the end
    assert sg.motion_stop(0 * v, FS) is None


# ---------------------------------------------------------------------- minimum jerk
@pytest.mark.parametrize("cutoff", [None, 10.0])
def test_minimum_jerk_dimensionless_and_mean_squared(cutoff):
    for T, a in ((1.0, 0.5), (2.5, -1.2)):
        t = np.arange(int(T * FS) + 1) / FS
        x = min_jerk(t, 0.0, T, a)
        dj = sg.dimensionless_jerk(x, FS, cutoff)
        assert dj == pytest.approx(720.0, rel=0.02)         # duration and amplitude free
        assert ldlj(dj) == pytest.approx(-math.log(720.0), abs=0.02)
        # integral of jerk^2 = 720 a^2 / T^5, over T seconds
        assert sg.mean_squared_jerk(x, FS, cutoff) == pytest.approx(720 * a ** 2 / T ** 6, rel=0.02)


def test_minimum_jerk_path_in_space_and_oscillation_is_rougher():
    t = np.arange(1501) / FS
    s = min_jerk(t, 0.0, 1.5, 1.0)
    path = np.outer(s, [0.3, -0.1, 0.2]) + [0.1, 0.2, 0.9]
    assert sg.dimensionless_jerk(path, FS) == pytest.approx(720.0, rel=0.02)
    wobbly = s + 0.02 * np.sin(2 * math.pi * 4 * t)
    assert sg.dimensionless_jerk(wobbly, FS) > 2 * 720


# ---------------------------------------------------------------------- white noise
def test_white_noise_spectrum_and_no_coordination():
    rng = np.random.default_rng(7)
    x, y = rng.standard_normal((2, 20000))
    below, above = sg.band_shares(x, FS, 0.5, 10.0)
    assert above == pytest.approx(490 / 500, abs=0.01)
    assert below < 0.005
    assert sg.coherence(x, y, FS, (0.2, 10.0)) < 0.2
    _, r = sg.best_lag(x, y, FS, 0.3)
    assert abs(r) < 0.05
    assert sg.dynamic_share(y, x) > 0.99
    st = sg.amplitude_stats(0.01 * x)
    assert st["rms"] == pytest.approx(0.01, rel=0.02)
    assert st["variance"] == pytest.approx(1e-4, rel=0.04)


def test_spectrum_bands_of_pure_tones():
    t = np.arange(10000) / FS
    below, above = sg.band_shares(np.sin(2 * math.pi * 0.2 * t), FS)
    assert below > 0.95 and above < 1e-3
    below, above = sg.band_shares(np.sin(2 * math.pi * 20 * t), FS)
    assert above > 0.99 and below < 1e-3
    st = sg.amplitude_stats(0.3 * np.sin(2 * math.pi * 2 * t))
    assert st["p2p"] == pytest.approx(0.6, rel=1e-3)
    assert st["rms"] == pytest.approx(0.3 / math.sqrt(2), rel=1e-3)


# ---------------------------------------------------------------------- static ride
def test_static_ride_has_no_dynamic_share():
    t = np.arange(4000) / FS
    parent = 0.2 * np.sin(2 * math.pi * 0.4 * t) + min_jerk(t, 1.0, 2.0, 0.1)
    ride = 0.4 * parent + 0.02
    assert sg.dynamic_share(ride, parent) < 1e-9
    osc = 0.01 * np.sin(2 * math.pi * 3.0 * t)          # plus motion of its own
    share = sg.dynamic_share(ride + osc, parent)
    assert share == pytest.approx(np.var(osc) / np.var(ride + osc), rel=0.05)
    assert sg.dynamic_share(0 * t, parent) is None


# ---------------------------------------------------------------------- robot model
def test_chains_parents_and_end_effectors_of_simon():
    from secact.model import Kinematics, load_robot
    model = load_robot(CONFIGS / "robots" / "simon.yaml")
    ch = {c.name: c for c in chains(model)}
    assert set(ch) == {"left_hand", "right_hand"}
    assert ch["left_hand"].joints[:3] == ("torso_yaw", "torso_pitch", "left_shoulder_x")
    assert ch["left_hand"].joints[-1] == "left_wrist_y"
    par = coordination_parents(model)
    # the flexion cascade: torso lean -> shoulder -> elbow -> wrist (parallel axes)
    assert par["left_shoulder_x"] == "torso_pitch"
    assert par["left_elbow_x"] == "left_shoulder_x"
    assert par["left_wrist_x"] == "left_elbow_x"
    assert par["torso_yaw"] is None
    rng = np.random.default_rng(3)
    q = rng.uniform(-0.5, 0.5, (5, model.dof))
    paths = end_effector_paths(model, model.joint_names, q, ["left_hand", "right_hand"])
    kin = Kinematics(model)
    for k in range(5):
        assert np.allclose(paths["left_hand"][k], kin.point_world("left_hand", q[k]))


# ---------------------------------------------------------------------- a whole log
def _write_log(path, rows_by_channel):
    import lcm
    log = lcm.EventLog(str(path), "w", overwrite=True)
    for utime, channel, msg in sorted(rows_by_channel, key=lambda r: (r[0], r[1])):
        log.write_event(utime, channel, msg.encode())
    log.close()


def synthetic_log(path, *, with_arm=True, nan_ticks=None, n=6000):
    """SIMON's joints: the right shoulder does a minimum-jerk primary movement (0.5-2.0 s) that
    the measured state follows 6 ms late; the left arm is secondary: the shoulder rises with
    the movement and swings freely (damped, 1.5 Hz, zeta 0.15) once it stops; elbow and wrist
    follow 40 ms and 30 ms later."""
    from secact.model import load_robot
    from secact.msgs import graph_info_t, joint_state_t, motion_sample_t
    model = load_robot(CONFIGS / "robots" / "simon.yaml")
    names = model.joint_names
    t = np.arange(n) / FS
    prim = np.zeros((n, len(names)))
    prim[:, names.index("right_shoulder_x")] = min_jerk(t, 0.5, 2.0, 1.0)
    meas = sg.shift(prim, FS, 0.006)
    if with_arm:
        sh = np.where(t < 2.0, min_jerk(t, 0.5, 2.0, 0.05),
                      free_oscillation(np.clip(t - 2.0, 0, None), 0.05, 1.5, 0.15))
        meas[:, names.index("left_shoulder_x")] = sh
        meas[:, names.index("left_elbow_x")] = 0.6 * sg.shift(sh, FS, 0.040)
        meas[:, names.index("left_wrist_x")] = 0.4 * sg.shift(sh, FS, 0.070)
    clean = meas.copy()
    if nan_ticks is not None:   # a joint that read NaN for a while (an encoder fault)
        meas[nan_ticks, names.index("left_elbow_x")] = np.nan
    qd = np.gradient(prim, 1 / FS, axis=0)
    rows = []
    info = graph_info_t()
    info.name, info.file, info.base_dir = "synthetic", "", str(CONFIGS)
    info.robot = str(CONFIGS / "robots" / "simon.yaml")
    info.yaml = ("name: synthetic\nclock: {mode: lockstep, rate_hz: 1000}\nnodes:\n"
                 "  source: {type: keyframes, outputs: {motion: PRIMARY}}\n"
                 "  driver: {type: robot_driver, outputs: {state: MEASURED}}\n")
    info.only = ""
    rows.append((0, "SECACT_GRAPH", info))
    for k in range(n):
        m = motion_sample_t()
        m.utime, m.tick, m.n, m.names = k * 1000, k, len(names), names
        m.q, m.qd, m.qdd = list(prim[k]), list(qd[k]), [0.0] * len(names)
        s = joint_state_t()
        s.utime, s.tick, s.n, s.names = k * 1000, k, len(names), names
        s.q, s.qd, s.tau = list(meas[k]), [0.0] * len(names), [0.0] * len(names)
        rows += [(k * 1000, "PRIMARY", m), (k * 1000, "MEASURED", s)]
    _write_log(path, rows)
    return t, clean, names


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    d = tmp_path_factory.mktemp("metrics")
    run = d / "synthetic.lcmlog"
    ctl = d / "control.lcmlog"
    t, meas, names = synthetic_log(run)
    synthetic_log(ctl, with_arm=False)
    return run, ctl, t, meas, names


def test_library_on_a_log_with_known_secondary_motion(logs, registry):
    run, _ctl, t, meas, names = logs
    m = compute_log(run, registry)
    assert m.delay_s == pytest.approx(0.006, abs=1e-3)
    assert m.reference == "primary"
    # the primary joint tracks (delay removed): no secondary motion of its own
    assert m.joints["right_shoulder_x"].rms < 1e-3
    sh = meas[:, names.index("left_shoulder_x")]
    assert m.joints["left_shoulder_x"].rms == pytest.approx(np.sqrt(np.mean(sh ** 2)), rel=1e-6)
    assert m.joints["left_shoulder_x"].p2p == pytest.approx(np.ptp(sh), rel=1e-6)
    el, wr = m.joints["left_elbow_x"], m.joints["left_wrist_x"]
    assert el.parent == "left_shoulder_x" and wr.parent == "left_elbow_x"
    assert el.lag_s == pytest.approx(0.040, abs=2e-3) and el.xcorr > 0.95
    assert wr.lag_s == pytest.approx(0.030, abs=2e-3) and wr.xcorr > 0.95
    left = next(c for c in m.chains if c.name == "left_hand")
    assert left.cascade and left.stc > 0.95
    assert [p[:2] for p in left.pairs] == [("left_shoulder_x", "left_elbow_x"),
                                          ("left_elbow_x", "left_wrist_x")]
    # follow-through: the primary stops ~0.05 s before the swing is released at 2.0 s
    assert m.stop_s == pytest.approx(1.946, abs=0.01)
    ft = m.joints["left_shoulder_x"].follow_through
    zeta, f = 0.15, 1.5
    assert ft["overshoot"] == pytest.approx(math.exp(-math.pi * zeta / math.sqrt(1 - zeta ** 2)),
                                            abs=0.02)
    assert ft["residual_hz"] == pytest.approx(f * math.sqrt(1 - zeta ** 2), abs=0.06)
    assert ft["settled"]
    sigma = zeta * 2 * math.pi * f
    assert ft["decay_time"] == pytest.approx(2.0 - m.stop_s + math.log(10) / sigma, abs=0.35)
    # the end effector: forward kinematics of the measured angles moves the left hand
    assert left.ee_msj > 0 and left.ee_dimensionless_jerk > 0
    right = next(c for c in m.chains if c.name == "right_hand")
    assert right.ee_rms < 1e-3                          # tracking, the delay removed
    from secact.model import Kinematics, load_robot
    model = load_robot(CONFIGS / "robots" / "simon.yaml")
    kin = Kinematics(model)
    order = [names.index(n) for n in model.joint_names]
    step = 5                                            # 200 Hz, as Options.ee_rate_hz
    disp = np.array([kin.point_world("left_hand", qk[order]) - kin.point_world(
        "left_hand", np.zeros(model.dof)) for qk in meas[::step]])  # the left arm's reference: 0
    assert left.ee_rms == pytest.approx(np.sqrt(np.mean((disp ** 2).sum(axis=1))), rel=1e-9)
    assert left.ee_variance == pytest.approx(np.var(disp, axis=0).sum(), rel=1e-9)
    # one line, from the same numbers
    line = m.summary_line()
    assert "left_shoulder_x" in line and "left_hand 1.00 (2/2 pairs cascade)" in line


def test_control_log_is_the_reference(logs, registry):
    run, ctl, t, meas, names = logs
    m = compute_log(run, registry, control=ctl)
    assert m.reference.startswith("control") and m.delay_s is None
    assert m.joints["right_shoulder_x"].rms == 0.0      # identical in both runs
    assert next(c for c in m.chains if c.name == "right_hand").ee_rms == 0.0
    sh = meas[:, names.index("left_shoulder_x")]
    assert m.joints["left_shoulder_x"].rms == pytest.approx(np.sqrt(np.mean(sh ** 2)), rel=1e-6)


def test_cli_metrics_json_and_joint_selection(logs, tmp_path):
    run, ctl, *_ = logs
    js = tmp_path / "m.json"
    r = run_cli("metrics", str(run), "--joints", "left_*", "--json", str(js))
    assert r.code == 0, r.err
    assert "left_elbow_x" in r.out and "right_shoulder_x" not in r.out.split("chain")[0]
    data = json.loads(js.read_text())["runs"][0]
    assert set(data["joints"]) == {n for n in data["joints"] if n.startswith("left_")}
    assert data["joints"]["left_elbow_x"]["lag_s"] == pytest.approx(0.040, abs=2e-3)
    assert data["chains"][0]["cascade"] is True


@pytest.mark.parametrize("args,needle", [
    (["missing.lcmlog"], "missing.lcmlog: log file not found"),
    (["LOG", "--joints", "nope*"], "matches none of the log's joints"),
    (["LOG", "LOG", "--control", "CTL", "--control", "CTL", "--control", "CTL"], "--control given 3 times for 2 logs"),
])
def test_cli_metrics_bad_input_is_one_line(logs, args, needle):
    run, ctl, *_ = logs
    args = [str(run) if a == "LOG" else str(ctl) if a == "CTL" else a for a in args]
    r = run_cli("metrics", *args)
    assert r.code == 2
    assert needle in r.err and len(r.err.strip().splitlines()) == 1 and "Traceback" not in r.err


def test_log_without_measured_state_is_refused(tmp_path):
    from secact.msgs import motion_sample_t
    m = motion_sample_t()
    m.utime, m.tick, m.n, m.names, m.q, m.qd, m.qdd = 0, 0, 1, ["a"], [0.0], [0.0], [0.0]
    log = tmp_path / "prim_only.lcmlog"
    _write_log(log, [(0, "PRIMARY", m)])
    r = run_cli("metrics", str(log))
    assert r.code == 2 and "no measured joint state" in r.err and str(log) in r.err


def test_run_line_equals_the_library_on_its_log(tmp_path, registry):
    """The line at the end of `secact run` is what the library computes from the run's log."""
    log = tmp_path / "ff.lcmlog"
    r = run_cli("run", str(CONFIGS / "tennis_ff.yaml"), "--duration", "1.2", "--record", str(log),
                "--no-progress", "--set", f"nodes.log.params.path={tmp_path / 'ff.npz'}")
    assert r.code == 0, r.err
    lines = [ln for ln in r.out.splitlines() if ln.startswith("motion quality:")]
    assert len(lines) == 1
    assert lines[0] == compute_log(log, registry).summary_line()
    assert "STC left_hand" in lines[0]
    r = run_cli("metrics", str(log))
    assert lines[0] in r.out.splitlines()


def test_unrecorded_run_says_so(tmp_path):
    r = run_cli("run", str(CONFIGS / "demo_pipeline.yaml"), "--duration", "0.05", "--no-record",
                "--no-progress", "--set", f"nodes.sink.params.path={tmp_path / 'x.npz'}")
    assert r.code == 0, r.err
    assert "motion quality: not measured (the run was not recorded)" in r.out


def test_report_has_the_motion_quality_section(logs, tmp_path):
    """`secact report` shows the same numbers (table per run) and the lag and secondary plots."""
    import base64
    import re
    run, *_ = logs
    page = tmp_path / "r.html"
    r = run_cli("report", str(run), "-o", str(page))
    assert r.code == 0, r.err
    html = page.read_text()
    i = html.index("<h2>Motion quality</h2>")
    sec = html[i:html.index("<h2", i + 10)]
    assert "left_hand: 1.00 (2/2)" in sec            # STC and cascading pairs of the log
    assert "left_shoulder_x" in sec and "lag after parent [ms]" in sec
    assert "+40" in sec and "+30" in sec              # the elbow's and the wrist's lags
    pngs = re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', sec)
    assert len(pngs) == 2 and all(base64.b64decode(p)[:4] == b"\x89PNG" for p in pngs)


def test_flat_metrics_for_objectives(logs, registry):
    run, *_ = logs
    flat = compute_log(run, registry).flat()
    assert flat["joint.left_elbow_x.lag_s"] == pytest.approx(0.040, abs=2e-3)
    assert flat["chain.left_hand.cascade"] == 1.0
    assert all(isinstance(v, float) and math.isfinite(v) for v in flat.values())


def test_a_log_too_large_for_the_free_memory_is_not_read_after_the_run(tmp_path, monkeypatch,
                                                                       registry):
    """The end-of-run line reads the whole log into memory: where that would need more than a
    quarter of the free memory (a long session on the robot PC) it says so and names the
    command that measures it, instead of risking an out-of-memory kill; with the memory there,
    it measures."""
    import types
    import secact.plugins.metrics as metrics
    log = tmp_path / "ff.lcmlog"
    r = run_cli("run", str(CONFIGS / "tennis_ff.yaml"), "--duration", "0.3", "--record", str(log),
                "--no-progress", "--set", f"nodes.log.params.path={tmp_path / 'ff.npz'}")
    assert r.code == 0, r.err
    result = types.SimpleNamespace(record=str(log), ok=True)
    size = log.stat().st_size
    monkeypatch.setattr(metrics, "_memory_available", lambda: 4 * metrics.MEMORY_PER_LOG_BYTE * size * 0.9)
    line, = metrics.secact_run_finished(result, registry)
    assert "not measured after the run" in line and f"secact metrics {log}" in line
    monkeypatch.setattr(metrics, "_memory_available", lambda: 4 * metrics.MEMORY_PER_LOG_BYTE * size * 1.1)
    line, = metrics.secact_run_finished(result, registry)
    assert line == compute_log(log, registry).summary_line()
    assert metrics._memory_available() is None or metrics._memory_available() > 0


def test_the_two_logs_of_a_split_run_are_measured_and_reported_as_one_run(tmp_path):
    """Each side of a split graph records what it published, so neither log alone holds the
    primary motion and the measured state together: `secact metrics` refused them ("no primary
    motion") and `secact report` showed two half runs. Given both, they are joined into the
    one run they are, with the figures of the same graph run in one process."""
    import os
    import subprocess
    import sys
    from conftest import run_cli_process
    graph = str(CONFIGS / "tennis_ff.yaml")
    short = ["--duration", "0.6", "--no-progress"]
    one = run_cli("run", graph, "--record", str(tmp_path / "one.lcmlog"), "--set",
                  f"nodes.log.params.path={tmp_path}/one.npz", *short)
    assert one.code == 0, one.err
    prefix = f"test_metrics_split_{os.getpid()}/"
    bus = ["--bus", "udpm://239.255.76.67:7667?ttl=0", "--set", f"channel_prefix={prefix}"]
    robot = subprocess.Popen([sys.executable, "-m", "secact", "run", graph, "--only", "driver",
                              "emulator", "--record", str(tmp_path / "robot.lcmlog"), *bus,
                              *short], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    tech = run_cli_process("run", graph, "--only", "source", "technique", "log", "--record",
                           str(tmp_path / "tech.lcmlog"), "--set",
                           f"nodes.log.params.path={tmp_path}/two.npz", *bus, *short)
    robot.communicate(timeout=120)
    assert robot.returncode == 0 and tech.returncode == 0, tech.stderr
    parts = [str(tmp_path / "robot.lcmlog"), str(tmp_path / "tech.lcmlog")]
    res = run_cli("metrics", *parts, "--json", str(tmp_path / "split.json"))
    assert res.code == 0, res.err
    assert "joined the parts of one split run of 'tennis_ff'" in res.out
    ref = run_cli("metrics", str(tmp_path / "one.lcmlog"), "--json", str(tmp_path / "one.json"))
    assert ref.code == 0
    (split,), (whole,) = (json.loads((tmp_path / f"{n}.json").read_text())["runs"]
                          for n in ("split", "one"))
    for key in ("log", "path"):
        split.pop(key, None), whole.pop(key, None)
    assert split == whole
    rep = run_cli("report", *parts, "-o", str(tmp_path / "r.html"))
    assert rep.code == 0, rep.err
    assert "joined the parts" in rep.out and "(1 log(s)" in rep.out
    # the viewer draws them as one run too (it had shown two rows, as two runs)
    view = run_cli("view", *parts, "--filmstrip", str(tmp_path / "s.png"))
    assert view.code == 0, view.err
    assert "joined the parts" in view.out and "(1 row(s)" in view.out, view.out
    # one part alone is still the part it is
    alone = run_cli("metrics", parts[0])
    assert alone.code != 0 and "joined" not in alone.out


def test_nan_samples_are_interpolated_over_and_named(tmp_path, registry):
    """One joint's NaN samples had ended metrics and report in a LAPACK error."""
    run = tmp_path / "nan.lcmlog"
    t, clean, names = synthetic_log(run, nan_ticks=slice(2500, 2600))
    m = compute_log(run, registry)
    assert any("MEASURED left_elbow_x: 100 NaN/infinite sample(s) at ticks 2500..2599, "
               "interpolated over" in n for n in m.notes), m.notes
    el = clean[:, names.index("left_elbow_x")]
    assert m.joints["left_elbow_x"].rms == pytest.approx(np.sqrt(np.mean(el ** 2)), rel=0.02)
    assert all(np.isfinite([j.rms for j in m.joints.values()]))
    r = run_cli("report", str(run), "-o", str(tmp_path / "nan.html"))
    assert r.code == 0, r.err


def test_a_control_log_shorter_than_the_run_is_noted(logs, tmp_path, registry):
    """It had been held at its last sample without a word."""
    from secact.plugins.report.logdata import load_log
    from secact.plugins.metrics.compute import compute
    run, _ctl, *_ = logs
    short = tmp_path / "short.lcmlog"
    synthetic_log(short, with_arm=False, n=2000)
    m = compute(load_log(run, registry), load_log(short, registry))
    assert any("the control log ends at tick 1999, the run at 5999" in n for n in m.notes), \
        m.notes


def test_the_most_secondary_joint_is_not_one_the_primary_moves(logs, registry):
    """A SIL run's right_shoulder_x (the swing's own tracking lag) had been named its "most
    secondary" joint, above the passive left arm."""
    from dataclasses import replace
    run, *_ = logs
    m = compute_log(run, registry)
    assert m.primary_joints == ["right_shoulder_x"]
    lagging = replace(m.joints["right_shoulder_x"], variance=10.0)
    m.joints["right_shoulder_x"] = lagging          # a lag larger than any secondary motion
    assert m.most_secondary().joint == "left_shoulder_x"


def test_the_json_says_its_units(logs, tmp_path):
    """`--json` had given rms in rad where the table prints deg, with no word of units."""
    run, *_ = logs
    out = tmp_path / "m.json"
    assert run_cli("metrics", str(run), "--json", str(out)).code == 0
    doc = json.loads(out.read_text())
    assert doc["units"]["joints.rms"] == "rad" and doc["units"]["chains.ee_rms"] == "m"
    joint = next(iter(doc["runs"][0]["joints"].values()))
    # every number field of a joint has its unit said
    assert {f"joints.{k}" for k, v in joint.items() if isinstance(v, float)} <= set(doc["units"])
