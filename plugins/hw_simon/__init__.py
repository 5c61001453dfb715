"""SIMON hardware plugin: the robot protocol, the driver node and a realistic emulator.

Node types:

- ``simon_driver`` (driver): the only node that talks to the robot; limits, rate limiting,
  start-up ramp, watchdog and e-stop (:mod:`.driver`).
- ``simon_emulator`` (emulator): SIMON's hardware behind the same protocol, simulated with the
  hardware's gains, rotor inertia, friction, saturation, sensor quantisation and noise, plus
  scripted pushes and their ground truth (:mod:`.emulator`).
- ``simon_command_script`` (source) and ``simon_estop_switch`` (source): bring-up sources that
  inject faults and press the e-stop (:mod:`.bringup`).

The protocol is documented in this folder's ``README.md``.
"""
from __future__ import annotations

from secact import hookimpl
from secact.msgs import (external_force_t, joint_command_t, joint_state_t, motion_sample_t,
                         node_status_t)
from secact.records import NodeType, PortSpec

from .bringup import CommandScript, EStopSwitch
from .driver import SimonDriver
from .emulator import SimonEmulator
from .limiter import JointLimiter
from .protocol import COMMAND_CHANNEL, ESTOP_CHANNEL, STATE_CHANNEL, TRUTH_CHANNEL
from .pushes import Push, build_pushes, load_push_file


@hookimpl
def secact_node_types():
    """The SIMON node types."""
    return [
        NodeType("simon_driver", SimonDriver, "driver", SimonDriver.SCHEMA, doc=SimonDriver.__doc__,
                 inputs={
                     "command": PortSpec(joint_command_t, "joint command from the technique "
                                         "(bind this or 'motion')", optional=True),
                     "motion": PortSpec(motion_sample_t, "primary motion sample, used as a "
                                        "command (bind this or 'command')", optional=True),
                     "robot_state": PortSpec(joint_state_t, "measured state from the robot "
                                             "(SIMON_STATE)"),
                     "estop": PortSpec(node_status_t, "e-stop: state HELD or FAULT = engaged "
                                       "(SIMON_ESTOP)", optional=True),
                 },
                 outputs={
                     "robot_command": PortSpec(joint_command_t, "limited command to the robot "
                                               "(SIMON_COMMAND)"),
                     "state": PortSpec(joint_state_t, "measured state republished into the "
                                       "graph"),
                 }),
        NodeType("simon_emulator", SimonEmulator, "emulator", SimonEmulator.SCHEMA,
                 doc=SimonEmulator.__doc__,
                 inputs={"command": PortSpec(joint_command_t, "robot command (SIMON_COMMAND); "
                                             "bind with delay: 1")},
                 outputs={"state": PortSpec(joint_state_t, "sensor sample (SIMON_STATE)"),
                          "truth": PortSpec(external_force_t, "ground truth of the applied "
                                            "push (SIMON_PUSH_TRUTH)")}),
        NodeType("simon_command_script", CommandScript, "source", CommandScript.SCHEMA,
                 doc=CommandScript.__doc__,
                 outputs={"command": PortSpec(joint_command_t, "scripted joint command")}),
        NodeType("simon_estop_switch", EStopSwitch, "source", EStopSwitch.SCHEMA,
                 doc=EStopSwitch.__doc__,
                 outputs={"estop": PortSpec(node_status_t, "e-stop state")}),
    ]


__all__ = ["COMMAND_CHANNEL", "ESTOP_CHANNEL", "STATE_CHANNEL", "TRUTH_CHANNEL", "CommandScript",
           "EStopSwitch", "JointLimiter", "Push", "SimonDriver", "SimonEmulator", "build_pushes",
           "load_push_file", "secact_node_types"]
