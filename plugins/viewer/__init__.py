"""3-D replay in the browser: ``secact view LOG [--port P] [--follow] [--export out.gif]``.

Draws the robot model with primitive shapes (capsules between joint origins, sized by mass;
see :mod:`.geometry`), the measured robot in orange and the simulated one in blue, overlaid,
with a time slider and play controls, served on ``http://127.0.0.1:PORT`` by viser
(``pip install 'secact[view]'``). ``--follow`` draws a live run from the bus instead of the
log; ``--export`` writes a GIF or MP4 of the replay without a browser (:mod:`.export`).
"""
from __future__ import annotations

import os
import signal

import numpy as np

from secact import hookimpl
from secact.errors import ConfigError
from secact.records import CliCommand

from .geometry import Primitive, primitives
from .replay import COLORS, HOST, Track, Viewer, tracks_from_run


def _add_arguments(p) -> None:
    p.add_argument("source", metavar="LOG",
                   help="LCM log recorded by secact run (with --follow: a log or the graph "
                   "YAML of the live run, to know its channels and robot)")
    p.add_argument("--graph", metavar="GRAPH", help="graph of a log that does not carry it")
    p.add_argument("--robot", metavar="FILE", help="robot file (default: the graph's)")
    p.add_argument("--port", type=int, default=8080, help="port on 127.0.0.1 (default 8080; "
                   "the next free one if taken)")
    p.add_argument("--follow", action="store_true", help="draw a live run from the bus")
    p.add_argument("--bus", metavar="URL", help="with --follow: LCM URL (default: the graph's)")
    p.add_argument("--primary", action="store_true",
                   help="also draw the primary motion as a grey ghost")
    p.add_argument("--time", type=float, default=0.0, metavar="S", help="start at this time")
    p.add_argument("--play", action="store_true", help="start playing")
    p.add_argument("--speed", type=float, default=1.0, help="playback speed (default 1)")
    p.add_argument("--export", metavar="OUT", help="write a .gif or .mp4 of the replay and exit")
    p.add_argument("--fps", type=float, default=20.0, help="frames per second of --export")
    p.add_argument("--exit-after", type=float, metavar="S",
                   help="stop serving after S seconds (scripts, screenshots)")


def _robot(args, robot_path):
    from secact.model import RobotModelError, load_robot
    path = args.robot or robot_path
    if not path:
        raise ConfigError("no robot model: the log's graph names none; pass --robot FILE",
                          args.source)
    try:
        return load_robot(path)
    except (RobotModelError, OSError) as exc:
        raise ConfigError(f"cannot load robot: {exc}", path) from None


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


def _run(args, registry) -> int:
    if not os.path.isfile(args.source):
        raise ConfigError("file not found", args.source)
    if args.follow:
        robot_path, bus, chans, types = _live_channels(args, registry)
        model = _robot(args, robot_path)
        viewer = _viewer(model, {}, args, live_roles=list(chans))
        print(f"secact view: {viewer.url} following {', '.join(f'{r}={c}' for r, c in chans.items())} "
              f"on {bus} (Ctrl-C to stop)", flush=True)
        from .replay import follow
        got = follow(viewer, bus, chans, types, _names_map(model), exit_after=args.exit_after)
        print("secact view: followed " + ", ".join(f"{r}: {n} samples, last tick {k}"
                                                   for r, (n, k) in got.items()), flush=True)
        return 0
    from secact.plugins.report.logdata import load_log
    run = load_log(args.source, registry, args.graph)
    model = _robot(args, run.robot_path)
    roles = ("measured", "simulated") + (("primary",) if args.primary else ())
    tracks = tracks_from_run(run, model, roles)
    if not tracks:
        raise ConfigError("the log has no measured or simulated joint states to draw",
                          args.source)
    if args.export:
        from .export import export
        path = export(model, tracks, args.export, fps=args.fps)
        print(f"secact view: wrote {path}")
        return 0
    viewer = _viewer(model, tracks, args)
    print(f"secact view: {viewer.url} replaying {args.source} "
          f"({', '.join(tracks)}; {viewer.t_end:.3f} s) (Ctrl-C to stop)", flush=True)
    try:
        viewer.run_player(exit_after=args.exit_after)
    except KeyboardInterrupt:
        viewer.server.stop()
    return 0


def _viewer(model, tracks, args, live_roles=()):
    try:
        import viser  # noqa: F401
    except ImportError:
        raise ConfigError("secact view needs viser: pip install 'secact[view]'", None) from None
    viewer = Viewer(model, tracks, port=args.port, title=f"secact view: {os.path.basename(args.source)}",
                    live_roles=live_roles, start_time=args.time, play=args.play, speed=args.speed)
    # A viewer started by a script ends on SIGTERM as on Ctrl-C: cleanly, with its summary.
    # A flag, not an exception: the signal may land inside the bus's C wait or viser's stop.
    signal.signal(signal.SIGTERM, lambda signum, frame: viewer.stop())
    return viewer


@hookimpl
def secact_cli_commands():
    """The ``secact view`` sub-command."""
    return [CliCommand("view", "3-D replay of a log (or a live run) in the browser",
                       _add_arguments, _run,
                       description="Serve a 3-D replay of a recorded run on 127.0.0.1 (viser): "
                       "measured and simulated robots overlaid, with a time slider. --follow "
                       "draws a live run; --export writes a GIF or MP4.")]


__all__ = ["COLORS", "HOST", "Primitive", "Track", "Viewer", "primitives", "secact_cli_commands",
           "tracks_from_run"]
