"""Verdicts of the stability check against nonlinear simulation (exudyn, SIMON, 1 kHz).

Rejected gain sets must actually diverge or drift away in the simulator; accepted ones must
stay bounded over a fast right-arm swing (minimum-jerk shoulder/elbow out and back in 1.5 s).

Two ways the loop is closed, matching the loop's declaration:
- PD inside the simulator's implicit integrator (a technique's simulated robot, no delay):
  ``sampling='continuous'``, ``delay_ticks=0``;
- an explicit PD in the feedforward from the previous tick's state, held over the step (a loop
  across the bus): ``sampling='zoh'``, ``delay_ticks=1``.
"""
from pathlib import Path

import numpy as np
import pytest


from secact.model import load_robot  # noqa: E402
from secact.plugins.sim_exudyn import create_simulator  # noqa: E402
from secact.simulator import SimOverrides, SimulationDiverged  # noqa: E402
from secact.stability import LoopSpec, Thresholds, check_loops, hardware_loop, tune_loops  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
H = 1e-3
#: A technique's simulated robot: frictionless motors without rotor inertia (the paper's SIL).
BARE = SimOverrides(rotor_inertia=False, friction=False)
#: The hardware emulated: rotor inertia on; friction off (it would only help stability).
HW = SimOverrides(rotor_inertia=True, friction=False)
DRIFT = 0.3       # rad from the commanded trajectory: "drifted away"
BOUNDED = 0.5     # rad: largest deviation an accepted set may show (secondary motion included)


@pytest.fixture(scope="module")
def simon():
    return load_robot(ROOT / "configs" / "robots" / "simon.yaml")


def minimum_jerk(s):
    s = np.clip(s, 0.0, 1.0)
    return 10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5


def swing(model, duration=2.0, t_swing=1.5):
    """Right shoulder forward/out and elbow flexion, out and back in ``t_swing``, then hold."""
    t = np.arange(int(round(duration / H)) + 1) * H
    half = t_swing / 2
    s = np.where(t < half, minimum_jerk(t / half), 1 - minimum_jerk((t - half) / half))
    s[t >= t_swing] = 0.0
    q = np.zeros((t.size, model.dof))
    for name, amp in (("right_shoulder_x", 1.3), ("right_elbow_x", 1.0), ("right_shoulder_y", 0.25)):
        q[:, model.joint_index(name)] = amp * s
    qd = np.gradient(q, H, axis=0)
    qdd = np.gradient(qd, H, axis=0)
    return q, qd, qdd


@pytest.fixture(scope="module")
def traj(simon):
    return swing(simon)


@pytest.fixture(scope="module")
def poses(traj):
    q = traj[0]
    return q[np.linspace(0, 1500, 50).astype(int)]      # sampled along the swing


def spec(model, poses, kp, kd, overrides, delay, grav="feedforward", name="loop"):
    ri = model.rotor_inertia if overrides.rotor_inertia else np.zeros(model.dof)
    return LoopSpec(name=name, node="technique", kind="simulation", model=model, overrides=overrides,
                    kp=kp, kd=kd, rotor_inertia=ri, delay_ticks=delay, gravity_compensation=grav,
                    poses=poses, rate_hz=1 / H, sampling="continuous" if delay == 0 else "zoh")


def simulate(model, traj, kp, kd, overrides, delay, grav="feedforward", perturb=None):
    """Track ``traj`` with inverse-dynamics feedforward (nominal model of the simulator) and the
    PD; returns (diverged, largest |q - q_ref| seen, joint of it)."""
    q, qd, qdd = traj
    sim = create_simulator(model, overrides)
    ff = np.array([sim.inverse_dynamics(q[k], qd[k], qdd[k]) for k in range(len(q))])
    x0 = q[0].copy()
    for name, dq in (perturb or {}).items():
        x0[model.joint_index(name)] += dq
    sim.set_state(x0, qd[0])
    kp, kd = np.asarray(kp, float), np.asarray(kd, float)
    if delay == 0:
        sim.set_gains(kp, kd)
    else:
        sim.set_gains(np.zeros(model.dof), np.zeros(model.dof))
    past = [(sim.q, sim.qd)] * (delay + 1)
    worst, joint = 0.0, None
    try:
        for k in range(len(q) - 1):
            if delay == 0:
                sim.set_targets(q[k + 1], qd[k + 1])
                sim.set_feedforward(ff[k])
            else:
                qm, qdm = past[0]                              # state measured `delay` ticks ago
                tau = ff[k] + kp * (q[k] - qm) + kd * (qd[k] - qdm)
                if grav == "measured":
                    tau += sim.gravity_torques(qm) - sim.gravity_torques(q[k])
                sim.set_feedforward(tau)
            sim.step(H)
            past = past[1:] + [(sim.q, sim.qd)]
            err = np.abs(sim.q - q[k + 1])
            if not np.all(np.isfinite(err)):
                return True, np.inf, None
            if err.max() > worst:
                worst, joint = float(err.max()), model.joint_names[int(err.argmax())]
            if worst > 3.0:
                return True, worst, joint
    except SimulationDiverged:
        return True, np.inf, joint
    return False, worst, joint


def uniform(model, f):
    """Kp = f Kp_hw, Kd = sqrt(f) Kd_hw (the damping-preserving rule)."""
    return model.hw_kp * f, model.hw_kd * np.sqrt(f)


def by_damping(model, kp, zeta=0.7):
    """Kd = 2 zeta sqrt(Kp m_eff), m_eff = 1/(M^-1)_ii of the bare robot at rest."""
    sim = create_simulator(model, BARE)
    m_eff = 1.0 / np.diag(np.linalg.inv(sim.mass_matrix(np.zeros(model.dof))))
    return 2 * zeta * np.sqrt(kp * m_eff), m_eff


def check(model, poses, *args, **kw):
    rep = check_loops([spec(model, poses, *args, **kw)], Thresholds(), create_simulator)
    return rep


# ----------------------------------------------------------------------------- rejected sets
def test_rejected_torso_pitch_at_half_percent_falls(simon, traj, poses):
    kp, kd = uniform(simon, 0.005)
    rep = check(simon, poses, kp, kd, BARE, 0)
    assert not rep.ok
    assert rep.worst.what == "spectral radius" and rep.worst.joint == "torso_pitch"
    # It falls slowly (Kp is just short of the gravity stiffness): swing, then hold for 6.5 s.
    diverged, err, joint = simulate(simon, swing(simon, duration=8.0), kp, kd, BARE, 0,
                                    perturb={"torso_pitch": 0.01})
    assert diverged or (err > DRIFT and joint == "torso_pitch"), (err, joint)


def test_rejected_kd_above_delay_limit_diverges(simon, traj, poses):
    kp = simon.hw_kp * 0.02
    kd, m_eff = by_damping(simon, kp)
    j = simon.joint_index("right_forearm_z")
    kd[j] = 2.0 * m_eff[j] / H                       # twice the one-tick-delay limit m_eff / h
    rep = check(simon, poses, kp, kd, BARE, 1, grav="measured")
    assert not rep.ok
    assert rep.worst.what == "spectral radius" and rep.worst.joint == "right_forearm_z"
    diverged, err, _ = simulate(simon, traj, kp, kd, BARE, 1, grav="measured")
    assert diverged


def test_rejected_negative_gain_drifts_away(simon, traj, poses):
    kp, kd = uniform(simon, 0.02)
    kp[simon.joint_index("right_elbow_x")] = -30.0
    rep = check(simon, poses, kp, kd, BARE, 0)
    assert not rep.ok
    assert rep.worst.what == "negative gain" and rep.worst.joint == "right_elbow_x"
    assert "negative" in rep.format_table()
    diverged, err, joint = simulate(simon, traj, kp, kd, BARE, 0, perturb={"right_elbow_x": 0.01})
    assert diverged or err > DRIFT, (err, joint)


def test_rejected_hardware_gains_without_rotor_inertia_diverge(simon, traj, poses):
    rep = check(simon, poses, simon.hw_kp, simon.hw_kd, BARE, 1)
    assert not rep.ok and rep.worst.what == "spectral radius"
    assert rep.loops[0].metrics.rho.max() > 2
    diverged, _, _ = simulate(simon, traj, simon.hw_kp, simon.hw_kd, BARE, 1)
    assert diverged


# ----------------------------------------------------------------------------- accepted sets
def test_accepted_two_percent_in_simulator_stays_bounded(simon, traj, poses):
    kp, kd = uniform(simon, 0.02)
    rep = check(simon, poses, kp, kd, BARE, 0)
    assert rep.ok, rep.format_table()
    diverged, err, joint = simulate(simon, traj, kp, kd, BARE, 0)
    assert not diverged and err < BOUNDED, (err, joint)


def test_accepted_hardware_loop_over_the_bus_stays_bounded(simon, traj, poses):
    rep = check_loops([hardware_loop("driver.hw", "driver", simon, poses=poses, delay_ticks=1)],
                      Thresholds(), create_simulator)
    assert rep.ok, rep.format_table()
    diverged, err, joint = simulate(simon, traj, simon.hw_kp, simon.hw_kd, HW, 1)
    assert not diverged and err < 0.02, (err, joint)


def test_accepted_damping_rule_with_delay_stays_bounded(simon, traj, poses):
    kp = simon.hw_kp * 0.02
    kd, _ = by_damping(simon, kp)
    rep = check(simon, poses, kp, kd, BARE, 1, grav="measured")
    assert rep.ok, rep.format_table()
    diverged, err, joint = simulate(simon, traj, kp, kd, BARE, 1, grav="measured")
    assert not diverged and err < BOUNDED, (err, joint)


def test_tuned_gains_pass_and_stay_bounded(simon, traj, poses):
    """Tune a delayed loop whose 5 % reference fails (its Kd, from the hardware, is far above
    the delay limit of the bare forearm): the tuner switches to the damping-ratio rule."""
    kp, kd = uniform(simon, 0.05)
    # Ten poses along the swing keep the tuner's ~100 checks quick. Tuned gains sit on the
    # boundary of the feasible set *at the sampled poses*: the check must sample the same ones
    # (a set tuned on 10 of the 50 poses failed at pose 25 of 50 by 0.01 dB).
    ref = spec(simon, poses[::5], kp, kd, BARE, 1, grav="measured", name="ff.sim")
    assert not check_loops([ref], Thresholds(), create_simulator).ok
    res = tune_loops([ref], Thresholds(), create_simulator, global_iters=8, joint_iters=4,
                     joints=["torso_*", "right_*"])
    assert res.ok, res.report.format_table()
    tuned = res.loops[0].tuned
    assert np.all(tuned.kp <= kp) and "damping ratio" in res.loops[0].note
    assert "kp: {torso_yaw:" in res.as_yaml()
    assert check_loops([tuned], Thresholds(), create_simulator).ok       # as the user pastes it
    diverged, err, joint = simulate(simon, traj, tuned.kp, tuned.kd, BARE, 1, grav="measured")
    assert not diverged and err < BOUNDED, (err, joint)
