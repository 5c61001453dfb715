"""Scripted external pushes for the robot emulator.

A push is a force of a given peak magnitude along a world-frame direction, applied at a point
of a link (link frame) from ``start`` for ``duration`` seconds with a time ``profile``:

- ``step``: the full force for the whole duration;
- ``half_sine``: ``force * sin(pi * s)`` with ``s`` the elapsed fraction (a hand push);
- ``ramp``: rises linearly from 0 to ``force`` over the duration, then is released.

Pushes come from a graph's emulator ``params.pushes`` list or from a YAML file whose top level
holds a ``pushes:`` list of the same entries (``configs/pushes/*.yaml``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import jsonschema
import numpy as np

from secact.errors import ConfigError
from secact.yamlsrc import bad_values, read_text, safe_load

PROFILES = ("step", "half_sine", "ramp")

#: JSON schema of one push entry (graph params and push files).
PUSH_SCHEMA = {
    "type": "object", "additionalProperties": False,
    "required": ["link", "force", "direction", "start", "duration"],
    "properties": {
        "name": {"type": "string", "description": "label for reports"},
        "link": {"type": "string", "description": "link the force acts on (merged links ok)"},
        "point": {"type": "array", "items": {"type": "number", "minimum": -100, "maximum": 100},
                  "minItems": 3, "maxItems": 3,
                  "default": [0.0, 0.0, 0.0], "description": "application point, link frame, m"},
        "direction": {"type": "array", "items": {"type": "number", "minimum": -1e6,
                                                  "maximum": 1e6}, "minItems": 3,
                      "maxItems": 3, "description": "world frame; normalised"},
        "force": {"type": "number", "minimum": 0, "maximum": 1e5,
                  "description": "peak magnitude, N"},
        "start": {"type": "number", "minimum": 0, "maximum": 86400,
                  "description": "graph time, s"},
        "duration": {"type": "number", "exclusiveMinimum": 0, "maximum": 86400,
                     "description": "s"},
        "profile": {"enum": list(PROFILES), "default": "half_sine"},
    },
}

#: JSON schema of a push file.
PUSH_FILE_SCHEMA = {
    "type": "object", "additionalProperties": False, "required": ["pushes"],
    "properties": {"description": {"type": "string"},
                   "pushes": {"type": "array", "items": PUSH_SCHEMA}},
}


@dataclass(frozen=True)
class Push:
    """One scripted push (see the module docstring for the fields and profiles)."""

    link: str
    point: tuple
    direction: tuple
    force: float
    start: float
    duration: float
    profile: str = "half_sine"
    name: str = ""

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], index: int = 0) -> "Push":
        """A push from a (schema-valid) mapping; the direction is normalised."""
        direction = np.asarray(d["direction"], dtype=float)
        norm = float(np.linalg.norm(direction))
        if not norm > 1e-12:
            raise ValueError(f"push {index}: direction {list(d['direction'])} has zero length")
        return cls(link=str(d["link"]), point=tuple(float(v) for v in d.get("point", (0, 0, 0))),
                   direction=tuple((direction / norm).tolist()), force=float(d["force"]),
                   start=float(d["start"]), duration=float(d["duration"]),
                   profile=str(d.get("profile", "half_sine")),
                   name=str(d.get("name") or f"push{index}"))

    @property
    def end(self) -> float:
        """Time the push ends, s."""
        return self.start + self.duration

    def magnitude(self, t: float) -> float:
        """Force magnitude at graph time ``t`` (0 outside the push)."""
        if t < self.start or t >= self.end:
            return 0.0
        s = (t - self.start) / self.duration
        if self.profile == "step":
            return self.force
        if self.profile == "ramp":
            return self.force * s
        return self.force * math.sin(math.pi * s)

    def force_vector(self, t: float) -> np.ndarray:
        """World-frame force at graph time ``t``, N."""
        return self.magnitude(t) * np.asarray(self.direction)


def push_errors(entries: Any, where: Sequence = ()) -> list[tuple[tuple, str]]:
    """Schema errors of a list of push entries as ``(subpath, message)`` pairs."""
    errors = []
    validator = jsonschema.Draft202012Validator({"type": "array", "items": PUSH_SCHEMA})
    for err in validator.iter_errors(entries):
        errors.append((tuple(where) + tuple(err.path), err.message))
    if not errors:
        for i, e in enumerate(entries):
            if not np.linalg.norm(np.asarray(e["direction"], dtype=float)) > 1e-12:
                errors.append((tuple(where) + (i, "direction"), "direction has zero length"))
    return errors


def load_push_file(path: str | Path) -> list[dict]:
    """The raw push entries of a push file; raises ``ValueError`` naming the file and entry.

    The message never quotes the file (a wrong file, e.g. /etc/passwd, stays private)."""
    path = Path(path)
    try:
        data = safe_load(read_text(path, "push file"), str(path))
    except ConfigError as exc:
        raise ValueError(str(exc)) from None
    if not isinstance(data, dict) or "pushes" not in data:
        raise ValueError(f"{path}: not a push file: expected a mapping with a 'pushes:' list")
    for where, why in bad_values(data):
        # (a schema bound never rejects NaN: every comparison with it is false)
        raise ValueError(f"{path}: {'.'.join(map(str, where)) or '<top>'}: {why}")
    validator = jsonschema.Draft202012Validator(PUSH_FILE_SCHEMA)
    errs = sorted(validator.iter_errors(data), key=lambda e: list(map(str, e.path)))
    if errs:
        e = errs[0]
        loc = ".".join(str(p) for p in e.path) or "<top>"
        what = e.message if e.validator in ("required", "additionalProperties", "enum") \
            and len(e.message) < 200 else f"fails '{e.validator}' of the push schema"
        if e.validator in ("minimum", "maximum", "exclusiveMinimum", "type", "minItems",
                           "maxItems"):
            what = f"must satisfy {e.validator} {e.validator_value!r}"
        raise ValueError(f"{path}: {loc}: {what}")
    return list(data["pushes"])


def build_pushes(entries: Iterable[Mapping[str, Any]]) -> list[Push]:
    """:class:`Push` objects from raw entries."""
    return [Push.from_dict(e, i) for i, e in enumerate(entries)]
