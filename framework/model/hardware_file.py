"""A robot file that references a URDF and adds what a URDF lacks (format in
``configs/robots/README.md``, section "A URDF plus lab data").

```yaml
name: my_lab_arm
urdf: package://my_robot_description/urdf/arm.urdf   # or a path relative to this file
rename: {joint_a1: shoulder}         # URDF joint name -> name used everywhere else
fixed: [head_pan]                    # or {head_pan: 0.2}: joints held fixed for the run
derive: {bandwidth_hz: 8}            # rules for what is not given (false: derive nothing)
defaults: {hardware: {...}, limits: {...}}
joints:                              # names or glob patterns (after renaming)
  "*_shoulder_*": {hardware: {kp: 3000, kd: 80, armature: 0.3}, limits: {acceleration: 20}}
  left_elbow: {hardware: {kp: 1500}}
```

Merging, field by field: the URDF (limits, ``<dynamics>`` friction), then ``defaults``, then
the pattern entries in file order, then the exact names. What is still missing after that is
derived (:mod:`secact.model.derive`), with one warning.
"""
from __future__ import annotations

import fnmatch
import os
from dataclasses import replace

import numpy as np

from secact.errors import did_you_mean
from secact.namematch import select
from secact.yamlsrc import not_a_name

from .derive import DeriveRule, derive_hardware, warn_derived, warn_placeholder_limits
from .errors import RobotModelError
from .robot import JointHardware, RawJoint, RobotModel, axis_angle_matrix
from .rospath import resolve_package_path
from .urdf_robot import build_urdf, read_urdf

_TOP = {"name", "urdf", "rename", "fixed", "derive", "defaults", "joints", "joint_order",
        "hardware_classes", "description", "units", "balance_inertia"}
#: hardware keys -> JointHardware field (``armature`` is the MuJoCo / Drake word for the
#: reflected rotor inertia)
_HW_ALIASES = {"armature": "rotor_inertia"}


def _hw_fields(ctx, d, what) -> dict:
    """The hardware fields one block sets (``motor`` folded into ``rotor_inertia``)."""
    from .yaml_robot import _check_keys, _hardware
    _check_keys(ctx, d, set(_HW_ALIASES) | {"kp", "kd", "ki", "rotor_inertia", "coulomb_friction",
                                            "viscous_friction", "motor"}, what)
    src, d = d, type(d)(d)
    if hasattr(src, "key_lines"):       # keep the line numbers for the messages below
        d.line, d.key_lines = src.line, src.key_lines
    for alias, field in _HW_ALIASES.items():
        if alias in d:
            if field in d or "motor" in d:
                raise ctx.err(f"{what}: give one of {alias}, {field} or motor", src, alias)
            d[field] = d.pop(alias)
    hw = _hardware(ctx, d, what, JointHardware())
    keys = [k for k in d if k != "motor"] + (["rotor_inertia"] if "motor" in d else [])
    return {k: getattr(hw, k) for k in keys}


def _lim_fields(ctx, d, what) -> dict:
    from .yaml_robot import _limits
    return _limits(ctx, d, what, {})


def load_hardware_file(path: str, doc: dict, ctx) -> RobotModel:
    """Build the model of robot file ``path`` whose parsed document ``doc`` has ``urdf:``
    (``ctx`` is the YAML loader's error context, for file:line messages)."""
    from .yaml_robot import _check_keys, check_units
    _check_keys(ctx, doc, _TOP, "robot file")
    check_units(ctx, doc)
    if "links" in doc:
        raise ctx.err("a file with 'urdf:' cannot also define links (edit the URDF)", doc, "links")
    try:
        upath = resolve_package_path(str(doc["urdf"]), os.path.dirname(os.path.abspath(path)))
    except FileNotFoundError as e:
        raise ctx.err(f"urdf: {e}", doc, "urdf") from None
    balance = doc.get("balance_inertia", False)
    if not isinstance(balance, bool):
        raise ctx.err(f"balance_inertia: expected true or false, got {balance!r}", doc,
                      "balance_inertia")
    name, links, raw, lines = read_urdf(upath, balance_inertia=balance)
    name = str(doc.get("name", name))

    raw = _rename(ctx, doc, raw)
    renamed = {str(k): str(v) for k, v in (doc.get("rename") or {}).items() if k != v}
    raw, values = _fix(ctx, doc, raw)
    # (a fixed joint is named as the motion files name it: by the URDF's name or the new one)
    held = dict(values)
    held.update({old: values[new] for old, new in renamed.items() if new in values})
    base = build_urdf(upath, name, links, raw, lines)
    names = base.joint_names

    defaults = doc.get("defaults") or {}
    _check_keys(ctx, defaults, {"hardware", "limits"}, "defaults")
    jdoc = doc.get("joints") or {}
    if not isinstance(jdoc, dict):
        raise ctx.err("joints: expected a mapping of joint names or patterns", doc, "joints")
    # (entry name, block) in merge order: defaults, patterns in file order, exact names
    blocks = [("defaults", "*", defaults)]
    for key in jdoc:
        if not isinstance(key, str):  # `on:` read as True would configure a joint "True"
            raise ctx.err(f"joints: {not_a_name(key)}", jdoc, key)
    for key, block in jdoc.items():
        if any(c in key for c in "*?["):
            blocks.append((f"joints.{key}", key, block or {}))
    for key, block in jdoc.items():
        if not any(c in key for c in "*?["):
            if key not in names:
                fixed_here = {r for r in values} | {o for o, n in renamed.items() if n in values}
                where = ("a mimic joint follows its master; configure the master"
                         if key in {j.name for j in base.mimic_joints} else
                         f"renamed {renamed[key]!r} by rename: (configure it by that name)"
                         if key in renamed and renamed[key] in names else
                         "held fixed by fixed: (a fixed joint has no gains or limits to give)"
                         if key in fixed_here else
                         "not a movable joint of the URDF" + did_you_mean(key, names))
                raise ctx.err(f"joints: {key!r}: {where}", jdoc, key)
            blocks.append((f"joint {key!r}", key, block or {}))
    given = {n: set() for n in names}
    per_joint = {n: ({}, {}) for n in names}
    for what, pattern, block in blocks:
        _check_keys(ctx, block, {"hardware", "limits"}, what)
        hw = _hw_fields(ctx, block["hardware"], f"{what} hardware") if "hardware" in block else {}
        lim = _lim_fields(ctx, block["limits"], f"{what} limits") if "limits" in block else {}
        hits = [names[i] for i in select(pattern, names)]
        if not hits and pattern != "*":
            raise ctx.err(f"joints: pattern {pattern!r} matches no joint of the URDF"
                          f"{did_you_mean(pattern, names)}", jdoc, pattern)
        prismatic = [n for n in hits if base.joints[names.index(n)].is_prismatic]
        if prismatic and isinstance(block.get("limits"), dict):
            for key, v in block["limits"].items():
                if isinstance(v, str) and v.strip().lower().endswith(("deg", "rad")):
                    # ("10 deg" had been read as 0.1745 m)
                    raise ctx.err(f"{what} limits.{key}: {v!r} is an angle, but "
                                  f"{prismatic[0]} is a prismatic joint: its limits are "
                                  f"metres (m/s, m/s^2); give a number", block["limits"], key)
        for n in hits:
            per_joint[n][0].update(hw)
            per_joint[n][1].update(lim)
            given[n] |= set(hw) | set(lim)
    joints = []
    for j in base.joints:
        hw, lim = per_joint[j.name]
        try:
            joints.append(replace(j, hardware=replace(j.hardware, **hw), **lim))
        except RobotModelError as e:
            raise ctx.err(str(e), jdoc.get(j.name) if isinstance(jdoc.get(j.name), dict) else doc) \
                from None
    order = doc.get("joint_order")
    if order:
        pos = {n: i for i, n in enumerate(order)}
        joints.sort(key=lambda j: pos.get(j.name, len(pos)))
    model = RobotModel(name, base.base_link, base.links, joints, base.frames, base.mimic_joints,
                       path, base.parts, renamed=renamed, held_fixed=held,
                       source_lines=base.source_lines)
    rule = derive_rule(ctx, doc)
    if rule is not None:
        model, derived = derive_hardware(model, given, rule)
        warn_derived(model, derived, rule)
    warn_placeholder_limits(model)
    return model


def derive_rule(ctx, doc) -> DeriveRule | None:
    """The ``derive:`` block as a :class:`DeriveRule` (``None`` for ``derive: false``)."""
    d = doc.get("derive", True)
    if d is False:
        return None
    if d is True or d is None:
        return DeriveRule()
    from .yaml_robot import _check_keys, _num
    _check_keys(ctx, d, set(DeriveRule.keys()), "derive")
    kw = {}
    for k in d:
        kw[k] = _num(ctx, d[k], f"derive.{k}", d, k)
        if not kw[k] > 0:
            raise ctx.err(f"derive.{k} must be > 0, got {kw[k]}", d, k)
    return DeriveRule(**kw)


def _rename(ctx, doc, raw: list) -> list:
    """Apply ``rename: {urdf_name: new_name}`` to joints (and mimic references)."""
    ren = doc.get("rename") or {}
    if not isinstance(ren, dict):
        raise ctx.err("rename: expected a mapping {urdf joint name: new name}", doc, "rename")
    have = [r.name for r in raw]
    for old, new in ren.items():
        if old not in have:
            raise ctx.err(f"rename: no joint {old!r} in the URDF{did_you_mean(str(old), have)}",
                          ren, old)
        if new in have and new not in ren:
            raise ctx.err(f"rename: {old!r} -> {new!r}: the URDF already has a joint {new!r}",
                          ren, old)
    if len(set(ren.values())) != len(ren):
        raise ctx.err("rename: two joints renamed to the same name", doc, "rename")
    out = []
    for r in raw:
        nm = str(ren.get(r.name, r.name))
        j = r.joint
        if j is not None:
            mimic = j.mimic
            if mimic is not None:
                mimic = (str(ren.get(mimic[0], mimic[0])),) + tuple(mimic[1:])
            j = replace(j, name=nm, mimic=mimic)
        out.append(RawJoint(j, nm, r.parent, r.child, r.R, r.p))
    return out


def _where(doc, at, key) -> tuple:
    """(node, key) an error about ``fixed`` entry ``key`` points at."""
    return (at, key) if at is not None else (doc, "fixed")


def _fix(ctx, doc, raw: list) -> tuple:
    """Turn the ``fixed:`` joints into fixed joints at their value (default 0); a mimic of a
    fixed joint is fixed at its own value. The merged bodies then move as one. Returns the
    joints and ``{fixed joint: its value}``."""
    fx = doc.get("fixed") or {}
    at = fx                                   # where errors point: the entry, or the list's line
    if isinstance(fx, list):
        fx, at = {str(n): 0.0 for n in fx}, None
    if not isinstance(fx, dict):
        raise ctx.err("fixed: expected a list of joint names or a mapping {joint: value}", doc,
                      "fixed")
    from .yaml_robot import _num
    by = {r.name: r for r in raw if r.joint is not None}
    expanded: dict = {}
    for n, v in fx.items():
        if isinstance(n, str) and any(c in n for c in "*?[") and n not in by:
            # a pattern, as `joints:` takes them: every movable joint it matches (a mimic follows
            # its leader), in the URDF's order
            hits = [m for m in by if fnmatch.fnmatchcase(m, n) and not by[m].joint.mimic]
            if not hits:
                raise ctx.err(f"fixed: pattern {n!r} matches no movable joint of the URDF"
                              f"{did_you_mean(n.replace('*', ''), list(by))}",
                              *_where(doc, at, n))
            for m in hits:
                expanded.setdefault(m, (v, n))
        else:
            expanded[n] = (v, n)
    values = {}
    for n, (v, key) in expanded.items():
        if n not in by:
            raise ctx.err(f"fixed: no movable joint {n!r} in the URDF"
                          f"{did_you_mean(str(n), list(by))}", *_where(doc, at, n))
        j = by[n].joint
        if j.mimic:
            raise ctx.err(f"fixed: {n!r} is a mimic of {j.mimic[0]!r}; fix {j.mimic[0]!r}",
                          *_where(doc, at, key))
        x = _num(ctx, v, f"fixed.{key}", *_where(doc, at, key))
        if not j.lower - 1e-12 <= x <= j.upper + 1e-12:
            via = f" (matched by {key!r})" if key != n else ""
            raise ctx.err(f"fixed: {n!r}{via} at {x:g} is outside its limits [{j.lower:g}, "
                          f"{j.upper:g}]", *_where(doc, at, key))
        values[n] = x
    for r in raw:
        j = r.joint
        if j is not None and j.mimic and j.mimic[0] in values:
            values[r.name] = values[j.mimic[0]] * float(j.mimic[1]) + float(j.mimic[2])
    out = []
    for r in raw:
        if r.name in values:
            j, x = r.joint, values[r.name]
            # the fixed joint's transform at x: the origin, then the motion about/along the axis
            if j.is_prismatic:
                R, p = r.R, r.p + r.R @ (j.axis * x)
            else:
                R, p = r.R @ axis_angle_matrix(j.axis, x), r.p
            out.append(RawJoint(None, r.name, r.parent, r.child, np.asarray(R), np.asarray(p)))
        else:
            out.append(r)
    return out, values


__all__ = ["load_hardware_file", "derive_rule"]
