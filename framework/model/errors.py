"""Errors raised while loading or querying a robot model."""
from __future__ import annotations

from ..errors import InputError


class RobotModelError(InputError):
    """A robot file or a model query is invalid.

    The message always names the file (when there is one) and the joint or link concerned, and,
    for YAML files, the line where possible, so that a lab can fix its robot file without a
    debugger.
    """
