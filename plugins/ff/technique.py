"""Feedforward + low-gain feedback (F&F)."""
from __future__ import annotations

import hashlib
import json
import os
import tempfile
from pathlib import Path

import numpy as np

import secact

from secact.plugins.technique_common import (COMMON_PARAMS, SimulatedRobotStage, gain_params, gains_from_params,
                                             match_joints, trajectory_samples)

#: Which feedforward sources produce what (see the node doc).
FEEDFORWARD_SOURCES = ("nominal_id", "reduced", "channel", "gravity", "none")


class FfTechnique(SimulatedRobotStage):
    """F&F (paper Sec. IV-2): feedforward torques plus PD feedback at a small fraction of the
    hardware gains (default 0.5 %, Kd by the sqrt rule), on the simulated robot; the simulated
    trajectory goes to the driver.

    ``feedforward`` selects where the torques come from; this decides where secondary motion
    comes from, because exact inverse dynamics of the primary motion on the very model that is
    simulated reproduces the primary motion and yields no secondary motion at all:

    - ``nominal_id``: inverse dynamics of the primary motion on the *nominal* robot. Secondary
      motion comes only from what the simulated robot does differently: ``mass_scale`` /
      ``inertia_scale`` / ``gravity_scale`` != 1, and the ``external`` force.
    - ``reduced``: full inverse dynamics for the ``primary_joints`` (the DOFs that make the
      primary motion), gravity compensation only for the others: the reaction torques of the
      primary motion are unopposed except by the low-gain feedback (the largest effect).
    - ``channel``: torques read from the ``torque`` input (joint_state_t ``tau``, e.g. torques
      measured on the hardware during a baseline run); joints it lacks get gravity compensation.
    - ``gravity``: gravity compensation at the primary pose only; ``none``: no feedforward.

    With ``motion`` (the source's file) the nominal model's part of the feedforward is computed
    before the run for every sample of that trajectory; a tick whose motion sample is exactly
    the trajectory's sample of that tick uses the table, any other (a live stream, a filtered or
    re-timed motion) is computed online. Both are the same computation on the same numbers, so
    the torques are bit-identical either way. The table is cached in ``cache_dir`` by a hash of
    the trajectory, the model, the feedforward params and the simulator backend (with its
    engine's version), like eigen's preparation.
    """

    SCHEMA = {
        "type": "object", "additionalProperties": False,
        "properties": {
            "feedforward": {"enum": list(FEEDFORWARD_SOURCES), "default": "nominal_id"},
            "primary_joints": {"type": "array", "items": {"type": "string"}, "x-joints": "items",
                               "description": "for feedforward 'reduced': joints given full "
                                              "inverse dynamics (names/patterns)"},
            "cache_dir": {"type": "string", "default": "~/.cache/secact/ff",
                          "description": "where the nominal feedforward along the motion file is "
                                         "cached ('' = not cached)"},
            **gain_params(),
            **COMMON_PARAMS,
        },
    }
    LOOP_GRAVITY = "feedforward"
    # control() and feedforward() only read q, qd, qdd (the channel's overlay writes a copy)
    _motion_views = True

    @classmethod
    def validate_params(cls, params, base_dir, defaults):
        """'reduced' needs primary_joints."""
        if params.get("feedforward") == "reduced" and not params.get("primary_joints"):
            return [(("primary_joints",), "feedforward 'reduced' needs primary_joints")]
        return []

    @classmethod
    def validate_wiring(cls, inputs, outputs, params=None):
        """``feedforward: channel`` reads the ``torque`` input: it must be bound (else every
        tick would run without feedforward)."""
        errors = super().validate_wiring(inputs, outputs)
        if (params or {}).get("feedforward") == "channel" and "torque" not in inputs:
            errors = list(errors or []) + [(("inputs",), (
                "feedforward: channel takes its torques from the 'torque' input, which is not "
                "bound: bind it (inputs: {torque: CHANNEL}, a joint_state_t whose tau are the "
                "torques) or choose another feedforward (nominal_id, gravity)"))]
        return errors

    def configure(self):
        p = self.params
        self.kp, self.kd = gains_from_params(self.model, p, default_fraction=0.005)
        self.primary = (match_joints(self.names, p.get("primary_joints"), "primary_joints")
                        if p.get("primary_joints") else np.ones(self.n, dtype=bool))

    def prepare(self):
        # Feedforward is computed on the nominal robot, never on the scaled one.
        self.nominal = self.ctx.make_simulator(self.nominal_overrides())
        self._idx = {nm: i for i, nm in enumerate(self.names)}
        self._table = None
        self.table_source = None
        self._rows_are_table = False
        if self.params["feedforward"] != "none" and self.params.get("motion"):
            traj = self.trajectory()
            self._table = self.nominal_table(traj)
            # the stage recognises the motion by the table's own samples, so a recognised row
            # is a table hit
            self._motion_rows = self.motion_rows(trajectory_samples(traj))
            self._rows_are_table = True

    def table_key(self, traj) -> str:
        """Hash of everything the nominal feedforward table depends on."""
        p, o, sim = self.params, self.nominal_overrides(), self.nominal
        key = {"traj": traj.digest(), "model": self.model.fingerprint(),
               "feedforward": p["feedforward"],
               "primary": self.primary.tolist() if p["feedforward"] == "reduced" else None,
               "nominal": repr(o),  # every override of the nominal robot, floats by repr
               "simulator": f"{type(sim).__module__}.{type(sim).__qualname__}",
               "engine": str(getattr(sim, "engine_version", "")), "secact": secact.__version__,
               "version": 1}
        return hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:24]

    def nominal_table(self, traj):
        """``(keys, TAU)``: per sample of the trajectory, with one more for after its end (the
        last pose at rest, as :meth:`Trajectory.sample` gives it), the bytes of ``(q, qd, qdd)``
        and the nominal model's feedforward (:meth:`model_feedforward`)."""
        Q, QD, QDD = trajectory_samples(traj)
        # bytes, not arrays: comparing them is ~10x cheaper than (q == Q[k]).all(), they hold
        # nothing for the garbage collector, and equal bytes are the very same numbers
        keys = [q.tobytes() + qd.tobytes() + qdd.tobytes() for q, qd, qdd in zip(Q, QD, QDD)]
        cdir = self.params.get("cache_dir")
        cache = Path(cdir).expanduser() / f"{self.table_key(traj)}.npy" if cdir else None
        if cache is not None and cache.exists():
            try:
                TAU = np.load(cache)
                if TAU.shape == (len(keys), self.n) and TAU.dtype == np.float64:
                    # (not a counter: counters are recorded, and a run's log must not depend
                    # on whether an earlier run filled the cache)
                    self.table_source = f"cached ({cache})"
                    return keys, TAU
            except (OSError, ValueError) as exc:  # a damaged file is computed again
                self.ctx.log.warning("ff cache %s not read: %s", cache, exc)
        TAU = np.array([self.model_feedforward(q, qd, qdd) for q, qd, qdd in zip(Q, QD, QDD)])
        if cache is not None:
            try:
                cache.parent.mkdir(parents=True, exist_ok=True)
                # written aside and renamed: a run reading it at the same time never sees half
                fd, tmp = tempfile.mkstemp(dir=cache.parent, suffix=".tmp")
                try:
                    with os.fdopen(fd, "wb") as fh:
                        np.save(fh, TAU)
                    os.replace(tmp, cache)
                finally:
                    if os.path.exists(tmp):
                        os.unlink(tmp)
            except OSError as exc:  # a read-only cache is not a reason to fail the run
                self.ctx.log.warning("ff cache not written: %s", exc)
        self.table_source = f"computed ({len(keys)} samples)"
        return keys, TAU

    def model_feedforward(self, q, qd, qdd):
        """The nominal model's part of the feedforward at one sample (gravity compensation for
        ``channel``, to be overlaid by the measured torques)."""
        src = self.params["feedforward"]
        if src in ("gravity", "channel"):
            return self.nominal.gravity_torques(q)
        tau = self.nominal.inverse_dynamics(q, qd, qdd)
        if src == "reduced":
            tau = np.where(self.primary, tau, self.nominal.gravity_torques(q))
        return tau

    def feedforward(self, q, qd, qdd, inputs, k=None, row=None):
        """The feedforward torque of one tick, per the ``feedforward`` param: from the table
        when ``(q, qd, qdd)`` is exactly the prepared trajectory's sample of tick ``k``, else
        computed online. ``row``: the stage's :attr:`motion_row` of these very arrays (the
        motion message already recognised as that sample: no comparison needed). The result
        may be a row of the table: do not write into it."""
        src = self.params["feedforward"]
        if src == "none":
            return np.zeros(self.n)
        tab = self._table
        tau = None
        if tab is not None and k is not None:
            keys, TAU = tab
            i = min(k, len(TAU) - 1)
            if row == i and self._rows_are_table:
                tau = TAU[i]
            elif q.tobytes() + qd.tobytes() + qdd.tobytes() == keys[i]:
                tau = TAU[i]
        if tau is None:
            self.ctx.counters["ff_online"] += 1
            tau = self.model_feedforward(q, qd, qdd)
        if src == "channel":
            tau = tau.copy()
            msg = inputs.get("torque")
            if msg is None:
                self.ctx.counters["ff_missing"] += 1
                return tau
            idx = self._idx
            for j, nm in enumerate(msg.names):
                if nm in idx:
                    tau[idx[nm]] = msg.tau[j]
        return tau

    def control(self, k, q, qd, qdd, inputs):
        return q, qd, self.feedforward(q, qd, qdd, inputs, k, self.motion_row)

    def summary(self):
        p = self.params
        lines = super().summary() + [
            f"feedforward {p['feedforward']}, Kp fraction {p['gain_fraction']:g} "
            f"(overrides {p.get('gain_overrides') or {}}), Kd {p.get('kd_fraction') or p['kd_rule']}"]
        if getattr(self, "table_source", None):
            online = self.ctx.counters.get("ff_online", 0)
            lines.append(f"nominal feedforward along the motion file {self.table_source}; "
                         f"{online} tick(s) computed online")
        return lines
