"""Push estimators (issue 6) on the emulated SIMON: the estimation figures on scripted torso and
forearm pushes against the emulator's ground truth, link identification, the dead band with no
push, and the localiser on exact generalized forces. Real exudyn simulation, real LCM graphs."""
from __future__ import annotations

import numpy as np
import pytest

from conftest import CONFIGS

CHANNELS = {"difference": "EST_DIFF", "momentum": "EST_MOMENTUM"}


def run_graph(path, log, sets=()):
    """Run a graph in this process, recording every channel to ``log``."""
    from secact.graph import load_graph
    from secact.host import Host
    from secact.scheduler import Runner
    host = Host()
    graph = load_graph(path, host.registry, list(sets))
    return Runner(graph, host.registry, record=str(log)).run()


@pytest.fixture(scope="module")
def estimation(tmp_path_factory):
    from secact.plugins.estimators.evaluate import figures, read_tracks
    log = tmp_path_factory.mktemp("est") / "est.lcmlog"
    run_graph(CONFIGS / "push_estimation.yaml", log)
    tracks = read_tracks(log, ["SIMON_PUSH_TRUTH", *CHANNELS.values()])
    truth = tracks["SIMON_PUSH_TRUTH"]
    return {name: figures(truth, tracks[ch]) for name, ch in CHANNELS.items()}, tracks


@pytest.mark.parametrize("name", list(CHANNELS))
def test_estimation_figures_on_torso_and_forearm_pushes(estimation, name):
    results, _ = estimation
    figs = results[name]
    assert [f.true_link for f in figs] == ["torso", "left_forearm"]
    for f in figs:
        assert f.corr >= 0.9, f
        assert f.peak_err <= 0.15, f
        assert f.link_ok, f
        assert f.onset_ms is not None and 0 <= f.onset_ms <= 20, f
        assert f.force_err <= 0.15, f     # the located force's magnitude too
        assert f.false_ticks == 0, f


def test_estimate_direction_and_confidence(estimation):
    _, tracks = estimation
    truth = tracks["SIMON_PUSH_TRUTH"]
    for ch in CHANNELS.values():
        e = tracks[ch]
        k = int(np.argmax(truth.force[:700]))       # the chest push's peak
        # pitch torque of a backward push is negative (leans the torso back) and matches
        j = 1
        assert np.sign(e.tau[k + 3, j]) == np.sign(truth.tau[k, j]) == -1
        assert e.conf[k + 3] > 0.8
        assert e.conf[:250].max() == 0.0              # before any push: nothing


def test_dead_band_suppresses_noise_without_push(tmp_path):
    from secact.plugins.estimators.evaluate import read_tracks
    log = tmp_path / "quiet.lcmlog"
    run_graph(CONFIGS / "push_estimation.yaml", log,
              ["nodes.emulator.params.pushes_file=null", "duration=0.5",
               "nodes.emulator.params.seed=11"])
    tracks = read_tracks(log, list(CHANNELS.values()))
    for ch, e in tracks.items():
        assert np.all(e.tau == 0.0), ch
        assert np.all(e.conf == 0.0) and all(l == "" for l in e.link), ch


def test_localizer_on_exact_generalized_forces():
    from secact.model import Kinematics, load_robot
    from secact.plugins.estimators import Localizer
    m = load_robot(CONFIGS / "robots" / "simon.yaml")
    kin = Kinematics(m)
    loc = Localizer(m, points={"torso": [[0.125, 0, 0.4], [-0.125, 0, 0.4]],
                               "right_upper_arm": [[0.045, 0, -z] for z in (0.1, 0.2)]})
    q = np.zeros(m.dof)
    q[m.joint_index("right_shoulder_x")] = 0.6
    q[m.joint_index("right_elbow_x")] = 1.0
    for link, point, force in [("torso", (0.125, 0, 0.4), (-300.0, 0, 0)),
                               ("right_forearm", (0, 0, -0.12), (-30.0, 5.0, 10.0)),
                               # off the arm's axis and sideways: every shoulder DOF feels it
                               ("right_upper_arm", (0.045, 0, -0.2), (-10.0, 15.0, 0))]:
        tau = kin.jacobian(link, q, point)[:3].T @ np.array(force)
        r = loc.locate(q, tau)
        assert r.link == link
        assert r.residual < 0.02
        assert np.linalg.norm(r.tau - tau) < 0.02 * np.linalg.norm(tau)
    assert loc.locate(q, np.zeros(m.dof)) is None
