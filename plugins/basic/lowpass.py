"""A first-order low-pass filter on a primary motion."""
from __future__ import annotations

import math

import numpy as np

from secact.msgtools import arrays, motion_sample
from secact.node import Node


class LowPass(Node):
    """First-order low-pass of q (qd and qdd follow from the filter state), cutoff in Hz."""

    SCHEMA = {
        "type": "object", "additionalProperties": False,
        "properties": {"cutoff_hz": {"type": "number", "exclusiveMinimum": 0, "default": 5.0}},
    }

    def start(self):
        self.alpha = 1.0 - math.exp(-2 * math.pi * self.params["cutoff_hz"] * self.ctx.dt)
        self.y = None
        self.yd = None

    def tick(self, k, inputs):
        """The filtered sample of tick ``k``; nothing while the input has none yet (a delayed
        input is ``None`` at tick 0)."""
        if inputs.get("motion") is None:
            return None
        (q,) = arrays(inputs["motion"], "q")
        if self.y is None:
            self.y, self.yd = q.copy(), np.zeros_like(q)
        y_new = self.y + self.alpha * (q - self.y)
        yd_new = (y_new - self.y) / self.ctx.dt
        ydd = (yd_new - self.yd) / self.ctx.dt
        self.y, self.yd = y_new, yd_new
        return {"motion": motion_sample(inputs["motion"].names, y_new, yd_new, ydd)}
