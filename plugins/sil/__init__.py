"""SIL secondary-action technique plugin (node type ``sil``)."""
from __future__ import annotations

from secact import hookimpl
from secact.records import NodeType
from secact.plugins.technique_common import technique_ports

from .technique import SilTechnique


@hookimpl
def secact_node_types():
    """The ``sil`` technique node type."""
    inputs, outputs = technique_ports()
    return [NodeType("sil", SilTechnique, "technique", SilTechnique.SCHEMA, inputs=inputs,
                     outputs=outputs, doc=SilTechnique.__doc__)]
