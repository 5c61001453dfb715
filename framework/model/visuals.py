"""The visual geometry of a robot file: the URDF's ``<visual>`` elements, placed in model bodies.

The dynamics model (:class:`~secact.model.RobotModel`) keeps only what simulation needs; a
viewer also wants the robot's look. :func:`load_visuals` re-reads the URDF behind a model (the
``.urdf`` itself, or the one a YAML robot file names with ``urdf:``) and returns each visual
as plain data: its geometry (mesh file, box, cylinder, sphere), its pose in the *body* frame the
model moves (fixed joints merged, as in ``RobotModel.frames``), scale and colour. Mesh files are
located here (``package://``, ``file://`` and relative paths, see :func:`resolve_mesh`) but not
read: loading meshes is the viewer's business (trimesh), and nothing here needs them.
"""
from __future__ import annotations

import logging
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import RobotModelError
from .robot import RobotModel


@dataclass
class Visual:
    """One ``<visual>`` of link ``link``, drawn on model body ``body``.

    ``T`` (4x4) places the geometry in the body frame. ``kind`` is ``mesh`` (``filename`` as
    written, ``path`` where it was found or None, ``scale``), ``box`` (``size``), ``cylinder``
    (``radius``, ``length``, along z) or ``sphere`` (``radius``). ``rgba`` is the material colour
    (0..1), None when the URDF gives none.
    """

    link: str
    body: str
    kind: str
    T: np.ndarray
    filename: str = ""
    path: str | None = None
    scale: np.ndarray = field(default_factory=lambda: np.ones(3))
    size: np.ndarray = field(default_factory=lambda: np.zeros(3))
    radius: float = 0.0
    length: float = 0.0
    rgba: tuple | None = None


def urdf_path(model: RobotModel) -> str | None:
    """The URDF file behind ``model``: its source if a ``.urdf``, the ``urdf:`` of a YAML robot
    file, else None (a robot written in YAML alone has no visual geometry)."""
    src = model.source or ""
    ext = os.path.splitext(src)[1].lower()
    if ext == ".urdf":
        return src
    if ext in (".yaml", ".yml") and os.path.isfile(src):
        from secact.yamlsrc import load_yaml
        try:
            doc, _ = load_yaml(src)
        except Exception:
            return None
        u = doc.get("urdf") if isinstance(doc, dict) else None
        if isinstance(u, str):
            # resolved as the robot loader resolves it (``package://`` included: joined onto
            # the folder as a plain path, it had given no meshes and no word)
            from .rospath import resolve_package_path
            try:
                return resolve_package_path(u, os.path.dirname(os.path.abspath(src)))
            except FileNotFoundError as exc:
                logging.getLogger("secact.model").warning(
                    "%s: the URDF for its visual geometry: %s", src, exc)
                return None
    return None


def _package_roots() -> list[Path]:
    """Directories holding ROS packages, from ROS_PACKAGE_PATH (ROS 1) and AMENT_PREFIX_PATH
    (ROS 2: ``<prefix>/share/<package>``)."""
    roots = [Path(p) for p in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if p]
    roots += [Path(p) / "share" for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)
              if p]
    return roots


def resolve_mesh(filename: str, urdf_file: str) -> str | None:
    """Where mesh ``filename`` of ``urdf_file`` is on this machine, or None.

    ``package://pkg/rest`` is looked up the usual ways: under ROS_PACKAGE_PATH and
    AMENT_PREFIX_PATH, then in the URDF's own directory and its ancestors (a directory named
    ``pkg``, or containing ``pkg/``: a package checked out next to the robot), then ``rest``
    relative to the URDF (a robot copied out of its package with its meshes). ``file://`` and
    absolute paths are taken as they are, other paths relative to the URDF.
    """
    base = Path(urdf_file).resolve().parent
    cands: list[Path] = []
    if filename.startswith("package://"):
        pkg, _, rest = filename[len("package://"):].partition("/")
        cands += [r / pkg / rest for r in _package_roots()]
        for d in (base, *base.parents):
            cands.append(d / rest if d.name == pkg else d / pkg / rest)
        cands += [base / rest, base / Path(rest).name]
    elif filename.startswith("file://"):
        cands.append(Path(filename[len("file://"):]))
    else:
        p = Path(filename)
        cands.append(p if p.is_absolute() else base / p)
    for c in cands:
        if c.is_file():
            return str(c)
    return None


def _rgba(material, named: dict) -> tuple | None:
    if material is None:
        return None
    c = material.color
    if c is None and material.name in named:
        c = named[material.name].color
    if c is None or c.rgba is None:
        return None
    return tuple(float(x) for x in np.asarray(c.rgba, dtype=float).reshape(-1)[:4])


def load_visuals(model: RobotModel) -> list[Visual]:
    """Every ``<visual>`` of the URDF behind ``model`` (empty without a URDF or visuals).

    A mesh whose file cannot be found is returned with ``path=None``: the caller decides (a
    viewer warns once and draws the rest). Visuals of links the model does not know (none, for
    a model loaded from this URDF) are skipped.
    """
    src = urdf_path(model)
    if not src or not os.path.isfile(src):
        return []
    import yourdfpy

    lg = logging.getLogger("yourdfpy")
    old = lg.level
    lg.setLevel(logging.CRITICAL)
    try:
        robot = yourdfpy.URDF.load(src, load_meshes=False, build_scene_graph=False,
                                   build_collision_scene_graph=False,
                                   load_collision_meshes=False).robot
    except Exception as e:
        raise RobotModelError(f"{src}: cannot parse URDF visuals: {type(e).__name__}: "
                              f"{e}") from None
    finally:
        lg.setLevel(old)
    named = {m.name: m for m in robot.materials if m.name}
    out = []
    for link in robot.links:
        if link.name not in model.frames:
            continue
        body, Rb, pb = model.frames[link.name]
        Tb = np.eye(4)
        Tb[:3, :3], Tb[:3, 3] = Rb, pb
        for v in link.visuals:
            g = v.geometry
            if g is None:
                continue
            T = Tb @ (np.eye(4) if v.origin is None else np.asarray(v.origin, dtype=float))
            vis = Visual(link.name, body, "", T, rgba=_rgba(v.material, named))
            if g.mesh is not None:
                vis.kind, vis.filename = "mesh", g.mesh.filename
                vis.path = resolve_mesh(g.mesh.filename, src)
                if g.mesh.scale is not None:
                    vis.scale = np.broadcast_to(np.asarray(g.mesh.scale, dtype=float), 3).copy()
            elif g.box is not None:
                vis.kind, vis.size = "box", np.asarray(g.box.size, dtype=float)
            elif g.cylinder is not None:
                vis.kind, vis.radius, vis.length = "cylinder", float(g.cylinder.radius), \
                    float(g.cylinder.length)
            elif g.sphere is not None:
                vis.kind, vis.radius = "sphere", float(g.sphere.radius)
            else:
                continue
            out.append(vis)
    return out


__all__ = ["Visual", "load_visuals", "resolve_mesh", "urdf_path"]
