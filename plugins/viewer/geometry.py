"""Primitive shapes for a robot model without meshes: a capsule per link segment.

Every body gets one capsule from its frame origin to the origin of each child joint (the
"bone" a human reads as the link); a body without children gets one to twice its centre of
mass (where its mass sits), or a sphere when the COM is at the origin. A body with several
children (a torso carrying two shoulders) gets a box spanning its child joints instead of a
fan of capsules. Radii grow with the cube root of the mass so heavy links read as heavy.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from secact.model import Kinematics, RobotModel

#: Radius per cube root of a kilogram, and its bounds [m].
RADIUS_PER_KG3 = 0.03
RADIUS_MIN, RADIUS_MAX = 0.012, 0.07


@dataclass(frozen=True)
class Primitive:
    """A shape in a body's frame: ``capsule`` from ``a`` to ``b`` with ``radius``, ``sphere`` at
    ``a``, or ``box`` centred at ``a`` with edge lengths ``size``."""

    body: str
    kind: str
    a: tuple
    b: tuple = (0.0, 0.0, 0.0)
    radius: float = 0.0
    size: tuple = (0.0, 0.0, 0.0)


def _radius(mass: float) -> float:
    return float(np.clip(RADIUS_PER_KG3 * max(mass, 0.0) ** (1.0 / 3.0) + RADIUS_MIN * 0.5,
                         RADIUS_MIN, RADIUS_MAX))


def primitives(model: RobotModel) -> list[Primitive]:
    """The shapes that draw ``model``, in body frames."""
    children: dict[str, list[np.ndarray]] = {b: [] for b in model.links}
    for j in model.tree_joints:
        children[j.parent].append(np.asarray(j.origin_xyz, dtype=float))
    out = []
    for body, link in model.links.items():
        kids = [c for c in children[body] if np.linalg.norm(c) > 1e-6]
        r = _radius(link.mass)
        if len(kids) > 1:
            pts = np.vstack([np.zeros(3)] + kids)
            lo, hi = pts.min(axis=0), pts.max(axis=0)
            # The box spans the child joints and the body origin, at least a radius thick.
            size = np.maximum(hi - lo, 2 * r)
            out.append(Primitive(body, "box", tuple((lo + hi) / 2), size=tuple(size), radius=r))
        elif kids:
            out.append(Primitive(body, "capsule", (0.0, 0.0, 0.0), tuple(kids[0]), radius=r))
        elif np.linalg.norm(link.com) > 1e-6:
            out.append(Primitive(body, "capsule", (0.0, 0.0, 0.0), tuple(2 * link.com), radius=r))
        elif link.mass > 0:
            out.append(Primitive(body, "sphere", (0.0, 0.0, 0.0), radius=r))
    return out


def world_segments(kin: Kinematics, prims: list[Primitive], q) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """World ``(a, b, radius)`` of every capsule (spheres as zero-length, boxes as their long
    axis) at joint angles ``q``: what the GIF/MP4 export draws."""
    poses = kin.poses(q)
    out = []
    for p in prims:
        R, t = poses[p.body]
        a = R @ np.asarray(p.a) + t
        if p.kind == "capsule":
            out.append((a, R @ np.asarray(p.b) + t, p.radius))
        elif p.kind == "sphere":
            out.append((a, a, p.radius))
        else:
            size = np.asarray(p.size)
            k = int(np.argmax(size))
            e = np.zeros(3)
            e[k] = size[k] / 2
            out.append((R @ (np.asarray(p.a) - e) + t, R @ (np.asarray(p.a) + e) + t,
                        float(np.sort(size)[1] / 2)))
    return out


def segment_pose(a, b) -> tuple[np.ndarray, np.ndarray, float]:
    """(wxyz, centre, length) placing a z-aligned cylinder of viser between ``a`` and ``b``."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    d = b - a
    length = float(np.linalg.norm(d))
    if length < 1e-9:
        return np.array([1.0, 0.0, 0.0, 0.0]), a, 0.0
    z = d / length
    # Shortest rotation from +z to the segment direction, as a quaternion.
    c = float(np.clip(z[2], -1.0, 1.0))
    if c < -1 + 1e-9:
        return np.array([0.0, 1.0, 0.0, 0.0]), (a + b) / 2, length
    axis = np.cross([0.0, 0.0, 1.0], z)
    w = np.sqrt((1 + c) / 2)
    xyz = axis / (2 * w)
    return np.array([w, *xyz]), (a + b) / 2, length


def matrix_to_wxyz(R) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix."""
    R = np.asarray(R, dtype=float)
    tr = np.trace(R)
    if tr > 0:
        s = np.sqrt(tr + 1.0) * 2
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = np.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2]) * 2
        q = [(R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s]
    elif R[1, 1] > R[2, 2]:
        s = np.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2]) * 2
        q = [(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s]
    else:
        s = np.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1]) * 2
        q = [(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s]
    q = np.array(q)
    return q / np.linalg.norm(q)


__all__ = ["Primitive", "matrix_to_wxyz", "primitives", "segment_pose",
           "world_segments"]
