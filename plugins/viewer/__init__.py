"""3-D replay in the browser: ``secact view LOG [LOG ...] [--follow] [--export out.mp4]``.

Draws the robot as its URDF shows it (visual meshes and primitives, :mod:`.meshes`), or with
capsules between joint origins when the robot file has no visuals (:mod:`.geometry`). One log:
the measured robot solid, the simulated one as a blue cage, the primary motion as a grey ghost
(``--primary``). Several logs: side by side (``--layout row``) or overlaid, one colour per run,
one time slider (:mod:`.scene`). Served on ``http://127.0.0.1:PORT`` by viser
(``pip install 'secact[view]'``). ``--follow`` draws a live run from the bus; ``--export``
writes a GIF or MP4 and ``--filmstrip`` a PNG strip, rendered offscreen (:mod:`.offscreen`).
"""
from __future__ import annotations

import argparse
import math
import os
import signal

import numpy as np

from secact import hookimpl
from secact.errors import ConfigError
from secact.records import CliCommand

from .filmstrip import DEFAULT_FRAMES
from .geometry import Primitive, primitives
from .meshes import GEOMETRIES, Part, robot_parts
from .replay import HOST, Track, Viewer, tracks_from_run
from .scene import COLORS, LAYOUTS, Shown, one_run, several_runs


def _add_arguments(p) -> None:
    p.add_argument("source", metavar="LOG", nargs="+",
                   help="LCM log(s) recorded by secact run (several: side by side); a .urdf or "
                   "robot .yaml to look at the robot itself; with --follow: one log or the "
                   "graph YAML of the live run, to know its channels and robot")
    p.add_argument("--graph", metavar="GRAPH", help="graph of a log that does not carry it")
    p.add_argument("--robot", metavar="FILE", help="robot file (default: the graph's)")
    p.add_argument("--geometry", choices=GEOMETRIES, default="auto",
                   help="draw the URDF's visuals, capsules, or visuals when there are any "
                   "(default auto)")
    p.add_argument("--layout", choices=LAYOUTS, default="row",
                   help="several logs: robots in a row (default) or overlaid")
    p.add_argument("--role", choices=("measured", "simulated"), default="measured",
                   help="several logs: which robot of each run to draw (default measured)")
    p.add_argument("--port", type=int, default=8080, help="port on 127.0.0.1 (default 8080; "
                   "the next free one if taken)")
    p.add_argument("--follow", action="store_true", help="draw a live run from the bus")
    p.add_argument("--bus", metavar="URL", help="with --follow: LCM URL (default: the graph's)")
    p.add_argument("--fps", type=float, default=None,
                   help="frames per second of --export (default 20) and of --follow's drawing "
                   "(default 30)")
    p.add_argument("--primary", action="store_true",
                   help="also draw the primary motion as a ghost")
    p.add_argument("--time", type=float, default=0.0, metavar="S", help="start at this time")
    p.add_argument("--play", action="store_true", help="start playing")
    p.add_argument("--speed", type=float, default=1.0, help="playback speed (default 1)")
    p.add_argument("--export", metavar="OUT", help="write a .gif or .mp4 of the replay and exit")
    p.add_argument("--filmstrip", metavar="PNG", help="write a strip of frames (a row per log) "
                   "and exit")
    p.add_argument("--times", metavar="T,T,...", help="--filmstrip: the times [s] (default: "
                   f"{DEFAULT_FRAMES} evenly over the motion and the push)")
    p.add_argument("--camera", default="three-quarter", metavar="VIEW",
                   help="--export/--filmstrip camera: front, side, three-quarter, top, back or "
                   "AZIM,ELEV in degrees (default three-quarter)")
    p.add_argument("--size", default="640x480", metavar="WxH", help="--export frame size")
    p.add_argument("--exit-after", type=float, metavar="S",
                   help="stop serving after S seconds (scripts, screenshots)")


_MODELS: dict = {}


def _robot(args, robot_path, where=None):
    """The model of ``--robot`` or else ``robot_path`` (loaded once per file)."""
    from secact.model import RobotModelError, load_robot
    path = args.robot or robot_path
    if not path:
        raise ConfigError("no robot model: the log's graph names none; pass --robot FILE", where)
    key = os.path.abspath(path)
    if key not in _MODELS:
        try:
            _MODELS[key] = load_robot(path)
        except (RobotModelError, OSError) as exc:
            raise ConfigError(f"cannot load robot: {exc}", path) from None
    return _MODELS[key]


def _names_map(model):
    index = {n: i for i, n in enumerate(model.joint_names)}

    def mapped(names, q):
        out = np.zeros(model.dof)
        for n, v in zip(names, q):
            i = index.get(n)
            if i is not None:
                out[i] = v
        return out
    return mapped


def _live_channels(args, registry):
    """(robot path, bus URL, {role: wire channel}, {role: msg type}) for --follow."""
    from secact import msgs
    if args.source.endswith((".yaml", ".yml")):
        from secact.graph import load_graph
        g = load_graph(args.source, registry)
        chans = {}
        for ch, w in g.writers.items():
            if g.channel_types[ch] is not msgs.joint_state_t:
                continue
            kind = g.nodes[w].node_type.kind
            role = "simulated" if kind == "technique" else "measured"
            # The driver's republished state wins over the emulator's raw sensor channel.
            if role not in chans or kind == "driver":
                chans[role] = g.channel_prefix + ch
        robot = str(g.robot_path) if g.robot_path else None
        bus = args.bus or g.bus
    else:
        from secact.plugins.report.logdata import load_log
        run = load_log(args.source, registry, args.graph)
        prefix = (run.graph_data or {}).get("channel_prefix", "")
        chans = {r: prefix + run.first(r).channel for r in ("measured", "simulated")
                 if run.first(r) is not None}
        robot = run.robot_path
        bus = args.bus or (run.graph_data or {}).get("bus")
    if not bus or bus.startswith("memq"):
        raise ConfigError("--follow needs a bus shared between processes: pass --bus "
                          "'udpm://239.255.76.67:7667?ttl=0' (the run must use the same)",
                          args.source)
    if not chans:
        raise ConfigError("--follow: no joint-state channel to draw", args.source)
    return robot, bus, chans, {r: msgs.joint_state_t for r in chans}


def _robot_file(path: str) -> bool:
    """Whether ``path`` is a robot file (URDF, or a YAML robot file) rather than a log."""
    if path.lower().endswith(".urdf"):
        return True
    if path.lower().endswith((".yaml", ".yml")):
        from secact.yamlsrc import load_yaml
        try:
            doc, _ = load_yaml(path)
        except ConfigError:
            return False
        return isinstance(doc, dict) and ("links" in doc or "urdf" in doc)
    return False


def _items(args, registry) -> list[tuple]:
    """``(label, model, parts, tracks)`` for every source (a log, or a robot file at rest)."""
    from secact.plugins.report.logdata import load_log
    from secact.plugins.report.metrics import unique_labels
    roles = ("measured", "simulated") + (("primary",) if args.primary or
                                         len(args.source) > 1 or args.filmstrip else ())
    from secact.plugins.report.logdata import merge_parts
    loaded = [src if _robot_file(src) else load_log(src, registry, args.graph)
              for src in args.source]
    # the logs of a graph split over processes are drawn as the one run they are (as metrics
    # and report measure them), where the first of its parts was given
    merged, joined = merge_parts([x for x in loaded if not isinstance(x, str)])
    for line in joined:
        print(f"secact view: {line}")
    of_part = {part: m for m in merged for part in (m.parts or [m.path])}
    order, seen = [], set()
    for x in loaded:
        m = x if isinstance(x, str) else of_part.get(x.path, x)
        if id(m) not in seen:
            seen.add(id(m))
            order.append(m)
    runs, items = [], []
    for run in order:
        if isinstance(run, str):
            src = run
            model = _robot(argparse.Namespace(robot=None), src)
            runs.append((os.path.basename(src), model,
                         {"measured": Track("measured", np.zeros(1), np.zeros((1, model.dof)))}))
            continue
        src = run.parts[0] if run.parts else run.path
        model = _robot(args, run.robot_path, src)
        tracks = tracks_from_run(run, model, roles)
        if not any(r in tracks for r in ("measured", "simulated")):
            raise ConfigError("the log has no measured or simulated joint states to draw", src)
        runs.append((run, model, tracks))
    logs = [r for r, _, _ in runs if not isinstance(r, str)]
    labels = iter(unique_labels(logs)) if logs else iter(())
    parts_of: dict[int, list] = {}
    for r, model, tracks in runs:
        label = r if isinstance(r, str) else next(labels)
        if id(model) not in parts_of:
            parts_of[id(model)] = robot_parts(model, args.geometry)
            if not parts_of[id(model)]:
                raise ConfigError("--geometry visual: the robot has no visual geometry to draw "
                                  "(use --geometry auto for capsules)", model.source or None)
        items.append((label, model, parts_of[id(model)], tracks, r))
    return items


def _shown(args, items) -> list[Shown]:
    if len(items) == 1:
        label, model, parts, tracks, _ = items[0]
        keep = {r: t for r, t in tracks.items() if r != "primary" or args.primary}
        return one_run(model, parts, keep)
    return several_runs([it[:4] for it in items], role=args.role, layout=args.layout,
                        primary=args.primary)


def _camera(args):
    from .offscreen import parse_camera
    try:
        return parse_camera(args.camera)
    except ValueError as exc:
        raise ConfigError(f"--camera: {exc}", None) from None


def _size(spec: str) -> tuple[int, int]:
    try:
        w, h = (int(x) for x in spec.lower().split("x"))
        if w < 64 or h < 64:
            raise ValueError
    except ValueError:
        raise ConfigError(f"--size {spec!r}: expected WIDTHxHEIGHT in pixels, at least 64x64 "
                          "(e.g. 640x480)", None) from None
    # H.264 wants even sizes; a multiple of 16 avoids the encoder's resizing.
    return w - w % 16, h - h % 16


def _filmstrip(args, items) -> str:
    from .filmstrip import default_times, render_strip, strip_rows
    if not args.filmstrip.lower().endswith((".png", ".jpg", ".jpeg")):
        raise ConfigError("--filmstrip: the file must end in .png or .jpg", args.filmstrip)
    shown_items = [it[:4] for it in items]
    t_end = max(float(t.t[-1]) for it in items for t in it[3].values())
    if args.times:
        try:
            times = [float(x) for x in args.times.split(",") if x.strip()]
        except ValueError:
            raise ConfigError(f"--times {args.times!r}: expected seconds separated by commas "
                              "(e.g. 0.5,1.5,2.5)", None) from None
        if not times:
            raise ConfigError("--times: no time given (e.g. 0.5,1.5,2.5)", None)
        outside = [t for t in times if not (math.isfinite(t) and 0 <= t <= t_end + 1e-9)]
        if outside:
            raise ConfigError(f"--times: {outside[0]:g} s is not a time of the run "
                              f"(0 .. {t_end:.2f} s)", "<command line>")
        marks: set = set()
    else:
        times, marks = default_times(t_end, [it[4] for it in items if not isinstance(it[4], str)])
    rows = strip_rows(shown_items, primary=True, role=args.role)
    img = render_strip(rows, times, camera=_camera(args), marks=marks)
    from PIL import Image
    os.makedirs(os.path.dirname(os.path.abspath(args.filmstrip)), exist_ok=True)
    Image.fromarray(img).save(args.filmstrip)
    return f"secact view: wrote {args.filmstrip} ({len(rows)} row(s) x {len(times)} frames)"


#: How much lower than a normal process a live viewer runs (os.nice): on a 2-core machine a
#: viewer at the run's own priority had taken the run from 6-10 % to 22-58 % late ticks.
FOLLOW_NICE = 10


def _below_the_run() -> None:
    """Lower this process's CPU priority: the run it follows must not wait for its drawing
    (a run under SCHED_FIFO never does; an ordinary one shares the CPUs with it)."""
    try:
        os.nice(FOLLOW_NICE)
    except OSError:   # not permitted here: drawn at the run's priority
        pass


def _check_numbers(args) -> None:
    """Refuse a number option no view can use, before anything starts (a port out of range had
    hung the viewer for good; a speed off the slider, a traceback; NaN, served forever)."""
    def bad(flag, value, want):
        raise ConfigError(f"{flag} {value:g}: expected {want}", "<command line>")
    if not 1 <= args.port <= 65535:
        bad("--port", args.port, "a port number 1..65535")
    if not (math.isfinite(args.speed) and SPEED_MIN <= args.speed <= SPEED_MAX):
        bad("--speed", args.speed, f"a playback speed {SPEED_MIN:g}..{SPEED_MAX:g}")
    if args.fps is not None and not (math.isfinite(args.fps) and 0 < args.fps <= 240):
        bad("--fps", args.fps, "frames per second, above 0 and at most 240")
    if not (math.isfinite(args.time) and args.time >= 0):
        bad("--time", args.time, "a time of the run >= 0 [s]")
    if args.exit_after is not None and not (math.isfinite(args.exit_after)
                                            and args.exit_after > 0):
        bad("--exit-after", args.exit_after, "seconds, above 0")


#: The replay's playback speeds (its slider's range).
SPEED_MIN, SPEED_MAX = 0.05, 4.0


def _run(args, registry) -> int:
    _check_numbers(args)
    from secact.outputs import check_output_files
    for src in args.source:
        if not os.path.isfile(src):
            raise ConfigError("file not found", src)
    check_output_files([("--export", args.export), ("--filmstrip", args.filmstrip)],
                       [("the log", src) for src in args.source])
    if args.follow:
        if len(args.source) > 1:
            raise ConfigError("--follow draws one live run: give one log or graph", None)
        args.source = args.source[0]
        _below_the_run()
        robot_path, bus, chans, types = _live_channels(args, registry)
        model = _robot(args, robot_path, args.source)
        parts = robot_parts(model, args.geometry)
        shown = one_run(model, parts, {r: None for r in chans})
        viewer = _viewer(shown, args)
        following = ", ".join(f"{r}={c}" for r, c in chans.items())
        print(f"secact view: {viewer.url} following {following} "
              f"on {bus} (Ctrl-C to stop)", flush=True)
        from .replay import follow
        got = follow(viewer, bus, chans, types, _names_map(model), exit_after=args.exit_after,
                     fps=args.fps or 30.0)
        print("secact view: followed " + ", ".join(
            f"{r}: {n} samples, last tick {k}" for r, (n, k) in got.items() if r != "_draw"),
            flush=True)
        d = got.get("_draw")
        if d:
            print(f"secact view: drew {d[0]} frames ({d[1]:.1f} per second)", flush=True)
        return 0
    items = _items(args, registry)
    if args.filmstrip:
        print(_filmstrip(args, items))
        return 0
    shown = _shown(args, items)
    if args.export:
        from .export import export
        path, line = export(shown, args.export, fps=args.fps or 20.0, camera=_camera(args),
                            size=_size(args.size))
        print(f"secact view: wrote {path} ({line})")
        return 0
    viewer = _viewer(shown, args)
    what = ", ".join(s.label for s in shown if not s.key.endswith("_primary"))
    print(f"secact view: {viewer.url} replaying {' '.join(args.source)} "
          f"({what}; {viewer.t_end:.3f} s) (Ctrl-C to stop)", flush=True)
    try:
        viewer.run_player(exit_after=args.exit_after)
    except KeyboardInterrupt:
        viewer.server.stop()
    return 0


def _viewer(shown, args):
    try:
        import viser  # noqa: F401
    except ImportError:
        raise ConfigError("secact view needs viser: pip install 'secact[view]'", None) from None
    srcs = [args.source] if isinstance(args.source, str) else args.source
    name = os.path.basename(srcs[0]) if len(srcs) == 1 else f"{len(srcs)} runs"
    viewer = Viewer(shown, port=args.port, title=f"secact view: {name}",
                    start_time=args.time, play=args.play, speed=args.speed)
    # A viewer started by a script ends on SIGTERM as on Ctrl-C: cleanly, with its summary.
    # A flag, not an exception: the signal may land inside the bus's C wait or viser's stop.
    signal.signal(signal.SIGTERM, lambda signum, frame: viewer.stop())
    return viewer


@hookimpl
def secact_cli_commands():
    """The ``secact view`` sub-command."""
    return [CliCommand("view", "3-D replay of a log (or a live run) in the browser",
                       _add_arguments, _run,
                       description="Serve a 3-D replay of recorded runs on 127.0.0.1 (viser), "
                       "drawn with the URDF's visual meshes (capsules without): one log with "
                       "measured and simulated robots overlaid, several logs side by side, one "
                       "time slider. --follow draws a live run; --export writes a GIF or MP4, "
                       "--filmstrip a PNG strip of frames.")]


__all__ = ["COLORS", "GEOMETRIES", "HOST", "Part", "Primitive", "Shown", "Track", "Viewer",
           "one_run", "primitives", "robot_parts", "secact_cli_commands", "several_runs",
           "tracks_from_run"]
