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
        self._prismatic = np.array([j.is_prismatic for j in self.tree], dtype=bool)
        self._anc_idx = {b: np.array(a, dtype=int) for b, a in self._anc.items()}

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

    def jacobian(self, link: str, q, point=(0.0, 0.0, 0.0), poses: dict | None = None
                 ) -> np.ndarray:
        """World-frame geometric Jacobian (6 x dof, rows linear then angular) of ``point`` given
        in the frame of ``link``; mimic joints contribute to their master's column. ``poses``:
        :meth:`poses` at ``q``, when the caller has them (every body's Jacobian at one pose)."""
        body, Rb, pb = self.model.resolve_link(link)
        P = self.poses(q) if poses is None else poses
        R, p = P[body]
        x = R @ (Rb @ np.asarray(point, dtype=float) + pb) + p
        Jt = np.zeros((6, len(self.tree)))
        anc = self._anc_idx[body]
        if len(anc):
            # every ancestor's column at once (the same products as column by column)
            axes = P["_axes"]
            A = np.array([axes[k][0] for k in anc])
            O = np.array([axes[k][1] for k in anc])
            prism = self._prismatic[anc]
            lin = np.cross(A, x - O)
            lin[prism] = A[prism]
            ang = A.copy()
            ang[prism] = 0.0
            Jt[:3, anc] = lin.T
            Jt[3:, anc] = ang.T
        return Jt @ self.G

    def point_world(self, link: str, q, point=(0.0, 0.0, 0.0)) -> np.ndarray:
        """World position of ``point`` (link frame of ``link``)."""
        R, p = self.link_pose(link, q)
        return R @ np.asarray(point, dtype=float) + p
