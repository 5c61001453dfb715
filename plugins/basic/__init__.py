"""Builtin utility nodes.

- ``lowpass``: a first-order low-pass filter on a primary motion (a processing stage).
- ``npz_sink``: collects joint data from its inputs and writes them to a ``.npz`` file.
"""
from __future__ import annotations

from secact import hookimpl
from secact.msgs import external_force_t, joint_command_t, joint_state_t, motion_sample_t
from secact.records import NodeType, PortSpec

from .lowpass import LowPass
from .npz_sink import NpzSink


@hookimpl
def secact_node_types():
    """The builtin utility node types."""
    motion = PortSpec(motion_sample_t, "primary motion")
    return [
        NodeType("lowpass", LowPass, "filter", LowPass.SCHEMA, inputs={"motion": motion},
                 outputs={"motion": motion}, doc=LowPass.__doc__),
        NodeType("npz_sink", NpzSink, "sink", NpzSink.SCHEMA, doc=NpzSink.__doc__, inputs={
            "motion": PortSpec(motion_sample_t, "a primary motion", optional=True),
            "state": PortSpec(joint_state_t, "a joint state", optional=True),
            "command": PortSpec(joint_command_t, "a joint command", optional=True),
            "external": PortSpec(external_force_t, "an external force", optional=True),
        }),
    ]
