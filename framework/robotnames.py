"""Validation of node params against the graph's robot: joint and link names, and the robot data
a node type needs. Generic, so a third party's node types get it by annotating their schema.

Schema annotations (on any sub-schema of a node type's ``params_schema``):

* ``"x-joints": "items"``: an array whose strings are joint names or fnmatch patterns
  (``"left_*"``); ``"keys"``: an object whose keys are; ``"values"``: an object whose values are.
* ``"x-links": "items" | "keys" | "values"``: the same for link names (merged links included).

A name that is not the robot's, or a pattern that matches nothing, or a name an ``items`` list
holds twice, is a validation error at its key path with a did-you-mean (exit 2), instead of a
failure when the node starts.

A node class may also declare ``ROBOT_NEEDS``: names of per-joint robot-model arrays that must
be finite and positive for every joint (e.g. ``("velocity_limit", "acceleration_limit")`` for a
driver that rate-limits, ``("hw_kp",)`` for an emulated servo); a joint without one is a
validation error naming the joint.
"""
from __future__ import annotations

import math
import os
from typing import Any, Mapping

import numpy as np

from .errors import did_you_mean
from .namematch import select

_ANNOTATIONS = {"x-joints": "joint", "x-links": "link"}
_PATTERN_CHARS = "*?["

#: How to tell the user where each ROBOT_NEEDS quantity comes from.
_NEED_HINTS = {
    "velocity_limit": "limits.velocity in the robot file (URDF <limit velocity>)",
    "acceleration_limit": "limits.acceleration in the robot file, or an effort limit to derive "
                          "it from",
    "effort_limit": "limits.effort in the robot file (URDF <limit effort>)",
    "hw_kp": "hardware.kp in the robot file",
    "hw_kd": "hardware.kd in the robot file",
}

_cache: dict = {}


def load_graph_robot(path) -> tuple:
    """``(model, None)`` or ``(None, message)`` for the robot file ``path`` (cached by path and
    modification time: a graph's nodes all ask for the same robot)."""
    from .model import RobotModelError, load_robot
    p = os.fspath(path)
    try:
        key = (os.path.abspath(p), os.stat(p).st_mtime_ns)
    except OSError as exc:
        return None, f"robot file {p}: {exc.strerror}"
    if key not in _cache:
        try:
            _cache[key] = (load_robot(p, derive=True), None)
        except RobotModelError as exc:
            _cache[key] = (None, str(exc))
    return _cache[key]


def _check(name: str, kind: str, model) -> str | None:
    choices = model.joint_names if kind == "joint" else list(model.frames)
    if not isinstance(name, str):
        return None   # the JSON schema reports a wrong type
    if name in choices:
        return None
    if any(c in name for c in _PATTERN_CHARS):
        if select(name, choices):
            return None
        return (f"pattern '{name}' matches no {kind} of robot '{model.name}'"
                f"{did_you_mean(name, choices)}")
    return f"'{name}' is not a {kind} of robot '{model.name}'{did_you_mean(name, choices)}"


def _fits(schema: Mapping, value: Any) -> bool:
    t = schema.get("type")
    if t is None:
        return True
    types = t if isinstance(t, list) else [t]
    py = {"object": dict, "array": list, "string": str, "number": (int, float),
          "integer": int, "boolean": bool, "null": type(None)}
    return any(isinstance(value, py.get(x, object)) for x in types)


def name_errors(schema: Mapping, value: Any, model, path: tuple = ()) -> list:
    """``[(key path, message)]`` for every annotated joint/link name in ``value`` (node params)
    that ``model`` lacks; see the module docstring."""
    if not isinstance(schema, Mapping):
        return []
    out = []
    for ann, kind in _ANNOTATIONS.items():
        where = schema.get(ann)
        if where == "items" and isinstance(value, list):
            out += [(path + (i,), m) for i, v in enumerate(value) if (m := _check(v, kind, model))]
            # a name listed twice: a joint list the driver refuses every tick (its commands
            # name a joint twice), found only at run time
            seen: dict = {}
            for i, v in enumerate(value):
                if isinstance(v, str) and v in seen:
                    out.append((path + (i,), f"{kind} '{v}' listed twice (at [{seen[v]}] and "
                                             f"[{i}])"))
                seen.setdefault(v, i)
        elif where == "keys" and isinstance(value, dict):
            out += [(path + (k,), m) for k in value if (m := _check(k, kind, model))]
        elif where == "values" and isinstance(value, dict):
            out += [(path + (k,), m) for k, v in value.items() if (m := _check(v, kind, model))]
    for key in ("oneOf", "anyOf", "allOf"):
        for sub in schema.get(key, ()):
            if _fits(sub, value):
                out += [e for e in name_errors(sub, value, model, path) if e not in out]
    if isinstance(value, dict):
        props = schema.get("properties", {})
        extra = schema.get("additionalProperties")
        for k, v in value.items():
            sub = props.get(k, extra if isinstance(extra, Mapping) else None)
            if sub is not None:
                out += name_errors(sub, v, model, path + (k,))
    elif isinstance(value, list) and isinstance(schema.get("items"), Mapping):
        for i, v in enumerate(value):
            out += name_errors(schema["items"], v, model, path + (i,))
    return out


def needs_errors(node_cls, model) -> list:
    """Messages for the ``ROBOT_NEEDS`` of ``node_cls`` that ``model`` does not meet (a value
    that is missing: infinite, zero or negative)."""
    out = []
    for need in getattr(node_cls, "ROBOT_NEEDS", ()) or ():
        arr = np.asarray(getattr(model, need), dtype=float)
        none = [n for n, v in zip(model.joint_names, arr) if math.isinf(v) or math.isnan(v)]
        zero = [f"{n} ({v:g})" for n, v in zip(model.joint_names, arr)
                if math.isfinite(v) and v <= 0]
        if none or zero:
            what = need.replace("_", " ").replace("hw ", "hardware ")
            art = "an" if what[0] in "aeiou" else "a"
            has = "; ".join(part for part in (
                f"has none for {', '.join(none)}" if none else "",
                f"has {'a zero or negative one' if len(zero) == 1 else 'zero or negative ones'} "
                f"for {', '.join(zero)}" if zero else "") if part)
            out.append(f"needs {art} {what} for every joint; robot '{model.name}' "
                       f"({model.source}) {has}: give {_NEED_HINTS.get(need, need)}")
    return out


def node_robot_errors(node_type, params: Mapping, robot_path) -> list:
    """All robot checks of one node: ``[(key path relative to the node, message)]``; nothing
    when the graph has no robot, and nothing but the robot's own error when it cannot load (the
    caller reports that once)."""
    if robot_path is None:
        return []
    model, problem = load_graph_robot(robot_path)
    if model is None:
        return []
    errs = [(("params",) + p, m) for p, m in name_errors(node_type.params_schema, params, model)]
    errs += [(("type",), f"node type '{node_type.name}' {m}")
             for m in needs_errors(node_type.cls, model)]
    return errs
