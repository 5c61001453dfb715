"""Offscreen rendering of robots as shaded triangle meshes, with matplotlib (Agg).

No display, no GPU and no browser: the same :class:`~.meshes.Part` s the browser view shows
(URDF visual meshes, or capsules) are posed by the model's forward kinematics and painted as
one depth-sorted ``Poly3DCollection`` per frame with Lambert shading from a light above the
camera. That is what ``secact view --export`` (GIF/MP4), ``--filmstrip`` and the report's
filmstrips draw; it runs the same on a laptop and in CI (measured here: about 0.1 s per 640x480
frame of SIMON's capsules with the simulated robot's cage). pyrender (OpenGL through EGL or
OSMesa) would be faster but pins an old PyOpenGL; headless Chromium screenshots of the browser
view need a browser and take seconds per picture.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from secact.model import Kinematics, RobotModel

from .meshes import Part, decimate

#: Faces per part, and per robot, the painter affords (larger meshes are coarsened by vertex
#: clustering: a robot of detailed CAD meshes then paints in about as long as a capsule robot).
MAX_FACES_PER_PART = 1500
MAX_FACES_PER_ROBOT = 24000
#: Colour of parts without their own colour when no tint is asked for (0..1).
DEFAULT_RGB = (0.72, 0.72, 0.75)

#: Named cameras: (azimuth, elevation) in degrees, matplotlib's convention (azimuth from +x
#: towards +y, looking at the robot).
CAMERAS = {"front": (0.0, 10.0), "side": (-90.0, 10.0), "three-quarter": (-40.0, 14.0),
           "top": (-90.0, 85.0), "back": (180.0, 10.0)}


def parse_camera(spec: str) -> tuple[float, float]:
    """``front``, ``side``, ``three-quarter``, ``top``, ``back`` or ``AZIM,ELEV`` (degrees)."""
    if spec in CAMERAS:
        return CAMERAS[spec]
    try:
        az, el = (float(x) for x in spec.split(","))
        if not (math.isfinite(az) and math.isfinite(el)):
            raise ValueError
    except ValueError:
        raise ValueError(f"camera {spec!r}: expected one of {', '.join(CAMERAS)} or AZIM,ELEV "
                         "in degrees (e.g. -40,14)") from None
    return az, el


@dataclass
class Actor:
    """One robot in a rendered scene: ``parts`` moved by ``kin`` along ``track`` (anything with
    ``at(t) -> q`` and ``t``), drawn in ``rgb`` (0..1; None = the parts' own colours) with
    ``alpha``, shifted by ``offset`` [m]; ``wire``: edges only (the cage of a robot drawn over
    another), each part enlarged by ``inflate`` about its centre."""

    kin: Kinematics
    parts: list
    track: object
    rgb: tuple | None = None
    alpha: float = 1.0
    offset: np.ndarray = field(default_factory=lambda: np.zeros(3))
    label: str = ""
    wire: bool = False

    @classmethod
    def of(cls, model: RobotModel, parts: list[Part], track, inflate: float = 1.0,
           **kw) -> "Actor":
        """An actor with ``parts`` coarsened for the painter (and enlarged by ``inflate``)."""
        coarse = []
        budget = max(200, min(MAX_FACES_PER_PART, MAX_FACES_PER_ROBOT // max(len(parts), 1)))
        for p in parts:
            v, f = decimate(p.vertices, p.faces, budget)
            if inflate != 1.0:
                c = v.mean(axis=0)
                v = c + (v - c) * inflate
            coarse.append(Part(p.body, v, f, p.rgba, p.source, p.name))
        return cls(Kinematics(model), coarse, track, **kw)

    def triangles(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """World triangles (k, 3, 3) at time ``t`` and their base colours (k, 4) (of the edges,
        for a ``wire`` actor)."""
        poses = self.kin.poses(self.track.at(t))
        tris, cols = [], []
        for p in self.parts:
            R, x = poses[p.body]
            v = p.vertices @ R.T + x + self.offset
            tris.append(v[p.faces])
            rgb = self.rgb if self.rgb is not None else (p.rgba[:3] if p.rgba else DEFAULT_RGB)
            a = self.alpha * (p.rgba[3] if (p.rgba and self.rgb is None) else 1.0)
            cols.append(np.broadcast_to([*rgb, a], (len(p.faces), 4)))
        if not tris:
            return np.zeros((0, 3, 3)), np.zeros((0, 4))
        return np.concatenate(tris), np.concatenate(cols)


def extent(actors: list[Actor], times=None) -> tuple[np.ndarray, np.ndarray]:
    """World bounding box (lo, hi) of ``actors`` over ``times`` (default: t = 0). A base that
    reaches far below the moving bodies (a pedestal: more than half their height) is left out,
    or it would shrink the robot to a fraction of the picture; it is still drawn, out to the
    picture's edge."""
    moving, fixed = [], []
    for t in (times if times is not None else [0.0]):
        for act in actors:
            base = act.kin.model.base_link
            poses = act.kin.poses(act.track.at(float(t)))
            for p in act.parts:
                R, x = poses[p.body]
                (fixed if p.body == base else moving).append(p.vertices @ R.T + x + act.offset)
    if not moving and not fixed:
        return np.full(3, -0.5), np.full(3, 0.5)
    if not moving:
        pts = np.vstack(fixed)
        return pts.min(0), pts.max(0)
    m = np.vstack(moving)
    lo, hi = m.min(0), m.max(0)
    if fixed:
        f = np.vstack(fixed)
        if lo[2] - f[:, 2].min() <= 0.5 * (hi[2] - lo[2]):
            lo, hi = np.minimum(lo, f.min(0)), np.maximum(hi, f.max(0))
    return lo, hi


class Painter:
    """Frames of ``actors`` from one camera, on fixed axes (the robots' extent over ``times``
    plus a margin, or ``bounds`` = (lo, hi) when several painters must agree), ``size``
    pixels, a time stamp and a ``legend`` of (label, rgb)."""

    def __init__(self, actors: list[Actor], camera=(-40.0, 14.0), size=(480, 480),
                 times=None, stamp: bool = True, legend: list[tuple[str, tuple]] | None = None,
                 zoom: float = 1.0, bounds=None):
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from mpl_toolkits.mplot3d.art3d import Poly3DCollection

        self.actors, self.stamp = actors, stamp
        self._plt = plt
        dpi = 100
        self.fig = plt.figure(figsize=(size[0] / dpi, size[1] / dpi), dpi=dpi)
        self.fig.subplots_adjust(0, 0, 1, 1)
        self.ax = ax = self.fig.add_subplot(projection="3d", proj_type="ortho")
        az, el = camera
        ax.view_init(elev=el, azim=az)
        # Light from over the camera's right shoulder.
        a, e = np.radians(az + 30), np.radians(el + 35)
        self.light = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
        lo, hi = bounds if bounds is not None else extent(actors, times)
        lo, hi = np.array(lo, dtype=float), np.array(hi, dtype=float)
        centre = (lo + hi) / 2
        half = max(float((hi - lo).max()) / 2, 0.2) * 1.08 / zoom
        for setter, k in ((ax.set_xlim, 0), (ax.set_ylim, 1), (ax.set_zlim, 2)):
            setter(centre[k] - half, centre[k] + half)
        ax.set_box_aspect((1, 1, 1), zoom=1.25)
        ax.set_axis_off()
        self.coll = Poly3DCollection(np.zeros((0, 3, 3)), linewidths=0.0, zsort="average")
        ax.add_collection3d(self.coll)
        self.text = self.fig.text(0.03, 0.03, "", fontsize=9, family="monospace")
        if legend:
            for k, (lab, rgb) in enumerate(legend):
                self.fig.text(0.03, 0.95 - 0.045 * k, "\u25a0 " + lab, color=rgb, fontsize=8,
                              fontweight="bold", va="top")

    def frame(self, t: float, note: str | None = None) -> np.ndarray:
        """The (h, w, 3) uint8 picture at time ``t`` (``note`` replaces the time stamp)."""
        tris, cols, wires = [], [], []
        for act in self.actors:
            tri, col = act.triangles(t)
            tris.append(tri)
            cols.append(col)
            wires.append(np.full(len(tri), act.wire))
        tri, col = np.concatenate(tris), np.concatenate(cols).copy()
        wire = np.concatenate(wires)
        if len(tri):
            n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
            n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
            # Two-sided: mesh files do not agree on winding.
            shade = 0.38 + 0.62 * np.abs(n @ self.light)
            shade[wire] = 1.0
            col[:, :3] = np.clip(col[:, :3] * shade[:, None], 0, 1)
        edge = np.zeros_like(col)
        edge[wire] = col[wire]
        col[wire, 3] = 0.0
        self.coll.set_verts(tri)
        self.coll.set_facecolor(col)
        self.coll.set_edgecolor(edge)
        self.coll.set_linewidth(np.where(wire, 0.5, 0.0))
        self.text.set_text(note if note is not None else (f"t = {t:.2f} s" if self.stamp else ""))
        self.fig.canvas.draw()
        return np.asarray(self.fig.canvas.buffer_rgba())[..., :3].copy()

    def close(self) -> None:
        """Free the figure."""
        self._plt.close(self.fig)

    def __enter__(self) -> "Painter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


__all__ = ["Actor", "CAMERAS", "DEFAULT_RGB", "MAX_FACES_PER_PART", "MAX_FACES_PER_ROBOT",
           "Painter", "extent", "parse_camera"]
