"""Derived hardware gains lowered where the robot's own loop fails the check along a motion.

A bare URDF has no servo gains: :mod:`secact.model.derive` derives them at the reference pose
and a few span poses. Along a primary motion the inertia a joint moves can fall further (a
shoulder roll with the arm raised moved a fifth of its reference inertia on a 19-DOF humanoid),
and the derivative gain a cycle of delay holds falls with it: the robot's own loop then fails
the stability check and nothing can be designed on it. Where those gains are derived (not the
lab's), :func:`lower_derived_gains` lowers them by one rule and writes them into a robot file
beside the graphs, which the designed graphs then use:

    each joint the check names, by what it failed, with f = 0.8:
    * only phase margins or damping ratios (too little damping where the motion takes the
      joint: a pose heavier than the derivation's): kd x 1/f, kp kept (the damping ratio
      x 1/f);
    * a gain margin or an unstable mode at any pose (too much gain for a cycle of delay where
      the joint moves less inertia; more damping would cut that margin further): kp x f^2, kd
      x f (the same damping ratio, the bandwidth x f);
    one step on every joint still failing, until the loop passes (at most 20 steps on a joint).
    A step of each kind on one joint (a phase margin mended past the gain margin) comes to
    kp x f^2 with kd kept: more damping at a lower bandwidth.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Callable

import yaml

#: The step factor, and how many steps are taken at most on one joint.
STEP = 0.8
MAX_STEPS = 20
#: The check's failures that ask for more damping, when a joint has no other; any other lowers
#: the gains.
MORE_DAMPING = ("phase margin", "damping")
#: The two steps as (kp exponent, kd exponent) of f.
DAMP, LOWER = (0, -1), (2, 1)


def lower_derived_gains(urdf: Path, model, out_path: Path, failing: list,
                        check: Callable[[Path], tuple], header: str) -> tuple:
    """Step the derived gains of the joints the hardware loop's check names (``failing``:
    ``(joint, what failed)`` pairs, then whichever it names next) by the module's rule until
    ``check(robot_file) -> (ok, failing pairs, verdict)`` passes; the robot file written to
    ``out_path`` (``urdf:`` and the stepped joints' gains, ``header`` as its first comment
    lines). Returns ``(path, per-joint (kp factor, kd factor), verdict)``, or ``(None,
    factors, verdict)`` when no step count passes (the file is removed). ``what failed`` is
    a kind of :class:`secact.stability.report.Finding` or a tuple of them."""
    names = list(model.joint_names)
    base = {j.name: (float(j.hardware.kp), float(j.hardware.kd)) for j in model.joints}
    powers: dict[str, list] = {}     # joint -> [kp exponent, kd exponent, steps taken]
    bad = [(j, what) for j, what in failing if j in base]
    verdict = ""

    def factors() -> dict:
        return {j: (STEP ** a, STEP ** b) for j, (a, b, _) in powers.items()}

    for _ in range(MAX_STEPS * max(1, len(names))):
        if not bad:
            break
        for j, what in bad:
            kinds = (what,) if isinstance(what, str) else tuple(what)
            a, b = DAMP if kinds and set(kinds) <= set(MORE_DAMPING) else LOWER
            p = powers.setdefault(j, [0, 0, 0])
            p[0], p[1], p[2] = p[0] + a, p[1] + b, p[2] + 1
        if max(p[2] for p in powers.values()) > MAX_STEPS:
            break
        _write(out_path, urdf, header, {j: (base[j][0] * fp, base[j][1] * fd)
                                        for j, (fp, fd) in factors().items()}, names)
        ok, now, verdict = check(out_path)
        if ok:
            return out_path, factors(), verdict
        # a failure that names no joint (loop-wide) lowers the gains of every joint stepped so far
        bad = [(j, what) for j, what in now if j in base] or [(j, "") for j in powers]
    if out_path.exists():
        out_path.unlink()
    return None, factors(), verdict


def said_factors(factors: dict) -> str:
    """``joint kp xA kd xB`` per stepped joint (a factor of 1 left out), for the design's
    output and the robot file's header."""
    out = []
    for j, (fp, fd) in factors.items():
        parts = [f"{k} x{f:.3g}" for k, f in (("kp", fp), ("kd", fd)) if abs(f - 1.0) > 1e-12]
        out.append(f"{j} " + " ".join(parts or ["x1"]))
    return ", ".join(out)


def _write(path: Path, urdf: Path, header: str, gains: dict, order: list) -> None:
    rel = os.path.relpath(Path(urdf).resolve(), Path(path).parent.resolve())
    joints = {j: {"hardware": {"kp": float(f"{kp:.4g}"), "kd": float(f"{kd:.4g}")}}
              for j, (kp, kd) in sorted(gains.items(), key=lambda t: order.index(t[0]))}
    body = yaml.safe_dump({"urdf": rel, "joints": joints}, sort_keys=False,
                          default_flow_style=None, width=100)
    comment = "".join(f"# {line}".rstrip() + "\n" for line in header.splitlines())
    path.write_text(comment + body)
