"""Backend-neutral description of a fixed-base articulated robot.

The model is plain data (dataclasses and numpy arrays). Simulator backends build their own
representation from it; nothing here depends on a simulator.

Conventions
-----------
* SI units throughout (m, kg, kg m^2, rad, N, Nm).
* ``RobotModel.joints`` holds the *movable, independent* joints in model order; that order is the
  joint order of every vector in secact (q, qd, gains, torques).
* Fixed joints are merged into their parent body at load time. The merged links are remembered
  as *frames* (``RobotModel.frames``: link name -> (body name, R, p)), so a pose or a force on a
  merged link (a hand, a head) still works by name.
* Mimic joints (URDF ``<mimic>``) are not independent: they are kept in
  ``RobotModel.mimic_joints`` and follow ``q[joint] * multiplier + offset``.
"""
from __future__ import annotations

import difflib
import hashlib
import json
import math
from dataclasses import dataclass, field, replace
from typing import Iterable, Mapping, Optional, Sequence

import numpy as np

from ..namematch import select, selects
from .errors import RobotModelError

JOINT_TYPES = ("revolute", "continuous", "prismatic")


def _vec3(v, what: str) -> np.ndarray:
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.shape != (3,):
        raise RobotModelError(f"{what}: expected 3 numbers, got {v!r}")
    return a


@dataclass
class JointHardware:
    """Hardware properties of one actuated joint, as seen at the joint (after the gearbox).

    ``kp`` [Nm/rad or N/m] and ``kd`` [Nm s/rad] are the hardware PD gains, ``ki`` the integral
    gain (kept for the hardware emulator; the simulator's PD law does not use it).
    ``rotor_inertia`` is the reflected rotor inertia (gear ratio^2 * rotor inertia) [kg m^2],
    ``coulomb_friction`` [Nm] and ``viscous_friction`` [Nm s/rad] the joint friction.
    """

    kp: float = 0.0
    kd: float = 0.0
    ki: float = 0.0
    rotor_inertia: float = 0.0
    coulomb_friction: float = 0.0
    viscous_friction: float = 0.0


@dataclass
class Link:
    """A rigid body: ``mass`` [kg], ``com`` (3,) in the link frame, ``inertia`` (3x3) about the
    COM, expressed in the link frame."""

    name: str
    mass: float = 0.0
    com: np.ndarray = field(default_factory=lambda: np.zeros(3))
    inertia: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))

    def __post_init__(self):
        self.mass = float(self.mass)
        self.com = np.asarray(self.com, dtype=float).reshape(3)
        self.inertia = np.asarray(self.inertia, dtype=float).reshape(3, 3)


@dataclass
class Joint:
    """A movable joint between link ``parent`` and link ``child``.

    ``origin_xyz``/``origin_rpy`` place the joint frame (= child link frame at q = 0) in the
    parent link frame, URDF convention (rpy = fixed-axis roll, pitch, yaw, R = Rz Ry Rx).
    ``axis`` is a unit vector in the joint frame. Limits: ``lower``/``upper`` [rad or m]
    (-inf/+inf for continuous joints), ``velocity_limit``, ``effort_limit``,
    ``acceleration_limit`` (inf where unknown). ``mimic`` is ``(joint_name, multiplier, offset)``
    for a joint that follows another.
    """

    name: str
    type: str
    parent: str
    child: str
    origin_xyz: np.ndarray = field(default_factory=lambda: np.zeros(3))
    origin_rpy: np.ndarray = field(default_factory=lambda: np.zeros(3))
    axis: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    lower: float = -math.inf
    upper: float = math.inf
    velocity_limit: float = math.inf
    effort_limit: float = math.inf
    acceleration_limit: float = math.inf
    hardware: JointHardware = field(default_factory=JointHardware)
    mimic: Optional[tuple] = None

    def __post_init__(self):
        if self.type not in JOINT_TYPES:
            raise RobotModelError(f"joint {self.name!r}: type {self.type!r} is not one of {JOINT_TYPES}")
        self.origin_xyz = _vec3(self.origin_xyz, f"joint {self.name!r} origin xyz")
        self.origin_rpy = _vec3(self.origin_rpy, f"joint {self.name!r} origin rpy")
        a = _vec3(self.axis, f"joint {self.name!r} axis")
        n = float(np.linalg.norm(a))
        if not n > 1e-12:
            raise RobotModelError(f"joint {self.name!r}: axis {self.axis!r} has zero length")
        self.axis = a / n
        if self.type == "continuous":
            self.lower, self.upper = -math.inf, math.inf
        self.lower, self.upper = float(self.lower), float(self.upper)
        if self.lower > self.upper:
            raise RobotModelError(f"joint {self.name!r}: lower limit {self.lower} > upper limit {self.upper}")

    @property
    def is_prismatic(self) -> bool:
        """True for a prismatic (sliding) joint."""
        return self.type == "prismatic"

    def origin_matrix(self) -> tuple:
        """(R 3x3, p 3) of the joint frame in the parent link frame."""
        return rpy_to_matrix(self.origin_rpy), self.origin_xyz.copy()


def rpy_to_matrix(rpy) -> np.ndarray:
    """Rotation matrix of URDF roll-pitch-yaw angles (R = Rz(yaw) Ry(pitch) Rx(roll))."""
    r, p, y = (float(v) for v in rpy)
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


def axis_angle_matrix(axis, angle: float) -> np.ndarray:
    """Rotation matrix about unit ``axis`` by ``angle`` (Rodrigues)."""
    a = np.asarray(axis, dtype=float)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * (K @ K)


def combine_inertial(m1, c1, I1, m2, c2, I2):
    """Mass, COM and COM inertia of two bodies given in the same frame (parallel-axis theorem)."""
    m = m1 + m2
    if m <= 0.0:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    c = (m1 * np.asarray(c1) + m2 * np.asarray(c2)) / m

    def shift(mi, ci, Ii):
        d = np.asarray(ci) - c
        return np.asarray(Ii) + mi * (float(d @ d) * np.eye(3) - np.outer(d, d))

    return m, c, shift(m1, c1, I1) + shift(m2, c2, I2)


@dataclass
class RobotModel:
    """A fixed-base articulated robot (after merging fixed joints).

    ``links`` maps body names to :class:`Link` (the base and every child of a movable joint;
    merged links are folded into these). ``frames`` maps *every* link name of the source file,
    merged ones included, to ``(body, R, p)``: the link frame in its body's frame.
    ``joints`` are the independent movable joints in model order, ``mimic_joints`` the
    dependent ones.
    """

    name: str
    base_link: str
    links: dict
    joints: list
    frames: dict
    mimic_joints: list = field(default_factory=list)
    source: str = ""
    #: ``{body: [Link in the body frame, ...]}``: the source links folded into each body (the
    #: body's own link first), so per-link overrides can address merged links by name.
    parts: Optional[dict] = None
    #: ``{source joint name: name now}``: the joints a robot file's ``rename:`` renamed (a
    #: motion recorded with the source's names reads them by the new ones).
    renamed: dict = field(default_factory=dict)
    #: ``{source joint name: value}``: the movable joints a robot file's ``fixed:`` holds (a
    #: motion's column for one is no joint of this robot: it is dropped with a note).
    held_fixed: dict = field(default_factory=dict)
    #: ``{(tag, name): (file, line)}``: where each link and joint is written in its URDF (errors
    #: about one name its line).
    source_lines: dict = field(default_factory=dict)

    def __post_init__(self):
        if self.parts is None:
            self.parts = {n: [l] for n, l in self.links.items()}
        self._index = {j.name: i for i, j in enumerate(self.joints)}
        self._refresh_arrays()
        self._validate()

    # ------------------------------------------------------------------ validation
    def _validate(self):
        where = f"{self.source}: " if self.source else ""
        if self.base_link not in self.links:
            raise RobotModelError(f"{where}base link {self.base_link!r} has no body")
        seen = {self.base_link}
        names = set()
        for j in self.tree_joints:
            if j.name in names:
                raise RobotModelError(f"{where}joint {j.name!r} is defined twice")
            names.add(j.name)
            if j.parent not in seen:
                raise RobotModelError(f"{where}joint {j.name!r}: parent link {j.parent!r} is not "
                                      "attached to the base before this joint (tree order)")
            if j.child in seen:
                raise RobotModelError(f"{where}joint {j.name!r}: child link {j.child!r} already has a parent")
            if j.child not in self.links:
                raise RobotModelError(f"{where}joint {j.name!r}: child link {j.child!r} is not defined")
            seen.add(j.child)
        for j in self.mimic_joints:
            if not j.mimic or j.mimic[0] not in self._index:
                raise RobotModelError(f"{where}joint {j.name!r}: mimics {j.mimic and j.mimic[0]!r}, "
                                      "which is not an independent movable joint")
        for ln, link in self.links.items():
            if link.mass < 0 or not np.all(np.isfinite(link.inertia)):
                raise RobotModelError(f"{where}link {ln!r}: negative mass or non-finite inertia")

    def _refresh_arrays(self):
        J = self.joints

        def arr(f):
            return np.array([f(j) for j in J], dtype=float)

        self.lower = arr(lambda j: j.lower)
        self.upper = arr(lambda j: j.upper)
        self.velocity_limit = arr(lambda j: j.velocity_limit)
        self.effort_limit = arr(lambda j: j.effort_limit)
        self.acceleration_limit = arr(lambda j: j.acceleration_limit)
        self.hw_kp = arr(lambda j: j.hardware.kp)
        self.hw_kd = arr(lambda j: j.hardware.kd)
        self.hw_ki = arr(lambda j: j.hardware.ki)
        self.rotor_inertia = arr(lambda j: j.hardware.rotor_inertia)
        self.coulomb_friction = arr(lambda j: j.hardware.coulomb_friction)
        self.viscous_friction = arr(lambda j: j.hardware.viscous_friction)

    # ------------------------------------------------------------------ structure
    @property
    def tree_joints(self) -> list:
        """All movable joints (independent and mimic) in topological order (parents first)."""
        allj = list(self.joints) + list(self.mimic_joints)
        order, placed, pending = [], {self.base_link}, list(allj)
        while pending:
            progress = False
            for j in list(pending):
                if j.parent in placed:
                    order.append(j)
                    placed.add(j.child)
                    pending.remove(j)
                    progress = True
            if not progress:
                # Leave it to _validate to name the offending joint.
                order.extend(pending)
                break
        return order

    @property
    def joint_names(self) -> list:
        """Names of the independent movable joints, in model order."""
        return [j.name for j in self.joints]

    @property
    def dof(self) -> int:
        """Number of independent movable joints."""
        return len(self.joints)

    @property
    def link_names(self) -> list:
        """Every link name that can be queried (bodies and merged links)."""
        return list(self.frames)

    @property
    def total_mass(self) -> float:
        """Mass of everything that moves (all bodies but the base) [kg]."""
        return float(sum(l.mass for n, l in self.links.items() if n != self.base_link))

    def joint_index(self, name: str) -> int:
        """Index of joint ``name`` in model order; :class:`RobotModelError` with a suggestion."""
        try:
            return self._index[name]
        except KeyError:
            raise RobotModelError(self._unknown("joint", name, self.joint_names)) from None

    def select_joints(self, patterns) -> list:
        """Sorted indices of the joints matching ``patterns`` (names or fnmatch patterns such as
        ``"left_*"``; a single string is accepted). A name or pattern that matches nothing is an
        error with a did-you-mean."""
        if isinstance(patterns, str):
            patterns = [patterns]
        out = set()
        for p in patterns:
            hits = select(p, self.joint_names)
            if not hits:
                raise RobotModelError(self._unknown("joint", p, self.joint_names))
            out.update(hits)
        return sorted(out)

    def resolve_link(self, name: str) -> tuple:
        """``(body, R, p)`` of link ``name`` (merged links resolve to their body)."""
        try:
            return self.frames[name]
        except KeyError:
            raise RobotModelError(self._unknown("link", name, list(self.frames))) from None

    def select_links(self, patterns) -> list:
        """Link names (bodies and merged) matching names / fnmatch patterns, in model order."""
        if isinstance(patterns, str):
            patterns = [patterns]
        out = []
        for p in patterns:
            frames = list(self.frames)
            hits = [frames[i] for i in select(p, frames)]
            if not hits:
                raise RobotModelError(self._unknown("link", p, list(self.frames)))
            out += [h for h in hits if h not in out]
        return out

    def _unknown(self, kind, name, choices):
        where = f" in {self.source}" if self.source else ""
        close = difflib.get_close_matches(name, choices, n=3, cutoff=0.5)
        hint = f"; did you mean {', '.join(repr(c) for c in close)}?" if close else f"; known: {', '.join(choices)}"
        return f"unknown {kind} {name!r} in robot {self.name!r}{where}{hint}"

    # ------------------------------------------------------------------ derived
    def tree_q(self, q) -> np.ndarray:
        """Coordinates of :attr:`tree_joints` (mimic joints filled in) from independent q."""
        q = np.asarray(q, dtype=float)
        out = []
        for j in self.tree_joints:
            if j.mimic:
                out.append(q[self._index[j.mimic[0]]] * j.mimic[1] + j.mimic[2])
            else:
                out.append(q[self._index[j.name]])
        return np.array(out)

    def mimic_map(self) -> tuple:
        """``(G, c)`` with ``q_tree = G @ q + c`` (G is n_tree x dof)."""
        tj = self.tree_joints
        G = np.zeros((len(tj), self.dof))
        c = np.zeros(len(tj))
        for k, j in enumerate(tj):
            if j.mimic:
                G[k, self._index[j.mimic[0]]] = j.mimic[1]
                c[k] = j.mimic[2]
            else:
                G[k, self._index[j.name]] = 1.0
        return G, c

    def with_overrides(self, **joint_fields) -> "RobotModel":
        """A copy with per-joint hardware fields replaced, e.g.
        ``model.with_overrides(kp={"left_*": 0.0})``; keys are JointHardware fields, values a
        scalar (all joints) or a mapping pattern -> value."""
        joints = []
        for j in self.joints:
            hw = replace(j.hardware)
            for f, v in joint_fields.items():
                if not hasattr(hw, f):
                    raise RobotModelError(f"with_overrides: {f!r} is not a JointHardware field")
                if isinstance(v, Mapping):
                    for pat, val in v.items():
                        self.select_joints([pat])  # validates the pattern
                        if selects(pat, j.name, self.joint_names):
                            setattr(hw, f, float(val))
                else:
                    setattr(hw, f, float(v))
            joints.append(replace(j, hardware=hw))
        return RobotModel(self.name, self.base_link, dict(self.links), joints, dict(self.frames),
                          list(self.mimic_joints), self.source, self.parts,
                          renamed=dict(self.renamed), held_fixed=dict(self.held_fixed),
                          source_lines=self.source_lines)

    def fingerprint(self) -> str:
        """Stable SHA-256 (hex) of everything physical: bodies, frames, joints, limits, hardware.

        Names and numbers only (not the file path), with floats written by ``repr`` so that equal
        models give equal hashes across runs and machines.
        """
        def f(x):
            return [float(v) for v in np.asarray(x, dtype=float).reshape(-1)]

        doc = {
            "base": self.base_link,
            "links": [[n, l.mass, f(l.com), f(l.inertia)] for n, l in sorted(self.links.items())],
            "frames": [[n, b, f(R), f(p)] for n, (b, R, p) in sorted(self.frames.items())],
            "joints": [[j.name, j.type, j.parent, j.child, f(j.origin_xyz), f(j.origin_rpy), f(j.axis),
                        j.lower, j.upper, j.velocity_limit, j.effort_limit, j.acceleration_limit,
                        list(vars(j.hardware).values()), list(j.mimic) if j.mimic else None]
                       for j in list(self.joints) + list(self.mimic_joints)],
        }
        s = json.dumps(doc, sort_keys=True, default=repr)
        return hashlib.sha256(s.encode()).hexdigest()


@dataclass
class RawJoint:
    """A joint as read from a file, before fixed joints are merged (loaders' intermediate)."""

    joint: Optional[Joint]  # None for a fixed joint
    name: str
    parent: str
    child: str
    R: np.ndarray
    p: np.ndarray


def build_model(name: str, links: Sequence[Link], raw_joints: Sequence[RawJoint], source: str = "",
                joint_order: Optional[Sequence[str]] = None) -> RobotModel:
    """Assemble a :class:`RobotModel` from links and joints as written in a file: find the base
    (the one link that is nobody's child), merge fixed joints into their parents, fold merged
    inertials into bodies and re-express the origins of joints below merged links.

    ``joint_order`` optionally fixes the model order of the independent joints (default: file
    order of a depth-first walk, which is parent-before-child).
    """
    where = f"{source}: " if source else ""
    link_by = {}
    for l in links:
        if l.name in link_by:
            raise RobotModelError(f"{where}link {l.name!r} is defined twice")
        link_by[l.name] = l
    child_of = {}
    for rj in raw_joints:
        for end in (rj.parent, rj.child):
            if end not in link_by:
                raise RobotModelError(f"{where}joint {rj.name!r}: link {end!r} is not defined")
        if rj.child in child_of:
            raise RobotModelError(f"{where}joint {rj.name!r}: link {rj.child!r} already has parent joint "
                                  f"{child_of[rj.child].name!r}")
        child_of[rj.child] = rj
    roots = [n for n in link_by if n not in child_of]
    if len(roots) != 1:
        raise RobotModelError(f"{where}expected exactly one root link, found {roots or 'none (a cycle)'}")
    base = roots[0]
    kids = {}
    for rj in raw_joints:
        kids.setdefault(rj.parent, []).append(rj)

    bodies = {}
    frames = {}
    movable = []

    parts = {}

    def fold(body, R, p, link):
        b = bodies[body]
        c2 = R @ link.com + p
        I2 = R @ link.inertia @ R.T
        parts[body].append(Link(link.name, link.mass, c2, I2))
        m, c, I = combine_inertial(b.mass, b.com, b.inertia, link.mass, c2, I2)
        bodies[body] = Link(body, m, c, I)

    def walk(lname, body, R, p, depth=0):
        if depth > 10000:
            raise RobotModelError(f"{where}link {lname!r}: tree too deep (cycle?)")
        frames[lname] = (body, R.copy(), p.copy())
        if lname != body:
            fold(body, R, p, link_by[lname])
        for rj in kids.get(lname, []):
            Rc, pc = R @ rj.R, R @ rj.p + p
            if rj.joint is None:
                walk(rj.child, body, Rc, pc, depth + 1)
            else:
                j = rj.joint
                # Re-express the origin in the body frame (differs from the file when the
                # parent link was merged into its own parent by a fixed joint).
                j = replace(j, parent=body, origin_xyz=pc, origin_rpy=matrix_to_rpy(Rc))
                movable.append(j)
                l = link_by[rj.child]
                bodies[rj.child] = Link(rj.child, l.mass, l.com, l.inertia)
                parts[rj.child] = [bodies[rj.child]]
                walk(rj.child, rj.child, np.eye(3), np.zeros(3), depth + 1)

    bl = link_by[base]
    bodies[base] = Link(base, bl.mass, bl.com, bl.inertia)
    parts[base] = [bodies[base]]
    walk(base, base, np.eye(3), np.zeros(3))
    unreached = [n for n in link_by if n not in frames]
    if unreached:
        raise RobotModelError(f"{where}links {unreached} are not connected to the base {base!r} (cycle?)")
    indep = [j for j in movable if not j.mimic]
    mim = [j for j in movable if j.mimic]
    if joint_order is not None:
        pos = {n: i for i, n in enumerate(joint_order)}
        indep.sort(key=lambda j: pos.get(j.name, len(pos)))
    return RobotModel(name, base, bodies, indep, frames, mim, source, parts)


def matrix_to_rpy(R) -> np.ndarray:
    """URDF roll-pitch-yaw of a rotation matrix (inverse of :func:`rpy_to_matrix`)."""
    R = np.asarray(R)
    sp = -R[2, 0]
    if abs(sp) < 1.0 - 1e-12:
        pitch = math.asin(max(-1.0, min(1.0, sp)))
        roll = math.atan2(R[2, 1], R[2, 2])
        yaw = math.atan2(R[1, 0], R[0, 0])
    else:  # gimbal lock: put everything in yaw
        pitch = math.copysign(math.pi / 2, sp)
        roll = 0.0
        yaw = math.atan2(-R[0, 1], R[1, 1])
    return np.array([roll, pitch, yaw])
