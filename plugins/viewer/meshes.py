"""Triangle meshes that draw a robot: its URDF visuals, or capsules when it has none.

:func:`robot_parts` turns a model into :class:`Part` s (vertices in a body frame, faces, a
colour), which both the browser view (viser meshes) and the offscreen renderer
(:mod:`.render`) draw. Visual meshes (STL, OBJ, DAE, ...) are read with trimesh, URDF boxes,
cylinders and spheres made with ``trimesh.creation``; their origins, scales and material colours
come from :func:`secact.model.visuals.load_visuals`. A robot without visuals gets the capsules
of :mod:`.geometry`. A mesh file that is missing or unreadable is left out with one warning for
all of them: the rest of the robot is still worth seeing.
"""
from __future__ import annotations

import os
import sys
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from secact.model import RobotModel

from .geometry import primitives, segment_pose

#: What ``--geometry`` accepts: the visuals when the robot has any (else capsules), or either.
GEOMETRIES = ("auto", "visual", "capsules")


@dataclass
class Part:
    """A triangle mesh fixed to model body ``body``: ``vertices`` (n, 3) in the body frame,
    ``faces`` (m, 3); ``rgba`` its own colour (0..1) or None; ``source`` ``visual`` or
    ``capsule``; ``name`` what it was made from (a file, ``box``, a link)."""

    body: str
    vertices: np.ndarray
    faces: np.ndarray
    rgba: tuple | None
    source: str
    name: str = ""


def _transform(v: np.ndarray, T: np.ndarray) -> np.ndarray:
    return v @ T[:3, :3].T + T[:3, 3]


@lru_cache(maxsize=256)
def _read_mesh(path: str):
    """(vertices, faces, rgba or None) of a mesh file, with a scene's node transforms applied
    (DAE files are scenes)."""
    import trimesh
    m = trimesh.load(path, force="mesh", process=False)
    if not isinstance(m, trimesh.Trimesh) or len(m.faces) == 0:
        raise ValueError("no triangles in the file")
    vertices = np.asarray(m.vertices, dtype=float)
    if getattr(m, "units", None):
        # A COLLADA file states its unit (<unit meter="0.001"/> from CAD exporters in mm):
        # applied as RViz and Gazebo apply it (STL and OBJ have none: the URDF's scale is all)
        from trimesh.units import unit_conversion
        try:
            vertices = vertices * unit_conversion(m.units, "meters")
        except Exception:  # a unit trimesh does not know: drawn as written
            pass
    rgba = None
    try:
        vis = m.visual
        # A DAE/OBJ material (texture visuals) or per-face/vertex colours (colour visuals).
        c = vis.material.main_color if vis.kind == "texture" else vis.main_color
        c = np.asarray(c, dtype=float) / 255.0
        # trimesh's default grey means "no colour in the file".
        if vis.kind is not None and not np.allclose(c[:3], 102 / 255.0, atol=0.01):
            rgba = tuple(float(x) for x in c)
    except Exception:
        pass
    return vertices, np.asarray(m.faces, dtype=np.int64), rgba


def _primitive_mesh(vis):
    import trimesh
    if vis.kind == "box":
        m = trimesh.creation.box(extents=vis.size)
    elif vis.kind == "cylinder":
        m = trimesh.creation.cylinder(radius=vis.radius, height=vis.length, sections=24)
    else:
        m = trimesh.creation.icosphere(subdivisions=2, radius=vis.radius)
    return np.asarray(m.vertices, dtype=float), np.asarray(m.faces, dtype=np.int64)


def visual_parts(model: RobotModel, warn=None, lost: set | None = None) -> list[Part]:
    """The robot's URDF visuals as parts (empty when it has none). Meshes that cannot be found
    or read are reported through ``warn(message)`` once, all in one message; their bodies are
    added to ``lost``."""
    from secact.model.visuals import load_visuals
    parts, missing = [], []
    for vis in load_visuals(model):
        if vis.kind == "mesh":
            if vis.path is None:
                missing.append(f"{vis.filename} (link {vis.link}: not found)")
                if lost is not None:
                    lost.add(vis.body)
                continue
            try:
                v, f, rgba = _read_mesh(vis.path)
            except Exception as exc:
                missing.append(f"{vis.filename} (link {vis.link}: {type(exc).__name__}: {exc})")
                if lost is not None:
                    lost.add(vis.body)
                continue
            v = v * vis.scale
            name = vis.filename
        else:
            (v, f), rgba, name = _primitive_mesh(vis), None, vis.kind
        parts.append(Part(vis.body, _transform(v, vis.T), f, vis.rgba or rgba, "visual", name))
    if missing:
        (warn or _stderr)(f"{len(missing)} visual mesh(es) of {model.source or model.name} not "
                          f"drawn: {'; '.join(missing[:3])}{' ...' if len(missing) > 3 else ''}")
    return parts


def capsule_parts(model: RobotModel) -> list[Part]:
    """The capsules, spheres and boxes of :func:`.geometry.primitives` as meshes."""
    import trimesh
    out = []
    for p in primitives(model):
        if p.kind == "capsule":
            wxyz, centre, length = segment_pose(p.a, p.b)
            m = trimesh.creation.capsule(height=length, radius=p.radius, count=[10, 6])
            T = trimesh.transformations.quaternion_matrix(wxyz)
            T[:3, 3] = centre
            # trimesh's capsule runs from z = 0 to z = height; centre it first.
            v = _transform(np.asarray(m.vertices) - [0, 0, length / 2], T)
        elif p.kind == "sphere":
            m = trimesh.creation.icosphere(subdivisions=1, radius=p.radius)
            v = np.asarray(m.vertices) + p.a
        else:
            m = trimesh.creation.box(extents=p.size)
            v = np.asarray(m.vertices) + p.a
        out.append(Part(p.body, np.asarray(v, dtype=float), np.asarray(m.faces, dtype=np.int64),
                        None, "capsule", p.body))
    return out


def robot_parts(model: RobotModel, geometry: str = "auto", warn=None) -> list[Part]:
    """The parts that draw ``model``: ``visual`` its URDF visuals, ``capsules`` the primitive
    shapes, ``auto`` the visuals if any are drawable, else the capsules. With ``auto``, a body
    whose every mesh is missing gets its capsule instead (a robot is not drawn with holes)."""
    if geometry not in GEOMETRIES:
        raise ValueError(f"geometry {geometry!r}: expected one of {', '.join(GEOMETRIES)}")
    if geometry != "capsules":
        lost: set = set()
        parts = visual_parts(model, warn, lost)
        if geometry == "visual":
            return parts
        if parts:
            drawn = {p.body for p in parts}
            return parts + [p for p in capsule_parts(model) if p.body in lost - drawn]
    return capsule_parts(model)


def decimate(vertices: np.ndarray, faces: np.ndarray,
             max_faces: int) -> tuple[np.ndarray, np.ndarray]:
    """A coarser copy of a mesh with at most about ``max_faces`` faces, by vertex clustering on
    a grid (what an offscreen painter can afford; the shape stays, small detail goes).

    Kept in ``$XDG_CACHE_HOME/secact/meshes`` (default ``~/.cache``) by a hash of the mesh and
    ``max_faces``: a CAD-sized part (300k faces) took 4-12 s to decimate on every command."""
    if len(faces) <= max_faces:
        return vertices, faces
    import hashlib
    h = hashlib.sha1(np.ascontiguousarray(vertices, dtype=float).tobytes())
    h.update(np.ascontiguousarray(faces, dtype=np.int64).tobytes())
    h.update(str(max_faces).encode())
    path = _cache_dir() / f"{h.hexdigest()[:24]}.npz"
    try:
        with np.load(path) as z:
            return z["v"], z["f"]
    except (OSError, KeyError, ValueError):
        pass
    v, f = _decimate(vertices, faces, max_faces)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        part = path.with_name(f".{path.stem}.{os.getpid()}.npz")
        np.savez(part, v=v, f=f)
        os.replace(part, path)   # atomic: several commands may decimate at once
    except OSError:   # a read-only cache: decimated again next time
        pass
    return v, f


def _cache_dir():
    from pathlib import Path
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "secact" / "meshes"


def _decimate(vertices: np.ndarray, faces: np.ndarray,
              max_faces: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`decimate` without the cache."""
    span = float(np.ptp(vertices, axis=0).max()) or 1.0
    cells = 64
    while cells >= 2:
        key = np.floor((vertices - vertices.min(0)) / (span / cells)).astype(np.int64)
        _, inv = np.unique(key, axis=0, return_inverse=True)
        inv = inv.reshape(-1)
        f = inv[faces]
        f = f[(f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])]
        f = np.unique(f, axis=0)
        if len(f) <= max_faces or cells == 2:
            # Each cluster sits at the mean of its vertices.
            n = int(inv.max()) + 1
            v = np.zeros((n, 3))
            np.add.at(v, inv, vertices)
            v /= np.bincount(inv, minlength=n)[:, None]
            return v, f
        cells //= 2
    return vertices, faces


def _stderr(msg: str) -> None:
    print(f"secact view: warning: {msg}", file=sys.stderr, flush=True)


__all__ = ["GEOMETRIES", "Part", "capsule_parts", "decimate", "robot_parts", "visual_parts"]
