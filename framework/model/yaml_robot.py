"""YAML robot files (format documented in ``configs/robots/README.md``).

A YAML robot file either describes the whole robot (``links:`` and ``joints:``), or references a
URDF (``urdf: relative/path.urdf``) and adds what a URDF cannot hold: per-joint ``hardware:``
blocks and tighter limits, plus ``defaults: {hardware: {...}}`` for joints without their own block.

Angles may be written as numbers (radians) or as strings with a unit, ``"-45 deg"``.
Only :class:`yaml.SafeLoader` is used.
"""
from __future__ import annotations

import math
import os
from dataclasses import replace
from typing import Any

import numpy as np
import yaml

from ..yamlsrc import Loader as _YAML12Loader, not_a_name
from .errors import RobotModelError
from .robot import JointHardware, Joint, Link, RawJoint, RobotModel, build_model, rpy_to_matrix


class _LineDict(dict):
    """dict that remembers the 1-based line of itself and of each key."""

    line = 0
    key_lines: dict


class _LineLoader(_YAML12Loader):
    """SafeLoader (with YAML 1.2 floats) that records line numbers of mappings (for error
    messages)."""


def _construct_mapping(loader, node, deep=False):
    loader.flatten_mapping(node)
    d = _LineDict()
    d.line = node.start_mark.line + 1
    d.key_lines = {}
    for k_node, v_node in node.value:
        k = loader.construct_object(k_node, deep=True)
        if k in d:
            raise RobotModelError(f"line {k_node.start_mark.line + 1}: duplicate key {k!r}")
        d[k] = loader.construct_object(v_node, deep=True)
        d.key_lines[k] = k_node.start_mark.line + 1
    return d


_LineLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)

_HW_KEYS = {"kp", "kd", "ki", "rotor_inertia", "coulomb_friction", "viscous_friction", "motor"}
_LIMIT_KEYS = {"lower", "upper", "velocity", "effort", "acceleration"}
_JOINT_KEYS = {"type", "parent", "child", "origin", "axis", "limits", "hardware", "mimic"}
_LINK_KEYS = {"mass", "com", "inertia"}
_TOP_KEYS = {"hardware_classes", "name", "urdf", "base_link", "links", "joints", "defaults", "description", "units",
             "joint_order", "rename", "fixed", "derive", "balance_inertia"}


class _Ctx:
    def __init__(self, path):
        self.path = path

    def err(self, msg, node=None, key=None):
        line = None
        if isinstance(node, _LineDict):
            line = node.key_lines.get(key, node.line) if key is not None else node.line
        loc = f"{self.path}:{line}" if line else f"{self.path}"
        return RobotModelError(f"{loc}: {msg}")


def _num(ctx, v, what, node=None, key=None, angle=False) -> float:
    """A number, or a string ``"<number> deg"``/``"<number> rad"``/``inf``; never NaN."""
    x = _parse_num(ctx, v, what, node, key)
    if math.isnan(x):
        raise ctx.err(f"{what}: NaN is not a valid value", node, key)
    return x


def _parse_num(ctx, v, what, node, key) -> float:
    if isinstance(v, bool) or v is None:
        raise ctx.err(f"{what}: expected a number, got {v!r}", node, key)
    if isinstance(v, (int, float)):
        return float(v)
    if isinstance(v, str):
        s = v.strip().lower()
        try:
            if s.endswith("deg"):
                return math.radians(float(s[:-3]))
            if s.endswith("rad"):
                return float(s[:-3])
            return float(s)
        except ValueError:
            pass
    raise ctx.err(f"{what}: expected a number (or '<n> deg'), got {v!r}", node, key)


def _vec(ctx, v, what, node=None, key=None, n=3) -> np.ndarray:
    if not isinstance(v, (list, tuple)) or len(v) != n:
        raise ctx.err(f"{what}: expected a list of {n} numbers, got {v!r}", node, key)
    return np.array([_num(ctx, x, what, node, key) for x in v])


def _check_keys(ctx, d, allowed, what):
    if not isinstance(d, dict):
        raise ctx.err(f"{what}: expected a mapping, got {type(d).__name__}")
    bad = [k for k in d if k not in allowed]
    if bad:
        raise ctx.err(f"{what}: unknown key {bad[0]!r} (allowed: {', '.join(sorted(allowed))})", d, bad[0])


def _inertia(ctx, v, what, node, key) -> np.ndarray:
    """Inertia as [ixx, iyy, izz], 6 values [ixx, ixy, ixz, iyy, iyz, izz], a mapping with those
    keys, or a 3x3 list."""
    if isinstance(v, dict):
        g = lambda k: _num(ctx, v.get(k, 0.0), f"{what}.{k}", v, k)
        ixx, ixy, ixz, iyy, iyz, izz = (g(k) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"))
    elif isinstance(v, list) and len(v) == 3 and all(isinstance(r, list) for r in v):
        I = np.array([_vec(ctx, r, what, node, key) for r in v])
        if not np.allclose(I, I.T):
            raise ctx.err(f"{what}: inertia matrix is not symmetric", node, key)
        return I
    elif isinstance(v, list) and len(v) == 3:
        ixx, iyy, izz = _vec(ctx, v, what, node, key)
        ixy = ixz = iyz = 0.0
    elif isinstance(v, list) and len(v) == 6:
        ixx, ixy, ixz, iyy, iyz, izz = _vec(ctx, v, what, node, key, n=6)
    else:
        raise ctx.err(f"{what}: expected [ixx, iyy, izz], 6 values, a mapping or a 3x3 list", node, key)
    I = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    ev = np.linalg.eigvalsh(I)
    if ev.min() < -1e-12 or (ev.sum() > 0 and 2 * ev.max() > ev.sum() * (1 + 1e-6)):
        raise ctx.err(f"{what}: inertia is not physical (eigenvalues {ev}; must be >= 0 and satisfy "
                      "the triangle inequality)", node, key)
    return I


def _hardware(ctx, d, what, base: JointHardware) -> JointHardware:
    _check_keys(ctx, d, _HW_KEYS, what)
    kw = {}
    for k in ("kp", "kd", "ki", "rotor_inertia", "coulomb_friction", "viscous_friction"):
        if k in d:
            kw[k] = _num(ctx, d[k], f"{what}.{k}", d, k)
            if kw[k] < 0:
                raise ctx.err(f"{what}.{k} must be >= 0, got {kw[k]}", d, k)
    if "motor" in d:
        m = d["motor"]
        _check_keys(ctx, m, {"rotor_inertia", "gear_ratio"}, f"{what}.motor")
        if "rotor_inertia" in kw:
            raise ctx.err(f"{what}: give either rotor_inertia or motor, not both", d, "motor")
        r = _num(ctx, m.get("gear_ratio", 1.0), f"{what}.motor.gear_ratio", m, "gear_ratio")
        Ir = _num(ctx, m.get("rotor_inertia", 0.0), f"{what}.motor.rotor_inertia", m, "rotor_inertia")
        # Reflected at the joint: the rotor turns r times faster, so its inertia counts r^2 times.
        kw["rotor_inertia"] = r * r * Ir
    return replace(base, **kw)


def _limits(ctx, d, what, j: dict) -> dict:
    _check_keys(ctx, d, _LIMIT_KEYS, what)
    out = {}
    names = {"lower": "lower", "upper": "upper", "velocity": "velocity_limit", "effort": "effort_limit",
             "acceleration": "acceleration_limit"}
    for k, f in names.items():
        if k in d:
            out[f] = _num(ctx, d[k], f"{what}.{k}", d, k)
    return out


def load_yaml_robot(path: str) -> RobotModel:
    """Load a YAML robot file (see module docstring)."""
    path = os.fspath(path)
    ctx = _Ctx(path)
    try:
        with open(path, "r", encoding="utf-8") as fh:
            loader = _LineLoader(fh)  # a SafeLoader subclass: no arbitrary object construction
            try:
                doc = loader.get_single_data()
            finally:
                loader.dispose()
    except RobotModelError as e:
        raise RobotModelError(f"{path}: {e}") from None
    except yaml.YAMLError as e:
        raise RobotModelError(f"{path}: YAML syntax error: {e}") from None
    except OSError as e:
        raise RobotModelError(f"{path}: cannot read: {e}") from None
    if not isinstance(doc, dict):
        raise RobotModelError(f"{path}: expected a mapping at the top level")
    _check_keys(ctx, doc, _TOP_KEYS, "robot file")
    check_units(ctx, doc)
    if "urdf" not in doc:
        for k in ("rename", "fixed", "derive"):
            if k in doc:
                raise ctx.err(f"'{k}:' applies to a robot file with 'urdf:'", doc, k)
    name = str(doc.get("name", os.path.splitext(os.path.basename(path))[0]))
    defaults = doc.get("defaults") or {}
    _check_keys(ctx, defaults, {"hardware", "limits"}, "defaults")
    hw_default = _hardware(ctx, defaults["hardware"], "defaults.hardware", JointHardware()) \
        if "hardware" in defaults else JointHardware()
    lim_default = _limits(ctx, defaults["limits"], "defaults.limits", {}) if "limits" in defaults else {}
    order = doc.get("joint_order")

    if "urdf" in doc:
        from .hardware_file import load_hardware_file  # renames, patterns, fixed joints, derived data
        return load_hardware_file(path, doc, ctx)

    links_doc = doc.get("links")
    joints_doc = doc.get("joints")
    if not isinstance(links_doc, dict) or not links_doc:
        raise ctx.err("missing 'links:' mapping (or 'urdf:')", doc)
    if not isinstance(joints_doc, dict):
        raise ctx.err("missing 'joints:' mapping", doc)
    for names, what in ((links_doc, "link"), (joints_doc, "joint")):
        for key in names:
            if not isinstance(key, str):  # `on:` read as True would be a joint named "True"
                raise ctx.err(f"{what} name: {not_a_name(key)}", names, key)
    links = []
    for ln, ld in links_doc.items():
        ld = ld or {}
        what = f"link {ln!r}"
        _check_keys(ctx, ld, _LINK_KEYS, what)
        mass = _num(ctx, ld.get("mass", 0.0), f"{what} mass", ld, "mass")
        if mass < 0:
            raise ctx.err(f"{what}: mass must be >= 0, got {mass}", ld, "mass")
        com = _vec(ctx, ld["com"], f"{what} com", ld, "com") if "com" in ld else np.zeros(3)
        I = _inertia(ctx, ld["inertia"], f"{what} inertia", ld, "inertia") if "inertia" in ld else np.zeros((3, 3))
        links.append(Link(str(ln), mass, com, I))
    raw = []
    for jn, jd in joints_doc.items():
        what = f"joint {jn!r}"
        if not isinstance(jd, dict):
            raise ctx.err(f"{what}: expected a mapping", joints_doc, jn)
        _check_keys(ctx, jd, _JOINT_KEYS, what)
        for req in ("type", "parent", "child"):
            if req not in jd:
                raise ctx.err(f"{what}: missing '{req}'", jd)
        jtype = jd["type"]
        org = jd.get("origin") or {}
        _check_keys(ctx, org, {"xyz", "rpy"}, f"{what} origin")
        xyz = _vec(ctx, org.get("xyz", [0, 0, 0]), f"{what} origin xyz", org, "xyz")
        rpy = _vec(ctx, org.get("rpy", [0, 0, 0]), f"{what} origin rpy", org, "rpy")
        for end in ("parent", "child"):
            if jd[end] not in links_doc:
                raise ctx.err(f"{what}: {end} link {jd[end]!r} is not defined under 'links:'", jd, end)
        if jtype == "fixed":
            for k in ("axis", "limits", "hardware", "mimic"):
                if k in jd:
                    raise ctx.err(f"{what}: a fixed joint has no '{k}'", jd, k)
            raw.append(RawJoint(None, str(jn), jd["parent"], jd["child"], rpy_to_matrix(rpy), xyz))
            continue
        lim = dict(lim_default)
        if "limits" in jd:
            lim.update(_limits(ctx, jd["limits"], f"{what} limits", jd))
        elif jtype == "revolute":
            raise ctx.err(f"{what}: a revolute joint needs 'limits: {{lower, upper}}' (or use type continuous)", jd)
        hw = _hardware(ctx, jd["hardware"], f"{what} hardware", hw_default) if "hardware" in jd else hw_default
        mimic = None
        if "mimic" in jd:
            md = jd["mimic"]
            _check_keys(ctx, md, {"joint", "multiplier", "offset"}, f"{what} mimic")
            mimic = (str(md["joint"]), _num(ctx, md.get("multiplier", 1.0), f"{what} mimic multiplier", md),
                     _num(ctx, md.get("offset", 0.0), f"{what} mimic offset", md))
        try:
            j = Joint(str(jn), str(jtype), str(jd["parent"]), str(jd["child"]), xyz, rpy,
                      _vec(ctx, jd["axis"], f"{what} axis", jd, "axis") if "axis" in jd else [0, 0, 1],
                      hardware=hw, mimic=mimic, **lim)
        except RobotModelError as e:
            raise ctx.err(str(e), jd) from None
        raw.append(RawJoint(j, j.name, j.parent, j.child, rpy_to_matrix(rpy), xyz))
    try:
        model = build_model(name, links, raw, path, joint_order=order)
    except RobotModelError as e:
        msg = str(e)
        raise RobotModelError(msg if msg.startswith(path) else f"{path}: {msg}") from None
    if "base_link" in doc and str(doc["base_link"]) != model.base_link:
        # the base is the tree's root, the one link no joint moves: a base_link that says
        # otherwise was read by nothing
        raise ctx.err(f"base_link: {doc['base_link']!r} is not the root of the joint tree "
                      f"({model.base_link!r}, the one link no joint moves); name that link, or "
                      f"leave base_link out", doc, "base_link")
    return model


def check_units(ctx, doc: dict) -> None:
    """``units:`` of a robot file may only say ``rad``: its angles are radians, a degree value
    written as ``"30 deg"``. (``units: deg`` belongs to a motion file; here it was accepted and
    read by nothing, so limits meant in degrees ran as radians.)"""
    if "units" in doc and str(doc["units"]).strip().lower() not in ("rad", "radians"):
        raise ctx.err(f"units: {doc['units']!r}: a robot file's angles are radians; write one in "
                      f"degrees with its unit, e.g. lower: \"-30 deg\" (units: deg is a motion "
                      f"file's key)", doc, "units")
