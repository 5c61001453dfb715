"""Backend-neutral robot model: links, joints, per-joint hardware properties, loaders.

>>> from secact.model import load_robot
>>> model = load_robot("configs/robots/simon.yaml")   # or a .urdf
>>> model.dof, model.joint_names[:2]
(16, ['torso_yaw', 'torso_pitch'])
"""
from __future__ import annotations

import os

from .derive import DeriveRule, derive_hardware, warn_derived, warn_placeholder_limits
from .errors import RobotModelError
from .kinematics import Kinematics
from .robot import (JOINT_TYPES, Joint, JointHardware, Link, RawJoint, RobotModel, axis_angle_matrix, build_model,
                    combine_inertial, matrix_to_rpy, rpy_to_matrix)
from .urdf_robot import load_urdf
from .yaml_robot import load_yaml_robot


def load_robot(path, derive: bool = False) -> RobotModel:
    """Load a robot file, dispatching on the extension: ``.yaml``/``.yml`` (secact robot file,
    possibly referencing a URDF, whose missing hardware data is derived by its rules) or
    ``.urdf``: the bare URDF (zero gains, no acceleration limits), or with ``derive=True`` (how
    a graph's robot is loaded) with gains and acceleration limits derived by
    :mod:`secact.model.derive` and one warning. Raises :class:`RobotModelError` naming the file."""
    path = os.fspath(path)
    ext = os.path.splitext(path)[1].lower()
    if ext in (".yaml", ".yml"):
        return load_yaml_robot(path)
    if ext == ".urdf":
        if not derive:
            return load_urdf(path)
        # A bare URDF has no gains or acceleration limits: derive them (one warning).
        model, derived = derive_hardware(load_urdf(path), rule=DeriveRule())
        warn_derived(model, derived, DeriveRule())
        warn_placeholder_limits(model)
        return model
    raise RobotModelError(f"{path}: unknown robot file type {ext!r} (expected .yaml, .yml or .urdf)")


__all__ = ["JOINT_TYPES", "Joint", "JointHardware", "Kinematics", "Link", "RawJoint", "RobotModel", "RobotModelError",
           "axis_angle_matrix", "build_model", "combine_inertial", "load_robot", "load_urdf", "load_yaml_robot",
           "matrix_to_rpy", "rpy_to_matrix"]
