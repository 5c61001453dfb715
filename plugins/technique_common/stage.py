"""The simulated-robot stage: the part every secondary-action technique shares.

A technique node receives the primary motion each tick, drives a simulation of the robot with
reduced actuation (which joints, which gains and which feedforward is what a technique decides in
:meth:`SimulatedRobotStage.control`), steps it one tick and sends the simulated positions and
velocities to the driver as a joint_command_t. The simulated robot may be scaled (mass, inertia,
gravity) to amplify the secondary motion, and an external generalized force (external_force_t,
e.g. an estimated push) is applied in the simulation.
"""
from __future__ import annotations

import math
from typing import Mapping

import numpy as np

from secact.namematch import select

from secact.msgs import external_force_t, joint_command_t, joint_state_t, motion_sample_t
from secact.msgtools import joint_command, joint_state
from secact.node import Node
from secact.records import PortSpec
from secact.simulator import Payload, SimOverrides, SimulationDiverged
from secact.simulator_base import SimulatorBase
from secact.stability import GainParams
from secact.plugins.sources.motion import MOTION_PARAMS, load_for_node

# The fields of the two messages a technique builds every tick (object.__new__: no __init__
# that would set each field twice); start() checks that the types still have exactly these.
_STATE_SLOTS = ("utime", "tick", "n", "names", "q", "qd", "tau")
_COMMAND_SLOTS = ("utime", "tick", "n", "names", "q", "qd", "tau_ff", "n_gains", "kp", "kd",
                  "session", "seq", "mac_len", "mac")
_new = object.__new__

_SCALE = {"oneOf": [{"type": "number", "exclusiveMinimum": 0},
                    {"type": "object", "x-links": "keys",
                     "additionalProperties": {"type": "number", "exclusiveMinimum": 0}}],
          "default": 1.0}

#: Params every technique accepts (merged into each technique's JSON schema).
COMMON_PARAMS = {
    "mass_scale": {**_SCALE, "description": "simulated link masses x factor (or {link pattern: "
                                            "factor}); amplifies secondary motion"},
    "inertia_scale": {**_SCALE, "description": "simulated link inertias x factor (or mapping)"},
    "gravity_scale": {"type": "number", "minimum": 0, "default": 1.0,
                      "description": "simulated gravity x factor"},
    "rotor_inertia": {"type": "boolean",
                      "description": "model reflected rotor inertia in the simulation"},
    "friction": {"type": "boolean", "default": False,
                 "description": "model joint friction in the simulation"},
    "external_scale": {"type": "number", "default": 1.0,
                       "description": "gain on the external generalized force input"},
    "virtual_objects": {
        "type": "array", "default": [],
        "description": "objects held in the simulation only (e.g. a light box simulated "
                       "heavy): each is split equally over its links as rigid payloads",
        "items": {"type": "object", "additionalProperties": False, "required": ["links", "mass"],
                  "properties": {
                      "name": {"type": "string"},
                      "links": {"type": "array", "items": {"type": "string"}, "minItems": 1,
                                "x-links": "items"},
                      "mass": {"type": "number", "minimum": 0, "description": "kg, total"},
                      "com": {"type": "array", "items": {"type": "number"}, "minItems": 3,
                              "maxItems": 3, "default": [0.0, 0.0, 0.0],
                              "description": "m, in each link's frame"},
                      "inertia": {"type": "array", "items": {"type": "number"}, "minItems": 3,
                                  "maxItems": 3, "default": [0.0, 0.0, 0.0],
                                  "description": "principal inertia of each share, kg m^2"},
                      "closed_loop": {
                          "type": "object", "additionalProperties": False,
                          "description": "an object held between exactly two links (a box "
                                         "between the hands) closes a kinematic loop: a stiff "
                                         "spring-damper holds the two grasp points (``com`` in "
                                         "each link) at their relative position of the first "
                                         "tick, expressed in ``frame``. Position only: the "
                                         "links may turn against the object (a limp clutch). "
                                         "Absent = the shares are independent payloads.",
                          "properties": {
                              "stiffness": {"type": "number", "exclusiveMinimum": 0,
                                            "default": 2.0e4, "description": "N/m"},
                              "damping": {"type": "number", "minimum": 0, "default": 100.0,
                                          "description": "N s/m"},
                              "frame": {"type": "string",
                                        "description": "link the relative position is held "
                                                       "in (default: the deepest common "
                                                       "ancestor body of the two links)"}}}}}},
    "limit_stiffness": {"type": "number", "minimum": 0, "default": 0.0,
                        "description": "N m/rad: one-sided spring at the robot's joint limits "
                                       "for passive joints (a passive wrist rests on its stop); "
                                       "0 = off"},
    "limit_damping": {"type": "number", "minimum": 0, "default": 0.0,
                      "description": "N m s/rad, acts while a passive joint is beyond a limit"},
    "limit_inset": {"oneOf": [{"type": "number", "minimum": 0},
                              {"type": "object", "x-joints": "keys",
                               "additionalProperties": {"type": "number", "minimum": 0}}],
                    "default": 0.0,
                    "description": "rad (a number or {joint pattern: value}): the simulated "
                                   "stops sit this far inside the joint limits, so that a "
                                   "passive joint resting on its stop commands the robot inside "
                                   "its limits (with the driver's margin)"},
    "command_gains": {"type": "boolean", "default": False,
                      "description": "also send the hardware gains in the command"},
    "motion": {"type": "string", "description": "the primary motion's file (the source's path, "
                                                "relative to the graph): whole trajectory for "
                                                "preparation and stability poses"},
    **{k: v for k, v in MOTION_PARAMS.items()},
}


#: At most this many ticks that did not run are stepped on the next one (100 ms at 1 kHz:
#: a longer stall would cost the next tick as long again, and the loop would not recover).
MAX_CATCH_UP = 100

class ControlOutputError(ValueError):
    """What a stage's :meth:`SimulatedRobotStage.control` returned cannot drive its
    simulation: not ``(q_target, qd_target, tau_ff)``, or not finite (named by joint)."""


def technique_ports(extra_inputs: Mapping[str, PortSpec] | None = None):
    """(inputs, outputs) port specs of a technique node; ``extra_inputs`` may not reuse the
    stage's own input names (``motion``, ``external``), which the stage reads itself."""
    inputs = {
        "motion": PortSpec(motion_sample_t, "primary motion (q, qd, qdd)"),
        "external": PortSpec(external_force_t, "external generalized force applied in the "
                             "simulation (e.g. an estimated push)", optional=True),
    }
    taken = sorted(set(extra_inputs or {}) & set(inputs))
    if taken:
        raise ValueError(f"extra input port(s) {', '.join(map(repr, taken))} would replace the "
                         f"stage's own input of that name (which it reads itself); name yours "
                         f"otherwise")
    inputs.update(extra_inputs or {})
    outputs = {
        "command": PortSpec(joint_command_t, "simulated trajectory, to the driver"),
        "sim_state": PortSpec(joint_state_t, "simulated joint state (q, qd, applied torque)"),
    }
    return inputs, outputs


def joint_values(names, spec, what: str) -> np.ndarray:
    """Per joint of ``names`` the value of a param that is a number (every joint) or a
    ``{joint pattern: number}`` map (0 for the joints no pattern names)."""
    out = np.zeros(len(names))
    if isinstance(spec, Mapping):
        for pat, v in spec.items():
            out[match_joints(names, [pat], what)] = float(v)
    else:
        out[:] = float(spec)
    return out


def match_joints(names, patterns, what: str) -> np.ndarray:
    """Boolean mask of ``names`` matching any fnmatch pattern; a pattern matching nothing is a
    ValueError naming ``what``."""
    mask = np.zeros(len(names), dtype=bool)
    for pat in patterns or ():
        hit = np.zeros(len(names), dtype=bool)
        hit[select(pat, names)] = True
        if not hit.any():
            from secact.errors import did_you_mean
            raise ValueError(f"{what}: '{pat}' matches no joint{did_you_mean(pat, names)}")
        mask |= hit
    return mask


def low_gains(model, fraction: float, kd_rule: str = "sqrt", kd_fraction: float | None = None,
              overrides: Mapping[str, float] | None = None):
    """(kp, kd): hardware gains scaled by ``fraction``; per-joint ``overrides`` {name or pattern:
    fraction} win (later entries over earlier). Kd is scaled by sqrt(fraction) (``"sqrt"``: keeps
    the hardware loop's damping ratio, since zeta ~ kd / sqrt(kp m)), by the same fraction
    (``"same"``: badly underdamped at 0.5 %), or by ``kd_fraction`` when given."""
    names = model.joint_names
    frac = np.full(model.dof, float(fraction))
    for pat, f in (overrides or {}).items():
        frac[match_joints(names, [pat], "gain override")] = float(f)
    kp = np.asarray(model.hw_kp, dtype=float) * frac
    if kd_fraction is not None:
        kdf = np.full(model.dof, float(kd_fraction))
    elif kd_rule == "sqrt":
        kdf = np.sqrt(frac)
    elif kd_rule == "same":
        kdf = frac
    else:
        raise ValueError(f"kd_rule must be 'sqrt' or 'same', got {kd_rule!r}")
    kd = np.asarray(model.hw_kd, dtype=float) * kdf
    return kp, kd


def gains_from_params(model, params: Mapping, default_fraction: float = 0.005):
    """(kp, kd) from a technique's gain params (:func:`gain_params`): fractions of the hardware
    gains (:func:`low_gains`), then absolute per-joint ``kp`` / ``kd`` values, which win (this is
    the form ``secact tune`` prints, so its output pastes in as it is)."""
    kp, kd = low_gains(model, params.get("gain_fraction", default_fraction),
                       params.get("kd_rule", "sqrt"), params.get("kd_fraction"),
                       params.get("gain_overrides"))
    names = model.joint_names
    for key, gains in (("kp", kp), ("kd", kd)):
        for pat, value in (params.get(key) or {}).items():
            gains[match_joints(names, [pat], key)] = float(value)
    return kp, kd


class SimulatedRobotStage(Node):
    """Base class of the technique nodes: one scaled simulated robot stepped per tick.

    The contract a subclass relies on (technique API 1.x, :data:`API_VERSION`):

    - Attributes set before :meth:`configure`: ``model`` (the graph's
      :class:`secact.model.RobotModel`), ``names`` (its joint names, the order of every array),
      ``n`` (its DOF), ``params`` (validated, schema defaults filled in).
    - :meth:`configure` (from ``__init__``, so also for ``secact check`` / ``tune``, which never
      start the node): set ``self.kp``, ``self.kd`` (per joint, N m/rad and N m s/rad; zeros by
      default) and ``self.passive`` (bool mask of joints with no actuator at all). Keep it cheap
      and free of simulators: the stability check reads these through :meth:`control_loops`.
    - :meth:`prepare` (from :meth:`start`, after ``self.sim`` exists): work before tick 0, e.g. a
      second simulator via ``self.ctx.make_simulator(self.nominal_overrides())``.
    - :meth:`initial_state` ``(q, qd) -> (q0, qd0)``: where the simulation starts, from the
      first primary sample (default: there).
    - :meth:`control` ``(k, q, qd, qdd, inputs) -> (q_target, qd_target, tau_ff)`` per tick:
      ``q, qd, qdd`` is the primary motion in model order (joints it lacks are 0; all zeros
      while the ``motion`` input is ``None``), ``inputs`` every input port (extra ports declared
      with ``technique_node_type(..., extra_inputs=...)`` included; ``None`` before their first
      message). ``self.sim`` (a :class:`secact.simulator.Simulator`) holds the simulated state
      at the start of the step. The simulator applies ``kp (q_target - q) + kd (qd_target - qd)
      + tau_ff`` on the actuated joints inside its integrator, plus the external force, the
      limit springs and the closed-loop objects the stage adds.
    - :attr:`ROTOR_INERTIA_DEFAULT` (the ``rotor_inertia`` param's default) and
      :attr:`LOOP_GRAVITY` (what the stability check assumes of gravity: ``"feedforward"`` when
      ``tau_ff`` carries gravity at the *planned* pose, ``"none"`` otherwise).
    - :meth:`summary` may extend ``super().summary()``.

    What the stage does per tick: external force (``external`` input x ``external_scale``) and
    the stage's own torques applied, ``control`` called, one simulator step of ``ctx.dt``, then
    ``command`` (joint_command_t: the simulated q, qd; the hardware gains too with
    ``command_gains``) and ``sim_state`` (joint_state_t: q, qd, applied torque) published.
    The ``motion`` param (the primary motion's file) gives :meth:`trajectory` and the poses the
    stability check samples (:meth:`loop_poses`). Override :meth:`tick` or :meth:`control_loops`
    only to extend them (call ``super()``); names starting with ``_`` are private.
    """

    NEEDS_SIMULATOR = True

    #: Default of the ``rotor_inertia`` param. Low-gain techniques leave it off: the reflected
    #: rotor inertia of a geared joint dwarfs its link inertia and would smother the motion.
    ROTOR_INERTIA_DEFAULT = False
    #: gravity_compensation kind reported in the LoopSpec.
    LOOP_GRAVITY = "none"
    #: Where the params put per-joint gains (read by ``secact tune`` / ``secact design``, which
    #: write their gains under these names): absolute ``kp`` / ``kd`` maps win over the
    #: ``gain_fraction`` / ``gain_overrides`` fractions (:func:`gains_from_params`).
    GAIN_PARAMS = GainParams(kp="kp", kd="kd")
    #: Whether :meth:`tick` may hand :meth:`control` read-only views of the prepared motion
    #: table (:meth:`motion_rows`) instead of new arrays: only for a technique whose
    #: ``control`` never writes into ``q``, ``qd``, ``qdd`` (a write then raises, it cannot
    #: change the table).
    _motion_views = False

    # ------------------------------------------------------------------ set-up
    def __init__(self, ctx, params):
        super().__init__(ctx, params)
        self.model = ctx.robot
        self.names = list(self.model.joint_names)
        self.n = self.model.dof
        self.passive = np.zeros(self.n, dtype=bool)
        self.kp = np.zeros(self.n)
        self.kd = np.zeros(self.n)
        self.configure()
        self._check_configured()

    def _check_configured(self) -> None:
        """What :meth:`configure` set: one finite, non-negative gain per joint and a bool
        mask (a gain list one short had surfaced as a traceback of the stability check; a
        negative gain makes a simulation that pushes away from its target)."""
        who = f"{type(self).__name__}.configure()"
        for attr in ("kp", "kd", "passive"):
            v = np.asarray(getattr(self, attr, None))
            if v.shape != (self.n,):
                raise ControlOutputError(f"{who} set self.{attr} of shape {v.shape}: one value "
                                         f"per joint of robot '{self.model.name}' ({self.n}, "
                                         f"in the model's order: self.names)")
        for attr in ("kp", "kd"):
            v = np.asarray(getattr(self, attr), dtype=float)
            bad = np.flatnonzero(~(np.isfinite(v) & (v >= 0)))
            if bad.size:
                j = int(bad[0])
                raise ControlOutputError(f"{who} set self.{attr}[{self.names[j]}] = "
                                         f"{float(v[j])!r}: gains must be finite and >= 0")

    def sim_overrides(self) -> SimOverrides:
        """The simulated robot's overrides from the params."""
        p = self.params
        g = float(p.get("gravity_scale", 1.0))
        ri = p.get("rotor_inertia")
        return SimOverrides(mass_scale=p.get("mass_scale", 1.0),
                            inertia_scale=p.get("inertia_scale", 1.0),
                            gravity=(0.0, 0.0, -9.81 * g),
                            rotor_inertia=self.ROTOR_INERTIA_DEFAULT if ri is None else bool(ri),
                            friction=bool(p.get("friction", False)),
                            payloads=self.virtual_payloads())

    def virtual_payloads(self) -> list:
        """The ``virtual_objects`` as :class:`secact.simulator.Payload` shares on their links
        (simulated robot only: the nominal robot the feedforward uses does not carry them)."""
        out = []
        for i, obj in enumerate(self.params.get("virtual_objects") or ()):
            links = list(obj["links"])
            share = float(obj["mass"]) / len(links)
            inertia = np.diag(np.asarray(obj.get("inertia", (0, 0, 0)), dtype=float) / len(links))
            for link in links:
                out.append(Payload(link=link, mass=share, com=tuple(obj.get("com", (0, 0, 0))),
                                   inertia=inertia, name=obj.get("name", f"object{i}")))
        return out

    def limit_torque(self) -> np.ndarray:
        """One-sided spring-damper at the joint limits of the passive joints (``limit_stiffness``,
        ``limit_damping``), from the simulated state at the start of the step."""
        k = float(self.params.get("limit_stiffness", 0.0))
        if not k:
            return np.zeros(self.n)
        c = float(self.params.get("limit_damping", 0.0))
        q, qd = self.sim.q, self.sim.qd
        inset = getattr(self, "_limit_inset", None)
        if inset is None:
            inset = self._limit_inset = joint_values(
                self.names, self.params.get("limit_inset", 0.0), "limit_inset")
        lo = np.asarray(self.model.lower, float) + inset
        hi = np.asarray(self.model.upper, float) - inset
        below, above = self.passive & (q < lo), self.passive & (q > hi)
        tau = np.where(below, k * (lo - q) - c * np.minimum(qd, 0.0), 0.0)
        tau = np.where(above, k * (hi - q) - c * np.maximum(qd, 0.0), tau)
        if np.any(below | above):
            self.ctx.counters["limit_ticks"] += 1
        return tau

    def closed_loops(self) -> list:
        """``(link_a, link_b, point, frame, k, c)`` per ``virtual_objects`` entry with
        ``closed_loop`` (two links each); the held relative positions are set at the first tick."""
        out = []
        for obj in self.params.get("virtual_objects") or ():
            cl = obj.get("closed_loop")
            if cl is None:
                continue
            links = list(obj["links"])
            if len(links) != 2:
                raise ValueError(f"virtual object {obj.get('name', '')!r}: closed_loop needs "
                                 f"exactly two links, got {links}")
            frame = cl.get("frame") or self._common_ancestor(*links)
            out.append((links[0], links[1], tuple(obj.get("com", (0, 0, 0))), frame,
                        float(cl.get("stiffness", 2.0e4)), float(cl.get("damping", 100.0))))
        return out

    def _common_ancestor(self, a: str, b: str) -> str:
        """Deepest body that is an ancestor of (or is) the bodies of links ``a`` and ``b``."""
        parent = {j.child: j.parent for j in self.model.joints}

        def chain(link):
            body, out = self.model.resolve_link(link)[0], []
            while body is not None:
                out.append(body)
                body = parent.get(body)
            return out
        cb = set(chain(b))
        return next(x for x in chain(a) if x in cb)

    def loop_torque(self) -> np.ndarray:
        """Generalized force of the ``closed_loop`` objects from the simulated state at the start
        of the step: f = -k (R_F^T d - d0) - c (relative velocity seen in F), +f on the first
        link's grasp point, -f on the second's, and the couple -d x f on the frame link so that
        the loop force is internal (no net moment). d = p_a - p_b (world); d0 is d at the
        first tick, in the frame F."""
        loops = getattr(self, "_loops", None)
        if loops is None:
            loops = self._loops = [list(x) + [None] for x in self.closed_loops()]
        tau = np.zeros(self.n)
        if not loops:
            return tau
        qd = self.sim.qd
        for lp in loops:
            a, b, pt, frame, k, c, d0 = lp
            Ra, pa = self.sim.link_pose(a)
            Rb, pb = self.sim.link_pose(b)
            RF, _ = self.sim.link_pose(frame)
            d = (Ra @ np.asarray(pt) + pa) - (Rb @ np.asarray(pt) + pb)
            if d0 is None:
                lp[6] = d0 = RF.T @ d
            Ja, Jb = self.sim.link_jacobian(a, pt), self.sim.link_jacobian(b, pt)
            JF = self.sim.link_jacobian(frame)
            w = JF[3:] @ qd
            v_rel = (Ja[:3] - Jb[:3]) @ qd - np.cross(w, d)
            f = -k * (RF @ (RF.T @ d - d0)) - c * v_rel
            tau += Ja[:3].T @ f - Jb[:3].T @ f + JF[3:].T @ (-np.cross(d, f))
        self.ctx.counters["loop_ticks"] += 1
        return tau

    def nominal_overrides(self) -> SimOverrides:
        """The nominal robot (no scaling) with the same rotor-inertia/friction switches: what the
        feedforward of F&F and eigen is computed on."""
        o = self.sim_overrides()
        return SimOverrides(rotor_inertia=o.rotor_inertia, friction=False)  # no virtual objects

    def configure(self) -> None:
        """Set ``self.kp``, ``self.kd`` and ``self.passive`` (called from ``__init__``)."""

    def prepare(self) -> None:
        """Work before tick 0 (e.g. eigen's projection); called from :meth:`start`."""

    def start(self):
        self.overrides = self.sim_overrides()
        self.sim = self.ctx.make_simulator(self.overrides)
        self.sim.set_passive(self.passive)
        self.sim.set_gains(self.kp, self.kd)
        self.tau_ext = np.zeros(self.n)
        self._loops = None          # closed-loop objects: held positions taken at the first tick
        self.started = False
        self._k_last = None         # the last tick run (a later one steps the ticks between)
        self.motion_row = None
        self._motion_rows = None
        self.prepare()
        if self._motion_rows is None and self.params.get("motion"):
            self._motion_rows = self.motion_rows(trajectory_samples(self.trajectory()))
        # Per-tick work decided once. The generalized force is the external input alone unless
        # joint-limit springs or closed loops (or a subclass's own limit/loop torque) add to it:
        # then it is set every tick, else only when the external input changes it or something
        # else set another (the simulator's own array is then another object: backends built
        # on secact.simulator_base; any other backend gets it every tick).
        stage = SimulatedRobotStage
        cls = type(self)
        self._gext_static = (hasattr(self.sim, "_gext")
                             and cls.limit_torque is stage.limit_torque
                             and cls.loop_torque is stage.loop_torque
                             and not float(self.params.get("limit_stiffness", 0.0))
                             and not any(obj.get("closed_loop") is not None
                                         for obj in self.params.get("virtual_objects") or ()))
        self._gext_set = False
        self._gext_held = None
        self._sim_base = isinstance(self.sim, SimulatorBase)
        self._ext_scale = self.params.get("external_scale", 1.0)
        self._command_gains = bool(self.params.get("command_gains"))
        self._names_list = list(self.names)
        # the sim_state output costs a torque evaluation and a message every tick: skipped when
        # the runner says that nothing reads or records it
        self._send_sim_state = self.ctx.output_wanted("sim_state")
        for cls_, slots in ((joint_command_t, _COMMAND_SLOTS), (joint_state_t, _STATE_SLOTS)):
            if tuple(getattr(cls_, "__slots__", ())) != slots:
                raise RuntimeError(f"{cls_.__name__} has the fields {list(cls_.__slots__)}; "
                                   f"the technique stage builds {list(slots)}")

    def motion_rows(self, samples) -> tuple:
        """The per-tick table :meth:`motion_arrays` recognises, from ``(Q, QD, QDD)`` (model
        order, one row per tick, the last row standing for every later tick): the rows as
        tuples of floats (compared with a message's lists without numpy) and the (3, n) blocks
        of the same numbers. A technique that prepares a trajectory of its own may set
        ``self._motion_rows`` to this in :meth:`prepare`."""
        Q, QD, QDD = (np.ascontiguousarray(x, dtype=float) for x in samples)
        keys = [(tuple(q), tuple(qd), tuple(qdd))
                for q, qd, qdd in zip(Q.tolist(), QD.tolist(), QDD.tolist())]
        blocks = np.stack([Q, QD, QDD], axis=1)  # (ticks, 3, n)
        blocks.flags.writeable = False
        return keys, blocks

    # ------------------------------------------------------------------ per tick
    def motion_arrays(self, msg, k=None):
        """(q, qd, qdd) of a motion sample in model order; joints it lacks are 0 (new arrays).

        With tick ``k``: a sample that is exactly the known trajectory's sample of tick ``k``
        (:meth:`motion_rows`, e.g. the source playing the ``motion`` file) is taken from the
        prepared table, and ``self.motion_row`` says which row (``None`` for any other
        sample): the same numbers, without converting the message."""
        self.motion_row = None
        if msg is None:
            a = np.zeros((3, self.n))
            return a[0], a[1], a[2]
        # The name mapping is worked out once per joint list (a source sends the same list
        # every tick); the values then move in one or two numpy calls, not per joint.
        names = msg.names
        cache = getattr(self, "_motion_map", None)
        if cache is None or cache[0] != names:
            idx = {nm: i for i, nm in enumerate(self.names)}
            src = [j for j, nm in enumerate(names) if nm in idx]
            dst = [idx[names[j]] for j in src]
            ident = dst == list(range(self.n)) and len(names) == self.n
            cache = self._motion_map = (names[:], np.array(src, dtype=int), np.array(dst, dtype=int),
                                        len(names) - len(src), ident)
        _, src, dst, unknown, ident = cache
        if unknown:
            self.ctx.counters["unknown_joint"] += unknown
        rows = self._motion_rows if ident and k is not None else None
        if rows is not None:
            keys, blocks = rows
            i = k if k < len(keys) else len(keys) - 1
            kq, kqd, kqdd = keys[i]
            if tuple(msg.q) == kq and tuple(msg.qd) == kqd and tuple(msg.qdd) == kqdd:
                self.motion_row = i
                # the caller may write into what it gets (a technique that never does takes
                # read-only views of the table: _motion_views)
                vals = blocks[i] if self._motion_views else blocks[i].copy()
                return vals[0], vals[1], vals[2]
        vals = np.array((msg.q, msg.qd, msg.qdd), dtype=float)
        if ident:
            return vals[0], vals[1], vals[2]
        a = np.zeros((3, self.n))
        a[:, dst] = vals[:, src]
        return a[0], a[1], a[2]

    def initial_state(self, q, qd):
        """State the simulation starts from at the first sample (default: the primary pose)."""
        return q, qd

    def control(self, k, q, qd, qdd, inputs):
        """Return (q_target, qd_target, tau_ff) for tick ``k``."""
        raise NotImplementedError

    def tick(self, k, inputs):
        q, qd, qdd = self.motion_arrays(inputs.get("motion"), k)
        sim = self.sim
        first = not self.started
        # The ticks since the last one run: 1, but more in realtime after an overrun (the loop
        # skips the ticks it missed) or when a robot's clock skips: the simulation steps them
        # first, the last commands held, or it would fall behind the graph clock and send the
        # primary motion slowed down, at velocities it never had.
        last, self._k_last = self._k_last, k
        if last is not None and k - last > 1:
            self._catch_up(k, k - last - 1)
        if first:
            q0, qd0 = self.initial_state(q, qd)
            # (set again below once the commands are in: a backend may defer its costly part)
            if self._sim_base:
                sim._preset_state(q0, qd0)
            else:
                sim.set_state(q0, qd0)
            self.started = True
        ext = inputs.get("external")
        if ext is not None:
            self.tau_ext = np.zeros(self.n)
            idx = {nm: i for i, nm in enumerate(self.names)}
            for j, nm in enumerate(ext.names):
                if nm in idx:
                    self.tau_ext[idx[nm]] = ext.tau_ext[j] * self._ext_scale
            self.ctx.counters["external_samples"] += 1
            self._gext_set = False
        if not self._gext_static:
            sim.set_generalized_force(self.tau_ext + self.limit_torque() + self.loop_torque())
        elif not self._gext_set or sim._gext is not self._gext_held:
            # (tau_ext + 0 + 0, as the sum above with no limit or loop torque gives it)
            sim.set_generalized_force(self.tau_ext + 0.0)
            self._gext_set = True
            self._gext_held = sim._gext
        out = self.control(k, q, qd, qdd, inputs)
        try:
            qt, qdt, tau_ff = out
        except (TypeError, ValueError):
            what = type(out).__name__
            if out is not None and hasattr(out, "__len__"):
                what += f" of length {len(out)}"
            raise ControlOutputError(
                f"{type(self).__name__}.control() returned {what}; it must return (q_target, "
                f"qd_target, tau_ff), each one value per joint ({self.n})") from None
        try:
            sim.set_targets(qt, qdt)
            sim.set_feedforward(tau_ff)
        except (ValueError, TypeError) as exc:   # a wrong length or a non-number
            raise ControlOutputError(
                f"{type(self).__name__}.control() at tick {k}: {exc} (it must return "
                f"(q_target, qd_target, tau_ff), each one value per joint ({self.n}))") from None
        if first:
            self._check_control_dtypes(k, (("q_target", qt), ("qd_target", qdt),
                                           ("tau_ff", tau_ff)))
            # Set the start state again now that the commands are in: a backend that derives
            # its initial accelerations at set_state (exudyn's generalized-alpha) would
            # otherwise take them from zero commands and whip light joints on the first step.
            sim.set_state(q0, qd0)
        try:
            sim.step(self.ctx.dt)
        except SimulationDiverged as exc:
            # a non-finite command makes any backend diverge, and its message then names the
            # joint it happened to blow up first: name the command instead
            self._refuse_nonfinite(k, (("q_target", qt), ("qd_target", qdt), ("tau_ff", tau_ff),
                                       ("external torque", self.tau_ext)), exc)
            raise
        # (a secact.simulator_base backend's own arrays are never written in place: no copies)
        sq, sqd = (sim._q, sim._qd) if self._sim_base else (sim.q, sim.qd)
        n = self.n
        # the messages built directly, every field set once (what msgtools.joint_command /
        # joint_state build; start() checked that the types have exactly these fields)
        cmd = _new(joint_command_t)
        cmd.utime = cmd.tick = 0
        cmd.n = n
        cmd.names = self._names_list[:]
        cmd.q = sq.tolist()
        cmd.qd = sqd.tolist()
        cmd.tau_ff = [0.0] * n
        if self._command_gains:
            cmd.n_gains = n
            cmd.kp, cmd.kd = self.model.hw_kp.tolist(), self.model.hw_kd.tolist()
        else:
            cmd.n_gains, cmd.kp, cmd.kd = 0, [], []
        cmd.session = cmd.seq = cmd.mac_len = 0
        cmd.mac = b""
        if not self._send_sim_state:
            return {"command": cmd}
        st = _new(joint_state_t)
        st.utime = st.tick = 0
        st.n = n
        st.names = self._names_list[:]
        st.q = cmd.q[:]
        st.qd = cmd.qd[:]
        st.tau = sim.tau_applied.tolist()
        return {"command": cmd, "sim_state": st}

    def _check_control_dtypes(self, k: int, arrays) -> None:
        """Warn once when control() returns integer arrays: a float computation written into
        one (``np.zeros_like`` of an integer array) has truncated its values already."""
        ints = [what for what, v in arrays
                if np.issubdtype(getattr(v, "dtype", np.dtype(float)), np.integer)]
        if ints:
            self.ctx.log.warning(
                "%s.control() returned %s as integer arrays at tick %d: a float value written "
                "into an integer array is truncated (np.zeros_like of an integer array?); "
                "return float arrays", type(self).__name__, ", ".join(ints), k)
            self.ctx.counters["integer_control_outputs"] += 1

    def _catch_up(self, k: int, behind: int) -> None:
        """Step the simulation over the ``behind`` ticks before ``k`` that did not run (the
        last tick's commands held), at most :data:`MAX_CATCH_UP`; the rest is lost time, a
        fault (the technique's motion lags the graph's from then on)."""
        steps = min(behind, MAX_CATCH_UP)
        dt = self.ctx.dt
        for _ in range(steps):
            self.sim.step(dt)
        self.ctx.counters["ticks_caught_up"] += steps
        if behind > steps:
            self.ctx.counters["ticks_lost"] += behind - steps
            if self.ctx.counters["ticks_lost"] == behind - steps:
                self.ctx.report_fault(
                    f"tick {k}: {behind} tick(s) had not run since the last (the loop was late); "
                    f"the simulation stepped {steps} of them and lost the rest: its motion lags "
                    f"the graph clock from then on (counter ticks_lost)")

    def _refuse_nonfinite(self, k: int, arrays, cause: Exception) -> None:
        """Raise :class:`ControlOutputError` naming the first non-finite entry of ``arrays``
        (``(what, values)`` pairs) by joint and tick, if there is one."""
        for what, values in arrays:
            v = np.asarray(values, dtype=float)
            bad = np.flatnonzero(~np.isfinite(v))
            if bad.size:
                j = int(bad[0])
                name = self.names[j] if j < len(self.names) else f"#{j}"
                source = ("the external input (times external_scale)" if what ==
                          "external torque" else f"{type(self).__name__}.control()")
                raise ControlOutputError(
                    f"{source} gave a non-finite {what} at tick {k}: {name} = {float(v[j])!r}"
                    + (f" (and {bad.size - 1} more joint(s))" if bad.size > 1 else "")
                    + "; the simulation diverged on it") from cause

    # ------------------------------------------------------------------ checks
    def trajectory(self):
        """The whole primary trajectory from the ``motion`` param (loaded once), or None."""
        if not self.params.get("motion"):
            return None
        if getattr(self, "_traj", None) is None:
            self._traj = load_for_node(self, "motion")
        return self._traj

    def loop_poses(self):
        """Poses sampled along the primary trajectory (``motion`` param) for the stability
        check, as a callable ``poses(n)`` so that the graph's ``checks.stability.n_poses``
        decides how many; None (zero pose) without a trajectory."""
        traj = self.trajectory()
        if traj is None:
            return None

        def poses(n: int = 50):
            return traj.q[np.linspace(0, len(traj.t) - 1, int(n)).round().astype(int)]
        return poses

    def control_loops(self):
        """The technique's simulated low-gain loop (PD inside the integrator: continuous)."""
        from secact.stability import LoopSpec
        o = self.sim_overrides()
        ri = np.asarray(self.model.rotor_inertia, dtype=float) if o.rotor_inertia else None
        return [LoopSpec(name=f"{self.ctx.name}.sim", node=self.ctx.name, kind="simulation",
                         model=self.model, overrides=o, kp=self.kp, kd=self.kd,
                         rotor_inertia=ri, passive=self.passive, delay_ticks=0,
                         gravity_compensation=self.LOOP_GRAVITY, poses=self.loop_poses(),
                         rate_hz=self.ctx.rate_hz, sampling="continuous")]

    def summary(self):
        o = self.overrides if hasattr(self, "overrides") else self.sim_overrides()
        lines = [f"simulated robot: mass x {o.mass_scale}, inertia x {o.inertia_scale}, "
                 f"gravity {o.gravity[2]:.3g} m/s^2, rotor inertia {o.rotor_inertia}, "
                 f"friction {o.friction}"]
        caught = self.ctx.counters.get("ticks_caught_up", 0)
        if caught:
            lines.append(f"simulation stepped {caught} tick(s) that had not run (the loop was "
                         f"late), so that it kept the graph clock"
                         + (f"; {self.ctx.counters['ticks_lost']} lost"
                            if self.ctx.counters.get("ticks_lost") else ""))
        return lines


def trajectory_samples(traj) -> tuple:
    """``(Q, QD, QDD)`` of a trajectory per tick, with one more row for after its end (the last
    pose at rest, as :meth:`Trajectory.sample` gives it)."""
    z = np.zeros((1, traj.q.shape[1]))
    return (np.vstack([traj.q, traj.q[-1:]]), np.vstack([traj.qd, z]), np.vstack([traj.qdd, z]))


def gain_params(default_fraction: float = 0.005):
    """Schema entries of the low-gain feedback params (F&F and eigen)."""
    return {
        "gain_fraction": {"type": "number", "exclusiveMinimum": 0, "maximum": 1,
                          "default": default_fraction,
                          "description": "simulated Kp = fraction x hardware Kp"},
        "kd_rule": {"enum": ["sqrt", "same"], "default": "sqrt",
                    "description": "Kd fraction = sqrt(Kp fraction) (keeps the damping ratio) or "
                                   "the same fraction"},
        "kd_fraction": {"type": "number", "exclusiveMinimum": 0,
                        "description": "explicit Kd fraction (overrides kd_rule)"},
        "gain_overrides": {"type": "object", "additionalProperties": {"type": "number",
                                                                      "exclusiveMinimum": 0},
                           "default": {}, "x-joints": "keys",
                           "description": "{joint name or pattern: Kp fraction}; e.g. torso "
                                          "pitch needs more than 0.5 % to hold the upper body"},
        "kp": {"type": "object", "additionalProperties": {"type": "number", "minimum": 0},
               "default": {}, "x-joints": "keys",
               "description": "{joint name or pattern: Kp in N m/rad}: absolute gains that win "
                              "over the fractions (what `secact tune` prints)"},
        "kd": {"type": "object", "additionalProperties": {"type": "number", "minimum": 0},
               "default": {}, "x-joints": "keys",
               "description": "{joint name or pattern: Kd in N m s/rad}, as kp"},
    }
