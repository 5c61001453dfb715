"""What both estimators share: filtering, the dead band with hysteresis, the confidence, the
location of the force (:mod:`.localize`) and the published ``external_force_t``.

An estimator subclass computes a raw generalized external force per tick
(:meth:`EstimatorNode.raw_estimate`); this base class turns it into the published estimate.
"""
from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from secact.msgtools import arrays, external_force, wrench
from secact.node import Node

from .localize import Localizer

_PER_JOINT = {"oneOf": [{"type": "number", "minimum": 0},
                        {"type": "object", "additionalProperties": {"type": "number",
                                                                    "minimum": 0}}]}

#: Params of both estimators (merged into each node type's schema).
COMMON_PARAMS = {
    "gain": {"type": "number", "default": 1.0,
             "description": "scale on the published estimate (1 = the force itself; amplify "
                            "in the technique with its external_scale instead)"},
    "cutoff_hz": {"type": "number", "minimum": 0, "default": 0.0,
                  "description": "2nd-order Butterworth low-pass on the raw estimate (0 = off)"},
    "dead_band": {**_PER_JOINT, "default": {"torso_*": 6.0, "*": 1.5},
                  "description": "N m, a number or {joint pattern: N m} (first match wins): "
                                 "contact starts when a joint's estimate exceeds its dead band"},
    "release": {"type": "number", "exclusiveMinimum": 0, "maximum": 1, "default": 0.5,
                "description": "contact ends when every joint is below release x dead band"},
    "release_ticks": {"type": "integer", "minimum": 1, "default": 20,
                      "description": "... for this many ticks in a row"},
    "output": {"enum": ["generalized", "located"], "default": "generalized",
               "description": "tau_ext published: the filtered estimate, or J^T F of the "
                              "located force (removes what no single point force explains)"},
    "settle_s": {"type": "number", "minimum": 0, "default": 0.03,
                 "description": "no contact is declared during the first settle_s of the run "
                                "(the robot and the estimate settle from the initial pose)"},
    "localize": {"type": "boolean", "default": True,
                 "description": "fit link, point and force to the estimate while in contact"},
    "localize_every": {"type": "integer", "minimum": 1, "default": 5,
                       "description": "ticks between two fits (the last one is held)"},
    "candidate_links": {"type": "array", "items": {"type": "string"}, "x-links": "items",
                        "description": "links (names or patterns) a force may act on; default "
                                       "every moving link"},
    "contact_points": {"type": "object",
                       "additionalProperties": {"type": "array", "items": {
                           "type": "array", "items": {"type": "number"}, "minItems": 3,
                           "maxItems": 3}},
                       "default": {},
                       "description": "{link: [[x, y, z], ...]} candidate points (link frame); "
                                      "other links: points along the link"},
    "points_per_link": {"type": "integer", "minimum": 1, "default": 5},
}


def per_joint(names, spec, what: str) -> np.ndarray:
    """A value per joint from a number or an ordered ``{pattern: value}`` (first match wins)."""
    from secact.namematch import selects
    if not isinstance(spec, Mapping):
        return np.full(len(names), float(spec))
    out = np.full(len(names), np.nan)
    for i, n in enumerate(names):
        for pat, v in spec.items():
            if selects(pat, n, names):
                out[i] = float(v)
                break
    if np.any(np.isnan(out)):
        missing = [n for n, v in zip(names, out) if np.isnan(v)]
        raise ValueError(f"{what}: no entry matches joint(s) {missing}")
    return out


class Butterworth2:
    """Second-order Butterworth low-pass per channel (bilinear transform, prewarped)."""

    def __init__(self, cutoff_hz: float, rate_hz: float, n: int):
        wc = math.tan(math.pi * cutoff_hz / rate_hz)
        k = wc * wc
        norm = 1.0 / (1.0 + math.sqrt(2.0) * wc + k)
        self.b = np.array([k, 2 * k, k]) * norm
        self.a = np.array([2 * (k - 1.0), 1.0 - math.sqrt(2.0) * wc + k]) * norm
        self.x1 = self.x2 = self.y1 = self.y2 = None

    def __call__(self, x: np.ndarray) -> np.ndarray:
        if self.x1 is None:   # start at rest on the first sample (no start-up transient)
            self.x1 = self.x2 = self.y1 = self.y2 = x.copy()
        y = (self.b[0] * x + self.b[1] * self.x1 + self.b[2] * self.x2
             - self.a[0] * self.y1 - self.a[1] * self.y2)
        self.x2, self.x1 = self.x1, x.copy()
        self.y2, self.y1 = self.y1, y
        return y


class EstimatorNode(Node):
    """Base of the estimator nodes: subclasses implement :meth:`setup` and
    :meth:`raw_estimate`; this class filters, gates (dead band with hysteresis), locates and
    publishes ``external`` (external_force_t: ``tau_ext``, one located wrench, confidence)."""

    def setup(self) -> None:
        """Per-estimator start-up (models, gains)."""

    def raw_estimate(self, k: int, inputs: Mapping[str, Any]):
        """``(q, tau_hat)`` for tick ``k``: the measured pose and the unfiltered generalized
        external force (model order), or None while there is nothing to estimate from."""
        raise NotImplementedError

    def start(self) -> None:
        """Models, filter, dead band and localizer."""
        p = self.params
        robot = self.ctx.robot
        self.names = list(robot.joint_names)
        self.n = robot.dof
        self.dead_band = np.maximum(per_joint(self.names, p["dead_band"], "dead_band"), 1e-9)
        self.lp = Butterworth2(p["cutoff_hz"], self.ctx.rate_hz, self.n) if p["cutoff_hz"] else None
        self.localizer = None
        if p["localize"] or p["output"] == "located":
            links = robot.select_links(p["candidate_links"]) if p.get("candidate_links") else None
            self.localizer = Localizer(robot, links, p["contact_points"], p["points_per_link"])
        self.active = False
        self.quiet = 0
        self.located = None
        self.contacts = 0
        self.active_ticks = 0
        self.peak = 0.0
        self.last_fit_tick = -10 ** 9
        self.setup()

    def _empty(self):
        return {"external": external_force(self.names, np.zeros(self.n), (), 0.0)}

    def tick(self, k, inputs):
        """Raw estimate -> filter -> dead band/hysteresis -> location -> external_force_t."""
        raw = self.raw_estimate(k, inputs)
        if raw is None:
            return self._empty()
        q, tau = raw
        if self.lp is not None:
            tau = self.lp(tau)
        p = self.params
        s = float(np.max(np.abs(tau) / self.dead_band))
        if k * self.ctx.dt < p["settle_s"]:
            s = 0.0
        if not self.active and s > 1.0:
            self.active, self.quiet = True, 0
            self.contacts += 1
            self.last_fit_tick = -10 ** 9
            self.ctx.counters["contacts"] += 1
        elif self.active:
            self.quiet = self.quiet + 1 if s < p["release"] else 0
            if self.quiet >= p["release_ticks"]:
                self.active, self.located = False, None
        if not self.active:
            return self._empty()
        self.active_ticks += 1
        self.peak = max(self.peak, float(np.linalg.norm(tau)))
        if self.localizer is not None and k - self.last_fit_tick >= p["localize_every"]:
            self.located = self.localizer.locate(q, tau)
            self.last_fit_tick = k
        gain = float(p["gain"])
        wrenches, fit = (), 1.0
        out_tau = tau
        if self.located is not None:
            loc = self.located
            fit = max(0.0, 1.0 - loc.residual)
            wrenches = (wrench(loc.link, gain * loc.force, loc.point),)
            if p["output"] == "located":
                out_tau = loc.tau if k == self.last_fit_tick else self._refit(q, tau)
        # Confidence: how far above the dead band (full at 3x) times how much of the estimate
        # a single point force explains.
        conf = min(1.0, max(0.0, (s - p["release"]) / (3.0 - p["release"]))) * fit
        return {"external": external_force(self.names, gain * out_tau, wrenches, conf)}

    def _refit(self, q, tau):
        # Between full fits: the same link and point, force refitted to this tick's estimate.
        loc = self.located
        J = self.localizer.kin.jacobian(loc.link, q, loc.point)[:3]
        F, *_ = np.linalg.lstsq(J.T, tau, rcond=1e-9)
        return J.T @ F

    def summary(self):
        """Contacts detected and the largest estimate."""
        if not hasattr(self, "contacts"):
            return []
        return [f"{self.contacts} contact(s), {self.active_ticks} ticks in contact, peak "
                f"|tau_ext| {self.peak:.1f} N m"]


def state_arrays(msg):
    """(q, qd, tau) of a joint_state_t."""
    return arrays(msg, "q", "qd", "tau")


__all__ = ["Butterworth2", "COMMON_PARAMS", "EstimatorNode", "per_joint", "state_arrays"]
