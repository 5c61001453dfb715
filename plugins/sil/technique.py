"""Simulation-in-the-loop (SIL): chosen DOFs passive in simulation, the rest at hardware gains."""
from __future__ import annotations

import numpy as np

from secact.plugins.technique_common import COMMON_PARAMS, SimulatedRobotStage, match_joints


class SilTechnique(SimulatedRobotStage):
    """SIL (paper Sec. IV-1). The ``passive`` joints (names or fnmatch patterns) are simulated as
    frictionless motors without rotor inertia and without PD: they move only by what reaches
    them through the body. Every other joint tracks the primary motion at the hardware gains
    (with rotor inertia, so the hardware loop's damping is kept). The simulated positions go to
    the driver. Passive joints get no feedforward; ``gravity_hold`` optionally gives them
    gravity compensation at their simulated pose (off: they hang as the physics says)."""

    ROTOR_INERTIA_DEFAULT = True

    SCHEMA = {
        "type": "object", "additionalProperties": False, "required": ["passive"],
        "properties": {
            "passive": {"type": "array", "items": {"type": "string"}, "minItems": 1,
                        "description": "passive joints: names or fnmatch patterns"},
            "gravity_hold": {"type": "boolean", "default": False,
                             "description": "gravity-compensate the passive joints"},
            **COMMON_PARAMS,
        },
    }

    @classmethod
    def validate_params(cls, params, base_dir, defaults):
        """Nothing beyond the schema (the patterns are checked against the robot at start)."""
        return []

    def configure(self):
        self.passive = match_joints(self.names, self.params["passive"], "passive")
        self.kp = np.asarray(self.model.hw_kp, dtype=float).copy()
        self.kd = np.asarray(self.model.hw_kd, dtype=float).copy()

    def control(self, k, q, qd, qdd, inputs):
        tau = np.zeros(self.n)
        if self.params.get("gravity_hold"):
            g = self.sim.gravity_torques(self.sim.q)
            tau[self.passive] = g[self.passive]
        # Passive joints start (and are targeted) wherever the primary motion says; the target
        # is ignored by the simulator for them.
        return q, qd, tau

    def initial_state(self, q, qd):
        q0 = q.copy()
        q0[self.passive] = q[self.passive]
        return q0, qd

    def summary(self):
        return super().summary() + [
            "passive: " + ", ".join(n for n, p in zip(self.names, self.passive) if p)]
