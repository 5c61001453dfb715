"""``momentum_observer``: the generalized-momentum observer (De Luca and Mattone 2003; De Luca
et al. 2006), the modern reference for sensing contacts from joint torques.

With p = M(q) q̇ the link-side generalized momentum, the dynamics give
ṗ = τ + C^T(q, q̇) q̇ - g(q) + τ_ext, τ the joint torques the sensors measure. The residual

    r = K_O (p - ∫ (τ + C^T q̇ - g + r) dt - p(0))

obeys ṙ = K_O (τ_ext - r): a first-order low-pass of the external force with bandwidth K_O
(``observer_gain``, 1/s), with no acceleration and no inversion of M. C^T q̇ - g is taken from
the model as Ṁ q̇ - h(q, q̇), h = C q̇ + g from ``inverse_dynamics(q, q̇, 0)`` and Ṁ q̇ from the
change of M(q) over the step. The torque sensors measure what the link side feels (motor minus
friction minus the rotor's inertial torque), so M and h are the link-only model: no rotor
inertia, no friction.
"""
from __future__ import annotations

import numpy as np

from secact.simulator import SimOverrides

from .common import COMMON_PARAMS, EstimatorNode, state_arrays


class MomentumObserver(EstimatorNode):
    """Generalized-momentum observer on the measured ``state`` (q, q̇ and the joint torque
    sensors' τ): residual r -> τ_ext with bandwidth ``observer_gain``."""

    NEEDS_SIMULATOR = True

    SCHEMA = {
        "type": "object", "additionalProperties": False,
        "properties": {
            "observer_gain": {"type": "number", "exclusiveMinimum": 0, "default": 150.0,
                              "description": "K_O, 1/s: the residual's bandwidth"},
            **COMMON_PARAMS,
        },
    }

    def setup(self):
        """The link-side model for M(q) and h(q, q̇)."""
        self.sim = self.ctx.make_simulator(SimOverrides(rotor_inertia=False, friction=False))
        self.K = float(self.params["observer_gain"])
        self.p0 = None

    def raw_estimate(self, k, inputs):
        """One observer step with the sample of this tick."""
        msg = inputs.get("state")
        if msg is None:
            return None
        q, qd, tau = state_arrays(msg)
        M = self.sim.mass_matrix(q)
        p = M @ qd
        if self.p0 is None:
            self.p0, self.integral, self.r, self.M_prev = p, np.zeros(self.n), np.zeros(self.n), M
            return q, self.r.copy()
        dt = self.ctx.dt
        # beta = g - C^T q̇ = h - Ṁ q̇ (h = C q̇ + g)
        beta = self.sim.inverse_dynamics(q, qd, np.zeros(self.n)) - (M - self.M_prev) / dt @ qd
        self.M_prev = M
        self.integral += dt * (tau - beta + self.r)
        self.r = self.K * (p - self.p0 - self.integral)
        return q, self.r.copy()
