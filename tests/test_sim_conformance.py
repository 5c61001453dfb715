"""Backend conformance: the checks every :class:`secact.simulator.Simulator` backend must pass.

Every test here runs once per backend registered through the ``secact_simulator_backends``
hook (``Host().registry.simulator_backends``); a backend whose ``available()`` is False is
skipped with its ``why_unavailable`` as the reason. A third-party backend therefore gets this
suite for free: install its plugin and run ``pytest tests/test_sim_conformance.py``.

What is checked: physics against closed forms (pendulum period, passive energy, two-link gravity
torques, mass matrix from the kinematics, external forces as J^T F), SIMON holding a pose at the
hardware gains and a passive arm swinging when the torso turns, the ``SimOverrides`` (mass scale,
payload, gravity, saturation, friction, rotor inertia), passive-joint semantics, mimic joints,
``save_state``/``restore_state`` (bit-exact, commands included), divergence raising
:class:`SimulationDiverged`, and no output and no files written.

The suite builds simulators with ``create(model, overrides, **options)``, passing ``q0`` /
``qd0`` (the initial state) and, per backend, the options and tolerances in the tables below.
Both built-in backends expose ``tau_friction`` and ``saturated`` (``secact.simulator_base``).
Where the backends differ in accuracy a table keeps each backend's own tolerance; a backend
not in a table gets its ``"*"`` entry (the looser built-in value, or no options). What is
specific to one backend (exudyn's end-of-step inverse dynamics, MuJoCo's MJCF, warnings,
auto-reset and substeps) stays in ``test_sim_exudyn.py`` / ``test_sim_mujoco.py``.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from secact.host import Host
from secact.model import Kinematics, load_robot
from secact.simulator import Payload, SimOverrides, Simulator
from fixtures_sim import (PASSIVE, SIMON, chain_model, diverge_then_recover, drive_mimic_master,  # noqa: F401
                          mechanical_energy, no_cwd_writes, pendulum_model, urdf)


def _backend_params():
    out = []
    for name, be in sorted(Host().registry.simulator_backends.items()):
        marks = () if be.available() else pytest.mark.skip(reason=be.why_unavailable)
        out.append(pytest.param(be, id=name, marks=marks))
    return out


@pytest.fixture(params=_backend_params())
def backend(request):
    """One registered simulator backend (``secact.records.SimulatorBackend``)."""
    return request.param


def per(backend, table):
    """``table[backend.name]``, or ``table["*"]`` for a backend the table does not list."""
    return table.get(backend.name, table["*"])


# ------------------------------------------------------------------ per-backend options
# exudyn: no numerical damping and tight Newton iterations where energy / exactness is checked
PRECISE = {"exudyn": dict(spectral_radius=1.0, newton_tolerance=1e-10), "*": {}}
# ------------------------------------------------------------------ per-backend tolerances
# chain energy: (options, steps at 1 ms, largest |E - E0| relative to the energy above rest)
ENERGY = {"exudyn": (PRECISE["exudyn"], 10000, 1e-3),  # 10 s, generalized-alpha with rho = 1
          "mujoco": (dict(substeps=4), 5000, 1e-2),  # 5 s, semi-implicit Euler: oscillates, no drift
          "*": ({}, 5000, 1e-2)}
GRAVITY_ATOL = {"exudyn": 1e-9 * 30, "mujoco": 1e-12 * 30, "*": 1e-9 * 30}
# mass matrix with - without rotor inertia == diag(rotor inertia); passive joints drop it
ROTOR_ATOL = {"exudyn": 1e-8, "mujoco": 1e-14, "*": 1e-8}
# J^T F: (options, |q - q0| held by the opposite generalized force, |q - q0| once cleared)
JTF = {"exudyn": (dict(newton_tolerance=1e-12), 1e-9, 1e-12),
       "mujoco": ({}, 1e-12, 1e-14),
       "*": ({}, 1e-9, 1e-12)}
# divergence: (options, message pattern, |q| bound on every step before the raise)
DIVERGENCE = {"exudyn": ({}, r"joint 'j\d'.*|t = ", None),
              "mujoco": (dict(implicit_stiffness=False), r"joint 'j\d'", 1e4),
              "*": ({}, r"joint 'j\d'.*|t = ", None)}
SAVE_RESTORE = {"mujoco": dict(substeps=2), "*": {}}


def _passive_sim(backend, model, overrides=PASSIVE, **kw):
    sim = backend.create(model, overrides, **kw)
    sim.set_passive(np.ones(model.dof, dtype=bool))
    return sim


def test_create_gives_a_simulator(backend):
    sim = backend.create(pendulum_model(), PASSIVE)
    assert isinstance(sim, Simulator) and sim.dof == 1 and sim.joint_names == ["swing"]


def test_pendulum_small_angle_period(backend, no_cwd_writes, capfd):
    L, g = 1.0, 9.81
    model = pendulum_model(L)
    sim = _passive_sim(backend, model, q0=[0.01], **per(backend, PRECISE))
    crossings, prev, h = [], sim.q[0], 1e-3
    while len(crossings) < 7 and sim.time < 20:
        sim.step(h)
        q = sim.q[0]
        if prev > 0 >= q:  # downward crossing: interpolate the time
            crossings.append(sim.time - h * q / (q - prev))
        prev = q
    T = np.mean(np.diff(crossings))
    I_pivot = 1.0 * L * L + 1e-6
    T0 = 2 * math.pi * math.sqrt(I_pivot / (1.0 * g * L))
    assert abs(T / T0 - 1) < 5e-3
    out = capfd.readouterr()
    assert out.out == "" and out.err == ""


def test_passive_chain_conserves_energy(backend):
    options, steps, tol = per(backend, ENERGY)
    model = chain_model(3)
    sim = _passive_sim(backend, model, q0=[0.6, 0.3, -0.4], **options)
    E_rest = sum(l.mass * 9.81 * c for l, c in
                 [(model.links["l0"], -0.5), (model.links["l1"], -1.5), (model.links["l2"], -2.5)])
    E0 = mechanical_energy(sim, model)
    scale = E0 - E_rest  # energy above the hanging rest
    worst = 0.0
    for k in range(steps):
        sim.step(1e-3)
        if k % 100 == 99:
            worst = max(worst, abs(mechanical_energy(sim, model) - E0))
    assert np.abs(sim.q).max() > 0.1  # it really moved
    assert worst / scale < tol


def test_gravity_torques_two_link_analytic(backend):
    model = load_robot(urdf("planar2.urdf"))
    sim = _passive_sim(backend, model)
    g, m1, l1c, m2, l1, l2c = 9.81, 1.0, 1.0, 2.0, 1.0, 0.5
    for q1, q2 in [(0.3, -0.7), (1.2, 0.4), (-2.0, 1.0)]:
        tau = sim.gravity_torques([q1, q2])
        t1 = g * (m1 * l1c * math.sin(q1) + m2 * (l1 * math.sin(q1) + l2c * math.sin(q1 + q2)))
        t2 = g * m2 * l2c * math.sin(q1 + q2)
        assert np.allclose(tau, [t1, t2], atol=per(backend, GRAVITY_ATOL))


def _jacobian_mass_matrix(model, q):
    """M = sum_b m J_v^T J_v + J_w^T I_w J_w from the backend-neutral kinematics."""
    kin = Kinematics(model)
    P = kin.poses(q)
    M = np.zeros((model.dof, model.dof))
    for name, link in model.links.items():
        if name == model.base_link or link.mass == 0:
            continue
        J = kin.jacobian(name, q, link.com)
        R = P[name][0]
        Iw = R @ link.inertia @ R.T
        M += link.mass * J[:3].T @ J[:3] + J[3:].T @ Iw @ J[3:]
    return M


@pytest.mark.parametrize("path", [SIMON, urdf("arm7.urdf"), urdf("branching.urdf")])
def test_mass_matrix_spd_kinematics_and_rotor_inertia(backend, path):
    """At four random q: M symmetric positive definite and equal to the one from the kinematics;
    rotor inertia adds ratio^2 * rotor on the diagonal, except at passive joints."""
    model = load_robot(path)
    sim = backend.create(model, SimOverrides(rotor_inertia=False))
    sim_r = backend.create(model)
    mask = np.zeros(model.dof, dtype=bool)
    mask[0] = True
    sim_rp = backend.create(model)
    sim_rp.set_passive(mask)  # passive joints lose their rotor inertia
    atol = per(backend, ROTOR_ATOL)
    rng = np.random.default_rng(1)
    for _ in range(4):
        q = rng.uniform(-0.8, 0.8, model.dof)
        M = sim.mass_matrix(q)
        assert np.allclose(M, M.T, atol=1e-14)
        assert np.linalg.eigvalsh(M).min() > 0
        assert np.allclose(M, _jacobian_mass_matrix(model, q), atol=1e-10)
        assert np.allclose(sim_r.mass_matrix(q) - M, np.diag(model.rotor_inertia), atol=atol)
        assert sim_rp.mass_matrix(q)[0, 0] == pytest.approx(M[0, 0], abs=atol)


def test_external_force_gives_jacobian_transpose_torques(backend):
    options, held, cleared = per(backend, JTF)
    model = load_robot(urdf("arm7.urdf"))
    ov = SimOverrides(gravity=(0, 0, 0), rotor_inertia=False, friction=False)
    q0 = np.array([0.3, 0.5, -0.2, -1.0, 0.4, 0.6, 0.1])
    F, T, pt = np.array([3.0, -2.0, 5.0]), np.array([0.2, 0.1, -0.3]), np.array([0.01, 0.02, 0.05])
    sim = _passive_sim(backend, model, ov, q0=q0, **options)
    J = sim.link_jacobian("flange", pt)
    tau_expected = J[:3].T @ F + J[3:].T @ T
    # static check: the opposite generalized force holds the robot exactly still
    sim.set_external_force("flange", F, point=pt, torque=T)
    sim.set_generalized_force(-tau_expected)
    for _ in range(20):
        sim.step(1e-3)
    assert np.abs(sim.q - q0).max() < held
    # dynamic check: from rest the force alone accelerates with M qdd = J^T F
    sim.set_state(q0)
    sim.set_generalized_force(np.zeros(7))
    sim.step(1e-6)
    qdd = np.linalg.solve(sim.mass_matrix(q0), tau_expected)
    assert np.allclose(sim.qdd, qdd, rtol=1e-4, atol=1e-6)
    # replaced, then cleared
    sim.clear_external_forces()
    sim.set_state(q0)  # (accelerations are computed from the commands in force at set_state)
    sim.step(1e-3)
    assert np.abs(sim.q - q0).max() < cleared


def test_external_force_on_merged_link_and_link_pose(backend):
    model = load_robot(SIMON)
    sim = backend.create(model, SimOverrides(gravity=(0, 0, 0)))
    R, p = sim.link_pose("left_hand")
    assert np.allclose(R, np.eye(3)) and p[2] < 0.9  # hanging below the shoulder
    mask = np.zeros(model.dof, dtype=bool)
    mask[model.select_joints("left_*")] = True
    sim.set_passive(mask)
    sim.set_external_force("left_hand", [10.0, 0, 0])  # push forward: left shoulder flexes forward
    for _ in range(50):
        sim.step(1e-3)
    # the pushed hand moves forward (the proximal joints may first kink the other way)
    assert sim.link_pose("left_hand")[1][0] > 0.01
    assert np.abs(sim.q[model.select_joints("right_*")]).max() < 1e-3


def test_simon_holds_pose_under_hardware_gains(backend):
    model = load_robot(SIMON)
    q_star = np.zeros(model.dof)
    for name, deg in [("torso_pitch", 10), ("torso_yaw", 20), ("left_shoulder_x", 60), ("right_shoulder_x", 90),
                      ("right_elbow_x", 60), ("left_elbow_x", 30), ("right_wrist_x", -40), ("left_shoulder_y", 30)]:
        q_star[model.joint_index(name)] = math.radians(deg)
    sim = backend.create(model, None, q0=q_star)  # hardware gains, rotor inertia and friction on
    sim.set_targets(q_star)  # pure PD: no gravity feedforward
    for _ in range(1000):
        sim.step(1e-3)
    err = np.degrees(np.abs(sim.q - q_star))
    assert err.max() < 0.5, dict(zip(model.joint_names, err.round(3)))
    assert np.abs(sim.qd).max() < 1e-3
    # the actuators hold gravity: tau_applied ~ gravity torques
    assert np.allclose(sim.tau_motor, sim.gravity_torques(sim.q), atol=0.05)


def test_simon_passive_left_arm_swings_when_torso_turns(backend):
    model = load_robot(SIMON)
    left = model.select_joints(["left_*"])
    mask = np.zeros(model.dof, dtype=bool)
    mask[left] = True
    iy = model.joint_index("torso_yaw")

    def run(turn):
        sim = backend.create(model, None)
        sim.set_passive(mask)
        peak = 0.0
        for k in range(800):
            t = (k + 1) * 1e-3
            q = np.zeros(model.dof)
            qd = np.zeros(model.dof)
            if turn and t < 0.4:  # smooth 0.6 rad yaw in 0.4 s, then hold
                s = t / 0.4
                q[iy], qd[iy] = 0.6 * (s - math.sin(2 * math.pi * s) / (2 * math.pi)), \
                    0.6 / 0.4 * (1 - math.cos(2 * math.pi * s))
            elif turn:
                q[iy] = 0.6
            sim.set_targets(q, qd)
            sim.step(1e-3)
            peak = max(peak, np.abs(sim.q[left]).max())
        return peak, sim

    still, _ = run(False)
    swing, sim = run(True)
    # q = 0 is a passive rest: only the torso settling under its own PD (~0.01 deg) moves it
    assert still < math.radians(0.05)
    assert swing > math.radians(2.0)
    assert abs(sim.q[iy] - 0.6) < 0.01


def test_save_restore_bit_exact(backend):
    """Commands changed after the save (passive mask, external forces, gains) are restored too."""
    model = load_robot(SIMON)
    sim = backend.create(model, None, **per(backend, SAVE_RESTORE))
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
    b = cont()
    assert np.array_equal(a, b)


def test_restore_brings_back_the_saved_gains(backend):
    """Gains changed after save_state must not survive restore_state, even with a step taken
    in between."""
    model = load_robot(SIMON)
    sim = backend.create(model, None)
    sim.set_targets(np.full(model.dof, 0.2))
    for _ in range(10):
        sim.step(1e-3)
    st = sim.save_state()

    def cont():
        out = []
        for _ in range(20):
            sim.step(1e-3)
            out.append(sim.q.copy())
        return np.array(out)

    ref = cont()
    sim.set_gains(0.01 * model.hw_kp, 0.1 * model.hw_kd)   # changed after the save
    sim.step(1e-3)
    sim.restore_state(st)
    # With the newer gains in force the run is 0.057 rad off after 20 ms (the exudyn bug this
    # caught). exudyn's solver re-initialisation after a step taken in between leaves ulp-level
    # differences (1e-16).
    np.testing.assert_allclose(cont(), ref, rtol=0, atol=1e-12)


def test_divergence_raises_not_nan(backend, no_cwd_writes, capfd):
    options, match, q_bound = per(backend, DIVERGENCE)
    model = load_robot(urdf("planar2.urdf"))
    sim = backend.create(model, None, q0=[0.1, 0.0], **options)
    diverge_then_recover(sim, match, q_bound)
    out = capfd.readouterr()
    assert out.out == "" and out.err == ""  # (and no files: no_cwd_writes)


def test_overrides_mass_scale_payload_gravity(backend):
    model = load_robot(urdf("planar2.urdf"))
    q = [0.4, 0.2]
    base = backend.create(model, None).gravity_torques(q)
    heavy = backend.create(model, SimOverrides(mass_scale=2.0)).gravity_torques(q)
    assert np.allclose(heavy, 2 * base)
    only2 = backend.create(model, SimOverrides(mass_scale={"link2": 0.0})).gravity_torques(q)
    assert np.allclose(only2, [9.81 * math.sin(0.4), 0.0])
    pl = backend.create(model, SimOverrides(payloads=[Payload("link2", 1.5, com=(0, 0, -1.0))]))
    extra = pl.gravity_torques(q) - base
    assert np.allclose(extra, [9.81 * 1.5 * (math.sin(0.4) + math.sin(0.6)), 9.81 * 1.5 * math.sin(0.6)])
    moon = backend.create(model, SimOverrides(gravity=(0, 0, -1.62))).gravity_torques(q)
    assert np.allclose(moon, base * 1.62 / 9.81)


def test_saturation_and_tau_applied(backend):
    model = load_robot(urdf("planar2.urdf"))
    sim = backend.create(model, SimOverrides(saturate=True, friction=False))
    sim.set_gains([1e4, 1e4], [100.0, 100.0])
    sim.set_targets([1.0, 0.0])  # 1e4 Nm requested, effort limit 100 Nm
    sim.step(1e-3)
    assert sim.saturated[0] and abs(sim.tau_motor[0]) == pytest.approx(100.0)
    unsat = backend.create(model, SimOverrides(friction=False))
    unsat.set_gains([1e4, 1e4], [100.0, 100.0])
    unsat.set_targets([1.0, 0.0])
    unsat.step(1e-3)
    assert abs(sim.q[0]) < abs(unsat.q[0])


def test_friction_and_passive_semantics(backend):
    model = load_robot(urdf("arm7.urdf"))  # URDF friction: viscous 0.5, Coulomb 0.1
    sim = backend.create(model, SimOverrides(gravity=(0, 0, 0)), qd0=np.full(7, 0.5))
    sim.set_gains(0.0, 0.0)
    sim.step(1e-3)
    tf = sim.tau_friction
    assert np.allclose(tf, -0.1 * np.tanh(sim.qd / 0.01) - 0.5 * sim.qd)
    assert np.allclose(sim.tau_applied, sim.tau_motor + tf)
    sim.set_passive(np.ones(7, dtype=bool))
    sim.step(1e-3)
    assert np.all(sim.tau_friction == 0) and np.all(sim.tau_motor == 0)


def test_coulomb_friction_stops_a_spinning_joint(backend):
    """With kp = kd = 0 and no gravity, Coulomb + viscous friction bring qd to rest (implicitly:
    the tanh slope 0.1/0.01 Nm s/rad on tiny inertias would blow up explicitly)."""
    model = load_robot(urdf("arm7.urdf"))
    sim = backend.create(model, SimOverrides(gravity=(0, 0, 0), rotor_inertia=False), qd0=np.full(7, 1.0))
    sim.set_gains(0.0, 0.0)
    for _ in range(3000):
        sim.step(1e-3)
    # (joint 2 carries the whole arm: its viscous time constant is about 2 s)
    assert np.abs(sim.qd).max() < 0.5 and np.median(np.abs(sim.qd)) < 1e-3


def test_mimic_joint_follows_master(backend):
    """The master reaches its target; M of the reduced (mimic) model stays positive definite.
    (Each backend file checks its own internal slave coordinate.)"""
    model = load_robot(urdf("branching.urdf"))
    sim = backend.create(model, None)
    i = drive_mimic_master(sim, model)
    assert sim.q[i] == pytest.approx(0.03, abs=1e-3)
    assert np.linalg.eigvalsh(sim.mass_matrix()).min() > 0
