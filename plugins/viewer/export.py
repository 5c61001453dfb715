"""``secact view --export out.gif|out.mp4`` and ``--filmstrip out.png``: the replay as pictures.

Frames are drawn offscreen (:mod:`.offscreen`: matplotlib, no browser, no GPU) with the same
meshes and colours as the web view, from a chosen camera, each with its time stamp, and written
with imageio (GIF through Pillow, MP4 through imageio-ffmpeg).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from secact.errors import ConfigError

from .offscreen import Actor, Painter
from .scene import Shown


def actors(shown: list[Shown]) -> list[Actor]:
    """The offscreen actors of a view's robots: ghosts translucent, cages as wireframes a
    little larger than the solid robot under them (as in the browser)."""
    out = []
    for s in shown:
        rgb = None if s.own_colors and any(p.rgba for p in s.parts) else \
            tuple(c / 255.0 for c in s.rgb)
        out.append(Actor.of(s.model, s.parts, s.track, rgb=rgb,
                            alpha=0.22 if s.style == "ghost" else 1.0, offset=s.offset,
                            label=s.label, wire=s.style == "cage",
                            inflate=1.15 if s.style == "cage" else 1.0))
    # Ghosts and cages last: painted over the solid robots they are drawn around.
    return sorted(out, key=lambda a: a.alpha < 1.0 or a.wire)


#: A GIF holds every frame in memory (Pillow writes it whole): a longer run is sampled more
#: sparsely and plays faster than real time (said). An MP4 is written frame by frame, uncapped.
GIF_MAX_FRAMES = 400


def frame_times(shown: list[Shown], fps: float, max_frames: int | None) -> np.ndarray:
    """Frame times at ``fps`` over the longest track, at most ``max_frames`` (``None``: no cap;
    a long run is sampled more sparsely, so the file plays faster than real time)."""
    t_end = max(float(s.track.t[-1]) for s in shown if s.track is not None)
    n = int(np.floor(t_end * fps + 1e-9)) + 1
    if max_frames is None or n <= max_frames:
        return np.arange(n) / fps
    return np.linspace(0.0, t_end, max_frames)


def iter_frames(shown: list[Shown], times: np.ndarray, camera=(-40.0, 14.0),
                size: tuple[int, int] = (640, 480)):
    """RGB frames (uint8 arrays) of the replay at ``times``, one at a time."""
    acts = actors(shown)
    # One entry per robot: a side-by-side run's ghost has its run's colour already.
    legend = [(s.label, tuple(c / 255.0 for c in s.rgb)) for s in shown
              if not s.key.endswith("_primary")]
    with Painter(acts, camera=camera, size=size, times=times[:: max(1, len(times) // 12)],
                 legend=legend) as p:
        for t in times:
            yield p.frame(float(t))


def export(shown: list[Shown], path: str | Path, fps: float = 20.0,
           camera=(-40.0, 14.0), size: tuple[int, int] = (640, 480)) -> tuple:
    """Write the replay to ``path`` (``.gif`` or ``.mp4``); returns ``(path, a line saying its
    frames and its speed)``. The file is written beside ``path`` and moved onto it when whole,
    so a failed export leaves an earlier file of that name as it was."""
    path = Path(path)
    ext = path.suffix.lower()
    if ext not in (".gif", ".mp4"):
        raise ConfigError("--export: the file must end in .gif or .mp4", str(path))
    if not any(s.track is not None for s in shown):
        raise ConfigError("--export: the log has no joint states to animate", str(path))
    try:
        import imageio.v2 as iio2
        import imageio.v3 as iio
    except ImportError:
        raise ConfigError("--export needs imageio: pip install 'secact[view]'", str(path)) from None
    times = frame_times(shown, fps, GIF_MAX_FRAMES if ext == ".gif" else None)
    path.parent.mkdir(parents=True, exist_ok=True)
    part = path.with_name(f".{path.stem}.part{path.suffix}")
    frames = iter_frames(shown, times, camera, size)
    try:
        if ext == ".gif":
            iio.imwrite(part, np.stack(list(frames)), duration=1000.0 / fps, loop=0)
        else:
            # macro_block_size 16 and an even frame size: what every H.264 player accepts.
            with iio2.get_writer(part, format="FFMPEG", fps=fps, codec="libx264",
                                 pixelformat="yuv420p", macro_block_size=16) as w:
                for f in frames:
                    w.append_data(f)
        part.replace(path)
    except Exception as exc:  # no ffmpeg backend for MP4, typically
        part.unlink(missing_ok=True)
        raise ConfigError(f"--export: cannot write {ext[1:]} ({type(exc).__name__}: {exc}); "
                          "for MP4 install imageio-ffmpeg, or export a .gif", str(path)) from None
    finally:
        frames.close()
    t_end = float(times[-1]) if len(times) else 0.0
    shown_s = (len(times) - 1) / fps if len(times) > 1 else 0.0
    speed = t_end / shown_s if shown_s > 0 else 1.0
    line = f"{len(times)} frames at {fps:g} per second"
    if speed > 1.0 + 1e-6:
        line += (f": the {t_end:.1f} s run plays {speed:.1f}x faster than real time (a GIF holds "
                 f"at most {GIF_MAX_FRAMES} frames; an .mp4 plays at real speed)")
    else:
        line += ", at real speed"
    return path, line
