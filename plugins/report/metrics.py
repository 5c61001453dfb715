"""Figures computed from a decoded run: Table I of the paper, push responses, tracking, counts.

Table I (tennis swing): the variance of the measured left shoulder X, elbow X and wrist X
angles [rad^2] (how much secondary motion the passive arm shows) and the RMS tracking error of
the right arm against the primary motion [rad] (how well the task is still done). Computed the
same way as ``bench/tennis_table.py``, but from LCM logs.

For any other robot, :func:`table1_joints` chooses the joints from the runs: the *primary*
joints are those the runs' graphs declare (a technique's ``primary_joints``), else those the
primary motion moves; the *secondary* DOFs shown are the other joints with
the largest measured variance over the runs (or both are given, ``secact report --dofs
--primary``).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from secact.errors import ConfigError
from secact.namematch import selected, selects

from .logdata import RunLog

#: The DOFs whose variance Table I lists.
TABLE1_DOFS = ("left_shoulder_x", "left_elbow_x", "left_wrist_x")
#: The joints whose tracking Table I judges (fnmatch patterns).
TABLE1_TRACKED = ("right_*",)


#: A joint counts as moved by the primary motion when its range there exceeds this [rad].
PRIMARY_RANGE = 1e-3


def _matching(names, patterns) -> list:
    return selected(patterns, list(names))


def table1_joints(runs: list[RunLog], dofs=None, primary=None, n: int = 3) -> tuple:
    """``(secondary DOFs, primary patterns)`` Table I shows for ``runs``.

    Given ``dofs`` / ``primary`` (names or fnmatch patterns) win. Else: on a robot with the
    paper's DOFs (SIMON), the paper's choice (:data:`TABLE1_DOFS`, ``right_*``); otherwise the
    primary joints are those whose primary motion spans more than :data:`PRIMARY_RANGE` in any
    run, and the DOFs the ``n`` other joints with the largest measured variance summed over the
    runs (the secondary DOFs with the most motion)."""
    measured = [r.first("measured") for r in runs]
    names = next((list(m.names) for m in measured if m is not None), [])
    for flag, given in (("--dofs", dofs), ("--primary", primary)):
        unknown = [d for d in (given or []) if names and not _matching(names, [d])]
        if unknown:   # a row of "-" for a joint the robot does not have says nothing
            from secact.errors import did_you_mean
            raise ConfigError(f"{flag}: {unknown[0]!r} is no joint of the logged robot"
                              f"{did_you_mean(unknown[0], names)}", runs[0].path)
    if dofs:   # patterns expanded in place, the given order kept
        dofs = list(dict.fromkeys(x for d in dofs for x in (_matching(names, [d]) or [d])))
    moved = set()
    for r in runs:
        p = r.first("primary")
        if p is not None and len(p):
            q = p.fields["q"]
            moved |= {nm for nm, span in zip(p.names, np.ptp(q, axis=0)) if span > PRIMARY_RANGE}
    # the primary joints the runs' graphs declare (a designed graph's, or a lab's
    # primary_joints): a design given --primary leaves joints the motion moves to the
    # technique, whose motion is secondary, not tracking error (1.1 rad had been said so)
    declared = set(_matching(names, declared_primary(runs))) if names else set()
    if not dofs and not primary and all(d in names for d in TABLE1_DOFS):
        # the paper's tracked arm, over the joints the primary motion moves in it: a joint of
        # it the motion holds still swings as secondary motion under a low-gain technique, and
        # had counted as tracking error (5.5x the figure bench/tennis_table.py prints)
        arm = _matching(names, TABLE1_TRACKED)
        return list(TABLE1_DOFS), [nm for nm in arm if nm in (declared or moved)] or arm
    if not primary:
        primary = [nm for nm in names if nm in (declared or moved)]
    prim = set(_matching(names, primary))
    if not dofs:
        score = np.zeros(len(names))
        for m in measured:
            if m is not None and len(m) and list(m.names) == names:
                score += np.nanvar(m.fields["q"], axis=0)
        order = [names[i] for i in np.argsort(-score, kind="stable") if names[i] not in prim]
        dofs = order[:n]
    return list(dofs), list(primary)


def declared_primary(runs: list[RunLog]) -> list[str]:
    """The primary joints the runs' graphs declare: each technique node's ``primary_joints``
    param (names or patterns), in the order first given; empty when none does."""
    out: list = []
    for r in runs:
        nodes = (r.graph_data or {}).get("nodes") or {}
        for name, node in nodes.items():
            if r.node_kinds.get(name) != "technique" or not isinstance(node, dict):
                continue
            given = (node.get("params") or {}).get("primary_joints")
            if isinstance(given, str):
                given = [given]
            for j in given or []:
                if isinstance(j, str) and j not in out:
                    out.append(j)
    return out


@dataclass
class Table1Row:
    """One run's Table I figures; a value is None where the log lacks the joint or channel."""

    label: str
    log: str
    variance: dict[str, float | None]
    rms_error: float | None
    tracked: list[str] = field(default_factory=list)


def tracking_error(run: RunLog, patterns=TABLE1_TRACKED) -> tuple[float | None, list[str]]:
    """RMS of measured minus primary angle over the joints matching ``patterns`` and every
    measured tick [rad], and the joints used; (None, []) without both channels."""
    meas, prim = run.first("measured"), run.first("primary")
    if meas is None or prim is None or not len(meas) or not len(prim):
        return None, []
    joints = [n for n in meas.names if n in prim.names
              and any(selects(p, n, meas.names) for p in patterns)]
    if not joints:
        return None, []
    pq = prim.at_ticks(meas.tick)
    err = np.stack([meas.joint(j) - pq[:, prim.names.index(j)] for j in joints], axis=1)
    return float(np.sqrt(np.nanmean(err ** 2))), joints


def table1_row(run: RunLog, label: str | None = None, dofs=TABLE1_DOFS,
               tracked=TABLE1_TRACKED) -> Table1Row:
    """Table I figures of one run (measured state; primary motion for the tracking error) for
    the secondary ``dofs`` and the ``tracked`` joints (patterns); see :func:`table1_joints`."""
    meas = run.first("measured")
    var = {}
    for d in dofs:
        col = meas.joint(d) if meas is not None else None
        var[d] = float(np.nanvar(col)) if col is not None and len(col) else None
    rms, joints = tracking_error(run, tracked) if tracked else (None, [])
    return Table1Row(label or run.technique, run.path, var, rms, joints)


def unique_labels(runs: list[RunLog]) -> list[str]:
    """Column labels for several runs: the technique, disambiguated by graph name if needed."""
    labels = [r.technique for r in runs]
    for i, lab in enumerate(labels):
        if labels.count(lab) > 1:
            labels[i] = f"{lab} ({runs[i].name})"
    seen: dict[str, int] = {}
    for i, lab in enumerate(labels):  # same technique and graph twice: number them
        if labels.count(lab) > 1:
            seen[lab] = seen.get(lab, 0) + 1
            labels[i] = f"{lab} #{seen[lab]}"
    return labels


@dataclass
class PushFigures:
    """The answer of one joint to the pushes of a run (``secact.plugins.hw_robot.analysis``),
    plus the peak ground-truth force and, if an estimator ran, the RMS estimation error."""

    joint: str
    push_start: float
    push_end: float
    peak_force: float
    peak_deg: float
    peak_time: float
    damp_time: float
    oscillations: float
    estimate_rms: float | None = None


def push_figures(run: RunLog, joints: list[str] | None = None) -> list[PushFigures]:
    """Push-response figures of ``joints`` (default: the torso joints, else the joints with the
    largest ground-truth external torque) for the push in the log; [] when there is none."""
    truth, meas = run.first("push_truth"), run.first("measured")
    if truth is None or meas is None or not len(truth):
        return []
    mag = np.linalg.norm(truth.fields["force"], axis=1)
    if not np.any(mag > 0):
        return []
    try:
        from secact.plugins.hw_robot.analysis import push_response, push_window
    except ImportError:  # the analysis lives with the hardware plugin; without it, no figures
        return []
    tt = truth.t(run.rate_hz)
    t0, t1 = push_window(tt, mag)
    if joints is None:
        joints = [n for n in meas.names if n.startswith("torso")]
        if not joints:
            tau = np.nanmax(np.abs(truth.fields["tau_ext"]), axis=0)
            joints = [truth.names[i] for i in np.argsort(-tau)[:2]]
    est = run.first("push_estimate")
    est_rms = None
    if est is not None and len(est) and est.names == truth.names:
        e = est.at_ticks(truth.tick, "tau_ext") - truth.fields["tau_ext"]
        est_rms = float(np.sqrt(np.nanmean(e ** 2)))
    out = []
    tm = meas.t(run.rate_hz)
    for j in joints:
        q = meas.joint(j)
        if q is None:
            continue
        r = push_response(tm, q, t0, t1, joint=j)
        out.append(PushFigures(j, t0, t1, float(mag.max()), r.peak_deg, r.peak_time, r.damp_time,
                               r.oscillations, est_rms))
    return out


def late_counts(run: RunLog) -> dict[str, dict[str, int]]:
    """Per node: late inputs, late ticks (where the status carries them) and decode errors."""
    out = {}
    for node, st in run.status.items():
        f = st.final
        row = {"late_inputs": f.get("late_inputs", 0)}
        if "late_ticks" in f:
            row["late_ticks"] = f["late_ticks"]
        dec = sum(v for k, v in f.items() if k.startswith("decode_errors"))
        if dec:
            row["decode_errors"] = dec
        out[node] = row
    return out


#: Counter names of a node status that are not interventions of a driver.
_NOT_INTERVENTIONS = ("late_inputs", "late_ticks")


def interventions(run: RunLog) -> dict[str, dict[str, int]]:
    """Per driver node: its intervention counters (clamps, rate limits, holds, e-stops ...) at
    the end of the run, zeros included, so a clean run shows that nothing happened."""
    drivers = [n for n, k in run.node_kinds.items() if k == "driver"] or \
        [n for n in run.status if "driver" in n]
    out = {}
    for n in drivers:
        st = run.status.get(n)
        if st is None:
            continue
        out[n] = {k: v for k, v in st.final.items()
                  if k not in _NOT_INTERVENTIONS and not k.startswith("decode_errors")}
    return out
