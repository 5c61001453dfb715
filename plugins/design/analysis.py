"""What a primary motion says about a robot's DOFs: which the motion moves (primary), which
support them, and the eigen-analysis of its torque covariance (paper Sec. IV-3, eq. 1).

Rules (printed by ``secact design``):

- **primary**: a joint the primary trajectory moves by more than ``MOVE_THRESHOLD`` (1 degree
  peak to peak; a prismatic joint ``MOVE_THRESHOLD_M``, 1 mm); ``--primary`` overrides. Every other joint is **secondary**.
- **reached**: a joint the primary motion can move through the body: connected to a primary
  joint by a chain of non-zero mass-matrix couplings (at any of a few poses along the motion).
  A joint with no such chain (the other arm of a robot on a fixed torso) cannot show
  secondary motion from this motion whatever the technique.
- **supporting**: a secondary joint on the kinematic chain between the base and a primary joint
  (SIMON's torso under the swinging arm); **carried**: one below a primary joint (the hand of
  the swinging arm). SIL keeps supporting joints actuated (paper Sec. VI-A: "since the torso
  supports the right arm, it must remain actuated in SIL"). The **free** joints (secondary,
  neither supporting nor carried: they "do not participate in the primary motion") are SIL's
  passive set and the joints the secondary motion is judged on if the motion reaches any of
  them; else (a robot on a fixed torso, a humanoid whose moving waist carries both arms) the
  reached carried joints take that role.
- **eigen-analysis**: inverse dynamics of the motion on the nominal robot, M x M covariance of
  the torques, its eigenvectors; the largest linear gap splits mostly-actuated from
  near-unactuated eigenvectors. Each joint's *actuation* is the share of the total torque
  variance that lies on it; a joint below ``NEAR_UNACTUATED`` (1 %) of the largest is a
  near-unactuated coordinate: where the paper says secondary action belongs.
- **ramps** (:func:`primary_ramps`): a primary motion that starts or ends moving (a joint
  faster than ``MOVING_SPEED`` at its first or last sample: a recorded clip cut mid-swing)
  is a velocity step for the robot, and for a light carried joint (a wrist) a whip far over
  its velocity limit whatever its gains. It gets C2 ramps from rest at the zero pose into
  the motion and back (the zero pose, not the first: a technique's simulation starts with its
  commands at zero, and the exudyn backend's first step after ``set_state`` at a bent pose
  whips the light joints, measured 11.5 rad/s on the humanoid's right wrist, 0 with MuJoCo), each as long as the shortest of ``RAMP_LADDER`` that keeps every joint
  within ``RAMP_LIMIT_SHARE`` of its velocity and acceleration limits during the ramps (or
  within the motion's own peak share, where the motion itself uses more).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from secact.errors import ConfigError, did_you_mean, located
from secact.namematch import select

from .evaluate import amount, prismatic_mask

#: Peak-to-peak motion [rad] above which the primary trajectory "moves" a joint.
MOVE_THRESHOLD = math.radians(1.0)
#: The same for a prismatic joint [m]: a rail the motion moves by 1.5 cm is primary (judged
#: against 1 degree read as metres, it was left at low gain and wandered 6 cm).
MOVE_THRESHOLD_M = 1e-3
#: Torque variance share (of the largest joint's) below which a joint is near-unactuated.
NEAR_UNACTUATED = 0.01
#: Speed [rad/s] at the motion's first or last sample above which it "starts/ends moving".
MOVING_SPEED = 0.05
#: Ramp durations [s] tried (the shortest within the limits is used).
RAMP_LADDER = (0.25, 0.5, 1.0, 2.0, 4.0)
#: Share of each joint's velocity and acceleration limit a ramp may use.
RAMP_LIMIT_SHARE = 0.5


@dataclass
class MotionAnalysis:
    """The DOF roles of one robot under one primary motion."""

    names: list
    traj: object                 # secact.plugins.sources.motion.Trajectory (robot order)
    range_rad: np.ndarray        # peak-to-peak of each joint over the motion [rad, m]
    primary: np.ndarray          # bool mask
    primary_rule: str            # "moved by the motion" or "--primary"
    supporting: np.ndarray       # secondary joints that carry a primary joint
    carried: np.ndarray          # secondary joints below a primary joint
    reached: np.ndarray          # joints coupled to a primary joint through the mass matrix
    tau: np.ndarray              # (T x M) nominal inverse dynamics (subsampled)
    eigvals: np.ndarray
    eigvecs: np.ndarray
    gap_keep: int                # eigenvectors kept by the largest linear gap
    actuation: np.ndarray        # per joint, torque variance share of the largest
    #: per joint the largest gravity torque along the motion on the nominal robot [N m]
    gravity_peak: np.ndarray = None
    #: per joint the gravity torque at the motion's first pose over the largest the joint can
    #: carry (its load, :func:`secact.model.derive.carried_inertia_and_load`): the sine of how
    #: far its carried mass is off hanging at rest there (0 for a joint gravity does not load)
    rest_offset: np.ndarray = None
    #: per joint whether it is prismatic (its range in m)
    prismatic: np.ndarray = None

    @property
    def secondary(self) -> np.ndarray:
        """Mask of the secondary joints."""
        return ~self.primary

    @property
    def free(self) -> np.ndarray:
        """Secondary joints that neither support nor ride on a primary one."""
        return ~self.primary & ~self.supporting & ~self.carried

    @property
    def passive_set(self) -> np.ndarray:
        """SIL's passive joints and the joints secondary motion is judged on: the free joints if
        the motion reaches any of them, else the reached carried ones."""
        if (self.free & self.reached).any():
            return self.free
        return self.carried & self.reached

    @property
    def near_unactuated(self) -> np.ndarray:
        """Joints whose torque variance is below 1 % of the largest."""
        return self.actuation < NEAR_UNACTUATED

    def select(self, mask) -> list:
        """Names of the joints in ``mask``."""
        return [n for n, m in zip(self.names, mask) if m]

    def rest_duration(self) -> float:
        """Seconds before any joint has moved 0.1 degree from its first pose (the motion's
        initial rest; eigen's ramp goes there)."""
        d = np.abs(self.traj.q - self.traj.q[0]).max(axis=1)
        moving = np.nonzero(d > math.radians(0.1))[0]
        return float(self.traj.t[moving[0]]) if len(moving) else float(self.traj.t[-1])

    def lines(self) -> list:
        """The analysis as printed lines."""
        out = [f"primary DOFs ({self.primary_rule}): " + ", ".join(
            f"{n} {amount(r, pr, 0)}" for n, r, p, pr in
            zip(self.names, self.range_rad, self.primary,
                self.prismatic if self.prismatic is not None else [False] * len(self.names))
            if p)]
        if self.primary_rule == "--primary":
            pr_mask = (self.prismatic if self.prismatic is not None
                       else np.zeros(len(self.names), dtype=bool))
            left = self.secondary & (self.range_rad > np.where(pr_mask, MOVE_THRESHOLD_M,
                                                               MOVE_THRESHOLD))
            if left.any():
                # (the techniques give them low gains or none: a clip's wrist turn of 180 deg
                # had become "secondary motion" of 160-200 deg, the wrist ending 39 deg off)
                out.append("note: the motion moves " + ", ".join(
                    f"{n} {amount(r, pr, 0)}" for n, r, m, pr in
                    zip(self.names, self.range_rad, left, pr_mask) if m)
                    + " too, which --primary leaves secondary: their recorded motion is not "
                      "followed, and what they do is judged as secondary motion (name them in "
                      "--primary to have it followed)")
        # what the source will say when the graphs run (a mimic joint's column ignored, a
        # sample read past a limit), said once here too
        out += [f"motion: {n}" for n in getattr(self.traj, "notes", None) or ()]
        out.append("secondary DOFs supporting a primary one (actuated in SIL): "
                   + (", ".join(self.select(self.supporting)) or "none")
                   + "; carried by one: " + (", ".join(self.select(self.carried)) or "none"))
        out.append("secondary DOFs free of the primary motion: "
                   + (", ".join(self.select(self.free)) or "none")
                   + "; not reached by it (no inertial coupling to a primary joint): "
                   + (", ".join(self.select(~self.reached)) or "none"))
        out.append("SIL's passive set and the DOFs secondary motion is judged on ("
                   + ("the free ones" if (self.free & self.reached).any()
                      else "no free DOF the motion reaches: the reached carried ones")
                   + "): " + (", ".join(self.select(self.passive_set)) or "none"))
        lam = self.eigvals
        kept = lam[:self.gap_keep].sum() / max(lam.sum(), 1e-300)
        out.append(f"eigen-analysis of the primary torque covariance ({self.tau.shape[0]} samples): "
                   f"largest linear gap keeps {self.gap_keep} of {len(lam)} eigenvectors "
                   f"({100 * kept:.1f} % of the variance); eigenvalues "
                   + " ".join(f"{v:.3g}" for v in lam[:6]) + (" ..." if len(lam) > 6 else ""))
        out.append(f"near-unactuated coordinates (torque variance < {100 * NEAR_UNACTUATED:g} % of "
                   f"the largest joint's): " + (", ".join(self.select(self.near_unactuated)) or "none")
                   + "; actuation share: " + ", ".join(
                       f"{n} {a:.2g}" for n, a in zip(self.names, self.actuation) if a >= NEAR_UNACTUATED))
        return out


def load_on_robot(model, motion_path, rate_hz: float, limits: bool = True, **params):
    """The motion file sampled at ``rate_hz`` in ``model``'s joint order, its mimic joints
    dropped and (``limits``) its samples checked against the joint ranges, as a graph's source
    loads it; ``params`` are the source's motion-file params."""
    from secact.plugins.sources.motion import load_motion, robot_motion_kwargs
    notes: list = []
    kw = robot_motion_kwargs(model)
    if not limits:
        kw["limits"] = None
    traj = load_motion(Path(motion_path), rate_hz, notes=notes, **kw, **params)
    traj.notes = notes
    return traj


def primary_ramps(model, motion_path, motion_params: dict | None = None,
                  rate_hz: float = 1000.0) -> tuple:
    """``(params, note)``: the motion-file params (``ramp_in_s``, ``ramp_out_s``, ``rest``) that
    the ramp rule (module doc) adds to ``motion_params``, and the printed note; ``({}, note)``
    when the motion starts and ends at rest or the params already give ramps."""
    from secact.plugins.sources.motion import MotionFileError
    mp = {"missing": "zero", **(motion_params or {})}
    if mp.get("ramp_in_s") or mp.get("ramp_out_s"):
        return {}, "ramps: given by the motion params"
    names = list(model.joint_names)
    try:
        traj = load_on_robot(model, motion_path, rate_hz, **mp)
    except (MotionFileError, TypeError) as exc:
        raise located(str(exc), motion_path) from None
    ends = np.abs(np.stack([traj.qd[0], traj.qd[-1]]))
    if ends.max() <= MOVING_SPEED:
        return {}, (f"ramps: none (the motion starts and ends at rest: every joint under "
                    f"{MOVING_SPEED:g} rad/s at its first and last sample)")
    j, end = int(np.argmax(ends.max(axis=0))), int(np.argmax(ends.max(axis=1)))
    cause = (f"the motion {'starts' if end == 0 else 'ends'} moving ({names[j]} "
             f"{ends[end, j]:.2f} rad/s at its {'first' if end == 0 else 'last'} sample): a "
             f"velocity step")
    vlim = np.asarray(model.velocity_limit, float)
    alim = np.asarray(model.acceleration_limit, float)
    n_body = len(traj.t)
    v_own = np.abs(traj.qd).max(axis=0) / vlim
    a_own = np.abs(traj.qdd).max(axis=0) / alim
    for T in RAMP_LADDER:
        p = {"ramp_in_s": T, "ramp_out_s": T}
        tr = load_on_robot(model, motion_path, rate_hz, limits=False, **mp, **p)
        k = int(round(T * rate_hz))
        ramp = np.r_[0:k, k + n_body:len(tr.t)]
        v = np.abs(tr.qd[ramp]).max(axis=0) / vlim
        a = np.abs(tr.qdd[ramp]).max(axis=0) / alim
        # a ramp need not be gentler than the motion it leads into
        if np.all(v <= np.maximum(RAMP_LIMIT_SHARE, v_own + 1e-6)) and \
                np.all(a <= np.maximum(RAMP_LIMIT_SHARE, a_own + 1e-6)):
            return p, (f"ramps: {cause}; C2 ramps from rest at the zero pose, {T:g} s in and out "
                       f"(shortest of {'/'.join(f'{x:g}' for x in RAMP_LADDER)} s within "
                       f"{100 * RAMP_LIMIT_SHARE:g} % of every velocity and acceleration limit, or the "
                       f"motion's own peak share: "
                       f"peak {100 * v.max():.0f} % ({names[int(np.argmax(v))]}) and "
                       f"{100 * a.max():.0f} % ({names[int(np.argmax(a))]}))")
    raise ConfigError(f"{cause}, and no ramp of {'/'.join(f'{x:g}' for x in RAMP_LADDER)} s keeps "
                      f"the joints within {100 * RAMP_LIMIT_SHARE:g} % of their limits; give "
                      f"ramp_in_s/ramp_out_s with --motion-param", str(motion_path))


def reached_joints(sim, poses, primary: np.ndarray, rel: float = 1e-9) -> np.ndarray:
    """Mask of the joints connected to a ``primary`` joint by non-zero mass-matrix couplings
    (largest |M_ij| over ``poses`` above ``rel`` x the largest entry), transitively."""
    M = np.max([np.abs(np.asarray(sim.mass_matrix(q), float)) for q in poses], axis=0)
    adj = M > rel * M.max()
    seen = np.asarray(primary, bool).copy()
    frontier = seen.copy()
    while frontier.any():
        nxt = adj[frontier].any(axis=0) & ~seen
        seen |= nxt
        frontier = nxt
    return seen


def chain_joints(model, primary: np.ndarray) -> tuple:
    """(supporting, carried): masks of the joints between the base and a ``primary`` joint
    (its ancestors) and of those below one (its descendants)."""
    by_child = {j.child: j for j in model.joints}
    idx = {n: i for i, n in enumerate(model.joint_names)}

    def ancestors(j):
        link, out = j.parent, []
        while link in by_child:
            a = by_child[link]
            out.append(a.name)
            link = a.parent
        return out
    prim = {n for n, p in zip(model.joint_names, primary) if p}
    sup = np.zeros(len(idx), dtype=bool)
    car = np.zeros(len(idx), dtype=bool)
    for j in model.joints:
        if j.name not in idx:
            continue
        anc = ancestors(j)
        if j.name in prim:
            for a in anc:
                if a in idx:
                    sup[idx[a]] = True
        elif prim.intersection(anc):
            car[idx[j.name]] = True
    return sup & ~primary, car & ~primary & ~sup


def analyse_motion(model, motion_path, make_simulator, primary_patterns=None,
                   rate_hz: float = 1000.0, stride: int = 10,
                   motion_params: dict | None = None) -> MotionAnalysis:
    """:class:`MotionAnalysis` of ``motion_path`` on ``model`` (``make_simulator(model,
    overrides)`` gives the nominal robot's inverse dynamics); ``motion_params`` are the
    sources' motion-file params (``names``, ``floating_base``, ...)."""
    from secact.plugins.sources.motion import MotionFileError
    names = list(model.joint_names)
    kw = {"missing": "zero", **(motion_params or {})}
    try:
        traj = load_on_robot(model, motion_path, rate_hz, **kw)
    except (MotionFileError, TypeError) as exc:
        raise located(str(exc), motion_path) from None
    body = traj
    if kw.get("ramp_in_s") or kw.get("ramp_out_s"):
        # what the motion moves is judged on the motion itself, not on the ramps to rest
        body = load_on_robot(model, motion_path, rate_hz, limits=False,
                             **{k: v for k, v in kw.items() if k not in ("ramp_in_s", "ramp_out_s")})
    rng = body.q.max(axis=0) - body.q.min(axis=0)
    prismatic = prismatic_mask(model)
    threshold = f"{math.degrees(MOVE_THRESHOLD):g} deg" + (
        f" ({1e3 * MOVE_THRESHOLD_M:g} mm for a prismatic joint)" if prismatic.any() else "")
    if primary_patterns:
        primary = np.zeros(len(names), dtype=bool)
        for pat in primary_patterns:
            hit = np.zeros(len(names), dtype=bool)
            hit[select(pat, names)] = True
            if not hit.any():
                raise ConfigError(f"--primary: '{pat}' matches no joint of robot '{model.name}'"
                                  f"{did_you_mean(pat, names)}", None)
            primary |= hit
        rule = "--primary"
    else:
        primary = rng > np.where(prismatic, MOVE_THRESHOLD_M, MOVE_THRESHOLD)
        rule = f"moved > {threshold} by the motion"
    if not primary.any():
        raise ConfigError(f"the motion moves no joint by more than {threshold}; give --primary",
                          str(motion_path))
    if primary.all():
        raise ConfigError("every joint is primary: nothing is left for secondary action; give "
                          "--primary", str(motion_path))
    from secact.simulator import SimOverrides
    sim = make_simulator(model, SimOverrides(rotor_inertia=False))
    sel = slice(None, None, stride)
    tau = np.array([sim.inverse_dynamics(q, qd, qdd)
                    for q, qd, qdd in zip(traj.q[sel], traj.qd[sel], traj.qdd[sel])])
    grav = np.abs([sim.gravity_torques(q) for q in traj.q[sel]]).max(axis=0)
    from secact.model.derive import carried_inertia_and_load
    _, load = carried_inertia_and_load(model, traj.q[0])
    load = np.asarray(load, float)
    g0 = np.abs(np.asarray(sim.gravity_torques(traj.q[0]), float))
    rest = np.where(load > 1e-9, g0 / np.maximum(load, 1e-9), 0.0)
    d = tau - tau.mean(axis=0)
    cov = d.T @ d / max(len(tau), 1)
    u, s, _ = np.linalg.svd(cov)          # symmetric PSD: the SVD is the eigendecomposition
    keep = int(np.argmax(s[:-1] - s[1:]) + 1) if len(s) > 1 else 1
    var = np.diag(cov)
    act = var / max(var.max(), 1e-300)
    sup, car = chain_joints(model, primary)
    poses = traj.q[np.linspace(0, len(traj.t) - 1, 5).round().astype(int)]
    reached = reached_joints(sim, poses, primary)
    return MotionAnalysis(names, traj, rng, primary, rule, sup, car, reached, tau, s, u, keep, act,
                          grav, rest, prismatic)
