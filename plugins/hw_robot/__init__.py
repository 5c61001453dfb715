"""Robot hardware plugin, for any robot the robot file describes: the robot protocol, the
driver node and a realistic emulator.

Node types:

- ``robot_driver`` (driver): the only node that talks to the robot; limits, rate limiting,
  start-up ramp, watchdog and e-stop (:mod:`.driver`).
- ``robot_emulator`` (emulator): the robot's hardware behind the same protocol, simulated with the
  hardware's gains, rotor inertia, friction, saturation, sensor quantisation and noise, plus
  scripted pushes and their ground truth (:mod:`.emulator`).
- ``robot_command_script`` (source) and ``robot_estop_switch`` (source): bring-up sources that
  inject faults and press the e-stop (:mod:`.bringup`).

The protocol is documented in this folder's ``README.md``.
"""
from __future__ import annotations

from secact import hookimpl
from secact.msgs import (external_force_t, joint_command_t, joint_state_t, motion_sample_t,
                         node_status_t)
from secact.records import NodeType, PortSpec

from .bringup import CommandScript, EStopSwitch
from .driver import RobotDriver
from .emulator import RobotEmulator
from .limiter import JointLimiter
from .protocol import COMMAND_CHANNEL, ESTOP_CHANNEL, STATE_CHANNEL, TRUTH_CHANNEL
from .pushes import Push, build_pushes, load_push_file


@hookimpl
def secact_node_types():
    """The robot-agnostic hardware node types."""
    return [
        NodeType("robot_driver", RobotDriver, "driver", RobotDriver.SCHEMA, doc=RobotDriver.__doc__,
                 inputs={
                     "command": PortSpec(joint_command_t, "joint command from the technique "
                                         "(bind this or 'motion')", optional=True, every=True),
                     "motion": PortSpec(motion_sample_t, "primary motion sample, used as a "
                                        "command (bind this or 'command')", optional=True),
                     "robot_state": PortSpec(joint_state_t, "measured state from the robot "
                                             "(e.g. ROBOT_STATE)"),
                     "estop": PortSpec(node_status_t, "e-stop: state HELD or FAULT = engaged "
                                       "(e.g. ROBOT_ESTOP)", optional=True),
                 },
                 outputs={
                     "robot_command": PortSpec(joint_command_t, "limited command to the robot "
                                               "(e.g. ROBOT_COMMAND)"),
                     "state": PortSpec(joint_state_t, "measured state republished into the "
                                       "graph"),
                 }),
        NodeType("robot_emulator", RobotEmulator, "emulator", RobotEmulator.SCHEMA,
                 doc=RobotEmulator.__doc__,
                 inputs={"command": PortSpec(joint_command_t, "robot command (e.g. ROBOT_COMMAND); "
                                             "bind with delay: 1")},
                 outputs={"state": PortSpec(joint_state_t, "sensor sample (e.g. ROBOT_STATE)"),
                          "truth": PortSpec(external_force_t, "ground truth of the applied "
                                            "push (e.g. ROBOT_PUSH_TRUTH)")}),
        NodeType("robot_command_script", CommandScript, "source", CommandScript.SCHEMA,
                 doc=CommandScript.__doc__,
                 outputs={"command": PortSpec(joint_command_t, "scripted joint command")}),
        NodeType("robot_estop_switch", EStopSwitch, "source", EStopSwitch.SCHEMA,
                 doc=EStopSwitch.__doc__,
                 outputs={"estop": PortSpec(node_status_t, "e-stop state")}),
    ]


__all__ = ["COMMAND_CHANNEL", "ESTOP_CHANNEL", "STATE_CHANNEL", "TRUTH_CHANNEL", "CommandScript",
           "EStopSwitch", "JointLimiter", "Push", "RobotDriver", "RobotEmulator", "build_pushes",
           "load_push_file", "secact_node_types"]
