"""Simulation-in-the-loop (SIL): chosen DOFs passive in simulation, the rest at hardware gains."""
from __future__ import annotations

import numpy as np

from secact.stability import GainParams

from secact.plugins.technique_common import (COMMON_PARAMS, SimulatedRobotStage, gain_params, gains_from_params,
                                             joint_values, match_joints)

_DAMPING = {"oneOf": [{"type": "number", "minimum": 0},
                      {"type": "object", "additionalProperties": {"type": "number",
                                                                  "minimum": 0},
                       "x-joints": "keys"}],
            "default": 0.0}


class SilTechnique(SimulatedRobotStage):
    """SIL (paper Sec. IV-1). The ``passive`` joints (names or fnmatch patterns) are simulated as
    frictionless motors without rotor inertia and without PD: they move only by what reaches
    them through the body. Every other joint tracks the primary motion at the hardware gains
    (with rotor inertia, so the hardware loop's damping is kept); ``gain_fraction`` /
    ``gain_overrides`` scale them as in F&F and eigen (default 1: the paper's SIL). The
    simulated positions go to the driver.

    Passive joints get no feedforward except, optionally:

    - ``passive_damping`` [N m s/rad] (a number or {joint pattern: value}): viscous damping of
      the bare mechanism (bearings, seals, cables), *not* of the motor and gearbox that the
      paper removes. Default 0 (the paper's passive joint). It is applied as a torque
      ``-c qd`` from the simulated velocity at the start of each step.
    - ``gravity_hold``: gravity compensation of the passive joints at their simulated pose
      (off: they hang as the physics says).

    SIL prepares nothing before the run, so it has no ``cache_dir`` (eigen has one for its
    projection).
    """

    ROTOR_INERTIA_DEFAULT = True
    #: Active joints: absolute kp/kd as every technique; passive joints: no PD, their bare
    #: mechanism's damping in ``passive_damping``.
    GAIN_PARAMS = GainParams(kp="kp", kd="kd", passive="passive", passive_damping="passive_damping")

    SCHEMA = {
        "type": "object", "additionalProperties": False, "required": ["passive"],
        "properties": {
            "passive": {"type": "array", "items": {"type": "string"}, "minItems": 1, "x-joints": "items",
                        "description": "passive joints: names or fnmatch patterns"},
            "passive_damping": {**_DAMPING, "description": "viscous damping of the passive "
                                "joints' bare mechanism, N m s/rad (number or {pattern: "
                                "value}); 0 = the paper's passive joint"},
            "gravity_hold": {"type": "boolean", "default": False,
                             "description": "gravity-compensate the passive joints"},
            **gain_params(default_fraction=1.0),
            **COMMON_PARAMS,
        },
    }

    @classmethod
    def validate_params(cls, params, base_dir, defaults):
        """Nothing beyond the schema (the patterns are checked against the robot at start)."""
        return []

    def configure(self):
        p = self.params
        self.passive = match_joints(self.names, p["passive"], "passive")
        self.kp, self.kd = gains_from_params(self.model, p, default_fraction=1.0)
        self.kp[self.passive] = 0.0
        self.kd[self.passive] = 0.0
        self.damping = self._damping(p.get("passive_damping", 0.0))

    def _damping(self, spec) -> np.ndarray:
        c = joint_values(self.names, spec, "passive_damping")
        c[~self.passive] = 0.0
        return c

    def control_loops(self):
        """The stage's loop; with ``gravity_hold`` the passive joints' weight is held from the
        simulated state, which the check must know (an inverted passive wrist is then not an
        unstable pendulum)."""
        loops = super().control_loops()
        if self.params.get("gravity_hold"):
            import dataclasses
            loops = [dataclasses.replace(lp, gravity_held=self.passive) for lp in loops]
        return loops

    def control(self, k, q, qd, qdd, inputs):
        tau = np.zeros(self.n)
        if self.params.get("gravity_hold"):
            g = self.sim.gravity_torques(self.sim.q)
            tau[self.passive] = g[self.passive]
        if np.any(self.damping):
            tau -= self.damping * self.sim.qd
        # Passive joints start (and are targeted) wherever the primary motion says; the target
        # is ignored by the simulator for them.
        return q, qd, tau

    def summary(self):
        names = [n for n, p in zip(self.names, self.passive) if p]
        c = self.damping[self.passive]
        damp = ("none" if not np.any(c) else
                ", ".join(f"{n} {v:g}" for n, v in zip(names, c) if v))
        p = self.params
        return super().summary() + [
            "passive: " + ", ".join(names),
            f"passive damping [N m s/rad]: {damp}",
            f"active joints: Kp fraction {p.get('gain_fraction', 1.0):g} "
            f"(overrides {p.get('gain_overrides') or {}})"]
