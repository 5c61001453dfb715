"""Lowest feedback gains that still pass the check: :func:`tune_loops`.

Lower gains give more secondary motion, so the tuner searches down from the loop's declared
gains (the reference), ``Kp = f Kp_ref``, with Kd by one of two rules (``kd_rule``):

- ``"sqrt"``: ``Kd = sqrt(f) Kd_ref``, which keeps the reference's damping ratio
  ``Kd / (2 sqrt(Kp m))`` (scaling Kd by f itself leaves a low-gain loop badly underdamped);
- ``"damping"``: ``Kd = 2 zeta sqrt(Kp m_eff)`` with ``m_eff = 1 / (M^-1)_ii`` (smallest over
  the poses) and ``zeta = damping_target``. Needed where the reference's Kd came from a robot
  with rotor inertia and the loop has a delay but none: there Kd must stay below about
  ``m_eff / h``, which the square-root rule from stiff hardware gains overshoots;
- ``"mode"``: ``Kd = 2 zeta sqrt(K_eff m_eff)`` with ``K_eff = max(Kp + Kg_ii, m_eff w_min^2)``
  (``Kg_ii`` the joint's own gravity stiffness, pose-averaged): the damping ratio ``zeta`` of
  the joint's low-gain mode *including gravity*, so that a hanging joint whose restoring force
  is mostly gravity is damped as well as one held by its gain (the rule ``secact design``
  uses for every low-gain and passive joint; ``w_min`` floors the mode of a joint with neither);
- ``"auto"`` (default): ``"sqrt"``, or ``"damping"`` if no uniform fraction passes with it.

Joints in ``fixed`` keep their declared gains (``secact tune`` fixes the primary joints: the
ones the primary motion moves, and those the technique runs at hardware gains); only the others
are searched.

1. a uniform fraction f for every searched joint, by bisection on log f;
2. a joint-wise pass: each joint's own fraction lowered by bisection with the others fixed.

Every accepted candidate passes the full MIMO check at every sampled pose, so the result is
feasible by construction even where feasibility is not monotone in f (only its optimality is
then approximate). Only ``kind == 'simulation'`` loops are tuned; hardware loops are checked
as they are.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable, Mapping, Optional, Sequence

import numpy as np

from ..namematch import select
from .loops import LoopSpec, Thresholds
from .report import RHO_TOL, CheckReport, Linearizer, LoopResult, evaluate_loop, spectral_radius


@dataclass(frozen=True)
class GainParams:
    """How a technique node's params set the per-joint gains of the loop it declares.

    A node class declares it as ``GAIN_PARAMS``; ``secact tune`` and ``secact design`` write
    gains under these names, so that their output pastes into the node's ``params`` as it is.

    Attributes:
        kp, kd: params holding ``{joint name or fnmatch pattern: value}`` absolute gains
            [N m/rad, N m s/rad] that win over anything else the node derives gains from.
        passive: param listing the joints without any PD (SIL), or None: their gains are
            never searched.
        passive_damping: param holding ``{joint: c}`` viscous damping [N m s/rad] of passive
            joints, or None.
    """

    kp: str = "kp"
    kd: str = "kd"
    passive: Optional[str] = None
    passive_damping: Optional[str] = None

    def params(self, names: Sequence[str], kp, kd, joints) -> dict:
        """``{kp-param: {joint: Kp}, kd-param: {joint: Kd}}`` for the joint indices ``joints``
        (3 significant digits, rounded up as the tuner's gains are)."""
        kp, kd = _round_up(np.asarray(kp, dtype=float)), _round_up(np.asarray(kd, dtype=float))
        return {self.kp: {names[j]: float(f"{kp[j]:.3g}") for j in joints},
                self.kd: {names[j]: float(f"{kd[j]:.3g}") for j in joints}}


def mode_damping(lin, kp, zeta: float, omega_min: float = 2 * math.pi * 0.5) -> np.ndarray:
    """Kd giving each joint's own mode the damping ratio ``zeta``, gravity included:
    ``2 zeta sqrt(K_eff m)`` with ``m = 1 / (M^-1)_ii`` and ``K_eff = max(Kp + Kg_ii, m
    omega_min^2)``, both averaged over the linearization's poses. With ``kp = 0`` this is the
    viscous damping that gives a passive (hanging) joint that damping ratio."""
    m = (1.0 / np.diagonal(np.linalg.inv(lin.M), axis1=1, axis2=2)).mean(axis=0)
    kg = np.diagonal(lin.Kg, axis1=1, axis2=2).mean(axis=0)
    k_eff = np.maximum(np.asarray(kp, dtype=float) + kg, m * omega_min ** 2)
    return 2.0 * zeta * np.sqrt(k_eff * m)


def moved_joints(poses, threshold: float = math.radians(1.0), prismatic=None,
                 threshold_m: float = 1e-3) -> np.ndarray:
    """Mask of the joints whose range over ``poses`` (P x n) exceeds ``threshold`` [rad] (the
    ``prismatic`` ones, a mask: ``threshold_m`` [m]): the joints a primary motion moves."""
    p = np.atleast_2d(np.asarray(poses, dtype=float))
    limit = threshold if prismatic is None else np.where(prismatic, threshold_m, threshold)
    return (p.max(axis=0) - p.min(axis=0)) > limit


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
        searched: mask of the joints whose gains were searched (the others kept theirs).
        gain_params: the node's :class:`GainParams` (names the output is written under).
    """

    original: LoopSpec
    tuned: LoopSpec
    fractions: np.ndarray
    result: LoopResult
    tuned_joints: bool
    note: str = ""
    searched: Optional[np.ndarray] = None
    gain_params: GainParams = GainParams()

    def params(self) -> dict:
        """The searched joints' gains under the node's own param names."""
        names = self.tuned.joint_names
        mask = self.searched if self.searched is not None else ~self.tuned.passive
        return self.gain_params.params(names, self.tuned.kp, self.tuned.kd, np.nonzero(mask)[0])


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
        """``{loop name: {kp param: {joint: value}, kd param: {...}}}`` of the tuned loops
        (the searched joints only, under the node's :class:`GainParams` names)."""
        return {t.tuned.name: t.params() for t in self.loops if t.tuned_joints}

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
            span = (f" (Kp fractions of the hardware gains {fr.min():.3g} .. {fr.max():.3g})"
                    if fr.size else "")
            lines.append(f"# node '{t.tuned.node}', loop '{t.tuned.name}': paste under "
                         f"nodes.{t.tuned.node}.params{span}")
            if t.note:
                lines.append(f"# note: {t.note}")
            kept = [nm for nm, s, p in zip(t.tuned.joint_names, t.searched if t.searched is not None
                                           else ~t.tuned.passive, t.tuned.passive) if not s and not p]
            if kept:
                lines.append(f"# kept as declared (primary or at hardware gains): {', '.join(kept)}")
            for key, vals in g.items():
                items = ", ".join(f"{k}: {_fmt(v)}" for k, v in vals.items())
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
               fixed: Optional[Mapping[str, np.ndarray]] = None, omega_min: float = 2 * math.pi * 0.5,
               gain_params: Optional[Mapping[str, GainParams]] = None,
               linearizer: Optional[Linearizer] = None) -> TuneResult:
    """Per joint, the lowest gains (fraction f of each loop's declared Kp; Kd by ``kd_rule``,
    see the module docstring) that still meet ``thresholds`` at every sampled pose.

    ``min_fraction`` bounds the search (a joint with no gravity load, or a hanging link, stays
    stable down to zero gain; the bound stops it there). ``global_iters`` / ``joint_iters`` are
    bisection steps on log f for the uniform fraction and for each joint's own fraction.
    ``joints``: names or fnmatch patterns of the joints the joint-wise pass lowers further
    (default: all searched joints; the others keep the uniform fraction). ``fixed``: {loop name:
    boolean mask} of joints that keep their declared gains and are not searched at all.
    ``gain_params``: {loop name: :class:`GainParams`} the results are written under."""
    if kd_rule not in ("auto", "sqrt", "damping", "mode"):
        raise ValueError(f"kd_rule must be 'auto', 'sqrt', 'damping' or 'mode', got {kd_rule!r}")
    t0 = time.perf_counter()
    th = thresholds or Thresholds()
    lin_of = linearizer or Linearizer(make_simulator, th.n_poses)
    evals = 0
    tuned = []
    for spec in loops:
        lin = lin_of(spec)
        gp = (gain_params or {}).get(spec.name, GainParams())
        if spec.kind != "simulation":
            tuned.append(TunedLoop(spec, spec, np.full(spec.model.dof, np.nan), evaluate_loop(spec, lin, th),
                                   False, "hardware loop: checked, not tuned", gain_params=gp))
            continue
        kp0 = np.where(spec.passive, 0.0, np.maximum(spec.kp, 0.0))
        kd0 = np.where(spec.passive, 0.0, np.maximum(spec.kd, 0.0))
        keep = np.zeros(spec.model.dof, dtype=bool)
        if fixed is not None and spec.name in fixed:
            keep = np.asarray(fixed[spec.name], dtype=bool)
        free = ~spec.passive & ~keep & ((kp0 > 0) | (kd0 > 0))
        act = np.nonzero(free)[0]
        if joints is not None:
            names = spec.joint_names
            for pat in joints:
                if not select(pat, names):
                    raise ValueError(f"tune_loops: joints pattern {pat!r} matches no joint of loop "
                                     f"'{spec.name}' (joints: {', '.join(names)})")
            chosen = {i for pat in joints for i in select(pat, names)}
            act = np.array([j for j in act if j in chosen], dtype=int)

        m_eff_all = 1.0 / np.diagonal(np.linalg.inv(lin.M), axis1=1, axis2=2)
        m_eff = m_eff_all.min(axis=0)
        rule = "sqrt" if kd_rule == "auto" else kd_rule

        def kd_of(f):
            kp = kp0 * f
            if rule == "sqrt":
                kd = kd0 * np.sqrt(f)
            elif rule == "damping":
                kd = np.where(kd0 > 0, 2.0 * damping_target * np.sqrt(kp * m_eff), 0.0)
            else:  # "mode": the damping ratio of the joint's mode with gravity's stiffness in it
                kd = mode_damping(lin, kp, damping_target, omega_min)
            return np.where(free, kd, kd0)

        def with_f(f):
            return spec.with_gains(kp=np.where(free, kp0 * f, kp0), kd=kd_of(f))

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
        if not free.any():
            r = evaluate_loop(spec, lin, th)
            evals += 1
            tuned.append(TunedLoop(spec, spec, np.full(spec.model.dof, np.nan), r, r.ok,
                                   "no low-gain joint to search: every actuated joint is primary or "
                                   "at hardware gains" + ("" if r.ok else "; the declared gains fail"),
                                   searched=free, gain_params=gp))
            continue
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
                                   f"{min(r.failures, key=lambda x: x.severity()).message}"
                                   if r.failures else "no uniform fraction passes",
                                   searched=free, gain_params=gp))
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
                if hi <= lo:
                    continue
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
        cand = with_f(f)
        cand = spec.with_gains(kp=np.where(free, _round_up(cand.kp), cand.kp),
                               kd=np.where(free, _round_up(cand.kd), cand.kd))
        r = evaluate_loop(cand, lin, th)
        evals += 1
        if not r.ok:  # rounding crossed a boundary (not expected: rounding is upwards)
            cand = with_f(f)
            r = evaluate_loop(cand, lin, th)
            note = "; ".join(x for x in (note, "rounding to 3 digits failed the check; unrounded gains given") if x)
        fr = np.where(free, f, np.nan)
        tuned.append(TunedLoop(spec, cand, fr, r, True, note, searched=free, gain_params=gp))
    results = [t.result for t in tuned]
    report = CheckReport(loops=results, thresholds=th, seconds=time.perf_counter() - t0,
                         failures=[x for r in results for x in r.failures])
    return TuneResult(loops=tuned, report=report, seconds=time.perf_counter() - t0, evaluations=evals)
