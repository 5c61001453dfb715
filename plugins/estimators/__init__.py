"""External-force estimators (paper Sec. V): nodes between the driver's measured state and a
technique's ``external`` input.

Node types (kind ``estimator``), both publishing ``external`` (external_force_t: the generalized
external force ``tau_ext``, the located force as one wrench, and a confidence in [0, 1]):

- ``difference_estimator``: the paper's method, from the difference between the measured motion
  and the command the stiff servo tracks (:mod:`.difference`).
- ``momentum_observer``: the generalized-momentum observer on the joint torque sensors
  (:mod:`.momentum`).

Shared behaviour (filter, dead band with hysteresis, localisation) is in :mod:`.common` and
:mod:`.localize`; figures against the emulator's ground truth in :mod:`.evaluate`.
"""
from __future__ import annotations

from secact import hookimpl
from secact.msgs import external_force_t, joint_command_t, joint_state_t
from secact.records import NodeType, PortSpec

from .difference import DifferenceEstimator
from .localize import Located, Localizer
from .momentum import MomentumObserver

_OUT = {"external": PortSpec(external_force_t, "estimated external force: tau_ext, located "
                             "wrench, confidence (to a technique's external input, delay: 1)")}


@hookimpl
def secact_node_types():
    """The estimator node types."""
    return [
        NodeType("difference_estimator", DifferenceEstimator, "estimator",
                 DifferenceEstimator.SCHEMA, doc=DifferenceEstimator.__doc__,
                 inputs={"state": PortSpec(joint_state_t, "measured state (the driver's state)"),
                         "command": PortSpec(joint_command_t, "the command the robot tracks "
                                             "(the driver's robot_command); bind this or "
                                             "reference", optional=True),
                         "reference": PortSpec(joint_state_t, "the technique's sim_state, "
                                               "when the robot command is not on the bus",
                                               optional=True)},
                 outputs=_OUT),
        NodeType("momentum_observer", MomentumObserver, "estimator", MomentumObserver.SCHEMA,
                 doc=MomentumObserver.__doc__,
                 inputs={"state": PortSpec(joint_state_t, "measured state with the joint "
                                           "torque sensors' tau")},
                 outputs=_OUT),
    ]


__all__ = ["DifferenceEstimator", "Located", "Localizer", "MomentumObserver",
           "secact_node_types"]
