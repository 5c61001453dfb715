"""Text tables of :class:`~.compute.RunMetrics`: one run in full (``secact metrics``) and
several runs side by side (``bench/motion_quality.py``, the report)."""
from __future__ import annotations

import math

from .compute import RunMetrics


def ldlj(dj: float | None) -> float | None:
    """Log dimensionless jerk ``-ln(DJ)`` (Balasubramanian et al. 2015, "On the analysis of
    movement smoothness", J. NeuroEng. Rehab. 12:112): higher is smoother; a minimum-jerk
    movement scores -ln(720) = -6.58."""
    return -math.log(dj) if dj is not None and dj > 0 else None


def _f(v, spec: str, scale: float = 1.0) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    return format(v * scale, spec)


DEG = 180.0 / math.pi

#: Rows of the side-by-side table: (label, getter(JointMetrics) -> value, format, scale).
JOINT_ROWS = [
    ("secondary RMS [deg]", lambda j: j.rms, ".3f", DEG),
    ("secondary p2p [deg]", lambda j: j.p2p, ".3f", DEG),
    ("mean sq. jerk [rad^2/s^6]", lambda j: j.msj, ".3g", 1.0),
    ("LDLJ (-ln dimensionless jerk)", lambda j: ldlj(j.dimensionless_jerk), ".2f", 1.0),
    ("lag after parent [ms]", lambda j: j.lag_s, "+.0f", 1e3),
    ("correlation with parent", lambda j: j.xcorr, "+.2f", 1.0),
    ("coherence with parent", lambda j: j.coherence, ".2f", 1.0),
    ("dynamic share (1-R^2)", lambda j: j.dynamic_share, ".2f", 1.0),
    ("power < 0.5 Hz", lambda j: j.below_low, ".2f", 1.0),
    ("power > 10 Hz", lambda j: j.above_high, ".3f", 1.0),
    ("settles after stop [s]", lambda j: _ft(j, "decay_time", settled=True), ".2f", 1.0),
    ("overshoot after stop", lambda j: _ft(j, "overshoot"), ".2f", 1.0),
    ("residual RMS after stop [deg]", lambda j: _ft(j, "residual_rms"), ".3f", DEG),
    ("residual ring ratio (2nd/1st half)", lambda j: _ft(j, "ring_ratio"), ".2f", 1.0),
    ("residual frequency [Hz]", lambda j: _ft(j, "residual_hz"), ".2f", 1.0),
]


def _ft(j, key, settled=False):
    ft = j.follow_through
    if not ft:
        return None
    if settled and not ft["settled"]:
        return math.inf  # shown as "> window"
    return ft.get(key)


def _cell(v, spec, scale, ft_window=None) -> str:
    if v == math.inf:
        return f">{ft_window:.2f}" if ft_window else "unsettled"
    return _f(v, spec, scale)


def joint_table(m: RunMetrics, joints: list[str] | None = None) -> str:
    """One run: a row per joint, a column per metric (what ``secact metrics`` prints)."""
    cols = [("joint", None), ("RMS deg", ("rms", ".3f", DEG)), ("var rad2", ("variance", ".2e", 1)),
            ("p2p deg", ("p2p", ".3f", DEG)), ("MSJ rad2/s6", ("msj", ".3g", 1)),
            ("LDLJ", None), ("parent", None), ("lag ms", ("lag_s", "+.0f", 1e3)),
            ("r", ("xcorr", "+.2f", 1)), ("coh", ("coherence", ".2f", 1)),
            ("dyn", ("dynamic_share", ".2f", 1)), ("<0.5Hz", ("below_low", ".2f", 1)),
            (">10Hz", ("above_high", ".3f", 1)), ("settle s", None), ("overshoot", None),
            ("resid deg", None), ("ring", None), ("f Hz", None)]
    rows = []
    for name in joints or list(m.joints):
        j = m.joints.get(name)
        if j is None:
            continue
        ft = j.follow_through or {}
        r = []
        for head, spec in cols:
            if spec is not None:
                r.append(_f(getattr(j, spec[0]), spec[1], spec[2]))
            elif head == "joint":
                r.append(name)
            elif head == "LDLJ":
                r.append(_f(ldlj(j.dimensionless_jerk), ".2f"))
            elif head == "parent":
                r.append(j.parent or "-")
            elif head == "settle s":
                r.append("-" if not ft else (_f(ft["decay_time"], ".2f") if ft["settled"]
                                             else f">{ft['window']:.2f}"))
            elif head == "overshoot":
                r.append(_f(ft.get("overshoot"), ".2f"))
            elif head == "resid deg":
                r.append(_f(ft.get("residual_rms"), ".3f", DEG))
            elif head == "ring":
                r.append(_f(ft.get("ring_ratio"), ".2f"))
            else:
                r.append(_f(ft.get("residual_hz"), ".2f"))
        rows.append(r)
    heads = [h for h, _ in cols]
    w = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h) for i, h in enumerate(heads)]
    line = lambda cells: "  ".join(c.ljust(w[i]) if i in (0, 6) else c.rjust(w[i])  # noqa: E731
                                   for i, c in enumerate(cells))
    return "\n".join([line(heads)] + [line(r) for r in rows])


def chain_table(m: RunMetrics) -> str:
    """One run: a row per chain (end effector)."""
    out = [f"{'chain':<12} {'ee RMS mm':>9} {'ee p2p mm':>9} {'STC':>5} {'cascade':>8} "
           f"{'ee MSJ m2/s6':>13} {'ee LDLJ':>8}  lags along the chain (parent>child ms, r)"]
    for c in m.chains:
        lags = ", ".join(f"{p}>{ch} {1e3 * lag:+.0f} ({r:+.2f})" for p, ch, lag, r in c.pairs)
        casc = sum(lag > 0 and r > 0 for *_x, lag, r in c.pairs)
        out.append(f"{c.name:<12} {_f(c.ee_rms, '.2f', 1e3):>9} {_f(c.ee_p2p, '.2f', 1e3):>9} "
                   f"{_f(c.stc, '.2f'):>5} {f'{casc}/{len(c.pairs)}':>8} "
                   f"{_f(c.ee_msj, '.3g'):>13} {_f(ldlj(c.ee_dimensionless_jerk), '.2f'):>8}  "
                   f"{lags or '-'}")
    return "\n".join(out)


def format_run(m: RunMetrics, joints: list[str] | None = None) -> str:
    """The full text of one run's metrics."""
    head = [f"{m.log}: {m.label}, {m.duration_s:.2f} s at {m.rate_hz:g} Hz; secondary motion = "
            f"measured - {m.reference}" + (f" delayed by {1e3 * m.delay_s:.0f} ms"
                                           if m.delay_s is not None else "")
            + (f"; primary stops at {m.stop_s:.2f} s" if m.stop_s is not None
               else "; the primary does not stop (no follow-through)")]
    head += [f"note: {n}" for n in m.notes]
    return "\n".join(head + [joint_table(m, joints), "", chain_table(m), m.summary_line()])


def comparison_table(ms: list[RunMetrics], labels: list[str], joints: list[str],
                     chain: str | None = None) -> str:
    """Several runs side by side: rows = (joint, metric) for ``joints``, then the chain rows for
    ``chain`` (default: the chain holding the first joint); a column per run."""
    w0 = 44
    wc = max(11, *(len(lab) + 1 for lab in labels))
    out = [f"{'':<{w0}}" + "".join(f"{lab:>{wc}}" for lab in labels)]
    for jn in joints:
        out.append(jn)
        for lab, get, spec, scale in JOINT_ROWS:
            cells = []
            for m in ms:
                j = m.joints.get(jn)
                v = get(j) if j is not None else None
                win = (j.follow_through or {}).get("window") if j is not None else None
                cells.append(_cell(v, spec, scale, win))
            out.append(f"  {lab:<{w0 - 2}}" + "".join(f"{c:>{wc}}" for c in cells))
    cname = chain
    if cname is None:
        for m in ms:
            cname = next((c.name for c in m.chains if joints and joints[0] in c.joints), cname)
            if cname:
                break
    if cname:
        out.append(f"chain {cname}")
        rows = [("end-effector secondary RMS [mm]", lambda c: _f(c.ee_rms, ".2f", 1e3)),
                ("end-effector secondary extent [mm]", lambda c: _f(c.ee_p2p, ".2f", 1e3)),
                ("STC (weighted |r| parent/child)", lambda c: _f(c.stc, ".2f")),
                ("pairs that cascade (lag>0, r>0)", lambda c: f"{sum(lag > 0 and r > 0 for *_x, lag, r in c.pairs)}/{len(c.pairs)}"),
                ("end-effector mean sq. jerk [m^2/s^6]", lambda c: _f(c.ee_msj, ".3g")),
                ("end-effector LDLJ", lambda c: _f(ldlj(c.ee_dimensionless_jerk), ".2f"))]
        for lab, get in rows:
            cells = []
            for m in ms:
                c = next((c for c in m.chains if c.name == cname), None)
                cells.append(get(c) if c is not None else "-")
            out.append(f"  {lab:<{w0 - 2}}" + "".join(f"{c:>{wc}}" for c in cells))
    out.append(f"{'transport delay [ms]':<{w0}}" + "".join(
        f"{_f(m.delay_s, '.0f', 1e3):>{wc}}" for m in ms))
    return "\n".join(out)
