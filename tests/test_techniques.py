"""Each technique produces secondary motion on the passive left arm of the emulated robot
(variance above the baseline's) in a short tennis-swing run; schema, loops and cache checks."""
from __future__ import annotations

import numpy as np
import pytest

from conftest import CONFIGS, run_cli

DOFS = ("left_shoulder_x", "left_elbow_x", "left_wrist_x")


def _run(name, tmp_path, *extra):
    npz = tmp_path / f"{name}.npz"
    args = ["run", str(CONFIGS / f"tennis_{name}.yaml"), "--no-progress", "--no-record",
            "--duration", "2.0", "--set", f"nodes.log.params.path={npz}", *extra]
    if name == "eigen":
        args += ["--set", f"nodes.technique.params.cache_dir={tmp_path / 'cache'}"]
    res = run_cli(*args)
    assert res.code == 0, res.err + res.out
    z = np.load(npz)
    names = list(z["state_names"])
    var = np.array([np.var(z["state_q"][:, names.index(d)]) for d in DOFS])
    return var, res.out, z


@pytest.fixture(scope="module")
def baseline(tmp_path_factory):
    return _run("baseline", tmp_path_factory.mktemp("base"))[0]


@pytest.mark.parametrize("name", ["sil", "ff", "eigen"])
def test_technique_gives_secondary_motion(name, baseline, tmp_path):
    var, out, z = _run(name, tmp_path)
    # Far above the stiff baseline on every Table-I DOF, but bounded (no runaway).
    assert np.all(var > 10 * baseline + 1e-9), (var, baseline)
    assert np.all(var < 0.1)
    names = list(z["state_names"])
    right = [names.index(j) for j in names if j.startswith("right_")]
    mn = list(z["motion_names"])
    err = z["state_q"][:, right] - z["motion_q"][:, [mn.index(names[i]) for i in right]]
    assert np.sqrt(np.mean(err ** 2)) < 0.1  # the primary motion is preserved


def test_eigen_reports_split_and_caches(tmp_path):
    _, out1, _ = _run("eigen", tmp_path, "--duration", "0.05")
    assert "eigen split (gap): kept" in out1 and "cache miss" in out1
    _, out2, _ = _run("eigen", tmp_path, "--duration", "0.05")
    assert "cache hit" in out2


def test_ff_exact_feedforward_gives_no_secondary_motion(tmp_path, baseline):
    """Nominal inverse dynamics on an unscaled simulated robot reproduces the primary motion:
    the reasoning behind the explicit feedforward-source parameter."""
    exact, _, _ = _run("ff", tmp_path, "--set", "nodes.technique.params.feedforward=nominal_id")
    reduced, _, _ = _run("ff", tmp_path)
    assert np.all(exact < 0.05 * reduced)


def test_loops_and_gain_rules(registry):
    from secact.graph import load_graph
    from secact.scheduler import Runner
    g = load_graph(CONFIGS / "tennis_ff.yaml", registry)
    node = Runner(g, registry, only=["technique"]).build_nodes()["technique"]
    (loop,) = node.control_loops()
    m = node.model
    i = m.joint_names.index("left_elbow_x")
    assert loop.kind == "simulation" and loop.delay_ticks == 0
    assert np.isclose(loop.kp[i], 0.005 * m.hw_kp[i])
    assert np.isclose(loop.kd[i], np.sqrt(0.005) * m.hw_kd[i])
    j = m.joint_names.index("torso_pitch")
    assert np.isclose(loop.kp[j], 0.02 * m.hw_kp[j])
    assert loop.pose_array().shape[1] == m.dof
    sil = load_graph(CONFIGS / "tennis_sil.yaml", registry)
    snode = Runner(sil, registry, only=["technique"]).build_nodes()["technique"]
    (sloop,) = snode.control_loops()
    assert sloop.passive.sum() == 7 and all(n.startswith("left_") for n, p in
                                            zip(m.joint_names, sloop.passive) if p)


def test_unknown_passive_pattern_is_a_clear_error(tmp_path):
    res = run_cli("run", str(CONFIGS / "tennis_sil.yaml"), "--no-progress", "--no-record",
                  "--duration", "0.01", "--set", "nodes.technique.params.passive=[lft_*]",
                  "--set", f"nodes.log.params.path={tmp_path / 'x.npz'}")
    assert res.code != 0
    assert "lft_*" in res.err + res.out
