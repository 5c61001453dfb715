"""Hardware data a robot description lacks, derived from the model by stated rules.

A URDF has no servo gains and no acceleration limits. Where a robot file gives none, they are
derived here from the model itself, and one warning lists every joint and quantity derived.

The rules (``DeriveRule``; every number can be set under ``derive:`` in a robot file):

* **reflected inertia** ``I`` of joint i: the inertia of everything the joint carries about its
  axis at the reference pose (zero, clipped into the limits), plus the rotor inertia
  (``rotor_inertia``/``armature``, 0 when not given). That is the diagonal ``M_ii`` of the joint-
  space mass matrix; for a prismatic joint the carried mass.
* **gravity load** ``tau_g``: ``g * sum(m_b * d_b)`` over the bodies b the joint carries, d_b
  the distance of b's COM from the joint axis at the reference pose: the largest gravity torque
  on the joint over every orientation of the axis (what the joints above it can do) with the
  joints below it at the reference pose; ``g * m`` for a prismatic joint.
* **gains**, on the *effective* inertia ``Ie = 1 / (M^-1)_ii`` (what the joint's servo moves
  when the other joints give way; at most ``I``, so the loop stays stable when they do):
  ``kp = max(Ie * w^2, tau_g / max_sag)`` with ``w = 2 pi bandwidth_hz`` (the servo reaches
  the target bandwidth, and sags at most ``max_sag`` under the full gravity load), but at most
  ``Ie * (2 pi max_bandwidth_hz)^2`` (a light distal joint is not tuned past what a 1 kHz loop
  with a cycle of delay holds; it sags more instead); ``kd = 2 * damping_ratio * sqrt(kp *
  sqrt(Ie * Ie_heavy))`` with ``Ie_heavy`` the largest effective inertia over the span poses
  (each joint in turn at +-90 deg, clipped into its limits): critically damped by default on
  the geometric mean of the light and the heavy pose, so a joint whose load changes many times
  over with the pose (a base yaw with the arm upright or stretched out) is damped at both
  ends: at a 90x range 0.32 of critical at the heavy pose (0.11 damped for the light pose
  alone, which fails the check's phase margin there) and 3.1 at the light one, whose faster
  derivative loop a cycle of delay still holds. But ``kd`` is at most ``derivative_share * Ie *
  rate_hz`` (0.25 at 1 kHz): past that the derivative loop's gain at the phase crossover a
  cycle of delay makes (~170 Hz) leaves less than the check's 6 dB of gain margin (a URDF has
  no rotor inertia, so its light distal joints moved too little inertia for the kd the rule
  gave: Panda, Baxter, iCub, TALOS, TIAGo and the test humanoids failed the check with their
  derived gains); capped, ``kp`` comes down to the stiffness that kd still damps by the rule.
  A given ``kp`` without ``kd`` gets the same ``kd`` rule.
* **acceleration limit**: ``effort_share * effort_limit / I``: the share of the joint's peak
  effort left for accelerating after holding the load (a joint without an effort limit gets
  none, and a node that needs one reports the joint at validation).
* nothing is derived for friction (0 unless given) or velocity limits (URDF requires them).
"""
from __future__ import annotations

import logging
import math
import os
from dataclasses import dataclass, fields, replace
from typing import Iterable, Mapping

import numpy as np

from .robot import RobotModel

log = logging.getLogger("secact.model")

G = 9.81

#: What a robot file can say about a joint; the derivation fills only the ones not given.
DERIVABLE = ("kp", "kd", "acceleration_limit")


@dataclass(frozen=True)
class DeriveRule:
    """Parameters of the derivation rules (see module docstring)."""

    bandwidth_hz: float = 8.0
    damping_ratio: float = 1.0
    max_sag: float = 0.01        # rad (m for prismatic) under the full gravity load
    effort_share: float = 0.5
    max_bandwidth_hz: float = 20.0
    rate_hz: float = 1000.0      # the servo loop's rate (one cycle of delay)
    derivative_share: float = 0.25

    @classmethod
    def keys(cls) -> list:
        """Names of the rule parameters (the keys of a robot file's ``derive:`` block)."""
        return [f.name for f in fields(cls)]

    def describe(self, what=("kp", "kd", "acceleration limit")) -> str:
        """The rules for the quantities ``what`` in one line, with this rule's numbers."""
        parts = []
        if "kp" in what:
            parts.append(f"kp = max(Ie (2 pi {self.bandwidth_hz:g} Hz)^2, gravity load / "
                         f"{self.max_sag:g}) but at most Ie (2 pi {self.max_bandwidth_hz:g} Hz)^2")
        if "kd" in what:
            parts.append(f"kd = 2 x {self.damping_ratio:g} sqrt(kp sqrt(Ie Ie_heavy)) but at most "
                         f"{self.derivative_share:g} Ie x {self.rate_hz:g} Hz (then kp lowered "
                         f"to keep that damping)")
        if "acceleration limit" in what:
            parts.append(f"acceleration = {self.effort_share:g} x effort / I")
        uses = (["I = carried inertia about the axis + rotor inertia"]
                if "acceleration limit" in what else []) + \
            (["Ie = 1 / (M^-1)_ii at the reference pose"] if {"kp", "kd"} & set(what) else []) + \
            (["Ie_heavy its largest with one joint at +-90 deg"] if "kd" in what else [])
        return ", ".join(parts) + "; " + ", ".join(uses)


def reference_pose(model: RobotModel) -> np.ndarray:
    """Zero, clipped into each joint's limits (the pose the rules evaluate the model at)."""
    return np.clip(np.zeros(model.dof), model.lower, model.upper)


def carried_inertia_and_load(model: RobotModel, q=None) -> tuple:
    """``(I, tau_g)`` per independent joint at pose ``q`` (default :func:`reference_pose`),
    without rotor inertia: ``I`` the inertia about the joint axis of all the joint carries (the
    mass-matrix diagonal), ``tau_g`` the gravity-load bound of the module docstring. A mimic
    joint's subtree counts for its master."""
    from .kinematics import Kinematics
    kin = Kinematics(model)
    q = reference_pose(model) if q is None else np.asarray(q, dtype=float)
    P = kin.poses(q)
    tree = kin.tree
    # bodies in the subtree of each tree joint (the child and everything below it)
    below: dict = {}
    for k in range(len(tree) - 1, -1, -1):
        j = tree[k]
        below[j.child] = [j.child] + [b for kk in range(len(tree)) if tree[kk].parent == j.child
                                      for b in below.get(tree[kk].child, [])]
    n = model.dof
    inertia, load = np.zeros(n), np.zeros(n)
    index = {jn: i for i, jn in enumerate(model.joint_names)}
    for k, j in enumerate(tree):
        i = index.get(j.mimic[0]) if j.mimic else index[j.name]
        mult = float(j.mimic[1]) if j.mimic else 1.0
        a, o = P["_axes"][k]
        for b in below[j.child]:
            link = model.links[b]
            if link.mass <= 0.0 and not np.any(link.inertia):
                continue
            R, p = P[b]
            c = R @ link.com + p
            if j.is_prismatic:
                inertia[i] += mult * mult * link.mass
                load[i] += abs(mult) * G * link.mass
            else:
                Iw = R @ link.inertia @ R.T
                r = c - o
                r_perp = r - a * float(a @ r)
                inertia[i] += mult * mult * (float(a @ Iw @ a) + link.mass * float(r_perp @ r_perp))
                load[i] += abs(mult) * G * link.mass * float(np.linalg.norm(r_perp))
    return inertia, load


def mass_matrix(model: RobotModel, q=None, rotor: bool = True) -> np.ndarray:
    """Joint-space mass matrix at ``q`` (default :func:`reference_pose`) from the bodies'
    Jacobians, ``M = sum_b m_b Jv^T Jv + Jw^T I_b Jw``, plus the rotor inertia on the diagonal."""
    from .kinematics import Kinematics
    kin = Kinematics(model)
    q = reference_pose(model) if q is None else np.asarray(q, dtype=float)
    P = kin.poses(q)
    M = np.zeros((model.dof, model.dof))
    for b, link in model.links.items():
        if b == model.base_link or (link.mass <= 0.0 and not np.any(link.inertia)):
            continue
        J = kin.jacobian(b, q, link.com, poses=P)  # (one pose for all: O(n^2), not n^3)
        R = P[b][0]
        M += link.mass * J[:3].T @ J[:3] + J[3:].T @ (R @ link.inertia @ R.T) @ J[3:]
    if rotor:
        M += np.diag(model.rotor_inertia)
    return M


def _effective_inertia(M: np.ndarray) -> np.ndarray:
    """``1 / (M^-1)_ii``: what each joint's servo moves when the others give way."""
    try:
        return 1.0 / np.diag(np.linalg.inv(M))
    except np.linalg.LinAlgError:   # a massless joint: fall back to the carried inertia
        return np.diag(M).copy()


def span_poses(model: RobotModel) -> list:
    """The poses the damping rule looks at beside the reference: each joint in turn at +-90 deg
    (+-0.1 m prismatic), clipped into its limits, the others at the reference pose."""
    q0 = reference_pose(model)
    poses = []
    for i, j in enumerate(model.joints):
        reach = 0.1 if j.is_prismatic else math.pi / 2
        for s in (-reach, reach):
            q = q0.copy()
            q[i] = min(max(s, model.lower[i]), model.upper[i])
            if q[i] != q0[i]:
                poses.append(q)
    return poses


def derive_hardware(model: RobotModel, given: Mapping[str, Iterable[str]] | None = None,
                    rule: DeriveRule | None = None) -> tuple:
    """Fill what is not in ``given`` (``{joint: {"kp", "kd", "acceleration_limit"}}``; ``None``:
    nothing given) by the rules; return ``(model, derived)`` with ``derived`` mapping each
    quantity to the joints it was derived for."""
    rule = rule or DeriveRule()
    given = {k: set(v) for k, v in (given or {}).items()}
    I_link, load = carried_inertia_and_load(model)
    M = mass_matrix(model)
    I_eff = _effective_inertia(M)
    # the damping is for every pose, not the reference alone: the inertia a joint moves can
    # change many times over with the pose (a base yaw with the arm upright or stretched out)
    I_span = I_eff
    if any("kd" not in given.get(j.name, set()) for j in model.joints):
        spans = [I_eff] + [_effective_inertia(mass_matrix(model, q)) for q in span_poses(model)]
        I_span = np.max(spans, axis=0)
    dt = 1.0 / rule.rate_hz
    w = 2.0 * math.pi * rule.bandwidth_hz
    w_max = 2.0 * math.pi * rule.max_bandwidth_hz
    derived: dict = {}
    joints = []
    for i, j in enumerate(model.joints):
        have = given.get(j.name, set())
        hw = j.hardware
        I = max(I_link[i] + hw.rotor_inertia, 1e-9)
        Ie = max(min(float(I_eff[i]), I), 1e-9)
        kw = {}
        if "kp" not in have:
            kw["kp"] = min(max(Ie * w * w, load[i] / rule.max_sag), Ie * w_max * w_max)
            derived.setdefault("kp", []).append(j.name)
        kp = kw.get("kp", hw.kp)
        if "kd" not in have:
            Ihi = max(float(I_span[i]), Ie)  # the heaviest pose's effective inertia
            kd = 2.0 * rule.damping_ratio * math.sqrt(max(kp, 0.0) * math.sqrt(Ie * Ihi))
            # the derivative loop a cycle of delay holds: kd dt / Ie at most derivative_share
            # (0.25 keeps the check's 6 dB of gain margin at the phase crossover with room);
            # capped there, the stiffness comes down with it so that the damping rule holds
            kd_max = rule.derivative_share * Ie / dt
            if kd > kd_max:
                kd = kd_max
                if "kp" in kw:
                    kw["kp"] = min(kw["kp"], (kd / (2.0 * rule.damping_ratio)) ** 2
                                   / math.sqrt(Ie * Ihi))
            kw["kd"] = kd
            derived.setdefault("kd", []).append(j.name)
        lim = {}
        if "acceleration_limit" not in have and not math.isfinite(j.acceleration_limit) \
                and math.isfinite(j.effort_limit):
            lim["acceleration_limit"] = rule.effort_share * j.effort_limit / I
            derived.setdefault("acceleration limit", []).append(j.name)
        joints.append(replace(j, hardware=replace(hw, **kw), **lim) if (kw or lim) else j)
    if not derived:
        return model, derived
    out = RobotModel(model.name, model.base_link, dict(model.links), joints, dict(model.frames),
                     list(model.mimic_joints), model.source, model.parts,
                     renamed=dict(model.renamed), held_fixed=dict(model.held_fixed),
                     source_lines=model.source_lines)
    return out, derived


_warned: set = set()


def warn_derived(model: RobotModel, derived: Mapping[str, list], rule: DeriveRule) -> None:
    """One warning (once per process and robot file) listing what was derived and the rule."""
    if not derived:
        return
    # (one robot file named two ways -- from the design's folder and from a graph's -- is one;
    # the same quantities derived for the same joints are one warning, whatever the other
    # joints' data: a design lowering a bare URDF's gains step by step had said it 21 times)
    key = (os.path.normpath(os.path.abspath(model.source)) if model.source else model.name,
           tuple((what, tuple(names)) for what, names in derived.items()))
    if key in _warned:
        return
    _warned.add(key)
    no_rotor = [j.name for j in model.joints if j.hardware.rotor_inertia == 0.0]
    parts = []
    for what, names in derived.items():
        parts.append(f"{what} for {_names(names, model.dof)}")
    msg = (f"robot '{model.name}' ({model.source}): derived from the model, no hardware data "
           f"given: {'; '.join(parts)} (rule: {rule.describe(tuple(derived))})")
    if no_rotor:
        msg += f"; no rotor inertia given for {_names(no_rotor, model.dof)} (0 used)"
    log.warning("%s", msg + ". Give them in a robot file beside the URDF to silence this.")


#: Velocity limits above these are no robot joint's (direct drives reach some 50 rad/s): a
#: URDF's placeholder (solo12, finger_edu: 1000 rad/s, 1000 N m on every joint).
PLACEHOLDER_VELOCITY = 100.0       # rad/s
PLACEHOLDER_VELOCITY_M = 20.0      # m/s, prismatic

_warned_limits: set = set()


def warn_placeholder_limits(model: RobotModel) -> list[str]:
    """One warning (once per process and robot) naming the joints whose velocity limit no real
    joint has: the driver's rate limits and start-up ramp rest on these numbers. Returns the
    joints named."""
    bad = [j for j in model.joints if math.isfinite(j.velocity_limit) and j.velocity_limit >
           (PLACEHOLDER_VELOCITY_M if j.is_prismatic else PLACEHOLDER_VELOCITY)]
    if not bad:
        return []
    key = (os.path.normpath(os.path.abspath(model.source)) if model.source else "",
           model.fingerprint())
    if key not in _warned_limits:
        _warned_limits.add(key)
        values = sorted({f"{j.velocity_limit:g}" for j in bad})
        efforts = sorted({f"{j.effort_limit:g}" for j in bad if math.isfinite(j.effort_limit)})
        log.warning(
            "robot '%s' (%s): velocity limits of %s look like placeholders, not the robot's "
            "(%s %s; above %g rad/s, %g m/s prismatic, no joint moves%s): the driver rate-limits "
            "with them (only its start-up ramp has a cap of its own, startup_speed_max) and the "
            "robot side trusts them; give the real ones in a robot file (joints: {NAME: "
            "{limits: {velocity: ..., effort: ...}}})", model.name, model.source,
            _names([j.name for j in bad], model.dof), "/".join(values),
            "rad/s" if not all(j.is_prismatic for j in bad) else "m/s",
            PLACEHOLDER_VELOCITY, PLACEHOLDER_VELOCITY_M,
            f"; effort {'/'.join(efforts)}" if efforts else "")
    return [j.name for j in bad]


def _names(names, dof) -> str:
    if len(names) == dof:
        return f"all {dof} joints"
    if len(names) > 6:
        return f"{len(names)} joints ({', '.join(names[:5])}, ...)"
    return ", ".join(names)
