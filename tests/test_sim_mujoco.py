"""MuJoCo backend specifics. The checks every backend shares (closed-form physics, SIMON,
overrides, friction, saturation, external forces, save/restore, divergence, ...) run for MuJoCo
in ``test_sim_conformance.py``; here: the plugin's hook and install hint, the in-memory MJCF,
the start-of-step inverse dynamics of semi-implicit Euler, explicit vs implicit stiffness, a NaN
command caught by MuJoCo's own warning (no files, no output), substeps, the internal coordinate
of a mimic joint, and everything else working without MuJoCo."""
from __future__ import annotations

import os

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco", reason="MuJoCo not installed: pip install 'secact[mujoco]'")

from secact.model import load_robot  # noqa: E402
from secact.simulator import SimOverrides, SimulationDiverged  # noqa: E402
from secact.plugins.sim_mujoco import create_simulator, robot_to_mjcf, secact_simulator_backends  # noqa: E402
from fixtures_sim import (SIMON, diverge_then_recover, drive_mimic_master, no_cwd_writes,  # noqa: E402,F401
                          urdf)


def test_backend_hook_and_registry():
    (b,) = secact_simulator_backends()
    assert b.name == "mujoco" and b.available() and "secact[mujoco]" in b.why_unavailable
    # (what create returns: test_sim_conformance)
    from secact.host import Host
    reg = Host().registry
    assert reg.simulator_backend("mujoco").name == "mujoco"


def test_mjcf_is_text_and_exact():
    model = load_robot(SIMON)
    xml = robot_to_mjcf(model)
    assert xml.startswith("<mujoco") and 'integrator="implicitfast"' in xml and 'autoreset="disable"' in xml
    m = mujoco.MjModel.from_xml_string(xml)
    assert m.nv == model.dof and m.nu == model.dof and m.ngeom == 0
    # total mass survives the text round trip exactly enough (repr floats)
    assert abs(m.body_mass[1:].sum() - model.total_mass) < 1e-12


def test_inverse_dynamics_replays_simulated_trajectory():
    """Record a PD-driven SIMON run, replay ID(q, qd, qdd) of it open loop: same motion. With
    semi-implicit Euler qdd = (qd1 - qd0)/h is exact for the step; ID is taken at (q0, qd0) (the
    state the step starts from), with the implicit Coriolis correction ignored (implicitfast)."""
    model = load_robot(SIMON)
    ov = SimOverrides(friction=False)
    a = create_simulator(model, ov)
    rec = []
    for k in range(300):
        t = (k + 1) * 1e-3
        q0, qd0 = a.q, a.qd
        a.set_targets(0.4 * np.sin(6 * t) * np.ones(model.dof))
        a.step(1e-3)
        rec.append((q0, qd0, a.qdd, a.q))
    b = create_simulator(model, ov)
    b.set_gains(0.0, 0.0)
    worst = 0.0
    for q0, qd0, qdd, q1 in rec:
        b.set_feedforward(b.inverse_dynamics(q0, qd0, qdd))
        b.step(1e-3)
        worst = max(worst, np.abs(b.q - q1).max())
    assert worst < 1e-6


@pytest.mark.parametrize("implicit_stiffness", [True, False])
def test_stable_at_hardware_gains_without_rotor_inertia(implicit_stiffness):
    """The hardest case for an explicit stiffness: forearm roll 8.6e-4 kg m^2 at kp = 1000."""
    model = load_robot(SIMON)
    sim = create_simulator(model, SimOverrides(rotor_inertia=False), implicit_stiffness=implicit_stiffness)
    sim.set_targets(np.full(model.dof, 0.2))
    for _ in range(500):
        sim.step(1e-3)
    assert np.abs(sim.q - 0.2).max() < 0.01


def test_nan_command_flagged_despite_autoreset(no_cwd_writes, capfd):
    """After a blow-up and a reset (the shared part: test_sim_conformance), a NaN command:
    MuJoCo's own bad-acceleration warning is what catches it, silently and without a log file."""
    model = load_robot(urdf("planar2.urdf"))
    sim = create_simulator(model, q0=[0.1, 0.0], implicit_stiffness=False)
    diverge_then_recover(sim, r"joint 'j\d'", q_bound=1e4)
    sim.set_feedforward([float("nan"), 0.0])
    with pytest.raises(SimulationDiverged, match="MuJoCo flagged|q = nan"):
        sim.step(1e-3)
    out = capfd.readouterr()
    assert out.out == "" and out.err == ""  # and no MUJOCO_LOG.TXT (no_cwd_writes)


def test_mimic_slave_coordinate_follows_master():
    """The slave finger's MuJoCo qpos follows the master (public checks: conformance)."""
    model = load_robot(urdf("branching.urdf"))
    sim = create_simulator(model)
    i = drive_mimic_master(sim, model)
    k = sim._m.jnt_dofadr[sim._m.joint("finger_right_joint").id]
    assert sim._d.qpos[k] == pytest.approx(sim.q[i], abs=1e-4)


def test_substeps_converge():
    """Substeps hold the commands' ramp: the 1 ms result converges to the fine one (1st order)."""
    model = load_robot(urdf("arm7.urdf"))

    def run(ns):
        sim = create_simulator(model, substeps=ns)
        sim.set_gains(2000.0, 40.0)
        for k in range(300):
            sim.set_targets(0.5 * np.sin(8 * (k + 1) * 1e-3) * np.ones(7))
            sim.step(1e-3)
        return sim.q

    fine = run(64)
    e1, e8 = np.abs(run(1) - fine).max(), np.abs(run(8) - fine).max()
    assert e8 < 0.2 * e1


def test_everything_else_works_without_mujoco():
    """With ``mujoco`` unimportable, the plugin still registers (unavailable, with the install
    hint), exudyn graphs check fine and a mujoco graph is refused (exit 2) with the hint."""
    import subprocess
    import sys
    code = r"""
import sys, io, contextlib
sys.modules['mujoco'] = None  # import mujoco -> ImportError, find_spec -> None
from secact.host import Host
from secact.cli import main
be = Host().registry.simulator_backend('mujoco')
assert not be.available() and "secact[mujoco]" in be.why_unavailable
out = io.StringIO()
with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
    ok = main(['check', sys.argv[1]])
    refused = main(['check', sys.argv[1], '--set', 'defaults.simulator=mujoco'])
assert ok in (0, 3), out.getvalue()
assert refused == 2 and "secact[mujoco]" in out.getvalue(), out.getvalue()
try:
    be.create(None)
except ImportError as e:
    assert "secact[mujoco]" in str(e)
else:
    raise AssertionError("create without mujoco did not raise")
assert 'mujoco' not in [m for m in sys.modules if sys.modules[m] is not None]
print("OK")
"""
    graph = os.path.join(os.path.dirname(SIMON), "..", "hold_push.yaml")
    r = subprocess.run([sys.executable, "-c", code, graph], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and "OK" in r.stdout, r.stdout + r.stderr
