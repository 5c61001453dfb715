"""The technique API: the simulated-robot stage every secondary-action technique is built on.

A supported, versioned library (:data:`API_VERSION`, :func:`require_api`), not a registered
plugin: the builtin techniques (``sil``, ``ff``, ``eigen``) and third-party ones subclass
:class:`SimulatedRobotStage` the same way and use only the names exported here. The stage owns
the scaled simulated robot (mass, inertia, gravity, rotor inertia, friction), the optional
external generalized force, virtual objects, joint-limit springs, the joint_command_t sent to
the driver and the LoopSpec of the stability check; a technique decides which joints are
actuated, with which gains and which feedforward. See "Write a technique" in docs/plugins.md.
"""
from .api import (API_VERSION, TechniqueApiError, require_api, technique_node_type,
                  technique_schema)
from .stage import (COMMON_PARAMS, ControlOutputError, SimulatedRobotStage, gain_params,
                    gains_from_params, low_gains, joint_values, match_joints, technique_ports,
                    trajectory_samples)

__all__ = ["API_VERSION", "COMMON_PARAMS", "ControlOutputError", "SimulatedRobotStage",
           "TechniqueApiError",
           "gain_params", "gains_from_params", "joint_values", "low_gains", "match_joints", "require_api",
           "technique_node_type", "technique_ports", "technique_schema", "trajectory_samples"]
