"""A third-party secact plugin, written from the public API only: a node that scales q."""
from secact import hookimpl
from secact.msgs import motion_sample_t
from secact.msgtools import arrays, motion_sample
from secact.node import Node
from secact.records import NodeType, PortSpec


class Scale(Node):
    """Multiply q, qd and qdd of a motion by ``factor``."""

    def tick(self, k, inputs):
        m = inputs["motion"]
        q, qd, qdd = arrays(m, "q", "qd", "qdd")
        f = self.params["factor"]
        return {"motion": motion_sample(m.names, f * q, f * qd, f * qdd)}


@hookimpl
def secact_node_types():
    """Contribute the ``scale`` node type."""
    port = PortSpec(motion_sample_t, "a motion")
    schema = {"type": "object", "additionalProperties": False,
              "properties": {"factor": {"type": "number", "default": 2.0}}}
    return [NodeType("scale", Scale, "filter", schema, inputs={"motion": port},
                     outputs={"motion": port}, doc=Scale.__doc__)]
