"""Code shared by the secondary-action techniques (``sil``, ``ff``, ``eigen``).

Not a registered plugin: the technique plugins import it as ``secact.plugins.technique_common``.
It holds the simulated-robot stage every technique is built on (:class:`SimulatedRobotStage`):
the scaled simulated robot (mass, inertia, gravity), the optional external generalized force,
gain scaling, the joint_command_t sent to the driver and the LoopSpec for the stability check.
"""
from .stage import (COMMON_PARAMS, SimulatedRobotStage, gain_params, gains_from_params, low_gains, match_joints,
                    technique_ports)

__all__ = ["COMMON_PARAMS", "SimulatedRobotStage", "gain_params", "gains_from_params", "low_gains", "match_joints",
           "technique_ports"]
