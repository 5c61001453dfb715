"""The report page: matplotlib figures (Agg) embedded as base64 PNG in one offline HTML file.

Nothing on the page loads from anywhere: the style is inline, there is no script, and every
plot is a ``data:image/png;base64`` URI, so the file can be mailed, archived with the log or
opened on a lab machine without a network.
"""
from __future__ import annotations

import base64
import datetime as _dt
import html
import io
import math
import warnings
from pathlib import Path

import numpy as np

from .design_section import design_section

from .logdata import ROLE_LABELS, RunLog
from .motion import motion_section
from .metrics import (table1_joints, interventions, late_counts, push_figures, table1_row,
                      unique_labels)

#: Line styles per role, shared by every plot (and by the viewer's colours, see
#: ``secact.plugins.viewer``): measured orange, simulated blue, primary black dashed.
STYLE = {
    "primary": dict(color="#222222", ls="--", lw=1.2),
    "simulated": dict(color="#2870dc", ls="-", lw=1.4),
    "measured": dict(color="#e6781e", ls="-", lw=1.4),
    "robot_command": dict(color="#8a8a8a", ls=":", lw=1.0),
}

_CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,Helvetica,Arial,sans-serif;
margin:0 auto;max-width:1180px;padding:18px 28px;color:#1d1d1f;background:#fff}
h1{font-size:1.6em;margin:.2em 0}h2{font-size:1.25em;border-bottom:2px solid #e6781e;
padding-bottom:3px;margin-top:1.6em}h3{font-size:1.05em;margin-top:1.2em}
table{border-collapse:collapse;margin:.6em 0;font-size:.92em}
th,td{border:1px solid #ccc;padding:3px 9px;text-align:right}
th{background:#f3f3f3}td.l,th.l{text-align:left}
img.plot{max-width:100%;border:1px solid #eee;margin:.4em 0}
.muted{color:#777}.ok{color:#1a7f37}.warn{color:#b35900;font-weight:600}
code{background:#f5f5f5;padding:0 3px}
"""


def _plt():
    import matplotlib
    matplotlib.use("Agg")  # headless; must happen before pyplot is imported anywhere
    import matplotlib.pyplot as plt
    return plt


def _png(fig) -> str:
    """The figure as a ``data:`` URI (and closed, so long reports do not pile up figures)."""
    plt = _plt()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=80, metadata={"Software": None})
    plt.close(fig)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def _img(uri: str, alt: str, cls: str = "plot") -> str:
    return f'<img class="{cls}" alt="{html.escape(alt)}" src="{uri}">'


def _deg(q: np.ndarray, name: str, prismatic: set[str]) -> np.ndarray:
    return q if name in prismatic else np.degrees(q)


def joint_figure(run: RunLog, prismatic: set[str] = frozenset()) -> str | None:
    """Primary vs simulated vs measured (and the command sent to the robot) for every joint."""
    names = run.joint_names
    if not names:
        return None
    plt = _plt()
    cols = 4 if len(names) > 6 else min(len(names), 3)
    rows = math.ceil(len(names) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols, 2.2 * rows + 0.6), sharex=True,
                             squeeze=False)
    handles = {}
    for ax, name in zip(axes.flat, names):
        for role in ("primary", "robot_command", "simulated", "measured"):
            s = run.first(role)
            if s is None:
                continue
            q = s.joint(name)
            if q is None:
                continue
            (h,) = ax.plot(s.t(run.rate_hz), _deg(q, name, prismatic), label=ROLE_LABELS[role],
                           **STYLE[role])
            handles[role] = h
        ax.set_title(name, fontsize=9)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    for ax in axes.flat[len(names):]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]", fontsize=8)
    for r in range(rows):
        axes[r][0].set_ylabel("deg", fontsize=8)
    order = [r for r in ("primary", "simulated", "measured", "robot_command") if r in handles]
    fig.legend([handles[r] for r in order], [ROLE_LABELS[r] for r in order], loc="upper center",
               ncol=len(order), fontsize=9, frameon=False)
    # Fixed margins: tight_layout on a 16-panel grid costs seconds per report.
    fig.subplots_adjust(left=0.06, right=0.99, bottom=0.5 / fig.get_figheight(),
                        top=1 - 0.55 / fig.get_figheight(), wspace=0.28, hspace=0.45)
    return _png(fig)


def intervention_figure(run: RunLog) -> str | None:
    """The driver's intervention counters over the run (from SECACT_STATUS) and how far the
    command sent to the robot is from the command it was asked for."""
    sent = run.first("robot_command")
    asked = run.first("technique_command") or run.first("primary")
    drivers = interventions(run)
    if sent is None and not drivers:
        return None
    plt = _plt()
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(11, 4.8), sharex=True)
    drawn = False
    for node in drivers:
        st = run.status[node]
        t = np.array(st.ticks, dtype=float) / run.rate_hz
        for key in sorted({k for c in st.counters for k in c}):
            if key in ("late_inputs", "late_ticks") or key.startswith("decode_errors"):
                continue
            v = np.array([c.get(key, 0) for c in st.counters])
            if v.any():
                a1.step(t, v, where="post", label=f"{node}: {key}")
                drawn = True
    if not drawn:
        a1.text(0.5, 0.5, "no interventions: every counter of the driver stayed 0",
                ha="center", va="center", transform=a1.transAxes, color="#1a7f37")
    else:
        a1.legend(fontsize=8, ncol=3)
    a1.set_ylabel("count")
    a1.set_title("driver interventions (cumulative, from SECACT_STATUS)", fontsize=10)
    a1.grid(alpha=0.3)
    if sent is not None and asked is not None:
        joints = [n for n in sent.names if n in asked.names]
        aq = asked.at_ticks(sent.tick)
        d = np.stack([sent.joint(j) - aq[:, asked.names.index(j)] for j in joints], axis=1)
        with np.errstate(invalid="ignore"), warnings.catch_warnings():
            # a tick before the asked command's first sample is NaN in every joint: no point
            warnings.simplefilter("ignore", RuntimeWarning)
            worst = np.nanmax(np.abs(d), axis=1)
        a2.plot(sent.t(run.rate_hz), np.degrees(worst), color="#b00020", lw=1.2)
        a2.set_ylabel("deg")
        a2.set_title(f"largest |command sent to the robot - {ROLE_LABELS[asked.role]}| over "
                     "the joints (ramp, limits, rate limiting)", fontsize=10)
    a2.set_xlabel("time [s]")
    a2.grid(alpha=0.3)
    fig.tight_layout()
    return _png(fig)


def push_figure(run: RunLog) -> str | None:
    """Push ground truth (emulator) against estimates (estimator nodes), where present."""
    truth = run.first("push_truth")
    ests = run.role("push_estimate")
    if truth is None and not ests:
        return None
    ref = truth if truth is not None else ests[0]
    mag = np.linalg.norm(ref.fields["force"], axis=1)
    if truth is not None and not np.any(mag > 0) and not ests:
        return None
    plt = _plt()
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(11, 4.8), sharex=True)
    for s, style in [(truth, dict(color="#222", lw=1.6, label="ground truth"))] + \
            [(e, dict(lw=1.2, ls="--", label=f"estimate {e.channel}")) for e in ests]:
        if s is None:
            continue
        a1.plot(s.t(run.rate_hz), np.linalg.norm(s.fields["force"], axis=1), **style)
    a1.set_ylabel("|F| [N]")
    a1.set_title("external force (sum over wrenches)", fontsize=10)
    a1.legend(fontsize=8)
    a1.grid(alpha=0.3)
    tau = np.nanmax(np.abs(ref.fields["tau_ext"]), axis=0) if len(ref) else np.array([])
    top = [ref.names[i] for i in np.argsort(-tau)[:3] if tau[i] > 0]
    for k, j in enumerate(top):
        c = f"C{k}"
        a2.plot(ref.t(run.rate_hz), ref.joint(j, "tau_ext"), color=c, lw=1.5, label=f"{j} truth")
        for e in ests:
            v = e.joint(j, "tau_ext")
            if v is not None:
                a2.plot(e.t(run.rate_hz), v, color=c, ls="--", lw=1.1, label=f"{j} {e.channel}")
    a2.set_ylabel("tau_ext [N m]")
    a2.set_xlabel("time [s]")
    a2.set_title("generalized external torque, most loaded joints", fontsize=10)
    if top:
        a2.legend(fontsize=8, ncol=3)
    a2.grid(alpha=0.3)
    fig.tight_layout()
    return _png(fig)


def comparison_figure(runs: list[RunLog], labels: list[str], dofs=None) -> str | None:
    """The Table I DOFs of every run on one set of axes (measured), one colour per run."""
    plt = _plt()
    dofs = [d for d in (dofs or table1_joints(runs)[0]) if any(r.first("measured") is not None and
                                          r.first("measured").joint(d) is not None for r in runs)]
    if not dofs:
        return None
    fig, axes = plt.subplots(len(dofs), 1, figsize=(11, 2.2 * len(dofs) + 0.4), sharex=True,
                             squeeze=False)
    for ax, d in zip(axes[:, 0], dofs):
        for k, (r, lab) in enumerate(zip(runs, labels)):
            m = r.first("measured")
            q = m.joint(d) if m is not None else None
            if q is not None:
                ax.plot(m.t(r.rate_hz), np.degrees(q), color=f"C{k}", lw=1.3, label=lab)
        ax.set_ylabel(f"{d}\n[deg]", fontsize=8)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8, ncol=min(4, len(runs)))
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle("measured Table I DOFs, every run", fontsize=10)
    fig.tight_layout()
    return _png(fig)


# ---------------------------------------------------------------------- HTML
def _fmt(v, spec: str) -> str:
    return "&ndash;" if v is None or (isinstance(v, float) and not math.isfinite(v)) else \
        format(v, spec)


def _table(head: list[str], rows: list[list[str]], left_cols: int = 1, cls: str = "") -> str:
    th = "".join(f'<th class="{"l" if i < left_cols else ""}">{h}</th>' for i, h in enumerate(head))
    body = "".join("<tr>" + "".join(f'<td class="{"l" if i < left_cols else ""}">{c}</td>'
                                    for i, c in enumerate(r)) + "</tr>" for r in rows)
    return f'<table class="{cls}"><thead><tr>{th}</tr></thead><tbody>{body}</tbody></table>'


def table1_html(runs: list[RunLog], labels: list[str], dofs=None, primary=None) -> str:
    """Table I: one column per run (technique), rows = Table I DOF variances and RMS error of
    the primary joints (the DOFs and primary joints from :func:`table1_joints`)."""
    dofs, primary = table1_joints(runs, dofs, primary)
    rows_ = [table1_row(r, lab, dofs, primary) for r, lab in zip(runs, labels)]
    head = ["DOF"] + [html.escape(r.label) for r in rows_]
    body = [[f"{html.escape(d)} variance [rad&sup2;]"] + [_fmt(r.variance[d], ".3e") for r in rows_]
            for d in dofs]
    what = "right-arm" if list(primary) == ["right_*"] else "primary-joint"
    body.append([f"{what} RMS tracking error [rad]"] + [_fmt(r.rms_error, ".4f") for r in rows_])
    return _table(head, body, cls="table1")


def _push_table(runs: list[RunLog], labels: list[str]) -> str:
    rows = []
    for r, lab in zip(runs, labels):
        for p in push_figures(r):
            rows.append([html.escape(lab), p.joint, f"{p.push_start:.3f} &ndash; {p.push_end:.3f}",
                         f"{p.peak_force:.0f}", f"{p.peak_deg:+.2f}", f"{1e3 * p.peak_time:.0f}",
                         f"{1e3 * p.damp_time:.0f}", f"{p.oscillations:g}",
                         _fmt(p.estimate_rms, ".3f")])
    if not rows:
        return ""
    return _table(["run", "joint", "push [s]", "peak |F| [N]", "peak deflection [deg]",
                   "peak at [ms]", "damped after [ms]", "oscillations",
                   "estimate RMS error [N m]"], rows, left_cols=2, cls="push")


def _channels_table(run: RunLog) -> str:
    rows = []
    for s in run.series.values():
        rows.append([f"<code>{html.escape(s.channel)}</code>", s.msg_type,
                     html.escape(s.writer or "?"), html.escape(s.writer_kind or "?"),
                     html.escape(ROLE_LABELS.get(s.role, s.role or "-")), str(len(s))])
    return _table(["channel", "type", "written by", "kind", "shown as", "messages"], rows,
                  left_cols=5)


def _status_table(run: RunLog) -> str:
    late = late_counts(run)
    if not late:
        return '<p class="muted">The log holds no SECACT_STATUS heartbeats.</p>'
    rt = any("late_ticks" in v for v in late.values())
    head = ["node", "kind", "late inputs"] + (["late ticks"] if rt else []) + \
        ["decode errors", "final state", "counters"]
    states = {0: "starting", 1: "ready", 2: "running", 3: "held", 4: "done", 5: "FAULT"}
    rows = []
    for node, v in late.items():
        st = run.status[node]
        li = v["late_inputs"]
        others = html.escape(", ".join(f"{k}={c}" for k, c in st.final.items()
                                       if k != "late_inputs" and c)) or "&ndash;"
        row = [html.escape(node), html.escape(run.node_kinds.get(node, "?")),
               f'<span class="{"warn" if li else "ok"}">{li}</span>']
        if rt:
            row.append(str(v.get("late_ticks", "&ndash;")))
        row += [str(v.get("decode_errors", 0)), states.get(st.state, str(st.state)),
                others]
        rows.append(row)
    return _table(head, rows, left_cols=2)


def _run_section(run: RunLog, label: str, idx: int, prismatic: set[str]) -> str:
    t_end = run.ticks / run.rate_hz
    src = {"log": "recorded in the log (SECACT_GRAPH)", "file": "from --graph",
           "inferred": "not recorded: roles inferred from channel types and names"}[run.graph_source]
    parts = [f'<h2 id="run{idx}">{html.escape(label)}: graph <code>{html.escape(run.name)}</code></h2>',
             f'<p>log <code>{html.escape(run.path)}</code>; {run.ticks} ticks at '
             f'{run.rate_hz:g} Hz ({t_end:.3f} s); graph {src}.</p>']
    if run.undecoded:
        parts.append('<p class="warn">undecodable events: ' + html.escape(
            ", ".join(f"{k}={v}" for k, v in run.undecoded.items())) + "</p>")
    parts.append("<h3>Channels</h3>" + _channels_table(run))
    parts.append("<h3>Late ticks and late inputs (SECACT_STATUS)</h3>" + _status_table(run))
    if not any("late_ticks" in v for v in late_counts(run).values()):
        parts.append('<p class="muted">Late ticks are counted by realtime runs only and are '
                     'not in this log\'s status messages; see the run summary.</p>')
    uri = joint_figure(run, prismatic)
    if uri:
        parts.append("<h3>Joint angles: primary vs simulated vs measured</h3>" +
                     _img(uri, f"joint angles of {run.name}"))
    drivers = interventions(run)
    if drivers:
        rows = [[html.escape(n)] + [html.escape(", ".join(f"{k}={v}" for k, v in c.items()) or
                                                "&ndash;")] for n, c in drivers.items()]
        parts.append("<h3>Driver interventions</h3>" + _table(["driver", "counters at the end"],
                                                               rows, left_cols=2))
    uri = intervention_figure(run)
    if uri:
        parts.append(_img(uri, f"driver interventions of {run.name}"))
    uri = push_figure(run)
    if uri:
        parts.append("<h3>Pushes: estimates vs ground truth</h3>" +
                     _img(uri, f"pushes of {run.name}"))
        if not run.role("push_estimate"):
            parts.append('<p class="muted">No estimator in this graph: ground truth only.</p>')
    parts.append(design_section(run))
    return "\n".join(parts)


def render_report(runs: list[RunLog], title: str | None = None, dofs=None,
                  primary=None) -> str:
    """The whole HTML page for one or more decoded runs; ``dofs`` / ``primary`` choose Table I's
    joints (default: from the runs, :func:`~.metrics.table1_joints`)."""
    labels = unique_labels(runs)
    prismatic: set[str] = set()
    for r in runs:  # prismatic joints are plotted in m, not degrees
        if r.robot_path:
            try:
                from secact.model import load_robot
                prismatic |= {j.name for j in load_robot(r.robot_path).joints if j.is_prismatic}
            except Exception:
                pass
    title = title or ("secact report: " + ", ".join(r.name for r in runs))
    now = _dt.datetime.now().strftime("%Y-%m-%d %H:%M")
    out = [f"<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\">"
           f"<title>{html.escape(title)}</title><style>{_CSS}</style></head><body>",
           f"<h1>{html.escape(title)}</h1>",
           f'<p class="muted">made by <code>secact report</code> on {now} from '
           f'{len(runs)} log(s). Angles in degrees unless stated.</p>']
    if len(runs) > 1:
        out.append("<ul>" + "".join(f'<li><a href="#run{i}">{html.escape(lab)}</a>: '
                                    f"<code>{html.escape(r.path)}</code></li>"
                                    for i, (r, lab) in enumerate(zip(runs, labels))) + "</ul>")
    t1_dofs, t1_primary = table1_joints(runs, dofs, primary)
    out.append("<h2>Table I: secondary motion of " + html.escape(", ".join(t1_dofs) or "-") +
               ", tracking of " + html.escape(", ".join(t1_primary) or "-") + "</h2>")
    out.append(table1_html(runs, labels, t1_dofs, t1_primary))
    out.append('<p class="muted">Variance of the measured angle over the run; RMS of measured '
               'minus primary over the primary joints and every tick (as '
               '<code>bench/tennis_table.py</code>). DOFs: the joints the primary motion does '
               'not move with the most measured motion, unless <code>--dofs</code> names them; '
               'primary joints: those the runs\' graphs declare (a technique\'s '
               '<code>primary_joints</code>), else those the primary motion moves, unless '
               '<code>--primary</code> names them (SIMON: the paper\'s shoulder, elbow and wrist '
               'X, right arm).</p>')
    push = _push_table(runs, labels)
    if push:
        out.append("<h2>Push responses</h2>" + push)
    if len(runs) > 1:
        uri = comparison_figure(runs, labels, t1_dofs)
        if uri:
            out.append(_img(uri, "Table I DOFs of every run"))
    out.append(motion_section(runs, labels, _table, _img, _png))
    from .filmstrips import filmstrip_html
    out.append(filmstrip_html(runs, labels))
    for i, (r, lab) in enumerate(zip(runs, labels)):
        out.append(_run_section(r, lab, i, prismatic))
    out.append("</body></html>\n")
    return "\n".join(out)


def write_report(runs: list[RunLog], out: str | Path, title: str | None = None, dofs=None,
                 primary=None) -> Path:
    """Render and write the page; returns its path."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(render_report(runs, title, dofs, primary), encoding="utf-8")
    return out
