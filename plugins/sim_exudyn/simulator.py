"""The secact :class:`~secact.simulator.Simulator` on exudyn's ``ObjectKinematicTree``.

How the interface maps to exudyn (see README.md for the reasoning and the timings):

* One ``NodeGenericODE2`` holds all tree coordinates (independent joints and mimic joints), one
  ``ObjectKinematicTree`` the bodies. Arbitrary joint axes are made exudyn's ``RevoluteZ`` /
  ``PrismaticZ`` by rotating each exudyn link frame (``R_a``: e_z -> axis); axis-aligned joints
  use X/Y/Z directly.
* PD control is folded into the tree's joint law ``F + P (0 - q) + D (0 - qd)`` with
  ``F = tau_ff + kp q* + kd qd* + tau_ext (+ friction terms)``, ``P = kp``, ``D = kd (+ viscous)``:
  the PD acts implicitly, so very high hardware gains are stable at 1 kHz.
* Reflected rotor inertia: an ``ObjectGenericODE2`` with a diagonal mass matrix on the node.
* External link forces: ``MarkerKinematicTreeRigid`` + ``LoadForceVector``/``LoadTorqueVector``
  (world frame), created the first time a link gets a force.
* Generalized-alpha, one step per ``SolveSteps`` call, with the Newton Jacobian supplied as
  ``cM M + diag(cK kp + cD kd)`` (gravity/Coriolis derivatives omitted; Newton still converges
  to the tolerance, so only the iteration count depends on it).
* ``mass_matrix`` / ``inverse_dynamics``: a second, model-only exudyn system (no PD).
"""
from __future__ import annotations

import sys
from typing import Optional

import numpy as np

from secact.model import Kinematics, RobotModel
from secact.simulator import SimOverrides, SimState, SimulationDiverged
from secact.simulator_base import (TINY_INERTIA, TINY_MASS, SimulatorBase, as_vector as _vec, body_inertials,
                                   divergence_message, diverged_index, linearised_coulomb, within_limits)

_exu = None
_F64 = np.dtype(float)


def _exudyn():
    """Import exudyn once, preferring the fast build (no range checks) and keeping it quiet."""
    global _exu
    if _exu is None:
        import io
        import contextlib
        if "exudyn" not in sys.modules:
            sys.exudynFast = True  # must be set before the first import
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):  # the fast build announces itself on stdout
            import exudyn
        _exu = exudyn
    return _exu


def _axis_frame(axis) -> tuple:
    """(exudyn joint type letter index 0/1/2, R_a) with R_a @ e_k = axis for the chosen k."""
    a = np.asarray(axis, dtype=float)
    for k in range(3):
        if abs(a[k] - 1.0) < 1e-12:
            return k, np.eye(3)
    # General axis: rotate e_z onto it (Rodrigues; a = -e_z handled by a half turn about x).
    ez = np.array([0.0, 0.0, 1.0])
    v = np.cross(ez, a)
    s, c = float(np.linalg.norm(v)), float(ez @ a)
    if s < 1e-12:
        return 2, np.diag([1.0, -1.0, -1.0])
    K = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    R = np.eye(3) + K + K @ K * ((1 - c) / (s * s))
    return 2, R


class ExudynSimulator(SimulatorBase):
    """exudyn backend. Parameters beyond the interface:

    ``dt``: nominal step [s] (``step(dt)`` may use another). ``spectral_radius``: of
    generalized-alpha (1 = no numerical damping). ``newton_tolerance``: relative Newton
    tolerance (1e-3 is fast and agrees with the default solver to ~2e-5 rad; use 1e-10 for
    accuracy tests). ``supplied_jacobian``: use the analytic Newton Jacobian (fast) rather than
    exudyn's numerical one. ``q0``, ``qd0``: initial state. ``divergence_q`` / ``divergence_qd``:
    |q| / |qd| above which the state counts as diverged. ``mimic_stiffness``: PD stiffness
    [Nm/rad] that ties mimic joints to their master (the reaction on the master is neglected).
    """

    def __init__(self, model: RobotModel, overrides: Optional[SimOverrides] = None, *, dt: float = 1e-3,
                 spectral_radius: float = 0.9, newton_tolerance: float = 1e-3, supplied_jacobian: bool = True,
                 q0=None, qd0=None, divergence_q: float = 1e4, divergence_qd: float = 1e4,
                 mimic_stiffness: float = 1e4):
        exu = _exudyn()
        self.model = model
        self.overrides = overrides if overrides is not None else SimOverrides()
        self._dt = float(dt)
        self._rho = float(spectral_radius)
        self._tol = float(newton_tolerance)
        self._supplied = bool(supplied_jacobian)
        self._div_q, self._div_qd = float(divergence_q), float(divergence_qd)
        self._div_q2, self._div_qd2 = self._div_q ** 2, self._div_qd ** 2
        self._half_q2, self._half_qd2 = 0.5 * self._div_q2, 0.5 * self._div_qd2  # secact_within
        self._kin = Kinematics(model)
        n = model.dof
        self._tree = model.tree_joints
        nt = len(self._tree)
        self._nt = nt
        self._G, self._c = model.mimic_map()
        self._ti = np.array([k for k, j in enumerate(self._tree) if not j.mimic], dtype=int)
        # map model order -> tree index
        pos = {j.name: k for k, j in enumerate(self._tree)}
        self._ti = np.array([pos[nm] for nm in model.joint_names], dtype=int)
        self._mimic = [(k, model.joint_index(j.mimic[0]), j.mimic[1], j.mimic[2])
                       for k, j in enumerate(self._tree) if j.mimic]
        # common case: tree order == model order and no mimic joints -> no index shuffling
        self._identity = nt == n and bool(np.array_equal(self._ti, np.arange(n)))

        # commands (model order); _forces: body -> (force, point in the exudyn link frame, torque)
        self._init_commands()
        self._loads = {}  # body -> (marker, force load, torque load)

        ov = self.overrides
        self._gravity = _vec(ov.gravity, 3, "SimOverrides.gravity")
        self._inertials = body_inertials(model, ov)

        # generalized-alpha coefficients (same formulas exudyn uses for a given spectral radius)
        rho = self._rho
        aM = (2 * rho - 1) / (rho + 1)
        aF = rho / (rho + 1)
        gamma = 0.5 + aF - aM
        self._beta = 0.25 * (gamma + 0.5) ** 2
        self._gamma = gamma
        self._cM = (1 - aM) / (1 - aF)

        self._build_model_system()
        # mimic coupling: stiff PD to master, damping critical for the mimic's own inertia
        M0 = self._tree_mass(np.zeros(nt))
        self._mimic_kd = self._mimic_damping(M0, self._mimic, mimic_stiffness)
        self._mimic_kp = float(mimic_stiffness)
        self._build_main_system()
        q0, qd0 = self._initial_state(q0, qd0)
        self._reinit(q0, qd0, None, None, 0.0)

    # ================================================================ construction
    def _tree_params(self):
        """exudyn tree arrays (joint types, parents, frames, inertials) for the overridden model."""
        exu = _exudyn()
        types_r = [exu.JointType.RevoluteX, exu.JointType.RevoluteY, exu.JointType.RevoluteZ]
        types_p = [exu.JointType.PrismaticX, exu.JointType.PrismaticY, exu.JointType.PrismaticZ]
        idx = {j.child: k for k, j in enumerate(self._tree)}
        Ra, jtypes, parents, Ts, offs, masses, coms, inertias = [], [], [], [], [], [], [], []
        for k, j in enumerate(self._tree):
            ax, R = _axis_frame(j.axis)
            Ra.append(R)
            jtypes.append((types_p if j.is_prismatic else types_r)[ax])
        self._Ra = Ra
        for k, j in enumerate(self._tree):
            pk = idx.get(j.parent, -1)
            parents.append(pk)
            Rp = Ra[pk] if pk >= 0 else np.eye(3)
            Ro, po = j.origin_matrix()
            Ts.append(Rp.T @ Ro @ Ra[k])
            offs.append(Rp.T @ po)
            b = self._inertials[j.child]
            mass, com, I = b.mass, b.com, b.inertia
            if mass <= 0.0 and not np.any(I):
                # A massless leaf would make M singular; a tiny body keeps the physics intact.
                mass, I = TINY_MASS, np.eye(3) * TINY_INERTIA
            masses.append(float(mass))
            coms.append(Ra[k].T @ com)
            inertias.append(Ra[k].T @ I @ Ra[k])
        return jtypes, parents, Ts, offs, masses, coms, inertias

    def _add_tree(self, mbs, node, params):
        exu = _exudyn()
        from exudyn.itemInterface import ObjectKinematicTree
        jtypes, parents, Ts, offs, masses, coms, inertias = params
        nt = self._nt
        z = [0.0] * nt
        return mbs.AddObject(ObjectKinematicTree(
            nodeNumber=node, jointTypes=jtypes, linkParents=parents,
            jointTransformations=exu.Matrix3DList(Ts), jointOffsets=exu.Vector3DList(offs),
            linkInertiasCOM=exu.Matrix3DList(inertias), linkCOMs=exu.Vector3DList(coms), linkMasses=masses,
            gravity=list(self._gravity), baseOffset=[0.0, 0.0, 0.0],
            jointForceVector=z, jointPositionOffsetVector=z, jointVelocityOffsetVector=z,
            jointPControlVector=z, jointDControlVector=z,
            visualization={"show": False, "showLinks": False, "showJoints": False, "color": [-1.0] * 4,
                           "graphicsDataList": []}))

    def _settings(self, tol):
        exu = _exudyn()
        ss = exu.SimulationSettings()
        # Never write anything into the working directory, never print.
        ss.solution.file.write = False
        ss.solution.sensors.active = False
        ss.solution.restart.write = False
        ss.solution.solverInformationFileName = ""
        ss.timeIntegration.verboseMode = 0
        ss.timeIntegration.verboseModeFile = 0
        ss.show.computationTime = False
        ss.show.statistics = False
        ss.timeIntegration.numberOfSteps = 1
        ss.timeIntegration.endTime = self._dt
        ss.timeIntegration.newton.relativeTolerance = tol
        ss.timeIntegration.generalizedAlpha.spectralRadius = self._rho
        ss.timeIntegration.generalizedAlpha.computeInitialAccelerations = True
        # the default dense solver overwrites the Jacobian with its inverse; EigenDense does not
        ss.linearSolver.solverType = exu.LinearSolverType.EigenDense
        return ss

    def _build_main_system(self):
        exu = _exudyn()
        from exudyn.itemInterface import NodeGenericODE2, ObjectGenericODE2
        nt = self._nt
        self._SC = exu.SystemContainer()
        mbs = self._SC.AddSystem()
        self._mbs = mbs
        self._node = mbs.AddNode(NodeGenericODE2(referenceCoordinates=[0.0] * nt, initialCoordinates=[0.0] * nt,
                                                 initialCoordinates_t=[0.0] * nt, numberOfODE2Coordinates=nt))
        self._obj = self._add_tree(mbs, self._node, self._params)
        self._rotor_obj = None
        if np.any(self._rotor > 0):
            self._rotor_obj = mbs.AddObject(ObjectGenericODE2(nodeNumbers=[self._node],
                                                              massMatrix=np.diag(self._rotor_tree())))
        mbs.Assemble()
        self._sd = mbs.systemData
        self._ss = self._settings(self._tol)
        self._solver = exu.MainSolverImplicitSecondOrder()
        self._P = np.zeros(nt)
        self._D = np.zeros(nt)
        self._F = np.zeros(nt)
        # what the system holds now: P and D are pushed only when another array is to act
        # (the joint-law arrays are never written in place once pushed, see _update_forces)
        self._pushed_P = self._pushed_D = None
        self._jac_key = None  # (h, P, D) the Newton Jacobian's diagonal term was computed for
        self._jac_diag = None
        self._jac_factors = None  # (h, beta h^2, gamma h as arrays) of the diagonal term
        self._jac_scalars = None  # (h, beta h^2, gamma h) for the compiled Jacobian
        # the mass matrix the compiled Jacobian takes: n x n float64, C order
        self._jac_layout = ((nt, nt), (8 * nt, 8))
        self._jac_buf = np.empty(nt)
        self._diag = np.arange(nt) * (nt + 1)  # flat indices of J's diagonal
        self._buf_a, self._buf_b = np.empty(self.model.dof), np.empty(self.model.dof)  # _update_forces scratch
        self._cache_solver()

    def _cache_solver(self):
        """The solver's iteration record, written every step (each attribute access of
        exudyn's binding costs ~0.3-0.9 us); taken again after every InitializeSolver."""
        self._it = self._solver.it

    def _build_model_system(self):
        """Model-only system (no PD, no rotor) for M(q) and inverse dynamics."""
        exu = _exudyn()
        from exudyn.itemInterface import NodeGenericODE2
        nt = self._nt
        self._params = self._tree_params()
        self._SCm = exu.SystemContainer()
        mbs = self._SCm.AddSystem()
        node = mbs.AddNode(NodeGenericODE2(referenceCoordinates=[0.0] * nt, initialCoordinates=[0.0] * nt,
                                           initialCoordinates_t=[0.0] * nt, numberOfODE2Coordinates=nt))
        self._add_tree(mbs, node, self._params)
        mbs.Assemble()
        self._mbs_m = mbs
        self._solver_m = exu.MainSolverImplicitSecondOrder()
        self._solver_m.InitializeSolver(mbs, self._settings(1e-8))

    def _rotor_tree(self) -> np.ndarray:
        r = np.zeros(self._nt)
        r[self._ti] = self._rotor_active()
        return r

    # ================================================================ solver plumbing
    def _jacobian_uf(self, solver, mbs, ss):
        # called once per Newton iteration: the diagonal term is computed once per step
        h = self._it.currentStepSize
        if self._c_lib is not None:
            J = solver.GetSystemMassMatrix()   # a new array every call
            if (type(J) is np.ndarray and J.dtype is _F64
                    and (J.shape, J.strides) == self._jac_layout):
                # the same products and sums in one compiled call (simulator_c)
                cs = self._jac_scalars
                if cs is None or cs[0] != h:
                    cs = self._jac_scalars = (h, self._beta * h * h, self._gamma * h)
                ptr = self._c_ptr
                self._c_lib.secact_newton_jacobian(self._nt, self._c_buf(self._c_dbl, J),
                                                   self._cM, cs[1], cs[2], ptr.get(7, self._P),
                                                   ptr.get(8, self._D))
                solver.SetSystemJacobian(J)
                return True
            return self._jacobian_np(solver, h, J)
        return self._jacobian_np(solver, h, solver.GetSystemMassMatrix())

    def _jacobian_np(self, solver, h, J):
        """:meth:`_jacobian_uf` in numpy, from the mass matrix ``J`` (written in place)."""
        P, D = self._P, self._D
        key = self._jac_key
        if key is None or key[0] != h or key[1] is not P or key[2] is not D:
            # (beta h^2) P + (gamma h) D, the two factors as arrays (an array-array operation
            # is ~2x cheaper than array-scalar; the same products): recomputed every step
            # while Coulomb friction makes D a new array each step
            cf = self._jac_factors
            if cf is None or cf[0] != h:
                n = len(P)
                cf = self._jac_factors = (h, np.full(n, self._beta * h * h), np.full(n, self._gamma * h))
            jd = np.multiply(cf[1], P)
            jd += np.multiply(cf[2], D, out=self._jac_buf)
            self._jac_diag = jd
            self._jac_key = (h, P, D)
        J *= self._cM
        if J.flags.c_contiguous:  # the diagonal as a strided view: no index array
            J.reshape(-1)[::self._nt + 1] += self._jac_diag
        else:
            J.flat[self._diag] += self._jac_diag  # the diagonal, whatever J's memory layout
        solver.SetSystemJacobian(J)
        return True

    def _reinit(self, q, qd, qdd, a_alg, t):
        """(Re)initialise the solver at a state. With ``a_alg`` (algorithmic accelerations) and
        ``qdd`` given, the continuation is bit-identical to never having stopped."""
        exu = _exudyn()
        sd = self._mbs.systemData
        qt = self._G @ q + self._c
        qdt = self._G @ qd
        self._update_forces(q, qd)
        self._push_forces(always=True)
        ss = self._ss
        sd.SetODE2Coordinates(qt, exu.ConfigurationType.Initial)
        sd.SetODE2Coordinates_t(qdt, exu.ConfigurationType.Initial)
        ss.timeIntegration.startTime = t
        ss.timeIntegration.endTime = t + self._dt
        if a_alg is not None:
            sd.SetODE2Coordinates_tt(a_alg, exu.ConfigurationType.Initial)
            ss.timeIntegration.generalizedAlpha.computeInitialAccelerations = False
        else:
            ss.timeIntegration.generalizedAlpha.computeInitialAccelerations = True
        self._solver.InitializeSolver(self._mbs, ss)
        self._cache_solver()
        if self._supplied:
            self._solver.SetUserFunctionComputeNewtonJacobian(self._mbs, self._jacobian_uf)
        self._solver.it.minStepSize = 1e-12
        if qdd is not None:
            sd.SetODE2Coordinates_tt(qdd, exu.ConfigurationType.Current)
        self._t = float(t)
        self._last_dt = self._dt
        self._diverged = None
        self._after_step()

    def _refresh_effective(self):
        """The shared effective gains/friction plus the joint law's base damping ``kd + fv``."""
        SimulatorBase._refresh_effective(self)
        self._D_base = self._kd_e + self._fv_e
        if self._c_lib is not None:
            self._c_D_base = self._c_buf(self._c_dbl, self._D_base)

    def _update_forces(self, q, qd):
        """Joint law arrays P, D, F (tree size) for the coming step, from commands and state.

        P and D are the effective arrays themselves unless saturation, Coulomb friction or
        mimic joints change them (then new arrays); none of them is ever written in place, so
        :meth:`_push_forces` can tell by identity whether the system already holds them."""
        if self._dirty:
            self._refresh_effective()
        if (self._c_lib is not None and self._identity and (self._saturate or self._any_fc)
                and self._law_c(q, qd)):
            return
        kp, kd = self._kp_e, self._kd_e
        ff = self._ff
        # ff + kp q* + kd qd*, evaluated in this order (results bit-identical to the plain
        # expression), without temporaries; F is handed to exudyn (which copies it) and read by
        # nothing else, so with the identity mapping it is one buffer written every step
        a, b = self._buf_a, self._buf_b
        np.multiply(kp, self._qt, out=a)
        np.multiply(kd, self._qdt, out=b)
        F_i = np.add(ff, a, out=self._F if self._identity else None)
        F_i += b
        P_i = kp
        D_i = self._D_base
        if self._saturate:
            # Saturation is decided at the start of the step (explicitly): a joint whose PD + ff
            # torque would exceed its effort limit is torque-driven at the limit for this step.
            # ff + kp (q* - q) + kd (qd* - qd), in this order, the temporaries in scratch
            pa = np.subtract(self._qt, q, out=self._tm_a)
            pa *= kp
            pb = np.subtract(self._qdt, qd, out=self._tm_b)
            pb *= kd
            pred = np.add(ff, pa)
            pred += pb
            if self._decide_saturation(pred):
                sat = self._sat
                F_i = np.where(sat, self._sat_tau, F_i)
                P_i = np.where(sat, 0.0, P_i)
                D_i = np.where(sat, self._fv_e, D_i)
        if self._any_fc:
            # its (large) slope at rest enters the implicit damping D, not an explicit force
            F_i, D_i = self._coulomb(F_i, D_i, qd)
        F_i += self._gext  # F_i is this step's own array (never the effective ones)
        if self._identity:
            self._P, self._D, self._F = P_i, D_i, F_i
            return
        P, D, F = self._P, self._D, self._F
        ti = self._ti
        P[ti], D[ti], F[ti] = P_i, D_i, F_i
        self._jac_key = None  # P and D were written in place: the Jacobian's cache is stale
        for k, i, mult, off in self._mimic:
            kpm, kdm = self._mimic_kp, self._mimic_kd[k]
            P[k], D[k] = kpm, kdm
            F[k] = kpm * (mult * q[i] + off) + kdm * mult * qd[i]

    def _law_c(self, q, qd) -> bool:
        """:meth:`_update_forces` (identity mapping) with saturation or Coulomb friction in one
        compiled call (:mod:`secact.simulator_c`, bit-identical; Coulomb's tanh stays numpy's):
        F into its buffer, D a new array when friction changes it (as the numpy path makes
        one). Returns ``False``, having written nothing, when a joint saturates: the numpy
        path then decides (and records) the saturation."""
        ptr = self._c_ptr
        pqt, pqdt, pff, pg = ptr.get4(self._qt, self._qdt, self._ff, self._gext)
        kp, kd, lim, fcv, fc, _, _ = self._c_eff
        null = self._c_null
        fric = self._any_fc
        if fric:
            np.tanh(np.multiply(qd, self._inv_vs, out=self._cl_a), out=self._cl_a)
            D = np.empty(self._n)
            pD = self._c_buf(self._c_dbl, D)
            ptr.put(8, D, pD)   # the Newton Jacobian's slot of D: it reads this very array
        else:
            D, pD = self._D_base, null
        if self._c_lib.secact_law_exudyn(
                self._n, kp, kd, pqt, pqdt, pff, pg, ptr.get(4, q), ptr.get(5, qd),
                lim if self._saturate else null, self._c_cl_a_p if fric else null, fcv, fc,
                self._c_D_base, ptr.get(6, self._F), pD):
            return False
        if self._saturate:  # what _decide_saturation records when nothing saturates
            self._sat = self._no_sat
            self._sat_any = False
        self._P, self._D = self._kp_e, D
        return True

    def _push_forces(self, always: bool = False):
        """Hand the joint law to the system: F every step, P and D only when other arrays act
        than the system holds (``always``: after a re-initialisation)."""
        mbs, o = self._mbs, self._obj
        mbs.SetObjectParameter(o, "jointForceVector", self._F)
        P, D = self._P, self._D
        if always or not self._identity or P is not self._pushed_P:
            mbs.SetObjectParameter(o, "jointPControlVector", P)
            self._pushed_P = P
        if always or not self._identity or D is not self._pushed_D:
            mbs.SetObjectParameter(o, "jointDControlVector", D)
            self._pushed_D = D

    def _after_step(self):
        sd = self._sd
        qt = sd.GetODE2Coordinates()  # new arrays every call
        qdt = sd.GetODE2Coordinates_t()
        # NaN fails every comparison, so the cheap test also catches non-finite values. The
        # compiled sufficient test first (its pointers are the state's, which the joint law
        # and tau_applied take again).
        lib = self._c_lib
        if not ((lib is not None and self._identity
                 and lib.secact_within(self._nt, self._c_ptr.get(4, qt), self._c_ptr.get(5, qdt),
                                       self._half_q2, self._half_qd2))
                or (qt.dot(qt) <= self._div_q2 and qdt.dot(qdt) <= self._div_qd2)):
            self._check(qt, qdt)
        if self._identity:
            self._q, self._qd = qt, qdt
        else:
            self._q, self._qd = qt[self._ti], qdt[self._ti]
        if self._saturate:  # references, not copies: _sat / _sat_tau are new arrays every step
            self._sat_step = self._sat
            self._sat_tau_step = getattr(self, "_sat_tau", None)
            self._sat_step_any = self._sat_any

    def _check(self, qt, qdt):
        k = diverged_index(qt, qdt, self._div_q, self._div_qd)
        if k is not None:
            self._diverged = divergence_message(self._t, self._tree[k].name, qt[k], qdt[k],
                                                self._div_q, self._div_qd)
            raise SimulationDiverged(self._diverged)

    # ================================================================ interface
    def _passive_changed(self):
        """The rotor inertia of a joint that became passive (or active) changes in the system."""
        if self._rotor_obj is not None:
            exu = _exudyn()
            self._mbs.SetObjectParameter(self._rotor_obj, "massMatrix", exu.MatrixContainer(np.diag(self._rotor_tree())))

    def set_external_force(self, link, force, point=(0.0, 0.0, 0.0), torque=(0.0, 0.0, 0.0)) -> None:
        """World-frame force at a point of a link (link frame) plus a world-frame torque."""
        at = self._external_force_point(link, point)
        if at is None:
            return  # the base is fixed: a force on it moves nothing
        body, p = at
        k = {j.child: k for k, j in enumerate(self._tree)}[body]
        pe = self._Ra[k].T @ p  # exudyn link frame
        F = _vec(force, 3, "force")
        T = _vec(torque, 3, "torque")
        if body not in self._loads:
            self._add_loads(body, k)
        mk, lf, lt = self._loads[body]
        mbs = self._mbs
        mbs.SetMarkerParameter(mk, "localPosition", pe)
        mbs.SetLoadParameter(lf, "loadVector", F)
        mbs.SetLoadParameter(lt, "loadVector", T)
        self._forces[body] = (F, pe, T)

    def _add_loads(self, body, k):
        from exudyn.itemInterface import LoadForceVector, LoadTorqueVector, MarkerKinematicTreeRigid
        st = self.save_state()
        mbs = self._mbs
        mk = mbs.AddMarker(MarkerKinematicTreeRigid(objectNumber=self._obj, linkNumber=k,
                                                    localPosition=[0.0, 0.0, 0.0]))
        lf = mbs.AddLoad(LoadForceVector(markerNumber=mk, loadVector=[0.0, 0.0, 0.0], bodyFixed=False))
        lt = mbs.AddLoad(LoadTorqueVector(markerNumber=mk, loadVector=[0.0, 0.0, 0.0], bodyFixed=False))
        mbs.Assemble()
        self._sd = mbs.systemData
        self._loads[body] = (mk, lf, lt)
        self.restore_state(st)

    def clear_external_forces(self) -> None:
        """Zero every external link force (the loads stay allocated, at zero)."""
        for body, (mk, lf, lt) in self._loads.items():
            self._mbs.SetLoadParameter(lf, "loadVector", [0.0, 0.0, 0.0])
            self._mbs.SetLoadParameter(lt, "loadVector", [0.0, 0.0, 0.0])
        self._forces = {}

    def step(self, dt: float = None) -> None:
        """Advance exactly one generalized-alpha step of ``dt`` (default: the nominal dt)."""
        if self._diverged or not (dt is None or (type(dt) is float and dt > 0)):
            dt = self._step_dt(dt)  # refuses with the message (or converts)
        elif dt is None:
            dt = self._dt
        self._update_forces(self._q, self._qd)
        # _push_forces, inline: F every step, P and D when other arrays are to act
        mbs, o = self._mbs, self._obj
        mbs.SetObjectParameter(o, "jointForceVector", self._F)
        P, D = self._P, self._D
        if not self._identity or P is not self._pushed_P:
            mbs.SetObjectParameter(o, "jointPControlVector", P)
            self._pushed_P = P
        if not self._identity or D is not self._pushed_D:
            mbs.SetObjectParameter(o, "jointDControlVector", D)
            self._pushed_D = D
        t1 = self._t + dt
        # SolveSteps steps by the solver's own record; the settings' end time is read only by
        # InitializeSolver (_reinit and restore_state set it), so it is not moved every step
        it = self._it
        it.endTime = t1
        if dt != self._last_dt:
            # exudyn steps by maxStepSize: setting it to dt makes one call exactly one step.
            it.maxStepSize = dt
            it.initialStepSize = dt
            self._last_dt = dt
        try:
            ok = self._solver.SolveSteps(self._mbs, self._ss)
        except Exception as e:  # exudyn raises on e.g. a singular Jacobian
            ok = False
            err = f"{type(e).__name__}: {e}"
        else:
            err = "Newton did not converge"
        self._t = t1
        if not ok:
            qt = self._mbs.systemData.GetODE2Coordinates()
            k = int(np.argmax(np.abs(np.nan_to_num(qt, nan=np.inf))))
            self._diverged = (f"simulation diverged at t = {t1:.6f} s ({err}); largest joint "
                              f"{self._tree[k].name!r} at q = {float(qt[k])!r}")
            raise SimulationDiverged(self._diverged)
        self._after_step()

    @property
    def engine_version(self) -> str:
        """The physics engine and its version (not interface: e.g. part of cache keys)."""
        return "exudyn " + str(_exudyn().__version__)

    @property
    def qdd(self) -> np.ndarray:
        """Joint accelerations at the end of the last step (copy)."""
        qdd = self._sd.GetODE2Coordinates_tt()  # a new array every call
        return qdd if self._identity else np.asarray(qdd)[self._ti]

    def _set_state(self, q, qd) -> None:
        self._reinit(q, qd, None, None, self._t)

    def _preset_state(self, q, qd) -> None:
        """The state alone (q, qd: what the kinematics, limit and loop torques read; the
        dynamics run on their own system): the solver's initialisation (~1 ms, with the
        initial accelerations) waits for the caller's full ``set_state`` that follows."""
        self._q = _vec(q, self.dof, "q")
        self._qd = _vec(qd, self.dof, "qd")

    def save_state(self) -> SimState:
        """Full state (time, q, qd, accelerations, integrator history, commands)."""
        sd = self._mbs.systemData
        data = dict(qdd=sd.GetODE2Coordinates_tt().copy(), a_alg=self._solver.GetAAlgorithmic().copy(),
                    **self._command_data(), q_tree=sd.GetODE2Coordinates().copy(), qd_tree=sd.GetODE2Coordinates_t().copy())
        return SimState(self._t, self._q.copy(), self._qd.copy(), data)

    def restore_state(self, state: SimState) -> None:
        """Restore a :meth:`save_state` result; the continuation is bit-identical."""
        d = state.data
        if not isinstance(d, dict) or "a_alg" not in d:
            raise ValueError("restore_state: not a state saved by the exudyn backend")
        self._restore_commands(d)
        self.set_passive(d["passive"])
        self.clear_external_forces()
        for body, (F, pe, T) in d["forces"].items():
            mk, lf, lt = self._loads[body]
            self._mbs.SetMarkerParameter(mk, "localPosition", pe)
            self._mbs.SetLoadParameter(lf, "loadVector", F)
            self._mbs.SetLoadParameter(lt, "loadVector", T)
            self._forces[body] = (F, pe, T)
        exu = _exudyn()
        sd = self._mbs.systemData
        q, qd = state.q, state.qd
        self._update_forces(q, qd)
        self._push_forces(always=True)
        sd.SetODE2Coordinates(d["q_tree"], exu.ConfigurationType.Initial)
        sd.SetODE2Coordinates_t(d["qd_tree"], exu.ConfigurationType.Initial)
        sd.SetODE2Coordinates_tt(d["a_alg"], exu.ConfigurationType.Initial)
        ss = self._ss
        ss.timeIntegration.startTime = state.time
        ss.timeIntegration.endTime = state.time + self._dt
        ss.timeIntegration.generalizedAlpha.computeInitialAccelerations = False
        self._solver.InitializeSolver(self._mbs, ss)
        self._cache_solver()
        if self._supplied:
            self._solver.SetUserFunctionComputeNewtonJacobian(self._mbs, self._jacobian_uf)
        self._solver.it.minStepSize = 1e-12
        sd.SetODE2Coordinates_tt(d["qdd"], exu.ConfigurationType.Current)
        self._t = float(state.time)
        self._last_dt = self._dt
        self._diverged = None
        self._after_step()

    # ---------------------------------------------------------------- dynamics
    def _tree_mass(self, qt) -> np.ndarray:
        exu = _exudyn()
        sd = self._mbs_m.systemData
        sd.SetODE2Coordinates(qt, exu.ConfigurationType.Current)
        self._solver_m.ComputeMassMatrix(self._mbs_m)
        return np.array(self._solver_m.GetSystemMassMatrix())

    def mass_matrix(self, q=None) -> np.ndarray:
        """M(q) of the simulated model, rotor inertia of non-passive joints included."""
        q = self._q if q is None else _vec(q, self.dof, "q")
        Mt = self._tree_mass(self._G @ q + self._c)
        M = self._G.T @ Mt @ self._G
        M[np.diag_indices(self.dof)] += self._rotor_active()
        return 0.5 * (M + M.T)

    def inverse_dynamics(self, q, qd, qdd) -> np.ndarray:
        """tau = M(q) qdd + h(q, qd) of the simulated model (no PD, friction, external forces)."""
        exu = _exudyn()
        q = _vec(q, self.dof, "q")
        qd = _vec(qd, self.dof, "qd")
        qdd = _vec(qdd, self.dof, "qdd")
        G = self._G
        sd = self._mbs_m.systemData
        cur = exu.ConfigurationType.Current
        s = self._solver_m
        if self._identity:
            # G is the identity and c zero: "x + 0.0" is exactly what "G @ x" gives (it only
            # turns -0.0 into 0.0), without the matrix products
            sd.SetODE2Coordinates(q + self._c, cur)
            sd.SetODE2Coordinates_t(qd + 0.0, cur)
            s.ComputeMassMatrix(self._mbs_m)
            Mt = s.GetSystemMassMatrix()
            s.ComputeODE2RHS(self._mbs_m)
            h = -np.asarray(s.GetSystemResidual())[: self._nt]
            tau = (Mt @ (qdd + 0.0) + h) + 0.0
        else:
            sd.SetODE2Coordinates(G @ q + self._c, cur)
            sd.SetODE2Coordinates_t(G @ qd, cur)
            s.ComputeMassMatrix(self._mbs_m)
            Mt = s.GetSystemMassMatrix()
            s.ComputeODE2RHS(self._mbs_m)
            h = -np.asarray(s.GetSystemResidual())[: self._nt]
            tau = G.T @ (Mt @ (G @ qdd) + h)
        return tau + self._rotor_active() * qdd


def create_simulator(model: RobotModel, overrides: Optional[SimOverrides] = None, **options) -> ExudynSimulator:
    """Factory registered as the ``exudyn`` backend; ``options`` go to :class:`ExudynSimulator`."""
    return ExudynSimulator(model, overrides, **options)
