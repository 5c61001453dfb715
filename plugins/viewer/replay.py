"""The 3-D replay: tracks of joint angles from a log (or the live bus) drawn by viser.

viser serves its web client from the installed package (a single self-contained page), so
nothing is fetched at run time; the server binds to 127.0.0.1 only: a replay is for the person
at this machine, not for the lab network.
"""
from __future__ import annotations

import logging
import threading
import time
from dataclasses import dataclass

import numpy as np

from secact.model import Kinematics, RobotModel

from .geometry import Primitive, matrix_to_wxyz, primitives, segment_pose
from .meshes import decimate
from .scene import Shown

HOST = "127.0.0.1"
#: Faces per mesh sent to the browser (CAD meshes beyond it are coarsened).
BROWSER_MAX_FACES_PER_PART = 20000


@dataclass
class Track:
    """Joint angles of one robot over time, in the model's joint order."""

    role: str
    t: np.ndarray      # (n,) graph time [s]
    q: np.ndarray      # (n, dof)

    def at(self, t: float) -> np.ndarray:
        """The sample at or before time ``t`` (the first one before the track starts)."""
        i = int(np.searchsorted(self.t, t, side="right")) - 1
        return self.q[max(0, min(i, len(self.t) - 1))]


_log = logging.getLogger("secact.view")


def tracks_from_run(run, model: RobotModel, roles=("measured", "simulated")) -> dict[str, Track]:
    """The tracks of a decoded :class:`~secact.plugins.report.logdata.RunLog` for ``roles``,
    mapped by joint name onto ``model`` (joints a channel lacks stay at 0)."""
    out = {}
    for role in roles:
        s = run.first(role)
        if s is None or not len(s):
            continue
        q = np.zeros((len(s), model.dof))
        lacking, nonfinite = [], []
        for i, name in enumerate(model.joint_names):
            col = s.joint(name)
            if col is None:
                lacking.append(name)
                continue
            if not np.all(np.isfinite(col)):
                nonfinite.append(f"{name} ({int(np.sum(~np.isfinite(col)))})")
            q[:, i] = np.nan_to_num(col)
        if len(lacking) == model.dof:
            # another robot's log (or a robot file edited since): a robot frozen at 0 in
            # every frame, exit 0, had been all one saw
            from secact.errors import ConfigError
            raise ConfigError(f"channel {s.channel} has none of robot '{model.name}''s joints "
                              f"(it has {', '.join(list(s.names)[:4])}...): give the log's "
                              f"robot with --robot", run.path)
        if lacking:
            _log.warning("%s: channel %s lacks joint(s) %s of robot '%s': drawn at 0",
                         run.path, s.channel, ", ".join(lacking), model.name)
        if nonfinite:
            _log.warning("%s: channel %s has NaN/infinite samples (count) on %s: drawn at 0 "
                         "there", run.path, s.channel, ", ".join(nonfinite))
        out[role] = Track(role, s.t(run.rate_hz), q)
    return out


class RobotScene:
    """One robot of a view in a viser scene: a frame per body carrying its shapes.

    Parts made from URDF visuals are drawn as viser meshes (their own colours for a robot shown
    with ``own_colors``); a robot without visuals keeps the primitive capsules, spheres and
    boxes of :mod:`.geometry`, drawn with viser's own primitives.
    """

    def __init__(self, server, shown: Shown):
        self.shown = shown
        self.kin = Kinematics(shown.model)
        self.offset = np.asarray(shown.offset, dtype=float)
        self.frames = {}
        # Overlaid robots share their surfaces wherever they agree; drawing the cage a little
        # larger as a wireframe shows both instead of flickering z-fighting.
        opacity, inflate, wire = {"solid": (None, 1.0, False), "cage": (None, 1.2, True),
                                  "ghost": (0.25, 1.4, False)}[shown.style]
        if shown.parts and all(p.source == "capsule" for p in shown.parts):
            self._primitives(server, primitives(shown.model), shown.rgb, opacity, inflate, wire)
        else:
            self._meshes(server, shown, opacity, inflate, wire)

    def _frame(self, server, body):
        fr = self.frames.get(body)
        if fr is None:
            fr = self.frames[body] = server.scene.add_frame(f"/{self.shown.key}/{body}",
                                                            show_axes=False)
        return fr

    def _meshes(self, server, shown, opacity, inflate, wire):
        for k, p in enumerate(shown.parts):
            self._frame(server, p.body)
            rgb = shown.rgb
            if shown.own_colors and p.rgba is not None:
                rgb = tuple(int(round(255 * c)) for c in p.rgba[:3])
            # A browser on a laptop (or SwiftShader in CI) draws some 10^5 triangles smoothly.
            v, f = decimate(p.vertices, p.faces, BROWSER_MAX_FACES_PER_PART)
            if inflate != 1.0:  # a cage a little larger than the part, about its centre
                c = v.mean(axis=0)
                v = c + (v - c) * (1.0 + 0.5 * (inflate - 1.0))
            server.scene.add_mesh_simple(f"/{shown.key}/{p.body}/m{k}", v.astype(np.float32),
                                         f.astype(np.uint32), color=rgb, opacity=opacity,
                                         wireframe=wire, side="double", cast_shadow=not wire)

    def _primitives(self, server, prims, color, opacity, inflate, wireframe):
        prims = [Primitive(p.body, p.kind, p.a, p.b, p.radius * inflate,
                           tuple(np.asarray(p.size) + 2 * p.radius * (inflate - 1)))
                 for p in prims]
        key = self.shown.key
        for k, p in enumerate(prims):
            self._frame(server, p.body)
            base = f"/{key}/{p.body}/s{k}"
            if p.kind == "capsule":
                wxyz, centre, length = segment_pose(p.a, p.b)
                if length > 0:
                    server.scene.add_cylinder(base + "c", radius=p.radius, height=length,
                                              color=color, wxyz=wxyz, position=centre,
                                              radial_segments=16, opacity=opacity,
                                              wireframe=wireframe, cast_shadow=not wireframe)
                for e, pt in (("a", p.a), ("b", p.b)):
                    server.scene.add_icosphere(base + e, radius=p.radius, color=color,
                                               position=pt, subdivisions=1 if wireframe else 2,
                                               opacity=opacity, wireframe=wireframe,
                                               cast_shadow=not wireframe)
            elif p.kind == "sphere":
                server.scene.add_icosphere(base, radius=p.radius, color=color, position=p.a,
                                           subdivisions=2, opacity=opacity, wireframe=wireframe,
                                           cast_shadow=not wireframe)
            else:
                server.scene.add_box(base, color=color, dimensions=p.size, position=p.a,
                                     opacity=opacity, wireframe=wireframe,
                                     cast_shadow=not wireframe)

    def set_q(self, q) -> None:
        """Move every body to its pose at joint angles ``q``."""
        poses = self.kin.poses(q)
        for body, fr in self.frames.items():
            R, p = poses[body]
            fr.wxyz = matrix_to_wxyz(R)
            fr.position = p + self.offset

    def set_visible(self, visible: bool) -> None:
        """Show or hide the whole robot."""
        for fr in self.frames.values():
            fr.visible = visible


def _extent(shown: list[Shown]) -> tuple[np.ndarray, np.ndarray]:
    """World bounding box of every robot at q = 0."""
    pts = [np.zeros((1, 3))]
    for s in shown:
        poses = Kinematics(s.model).poses(np.zeros(s.model.dof))
        for p in s.parts:
            R, x = poses[p.body]
            pts.append(p.vertices @ R.T + x + s.offset)
    pts = np.vstack(pts)
    return pts.min(axis=0), pts.max(axis=0)


class Viewer:
    """A viser server showing robots (:class:`~.scene.Shown`), one time slider for all of them
    and play controls.

    Robots with a track replay it; robots without one (``--follow``) are fed by :meth:`push`
    and there is no slider.
    """

    def __init__(self, shown: list[Shown], port: int = 8080, title: str = "secact view",
                 start_time: float = 0.0, play: bool = False, speed: float = 1.0):
        import viser  # optional dependency: pip install 'secact[view]'

        self.shown = shown
        self.server = viser.ViserServer(host=HOST, port=port, label=title, verbose=False)
        self.port = self.server.get_port()
        srv = self.server
        # No share button: it would open a tunnel to viser's public relay.
        srv.gui.configure_theme(control_layout="floating", show_logo=False,
                                show_share_button=False, brand_color=(90, 90, 90),
                                control_width="medium")
        srv.scene.set_up_direction("+z")
        lo, hi = _extent(shown)
        span = float(max(hi[0] - lo[0], hi[1] - lo[1], 3.0))
        srv.scene.add_grid("/ground", width=span + 1.0, height=span + 1.0, cell_size=0.25,
                           section_size=1.0)
        self.robots = {s.key: RobotScene(srv, s) for s in shown}
        top, width = float(hi[2]), float(hi[1] - lo[1])
        centre = (lo + hi) / 2
        if width > 1.5:  # side by side: back off to see the whole row, from the front
            d = 0.75 * width + 0.5
            srv.initial_camera.position = (centre[0] + d, centre[1] - 0.25 * d, 0.8 * top + 0.3)
        else:  # front three-quarter view of the whole robot, close enough to see the arms
            srv.initial_camera.position = (1.45, -0.95, 0.8 * top + 0.2)
        srv.initial_camera.look_at = (float(centre[0]), float(centre[1]), 0.62 * top)
        # One legend entry and one checkbox per run (side by side: a run's ghost goes with it).
        groups: dict[str, list[Shown]] = {}
        for s in shown:
            groups.setdefault(s.key.split("_")[0] if s.key.startswith("run") else s.key,
                              []).append(s)
        legend = " &nbsp; ".join(
            f'<span style="color:rgb{tuple(g[0].rgb)};font-weight:700">&#9632; {g[0].label}</span>'
            for g in groups.values())
        srv.gui.add_html(f"<div style='font-size:0.9em'>{legend}</div>")
        for g in groups.values():
            robots = [self.robots[s.key] for s in g]
            cb = srv.gui.add_checkbox(f"show {g[0].label}", True)
            cb.on_update(lambda ev, robots=robots, cb=cb: [r.set_visible(cb.value)
                                                            for r in robots])
        tracks = [s.track for s in shown if s.track is not None]
        self.t_end = max((float(tr.t[-1]) for tr in tracks if len(tr.t)), default=0.0)
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self.slider = None
        if tracks:
            dt = min((float(np.median(np.diff(tr.t))) for tr in tracks if len(tr.t) > 1),
                     default=0.001)
            self.slider = srv.gui.add_slider("time [s]", 0.0, max(self.t_end, dt), dt,
                                             float(np.clip(start_time, 0.0, self.t_end)))
            self.playing = srv.gui.add_checkbox("play", play)
            self.speed = srv.gui.add_slider("speed", 0.05, 4.0, 0.05, float(speed))
            self.readout = srv.gui.add_markdown("")
            self.slider.on_update(lambda ev: self.show(self.slider.value))
            self.show(self.slider.value)
        else:
            self.readout = srv.gui.add_markdown("waiting for the live run ...")
            for s in shown:
                self.robots[s.key].set_q(np.zeros(s.model.dof))

    @property
    def url(self) -> str:
        """Where the page is served."""
        return f"http://{HOST}:{self.port}/"

    def show(self, t: float) -> None:
        """Pose every robot at time ``t`` of its track."""
        with self._lock, self.server.atomic():
            for s in self.shown:
                if s.track is not None:
                    self.robots[s.key].set_q(s.track.at(t))
            self.readout.content = f"t = {t:.3f} s of {self.t_end:.3f} s"

    def push(self, key: str, q, tick: int) -> None:
        """Live mode: pose robot ``key`` (its role) at ``q`` (model joint order) for ``tick``."""
        robot = self.robots.get(key)
        if robot is None:
            return
        with self._lock, self.server.atomic():
            robot.set_q(q)
            self.readout.content = f"live: tick {tick}"

    def run_player(self, fps: float = 30.0, exit_after: float | None = None) -> None:
        """Advance the slider while ``play`` is ticked (looping); return after ``exit_after``
        seconds or on :meth:`stop` (Ctrl-C also ends it)."""
        t0 = time.monotonic()
        period = 1.0 / fps
        try:
            while not self._stop.is_set():
                if exit_after is not None and time.monotonic() - t0 > exit_after:
                    break
                if self.slider is not None and self.playing.value and self.t_end > 0:
                    t = self.slider.value + self.speed.value * period
                    self.slider.value = t if t <= self.t_end else 0.0
                time.sleep(period)
        finally:
            self.server.stop()

    def stop(self) -> None:
        """Make :meth:`run_player` return."""
        self._stop.set()


def follow(viewer: Viewer, bus_url: str, channels: dict[str, str], msg_types: dict[str, type],
           names_map, exit_after: float | None = None, fps: float = 30.0) -> dict[str, tuple]:
    """Live mode: subscribe to ``channels`` (role -> wire channel) on ``bus_url`` and draw the
    latest sample of each at ``fps`` until ``exit_after`` seconds or Ctrl-C.

    The run never waits for the viewer: the bus is UDP multicast, and the viewer keeps up by
    dropping: it only stores each message's bytes (decoding a 1 kHz stream would cost more
    than drawing), drains everything queued, and decodes and draws the newest sample of each
    role once per display frame. Returns, per role, (samples received, last tick), and under
    ``_draw`` (frames drawn, frames per second).
    """
    import lcm

    lc = lcm.LCM(bus_url)
    raw: dict[str, bytes] = {}
    counts: dict[str, int] = {r: 0 for r in channels}
    last_tick: dict[str, int] = {}

    def handler(role):
        def on(channel, data):
            raw[role] = data
            counts[role] += 1
        return on

    subs = [lc.subscribe(ch, handler(role)) for role, ch in channels.items()]
    period = 1.0 / fps
    t0 = time.monotonic()
    next_draw, drawn, first_draw, last_draw = t0, 0, None, None
    try:
        while not viewer._stop.is_set() and (exit_after is None or
                                             time.monotonic() - t0 < exit_after):
            try:
                wait = max(0.0, next_draw - time.monotonic())
                if lc.handle_timeout(max(1, int(1000 * wait))) > 0:
                    # Drain what is queued, but never past the next frame.
                    while time.monotonic() < next_draw and lc.handle_timeout(0) > 0:
                        pass
            except OSError:
                # A signal (SIGTERM -> stop) interrupts the wait with EINTR; anything else
                # on the bus is transient for a viewer, so keep listening.
                continue
            now = time.monotonic()
            if now < next_draw or not raw:
                continue
            next_draw = now + period
            for role, data in list(raw.items()):
                try:
                    m = msg_types[role].decode(data)
                except Exception:
                    continue  # a malformed packet on a live bus is skipped, not fatal
                last_tick[role] = int(m.tick)
                viewer.push(role, names_map(list(m.names), m.q), int(m.tick))
            raw.clear()
            drawn += 1
            first_draw, last_draw = first_draw or now, now
    except KeyboardInterrupt:
        pass
    finally:
        for s in subs:
            lc.unsubscribe(s)
        viewer.server.stop()
    # The rate while there was something to draw (not the idle time before and after a run).
    span = (last_draw - first_draw) if drawn > 1 else 0.0
    out: dict[str, tuple] = {r: (counts[r], last_tick.get(r, -1)) for r in channels}
    out["_draw"] = (drawn, (drawn - 1) / span if span > 0 else 0.0)
    return out
