"""Eigenphysics secondary-action technique plugin (node type ``eigen``)."""
from __future__ import annotations

from secact import hookimpl
from secact.records import NodeType
from secact.plugins.technique_common import technique_ports

from .projection import EigenBasis, analyse, choose_split, project
from .technique import EigenTechnique


@hookimpl
def secact_node_types():
    """The ``eigen`` technique node type."""
    inputs, outputs = technique_ports()
    return [NodeType("eigen", EigenTechnique, "technique", EigenTechnique.SCHEMA, inputs=inputs,
                     outputs=outputs, doc=EigenTechnique.__doc__)]


__all__ = ["EigenBasis", "analyse", "choose_split", "project", "secact_node_types"]
