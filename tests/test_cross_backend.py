"""The exudyn and MuJoCo backends simulate the same robot.

* Dynamics (M(q), inverse dynamics, gravity torques) agree to 1e-8 relative (measured: ~1e-15)
  for SIMON and the test URDFs, with and without mass/inertia overrides, payloads, rotor inertia
  and passive joints.
* A 2 s closed-loop run (SIMON at hardware gains tracking a fast right-arm swing; the same with
  the left arm passive; a low-gain variant) agrees to 1e-4 rad once MuJoCo's step is 20 us
  (``substeps=50`` per 1 ms step). At MuJoCo's 1 ms step the runs agree to about 1e-3 rad only:
  MuJoCo's semi-implicit Euler is first order (the gap shrinks 10x per 10x smaller step), while
  exudyn's generalized-alpha is second order (its 1 ms run is within 2e-5 rad of its own 0.1 ms
  run). See plugins/sim_mujoco/README.md for the numbers.
* Every graph in configs/ that names a simulator validates with ``defaults.simulator=mujoco``.
"""
from __future__ import annotations

import contextlib
import io
import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco", reason="MuJoCo not installed: pip install 'secact[mujoco]'")

import yaml  # noqa: E402

from secact.model import load_robot  # noqa: E402
from secact.simulator import Payload, SimOverrides  # noqa: E402
from secact.plugins.sim_exudyn import create_simulator as exudyn_sim  # noqa: E402
from secact.plugins.sim_mujoco import create_simulator as mujoco_sim  # noqa: E402
from fixtures_sim import ROOT, SIMON, urdf  # noqa: E402

MODELS = [SIMON, urdf("planar2.urdf"), urdf("arm7.urdf"), urdf("branching.urdf")]


def _rel(a, b) -> float:
    """Largest difference relative to the largest entry of the reference."""
    return float(np.abs(a - b).max() / max(np.abs(a).max(), 1e-300))


def _overrides(model, which):
    if which == "nominal":
        return SimOverrides()
    leaf = model.tree_joints[-1].child
    return SimOverrides(mass_scale={"*": 1.25, leaf: 0.6}, inertia_scale=0.8, gravity=(0.3, -0.2, -9.7),
                        payloads=[Payload(leaf, 0.7, com=(0.01, -0.02, 0.05), inertia=np.diag([1e-3, 2e-3, 1.5e-3]))])


@pytest.mark.parametrize("which", ["nominal", "overridden"])
@pytest.mark.parametrize("path", MODELS, ids=lambda p: Path(p).stem)
def test_mass_matrix_inverse_dynamics_gravity_agree(path, which):
    model = load_robot(path)
    ov = _overrides(model, which)
    a, b = exudyn_sim(model, ov), mujoco_sim(model, ov)
    rng = np.random.default_rng(7)
    mask = rng.random(model.dof) < 0.3
    for sim in (a, b):
        sim.set_passive(mask)  # passive joints drop their rotor inertia in both
    worst = {"M": 0.0, "ID": 0.0, "g": 0.0}
    for _ in range(4):
        q, qd, qdd = rng.uniform(-1.2, 1.2, (3, model.dof)) * [[1.0], [2.0], [5.0]]
        worst["M"] = max(worst["M"], _rel(a.mass_matrix(q), b.mass_matrix(q)))
        worst["ID"] = max(worst["ID"], _rel(a.inverse_dynamics(q, qd, qdd), b.inverse_dynamics(q, qd, qdd)))
        worst["g"] = max(worst["g"], _rel(a.gravity_torques(q), b.gravity_torques(q)))
    assert max(worst.values()) < 1e-8, worst


# ----------------------------------------------------------------------------- closed loop
SWING = {"right_shoulder_x": 1.6, "right_shoulder_y": 0.5, "right_shoulder_z": -0.9,
         "right_elbow_x": 0.8, "right_wrist_x": -0.5}
T0, TS, DURATION = 0.2, 0.8, 2.0


def _swing(model):
    """Right-arm swing out and back in 0.8 s (from 0.2 s), a raised cosine per joint: peak
    shoulder speed 6.3 rad/s, peak acceleration 49 rad/s^2; then 1 s of settling."""
    amp = np.zeros(model.dof)
    for name, v in SWING.items():
        amp[model.joint_index(name)] = v
    w = 2 * math.pi / TS

    def f(t):
        s = (t - T0) / TS
        if s <= 0.0 or s >= 1.0:
            return np.zeros(model.dof), np.zeros(model.dof)
        return amp * (1 - math.cos(2 * math.pi * s)) / 2, amp * math.sin(2 * math.pi * s) * w / 2

    return f


VARIANTS = {  # name: (gain scale, left arm passive)
    "hardware": (1.0, False),
    "hardware_left_passive": (1.0, True),
    "low_gain": (0.05, False),
}


def _closed_loop(sim, model, variant):
    scale, left_passive = VARIANTS[variant]
    if scale != 1.0:  # same damping ratio at lower stiffness
        sim.set_gains(model.hw_kp * scale, model.hw_kd * math.sqrt(scale))
    if left_passive:
        mask = np.zeros(model.dof, dtype=bool)
        mask[model.select_joints("left_*")] = True
        sim.set_passive(mask)
    swing = _swing(model)
    out = np.empty((int(round(DURATION / 1e-3)), model.dof))
    for k in range(len(out)):
        sim.set_targets(*swing((k + 1) * 1e-3))
        sim.step(1e-3)
        out[k] = sim.q
    return out


_cache = {}


def _run(backend, variant, **options):
    key = (backend, variant, tuple(sorted(options.items())))
    if key not in _cache:
        model = load_robot(SIMON)  # hardware gains, rotor inertia and friction on
        make = exudyn_sim if backend == "exudyn" else mujoco_sim
        _cache[key] = _closed_loop(make(model, **options), model, variant)
    return _cache[key]


def _exudyn_ref(variant):
    return _run("exudyn", variant, newton_tolerance=1e-10)


# measured max |q_mujoco - q_exudyn| over 2 s at MuJoCo's 1 ms step: 7.5e-4, 1.2e-3, 2.8e-3 rad
AT_1MS = {"hardware": 1.5e-3, "hardware_left_passive": 2.5e-3, "low_gain": 5e-3}


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_closed_loop_swing_at_1ms(variant):
    ref = _exudyn_ref(variant)
    assert np.abs(ref).max() > 1.5  # the swing really happened
    err = np.abs(_run("mujoco", variant) - ref).max()
    assert err < AT_1MS[variant], f"{variant}: {err:.3g} rad"


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_closed_loop_swing_agrees_to_1e4_at_20us(variant):
    """50 MuJoCo substeps per 1 ms step (commands ramped across them): within 1e-4 rad
    (measured 2.2e-5, 2.2e-5, 5.8e-5 rad)."""
    err = np.abs(_run("mujoco", variant, substeps=50) - _exudyn_ref(variant)).max()
    assert err < 1e-4, f"{variant}: {err:.3g} rad"


def test_first_order_convergence_explains_the_1ms_gap():
    """The 1 ms gap is MuJoCo's integration error, not a modelling difference: 10x smaller steps
    make it ~10x smaller (measured 9.1x)."""
    ref = _exudyn_ref("hardware")
    e1 = np.abs(_run("mujoco", "hardware") - ref).max()
    e10 = np.abs(_run("mujoco", "hardware", substeps=10) - ref).max()
    assert 6.0 < e1 / e10 < 14.0, (e1, e10)


def test_external_force_payload_friction_agree():
    """Pushed passive wrist with a payload, mass override and friction on the active joints,
    0.3 s from a consistent start (``set_state`` after the commands): within 2e-4 rad at 50
    MuJoCo substeps (measured 8.4e-5 rad for 1.24 rad of motion; 4.0e-3 at one substep)."""
    model = load_robot(urdf("arm7.urdf"))
    ov = SimOverrides(payloads=[Payload("link6", 0.5, com=(0, 0, 0.05))], mass_scale=1.1)
    mask = np.zeros(model.dof, dtype=bool)
    mask[4:] = True
    q0 = np.array([0.3, 0.5, -0.2, -1.0, 0.4, 0.6, 0.1])
    runs = []
    for sim in (exudyn_sim(model, ov, newton_tolerance=1e-10), mujoco_sim(model, ov, substeps=50)):
        sim.set_gains(400.0, 20.0)
        sim.set_passive(mask)
        sim.set_targets(q0)
        sim.set_feedforward(sim.gravity_torques(q0) * ~mask)
        sim.set_external_force("flange", [2.0, -1.0, 1.0], point=(0.0, 0.02, 0.05), torque=(0.0, 0.02, 0.0))
        # (exudyn's generalized-alpha starts from the accelerations of the commands in force at
        # set_state; commanding only afterwards would ramp them in over its first step)
        sim.set_state(q0)
        qs = []
        for k in range(300):
            sim.step(1e-3)
            qs.append(sim.q)
        runs.append(np.array(qs))
    assert np.abs(runs[0] - q0).max() > 1.0
    err = np.abs(runs[0] - runs[1]).max()
    assert err < 2e-4, err


# ----------------------------------------------------------------------------- graphs
def _graphs_with_simulator():
    out = []
    for p in sorted((Path(ROOT) / "configs").glob("*.yaml")):
        doc = yaml.safe_load(p.read_text())
        if isinstance(doc, dict) and isinstance(doc.get("defaults"), dict) and "simulator" in doc["defaults"]:
            out.append(p)
    return out


@pytest.mark.parametrize("path", _graphs_with_simulator(), ids=lambda p: p.stem)
def test_graph_validates_on_mujoco(path):
    from secact.cli import main
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["check", str(path), "--set", "defaults.simulator=mujoco"])
    assert code in (0, 3), f"exit {code}\n{out.getvalue()}\n{err.getvalue()}"


def test_graph_refused_with_install_hint_when_mujoco_missing(monkeypatch):
    import secact.plugins.sim_mujoco as plugin
    from secact.cli import main
    graphs = _graphs_with_simulator()
    if not graphs:
        pytest.skip("no graph in configs/ sets defaults.simulator")
    monkeypatch.setattr(plugin, "_available", lambda: False)
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["check", str(graphs[0]), "--set", "defaults.simulator=mujoco"])
    assert code == 2 and "secact[mujoco]" in out.getvalue() + err.getvalue()
