"""Test-signal sources: a sinusoid per joint, and a held pose."""
from __future__ import annotations

import math

import numpy as np

from secact.msgtools import motion_sample
from secact.node import Node

from .motion import graph_robot

_JOINTS = {"type": "array", "items": {"type": "string"}, "minItems": 1, "x-joints": "items",
           "description": "joint names (default: every joint of the graph's robot)"}


def _joint_names(node: Node) -> list[str]:
    names = node.params.get("joints")
    return list(names) if names else list(node.ctx.robot.joint_names)


class SineSource(Node):
    """A sinusoid on every joint: q = offset + amplitude sin(2 pi f t + phase)."""

    SCHEMA = {
        "type": "object", "additionalProperties": False,
        "properties": {
            "joints": _JOINTS,
            "amplitude": {"type": "number", "default": 0.1, "description": "rad"},
            "frequency_hz": {"type": "number", "exclusiveMinimum": 0, "default": 0.5},
            "offset": {"type": "number", "default": 0.0},
            "phase_step": {"type": "number", "default": 0.0,
                           "description": "phase added per joint, rad"},
        },
    }

    @classmethod
    def validate_params(cls, params, base_dir, defaults):
        """The sinusoid must stay in the ranges of the joints it moves (checked when the
        graph's robot loads): the driver would refuse its commands and hold the robot."""
        model = graph_robot(base_dir, defaults)
        return [] if model is None else _sine_range_errors(params, model)

    def start(self):
        self.names = _joint_names(self)
        n = len(self.names)
        self.phase = np.arange(n) * self.params["phase_step"]

    def tick(self, k, inputs):
        p = self.params
        w = 2 * math.pi * p["frequency_hz"]
        arg = w * self.ctx.time(k) + self.phase
        a = p["amplitude"]
        return {"motion": motion_sample(self.names, p["offset"] + a * np.sin(arg),
                                        a * w * np.cos(arg), -a * w * w * np.sin(arg))}


class HoldSource(Node):
    """Hold a fixed pose: ``pose`` maps joint names to angles (rad); the others hold 0, or,
    where 0 is outside a joint's range (an arm whose zero is folded through itself), a pose
    just inside the nearer end of the range (the rest a motion file's refusal suggests). A
    ``pose`` value beyond a joint's range is refused when the graph loads."""

    SCHEMA = {
        "type": "object", "additionalProperties": False,
        "properties": {
            "joints": _JOINTS,
            "pose": {"type": "object", "additionalProperties": {"type": "number"},
                     "default": {}, "x-joints": "keys"},
        },
    }

    @classmethod
    def validate_params(cls, params, base_dir, defaults):
        """``pose`` may only name listed joints (checked when ``joints`` is given), and its
        values must lie in the joints' ranges (checked when the graph's robot loads)."""
        joints = params.get("joints")
        errors = [] if not joints else [
            (("pose", name), f"joint '{name}' is not in 'joints'")
            for name in params.get("pose", {}) if name not in joints]
        model = None if errors or not params.get("pose") else graph_robot(base_dir, defaults)
        if model is None:
            return errors
        return [(("pose", name), message) for name, message in
                _pose_range_errors(params["pose"], model)]

    def primary_poses(self, n):
        """The held pose (one row in the robot's joint order), for the stability check."""
        if self.ctx._robot_loader is None:
            return None
        robot = self.ctx.robot
        return np.array([held_pose(self.params["pose"], robot, robot.joint_names)])

    def start(self):
        self.names = _joint_names(self)
        unknown = [j for j in self.params["pose"] if j not in self.names]
        if unknown:
            raise ValueError(f"pose names unknown joint(s) {unknown}")
        robot = self.ctx.robot if self.ctx._robot_loader is not None else None
        self.msg = motion_sample(self.names, held_pose(self.params["pose"], robot, self.names))

    def tick(self, k, inputs):
        return {"motion": self.msg}


def held_pose(pose: dict, robot, names) -> np.ndarray:
    """The hold source's pose over ``names``: ``pose``'s values, else 0 moved inside the
    joint's range of ``robot`` (when given) as a motion file's rest is suggested."""
    from .motion import pose_inside
    out = []
    index = {n: i for i, n in enumerate(robot.joint_names)} if robot is not None else {}
    for name in names:
        if name in pose:
            out.append(float(pose[name]))
            continue
        i = index.get(name)
        if i is None or robot.lower[i] <= 0.0 <= robot.upper[i]:
            out.append(0.0)
        else:
            out.append(pose_inside(0.0, float(robot.lower[i]), float(robot.upper[i])))
    return np.array(out)


def _pose_range_errors(pose: dict, model) -> list:
    """``[(joint, message)]`` for ``pose`` values beyond the joints' ranges (by more than a
    motion file's tolerance), with the pose to use instead."""
    from .motion import LIMIT_TOLERANCE, LIMIT_TOLERANCE_M, pose_inside
    index = {n: i for i, n in enumerate(model.joint_names)}
    errors = []
    for name, v in pose.items():
        i = index.get(name)
        if i is None:
            continue   # an unknown joint is reported by the joint-name check
        lo, hi = float(model.lower[i]), float(model.upper[i])
        prismatic = model.joints[i].is_prismatic
        tol = LIMIT_TOLERANCE_M if prismatic else LIMIT_TOLERANCE
        if lo - tol <= v <= hi + tol:
            continue
        if prismatic:
            errors.append((name, f"{name} = {v:g} m is outside its range [{lo:.4g}, {hi:.4g}] "
                                 f"m: hold it inside, e.g. {name}: {pose_inside(v, lo, hi):.4g}"))
            continue
        hint = ""
        if abs(v) > 2 * math.pi and lo <= math.radians(v) <= hi:
            hint = f"; as degrees it fits: {math.radians(v):.4g} rad (a pose is in radians)"
        errors.append((name, f"{name} = {v:g} rad ({math.degrees(v):.4g} deg) is outside its "
                             f"range [{lo:.4g}, {hi:.4g}] rad: hold it inside, e.g. "
                             f"{name}: {pose_inside(v, lo, hi):.4g}{hint}"))
    return errors


#: A test signal beyond a joint's range by more than this (rad: the robot driver's default
#: reject margin) would have every such command refused and the robot held; less is clamped.
SINE_REJECT = 0.2


def _sine_range_errors(params: dict, model) -> list:
    """``[(key path, message)]`` when ``offset +- amplitude`` leaves a moved joint's range by
    more than :data:`SINE_REJECT`, naming the joints and those it fits."""
    offset = float(params.get("offset", 0.0))
    a = abs(float(params.get("amplitude", 0.1)))
    index = {n: i for i, n in enumerate(model.joint_names)}
    names = [n for n in (params.get("joints") or model.joint_names) if n in index]
    bad, fits = [], []
    for name in names:
        i = index[name]
        lo, hi = float(model.lower[i]), float(model.upper[i])
        if offset - a < lo - SINE_REJECT or offset + a > hi + SINE_REJECT:
            bad.append(f"{name} [{lo:.4g}, {hi:.4g}]")
        else:
            fits.append(name)
    if not bad:
        return []
    shown = ", ".join(bad[:5]) + (f" and {len(bad) - 5} more" if len(bad) > 5 else "")
    hint = (f"; list the joints to move under joints: (these {len(fits)} fit: "
            f"{', '.join(fits[:6])}{', ...' if len(fits) > 6 else ''})" if fits else
            "; give a smaller amplitude or an offset inside the ranges")
    return [(("amplitude",), f"offset {offset:g} +- amplitude {a:g} rad leaves the range of "
                            f"{len(bad)} joint(s) by more than {SINE_REJECT:g} rad: {shown} (the "
                            f"driver would refuse the commands and hold the robot){hint}")]
