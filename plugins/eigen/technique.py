"""Eigenphysics + low-gain feedback."""
from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

from secact.plugins.technique_common import (COMMON_PARAMS, SimulatedRobotStage, gain_params, gains_from_params)

from .projection import SPLITS, EigenBasis, analyse, project


class EigenTechnique(SimulatedRobotStage):
    """Eigenphysics (paper Sec. IV-3). Before the run: inverse dynamics of the whole primary
    trajectory (``motion``: the source's file) on the nominal robot, SVD of the M x M torque
    covariance, split into mostly-actuated and near-unactuated eigenvectors (``split``: largest
    linear gap by default, or ``log_gap``, ``count``, ``energy``), torques projected to
    ``U^T U (tau - mu) + mu``. During the run the projected torques are the feedforward of the
    simulated robot, with PD feedback at a small fraction of the hardware gains. The preparation
    is cached in ``cache_dir`` by a hash of the trajectory, the model fingerprint and the params.

    Adding the mean back leaves a constant torque that would shift low-gain joints before the
    motion starts. ``start`` says how the run begins:

    - ``equilibrium`` (default): the simulation starts at the rest pose of the first projected
      torque (plus the PD pulling to the primary pose); the driver ramps the robot there.
    - ``ramp``: the simulation starts at the primary pose and the feedforward blends from the
      unprojected inverse-dynamics torque (which holds that pose exactly) into the projected one
      over ``ramp_s`` seconds (smoothstep), so the offset builds up smoothly instead of at once.
      Put the ramp in the primary motion's initial rest.
    - ``primary``: at the primary pose with the projected torque at once (it drifts at once).
    """

    SCHEMA = {
        "type": "object", "additionalProperties": False, "required": ["motion"],
        "properties": {
            "split": {"enum": list(SPLITS), "default": "gap"},
            "keep": {"type": "integer", "minimum": 0, "description": "for split: count"},
            "energy": {"type": "number", "exclusiveMinimum": 0, "maximum": 1,
                       "description": "for split: energy"},
            "cache_dir": {"type": "string", "default": "~/.cache/secact/eigen"},
            "start": {"enum": ["equilibrium", "ramp", "primary"], "default": "equilibrium",
                      "description": "how the constant offset of the projection is entered"},
            "ramp_s": {"type": "number", "exclusiveMinimum": 0, "default": 0.3,
                       "description": "for start: ramp, blend time from the inverse-dynamics "
                                      "to the projected torque [s]"},
            **gain_params(),
            **COMMON_PARAMS,
        },
    }
    LOOP_GRAVITY = "feedforward"

    @classmethod
    def validate_params(cls, params, base_dir, defaults):
        """split count/energy need keep/energy."""
        errs = []
        if params.get("split") == "count" and params.get("keep") is None:
            errs.append((("keep",), "split 'count' needs keep"))
        if params.get("split") == "energy" and params.get("energy") is None:
            errs.append((("energy",), "split 'energy' needs energy"))
        return errs

    def configure(self):
        p = self.params
        self.kp, self.kd = gains_from_params(self.model, p, default_fraction=0.005)

    def cache_key(self, traj) -> str:
        """Hash of the trajectory, the model and every param that changes the preparation."""
        p = self.params
        o = self.nominal_overrides()
        key = {"traj": traj.digest(), "model": self.model.fingerprint(), "split": p["split"],
               "keep": p.get("keep"), "energy": p.get("energy"),
               "rotor_inertia": o.rotor_inertia, "version": 1}
        return hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:24]

    def prepare(self):
        traj = self.trajectory()
        self.traj = traj
        cache = Path(self.params["cache_dir"]).expanduser() / f"{self.cache_key(traj)}.npz"
        self.cache_hit = cache.exists()
        if self.cache_hit:
            z = np.load(cache)
            self.tau, self.tau_proj = z["tau"], z["tau_proj"]
            self.basis = EigenBasis(z["mu"], z["eigvals"], z["eigvecs"], int(z["keep"]),
                                    str(z["rule"]))
        else:
            nominal = self.ctx.make_simulator(self.nominal_overrides())
            self.tau = np.array([nominal.inverse_dynamics(q, qd, qdd)
                                 for q, qd, qdd in zip(traj.q, traj.qd, traj.qdd)])
            p = self.params
            self.basis = analyse(self.tau, p["split"], p.get("keep"), p.get("energy"))
            self.tau_proj = project(self.tau, self.basis)
            try:
                cache.parent.mkdir(parents=True, exist_ok=True)
                b = self.basis
                np.savez(cache, tau=self.tau, tau_proj=self.tau_proj, mu=b.mu,
                         eigvals=b.eigvals, eigvecs=b.eigvecs, keep=b.keep, rule=b.rule)
            except OSError as exc:  # a read-only cache is not a reason to fail the run
                self.ctx.log.warning("eigen cache not written: %s", exc)
        self.ctx.counters["eigen_cache_hit" if self.cache_hit else "eigen_cache_miss"] += 1

    def _ff(self, k):
        i = min(k, len(self.tau_proj) - 1)
        if self.params["start"] == "ramp":
            w = self.ramp_weight(k)
            if w < 1.0:
                return (1.0 - w) * self.tau[i] + w * self.tau_proj[i]
        return self.tau_proj[i]

    def ramp_weight(self, k) -> float:
        """Weight of the projected torque at tick ``k`` for ``start: ramp`` (smoothstep 0 -> 1
        over ``ramp_s``)."""
        u = min(max(k * self.ctx.dt / float(self.params.get("ramp_s", 0.3)), 0.0), 1.0)
        return u * u * (3.0 - 2.0 * u)

    def initial_state(self, q, qd):
        if self.params["start"] != "equilibrium":
            return q, qd
        # Rest of the simulated robot under the first projected torque plus the PD pulling to q:
        # G(x) = tau_proj[0] + Kp (q - x), solved by Newton with a finite-difference Jacobian.
        tau0 = self._ff(0)
        x = q.copy()
        for _ in range(20):
            r = self.sim.gravity_torques(x) - tau0 - self.kp * (q - x)
            if np.max(np.abs(r)) < 1e-9:
                break
            J = np.empty((self.n, self.n))
            h = 1e-6
            g0 = self.sim.gravity_torques(x)
            for i in range(self.n):
                xe = x.copy(); xe[i] += h
                J[:, i] = (self.sim.gravity_torques(xe) - g0) / h
            J += np.diag(self.kp)
            x = x - np.linalg.lstsq(J, r, rcond=None)[0]
        self.start_offset = x - q
        return x, qd

    def control(self, k, q, qd, qdd, inputs):
        return q, qd, self._ff(k)

    def split_report(self) -> str:
        """The chosen split: kept count, eigenvalues, and the kept/dropped energy."""
        b = self.basis
        lam = b.eigvals
        kept = lam[:b.keep].sum() / max(lam.sum(), 1e-300)
        return (f"eigen split ({b.rule}): kept {b.keep} of {len(lam)} eigenvectors "
                f"({100 * kept:.1f} % of torque variance); eigenvalues "
                + " ".join(f"{v:.3g}" for v in lam))

    def summary(self):
        lines = super().summary() + [self.split_report(),
                                     f"cache {'hit' if self.cache_hit else 'miss'}"]
        if self.params["start"] == "ramp":
            lines.append(f"start: ramp from the inverse-dynamics to the projected torque over "
                         f"{float(self.params.get('ramp_s', 0.3)):g} s")
        if hasattr(self, "start_offset"):
            lines.append(f"equilibrium start offset max {np.abs(self.start_offset).max():.4f} rad")
        return lines
