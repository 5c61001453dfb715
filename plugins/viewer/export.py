"""``secact view --export out.gif|out.mp4``: the replay as an animation for papers and talks.

Frames are drawn offscreen with matplotlib's 3-D axes (no browser, no GPU), the same primitive
robots and colours as the web view, and written with imageio (GIF through Pillow; MP4 needs
``imageio-ffmpeg``).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from secact.errors import ConfigError
from secact.model import Kinematics, RobotModel

from .geometry import primitives, world_segments
from .replay import COLORS, LABELS, Track


def render_frames(model: RobotModel, tracks: dict[str, Track], fps: float = 20.0,
                  max_frames: int = 400, size: tuple[int, int] = (480, 480)):
    """RGB frames (uint8 arrays) of the replay at ``fps``, at most ``max_frames`` (longer runs
    are sampled more sparsely so the file stays small)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    kin, prims = Kinematics(model), primitives(model)
    t_end = max(float(tr.t[-1]) for tr in tracks.values())
    n = int(np.floor(t_end * fps + 1e-9)) + 1
    if n <= max_frames:
        times = np.arange(n) / fps
    else:  # sample a long run more sparsely; the file then plays faster than real time
        times, n = np.linspace(0.0, t_end, max_frames), max_frames
    dpi = 80
    fig = plt.figure(figsize=(size[0] / dpi, size[1] / dpi), dpi=dpi)
    # Draw in the order given (measured under simulated), not by matplotlib's depth sort.
    ax = fig.add_subplot(projection="3d", proj_type="ortho", computed_zorder=False)
    # Fixed limits from the first pose: a moving frame would make the motion unreadable.
    pts = np.vstack([np.r_[a, b].reshape(2, 3) for a, b, r in
                     world_segments(kin, prims, np.zeros(model.dof))])
    centre, half = (pts.max(0) + pts.min(0)) / 2, max(np.ptp(pts, axis=0).max() / 2, 0.3) * 1.1
    pt_per_m = 0.8 * size[1] / dpi * 72 / (2 * half)
    # The measured robot as thick strokes, the simulated one as thin strokes on top, so both
    # show where they agree (the web view uses a wire cage for the same reason).
    thin = {"measured": 1.0, "simulated": 0.4, "primary": 1.6}
    lines = {}
    for z, role in enumerate(tracks):
        segs = world_segments(kin, prims, tracks[role].q[0])
        c = np.array(COLORS.get(role, (200, 0, 200))) / 255.0
        lines[role] = []
        for k, (a, b, r) in enumerate(segs):
            lw = float(np.clip(2 * r * pt_per_m, 2.0, 14.0)) * thin.get(role, 1.0)
            (ln,) = ax.plot(*np.c_[a, b], color=c, lw=lw, solid_capstyle="round", zorder=2 + z,
                            alpha=0.35 if role == "primary" else 1.0,
                            label=LABELS.get(role, role) if k == 0 else None)
            lines[role].append(ln)
    for setter, k in ((ax.set_xlim, 0), (ax.set_ylim, 1), (ax.set_zlim, 2)):
        setter(centre[k] - half, centre[k] + half)
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=12, azim=-40)
    ax.set_axis_off()
    ax.legend(loc="upper left", fontsize=8, frameon=False)
    title = ax.set_title("", fontsize=9)
    frames = []
    for t in times:
        for role, tr in tracks.items():
            for ln, (a, b, r) in zip(lines[role], world_segments(kin, prims, tr.at(t))):
                ln.set_data_3d(*np.c_[a, b])
        title.set_text(f"t = {t:.2f} s")
        fig.canvas.draw()
        frames.append(np.asarray(fig.canvas.buffer_rgba())[..., :3].copy())
    plt.close(fig)
    return frames, fps


def export(model: RobotModel, tracks: dict[str, Track], path: str | Path, fps: float = 20.0,
           max_frames: int = 400) -> Path:
    """Write the replay to ``path`` (``.gif`` or ``.mp4``); returns the path."""
    path = Path(path)
    ext = path.suffix.lower()
    if ext not in (".gif", ".mp4"):
        raise ConfigError("--export: the file must end in .gif or .mp4", str(path))
    if not tracks:
        raise ConfigError("--export: the log has no joint states to animate", str(path))
    try:
        import imageio.v3 as iio
    except ImportError:
        raise ConfigError("--export needs imageio: pip install 'secact[view]'", str(path)) from None
    frames, fps = render_frames(model, tracks, fps, max_frames)
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        if ext == ".gif":
            iio.imwrite(path, np.stack(frames), duration=1000.0 / fps, loop=0)
        else:
            iio.imwrite(path, np.stack(frames), fps=fps)
    except Exception as exc:  # no ffmpeg/pyav backend for MP4, typically
        raise ConfigError(f"--export: cannot write {ext[1:]} ({type(exc).__name__}: {exc}); "
                          "for MP4 install imageio-ffmpeg, or export a .gif", str(path)) from None
    return path
