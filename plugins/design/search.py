"""The design of one technique's graph by stated rules: gains, damping, feedforward source,
eigen split and amplification, searched on the stability analysis first and confirmed by
running the graph (:class:`Designer`).

Rules (each printed with the figures that verified it):

- **gains** (F&F, eigen): primary joints keep the hardware gains (the task is tracked as the
  hardware tracks it), and so do the secondary joints the motion does not reach (no inertial
  coupling to a primary joint: at low gain they could only sag by their weight) or holds within
  their limit margin (any motion of theirs runs into the stop); the other secondary joints get the lowest gains that pass the stability check
  with its margins (``secact tune``'s search, primary fixed, Kd by the damping rule); then the
  graph is run and the gains of each joint whose command came too near a limit or too fast are
  doubled (all secondary joints' when the primary RMS is out of its bound), until the run keeps
  the primary within its bound, every command inside its limits with margin and under its
  velocity limit, and the driver clamps nothing.
- **damping**, one rule in every graph: each low-gain or passive joint's own mode (its gain
  plus gravity's stiffness, :func:`secact.stability.mode_damping`) gets the damping ratio
  the smallest of :data:`ZETA_LADDER` that the stability check admits for that mode. For a
  low-gain joint that is the smallest with which the low-gain loop (F&F's, x1) has secondary
  gains meeting the check's margins (its phase margin needs about 0.5 here); a passive joint
  has no loop the check could reject (SIL's passive joints), so it gets the ladder's first,
  0.2 (the amplitude falls to 28 % in one period), on the passive chain's own modes: the
  joints move together, and each joint's own ratio is not theirs (SIMON's left arm with 0.2
  per joint: coupled modes 0.08-0.39, the slowest, 0.65 Hz, least, the wrist still swinging
  0.74 deg in the run's last 0.5 s). So each passive joint's own-mode damping (for 0.2) is
  scaled by one factor, the smallest that gives every oscillating mode of the coupled chain
  (:func:`passive_modes`, actuated joints held) at least 0.2, as its ``passive_damping``;
  SIL's search doubles it on a joint that comes near its stop. Measured before this rule on
  the same graph (by scaling the damping: most-moving left-arm DOF p-p / largest left-arm p-p
  in the last 0.5 s): less damping moves more and rings more (own ratio 0.1: 2.23 / 1.14 deg;
  0.05: 2.89 / 1.12; undamped: 5.13 / 1.94), more moves less (0.3: 1.50 / 0.46; 0.5: 1.31 /
  0.21): no damping gives more motion without more ringing.
- **weight** (F&F, eigen, under a mass amplification ``a``): the feedforward is computed on
  the nominal robot, so ``(a - 1) |g(q)|`` of the simulated weight is left to the feedback; a
  low-gain joint's gain is doubled until that sags it by at most the primary bound along the
  motion (:meth:`Designer.unsagged`). The amplification is there to make the robot swing:
  without the rule a wrist at 0.5 % gains under six times its weight hangs tens of degrees
  off the motion before anything moves, and the ladder kept the factor for that droop. The
  joints secondary motion is judged on are the reached ones only: a joint the motion does not
  reach can only move by its weight.
- **F&F feedforward**: each source in :data:`FF_SOURCES` is designed at x1; the one whose
  secondary motion is largest (with every requirement met) is kept.
- **eigen split**: the paper's, the mostly-actuated eigenvectors up to the largest gap of the
  eigenvalues (:attr:`MotionAnalysis.gap_keep`); if that run misses a requirement, the fewest
  more kept eigenvectors whose run meets every requirement.
- **amplification** (mass and inertia x a): the factors of :data:`AMPLIFICATION`, a geometric
  ladder (1, 2, 3, 4, 6, 8, 12, ...: 1 and 1.5 times the powers of 2, steps of x1.5 and x4/3
  in turn after the first x2) up to the safety ceiling :data:`AMPLIFICATION_CEILING`, are designed in turn up to the
  first that cannot be designed (loops failing the check with its margins, or no raise of the
  gains keeping the primary within its bound, the commands off the limits and the driver from
  clamping): the check and the requirements set the top, not the ladder. When the motion was
  still growing at the last factor designed, the interval up to the failing one is bisected
  (geometric mean, 2 significant digits) until its ends are within :data:`BISECT_RATIO`. Of every
  factor designed, the one whose secondary motion (most-moving judged DOF, peak to peak) is
  largest is kept; where the ladder stopped and why (the failing check's or run's line) is
  printed. Heavier is not always more: the low-gain torso needs more gain to hold a heavier
  upper body, and that stiffer torso passes less of the swing to the free arm.
"""
from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .evaluate import RunFigures, run_graph
from .graphs import graph_dict, write_graph

#: Damping ratios tried (the smallest with which the low-gain loops pass the check's margins
#: is used for every low-gain or passive mode of every graph).
ZETA_LADDER = (0.2, 0.3, 0.4, 0.5, 0.7, 1.0)
#: Escalation in simulation: the stability-lowest secondary gains (or SIL's passive damping) of
#: the joints that failed are doubled up to this many times (x1 .. x16).
MAX_RAISES = 4
#: Safety ceiling of the amplification ladder: a simulated robot 64 times its own mass and
#: inertia is far outside anything its motors or its model were made for; a design the check
#: admits up there says the robot (not the ladder) needs a look.
AMPLIFICATION_CEILING = 64.0
#: Mass/inertia amplification factors tried, in order, up to the first that cannot be designed:
#: 1 and 1.5 times the powers of 2 (1, 2, 3, 4, 6, 8, 12, ...) up to :data:`AMPLIFICATION_CEILING`.
AMPLIFICATION = tuple(float(m * 2 ** k) for k in range(7) for m in (1, 1.5)
                      if m * 2 ** k != 1.5 and m * 2 ** k <= AMPLIFICATION_CEILING)
#: The ladder of the push's scale (``external_scale``) in a push scenario: the same steps from
#: 1/8 of the estimated push (an estimate of a hard push, applied in full to a robot at 0.5 %
#: of its gains, can throw it over; the requirements set the top) up to x8.
PUSH_AMPLIFICATION = tuple(a / 8.0 for a in AMPLIFICATION)
#: The interval between the last designed and the first failing factor is bisected until its
#: ends are within this ratio (one bisection of a x1.5 or x4/3 step, two of the x2 step).
BISECT_RATIO = 1.25
#: F&F feedforward sources evaluated (``channel`` needs torques measured on the robot).
FF_SOURCES = ("nominal_id", "reduced")


def chain_damping_factor(lin, passive, damping, zeta: float, most: float = 64.0) -> float:
    """The smallest factor ``s >= 1`` (to 1 %) with which ``s * damping`` gives every
    oscillating mode of the passive chain (:func:`passive_modes`) a damping ratio of at least
    ``zeta``; ``most`` if even that does not (a mode that viscous joint damping hardly
    reaches)."""
    def least(s):
        modes = passive_modes(lin, passive, s * np.asarray(damping, float))
        return min((z for _, z in modes), default=math.inf)
    if least(1.0) >= zeta:
        return 1.0
    if least(most) < zeta:
        return most
    lo, hi = 1.0, most
    while hi / lo > 1.01:   # the least ratio grows with the damping: bisect geometrically
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if least(mid) < zeta else (lo, mid)
    return float(f"{hi:.3g}")


def passive_modes(lin, passive, damping) -> list:
    """(frequency [Hz], damping ratio) of each oscillating mode of the passive joints ``passive``
    (mask) with viscous ``damping`` [N m s/rad] (per joint), the actuated joints held: the
    coupled chain ``M_pp q'' + C q' + Kg_pp q = 0`` (mass matrix and gravity stiffness averaged
    over the linearization's poses), slowest first."""
    p = np.flatnonzero(np.asarray(passive, bool))
    if not len(p):
        return []
    m = np.asarray(lin.M, float).mean(axis=0)[np.ix_(p, p)]
    k = np.asarray(lin.Kg, float).mean(axis=0)[np.ix_(p, p)]
    c = np.diag(np.asarray(damping, float)[p])
    mi = np.linalg.inv(m)
    n = len(p)
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-mi @ k, -mi @ c]])
    lam = np.linalg.eigvals(a)
    lam = lam[lam.imag > 1e-9]          # one of each conjugate pair; overdamped modes have none
    return sorted((float(abs(x) / (2 * math.pi)), float(-x.real / abs(x))) for x in lam)


@dataclass
class Candidate:
    """One evaluated graph of the search."""

    technique: str
    variant: str
    amplification: float
    scale: float
    params: dict
    figures: RunFigures
    failures: list
    magnitude: float = 0.0       # p-p [rad] of the most-moving judged secondary joint
    magnitude_joint: str = ""
    mult: np.ndarray = None      # per-joint factor on the stability-lowest gains / damping
    #: the graph of an earlier candidate, not run again (a raise that changed nothing: the
    #: gains it doubles are at the hardware's already)
    repeat: bool = False

    @property
    def ok(self) -> bool:
        """Meets every requirement."""
        return not self.failures

    def point(self) -> dict:
        """JSON-ready summary (for the trade-off figure)."""
        return {"technique": self.technique, "variant": self.variant,
                "amplification": self.amplification, "scale": self.scale, "ok": self.ok,
                "raised": {} if self.mult is None else {str(i): float(m) for i, m in
                                                        enumerate(self.mult) if m != 1.0},
                "primary_rms": None if not self.figures.ran else self.figures.primary_rms,
                "magnitude_deg": math.degrees(self.magnitude), "joint": self.magnitude_joint,
                "failures": self.failures}


@dataclass
class TechniqueDesign:
    """The chosen graph of one technique, with the search that led to it."""

    technique: str
    chosen: Candidate | None
    at_x1: Candidate | None
    candidates: list = field(default_factory=list)
    notes: list = field(default_factory=list)
    seconds: float = 0.0
    #: where the amplification ladder stopped: ``{"factor", "reason", "bisected"}``
    stop: dict = field(default_factory=dict)


def held_at_limit(model, q) -> np.ndarray:
    """Mask of the joints the motion ``q`` (samples x joints, model order) takes within their
    limit margin (:func:`.evaluate.limit_margins`) of a position limit."""
    from .evaluate import limit_margins
    q = np.asarray(q, float)
    lo, hi = np.asarray(model.lower, float), np.asarray(model.upper, float)
    with np.errstate(invalid="ignore"):
        room = np.minimum(q.min(axis=0) - lo, hi - q.max(axis=0))
    return room < limit_margins(model)


class Designer:
    """Designs graphs for ``model`` (robot file ``robot``) and the primary motion ``motion``
    (analysed in ``analysis``), writing candidates into ``out_dir``."""

    def __init__(self, registry, model, robot: Path, motion: Path, analysis, out_dir: Path,
                 prefix: str, *, primary_bound: float = 0.05, zeta: float | None = None,
                 amplification=AMPLIFICATION, max_raises: int = MAX_RAISES, log=print,
                 work_dir: Path | None = None, motion_params: dict | None = None,
                 scenario=None):
        self.registry, self.model, self.robot, self.motion = registry, model, robot, motion
        self.an, self.out_dir, self.prefix = analysis, Path(out_dir), prefix
        self.bound, self.zeta = primary_bound, zeta
        self.amp_ladder, self.max_raises = tuple(amplification), int(max_raises)
        self.log = log
        self.motion_params = dict(motion_params or {})
        #: the push scenario (:mod:`.scenario`) or None
        self.scenario = scenario
        pushed = scenario is not None and scenario.pushes
        #: the joints F&F and eigen give low gains: the secondary ones; under a push all of
        #: them (a joint held at the hardware's gains cannot give under the push)
        # A secondary joint the motion does not reach (no inertial coupling to a primary one)
        # keeps them too: at low gain it could only move by its weight (a finger sliding in
        # its hand as the wrist turns, driven to its stops), which is no secondary action; so
        # does one the motion holds within its limit margin (a gripper finger a clip lacks,
        # held closed at its stop): any motion of it runs into the stop. Unless that leaves
        # none, when the secondary joints are all there is to free.
        self.held_at_limit = held_at_limit(model, analysis.traj.q) & analysis.secondary
        reached = analysis.secondary & analysis.reached & ~self.held_at_limit
        self.low_mask = (np.ones(model.dof, dtype=bool) if pushed
                         else reached if reached.any() else analysis.secondary.copy())
        #: what the amplification ladder scales: the simulated mass and inertia, or under a
        #: push the estimated push the technique applies (``external_scale``)
        self.lever = "external_scale" if pushed else "mass"
        self._stability_cache: dict = {}
        #: every candidate run, by its graph (:meth:`evaluate`)
        self._evaluated: dict = {}
        self.work = Path(work_dir or (self.out_dir / ".design"))
        self.work.mkdir(parents=True, exist_ok=True)
        self.duration = float(analysis.traj.t[-1]) + 0.5
        self.hw_kp = np.asarray(model.hw_kp, float)
        self.hw_kd = np.asarray(model.hw_kd, float)
        self.names = list(model.joint_names)
        self._n = 0
        self.tune_note = ""
        #: why a technique had no candidate to run at all (e.g. SIL without a passive joint)
        self.no_candidate = ""
        # judged secondary joints: the reached ones of SIL's passive set (free, or the reached
        # carried ones), else every reached secondary joint; a joint the motion does not reach
        # can only move by its own weight, which is not secondary action
        ps = analysis.passive_set
        judged = ps & analysis.reached
        self.judged = judged if judged.any() else (analysis.secondary & analysis.reached)
        if pushed:   # the push moves the whole body: its response is judged on every joint
            self.judged = np.ones(model.dof, dtype=bool)
        #: SIL's passive joints (the analysis' passive set less those off their rest at the
        #: motion's start and those the check refuses)
        self.sil_passive = ps.copy()
        self.sil_notes = []
        # (under a push the secondary motion is the push response, judged from the push on:
        # the settling before it is not counted, and the push scenarios hold a load the
        # passive joints settle under by design)
        off = self._off_rest(ps) if not pushed else np.zeros(len(ps), dtype=bool)
        if off.any():
            self.sil_passive &= ~off
            shown = ", ".join(f"{n} ({math.degrees(math.asin(min(float(r), 1.0))):.0f} deg)"
                              for n, r, o in zip(self.names, analysis.rest_offset, off) if o)
            self.sil_notes.append(
                f"SIL passive set: kept actuated (hardware gains), off their rest at the "
                f"motion's first pose by more than the primary bound ({primary_bound:g} rad): "
                f"{shown}; passive, a joint falls to its rest (a droop the robot would follow, "
                f"not secondary action); start the motion where they hang at rest to free them")
        #: SIL's simulated joint stops (:meth:`stop_params`), once a passive joint ran past a limit
        self.sil_stops: dict | None = None
        self.zeta_rule = "given"
        self.zeta_passive = ZETA_LADDER[0] if zeta is None else zeta
        if zeta is None:
            self.zeta, self.zeta_rule = self.pick_zeta()

    def pick_zeta(self) -> tuple:
        """(zeta, how): the smallest of :data:`ZETA_LADDER` with which F&F's low-gain loop at x1
        has secondary gains passing the check; ``(None, why)`` when none has."""
        base = {"feedforward": "reduced", "primary_joints": self.an.select(self.an.primary),
                **self.lever_params(1.0)}
        tried = []
        for z in ZETA_LADDER:
            self.zeta = z
            if self.stability_gains("ff", base) is not None:
                return z, (f"smallest of {'/'.join(f'{x:g}' for x in ZETA_LADDER)} whose low-gain "
                           f"loop passes the check" + (f" ({', '.join(tried)} fail its margins)"
                                                       if tried else ""))
            tried.append(f"{z:g}")
        # no graph of a low-gain technique can pass: said by the command, not raised here
        return None, (f"no damping ratio of {'/'.join(f'{x:g}' for x in ZETA_LADDER)} lets F&F's "
                      f"low-gain loop at x1 pass the check ({self.tune_note})")

    def lever_params(self, amp: float) -> dict:
        """The technique params of amplification ``amp`` (:attr:`lever`)."""
        if self.lever == "external_scale":
            return {"external_scale": float(amp)}
        return {"mass_scale": float(amp), "inertia_scale": float(amp)}

    # -------------------------------------------------------------- graphs and runs
    def first_pose(self) -> dict:
        """The motion's first pose (joint -> rad, the joints away from 0): where the emulated
        robot starts in a scenario."""
        q0 = self.an.traj.q[0]
        return {n: round(float(v), 6) for n, v in zip(self.names, q0) if abs(v) > 1e-9}

    def graph(self, name: str, technique: dict | None) -> dict:
        """The graph mapping of ``name`` with ``technique``."""
        g = graph_dict(name, self.out_dir, self.robot, self.motion, self.duration, technique,
                       self.motion_params)
        if self.scenario is not None:
            from .scenario import add_to_graph
            add_to_graph(g, self.scenario, self.out_dir, self.first_pose(), technique is not None)
        return g

    def _candidate_path(self, technique: dict | None) -> Path:
        self._n += 1
        # candidates live beside the final graphs so that relative paths are the same
        path = self.out_dir / f".{self.prefix}_candidate_{self._n}.yaml"
        write_graph(path, self.graph(f"{self.prefix}_candidate", technique), [])
        return path

    def evaluate(self, tech: str, variant: str, amp: float, mult, params: dict) -> Candidate:
        """Run one candidate graph (checked first, as ``secact run`` does) and judge it; a
        graph run before is not run again (its candidate comes back marked ``repeat``)."""
        import json
        key = (tech, variant, json.dumps(params, sort_keys=True, default=repr))
        seen = self._evaluated.get(key)
        if seen is not None:
            self.log(f"    {tech:<6} {variant:<12} x{amp:<4g} the same graph as an earlier "
                     f"candidate (a raise of gains already at the hardware's): not run again")
            return dataclasses.replace(seen, mult=np.asarray(mult, dtype=float), repeat=True)
        path = self._candidate_path({"type": tech, "params": params})
        try:
            fig = run_graph(path, self.registry, self.an.primary, self.work / "candidate.npz",
                            quiet=True)
        finally:
            path.unlink(missing_ok=True)
        fails = fig.failures(self.bound)
        mult = np.asarray(mult, dtype=float)
        scope = self.an.passive_set if tech == "sil" else self.low_mask
        scale = float(mult[scope].max())
        c = Candidate(tech, variant, amp, scale, params, fig, fails, mult=mult)
        if fig.ran:
            c.magnitude_joint, c.magnitude = fig.secondary_peak(self.judged)
            window = self.scenario.push_window() if self.scenario is not None else None
            if window is not None:
                # under a push: the motion from the push to a second after it
                pp = np.where(self.judged, fig.window_pp(*window), -1.0)
                i = int(np.argmax(pp))
                c.magnitude_joint, c.magnitude = self.names[i], float(pp[i])
        raised = ", ".join(f"{n} x{m:g}" for n, m, sec in zip(self.names, mult, scope)
                           if sec and m != 1.0)
        self.log(f"    {tech:<6} {variant:<12} x{amp:<4g} " + (f"[{raised}] " if raised else "")
                 + (f"primary RMS {fig.primary_rms:.4f} rad, {c.magnitude_joint} "
                    f"{math.degrees(c.magnitude):.1f} deg p-p" if fig.ran else "not run")
                 + (f"  -- {'; '.join(fails)}" if fails else "  ok"))
        self._evaluated[key] = c
        return c

    def loops_of(self, tech: str, params: dict):
        """(technique loop, linearization, make_simulator, thresholds) of a candidate."""
        from secact import precheck
        from secact.graph import load_graph
        from secact.stability import Linearizer
        path = self._candidate_path({"type": tech, "params": params})
        try:
            graph = load_graph(path, self.registry)
            loops, runner, _ = precheck.collect_loops_and_nodes(graph, self.registry)
        finally:
            path.unlink(missing_ok=True)
        th = precheck.thresholds(graph)
        spec = next(lp for lp in loops if lp.kind == "simulation")
        lin_of = Linearizer(runner._make_simulator, th.n_poses)
        return spec, lin_of, th

    # -------------------------------------------------------------- gains
    def gain_params(self, kp, kd) -> dict:
        """Absolute per-joint gains under the technique's param names (every joint listed)."""
        from secact.stability import GainParams
        return GainParams().params(self.names, kp, kd, range(len(self.names)))

    def stability_gains(self, tech: str, base: dict):
        """Lowest secondary gains passing the check (primary at hardware gains), Kd by the
        damping rule; ``(kp, kd, lin, seconds)`` or None when no fraction passes."""
        from secact.stability import tune_loops
        t0 = time.perf_counter()
        # the push's scale does not enter the loops: designed once for every factor
        key = (tech, repr(sorted((k, v) for k, v in base.items() if k != "external_scale")),
               self.zeta)
        if key in self._stability_cache:
            hit = self._stability_cache[key]
            if hit is None:
                return None
            return (*hit[:3], 0.0)
        params = {**base, **self.gain_params(self.hw_kp, self.hw_kd)}
        spec, lin_of, th = self.loops_of(tech, params)
        res = tune_loops([spec], th, lin_of.make_simulator, fixed={spec.name: ~self.low_mask},
                         kd_rule="mode", damping_target=self.zeta, global_iters=10, joint_iters=6,
                         linearizer=lin_of)
        t = res.loops[0]
        if not t.tuned_joints:
            # kept for the amplification rule's stop line: the tuner's words on the check
            self.tune_note = t.note or "the check refuses every fraction"
            self._stability_cache[key] = None
            return None
        out = np.array(t.tuned.kp), np.array(t.tuned.kd), lin_of(spec), time.perf_counter() - t0
        self._stability_cache[key] = out
        return out

    def _off_rest(self, passive) -> np.ndarray:
        """Mask of the ``passive`` joints whose carried mass is off hanging at rest at the
        motion's first pose by more than the primary bound (the rest rule)."""
        r = getattr(self.an, "rest_offset", None)
        if r is None:
            return np.zeros(len(self.names), dtype=bool)
        return np.asarray(passive, bool) & (np.asarray(r, float) > math.sin(self.bound))

    def scaled(self, kp, lin, mult):
        """Secondary Kp x ``mult`` (per joint; at most the hardware's), Kd re-derived by the
        damping rule."""
        from secact.stability import mode_damping
        kp_s = self.scaled_kp(kp, mult)
        kd_s = np.where(self.low_mask, mode_damping(lin, kp_s, self.zeta), self.hw_kd)
        return kp_s, kd_s

    def scaled_kp(self, kp, mult) -> np.ndarray:
        """Secondary Kp x ``mult`` (per joint; at most the hardware's), the others the
        hardware's."""
        return np.where(self.low_mask, np.minimum(kp * mult, self.hw_kp), self.hw_kp)

    def _escalate(self, make, start=None, uniform=None, scope=None):
        """Run ``make(mult)`` candidates: from ``start`` (ones), doubling the multiplier of the
        joints that failed (too near a limit or too fast; every joint of ``scope`` -- those
        ``make`` reads the multiplier of: the low-gain joints, SIL's passive ones -- when the
        primary is out of its bound, the driver clamped, or no failing joint is in ``scope``),
        at most ``max_raises`` times, until one passes. With ``uniform``, run ``start x u`` for
        each ``u`` instead (the trade-off figure's extra points)."""
        scope = self.low_mask if scope is None else scope
        n = len(self.names)
        mult = np.ones(n) if start is None else np.array(start, dtype=float)
        runs = []
        if uniform is not None:
            for u in uniform:
                runs.append(make(mult * u))
            return None, runs
        for _ in range(self.max_raises + 1):
            c = make(mult)
            if c.repeat and runs:
                # the raise changed nothing (the joints it doubles are at the hardware's
                # gains): raising further cannot either
                break
            runs.append(c)
            if c.ok:
                return c, runs
            if not c.figures.ran:       # the check refused: higher gains will not help here
                break
            # (a failing joint outside the scope: raising it would run the same graph again)
            bad = c.figures.offending() & scope
            if not np.isfinite(c.figures.primary_rms) or c.figures.primary_rms > self.bound \
                    or not bad.any():
                bad = scope.copy()
            mult = np.where(bad, mult * 2.0, mult)
        return None, runs

    def low_gain(self, tech: str, variant: str, amp: float, base: dict, start=None, uniform=None):
        """Design a low-gain technique (F&F or eigen) at amplification ``amp``: the first
        passing candidate of the escalation (:meth:`_escalate`), and every candidate run."""
        base = {**base, **self.lever_params(amp)}
        st = self.stability_gains(tech, base)
        if st is None:
            self.log(f"    {tech:<6} {variant:<12} x{amp:<4g} no secondary gains pass the check: "
                     f"{self.tune_note}")
            return None, []
        kp, kd, lin, secs = st

        def make(mult):
            mult = self.unsagged(kp, amp, mult)
            kp_s, kd_s = self.scaled(kp, lin, mult)
            c = self.evaluate(tech, variant, amp, mult, {**base, **self.gain_params(kp_s, kd_s)})
            return c
        return self._escalate(make, start, uniform)

    def sag(self, kp, amp: float) -> np.ndarray:
        """Per joint the static sag [rad] the weight amplification ``amp`` adds under gains
        ``kp``: the feedforward holds the nominal robot's weight, so ``(amp - 1) |g(q)|`` is
        left to the feedback, largest along the motion (0 where nothing is added)."""
        g = self.an.gravity_peak
        if g is None or self.lever != "mass" or amp <= 1.0:
            return np.zeros(len(self.names))
        return (amp - 1.0) * np.asarray(g, float) / np.maximum(np.asarray(kp, float), 1e-12)

    def unsagged(self, kp, amp: float, mult) -> np.ndarray:
        """The weight rule: ``mult`` with each low-gain joint's multiplier doubled until the
        weight the amplification adds sags it by at most the primary bound (:meth:`sag`), or
        its gain is the hardware's: amplifying the simulated robot must make it swing, not
        droop (a wrist at 0.5 % gains under six times its weight hangs tens of degrees off the
        motion before anything moves)."""
        mult = np.array(mult, dtype=float)
        for _ in range(32):
            kp_s = self.scaled_kp(kp, mult)
            over = self.low_mask & (self.sag(kp_s, amp) > self.bound) & (kp_s < self.hw_kp)
            if not over.any():
                break
            mult[over] *= 2.0
        return mult

    def sil(self, amp: float, start=None, uniform=None):
        """Design SIL at ``amp``: the free secondary joints passive, the others at hardware
        gains (with rotor inertia, as SIL's default), passive damping by the damping rule
        (doubled on a joint that comes near its stop, :meth:`_escalate`). A passive joint the
        stability check finds unstable (its mode, without motor, rotor inertia or PD, cannot
        be integrated at the technique's rate) is kept actuated, and the design is repeated."""
        from secact.stability import mode_damping
        runs_all = []
        while True:
            passive = self.an.select(self.sil_passive)
            if not passive:
                self.no_candidate = ("SIL has no passive joint left (the SIL passive set notes "
                                     "above say why each was kept actuated)")
                return None, runs_all
            base = {"passive": passive, **self.lever_params(amp), **(self.sil_stops or {})}
            spec, lin_of, _ = self.loops_of("sil", base)
            lin = lin_of(spec)
            c0 = mode_damping(lin, np.zeros(len(self.names)), self.zeta_passive)
            # the damping rule on the chain's own modes, not each joint's alone
            c0 = c0 * chain_damping_factor(lin, self.sil_passive, c0, self.zeta_passive)

            def make(mult, c0=c0, base=base):
                damp = {n: float(f"{c0[i] * mult[i]:.3g}") for i, n in enumerate(self.names)
                        if self.sil_passive[i]}
                params = {**base, "passive_damping": damp}
                if self.sil_stops is not None:
                    # a joint pressing its stop past the margin: its raise stiffens the stops
                    # too (one stiffness for every stop: the largest raise; damping with it at
                    # the same ratio, x sqrt)
                    m = float(np.max(np.asarray(mult)[self.sil_passive]))
                    params["limit_stiffness"] = float(f"{self.sil_stops['limit_stiffness'] * m:.3g}")
                    params["limit_damping"] = float(f"{self.sil_stops['limit_damping'] * math.sqrt(m):.3g}")
                return self.evaluate("sil", "passive", amp, mult, params)
            c, runs = self._escalate(make, start, uniform, scope=self.sil_passive.copy())
            runs_all += runs
            last = runs[-1].figures if runs else None
            bad = [j for j in (last.check_joints if last is not None and not last.ran else [])
                   if j in passive]
            past = self._past_limits(runs)
            if c is None and uniform is None and self.sil_stops is None and past:
                # the simulation has no stops and the robot has: give the passive joints theirs
                # and design again
                self.sil_stops = self.stop_params(lin)
                self.sil_notes.append(self._stops_note(past))
                continue
            if c is not None or uniform is not None or not bad:
                return c, runs_all
            for j in bad:
                self.sil_passive[self.names.index(j)] = False
            self.sil_notes.append(
                f"SIL passive set: {', '.join(bad)} kept actuated (hardware gains): passive, the "
                f"check finds {'their modes' if len(bad) > 1 else 'its mode'} unstable at "
                f"x{amp:g} ({last.check_line.split('worst: ')[-1]})")

    def _past_limits(self, runs) -> list:
        """SIL's passive joints whose simulated command went past a joint limit in any of
        ``runs`` (the simulation has no stops unless given them)."""
        from .evaluate import limit_margins
        over = np.zeros(len(self.names), dtype=bool)
        for r in runs:
            f = r.figures
            if f.ran and f.limit_slack is not None:
                over |= f.limit_slack < -limit_margins(self.model)
        return self.an.select(over & self.sil_passive)

    def stop_params(self, lin) -> dict:
        """The stop rule: SIL's passive joints get the robot's joint stops in simulation, a
        one-sided spring each sits ``limit_inset`` inside the limit (1.25 x the joint's limit
        margin, so a joint resting on it commands the robot inside the limits with the margin),
        stiff enough that the largest torque the joint carries over the motion (the nominal
        inverse dynamics) presses it at most a quarter of that margin in, damped at the passive
        ratio on the joint's own mode against that stiffness (the stiffest joint's damping: one
        value for the stops)."""
        from secact.stability import mode_damping
        from .evaluate import limit_margins
        lo, hi = np.asarray(self.model.lower, float), np.asarray(self.model.upper, float)
        q = self.an.traj.q
        own = np.minimum(q.min(axis=0) - lo, hi - q.max(axis=0))
        margin = np.minimum(limit_margins(self.model), 0.5 * np.maximum(own, 0.0))
        mask = self.sil_passive
        margin = np.maximum(margin, 1e-3)   # (a primary resting on a limit: a milliradian)
        load = np.abs(self.an.tau).max(axis=0)
        k = float(f"{float(np.max(4.0 * load[mask] / margin[mask])):.3g}")
        c_all = mode_damping(lin, np.full(len(self.names), k), self.zeta_passive)
        c = float(f"{float(np.max(c_all[mask])):.3g}")
        inset = {n: float(f"{1.25 * margin[i]:.3g}") for i, n in enumerate(self.names) if mask[i]}
        return {"limit_stiffness": k, "limit_damping": c, "limit_inset": inset}

    def _stops_note(self, past) -> str:
        st = self.sil_stops
        return (f"SIL stops: {', '.join(past)} ran past a joint limit (the simulation had no stops);"
                f" the passive joints get the robot's stops by the stop rule: inside the limits by "
                f"1.25 x each joint's limit margin ({', '.join(f'{n} {math.degrees(v):.2f} deg' for n, v in st['limit_inset'].items())}), "
                f"stiffness {st['limit_stiffness']:g} N m/rad (the largest carried torque presses "
                f"a stop a quarter margin in), damping {st['limit_damping']:g} N m s/rad (ratio "
                f"{self.zeta_passive:g} on the joint's own mode)")

    def sil_mode_note(self, c: Candidate) -> str:
        """The coupled modes of SIL candidate ``c``'s passive chain with its damping."""
        base = {k: v for k, v in c.params.items() if k != "passive_damping"}
        spec, lin_of, _ = self.loops_of("sil", base)
        mask = np.isin(self.names, c.params["passive"])
        damp = np.array([c.params["passive_damping"].get(n, 0.0) for n in self.names])
        modes = passive_modes(lin_of(spec), mask, damp)
        return ("SIL passive chain's coupled modes (actuated joints held) [Hz, damping ratio]: "
                + (", ".join(f"{f:.2f} Hz {z:.2f}" for f, z in modes) or "none oscillating")
                + f" (the rule: every mode at least {self.zeta_passive:g})")

    # -------------------------------------------------------------- techniques
    def _why(self, runs) -> str:
        """Why a factor could not be designed: the last candidate's failures (the check's line
        when it refused the loops)."""
        if not runs:
            if self.no_candidate:
                return self.no_candidate
            return ("no secondary gains pass the stability check"
                    + (f" ({self.tune_note})" if self.tune_note else ""))
        return "; ".join(runs[-1].failures) or "no candidate met every requirement"

    def amplify(self, design_at, first=None):
        """The amplification rule (module docstring): the factors of the ladder up to the first
        that cannot be designed, bisected below it while the motion still grew, the one whose
        design gives the largest secondary motion kept. ``(chosen, at x1, runs, stop)`` with
        ``stop`` = ``{"factor", "reason", "bisected", "notes"}`` (factor None: the whole ladder
        was designed). ``design_at(a, start)`` designs at factor ``a`` starting from the
        multipliers ``start`` (each factor starts from the previous one's raised gains: a
        heavier robot needs no less); ``first`` is an x1 design already made."""
        last, runs, ok = None, [], []
        fail, why = None, ""
        for a in self.amp_ladder:
            if a == self.amp_ladder[0] and first is not None:
                c, r = first, []
            else:
                c, r = design_at(a, None if last is None else last.mult)
            runs += r
            if c is None:
                fail, why = a, self._why(r)
                break
            last = c
            ok.append(c)
        at1 = ok[0] if ok else None
        # max() keeps the first of equals: ties go to the smaller factor
        best = (lambda: max(ok, key=lambda c: c.magnitude))
        bisected = []
        if fail is not None and last is not None:
            lo, hi = last.amplification, fail
            # only while the motion still grew up to the last designed factor: past its peak a
            # factor between cannot be the largest
            while best() is last and hi / lo > BISECT_RATIO:
                mid = float(f"{math.sqrt(lo * hi):.2g}")
                if not lo < mid < hi:
                    break
                c, r = design_at(mid, last.mult)
                runs += r
                if c is None:
                    hi = mid
                    bisected.append(f"x{mid:g} fails ({self._why(r)})")
                else:
                    lo, last = mid, c
                    ok.append(c)
                    bisected.append(f"x{mid:g} designed ({c.magnitude_joint} "
                                    f"{math.degrees(c.magnitude):.2f} deg p-p)")
        chosen = best() if ok else None
        ladder = "/".join(f"{a:g}" for a in self.amp_ladder)
        if fail is None:
            top = self.amp_ladder[-1]
            stop = (f"every factor designed up to x{top:g}"
                    + (" (the ladder's safety ceiling)" if top >= AMPLIFICATION_CEILING else
                       " (the last factor given)"))
        else:
            stop = f"stopped at x{fail:g}, the first factor that cannot be designed: {why}"
        what = "the push's scale (external_scale)" if self.lever == "external_scale" else \
            "amplification"
        notes = [f"{what} ladder {ladder}: {stop}"]
        if bisected:
            notes.append("bisected below it (the motion still grew): " + "; ".join(bisected))
        if ok:
            notes.append(f"{what}: secondary motion per factor designed [deg p-p]: " + ", ".join(
                f"x{c.amplification:g} {math.degrees(c.magnitude):.2f}"
                for c in sorted(ok, key=lambda c: c.amplification))
                + (f"; kept x{chosen.amplification:g} (the largest)" if chosen else ""))
        return chosen, at1, runs, {"factor": fail, "reason": why, "bisected": bisected,
                                   "notes": notes}

    def design(self, tech: str) -> TechniqueDesign:
        """Design one technique (``sil``, ``ff`` or ``eigen``)."""
        t0 = time.perf_counter()
        notes = []
        # why a factor could not be designed is this technique's own (SIL's "no passive joint
        # left" had been given as F&F's reason when SIL ran first)
        self.no_candidate = ""
        if tech == "sil":
            chosen, at1, runs, stop = self.amplify(lambda a, m: self.sil(a, start=m))
            notes += self.sil_notes
            if chosen is not None:
                notes.append(self.sil_mode_note(chosen))
        elif tech == "ff":
            runs, best = [], None
            for src in FF_SOURCES:
                base = {"feedforward": src}
                if src == "reduced":
                    base["primary_joints"] = self.an.select(self.an.primary)
                c, r = self.low_gain("ff", src, self.amp_ladder[0], base)
                runs += r
                if c is not None and (best is None or c.magnitude > best[1].magnitude):
                    best = (base, c)
            notes.append(f"feedforward sources at x{self.amp_ladder[0]:g}: " + ("; ".join(
                f"{c.variant}: {c.magnitude_joint} {math.degrees(c.magnitude):.2f} deg p-p"
                for c in runs if c.ok) or "none meets every requirement"))
            if best is None:
                return TechniqueDesign(tech, None, None, runs, notes, time.perf_counter() - t0)
            base = best[0]
            notes.append(f"feedforward: {base['feedforward']} (largest secondary motion at "
                         f"x{self.amp_ladder[0]:g})")
            chosen, at1, r2, stop = self.amplify(
                lambda a, m: self.low_gain("ff", base["feedforward"], a, base, start=m), best[1])
            runs += r2
        elif tech == "eigen":
            runs, base, c = [], None, None
            ramp = max(0.05, min(self.an.rest_duration(), 0.3))
            # the paper's split first: the mostly-actuated eigenvectors, up to the largest gap
            for keep in range(self.an.gap_keep, len(self.names) + 1):
                base = {"split": "count", "keep": keep, "start": "ramp", "ramp_s": round(ramp, 3)}
                c, r = self.low_gain("eigen", f"keep {keep}", self.amp_ladder[0], base)
                runs += r
                if c is not None:
                    break
            if c is None:
                return TechniqueDesign(tech, None, None, runs, notes, time.perf_counter() - t0)
            lam = self.an.eigvals
            notes.append(f"eigen split: the largest gap of the eigenvalues (paper: the mostly-"
                         f"actuated eigenvectors; {self.an.gap_keep}), or the fewest more that meet "
                         f"every requirement: {base['keep']} of {len(lam)} ({100 * lam[:base['keep']].sum() / lam.sum():.1f} % "
                         f"of the torque variance kept); ramp-in over the motion's initial rest "
                         f"{base['ramp_s']:g} s")
            first = c
            chosen, at1, r2, stop = self.amplify(
                lambda a, m: self.low_gain("eigen", first.variant, a, base, start=m), first)
            runs += r2
        else:
            raise ValueError(f"unknown technique {tech!r}")
        notes += stop["notes"]
        return TechniqueDesign(tech, chosen, at1, runs, notes, time.perf_counter() - t0,
                               {k: v for k, v in stop.items() if k != "notes"})

    def tradeoff(self, d: TechniqueDesign, extra=(2.0, 4.0)) -> list:
        """Candidates at the chosen amplification for the trade-off figure: those run, plus the
        chosen gains (or passive damping) raised uniformly by ``extra``."""
        if d.chosen is None:
            return []
        c = d.chosen
        pts = [x for x in d.candidates if x.amplification == c.amplification and x.variant == c.variant]
        if d.technique == "sil":
            _, r = self.sil(c.amplification, start=c.mult, uniform=extra)
        else:
            base = {k: v for k, v in c.params.items() if k not in ("kp", "kd")}
            _, r = self.low_gain(d.technique, c.variant, c.amplification, base, start=c.mult,
                                 uniform=extra)
        return pts + r
