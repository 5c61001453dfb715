"""The secact :class:`~secact.simulator.Simulator` on MuJoCo.

How the interface maps to MuJoCo (README.md has the reasoning and the measurements):

* The :class:`~secact.model.RobotModel` becomes MJCF text in memory (``robot_to_mjcf``; never
  written to a file): one body per model body, body frame = model link frame, one ``hinge`` /
  ``slide`` joint at the body origin along the model axis, an explicit full inertial (mass and
  inertia overrides and payloads folded in exactly as the exudyn backend does), no geoms, no
  joint limits, contacts off.
* PD: one ``general`` actuator per joint with affine bias, i.e. a position actuator
  ``kp (ctrl - q) - kv qd`` with ``ctrl = q_target`` and ``kv = kd``; the ``kd qd_target`` part,
  the feedforward and the generalized force go to ``qfrc_applied``. ``implicitfast`` integrates
  the actuator's velocity term (and joint damping) implicitly, which is what keeps hardware gains
  stable at 1 kHz; the stiffness term stays explicit (see ``implicit_stiffness``).
* Viscous friction is joint ``damping`` (implicit). Smooth Coulomb friction ``-fc tanh(qd/v_s)``
  is linearised about the velocity at the start of the step like in the exudyn backend: its slope
  goes into ``damping`` (implicit), the rest into ``qfrc_applied``.
* Reflected rotor inertia is joint ``armature`` (zeroed for passive joints).
* External link forces: ``xfrc_applied`` (world force and torque at the body COM), the torque of
  the force about the COM recomputed every step from the current pose (``mj_step1`` / ``mj_step2``).
* Mimic joints: own MuJoCo joints tied to their master by a stiff PD, as in the exudyn backend
  (reaction on the master neglected); ``mass_matrix``/``inverse_dynamics`` reduce exactly.
* ``mass_matrix`` / ``inverse_dynamics``: a second model-only MuJoCo model (no armature, no
  damping) with ``mj_crb`` + ``mj_fullM`` and ``mj_inverse``.
* Divergence: MuJoCo's auto-reset is disabled (it would hide the blow-up by resetting the state)
  and its bad-state warnings are pre-counted so that it neither prints nor writes
  ``MUJOCO_LOG.TXT``; a warning count that grows, or a non-finite / absurd state, raises
  :class:`~secact.simulator.SimulationDiverged`.
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from typing import Optional

import numpy as np

from secact.model import Kinematics, RobotModel
from secact.simulator import SimOverrides, SimState, SimulationDiverged
from secact.simulator_base import (TINY_INERTIA as _TINY_INERTIA, TINY_MASS as _TINY_MASS, SimulatorBase,
                                   as_vector as _vec, body_inertials, divergence_message, diverged_index,
                                   linearised_coulomb, within_limits)

_mujoco = None

#: integrators accepted; RK4 is refused because its explicit PD is unstable at hardware gains and
#: because ``mj_step2`` (needed for external forces at the current pose) does not run it.
INTEGRATORS = ("implicitfast", "implicit", "Euler")


def _mj():
    """Import MuJoCo once (lazily: the framework and the other plugins never need it)."""
    global _mujoco
    if _mujoco is None:
        try:
            import mujoco
        except ImportError as e:  # pragma: no cover - exercised only without mujoco
            raise ImportError("the mujoco simulator backend needs MuJoCo: pip install 'secact[mujoco]'") from e
        _mujoco = mujoco
    return _mujoco


def _f(x) -> str:
    """Floats for MJCF: ``repr`` is the shortest text that parses back to the same double."""
    return " ".join(repr(float(v)) for v in np.asarray(x, dtype=float).reshape(-1))


def _quat(R) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix (Shepperd's method, numerically safe)."""
    R = np.asarray(R, dtype=float)
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr > 0:
        s = 2.0 * math.sqrt(1.0 + tr)
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = [(R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s]
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q = [(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q = [(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s]
    q = np.array(q)
    return q / np.linalg.norm(q)


# body_inertials (secact.simulator_base, re-exported here) folds the mass/inertia overrides and
# payloads into the bodies exactly as the exudyn backend does, so both simulate the same bodies.
# A massless leaf would make M singular, and MuJoCo refuses moving bodies without mass or
# inertia: the shared tiny body (TINY_MASS, TINY_INERTIA) keeps the physics intact.


def robot_to_mjcf(model: RobotModel, overrides: Optional[SimOverrides] = None, *, dt: float = 1e-3,
                  integrator: str = "implicitfast") -> str:
    """MJCF text of ``model`` under ``overrides``: bodies with explicit inertials, one joint and
    one (zero-gain) PD actuator per movable joint (mimic joints included), in depth-first order so
    that actuator ``i`` drives dof ``i``. Joint armature and damping are zero here; the simulator
    sets them (and the gains) at run time."""
    ov = overrides if overrides is not None else SimOverrides()
    if integrator not in INTEGRATORS:
        raise ValueError(f"mujoco backend: integrator {integrator!r} is not one of {INTEGRATORS}")
    inert = body_inertials(model, ov)
    g = _vec(ov.gravity, 3, "SimOverrides.gravity")
    root = ET.Element("mujoco", model=model.name or "robot")
    # No inertia from geoms (there are none), no automatic bounds or balancing: the inertials are
    # taken exactly as given.
    ET.SubElement(root, "compiler", angle="radian", inertiafromgeom="false", autolimits="true")
    opt = ET.SubElement(root, "option", timestep=repr(float(dt)), integrator=integrator, gravity=_f(g))
    # autoreset off: on a blow-up MuJoCo would otherwise silently reset the state to q = 0.
    ET.SubElement(opt, "flag", contact="disable", autoreset="disable")
    world = ET.SubElement(root, "worldbody")
    act = ET.SubElement(root, "actuator")
    kids = {}
    for j in model.tree_joints:
        kids.setdefault(j.parent, []).append(j)

    def add(parent_el, j):
        R, p = j.origin_matrix()
        b = ET.SubElement(parent_el, "body", name=j.child, pos=_f(p), quat=_f(_quat(R)))
        mass, com, I = inert[j.child]
        if mass <= 0.0 and not np.any(I):
            mass, I = _TINY_MASS, np.eye(3) * _TINY_INERTIA
        elif mass <= 0.0:
            mass = _TINY_MASS
        I = 0.5 * (I + I.T)
        ET.SubElement(b, "inertial", pos=_f(com), mass=repr(float(mass)),
                      fullinertia=_f([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]))
        ET.SubElement(b, "joint", name=j.name, type="slide" if j.is_prismatic else "hinge", pos="0 0 0",
                      axis=_f(j.axis), limited="false", damping="0", armature="0")
        ET.SubElement(act, "general", name=j.name, joint=j.name, gaintype="fixed", biastype="affine",
                      gainprm="0", biasprm="0 0 0", ctrllimited="false", forcelimited="false")
        for c in kids.get(j.child, []):
            add(b, c)

    for j in kids.get(model.base_link, []):
        add(world, j)
    return ET.tostring(root, encoding="unicode")


_BAD = ("mjWARN_BADQPOS", "mjWARN_BADQVEL", "mjWARN_BADQACC")

#: what ``_written`` records as the joint damping after the compiled law wrote it (no array
#: is it, so the numpy path's next call writes its own)
_KERNEL_DAMPING = object()


def _mj_step1(m, d):
    """``mujoco.mj_step1`` (bound on first use: the module imports without MuJoCo)."""
    global _mj_step1, _mj_step2
    mj = _mj()
    _mj_step1, _mj_step2 = mj.mj_step1, mj.mj_step2
    mj.mj_step1(m, d)


def _mj_step2(m, d):
    """``mujoco.mj_step2`` (bound on first use, see :func:`_mj_step1`)."""
    global _mj_step1, _mj_step2
    mj = _mj()
    _mj_step1, _mj_step2 = mj.mj_step1, mj.mj_step2
    mj.mj_step2(m, d)


class MujocoSimulator(SimulatorBase):
    """MuJoCo backend. Parameters beyond the interface:

    ``dt``: nominal step [s] (``step(dt)`` may use another). ``integrator``: ``implicitfast``
    (default), ``implicit`` or ``Euler``. ``substeps``: MuJoCo steps per ``step`` call (commands
    held, friction linearisation and external-force lever arms refreshed every substep).
    ``implicit_stiffness``: also integrate the PD stiffness implicitly (adds ``h kp`` to the
    actuator damping, which makes the PD step exactly backward Euler: unconditionally stable, but
    numerically damped). ``q0``, ``qd0``: initial state. ``divergence_q`` / ``divergence_qd``:
    |q| / |qd| above which the state counts as diverged. ``mimic_stiffness``: PD stiffness
    [Nm/rad] that ties mimic joints to their master (as in the exudyn backend).
    """

    def __init__(self, model: RobotModel, overrides: Optional[SimOverrides] = None, *, dt: float = 1e-3,
                 integrator: str = "implicitfast", substeps: int = 1, implicit_stiffness: bool = True,
                 q0=None, qd0=None, divergence_q: float = 1e4, divergence_qd: float = 1e4,
                 mimic_stiffness: float = 1e4):
        mj = _mj()
        self.model = model
        self.overrides = overrides if overrides is not None else SimOverrides()
        ov = self.overrides
        self._dt = float(dt)
        self._substeps = int(substeps)
        if self._substeps < 1:
            raise ValueError(f"mujoco backend: substeps must be >= 1, got {substeps}")
        self._implicit_k = bool(implicit_stiffness)
        self._div_q, self._div_qd = float(divergence_q), float(divergence_qd)
        self._div_q2, self._div_qd2 = self._div_q ** 2, self._div_qd ** 2
        self._kin = Kinematics(model)
        n = model.dof
        self.mjcf = robot_to_mjcf(model, ov, dt=self._dt / self._substeps, integrator=integrator)
        self._m = mj.MjModel.from_xml_string(self.mjcf)
        self._d = mj.MjData(self._m)
        # model-only twin (no armature, no damping, no PD) for M(q) and inverse dynamics
        self._mm = mj.MjModel.from_xml_string(self.mjcf)
        self._dm = mj.MjData(self._mm)
        m = self._m
        nv = m.nv
        self._nv = nv
        tree = model.tree_joints
        dof_of = {j.name: int(m.jnt_dofadr[m.joint(j.name).id]) for j in tree}
        # actuator i drives dof i (robot_to_mjcf emits both in the same depth-first order)
        assert all(int(m.actuator_trnid[m.actuator(j.name).id, 0]) == m.joint(j.name).id for j in tree)
        assert all(m.actuator(j.name).id == dof_of[j.name] for j in tree)
        self._ti = np.array([dof_of[nm] for nm in model.joint_names], dtype=int)
        # q_mj = G q + c (mimic joints filled in), in MuJoCo dof order
        self._G = np.zeros((nv, n))
        self._c = np.zeros(nv)
        self._G[self._ti, np.arange(n)] = 1.0
        self._mimic = []
        for j in model.mimic_joints:
            k, i = dof_of[j.name], model.joint_index(j.mimic[0])
            self._G[k, i], self._c[k] = j.mimic[1], j.mimic[2]
            self._mimic.append((k, i, float(j.mimic[1]), float(j.mimic[2])))
        self._identity = nv == n and bool(np.array_equal(self._ti, np.arange(n)))
        # the common case (no mimic joints, one MuJoCo step per step): step() writes the joint
        # law straight into MuJoCo's arrays, no law tuple, no index shuffling
        self._fast = self._identity and self._substeps == 1
        self._body = {j.child: m.body(j.child).id for j in tree}

        # views into the MuJoCo buffers, written in place every step
        self._bias_0 = m.actuator_biasprm[:, 0]
        self._bias_p = m.actuator_biasprm[:, 1]
        self._bias_d = m.actuator_biasprm[:, 2]
        self._damping = m.dof_damping
        self._armature = m.dof_armature
        d = self._d
        self._qfrc = d.qfrc_applied
        self._xfrc = d.xfrc_applied
        self._qpos, self._qvel, self._qacc = d.qpos, d.qvel, d.qacc
        # MuJoCo prints (and writes MUJOCO_LOG.TXT into the cwd) only the first time a warning
        # occurs in an MjData: counting each one once up front keeps it silent; growth = trouble.
        self._warn_ids = [int(getattr(mj.mjtWarning, w)) for w in _BAD]
        for w in self._warn_ids:
            d.warning[w].number = 1
        self._wnum = d.warning.number  # a view: reading it costs ~0.1 us
        self._warn0 = self._warn_count()

        # what the MuJoCo buffers hold now, by the arrays they were written from (P, KV, damping
        # and h): only those that change are written (see _apply); None = write everything
        self._written = None
        self._buf_a, self._buf_b = np.empty(n), np.empty(n)  # scratch of _law
        self._h_now = self._dt / self._substeps  # MuJoCo's timestep (m.opt is slow to read)
        self._dt_arr = np.full(n, self._dt)
        # commands (model order); _forces: body id -> (force, point in body frame, torque)
        self._init_commands()
        # the compiled fast path (_law_c): MuJoCo's arrays it writes, as (bias column 0 with
        # its row stride, qfrc_applied, joint damping); None: numpy alone
        self._c_law = self._c_within = None
        if (self._c_lib is not None and d.qpos.flags.c_contiguous
                and d.qvel.flags.c_contiguous and m.nq == nv):
            fb, dbl = self._c_buf, self._c_dbl
            # step's divergence test: qpos, qvel and half the squared limits (secact_within)
            self._c_within = self._c_lib.secact_within
            self._c_within_args = (fb(dbl, d.qpos), fb(dbl, d.qvel), 0.5 * self._div_q2,
                                   0.5 * self._div_qd2)
        bias = m.actuator_biasprm
        if (self._c_lib is not None and self._fast and bias.flags.c_contiguous
                and d.qfrc_applied.flags.c_contiguous and m.dof_damping.flags.c_contiguous):
            fb, dbl = self._c_buf, self._c_dbl
            self._c_out = (fb(dbl, bias), bias.strides[0] // bias.itemsize,
                           fb(dbl, d.qfrc_applied), fb(dbl, m.dof_damping))
            self._c_law = self._c_lib.secact_law_mujoco
        self._sat_tau = np.zeros(n)
        self._apply_armature()
        # mimic coupling: stiff PD to the master, critically damped for the mimic's own inertia
        # (tree mass matrix at q_tree = 0, like the exudyn backend)
        M0 = self._tree_mass(np.zeros(nv))
        self._mimic_kp = float(mimic_stiffness)
        self._mimic_kd = self._mimic_damping(M0, self._mimic, self._mimic_kp)
        q0, qd0 = self._initial_state(q0, qd0)
        self._set(q0, qd0)

    # ================================================================ plumbing
    def _warn_count(self) -> int:
        """The count of the bad-state warnings; also remembers every warning's count as bytes,
        which step() compares in one operation (any change sends it to the exact test)."""
        w = self._wnum
        self._wbytes = w.tobytes()
        a, b, c = self._warn_ids
        return int(w[a]) + int(w[b]) + int(w[c])

    def _apply_armature(self):
        arm = np.zeros(self._nv)
        arm[self._ti] = self._rotor_active()
        self._armature[:] = arm

    _passive_changed = _apply_armature  # rotor inertia is joint armature, zero when passive

    def _law(self) -> tuple:
        """The commanded joint law ``tau = F - P q - D qd + ff + tau_ext`` (model order) as
        ``(P, D, F, ff, tau_ext)`` with ``F = kp q* + kd qd*`` (zero on passive joints)."""
        if self._dirty:
            self._refresh_effective()
        kp, kd = self._kp_e, self._kd_e
        # kp q* + kd qd* without temporaries (bit-identical to the plain expression)
        a, b = self._buf_a, self._buf_b
        np.multiply(kp, self._qt, out=a)
        np.multiply(kd, self._qdt, out=b)
        # the feedforward copied: the law is kept as the previous one (the substep ramp), and
        # set_feedforward writes into the simulator's own array
        return kp, kd, np.add(a, b), self._ff.copy(), self._gext

    def _apply(self, law, q, qd, h):
        """Write actuator bias, damping and applied forces for the coming (sub)step of length
        ``h`` from a joint law and the state (model order in, MuJoCo order out).

        The actuator force is ``b0 + b1 q + b2 qd`` (affine bias, MuJoCo's position actuator with
        the set point folded into ``b0 = kp q* + kd qd*``), so a law ramped across substeps stays
        linear in the ramp parameter, like the exudyn backend's interpolation over its step.

        Stiffness, damping and joint damping are written only when they come from other arrays
        (or another ``h``) than last time: the law's arrays are never written in place, so their
        identity tells (the ones kept in ``_written`` cannot be freed and their ids reused)."""
        P, KV, Fpd, ff, gext = law
        F = ff + gext
        damp = self._fv_e
        if self.overrides.saturate:
            # Decided at the start of the step, as in the exudyn backend: a joint whose PD + ff
            # torque would exceed its effort limit is torque-driven at the limit for this step.
            pred = Fpd + ff - P * q - KV * qd
            if self._decide_saturation(pred):
                sat = self._sat
                F = np.where(sat, self._sat_tau + gext, F)
                Fpd = np.where(sat, 0.0, Fpd)
                P = np.where(sat, 0.0, P)
                KV = np.where(sat, 0.0, KV)
        if self._any_fc:
            # its (large) slope at rest is integrated implicitly as joint damping
            F, damp = linearised_coulomb(F, damp, self._fc_e, self._vs, qd)
        w = self._written
        same_pkv = w is not None and w[0] is P and w[1] is KV and w[3] == h
        same_damp = w is not None and w[2] is damp
        if self._identity:
            self._bias_0[:] = Fpd
            self._qfrc[:] = F
            if not same_pkv:
                self._bias_p[:] = -P
                # backward Euler on the PD: kp (q* - q1) - kd qd1 with q1 = q0 + h qd1
                self._bias_d[:] = -(KV + h * P) if self._implicit_k else -KV
            if not same_damp:
                self._damping[:] = damp
            self._written = (P, KV, damp, h)
            return
        self._written = None
        if self._implicit_k:
            KV = KV + h * P
        ti = self._ti
        b0, bp, bd = self._bias_0, self._bias_p, self._bias_d
        b0[ti] = Fpd
        bp[ti] = -P
        bd[ti] = -KV
        self._qfrc[ti] = F
        self._damping[ti] = damp
        for k, i, mult, off in self._mimic:
            kpm, kdm = self._mimic_kp, self._mimic_kd[k]
            b0[k] = kpm * (mult * q[i] + off) + kdm * mult * qd[i]
            bp[k] = -kpm
            bd[k] = -(kdm + h * kpm) if self._implicit_k else -kdm
            self._qfrc[k] = 0.0
            self._damping[k] = 0.0

    def _push_external(self):
        """World force and torque at each body COM, from the current (step-1) kinematics."""
        d = self._d
        xfrc = self._xfrc
        for b, (F, p, T) in self._forces.items():
            x = d.xpos[b] + d.xmat[b].reshape(3, 3) @ p
            xfrc[b, :3] = F
            xfrc[b, 3:] = T + np.cross(x - d.xipos[b], F)

    def _read_state(self):
        self._qdd_from = None  # a qdd set explicitly (set_state, restore_state) stands
        qp, qv = self._qpos, self._qvel
        if self._identity:
            self._q, self._qd = qp.copy(), qv.copy()
        else:
            self._q, self._qd = qp[self._ti], qv[self._ti]

    def _check(self, t):
        qp, qv = self._qpos, self._qvel
        w = self._wnum
        a, b, c = self._warn_ids
        warned = w[a] + w[b] + w[c] != self._warn0
        # NaN fails every comparison, so the cheap test also catches non-finite values.
        if not warned and within_limits(qp, qv, self._div_q2, self._div_qd2):
            self._wbytes = w.tobytes()  # another warning moved: harmless, the new counts stand
            return
        names = [self._m.joint(int(self._m.dof_jntid[k])).name for k in range(self._nv)]
        k = diverged_index(qp, qv, self._div_q, self._div_qd)
        if k is None:
            k = int(self._d.warning[self._warn_ids[2]].lastinfo) if warned else 0
            k = min(max(k, 0), self._nv - 1)
        why = " (MuJoCo flagged a non-finite or huge acceleration)" if warned else ""
        self._diverged = divergence_message(t, names[k], qp[k], qv[k], self._div_q, self._div_qd, why)
        raise SimulationDiverged(self._diverged)

    def _set(self, q, qd):
        """Put the MuJoCo state at (q, qd) with consistent accelerations for the commands in
        force (used by the constructor and ``set_state``)."""
        mj = _mj()
        self._qpos[:] = self._G @ q + self._c
        self._qvel[:] = self._G @ qd
        self._written = None
        law = self._law()
        self._apply(law, q, qd, self._dt / self._substeps)
        if self._forces:
            mj.mj_kinematics(self._m, self._d)
            mj.mj_comPos(self._m, self._d)
            self._push_external()
        mj.mj_forward(self._m, self._d)
        self._d.time = self._t
        self._law_prev = law
        self._diverged = None
        self._warn0 = self._warn_count()
        self._read_state()
        self._qdd = self._qacc[self._ti].copy()
        self._sat_step = self._sat if self.overrides.saturate else None  # new arrays each step
        self._sat_tau_step = self._sat_tau
        self._sat_step_any = self._sat_any

    # ================================================================ interface
    def set_external_force(self, link, force, point=(0.0, 0.0, 0.0), torque=(0.0, 0.0, 0.0)) -> None:
        """World-frame ``force`` at ``point`` (link frame) plus a world-frame ``torque``;
        replaces any previous external force on that link's body."""
        at = self._external_force_point(link, point)
        if at is None:
            return  # the base is fixed: a force on it moves nothing
        body, p = at  # MuJoCo body frame = model body frame
        b = self._body[body]
        self._forces[b] = (_vec(force, 3, "force"), p, _vec(torque, 3, "torque"))

    def clear_external_forces(self) -> None:
        """Remove every external link force."""
        self._forces = {}
        self._xfrc[:] = 0.0

    def step(self, dt: float = None) -> None:
        """Advance exactly one step of ``dt`` (default: the nominal dt) as ``substeps`` MuJoCo
        steps. Raises :class:`SimulationDiverged` on a blow-up (and on every call after it until
        ``set_state`` / ``restore_state``)."""
        if not self._fast or self._diverged:
            return self._step_general(dt)
        if dt is None:
            dt = self._dt
        elif type(dt) is not float or not dt > 0:
            dt = self._step_dt(dt)  # converts, or refuses with the message
        m, d = self._m, self._d
        if dt != self._h_now:
            m.opt.timestep = self._h_now = dt
        q, qd_prev = self._q, self._qd
        self._apply_fast(q, qd_prev, dt)
        _mj_step1(m, d)
        if self._forces:
            self._push_external()
        _mj_step2(m, d)
        # the state (copies: MuJoCo writes qpos/qvel in place) and the divergence check on them;
        # NaN fails every comparison, so the cheap test also catches non-finite values
        q1, qd1 = self._qpos.copy(), self._qvel.copy()
        t1 = self._t + dt
        # (the compiled sufficient test first: qpos, qvel hold q1, qd1)
        within = self._c_within
        if self._wnum.tobytes() != self._wbytes or not (
                (within is not None and within(self._nv, *self._c_within_args))
                or (q1.dot(q1) <= self._div_q2 and qd1.dot(qd1) <= self._div_qd2)):
            self._check(t1)  # raises, unless only a harmless warning's count moved
        self._q, self._qd = q1, qd1
        # d.time advanced by MuJoCo itself: t + h, the very sum below
        self._t = t1
        # the acceleration the step integrated, computed when asked for
        self._qdd_from = (qd_prev, dt)
        if self._saturate:  # references, not copies: _decide_saturation makes new arrays
            self._sat_step = self._sat
            self._sat_tau_step = self._sat_tau
            self._sat_step_any = self._sat_any

    def _apply_fast(self, q, qd, h):
        """:meth:`_apply` of :meth:`_law` for the identity mapping (no mimic joints), writing
        straight into MuJoCo's arrays; the same operations in the same order."""
        if self._dirty:
            self._refresh_effective()
        if self._c_law is not None and (self._saturate or self._any_fc) and self._law_c(q, qd, h):
            return
        P, KV, damp = self._kp_e, self._kd_e, self._fv_e
        a, b = self._buf_a, self._buf_b
        np.multiply(P, self._qt, out=a)
        np.multiply(KV, self._qdt, out=b)
        ff, gext = self._ff, self._gext
        if not self._saturate and not self._any_fc:
            np.add(a, b, out=self._bias_0)
            np.add(ff, gext, out=self._qfrc)
        else:
            # Fpd and F computed in MuJoCo's arrays (read by nothing but the coming step)
            Fpd = np.add(a, b, out=self._bias_0)
            F = np.add(ff, gext, out=self._qfrc)
            if self._saturate:
                pred = np.add(Fpd, ff)
                pred -= np.multiply(P, q, out=a)
                pred -= np.multiply(KV, qd, out=b)
                if self._decide_saturation(pred):
                    sat = self._sat
                    F = np.where(sat, self._sat_tau + gext, F)
                    np.copyto(Fpd, 0.0, where=sat)
                    P = np.where(sat, 0.0, P)
                    KV = np.where(sat, 0.0, KV)
            if self._any_fc:
                F, damp = self._coulomb(F, damp, qd)
            if F is not self._qfrc:
                self._qfrc[:] = F
        w = self._written
        if w is None or w[0] is not P or w[1] is not KV or w[3] != h:
            np.negative(P, out=self._bias_p)
            # backward Euler on the PD: kp (q* - q1) - kd qd1 with q1 = q0 + h qd1
            self._bias_d[:] = -(KV + h * P) if self._implicit_k else -KV
            if w is None or w[2] is not damp:
                self._damping[:] = damp
            self._written = (P, KV, damp, h)
        elif w[2] is not damp:
            self._damping[:] = damp
            self._written = (P, KV, damp, h)

    def _law_c(self, q, qd, h) -> bool:
        """:meth:`_apply_fast` with saturation or Coulomb friction in one compiled call
        (:mod:`secact.simulator_c`, bit-identical; Coulomb's tanh stays numpy's). Returns
        ``False``, having written nothing, when a joint saturates: the numpy path then decides
        (and records) the saturation."""
        ptr = self._c_ptr
        pqt, pqdt, pff, pg = ptr.get4(self._qt, self._qdt, self._ff, self._gext)
        kp, kd, lim, fcv, fc, fv, _ = self._c_eff
        null = self._c_null
        fric = self._any_fc
        if fric:
            np.tanh(np.multiply(qd, self._inv_vs, out=self._cl_a), out=self._cl_a)
        if self._c_law(self._n, kp, kd, pqt, pqdt, pff, pg, ptr.get(4, q), ptr.get(5, qd),
                       lim if self._saturate else null, self._c_cl_a_p if fric else null,
                       fcv, fc, fv, *self._c_out):
            return False
        if self._saturate:  # what _decide_saturation records when nothing saturates
            self._sat = self._no_sat
            self._sat_any = False
        # the stiffness and damping columns as the numpy path writes them; with friction the
        # kernel wrote the joint damping itself (the numpy path's next call rewrites it)
        P, KV = self._kp_e, self._kd_e
        damp = _KERNEL_DAMPING if fric else self._fv_e
        w = self._written
        if w is None or w[0] is not P or w[1] is not KV or w[3] != h:
            np.negative(P, out=self._bias_p)
            self._bias_d[:] = -(KV + h * P) if self._implicit_k else -KV
            if not fric and (w is None or w[2] is not damp):
                self._damping[:] = damp
            self._written = (P, KV, damp, h)
        elif w[2] is not damp:
            if not fric:
                self._damping[:] = damp
            self._written = (P, KV, damp, h)
        return True

    def _step_general(self, dt) -> None:
        """:meth:`step` with substeps or mimic joints (and the refusal after a divergence)."""
        dt = self._step_dt(dt)
        mj = _mj()
        m, d = self._m, self._d
        ns = self._substeps
        h = dt / ns
        if self._h_now != h:
            m.opt.timestep = self._h_now = h
        qd_prev = self._qd
        t0 = self._t
        law = self._law()
        prev = self._law_prev
        for s in range(ns):
            if ns > 1:
                # The exudyn backend satisfies the equations of motion with the previous
                # commands at the start of its step and with the new ones at its end: substeps
                # ramp the joint law likewise instead of applying the new one a step early.
                a = (s + 1) / ns
                lw = tuple(p + a * (c - p) for p, c in zip(prev, law))
            else:
                lw = law
            self._apply(lw, self._q, self._qd, h)
            # step1 computes the kinematics of the current state; the external forces' lever
            # arms are taken from it before step2 integrates.
            mj.mj_step1(m, d)
            if self._forces:
                self._push_external()
            mj.mj_step2(m, d)
            self._check(t0 + (s + 1) * h)
            self._read_state()
        self._law_prev = law
        self._t = t0 + dt
        d.time = self._t
        # the acceleration the step actually integrated (implicit terms included), computed
        # when asked for (the arrays are not written in place: _read_state makes new ones)
        self._qdd_from = (qd_prev, dt)
        # references, not copies: _decide_saturation makes new arrays every step
        self._sat_step = self._sat if self.overrides.saturate else None
        self._sat_tau_step = self._sat_tau
        self._sat_step_any = self._sat_any

    @property
    def engine_version(self) -> str:
        """The physics engine and its version (not interface: e.g. part of cache keys)."""
        return "mujoco " + str(_mj().__version__)

    @property
    def qdd(self) -> np.ndarray:
        """Joint accelerations of the last step: ``(qd_end - qd_start) / dt``, i.e. the
        acceleration the integrator applied (after ``set_state``: the forward-dynamics
        acceleration at that state) (copy)."""
        return self._last_qdd().copy()

    def _last_qdd(self) -> np.ndarray:
        if self._qdd_from is not None:
            qd_prev, dt = self._qdd_from
            if dt != self._dt_arr[0]:  # dt as an array: ~2x cheaper to divide by
                self._dt_arr = np.full(self._n, dt)
            self._qdd = np.subtract(self._qd, qd_prev)
            self._qdd /= self._dt_arr
            self._qdd_from = None
        return self._qdd

    def _set_state(self, q, qd) -> None:
        self._set(q, qd)

    def save_state(self) -> SimState:
        """Full state (time, MuJoCo state, last-step outputs, commands)."""
        d = self._d
        data = dict(backend="mujoco", qpos=d.qpos.copy(), qvel=d.qvel.copy(), qacc=d.qacc.copy(),
                    qacc_warmstart=d.qacc_warmstart.copy(), qdd=self._last_qdd().copy(), **self._command_data(),
                    sat=self._sat.copy(), sat_tau=self._sat_tau.copy(),
                    sat_step=None if self._sat_step is None else self._sat_step.copy(),
                    sat_tau_step=self._sat_tau_step.copy(),
                    law_prev=tuple(np.copy(x) for x in self._law_prev))
        return SimState(self._t, self._q.copy(), self._qd.copy(), data)

    def restore_state(self, state: SimState) -> None:
        """Restore a :meth:`save_state` result (commands included); the continuation is
        bit-identical (MuJoCo's step is a pure function of what is restored here)."""
        dd = state.data
        if not isinstance(dd, dict) or dd.get("backend") != "mujoco":
            raise ValueError("restore_state: not a state saved by the mujoco backend")
        self._restore_commands(dd)
        self._dirty = True
        self._written = None
        self.set_passive(dd["passive"])
        self.clear_external_forces()
        self._forces = {b: tuple(np.copy(x) for x in v) for b, v in dd["forces"].items()}
        d = self._d
        d.qpos[:] = dd["qpos"]
        d.qvel[:] = dd["qvel"]
        d.qacc[:] = dd["qacc"]
        d.qacc_warmstart[:] = dd["qacc_warmstart"]
        self._t = float(state.time)
        d.time = self._t
        self._qdd = dd["qdd"].copy()
        self._sat, self._sat_tau = dd["sat"].copy(), dd["sat_tau"].copy()
        self._sat_step = None if dd["sat_step"] is None else dd["sat_step"].copy()
        self._sat_tau_step = dd["sat_tau_step"].copy()
        self._sat_any = bool(self._sat.any())
        self._sat_step_any = self._sat_step is not None and bool(self._sat_step.any())
        self._law_prev = tuple(np.copy(x) for x in dd["law_prev"])
        self._diverged = None
        self._warn0 = self._warn_count()
        self._read_state()

    # ---------------------------------------------------------------- dynamics
    def _tree_mass(self, q_mj) -> np.ndarray:
        """Mass matrix of the model-only twin (no armature) at MuJoCo coordinates ``q_mj``."""
        mj = _mj()
        mm, dm = self._mm, self._dm
        dm.qpos[:] = q_mj
        mj.mj_kinematics(mm, dm)
        mj.mj_comPos(mm, dm)
        mj.mj_crb(mm, dm)
        M = np.zeros((self._nv, self._nv))
        mj.mj_fullM(mm, dm, M)
        return M

    def mass_matrix(self, q=None) -> np.ndarray:
        """M(q) of the simulated model, rotor inertia of non-passive joints included."""
        q = self._q if q is None else _vec(q, self.dof, "q")
        Mt = self._tree_mass(self._G @ q + self._c)
        M = Mt if self._identity else self._G.T @ Mt @ self._G
        M[np.diag_indices(self.dof)] += self._rotor_active()
        return 0.5 * (M + M.T)

    def inverse_dynamics(self, q, qd, qdd) -> np.ndarray:
        """tau = M(q) qdd + h(q, qd) of the simulated model (gravity and rotor inertia included;
        no PD, friction or external forces)."""
        mj = _mj()
        q = _vec(q, self.dof, "q")
        qd = _vec(qd, self.dof, "qd")
        qdd = _vec(qdd, self.dof, "qdd")
        dm = self._dm
        G = self._G
        if self._identity:
            # G is the identity and c zero: "x + 0.0" is exactly what "G @ x" gives (it only
            # turns -0.0 into 0.0), without the matrix products
            dm.qpos[:] = q + self._c
            dm.qvel[:] = qd + 0.0
            dm.qacc[:] = qdd + 0.0
        else:
            dm.qpos[:] = G @ q + self._c
            dm.qvel[:] = G @ qd
            dm.qacc[:] = G @ qdd
        mj.mj_inverse(self._mm, dm)
        tau = dm.qfrc_inverse.copy() if self._identity else G.T @ dm.qfrc_inverse
        return tau + self._rotor_active() * qdd


__all__ = ["INTEGRATORS", "MujocoSimulator", "body_inertials", "robot_to_mjcf"]
