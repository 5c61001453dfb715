"""Where a generalized external force comes from: link, point and force by least squares.

A force ``F`` (world frame) at a point ``x`` of link ``L`` produces the joint torques
``tau = J_x^T F`` with ``J_x`` the linear rows of the point Jacobian: only the joints between
the base and ``L`` (its ancestors) feel it. For each candidate (link, point) the force that
explains the estimate best is the least-squares solution of ``J_x^T F = tau``; the candidate
with the smallest unexplained part wins. Several candidates can explain a torque exactly (a
force on the torso is fitted as well by a force on the shoulder through the shoulder axis):
among the candidates whose fit is within ``tie_tolerance`` of the best, the most proximal link
(fewest joints to the base) is chosen, the usual contact-isolation rule.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from secact.model import Kinematics, RobotModel


@dataclass
class Located:
    """One located force: ``link`` (body name), ``point`` (link frame), ``force`` (world),
    ``residual`` (unexplained fraction of |tau|, 0 = exact), ``tau`` = J^T F (model order)."""

    link: str
    point: np.ndarray
    force: np.ndarray
    residual: float
    tau: np.ndarray


def default_points(model: RobotModel, body: str, count: int = 5) -> list[np.ndarray]:
    """Points on the segment of ``body`` from its origin to its farthest child joint (or to
    twice its centre of mass for a leaf), ``count`` of them, in the body frame."""
    ends = [np.asarray(j.origin_xyz, dtype=float) for j in model.tree_joints
            if j.parent == body]
    if ends:
        end = max(ends, key=lambda v: float(np.linalg.norm(v)))
    else:
        link = model.links.get(body)
        end = 2.0 * np.asarray(link.com if link is not None else (0, 0, 0), dtype=float)
    return [end * s for s in np.linspace(0.0, 1.0, count)]


class Localizer:
    """Fits a point force to a generalized force on the candidate links of ``model``.

    ``links``: candidate body names (default: every moving body). ``points``: {link: [[x, y,
    z], ...]} candidate points in the link frame (merged links, e.g. a hand, are resolved onto
    their body); links without an entry get :func:`default_points`.
    """

    def __init__(self, model: RobotModel, links: Sequence[str] | None = None,
                 points: Mapping[str, Sequence[Sequence[float]]] | None = None,
                 points_per_link: int = 5, tie_tolerance: float = 0.05):
        self.model = model
        self.kin = Kinematics(model)
        self.tree = model.tree_joints
        self.G, _ = model.mimic_map()
        body_joint = {j.child: k for k, j in enumerate(self.tree)}
        anc: dict[str, list[int]] = {model.base_link: []}
        for k, j in enumerate(self.tree):
            anc[j.child] = anc[j.parent] + [k]
        self.anc = anc
        bodies = [j.child for j in self.tree]
        self.tie = float(tie_tolerance)
        # candidates: (name reported, body, point in body frame, ancestor tree indices)
        self.candidates: list[tuple[str, str, np.ndarray, np.ndarray]] = []
        pts = dict(points or {})
        names = list(links) if links else bodies
        for name in names:
            body, Rb, pb = model.resolve_link(name)
            if body == model.base_link or body not in body_joint:
                continue
            if name in pts:
                plist = [Rb @ np.asarray(p, dtype=float) + pb for p in pts[name]]
            else:
                plist = default_points(model, body, points_per_link)
            for p in plist:
                self.candidates.append((name, body, p, np.array(anc[body], dtype=int)))
        # arrays for the vectorised fit: candidate bodies/points, ancestor mask (C, nt)
        self._cand_body = [c[1] for c in self.candidates]
        self._cand_point = np.array([c[2] for c in self.candidates]).reshape(-1, 3)
        self._mask = np.zeros((len(self.candidates), len(self.tree)))
        for c, cand in enumerate(self.candidates):
            self._mask[c, cand[3]] = 1.0
        self._prismatic = np.array([j.is_prismatic for j in self.tree], dtype=bool)

    def locate(self, q, tau) -> Located | None:
        """The best candidate for generalized force ``tau`` at pose ``q`` (None if tau = 0)."""
        tau = np.asarray(tau, dtype=float)
        norm = float(np.linalg.norm(tau))
        if not norm > 0.0:
            return None
        P = self.kin.poses(q)
        axes = P["_axes"]
        # one world point per candidate, one (axis, origin) per tree joint, crossed at once
        bodies_R = np.array([P[b][0] for b in self._cand_body])      # (C, 3, 3)
        bodies_o = np.array([P[b][1] for b in self._cand_body])      # (C, 3)
        x = np.einsum("cij,cj->ci", bodies_R, self._cand_point) + bodies_o
        a = np.array([ax for ax, _ in axes])                          # (nt, 3)
        o = np.array([og for _, og in axes])
        rev = np.cross(a[None, :, :], x[:, None, :] - o[None, :, :])  # (C, nt, 3)
        Jt = np.where(self._prismatic[None, :, None], a[None, :, :], rev) * self._mask[:, :, None]
        A = np.einsum("tm,ctk->cmk", self.G, Jt)      # model order (C, n, 3)
        F = np.einsum("ckm,m->ck", np.linalg.pinv(A, rcond=1e-9), tau)
        fit = np.einsum("cmk,ck->cm", A, F)
        res = np.linalg.norm(tau[None, :] - fit, axis=1) / norm
        results = [(float(res[c]), len(cand[3]), cand[0], cand[2], F[c], fit[c])
                   for c, cand in enumerate(self.candidates)]
        rmin = min(r[0] for r in results)
        close = [r for r in results if r[0] <= rmin + self.tie]
        # most proximal link first; among its points the best fit, then the smallest force
        close.sort(key=lambda r: (r[1], round(r[0], 3), float(np.linalg.norm(r[4]))))
        res, _, name, p, F, fit = close[0]
        body, Rb, pb = self.model.resolve_link(name)
        p_link = Rb.T @ (p - pb)
        return Located(name, p_link, F, res, fit)


__all__ = ["Located", "Localizer", "default_points"]
