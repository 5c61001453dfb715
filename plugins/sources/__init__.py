"""Builtin primary-motion sources.

- ``sine``: a sinusoid per joint (a test signal for graphs and benchmarks).
- ``hold``: hold a fixed pose (the robot's zero pose unless given).
"""
from __future__ import annotations

from secact import hookimpl
from secact.records import NodeType, PortSpec
from secact.msgs import motion_sample_t

from .signals import HoldSource, SineSource

_MOTION = {"motion": PortSpec(motion_sample_t, "primary motion sample per tick")}


@hookimpl
def secact_node_types():
    """The builtin source node types."""
    return [
        NodeType("sine", SineSource, "source", SineSource.SCHEMA, outputs=_MOTION,
                 doc=SineSource.__doc__),
        NodeType("hold", HoldSource, "source", HoldSource.SCHEMA, outputs=_MOTION,
                 doc=HoldSource.__doc__),
    ]
