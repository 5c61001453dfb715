"""Filmstrips: the robot at chosen times, one row per run, as the paper shows secondary action.

A strip is a grid of offscreen renderings (:mod:`.offscreen`): a column per time, a row per run,
every panel from the same camera on the same axes, so a row reads as motion and a column
compares runs at one instant. The default times are spread evenly over the motion, plus the
start and the peak of a push when the run has one. ``secact view LOG... --filmstrip out.png``
writes one; ``secact report`` embeds them (``secact.plugins.report.filmstrips``).
"""
from __future__ import annotations

import numpy as np

from .export import actors
from .offscreen import Painter, extent
from .scene import Shown, one_run, several_runs

#: Frames spread over the motion when no times are given.
DEFAULT_FRAMES = 6
#: Pixels of one panel (width, height).
PANEL = (180, 220)


def push_times(run) -> list[float]:
    """Start of the first push of a decoded run (from its ground truth) and the peak of the
    deflection it causes (its end when the push analysis has none), or []."""
    truth = run.first("push_truth")
    if truth is None or not len(truth):
        return []
    mag = np.linalg.norm(truth.fields["force"], axis=1)
    on = np.flatnonzero(mag > 0)
    if not len(on):
        return []
    t = truth.t(run.rate_hz)
    start = float(t[on[0]])
    out = [start]
    try:
        from secact.plugins.report.metrics import push_figures
        figs = push_figures(run)
    except Exception:  # the analysis is an extra: the push start alone still shows the push
        figs = []
    # The peak of the joint that deflects most (the push's own answer, not a joint it missed).
    figs = [f for f in figs if np.isfinite(f.peak_time) and f.peak_time > 0]
    if figs:
        out.append(start + float(max(figs, key=lambda f: abs(f.peak_deg)).peak_time))
    else:
        out.append(float(t[on[-1]]))
    return out


#: Seconds shown after the primary motion (or a push) ends: the follow-through.
SETTLE_S = 1.0
#: Joint speed [rad/s] of the primary motion above which it is moving.
MOVING_SPEED = 0.05


def motion_end(runs, t_end: float) -> float:
    """Where the frames of a strip end: ``SETTLE_S`` after the last moment any run's primary
    motion moves or a push ends, at most ``t_end`` (a 60 s log whose swing takes its first 4 s
    had been shown at 0, 12, ..., 60 s: the robot at rest in every frame); ``t_end`` for runs
    without a primary motion."""
    ends = []
    for r in runs:
        p = r.first("primary")
        if p is not None and len(p) and "qd" in p.fields:
            moving = np.flatnonzero(np.nanmax(np.abs(p.fields["qd"]), axis=1) > MOVING_SPEED)
            if len(moving):
                ends.append(float(p.t(r.rate_hz)[moving[-1]]))
        truth = r.first("push_truth")
        if truth is not None and len(truth):
            on = np.flatnonzero(np.linalg.norm(truth.fields["force"], axis=1) > 0)
            if len(on):
                ends.append(float(truth.t(r.rate_hz)[on[-1]]))
    return min(t_end, max(ends) + SETTLE_S) if ends else t_end


def default_times(t_end: float, runs=(), n: int = DEFAULT_FRAMES) -> tuple[list[float], set]:
    """``n`` times evenly over the motion (from 0 to :func:`motion_end`) and the push times of
    the first run with a push; returns the sorted times and the set of those that are push
    times."""
    t_end = motion_end(runs, t_end)
    even = list(np.linspace(0.0, t_end, n)) if n > 1 else [t_end / 2]
    push: list[float] = []
    for r in runs:
        push = push_times(r)
        if push:
            break
    # A push time replaces an even time closer than a third of the spacing (no near-twins).
    gap = t_end / max(n - 1, 1) / 3
    even = [t for t in even if all(abs(t - p) > gap for p in push)]
    times = sorted({round(float(t), 3) for t in even + push})
    return times, {round(p, 3) for p in push}


def strip_rows(items: list[tuple], primary: bool = True, role: str = "measured"
               ) -> list[tuple[str, list[Shown]]]:
    """Rows of a strip from ``(label, model, parts, tracks)`` per run: one run in its roles'
    colours (the robot of ``role`` and, with ``primary``, the task motion as a ghost), several
    runs one colour each (as side by side in the view), every robot on its own spot."""
    if len(items) == 1:
        label, model, parts, tracks = items[0]
        keep = {r: tr for r, tr in tracks.items()
                if r == role or (primary and r == "primary")}
        if role not in keep:  # a run without that role: whatever robot it has
            keep.update({r: tr for r, tr in tracks.items() if r != "primary"})
        return [(label, one_run(model, parts, keep))]
    shown = several_runs(items, role=role, layout="overlay", primary=primary)
    return [(label, [s for s in shown if s.key.split("_")[0] == f"run{k}"])
            for k, (label, *_rest) in enumerate(items)]


def render_strip(rows: list[tuple[str, list[Shown]]], times: list[float], camera=(-40.0, 14.0),
                 panel: tuple[int, int] = PANEL, marks: set = frozenset(),
                 title: str | None = None):
    """The strip as an (h, w, 3) uint8 image: a row per ``(label, robots)``, a column per time
    (times in ``marks`` are labelled as push frames)."""
    from PIL import Image, ImageDraw, ImageFont

    acts = [actors(shown) for _, shown in rows]
    # One set of axes for every panel: the union of every row's extent over the times.
    boxes = [extent(a, times) for a in acts if a]
    lo = np.min([b[0] for b in boxes], axis=0)
    hi = np.max([b[1] for b in boxes], axis=0)
    label_w, head_h = 150, 24 + (22 if title else 0)
    pw, ph = panel
    img = Image.new("RGB", (label_w + pw * len(times), head_h + ph * len(rows)), "white")
    draw = ImageDraw.Draw(img)
    try:
        font = ImageFont.load_default(size=13)
    except TypeError:  # Pillow < 10.1
        font = ImageFont.load_default()
    if title:
        draw.text((6, 4), title, fill=(30, 30, 30), font=font)
    for c, t in enumerate(times):
        lab = f"t = {t:.2f} s" + (" push" if round(t, 3) in marks else "")
        draw.text((label_w + c * pw + 8, head_h - 20), lab,
                  fill=(179, 89, 0) if round(t, 3) in marks else (30, 30, 30), font=font)
    for r, ((label, shown), a) in enumerate(zip(rows, acts)):
        y = head_h + r * ph
        color = tuple(shown[0].rgb) if len(rows) > 1 and shown else (30, 30, 30)
        draw.text((6, y + ph // 2 - 8), label, fill=color, font=font)
        if not a:
            continue
        with Painter(a, camera=camera, size=panel, stamp=False, bounds=(lo, hi)) as p:
            for c, t in enumerate(times):
                img.paste(Image.fromarray(p.frame(float(t))), (label_w + c * pw, y))
    return np.asarray(img)


__all__ = ["DEFAULT_FRAMES", "PANEL", "default_times", "push_times", "render_strip",
           "strip_rows"]
