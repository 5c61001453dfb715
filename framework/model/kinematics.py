"""Forward kinematics and geometric Jacobians on a :class:`~secact.model.RobotModel` (numpy).

Backend-neutral: simulators use these for ``link_pose`` / ``link_jacobian`` so every backend
reports poses the same way.
"""
from __future__ import annotations

import numpy as np

from .robot import RobotModel, axis_angle_matrix


class Kinematics:
    """Precomputed kinematic structure of a model; ``poses(q)`` gives every body's world pose."""

    def __init__(self, model: RobotModel):
        self.model = model
        self.tree = model.tree_joints
        self.G, self.c = model.mimic_map()
        self._origin = [j.origin_matrix() for j in self.tree]
        self._parent = [j.parent for j in self.tree]
        # ancestors (tree indices) of each body, for Jacobians
        body_joint = {j.child: k for k, j in enumerate(self.tree)}
        self._anc = {model.base_link: []}
        for k, j in enumerate(self.tree):
            self._anc[j.child] = self._anc[j.parent] + [k]
        self.body_joint = body_joint

    def poses(self, q) -> dict:
        """``{body: (R, p)}`` world poses of all bodies for independent coordinates ``q``,
        plus ``'_axes'``: list of (world axis, world joint origin) per tree joint."""
        qt = self.G @ np.asarray(q, dtype=float) + self.c
        out = {self.model.base_link: (np.eye(3), np.zeros(3))}
        axes = []
        for k, j in enumerate(self.tree):
            Rp, pp = out[j.parent]
            Ro, po = self._origin[k]
            R0 = Rp @ Ro
            p0 = Rp @ po + pp
            a = R0 @ j.axis
            if j.is_prismatic:
                out[j.child] = (R0, p0 + a * qt[k])
            else:
                out[j.child] = (R0 @ axis_angle_matrix(j.axis, qt[k]), p0)
            axes.append((a, p0))
        out["_axes"] = axes
        return out

    def link_pose(self, link: str, q) -> tuple:
        """World ``(R, p)`` of link ``link`` (merged links included)."""
        body, Rb, pb = self.model.resolve_link(link)
        P = self.poses(q)
        R, p = P[body]
        return R @ Rb, R @ pb + p

    def jacobian(self, link: str, q, point=(0.0, 0.0, 0.0)) -> np.ndarray:
        """World-frame geometric Jacobian (6 x dof, rows linear then angular) of ``point`` given
        in the frame of ``link``; mimic joints contribute to their master's column."""
        body, Rb, pb = self.model.resolve_link(link)
        P = self.poses(q)
        R, p = P[body]
        x = R @ (Rb @ np.asarray(point, dtype=float) + pb) + p
        Jt = np.zeros((6, len(self.tree)))
        for k in self._anc[body]:
            a, o = P["_axes"][k]
            if self.tree[k].is_prismatic:
                Jt[:3, k] = a
            else:
                Jt[:3, k] = np.cross(a, x - o)
                Jt[3:, k] = a
        return Jt @ self.G

    def point_world(self, link: str, q, point=(0.0, 0.0, 0.0)) -> np.ndarray:
        """World position of ``point`` (link frame of ``link``)."""
        R, p = self.link_pose(link, q)
        return R @ np.asarray(point, dtype=float) + p
