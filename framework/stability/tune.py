"""Lowest feedback gains that still pass the check: :func:`tune_loops`.

Lower gains give more secondary motion, so the tuner searches down from the loop's declared
gains (the reference), ``Kp = f Kp_ref``, with Kd by one of two rules (``kd_rule``):

- ``"sqrt"``: ``Kd = sqrt(f) Kd_ref``, which keeps the reference's damping ratio
  ``Kd / (2 sqrt(Kp m))`` (scaling Kd by f itself leaves a low-gain loop badly underdamped);
- ``"damping"``: ``Kd = 2 zeta sqrt(Kp m_eff)`` with ``m_eff = 1 / (M^-1)_ii`` (smallest over
  the poses) and ``zeta = damping_target``. Needed where the reference's Kd came from a robot
  with rotor inertia and the loop has a delay but none: there Kd must stay below about
  ``m_eff / h``, which the square-root rule from stiff hardware gains overshoots;
- ``"auto"`` (default): ``"sqrt"``, or ``"damping"`` if no uniform fraction passes with it.

1. a uniform fraction f for every joint, by bisection on log f;
2. a joint-wise pass: each joint's own fraction lowered by bisection with the others fixed.

Every accepted candidate passes the full MIMO check at every sampled pose, so the result is
feasible by construction even where feasibility is not monotone in f (only its optimality is
then approximate). Only ``kind == 'simulation'`` loops are tuned; hardware loops are checked
as they are.
"""
from __future__ import annotations

import fnmatch
import math
import time
from dataclasses import dataclass
from typing import Callable, Optional, Sequence

import numpy as np

from .loops import LoopSpec, Thresholds
from .report import RHO_TOL, CheckReport, Linearizer, LoopResult, evaluate_loop, spectral_radius


@dataclass
class TunedLoop:
    """One loop's tuning result.

    Attributes:
        original: the loop as declared (its gains are the reference).
        tuned: the loop with the tuned gains (rounded up to 3 significant digits).
        fractions: per joint Kp fraction of the reference (NaN for passive joints).
        result: the check of the tuned loop.
        tuned_joints: whether the loop was tuned (False for hardware loops or when even the
            reference gains fail and no feasible fraction was found).
        note: why not, if not.
    """

    original: LoopSpec
    tuned: LoopSpec
    fractions: np.ndarray
    result: LoopResult
    tuned_joints: bool
    note: str = ""


@dataclass
class TuneResult:
    """Result of :func:`tune_loops`: per loop the tuned gains and the check of all of them."""

    loops: list
    report: CheckReport
    seconds: float
    evaluations: int

    @property
    def ok(self) -> bool:
        """The tuned set passes the check."""
        return self.report.ok

    def gains(self) -> dict:
        """``{loop name: {"kp": {joint: value}, "kd": {...}}}`` of the tuned loops."""
        out = {}
        for t in self.loops:
            if not t.tuned_joints:
                continue
            names = t.tuned.joint_names
            act = [j for j in range(len(names)) if not t.tuned.passive[j]]
            out[t.tuned.name] = {"kp": {names[j]: float(t.tuned.kp[j]) for j in act},
                                 "kd": {names[j]: float(t.tuned.kd[j]) for j in act}}
        return out

    def as_yaml(self) -> str:
        """YAML snippets to paste into each tuned node's ``params`` (``kp: {joint: value}``,
        ``kd: {...}``), with a comment naming the node, the loop and the thresholds met."""
        th = self.report.thresholds
        lines = [f"# secact tune: lowest gains meeting gain margin >= {th.min_gain_margin_db:g} dB, phase "
                 f"margin >= {th.min_phase_margin_deg:g} deg, damping >= {th.min_damping:g} at "
                 f"{th.n_poses} poses"]
        for t in self.loops:
            if not t.tuned_joints:
                lines.append(f"# loop '{t.original.name}' (node '{t.original.node}') not tuned: {t.note}")
                continue
            g = self.gains()[t.tuned.name]
            fr = t.fractions[np.isfinite(t.fractions)]
            lines.append(f"# node '{t.tuned.node}', loop '{t.tuned.name}': paste under nodes.{t.tuned.node}.params"
                         f" (Kp fractions of the reference {fr.min():.3g} .. {fr.max():.3g})")
            if t.note:
                lines.append(f"# note: {t.note}")
            for key in ("kp", "kd"):
                items = ", ".join(f"{k}: {_fmt(v)}" for k, v in g[key].items())
                lines.append(f"{key}: {{{items}}}")
        return "\n".join(lines) + "\n"

    def as_dict(self) -> dict:
        """JSON-ready mapping."""
        return {"ok": self.ok, "seconds": self.seconds, "evaluations": self.evaluations,
                "gains": self.gains(), "report": self.report.as_dict(),
                "notes": {t.original.name: t.note for t in self.loops if t.note}}


def _fmt(v: float) -> str:
    return f"{v:.3g}" if v != 0 else "0.0"


def _round_up(x: np.ndarray, digits: int = 3) -> np.ndarray:
    """Round up to ``digits`` significant digits (up: lower gains would leave the feasible set)."""
    x = np.asarray(x, dtype=float)
    out = x.copy()
    nz = x > 0
    e = np.floor(np.log10(x[nz])) - (digits - 1)
    out[nz] = np.ceil(x[nz] / 10.0 ** e * (1 - 1e-12)) * 10.0 ** e
    return out


def tune_loops(loops: Sequence[LoopSpec], thresholds: Optional[Thresholds] = None,
               make_simulator: Optional[Callable] = None, *, min_fraction: float = 1e-3,
               global_iters: int = 12, joint_iters: int = 8, joint_pass: bool = True,
               kd_rule: str = "auto", damping_target: float = 0.7, joints: Optional[Sequence[str]] = None,
               linearizer: Optional[Linearizer] = None) -> TuneResult:
    """Per joint, the lowest gains (fraction f of each loop's declared Kp; Kd by ``kd_rule``,
    see the module docstring) that still meet ``thresholds`` at every sampled pose.

    ``min_fraction`` bounds the search (a joint with no gravity load, or a hanging link, stays
    stable down to zero gain; the bound stops it there). ``global_iters`` / ``joint_iters`` are
    bisection steps on log f for the uniform fraction and for each joint's own fraction.
    ``joints``: names or fnmatch patterns of the joints the joint-wise pass lowers further
    (default: all actuated joints; the others keep the uniform fraction)."""
    if kd_rule not in ("auto", "sqrt", "damping"):
        raise ValueError(f"kd_rule must be 'auto', 'sqrt' or 'damping', got {kd_rule!r}")
    t0 = time.perf_counter()
    th = thresholds or Thresholds()
    lin_of = linearizer or Linearizer(make_simulator, th.n_poses)
    evals = 0
    tuned = []
    for spec in loops:
        lin = lin_of(spec)
        if spec.kind != "simulation":
            tuned.append(TunedLoop(spec, spec, np.full(spec.model.dof, np.nan), evaluate_loop(spec, lin, th),
                                   False, "hardware loop: checked, not tuned"))
            continue
        kp0 = np.where(spec.passive, 0.0, np.maximum(spec.kp, 0.0))
        kd0 = np.where(spec.passive, 0.0, np.maximum(spec.kd, 0.0))
        act = np.nonzero(~spec.passive & ((kp0 > 0) | (kd0 > 0)))[0]
        if joints is not None:
            names = spec.joint_names
            for pat in joints:
                if not any(fnmatch.fnmatchcase(nm, pat) for nm in names):
                    raise ValueError(f"tune_loops: joints pattern {pat!r} matches no joint of loop "
                                     f"'{spec.name}' (joints: {', '.join(names)})")
            chosen = {i for i, nm in enumerate(names) if any(fnmatch.fnmatchcase(nm, pat) for pat in joints)}
            act = np.array([j for j in act if j in chosen], dtype=int)

        m_eff = (1.0 / np.diagonal(np.linalg.inv(lin.M), axis1=1, axis2=2)).min(axis=0)
        rule = "sqrt" if kd_rule == "auto" else kd_rule

        def kd_of(f):
            if rule == "sqrt":
                return kd0 * np.sqrt(f)
            return np.where(kd0 > 0, 2.0 * damping_target * np.sqrt(kp0 * f * m_eff), 0.0)

        def with_f(f):
            return spec.with_gains(kp=kp0 * f, kd=kd_of(f))

        def feasible(f):
            nonlocal evals
            evals += 1
            cand = with_f(f)
            # Most rejected candidates are unstable: poles alone (no eigenvectors, no margins)
            # decide those at a third of the cost.
            if spectral_radius(cand, lin).max() > th.max_spectral_radius + RHO_TOL:
                return False
            return evaluate_loop(cand, lin, th).ok

        def first_feasible():
            """log f of the highest passing uniform fraction on a coarse grid, or None."""
            for lg in np.linspace(0.0, math.log(min_fraction), 15):
                if feasible(np.full(spec.model.dof, math.exp(lg))):
                    return lg
            return None

        f = np.ones(spec.model.dof)
        note = ""
        lo_log = math.log(min_fraction)
        # The reference itself may fail (e.g. a Kd too high for the delay): look downwards.
        hi_log = first_feasible()
        if hi_log is None and kd_rule == "auto":
            rule = "damping"
            hi_log = first_feasible()
            note = (f"Kd by damping ratio {damping_target:g} (no uniform fraction passes with "
                    f"Kd = sqrt(f) Kd_ref)")
        if hi_log is None:
            r = evaluate_loop(spec, lin, th)
            tuned.append(TunedLoop(spec, spec, np.full(spec.model.dof, np.nan), r, False,
                                   "no uniform fraction of the declared gains in "
                                   f"[{min_fraction:g}, 1] passes; worst: "
                                   f"{min(r.failures, key=lambda x: x.severity()).message}"))
            continue
        if feasible(np.full_like(f, math.exp(lo_log))):
            hi_log = lo_log
        else:
            for _ in range(global_iters):
                mid = 0.5 * (lo_log + hi_log)
                if feasible(np.full_like(f, math.exp(mid))):
                    hi_log = mid
                else:
                    lo_log = mid
        f[:] = math.exp(hi_log)
        if joint_pass:
            for j in act:
                lo, hi = math.log(min_fraction), math.log(f[j])
                trial = f.copy()
                trial[j] = min_fraction
                if feasible(trial):
                    f[j] = min_fraction
                    continue
                for _ in range(joint_iters):
                    mid = 0.5 * (lo + hi)
                    trial[j] = math.exp(mid)
                    if feasible(trial):
                        hi = mid
                    else:
                        lo = mid
                f[j] = math.exp(hi)
        cand = spec.with_gains(kp=_round_up(kp0 * f), kd=_round_up(kd_of(f)))
        r = evaluate_loop(cand, lin, th)
        evals += 1
        if not r.ok:  # rounding crossed a boundary (not expected: rounding is upwards)
            cand = with_f(f)
            r = evaluate_loop(cand, lin, th)
            note = "; ".join(x for x in (note, "rounding to 3 digits failed the check; unrounded gains given") if x)
        fr = np.where(spec.passive, np.nan, f)
        tuned.append(TunedLoop(spec, cand, fr, r, True, note))
    results = [t.result for t in tuned]
    report = CheckReport(loops=results, thresholds=th, seconds=time.perf_counter() - t0,
                         failures=[x for r in results for x in r.failures])
    return TuneResult(loops=tuned, report=report, seconds=time.perf_counter() - t0, evaluations=evals)
