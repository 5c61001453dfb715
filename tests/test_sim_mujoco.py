"""MuJoCo backend: the same physics checks as the exudyn backend's tests, plus MuJoCo specifics
(in-memory MJCF, divergence detection despite MuJoCo's auto-reset, no files, no output)."""
from __future__ import annotations

import math
import os

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco", reason="MuJoCo not installed: pip install 'secact[mujoco]'")

from secact.model import load_robot  # noqa: E402
from secact.simulator import Payload, SimOverrides, SimulationDiverged, Simulator  # noqa: E402
from secact.plugins.sim_mujoco import create_simulator, robot_to_mjcf, secact_simulator_backends  # noqa: E402
from fixtures_sim import SIMON, chain_model, mechanical_energy, no_cwd_writes, pendulum_model, urdf  # noqa: E402,F401

PASSIVE = SimOverrides(rotor_inertia=False, friction=False)


def _passive_sim(model, **kw):
    sim = create_simulator(model, kw.pop("overrides", PASSIVE), **kw)
    sim.set_passive(np.ones(model.dof, dtype=bool))
    return sim


def test_backend_hook_and_registry():
    (b,) = secact_simulator_backends()
    assert b.name == "mujoco" and b.available() and "secact[mujoco]" in b.why_unavailable
    sim = b.create(pendulum_model(), PASSIVE)
    assert isinstance(sim, Simulator) and sim.dof == 1 and sim.joint_names == ["swing"]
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


def test_pendulum_small_angle_period(no_cwd_writes, capfd):
    L, g = 1.0, 9.81
    model = pendulum_model(L)
    sim = _passive_sim(model, q0=[0.01])
    crossings, prev, h = [], sim.q[0], 1e-3
    while len(crossings) < 7 and sim.time < 20:
        sim.step(h)
        q = sim.q[0]
        if prev > 0 >= q:
            crossings.append(sim.time - h * q / (q - prev))
        prev = q
    T = np.mean(np.diff(crossings))
    T0 = 2 * math.pi * math.sqrt((L * L + 1e-6) / (g * L))
    assert abs(T / T0 - 1) < 5e-3
    out = capfd.readouterr()
    assert out.out == "" and out.err == ""


def test_passive_chain_energy_drift_small():
    """Semi-implicit Euler is symplectic for a passive system: energy oscillates, no drift."""
    model = chain_model(3)
    sim = _passive_sim(model, q0=[0.6, 0.3, -0.4], substeps=4)
    E_rest = sum(l.mass * 9.81 * c for l, c in
                 [(model.links["l0"], -0.5), (model.links["l1"], -1.5), (model.links["l2"], -2.5)])
    E0 = mechanical_energy(sim, model)
    worst = 0.0
    for k in range(5000):  # 5 s
        sim.step(1e-3)
        if k % 100 == 99:
            worst = max(worst, abs(mechanical_energy(sim, model) - E0))
    assert np.abs(sim.q).max() > 0.1
    assert worst / (E0 - E_rest) < 1e-2


def test_gravity_torques_two_link_analytic():
    model = load_robot(urdf("planar2.urdf"))
    sim = _passive_sim(model)
    g, m1, l1c, m2, l1, l2c = 9.81, 1.0, 1.0, 2.0, 1.0, 0.5
    for q1, q2 in [(0.3, -0.7), (1.2, 0.4), (-2.0, 1.0)]:
        tau = sim.gravity_torques([q1, q2])
        t1 = g * (m1 * l1c * math.sin(q1) + m2 * (l1 * math.sin(q1) + l2c * math.sin(q1 + q2)))
        t2 = g * m2 * l2c * math.sin(q1 + q2)
        assert np.allclose(tau, [t1, t2], atol=1e-12 * 30)


@pytest.mark.parametrize("path", [SIMON, urdf("arm7.urdf"), urdf("branching.urdf")])
def test_mass_matrix_spd_and_rotor_inertia(path):
    model = load_robot(path)
    sim = create_simulator(model, SimOverrides(rotor_inertia=False))
    sim_r = create_simulator(model)
    rng = np.random.default_rng(1)
    q = rng.uniform(-0.8, 0.8, model.dof)
    M = sim.mass_matrix(q)
    assert np.allclose(M, M.T, atol=1e-14) and np.linalg.eigvalsh(M).min() > 0
    assert np.allclose(sim_r.mass_matrix(q) - M, np.diag(model.rotor_inertia), atol=1e-14)
    mask = np.zeros(model.dof, dtype=bool)
    mask[0] = True
    sim_r.set_passive(mask)  # passive joints lose their rotor inertia
    assert sim_r.mass_matrix(q)[0, 0] == pytest.approx(M[0, 0], abs=1e-14)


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


def test_external_force_gives_jacobian_transpose_torques():
    model = load_robot(urdf("arm7.urdf"))
    ov = SimOverrides(gravity=(0, 0, 0), rotor_inertia=False, friction=False)
    q0 = np.array([0.3, 0.5, -0.2, -1.0, 0.4, 0.6, 0.1])
    F, T, pt = np.array([3.0, -2.0, 5.0]), np.array([0.2, 0.1, -0.3]), np.array([0.01, 0.02, 0.05])
    sim = _passive_sim(model, overrides=ov, q0=q0)
    J = sim.link_jacobian("flange", pt)
    tau_expected = J[:3].T @ F + J[3:].T @ T
    sim.set_external_force("flange", F, point=pt, torque=T)
    sim.set_generalized_force(-tau_expected)
    for _ in range(20):
        sim.step(1e-3)
    assert np.abs(sim.q - q0).max() < 1e-12
    sim.set_state(q0)
    sim.set_generalized_force(np.zeros(7))
    sim.step(1e-6)
    assert np.allclose(sim.qdd, np.linalg.solve(sim.mass_matrix(q0), tau_expected), rtol=1e-4, atol=1e-6)
    sim.clear_external_forces()
    sim.set_state(q0)
    sim.step(1e-3)
    assert np.abs(sim.q - q0).max() < 1e-14


def test_external_force_on_merged_link():
    model = load_robot(SIMON)
    sim = create_simulator(model, SimOverrides(gravity=(0, 0, 0)))
    mask = np.zeros(model.dof, dtype=bool)
    mask[model.select_joints("left_*")] = True
    sim.set_passive(mask)
    sim.set_external_force("left_hand", [10.0, 0, 0])
    for _ in range(50):
        sim.step(1e-3)
    assert sim.link_pose("left_hand")[1][0] > 0.01
    assert np.abs(sim.q[model.select_joints("right_*")]).max() < 1e-3


def test_simon_holds_pose_under_hardware_gains():
    model = load_robot(SIMON)
    q_star = np.zeros(model.dof)
    for name, deg in [("torso_pitch", 10), ("torso_yaw", 20), ("left_shoulder_x", 60), ("right_shoulder_x", 90),
                      ("right_elbow_x", 60), ("left_elbow_x", 30), ("right_wrist_x", -40), ("left_shoulder_y", 30)]:
        q_star[model.joint_index(name)] = math.radians(deg)
    sim = create_simulator(model, q0=q_star)
    sim.set_targets(q_star)
    for _ in range(1000):
        sim.step(1e-3)
    assert np.degrees(np.abs(sim.q - q_star)).max() < 0.5
    assert np.abs(sim.qd).max() < 1e-3
    assert np.allclose(sim.tau_motor, sim.gravity_torques(sim.q), atol=0.05)


@pytest.mark.parametrize("implicit_stiffness", [True, False])
def test_stable_at_hardware_gains_without_rotor_inertia(implicit_stiffness):
    """The hardest case for an explicit stiffness: forearm roll 8.6e-4 kg m^2 at kp = 1000."""
    model = load_robot(SIMON)
    sim = create_simulator(model, SimOverrides(rotor_inertia=False), implicit_stiffness=implicit_stiffness)
    sim.set_targets(np.full(model.dof, 0.2))
    for _ in range(500):
        sim.step(1e-3)
    assert np.abs(sim.q - 0.2).max() < 0.01


def test_save_restore_bit_exact():
    model = load_robot(SIMON)
    sim = create_simulator(model, substeps=2)
    rng = np.random.default_rng(3)
    for _ in range(30):
        sim.set_targets(rng.uniform(-0.3, 0.3, model.dof))
        sim.step(1e-3)
    sim.set_external_force("right_hand", [1.0, 2.0, -3.0])
    st = sim.save_state()
    cmds = [rng.uniform(-0.3, 0.3, model.dof) for _ in range(40)]

    def cont():
        out = []
        for c in cmds:
            sim.set_targets(c)
            sim.set_feedforward(0.1 * c)
            sim.step(1e-3)
            out.append(np.concatenate([sim.q, sim.qd, sim.qdd, sim.tau_applied, [sim.time]]))
        return np.array(out)

    a = cont()
    sim.set_passive(np.ones(model.dof, dtype=bool))
    sim.clear_external_forces()
    sim.set_gains(1.0, 1.0)
    sim.restore_state(st)
    assert sim.time == st.time
    assert np.array_equal(a, cont())


def test_divergence_raises_despite_autoreset(no_cwd_writes, capfd):
    model = load_robot(urdf("planar2.urdf"))
    sim = create_simulator(model, q0=[0.1, 0.0], implicit_stiffness=False)
    sim.set_gains([-1e7, -1e7], [0.0, 0.0])
    with pytest.raises(SimulationDiverged, match=r"joint 'j\d'"):
        for _ in range(10000):
            sim.step(1e-3)
            assert np.all(np.isfinite(sim.q)) and np.abs(sim.q).max() <= 1e4
    with pytest.raises(SimulationDiverged):
        sim.step(1e-3)
    sim.set_gains(100.0, 10.0)
    sim.set_state([0.0, 0.0])
    sim.step(1e-3)
    assert np.all(np.isfinite(sim.q))
    # a NaN command: MuJoCo's own bad-acceleration warning is what catches it
    sim.set_feedforward([float("nan"), 0.0])
    with pytest.raises(SimulationDiverged, match="MuJoCo flagged|q = nan"):
        sim.step(1e-3)
    out = capfd.readouterr()
    assert out.out == "" and out.err == ""  # and no MUJOCO_LOG.TXT (no_cwd_writes)


def test_overrides_mass_scale_payload_gravity():
    model = load_robot(urdf("planar2.urdf"))
    q = [0.4, 0.2]
    base = create_simulator(model).gravity_torques(q)
    assert np.allclose(create_simulator(model, SimOverrides(mass_scale=2.0)).gravity_torques(q), 2 * base)
    only2 = create_simulator(model, SimOverrides(mass_scale={"link2": 0.0})).gravity_torques(q)
    assert np.allclose(only2, [9.81 * math.sin(0.4), 0.0])
    pl = create_simulator(model, SimOverrides(payloads=[Payload("link2", 1.5, com=(0, 0, -1.0))]))
    extra = pl.gravity_torques(q) - base
    assert np.allclose(extra, [9.81 * 1.5 * (math.sin(0.4) + math.sin(0.6)), 9.81 * 1.5 * math.sin(0.6)])
    moon = create_simulator(model, SimOverrides(gravity=(0, 0, -1.62))).gravity_torques(q)
    assert np.allclose(moon, base * 1.62 / 9.81)


def test_saturation_and_tau_applied():
    model = load_robot(urdf("planar2.urdf"))
    sim = create_simulator(model, SimOverrides(saturate=True, friction=False))
    sim.set_gains([1e4, 1e4], [100.0, 100.0])
    sim.set_targets([1.0, 0.0])
    sim.step(1e-3)
    assert sim.saturated[0] and abs(sim.tau_motor[0]) == pytest.approx(100.0)
    unsat = create_simulator(model, SimOverrides(friction=False))
    unsat.set_gains([1e4, 1e4], [100.0, 100.0])
    unsat.set_targets([1.0, 0.0])
    unsat.step(1e-3)
    assert abs(sim.q[0]) < abs(unsat.q[0])


def test_friction_and_passive_semantics():
    model = load_robot(urdf("arm7.urdf"))
    sim = create_simulator(model, SimOverrides(gravity=(0, 0, 0)), qd0=np.full(7, 0.5))
    sim.set_gains(0.0, 0.0)
    sim.step(1e-3)
    tf = sim.tau_friction
    assert np.allclose(tf, -0.1 * np.tanh(sim.qd / 0.01) - 0.5 * sim.qd)
    assert np.allclose(sim.tau_applied, sim.tau_motor + tf)
    sim.set_passive(np.ones(7, dtype=bool))
    sim.step(1e-3)
    assert np.all(sim.tau_friction == 0) and np.all(sim.tau_motor == 0)


def test_coulomb_friction_stops_a_spinning_joint():
    """With kp = kd = 0 and no gravity, Coulomb + viscous friction bring qd to rest (implicitly:
    the tanh slope 0.1/0.01 Nm s/rad on tiny inertias would blow up explicitly)."""
    model = load_robot(urdf("arm7.urdf"))
    sim = create_simulator(model, SimOverrides(gravity=(0, 0, 0), rotor_inertia=False), qd0=np.full(7, 1.0))
    sim.set_gains(0.0, 0.0)
    for _ in range(3000):
        sim.step(1e-3)
    # (joint 2 carries the whole arm: its viscous time constant is about 2 s)
    assert np.abs(sim.qd).max() < 0.5 and np.median(np.abs(sim.qd)) < 1e-3


def test_mimic_joint_follows_master():
    model = load_robot(urdf("branching.urdf"))
    sim = create_simulator(model)
    i = model.joint_index("finger_left_joint")
    q = np.zeros(model.dof)
    q[i] = 0.03
    sim.set_targets(q)
    sim.set_gains(np.full(model.dof, 500.0), np.full(model.dof, 20.0))
    for _ in range(500):
        sim.step(1e-3)
    assert sim.q[i] == pytest.approx(0.03, abs=1e-3)
    k = sim._m.jnt_dofadr[sim._m.joint("finger_right_joint").id]
    assert sim._d.qpos[k] == pytest.approx(sim.q[i], abs=1e-4)
    assert np.linalg.eigvalsh(sim.mass_matrix()).min() > 0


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
