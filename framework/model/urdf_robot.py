"""URDF robot files, parsed with ``yourdfpy`` (a maintained URDF parser).

* Meshes are never loaded or resolved (``load_meshes=False``, no scene graph), so unresolvable
  ``package://`` paths never stop the load: dynamics only needs ``<inertial>``.
* Fixed joints are merged into their parent body; links without ``<inertial>`` are massless.
* ``<mimic>`` joints become dependent joints (``RobotModel.mimic_joints``).
* ``<dynamics damping friction>`` become viscous / Coulomb friction. URDF has no PD gains or
  rotor inertia: those are zero here. Give them in a YAML robot file that references the URDF
  (``urdf: robot.urdf`` plus per-joint ``hardware:`` blocks or ``defaults: {hardware: ...}``).
* The XML is first parsed strictly with lxml, because yourdfpy silently "recovers" from broken
  XML; errors name the file, the element and its line.
"""
from __future__ import annotations

import logging
import math
import os

import numpy as np

from .errors import RobotModelError
from .robot import JointHardware, Joint, Link, RawJoint, RobotModel, build_model, matrix_to_rpy


_log = logging.getLogger("secact.model")

#: Principal moments at or below this are float noise of a CAD export (kg m^2): such a tensor
#: is a point mass.
INERTIA_NOISE = 1e-12
#: A link lighter than this (kg) whose tensor is not physical (a placeholder on a sensor frame
#: or an antenna) is taken as a point mass: whatever its tensor, it moves nothing measurable.
NEGLIGIBLE_MASS = 1e-3
#: A body of no mass with a tensor no larger than :data:`NEGLIGIBLE_MASS` at this radius (m)
#: gives (1e-5 kg m^2) has the tensor dropped: a frame written as a link (a foot point).
NEGLIGIBLE_RADIUS = 0.1
#: A triangle inequality missed by at most this share of the largest moment (rounding of CAD
#: exports) is mended by lowering the largest moment to the sum of the other two.
TRIANGLE_MEND = 0.10


#: URDF files whose mended inertias were said already (a command loads a robot several times).
_MENDED_SAID: set = set()


def _f(v, default):
    return default if v is None else float(v)


def mend_inertia(m: float, inertia: np.ndarray,
                 balance: bool = False) -> tuple[np.ndarray, str | None]:
    """The link-frame ``inertia`` of a body of mass ``m`` as a simulator can take it, and what
    was changed (``None``: nothing): float noise (every principal moment within
    :data:`INERTIA_NOISE` of zero), a gram-scale tensor on a body of mass 0 and a
    non-physical tensor on a body under :data:`NEGLIGIBLE_MASS` become a point mass; a principal moment slightly
    negative (within 1e-9 of the largest) becomes 1e-9 of it; a triangle inequality missed by
    at most :data:`TRIANGLE_MEND` of the largest moment is met by lowering it to the sum of the
    other two. With ``balance`` (a robot file's ``balance_inertia: true``), a tensor still not
    physical gets its principal moments set to their mean, as MuJoCo's compiler option
    ``balanceinertia`` does. Anything else is returned as it is, for the validation to refuse."""
    sym = 0.5 * (inertia + inertia.T)
    if not np.all(np.isfinite(sym)) or not np.any(sym):
        return inertia, None
    ev, vec = np.linalg.eigh(sym)
    big = float(np.abs(ev).max())
    if big <= INERTIA_NOISE:
        return np.zeros((3, 3)), (f"inertia entries at float noise (principal moments up to "
                                  f"{big:.2g}): a point mass")
    if m == 0.0 and big <= NEGLIGIBLE_MASS * NEGLIGIBLE_RADIUS ** 2:
        # a frame written as a link (a foot or tool point) with a gram-scale tensor and no
        # mass: it moves nothing, and no simulator takes inertia without mass (a larger tensor
        # on 0 kg is a forgotten mass: refused by the validation)
        return np.zeros((3, 3)), (f"inertia (principal moments up to {big:.2g}) on a body of "
                                  f"0 kg: dropped")
    fixed = ev.copy()
    what = []
    if fixed[0] <= 0 and fixed[0] >= -1e-9 * big:
        fixed[0:2] = np.maximum(fixed[0:2], 1e-9 * big)
        what.append("a principal moment at zero raised to 1e-9 of the largest")
    a, b, c = fixed
    if fixed[0] > 0 and c > a + b:
        miss = (c - (a + b)) / c
        if miss <= TRIANGLE_MEND:
            fixed[2] = a + b
            what.append(f"the triangle inequality missed by {100 * miss:.1f} % of the largest "
                        f"moment: lowered to the sum of the other two")
    physical = fixed[0] > 0 and fixed[2] <= fixed[0] + fixed[1] * (1 + 1e-12)
    if not physical:
        if 0 <= m < NEGLIGIBLE_MASS:
            return np.zeros((3, 3)), (f"a non-physical inertia (principal moments "
                                      f"{', '.join(f'{e:.3g}' for e in ev)}) on a body of "
                                      f"{m:g} kg: a point mass")
        mean = float(np.mean(ev))
        if balance and mean > 0:
            return mean * np.eye(3), (f"a non-physical inertia (principal moments "
                                      f"{', '.join(f'{e:.3g}' for e in ev)}): balanced to "
                                      f"their mean {mean:.3g} (balance_inertia)")
        return inertia, None
    if not what:
        return inertia, None
    return (vec * fixed) @ vec.T, "; ".join(what)


def load_urdf(path: str) -> RobotModel:
    """Load a URDF file into a :class:`RobotModel` (see module docstring)."""
    name, links, raw, lines = read_urdf(path)
    return build_urdf(os.fspath(path), name, links, raw, lines)


#: The numeric attributes of the URDF elements secact reads: (element, attributes, how many
#: numbers each holds).
_NUMERIC = {"origin": (("xyz", 3), ("rpy", 3)), "axis": (("xyz", 3),), "mass": (("value", 1),),
            "inertia": tuple((a, 1) for a in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")),
            "limit": (("lower", 1), ("upper", 1), ("effort", 1), ("velocity", 1)),
            "dynamics": (("damping", 1), ("friction", 1)),
            "mimic": (("multiplier", 1), ("offset", 1))}


def _check_numbers(path: str, root) -> None:
    """Refuse a numeric attribute of a link or joint that is not its count of finite numbers
    (``xyz="0, 0, -0.2"``, ``xyz=""``, ``nan``), at its line with its link or joint (the URDF
    reader said "could not convert string to float" without either, and NaN surfaced as a
    missing effort limit or a zero-length axis)."""
    for owner in root:
        if owner.tag not in ("link", "joint"):
            continue
        for el in owner.iter():
            for attr, count in _NUMERIC.get(el.tag, ()):
                text = el.get(attr)
                if text is None:
                    continue
                parts = text.split()
                try:
                    vals = [float(v) for v in parts]
                except ValueError:
                    vals = None
                finite = el.tag == "limit" or all(map(math.isfinite, vals or ()))
                if vals is None or len(vals) != count or not finite:
                    # (a limit may be infinite: the range checks judge it)
                    what = (f"{count} finite numbers separated by spaces" if count > 1
                            else "a finite number")
                    raise RobotModelError(
                        f"{path}:{el.sourceline}: {owner.tag} {owner.get('name')!r}: "
                        f"<{el.tag} {attr}=\"{text}\"> is not {what}")


def read_urdf(path: str, balance_inertia: bool = False) -> tuple:
    """``(name, links, raw joints, lines)`` of a URDF before fixed joints are merged (for loaders
    that edit the tree first: renames, joints fixed for a run); ``lines`` maps
    ``(tag, name)`` to the element's line. Link inertias are mended by :func:`mend_inertia`
    (``balance_inertia``: its opt-in rule too)."""
    path = os.fspath(path)
    try:
        from lxml import etree
    except ImportError:  # pragma: no cover - lxml is a yourdfpy dependency
        etree = None
    if not os.path.isfile(path):
        raise RobotModelError(f"{path}: no such file")
    lines = {}
    if etree is not None:
        try:
            root = etree.parse(path, etree.XMLParser(remove_blank_text=True)).getroot()
        except etree.XMLSyntaxError as e:
            raise RobotModelError(f"{path}:{e.lineno}: XML syntax error: {e.msg}") from None
        if root.tag != "robot":
            raise RobotModelError(f"{path}:{root.sourceline}: root element is <{root.tag}>, expected <robot>")
        if not root.get("name"):
            raise RobotModelError(f"{path}:{root.sourceline}: <robot> without a name attribute "
                                  f"(<robot name=\"...\">)")
        _check_numbers(path, root)
        for el in root:
            if el.tag in ("link", "joint"):
                if el.get("name") is None:
                    raise RobotModelError(f"{path}:{el.sourceline}: <{el.tag}> without a name attribute")
                lines[(el.tag, el.get("name"))] = el.sourceline
            if el.tag == "joint":
                for req in ("parent", "child"):
                    sub = el.find(req)
                    if sub is None or sub.get("link") is None:
                        raise RobotModelError(f"{path}:{el.sourceline}: joint {el.get('name')!r} has no "
                                              f"<{req} link=...>")
                if el.get("type") is None:
                    raise RobotModelError(f"{path}:{el.sourceline}: joint {el.get('name')!r} has no type")

    def where(tag, name):
        ln = lines.get((tag, name))
        return f"{path}:{ln}" if ln else path

    import yourdfpy

    # yourdfpy logs (and continues) on some problems; keep it quiet, we validate ourselves.
    lg = logging.getLogger("yourdfpy")
    old = lg.level
    lg.setLevel(logging.CRITICAL)
    try:
        u = yourdfpy.URDF.load(path, load_meshes=False, build_scene_graph=False,
                               build_collision_scene_graph=False, load_collision_meshes=False)
    except RobotModelError:
        raise
    except Exception as e:
        raise RobotModelError(f"{path}: cannot parse URDF: {type(e).__name__}: {e}") from None
    finally:
        lg.setLevel(old)
    robot = u.robot

    links = []
    mended: list[str] = []
    for l in robot.links:
        inert = l.inertial
        if inert is None or inert.mass is None:
            links.append(Link(l.name))
            continue
        m = float(inert.mass)
        if not (m >= 0 and math.isfinite(m)):
            raise RobotModelError(f"{where('link', l.name)}: link {l.name!r}: invalid mass {inert.mass!r}")
        T = np.eye(4) if inert.origin is None else np.asarray(inert.origin, dtype=float)
        I = np.zeros((3, 3)) if inert.inertia is None else np.asarray(inert.inertia, dtype=float)
        R = T[:3, :3]
        Il = R @ I @ R.T  # inertial frame -> link frame
        Il, mended_how = mend_inertia(m, Il, balance_inertia)
        if mended_how:
            mended.append(f"{l.name} ({where('link', l.name)}): {mended_how}")
        ev = np.linalg.eigvalsh(0.5 * (Il + Il.T))
        if not np.all(np.isfinite(Il)) or ev.min() < -1e-9 * max(1.0, abs(ev).max()):
            raise RobotModelError(f"{where('link', l.name)}: link {l.name!r}: inertia is not positive "
                                  f"semi-definite (eigenvalues {ev})")
        links.append(Link(l.name, m, T[:3, 3], Il))
    if mended and os.path.normpath(os.path.abspath(path)) not in _MENDED_SAID:
        _MENDED_SAID.add(os.path.normpath(os.path.abspath(path)))   # once per file and process
        _log.warning("%s: link inertia mended (a CAD export's rounding or a placeholder; fix the "
                     "URDF to silence this): %s", path, "; ".join(mended))

    raw = []
    for j in robot.joints:
        T = np.eye(4) if j.origin is None else np.asarray(j.origin, dtype=float)
        R, p = T[:3, :3], T[:3, 3]
        jt = j.type
        if jt in ("fixed",):
            raw.append(RawJoint(None, j.name, j.parent, j.child, R, p))
            continue
        if jt not in ("revolute", "continuous", "prismatic"):
            raise RobotModelError(f"{where('joint', j.name)}: joint {j.name!r}: type {jt!r} is not supported "
                                  "(revolute, continuous, prismatic, fixed)")
        lim = j.limit
        if jt in ("revolute", "prismatic") and (lim is None or lim.lower is None or lim.upper is None):
            raise RobotModelError(f"{where('joint', j.name)}: joint {j.name!r} ({jt}) needs "
                                  "<limit lower=... upper=...>")
        axis = np.array([1.0, 0.0, 0.0]) if j.axis is None else np.asarray(j.axis, dtype=float)
        hw = JointHardware()
        if j.dynamics is not None:
            hw = JointHardware(viscous_friction=_f(j.dynamics.damping, 0.0),
                               coulomb_friction=_f(j.dynamics.friction, 0.0))
        mimic = None
        if j.mimic is not None:
            mimic = (j.mimic.joint, _f(j.mimic.multiplier, 1.0), _f(j.mimic.offset, 0.0))
        eff = _f(lim.effort, math.inf) if lim is not None else math.inf
        vel = _f(lim.velocity, math.inf) if lim is not None else math.inf
        try:
            jj = Joint(j.name, jt, j.parent, j.child, p, matrix_to_rpy(R), axis,
                       lower=_f(lim.lower, -math.inf) if lim is not None else -math.inf,
                       upper=_f(lim.upper, math.inf) if lim is not None else math.inf,
                       velocity_limit=vel if vel > 0 else math.inf,
                       effort_limit=eff if eff > 0 else math.inf, hardware=hw, mimic=mimic)
        except RobotModelError as e:
            raise RobotModelError(f"{where('joint', j.name)}: {e}") from None
        raw.append(RawJoint(jj, j.name, j.parent, j.child, R, p))
    return robot.name or os.path.basename(path), links, raw, lines


def build_urdf(path: str, name: str, links, raw, lines: dict) -> RobotModel:
    """:func:`build_model` of what :func:`read_urdf` gave, errors pointing at the URDF line."""
    try:
        model = build_model(name, links, raw, path)
        model.source_lines = {k: (path, ln) for k, ln in lines.items() if ln is not None}
        return model
    except RobotModelError as e:
        msg = str(e)
        # Point at the line of the first joint/link the message names.
        for (tag, nm), ln in lines.items():
            if f"{tag} {nm!r}" in msg:
                msg = msg.replace(f"{path}: ", f"{path}:{ln}: ", 1)
                break
        raise RobotModelError(msg if msg.startswith(path) else f"{path}: {msg}") from None
