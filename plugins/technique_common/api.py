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
API_VERSION = (1, 1)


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
    schema = {"type": "object", "additionalProperties": False,
              "properties": {**(properties or {}),
                             **(gain_params(default_fraction) if gains else {}),
                             **COMMON_PARAMS}}
    if required:
        schema["required"] = list(required)
    return schema


def technique_node_type(name: str, cls: type, *, schema: Mapping[str, Any] | None = None,
                        extra_inputs: Mapping[str, PortSpec] | None = None,
                        doc: str | None = None) -> NodeType:
    """The :class:`secact.records.NodeType` of a technique: kind ``technique``, the stage's ports
    (:func:`technique_ports`, plus ``extra_inputs``), ``schema`` (default ``cls.SCHEMA``) and
    ``doc`` (default the class docstring)."""
    inputs, outputs = technique_ports(extra_inputs)
    return NodeType(name, cls, "technique", schema if schema is not None else cls.SCHEMA,
                    inputs=inputs, outputs=outputs, doc=doc if doc is not None else (cls.__doc__ or ""))
