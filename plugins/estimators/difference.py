"""``difference_estimator``: the paper's method (Sec. V): the external force from the difference
between the hardware's joint position, velocity and acceleration and the predicted motion.

Derivation from the hardware's closed loop (the robot's stiff servo, as ``robot_emulator`` runs
it and the robot file describes it). The robot obeys

    M̄(q) q̈ + h(q, q̇) + f(q̇) = sat(τ_ff + Kp (q_r - q) + Kd (q̇_r - q̇)) + τ_ext

with M̄ the mass matrix including the reflected rotor inertia, h Coriolis + gravity, f the
joint friction, (q_r, q̇_r, τ_ff) the command it tracks (the technique's simulated motion after
the driver) and sat the clip at the effort limits. With e = q - q_r and the reference motion's
own dynamics ID(q, q̇, q̈_r) = M̄ q̈_r + h, for an unsaturated servo

    τ_ext = Kp e + Kd ė + M̄(q) ë + [ID(q, q̇, q̈_r) + f(q̇) - τ_ff]

i.e. the stiff servo's reaction to the deviation, the inertia of the deviating motion, and the
part of the reference motion the feedforward did not pay for (gravity held by the servo's
steady error, for instance). A plain ``Kp e + Kd ė + M ë`` would report that last term as a
push. The node evaluates the equivalent ``M̄ q̈ + h + f - sat(...)`` with the same saturation
rule and the same timing as the hardware: the sample of tick ``k`` ends the step in which the
command of tick ``k - command_delay`` acted (2 for the driver's ``robot_command`` bound without
delay: one tick on the bus, one step). q̈ is the difference of the measured velocities over
that step; the velocity noise it amplifies is why ``cutoff_hz`` defaults to 40 Hz.
"""
from __future__ import annotations

from collections import deque

import numpy as np

from secact.msgtools import arrays
from secact.simulator import SimOverrides

from .common import COMMON_PARAMS, EstimatorNode, state_arrays


class DifferenceEstimator(EstimatorNode):
    """Push estimate from the difference between the measured motion (``state``) and the
    command the robot tracks (``command``: the driver's robot_command; or ``reference``: the
    technique's sim_state), through the hardware servo and the model (see module doc)."""

    NEEDS_SIMULATOR = True

    SCHEMA = {
        "type": "object", "additionalProperties": False,
        "properties": {
            "command_delay": {"type": "integer", "minimum": 0, "default": 2,
                              "description": "ticks from a command's tick to the sample that "
                                             "ends the step it acted in"},
            "rotor_inertia": {"type": "boolean", "default": True,
                              "description": "the hardware's reflected rotor inertia"},
            "friction": {"type": "boolean", "default": True,
                         "description": "the hardware's Coulomb + viscous friction"},
            "saturate": {"type": "boolean", "default": True,
                         "description": "the servo clips at the effort limits"},
            "coulomb_velocity": {"type": "number", "exclusiveMinimum": 0, "default": 0.01},
            **{**COMMON_PARAMS, "cutoff_hz": {**COMMON_PARAMS["cutoff_hz"], "default": 40.0}},
        },
    }

    def setup(self):
        """The hardware's model (rotor inertia, gains, friction, limits)."""
        p = self.params
        r = self.ctx.robot
        self.sim = self.ctx.make_simulator(SimOverrides(rotor_inertia=p["rotor_inertia"],
                                                        friction=False))
        self.kp = np.asarray(r.hw_kp, dtype=float)
        self.kd = np.asarray(r.hw_kd, dtype=float)
        self.effort = np.asarray(r.effort_limit, dtype=float)
        self.fc = np.asarray(r.coulomb_friction, dtype=float) if p["friction"] else np.zeros(self.n)
        self.fv = np.asarray(r.viscous_friction, dtype=float) if p["friction"] else np.zeros(self.n)
        self.commands = deque(maxlen=p["command_delay"] + 1)
        self.prev = None
        self.last_state_tick = None

    def _reference(self, inputs):
        msg = inputs.get("command")
        if msg is not None:
            if int(msg.n) != self.n:
                return None     # the hold command (n = 0): no target to compare with
            q, qd, ff = arrays(msg, "q", "qd", "tau_ff")
            return q, qd, ff
        msg = inputs.get("reference")
        if msg is not None and int(msg.n) == self.n:
            q, qd = arrays(msg, "q", "qd")
            return q, qd, np.zeros(self.n)
        return None

    def raw_estimate(self, k, inputs):
        """τ_ext = M̄ q̈ + h + f - sat(servo) over the step that ended at this sample."""
        self.commands.append(self._reference(inputs))
        msg = inputs.get("state")
        if msg is None:
            return None
        q, qd, _ = state_arrays(msg)
        prev, self.prev = self.prev, (q, qd)
        if prev is None or len(self.commands) < self.commands.maxlen:
            return None
        cmd = self.commands[0]
        if cmd is None:
            self.ctx.counters["no_reference"] += 1
            return None
        qr, qdr, ff = cmd
        q0, qd0 = prev
        dt = self.ctx.dt
        qdd = (qd - qd0) / dt
        servo = ff + self.kp * (qr - q) + self.kd * (qdr - qd)
        if self.params["saturate"]:
            # As on the hardware: a joint whose servo torque at the start of the step exceeds
            # its limit is torque-driven at the clipped value for the whole step.
            u0 = ff + self.kp * (qr - q0) + self.kd * (qdr - qd0)
            sat = np.abs(u0) > self.effort
            servo = np.where(sat, np.clip(u0, -self.effort, self.effort), servo)
        fric = self.fc * np.tanh(qd / self.params["coulomb_velocity"]) + self.fv * qd
        tau = self.sim.inverse_dynamics(q, qd, qdd) + fric - servo
        return q, tau
