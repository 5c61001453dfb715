"""exudyn backend: physics against closed forms, SIMON, state handling. All real simulation."""
from __future__ import annotations

import math

import numpy as np
import pytest

from secact.model import Kinematics, load_robot
from secact.simulator import Payload, SimOverrides, SimulationDiverged, Simulator
from secact.plugins.sim_exudyn import ExudynSimulator, create_simulator, secact_simulator_backends
from fixtures_sim import SIMON, chain_model, mechanical_energy, no_cwd_writes, pendulum_model, urdf  # noqa: F401

PASSIVE = SimOverrides(rotor_inertia=False, friction=False)


def _passive_sim(model, **kw):
    sim = create_simulator(model, kw.pop("overrides", PASSIVE), **kw)
    sim.set_passive(np.ones(model.dof, dtype=bool))
    return sim


def test_backend_hook():
    (b,) = secact_simulator_backends()
    assert b.name == "exudyn" and b.available()
    sim = b.create(pendulum_model(), PASSIVE)
    assert isinstance(sim, Simulator) and sim.dof == 1 and sim.joint_names == ["swing"]


def test_pendulum_small_angle_period(no_cwd_writes, capfd):
    L, g = 1.0, 9.81
    model = pendulum_model(L)
    sim = _passive_sim(model, q0=[0.01], spectral_radius=1.0, newton_tolerance=1e-10)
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


def test_passive_chain_conserves_energy():
    model = chain_model(3)
    sim = _passive_sim(model, q0=[0.6, 0.3, -0.4], spectral_radius=1.0, newton_tolerance=1e-10)
    E_rest = sum(l.mass * 9.81 * c for l, c in
                 [(model.links["l0"], -0.5), (model.links["l1"], -1.5), (model.links["l2"], -2.5)])
    E0 = mechanical_energy(sim, model)
    scale = E0 - E_rest  # energy above the hanging rest
    worst = 0.0
    for k in range(10000):  # 10 s at 1 ms
        sim.step(1e-3)
        if k % 100 == 99:
            worst = max(worst, abs(mechanical_energy(sim, model) - E0))
    assert np.abs(sim.q).max() > 0.1  # it really moved
    assert worst / scale < 1e-3


def test_gravity_torques_two_link_analytic():
    model = load_robot(urdf("planar2.urdf"))
    sim = _passive_sim(model)
    g, m1, l1c, m2, l1, l2c = 9.81, 1.0, 1.0, 2.0, 1.0, 0.5
    for q1, q2 in [(0.3, -0.7), (1.2, 0.4), (-2.0, 1.0)]:
        tau = sim.gravity_torques([q1, q2])
        t1 = g * (m1 * l1c * math.sin(q1) + m2 * (l1 * math.sin(q1) + l2c * math.sin(q1 + q2)))
        t2 = g * m2 * l2c * math.sin(q1 + q2)
        assert np.allclose(tau, [t1, t2], atol=1e-9 * 30)


def _jacobian_mass_matrix(model, q, overrides=None):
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
def test_mass_matrix_spd_and_matches_kinematics(path):
    model = load_robot(path)
    sim = create_simulator(model, SimOverrides(rotor_inertia=False))
    rng = np.random.default_rng(1)
    for _ in range(3):
        q = rng.uniform(-0.8, 0.8, model.dof)
        M = sim.mass_matrix(q)
        assert np.allclose(M, M.T, atol=1e-14)
        assert np.linalg.eigvalsh(M).min() > 0
        assert np.allclose(M, _jacobian_mass_matrix(model, q), atol=1e-10)
    # rotor inertia adds ratio^2 * rotor on the diagonal
    sim_r = create_simulator(model)
    q = rng.uniform(-0.8, 0.8, model.dof)
    assert np.allclose(sim_r.mass_matrix(q) - sim.mass_matrix(q), np.diag(model.rotor_inertia))


def test_inverse_dynamics_then_forward_reproduces_trajectory():
    """tau(t) = ID(q*(t)) of a smooth trajectory, applied open loop (zero gains), gives q*(t)."""
    model = load_robot(urdf("arm7.urdf"))
    ov = SimOverrides(friction=False)  # rotor inertia on: ID and simulation both include it
    h = 1e-4
    A = np.linspace(0.3, 0.1, model.dof)
    w = 2 * math.pi * 1.5

    def traj(t):
        return A * np.sin(w * t) + 0.2, A * w * np.cos(w * t), -A * w * w * np.sin(w * t)

    q0, qd0, _ = traj(0.0)
    sim = create_simulator(model, ov, dt=h, q0=q0, qd0=qd0, newton_tolerance=1e-12)
    sim.set_gains(0.0, 0.0)
    sim.set_feedforward(sim.inverse_dynamics(*traj(0.0)))
    sim.set_state(q0, qd0)  # initial accelerations consistent with the initial torque
    worst = 0.0
    for k in range(2000):  # 0.2 s
        t1 = (k + 1) * h
        # generalized-alpha satisfies the equations of motion at the end of the step
        sim.set_feedforward(sim.inverse_dynamics(*traj(t1)))
        sim.step(h)
        worst = max(worst, np.abs(sim.q - traj(t1)[0]).max())
    assert worst < 1e-6


def test_inverse_dynamics_replays_simulated_trajectory_exactly():
    """Record a PD-driven SIMON run, replay ID(q, qd, qdd) of it open loop: same motion."""
    model = load_robot(SIMON)
    ov = SimOverrides(friction=False)
    kw = dict(newton_tolerance=1e-12)
    a = create_simulator(model, ov, **kw)
    rec = []
    for k in range(300):
        t = (k + 1) * 1e-3
        a.set_targets(0.4 * np.sin(6 * t) * np.ones(model.dof))
        a.step(1e-3)
        rec.append((a.q, a.qd, a.qdd))
    b = create_simulator(model, ov, **kw)
    b.set_gains(0.0, 0.0)
    worst = 0.0
    for q, qd, qdd in rec:
        b.set_feedforward(b.inverse_dynamics(q, qd, qdd))
        b.step(1e-3)
        worst = max(worst, np.abs(b.q - q).max())
    assert worst < 1e-6


def test_external_force_gives_jacobian_transpose_torques():
    model = load_robot(urdf("arm7.urdf"))
    ov = SimOverrides(gravity=(0, 0, 0), rotor_inertia=False, friction=False)
    q0 = np.array([0.3, 0.5, -0.2, -1.0, 0.4, 0.6, 0.1])
    F, T, pt = np.array([3.0, -2.0, 5.0]), np.array([0.2, 0.1, -0.3]), np.array([0.01, 0.02, 0.05])
    sim = _passive_sim(model, overrides=ov, q0=q0, newton_tolerance=1e-12)
    J = sim.link_jacobian("flange", pt)
    tau_expected = J[:3].T @ F + J[3:].T @ T
    # static check: the opposite generalized force holds the robot exactly still
    sim.set_external_force("flange", F, point=pt, torque=T)
    sim.set_generalized_force(-tau_expected)
    for _ in range(20):
        sim.step(1e-3)
    assert np.abs(sim.q - q0).max() < 1e-9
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
    assert np.abs(sim.q - q0).max() < 1e-12


def test_external_force_on_merged_link_and_link_pose():
    model = load_robot(SIMON)
    sim = create_simulator(model, SimOverrides(gravity=(0, 0, 0)))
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


def test_simon_holds_pose_under_hardware_gains():
    model = load_robot(SIMON)
    q_star = np.zeros(model.dof)
    for name, deg in [("torso_pitch", 10), ("torso_yaw", 20), ("left_shoulder_x", 60), ("right_shoulder_x", 90),
                      ("right_elbow_x", 60), ("left_elbow_x", 30), ("right_wrist_x", -40), ("left_shoulder_y", 30)]:
        q_star[model.joint_index(name)] = math.radians(deg)
    sim = create_simulator(model, q0=q_star)  # hardware gains, rotor inertia and friction on
    sim.set_targets(q_star)  # pure PD: no gravity feedforward
    for _ in range(1000):
        sim.step(1e-3)
    err = np.degrees(np.abs(sim.q - q_star))
    assert err.max() < 0.5, dict(zip(model.joint_names, err.round(3)))
    assert np.abs(sim.qd).max() < 1e-3
    # the actuators hold gravity: tau_applied ~ gravity torques
    assert np.allclose(sim.tau_motor, sim.gravity_torques(sim.q), atol=0.05)


def test_simon_passive_left_arm_swings_when_torso_turns():
    model = load_robot(SIMON)
    left = model.select_joints(["left_*"])
    mask = np.zeros(model.dof, dtype=bool)
    mask[left] = True
    iy = model.joint_index("torso_yaw")

    def run(turn):
        sim = create_simulator(model)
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


def test_save_restore_bit_exact():
    model = load_robot(SIMON)
    sim = create_simulator(model)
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
            out.append(np.concatenate([sim.q, sim.qd, sim.qdd, [sim.time]]))
        return np.array(out)

    a = cont()
    sim.set_passive(np.ones(model.dof, dtype=bool))
    sim.clear_external_forces()
    sim.restore_state(st)
    assert sim.time == st.time
    b = cont()
    assert np.array_equal(a, b)


def test_divergence_raises_not_nan():
    model = load_robot(urdf("planar2.urdf"))
    sim = create_simulator(model, q0=[0.1, 0.0])
    sim.set_gains([-1e7, -1e7], [0.0, 0.0])  # absurd negative stiffness: exponential blow-up
    with pytest.raises(SimulationDiverged, match=r"joint 'j\d'.*|t = "):
        for _ in range(10000):
            sim.step(1e-3)
            assert np.all(np.isfinite(sim.q))
    with pytest.raises(SimulationDiverged):
        sim.step(1e-3)  # stays diverged until the state is reset
    sim.set_gains(100.0, 10.0)
    sim.set_state([0.0, 0.0])
    sim.step(1e-3)
    assert np.all(np.isfinite(sim.q))


def test_overrides_mass_scale_payload_gravity():
    model = load_robot(urdf("planar2.urdf"))
    q = [0.4, 0.2]
    base = create_simulator(model).gravity_torques(q)
    heavy = create_simulator(model, SimOverrides(mass_scale=2.0)).gravity_torques(q)
    assert np.allclose(heavy, 2 * base)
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
    sim.set_targets([1.0, 0.0])  # 1e4 Nm requested, effort limit 100 Nm
    sim.step(1e-3)
    assert sim.saturated[0] and abs(sim.tau_motor[0]) == pytest.approx(100.0)
    unsat = create_simulator(model, SimOverrides(friction=False))
    unsat.set_gains([1e4, 1e4], [100.0, 100.0])
    unsat.set_targets([1.0, 0.0])
    unsat.step(1e-3)
    assert abs(sim.q[0]) < abs(unsat.q[0])


def test_friction_and_passive_semantics():
    model = load_robot(urdf("arm7.urdf"))  # URDF friction: viscous 0.5, Coulomb 0.1
    sim = create_simulator(model, SimOverrides(gravity=(0, 0, 0)), qd0=np.full(7, 0.5))
    sim.set_gains(0.0, 0.0)
    sim.step(1e-3)
    tf = sim.tau_friction
    assert np.allclose(tf, -0.1 * np.tanh(sim.qd / 0.01) - 0.5 * sim.qd)
    assert np.allclose(sim.tau_applied, sim.tau_motor + tf)
    sim.set_passive(np.ones(7, dtype=bool))
    sim.step(1e-3)
    assert np.all(sim.tau_friction == 0) and np.all(sim.tau_motor == 0)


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
    k = [j.name for j in model.tree_joints].index("finger_right_joint")
    qt = sim._mbs.systemData.GetODE2Coordinates()
    assert qt[k] == pytest.approx(sim.q[i], abs=1e-4)
    # M and ID of the reduced (mimic) model stay consistent
    M = sim.mass_matrix()
    assert np.linalg.eigvalsh(M).min() > 0


def test_restore_brings_back_the_saved_gains():
    """Gains changed after save_state must not survive restore_state."""
    model = load_robot(SIMON)
    sim = create_simulator(model)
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
    # Before the fix the newer gains stayed in force (0.057 rad off after 20 ms). The solver's
    # re-initialisation after a step taken in between leaves ulp-level differences (1e-16).
    np.testing.assert_allclose(cont(), ref, rtol=0, atol=1e-12)
