"""Helpers that make a technique node type from a :class:`SimulatedRobotStage` subclass, and
the version of this library's API."""
from __future__ import annotations

from typing import Any, Mapping, Sequence

from secact.records import NodeType, PortSpec

from .stage import COMMON_PARAMS, gain_params, technique_ports

#: Version of the technique API (:mod:`secact.plugins.technique_common`): ``(major, minor)``.
#: A minor release only adds (params, hooks with defaults, helpers); anything that could break a
#: subclass written against ``(major, *)`` raises the major. Check it with :func:`require_api`.
#: 1.1: ``trajectory_samples``, ``SimulatedRobotStage.motion_rows`` / ``motion_row`` and the
#: tick argument of ``motion_arrays`` (a known trajectory's samples recognised per tick).
#: 1.2: ``ControlOutputError`` (what ``control()`` returned, named by joint and tick); own params
#: or extra inputs that shadow the stage's, and a class that is no stage, refused at load.
API_VERSION = (1, 2)


class TechniqueApiError(ImportError):
    """The installed secact's technique API is not the one a technique was written for."""


def require_api(major: int, minor: int = 0) -> None:
    """Raise :class:`TechniqueApiError` unless this API is ``major.x`` with ``x >= minor``; call
    it at the top of a technique module so that a mismatch fails at import with a clear line
    (the host reports the file and line) instead of deep inside a run."""
    have = API_VERSION
    if have[0] != major or have[1] < minor:
        raise TechniqueApiError(f"this technique needs secact's technique API {major}.{minor} or "
                                f"a later {major}.x; the installed secact has "
                                f"{have[0]}.{have[1]}")


def technique_schema(properties: Mapping[str, Any] | None = None, required: Sequence[str] = (),
                     *, gains: bool = True, default_fraction: float = 0.005) -> dict:
    """The params schema of a technique: its own ``properties`` (and ``required`` names), the
    low-gain feedback params when ``gains`` (:func:`gain_params`: ``gain_fraction`` defaulting to
    ``default_fraction``, ``kd_rule``, ``kd_fraction``, ``gain_overrides``, absolute ``kp`` /
    ``kd``: what ``secact tune`` prints), and the stage's params every technique accepts
    (:data:`COMMON_PARAMS`: scaling, virtual objects, limits, ``motion`` ...).
    ``additionalProperties`` is false, so a misspelled key gets a did-you-mean."""
    shared = {**(gain_params(default_fraction) if gains else {}), **COMMON_PARAMS}
    taken = sorted(set(properties or {}) & set(shared))
    if taken:
        # (merged, the shared one would silently win: a technique's own 'friction' number
        # vanished behind the common 'friction' switch)
        raise ValueError(f"param(s) {', '.join(map(repr, taken))} of the technique's own "
                         f"properties are common technique params (see COMMON_PARAMS and "
                         f"gain_params); name yours otherwise, or drop it to use the common one")
    schema = {"type": "object", "additionalProperties": False,
              "properties": {**(properties or {}), **shared}}
    if required:
        schema["required"] = list(required)
    return schema


def technique_node_type(name: str, cls: type, *, schema: Mapping[str, Any] | None = None,
                        extra_inputs: Mapping[str, PortSpec] | None = None,
                        doc: str | None = None) -> NodeType:
    """The :class:`secact.records.NodeType` of a technique: kind ``technique``, the stage's ports
    (:func:`technique_ports`, plus ``extra_inputs``), ``schema`` (default ``cls.SCHEMA``) and
    ``doc`` (default the class docstring)."""
    from .stage import SimulatedRobotStage
    if not (isinstance(cls, type) and issubclass(cls, SimulatedRobotStage)):
        raise TypeError(f"technique_node_type({name!r}, {getattr(cls, '__name__', cls)!r}): the "
                        f"class must be a subclass of SimulatedRobotStage (from "
                        f"secact.plugins.technique_common); a plain Node is registered with "
                        f"secact.records.NodeType instead")
    if schema is None and not hasattr(cls, "SCHEMA"):
        raise TypeError(f"technique_node_type({name!r}, {cls.__name__}): give schema=..., or "
                        f"set {cls.__name__}.SCHEMA (technique_schema(...) makes one)")
    inputs, outputs = technique_ports(extra_inputs)
    return NodeType(name, cls, "technique", schema if schema is not None else cls.SCHEMA,
                    inputs=inputs, outputs=outputs, doc=doc if doc is not None else (cls.__doc__ or ""))
