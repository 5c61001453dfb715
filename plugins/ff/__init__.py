"""F&F secondary-action technique plugin (node type ``ff``)."""
from __future__ import annotations

from secact import hookimpl
from secact.msgs import joint_state_t
from secact.records import NodeType, PortSpec
from secact.plugins.technique_common import technique_ports

from .technique import FfTechnique


@hookimpl
def secact_node_types():
    """The ``ff`` technique node type."""
    inputs, outputs = technique_ports({"torque": PortSpec(
        joint_state_t, "feedforward torques (tau) for feedforward: channel", optional=True)})
    return [NodeType("ff", FfTechnique, "technique", FfTechnique.SCHEMA, inputs=inputs,
                     outputs=outputs, doc=FfTechnique.__doc__)]
