"""Backend-neutral pieces shared by the :class:`~secact.simulator.Simulator` backends.

Every backend (exudyn, MuJoCo) simulates the same robot under the same control law (see
:mod:`secact.simulator`), so whatever does not depend on the physics engine lives here once:
argument checks, the command state and its setters, the bodies' inertials with the
:class:`~secact.simulator.SimOverrides` applied, the friction law, the saturation decision, the
divergence message and the end-of-step torque outputs. Integration, the joint-law plumbing into
the engine and the engine's state stay in the plugins.

This module must stay free of plugin and simulator-library imports: the framework is usable
(and importable) without any backend installed.
"""
from __future__ import annotations

import math
from typing import NamedTuple, Optional

import numpy as np

from secact import simulator_c
from secact.model import RobotModel, combine_inertial
from secact.simulator import Payload, SimOverrides, SimulationDiverged, Simulator

#: Mass [kg] and rotational inertia [kg m^2] given to a massless body: a massless leaf would make
#: the mass matrix singular (and MuJoCo refuses moving bodies without mass); this tiny body keeps
#: the physics intact. Both backends must use the same values to simulate the same robot.
TINY_MASS, TINY_INERTIA = 1e-9, 1e-12
_F64 = np.dtype(float)


def as_vector(x, n: int, what: str) -> np.ndarray:
    """``x`` as a new float array of shape ``(n,)`` (a scalar broadcasts); anything else is a
    ``ValueError`` naming ``what``."""
    if type(x) is np.ndarray and x.shape == (n,):
        # the per-tick case (a float vector of the right length): one call instead of four
        return x.astype(float)  # always a copy: the simulator must not alias caller buffers
    a = np.asarray(x, dtype=float)
    if a.ndim == 0:
        a = np.full(n, float(a))
    a = a.reshape(-1)
    if a.shape != (n,):
        raise ValueError(f"{what}: expected {n} values, got shape {np.shape(x)}")
    # a copy even when x already is a float array: the simulator must not alias caller buffers
    return a.copy()


class BodyInertial(NamedTuple):
    """Inertial of one model body in its body frame: ``mass`` [kg], ``com`` (3,), ``inertia``
    (3x3) about the COM. A tuple, so ``mass, com, inertia = b`` works as well."""

    mass: float
    com: np.ndarray
    inertia: np.ndarray


def body_inertials(model: RobotModel, overrides: SimOverrides) -> dict:
    """``{body: BodyInertial}`` of the overridden model, body frames, inertia about the COM.

    ``mass_scale`` scales mass and inertia of each source link about its own COM (same shape,
    other density), ``inertia_scale`` additionally the inertia; payloads are folded into the
    body they are attached to (a payload on the fixed base changes nothing). Every backend
    builds its bodies from this, so all of them simulate the same robot."""
    m, ov = model, overrides
    names = m.link_names
    fm = ov.link_factor("mass_scale", names, ov.mass_scale)
    fi = ov.link_factor("inertia_scale", names, ov.inertia_scale)
    out = {}
    for body, parts in m.parts.items():
        M, c, I = 0.0, np.zeros(3), np.zeros((3, 3))
        for p in parts:
            M, c, I = combine_inertial(M, c, I, p.mass * fm[p.name], p.com, p.inertia * fm[p.name] * fi[p.name])
        out[body] = BodyInertial(M, c, I)
    for pl in ov.payloads:
        if not isinstance(pl, Payload):
            raise TypeError(f"SimOverrides.payloads: expected Payload, got {type(pl).__name__}")
        body, Rb, pb = m.resolve_link(pl.link)
        if body == m.base_link:
            continue  # a payload on the fixed base changes nothing
        b = out[body]
        Ip = np.asarray(pl.inertia, dtype=float).reshape(3, 3)
        out[body] = BodyInertial(*combine_inertial(b.mass, b.com, b.inertia, float(pl.mass),
                                                   Rb @ np.asarray(pl.com, dtype=float) + pb, Rb @ Ip @ Rb.T))
    return out


def linearised_coulomb(F, D, fc, vs: float, qd):
    """Add smooth Coulomb friction ``-fc tanh(qd/vs)``, linearised about the velocity ``qd`` at
    the start of the step, to a joint law ``F - D qd``: returns ``(F', D')``.

    The slope at rest (``fc / vs``) is huge; putting it into the damping ``D`` lets the backend
    integrate it implicitly, only the remainder is an explicit force."""
    th = np.tanh(qd * (1.0 / vs))
    slope = fc * (1.0 / vs) * (1.0 - th * th)
    # kept as one expression, in this order: the backends' results are compared bit for bit
    return F + slope * qd - fc * th, D + slope


def divergence_message(t: float, joint: str, q, qd, div_q: float, div_qd: float, why: str = "") -> str:
    """The :class:`SimulationDiverged` message for ``joint`` at time ``t`` with state ``q``,
    ``qd`` against the limits (``why``: a backend's extra reason, with a leading space)."""
    return (f"simulation diverged at t = {t:.6f} s{why}: joint {joint!r} has "
            f"q = {float(q)!r}, qd = {float(qd)!r} (limits |q| <= {div_q:g}, "
            f"|qd| <= {div_qd:g}); check gains, time step and masses")


def within_limits(q, qd, div_q2: float, div_qd2: float) -> bool:
    """Cheap per-step divergence test: ``q . q <= div_q2`` and ``qd . qd <= div_qd2`` (the
    squared limits). True means no coordinate can be beyond its limit (``max |q_i| <=
    |q|``); a NaN or an overflow fails the test. False is not yet a divergence: the backend
    then asks :func:`diverged_index`, which decides per coordinate."""
    return bool(q @ q <= div_q2) and bool(qd @ qd <= div_qd2)


def diverged_index(q, qd, div_q: float, div_qd: float) -> Optional[int]:
    """Index of the first coordinate that is non-finite or beyond its limit, or ``None``.

    The slow path: backends first test :func:`within_limits` inline (that also fails on NaN)
    and call this only when that test fails, to keep the per-step cost small."""
    bad = ~np.isfinite(q) | (np.abs(q) > div_q) | ~np.isfinite(qd) | (np.abs(qd) > div_qd)
    if np.any(bad):
        return int(np.argmax(bad))
    return None


class SimulatorBase(Simulator):
    """Command state and engine-independent behaviour of a :class:`Simulator` backend.

    A backend calls :meth:`_init_commands` in its constructor, implements the engine side
    (stepping, state, dynamics) and the hook :meth:`_passive_changed`, and reads the effective
    per-joint arrays ``_kp_e``, ``_kd_e``, ``_fv_e``, ``_fc_e`` (zero on passive joints; see
    :meth:`_refresh_effective`) when it builds its joint law. It must keep ``_q``, ``_qd`` (model
    order, end of the last step), ``_sat_step`` / ``_sat_tau_step`` (saturation of the last step)
    and ``_kin`` (a :class:`secact.model.Kinematics`) current.
    """

    # ---------------------------------------------------------------- construction helpers
    def _init_commands(self) -> None:
        """Default commands (hardware gains, zero targets/feedforward, nothing passive), the
        drive-train parameters the overrides switch on, and the bookkeeping around them."""
        model, ov = self.model, self.overrides
        n = model.dof
        self._n = n  # the setters' length check, without asking the model every call
        self._shape = (n,)
        self._kp = model.hw_kp.copy()
        self._kd = model.hw_kd.copy()
        self._qt = np.zeros(n)
        self._qdt = np.zeros(n)
        self._ff = np.zeros(n)
        self._gext = np.zeros(n)
        self._passive = np.zeros(n, dtype=bool)
        self._forces = {}  # backend's body key -> (force, point in its body frame, torque)
        self._sat = np.zeros(n, dtype=bool)
        self._sat_any = False  # whether _sat has a True (kept with it, saves a reduction)
        self._sat_step = None
        self._sat_step_any = False
        self._sat_tau_step = None
        self._diverged = None  # message of the divergence that stopped the simulator, if any
        self._t = 0.0
        self._dirty = True  # effective gains/friction need recomputing
        self._rotor = model.rotor_inertia.copy() if ov.rotor_inertia else np.zeros(n)
        self._fc = model.coulomb_friction.copy() if ov.friction else np.zeros(n)
        self._fv = model.viscous_friction.copy() if ov.friction else np.zeros(n)
        self._vs = float(ov.coulomb_velocity)
        # read every step: plain attributes, not a dataclass lookup through self.overrides
        self._saturate = bool(ov.saturate)
        self._tm_a, self._tm_b = np.empty(n), np.empty(n)  # scratch of tau_motor
        self._cl_a, self._cl_b, self._cl_c = np.empty(n), np.empty(n), np.empty(n)  # of _coulomb
        # "nothing saturates" as the kernel path records it: one array, never written
        self._no_sat = np.zeros(n, dtype=bool)
        self._no_sat.flags.writeable = False
        self._init_kernel()

    def _init_kernel(self) -> None:
        """The compiled joint law (:mod:`secact.simulator_c`) where it can be had: ``_c_lib``
        (``None``: numpy alone), the pointer slots of the arrays it reads (0-3: the commands
        ``_qt``, ``_qdt``, ``_ff``, ``_gext``; 4, 5: the state ``q``, ``qd``; 6-9: the
        backend's), the scratch of :attr:`tau_applied` and the pointers to the effective
        arrays (``_c_eff``, taken after each :meth:`_refresh_effective`)."""
        k = simulator_c.kernel()
        self._c_lib = None if k is None else k[1]
        if k is None:
            return
        ffi = k[0]
        n = self._n
        self._c_null = ffi.NULL
        self._c_ptr = simulator_c.Pointers(ffi, 10)
        self._c_buf = ffi.from_buffer
        self._c_dbl = ffi.typeof("double[]")
        self._c_eff = None
        # tau_applied: qd / v_s, its tanh and the result (copied out), each its own array
        self._c_u, self._c_th, self._c_tau = np.empty(n), np.empty(n), np.empty(n)
        self._c_th_p = ffi.from_buffer(self._c_dbl, self._c_th)
        self._c_tau_p = ffi.from_buffer(self._c_dbl, self._c_tau)
        self._c_cl_a_p = ffi.from_buffer(self._c_dbl, self._cl_a)  # the law's tanh

    def _initial_state(self, q0, qd0) -> tuple:
        """The constructor's ``q0``, ``qd0`` arguments as checked vectors (default zeros)."""
        n = self.model.dof
        q0 = np.zeros(n) if q0 is None else as_vector(q0, n, "q0")
        qd0 = np.zeros(n) if qd0 is None else as_vector(qd0, n, "qd0")
        return q0, qd0

    @staticmethod
    def _mimic_damping(M0, mimic, stiffness: float) -> dict:
        """``{tree index: kd}`` for the stiff PD that ties each mimic joint to its master:
        critically damped for the mimic's own inertia ``M0[k, k]`` (tree mass matrix at 0)."""
        return {k: 2.0 * math.sqrt(stiffness * max(M0[k, k], 1e-9)) for k, _, _, _ in mimic}

    def _refresh_effective(self) -> None:
        """Per-joint effective gains/friction (zero on passive joints); recomputed only when
        gains or the passive mask change, to keep the per-step Python cost small."""
        act = ~self._passive
        self._kp_e = np.where(act, self._kp, 0.0)
        self._kd_e = np.where(act, self._kd, 0.0)
        self._fv_e = np.where(act, self._fv, 0.0)
        self._fc_e = np.where(act, self._fc, 0.0)
        self._any_fc = bool(np.any(self._fc_e))
        # no friction at all (the techniques' simulated robots): tau_friction is zero, skip it
        self._any_friction = self._any_fc or bool(np.any(self._fv_e))
        self._neg_fc_e = -self._fc_e
        # fc / v_s of linearised_coulomb, as it evaluates it ((fc * (1 / v_s)) * ...); the
        # scalars as arrays: an array-array operation costs ~0.3 us, array-scalar ~0.7 us
        n = self._n
        self._inv_vs = np.full(n, 1.0 / self._vs)
        self._vs_arr = np.full(n, self._vs)
        self._ones = np.ones(n)
        self._fcv_e = self._fc_e * (1.0 / self._vs)
        # effort limit per joint, +inf on passive joints (they never saturate): one comparison
        self._lim_e = np.where(act, self.model.effort_limit, np.inf)
        if self._c_lib is not None:
            fb, dbl = self._c_buf, self._c_dbl
            self._c_eff = tuple(fb(dbl, a) for a in (self._kp_e, self._kd_e, self._lim_e,
                                                     self._fcv_e, self._fc_e, self._fv_e,
                                                     self._neg_fc_e))
        self._dirty = False

    def _rotor_active(self) -> np.ndarray:
        """Reflected rotor inertia per joint, zero on passive joints (model order)."""
        return np.where(self._passive, 0.0, self._rotor)

    # ---------------------------------------------------------------- per-step helpers
    def _step_dt(self, dt) -> float:
        """Start of ``step``: refuse to continue after a divergence and check ``dt`` (default:
        the nominal ``_dt``)."""
        if self._diverged:
            raise SimulationDiverged(self._diverged + " (call set_state or restore_state first)")
        dt = self._dt if dt is None else float(dt)
        if not dt > 0:
            raise ValueError(f"step: dt must be > 0, got {dt}")
        return dt

    def _decide_saturation(self, pred) -> bool:
        """Saturation decision for the coming step from the predicted actuator torque ``pred``:
        sets ``_sat`` (non-passive joints beyond their effort limit) and, if any, ``_sat_tau``
        (``pred`` clipped at the limit); returns whether any joint saturates. Decided explicitly
        at the start of the step; the backend then drives those joints at ``_sat_tau``."""
        if self._dirty:
            self._refresh_effective()
        # a new array every step (never written in place): _sat_step may keep a reference
        sat = self._sat = np.abs(pred) > self._lim_e
        if np.count_nonzero(sat):  # (~3x cheaper than sat.any() on a short array)
            lim = self.model.effort_limit
            self._sat_tau = np.clip(pred, -lim, lim)
            self._sat_any = True
            return True
        self._sat_any = False
        return False

    def _coulomb(self, F, D, qd, D_out=None):
        """:func:`linearised_coulomb` of ``(F, D)`` at ``qd`` with the effective friction
        (bit-identical to it: the same operations in the same order), in preallocated scratch:
        ``F`` is updated in place (it must be this step's own array), ``D'`` goes to ``D_out``
        (a new array if ``None``). Returns ``(F, D')``."""
        th = np.multiply(qd, self._inv_vs, out=self._cl_a)
        np.tanh(th, out=th)
        slope = np.multiply(th, th, out=self._cl_b)
        np.subtract(self._ones, slope, out=slope)
        slope *= self._fcv_e
        x = np.multiply(slope, qd, out=self._cl_c)
        F += x
        th *= self._fc_e
        F -= th
        return F, np.add(D, slope, out=D_out)

    def _external_force_point(self, link, point):
        """``(body, point in the body frame)`` for an external force on ``link`` at ``point``
        (link frame), or ``None`` for the fixed base, where a force moves nothing."""
        body, Rb, pb = self.model.resolve_link(link)
        if body == self.model.base_link:
            return None
        return body, Rb @ as_vector(point, 3, "point") + pb

    def _command_data(self) -> dict:
        """Copies of the commands for ``save_state`` (restored by :meth:`_restore_commands`)."""
        return dict(kp=self._kp.copy(), kd=self._kd.copy(), qt=self._qt.copy(), qdt=self._qdt.copy(),
                    ff=self._ff.copy(), gext=self._gext.copy(), passive=self._passive.copy(),
                    forces={b: tuple(np.copy(x) for x in v) for b, v in self._forces.items()})

    def _restore_commands(self, d: dict) -> None:
        """Gains, targets, feedforward and generalized force from :meth:`_command_data` (the
        passive mask and external forces need the backend and are restored by it)."""
        self._kp, self._kd, self._qt, self._qdt = d["kp"].copy(), d["kd"].copy(), d["qt"].copy(), d["qdt"].copy()
        self._ff, self._gext = d["ff"].copy(), d["gext"].copy()
        self._dirty = True  # the restored gains, not the last ones set, must act

    # ---------------------------------------------------------------- interface: commands
    @property
    def time(self) -> float:
        """Simulated time [s]."""
        return self._t

    def set_gains(self, kp, kd) -> None:
        """PD gains per joint (scalars broadcast). Passive joints ignore them."""
        self._kp = as_vector(kp, self._n, "kp")
        self._kd = as_vector(kd, self._n, "kd")
        self._dirty = True

    # The per-tick setters take a float vector of the right length with one call, copied into
    # the simulator's own array (the simulator must not alias caller buffers): the targets and
    # the feedforward stay the same arrays from step to step, so the compiled kernels' pointers
    # to them (simulator_c.Pointers) are taken once, not per step. Nothing keeps one of these
    # arrays as a record of an earlier step (MuJoCo's substep ramp copies its feedforward);
    # anything else goes through as_vector (a new array). The generalized force stays a new
    # array per call: the technique stage tells by identity whether another one was set.
    def set_targets(self, q, qd=None) -> None:
        """Position and velocity targets (qd defaults to zeros)."""
        shape = self._shape
        if type(q) is np.ndarray and q.shape == shape and q.dtype == _F64:
            np.copyto(self._qt, q)
        else:
            self._qt = as_vector(q, self._n, "q target")
        if type(qd) is np.ndarray and qd.shape == shape and qd.dtype == _F64:
            np.copyto(self._qdt, qd)
        else:
            self._qdt = np.zeros(self._n) if qd is None else as_vector(qd, self._n, "qd target")

    def set_feedforward(self, tau) -> None:
        """Feedforward actuator torque per joint."""
        if type(tau) is np.ndarray and tau.shape == self._shape and tau.dtype == _F64:
            np.copyto(self._ff, tau)
        else:
            self._ff = as_vector(tau, self._n, "feedforward")

    def set_passive(self, mask) -> None:
        """Passive joints: no PD, no rotor inertia, no friction (feedforward and generalized
        forces still act)."""
        m = np.asarray(mask, dtype=bool).reshape(-1)
        if m.shape != (self.dof,):
            raise ValueError(f"passive mask: expected {self.dof} values, got {m.shape}")
        if np.array_equal(m, self._passive):
            return
        self._passive = m.copy()
        self._dirty = True
        self._passive_changed()

    def _passive_changed(self) -> None:
        """Hook: the passive mask changed; the backend updates its rotor inertia."""

    def set_generalized_force(self, tau_ext) -> None:
        """Extra joint-space torque until changed."""
        if type(tau_ext) is np.ndarray and tau_ext.shape == self._shape and tau_ext.dtype == _F64:
            self._gext = tau_ext.copy()
        else:
            self._gext = as_vector(tau_ext, self._n, "generalized force")

    # ---------------------------------------------------------------- interface: state and outputs
    @property
    def q(self) -> np.ndarray:
        """Joint positions (copy)."""
        return self._q.copy()

    @property
    def qd(self) -> np.ndarray:
        """Joint velocities (copy)."""
        return self._qd.copy()

    @property
    def tau_motor(self) -> np.ndarray:
        """PD + feedforward (saturated if enabled) at the end-of-step state (copy)."""
        return self._tau_motor()

    def _tau_motor(self) -> np.ndarray:
        """:attr:`tau_motor`: ``ff + kp (q* - q) + kd (qd* - qd)`` in this order (bit-identical
        to the plain expression), the temporaries in scratch, the result a new array."""
        if self._dirty:
            self._refresh_effective()
        a = np.subtract(self._qt, self._q, out=self._tm_a)
        a *= self._kp_e
        b = np.subtract(self._qdt, self._qd, out=self._tm_b)
        b *= self._kd_e
        tm = np.add(self._ff, a)
        tm += b
        if self._sat_step_any and self._sat_step is not None:
            tm = np.where(self._sat_step, self._sat_tau_step, tm)
        return tm

    def _tau_friction(self) -> np.ndarray:
        """:attr:`tau_friction` (effective arrays current)."""
        qd = self._qd
        return self._neg_fc_e * np.tanh(qd / self._vs_arr) - self._fv_e * qd

    @property
    def tau_friction(self) -> np.ndarray:
        """Joint friction torque at the end-of-step velocity (copy; zero for passive joints)."""
        if self._dirty:
            self._refresh_effective()
        return self._tau_friction()

    @property
    def tau_applied(self) -> np.ndarray:
        """``tau_motor + tau_friction`` (copy)."""
        if self._dirty:
            self._refresh_effective()
        lib = self._c_lib
        if lib is not None and not (self._sat_step_any and self._sat_step is not None):
            # the compiled sum (one call for some fifteen numpy ones, six without friction),
            # friction's tanh numpy's
            ptr = self._c_ptr
            pqt, pqdt, pff, _ = ptr.get4(self._qt, self._qdt, self._ff, self._gext)
            qd = self._qd
            kp, kd, _, _, _, fv, nfc = self._c_eff
            if self._any_friction:
                np.tanh(np.divide(qd, self._vs_arr, out=self._c_u), out=self._c_th)
                th = self._c_th_p
            else:
                th = self._c_null   # tau_motor alone, as _tau_motor evaluates it
            lib.secact_tau_applied(self._n, pqt, pqdt, ptr.get(4, self._q), ptr.get(5, qd),
                                   kp, kd, pff, th, nfc, fv, self._c_tau_p)
            return self._c_tau.copy()
        tm = self._tau_motor()
        if not self._any_friction:
            return tm  # friction off or all passive: tau_friction is zero
        tm += self._tau_friction()  # tm is a new array: adding in place is the same sum
        return tm

    @property
    def saturated(self) -> np.ndarray:
        """Joints whose actuator torque was clipped at the effort limit in the last step."""
        return self._sat.copy()

    def set_state(self, q, qd=None) -> None:
        """Set q and qd; accelerations are recomputed from the commands in force; time is kept."""
        q = as_vector(q, self.dof, "q")
        qd = np.zeros(self.dof) if qd is None else as_vector(qd, self.dof, "qd")
        self._set_state(q, qd)

    def _set_state(self, q, qd) -> None:
        """Backend part of :meth:`set_state` (checked vectors in)."""
        raise NotImplementedError

    def _preset_state(self, q, qd) -> None:
        """:meth:`set_state` for a caller that calls :meth:`set_state` again with the same
        ``q``, ``qd`` once its commands are in, before the next step (the technique stage's
        first tick). Until then only :attr:`q`, :attr:`qd` and the kinematics must be the new
        state's: a backend whose ``set_state`` is costly (exudyn's solver initialisation) may
        set just those. Default: the full :meth:`set_state`."""
        self.set_state(q, qd)

    # ---------------------------------------------------------------- interface: kinematics
    def link_pose(self, link: str) -> tuple:
        """World (R, p) of a link at the current state (backend-neutral kinematics)."""
        return self._kin.link_pose(link, self._q)

    def link_jacobian(self, link: str, point=(0.0, 0.0, 0.0)) -> np.ndarray:
        """World-frame (6, dof) Jacobian of a point of a link (backend-neutral kinematics)."""
        return self._kin.jacobian(link, self._q, point)


__all__ = ["BodyInertial", "SimulatorBase", "TINY_INERTIA", "TINY_MASS", "as_vector", "body_inertials",
           "divergence_message", "diverged_index", "linearised_coulomb", "within_limits"]
