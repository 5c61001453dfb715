"""Derived hardware gains lowered where the robot's own loop fails the check along a motion.

A bare URDF has no servo gains: :mod:`secact.model.derive` derives them at the reference pose
and a few span poses. Along a primary motion the inertia a joint moves can fall further (a
shoulder roll with the arm raised moved a fifth of its reference inertia on a 19-DOF humanoid),
and the derivative gain a cycle of delay holds falls with it: the robot's own loop then fails
the stability check and nothing can be designed on it. Where those gains are derived (not the
lab's), :func:`lower_derived_gains` lowers them by one rule and writes them into a robot file
beside the graphs, which the designed graphs then use:

    every joint the check names: kp x f^2, kd x f (the same damping ratio, the servo's
    bandwidth x f), f = 0.8, 0.64, ... per joint, each step taken on the joints still failing,
    until the loop passes (at most 20 steps; f >= 0.8^20 ~ 0.012).
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Callable

import yaml

#: The bandwidth step, and how many are taken at most on one joint.
STEP = 0.8
MAX_STEPS = 20


def lower_derived_gains(urdf: Path, model, out_path: Path, failing: list,
                        check: Callable[[Path], tuple], header: str) -> tuple:
    """Lower the derived gains of the joints the hardware loop's check names (``failing``,
    then whichever it names next) until ``check(robot_file) -> (ok, failing joints, verdict)``
    passes; the robot file written to ``out_path`` (``urdf:`` and the lowered joints'
    gains, ``header`` as its first comment lines). Returns ``(path, per-joint factors, verdict)``,
    or ``(None, factors, verdict)`` when no step count passes (the file is removed)."""
    names = list(model.joint_names)
    base = {j.name: (float(j.hardware.kp), float(j.hardware.kd)) for j in model.joints}
    steps: dict[str, int] = {}
    bad = [j for j in failing if j in base]
    verdict = ""
    for _ in range(MAX_STEPS * max(1, len(names))):
        if not bad:
            break
        for j in bad:
            steps[j] = steps.get(j, 0) + 1
        if max(steps.values()) > MAX_STEPS:
            break
        _write(out_path, urdf, header, {j: _lowered(base[j], n) for j, n in steps.items()},
               names)
        ok, now, verdict = check(out_path)
        if ok:
            return out_path, {j: STEP ** n for j, n in steps.items()}, verdict
        bad = [j for j in now if j in base] or list(steps)
    if out_path.exists():
        out_path.unlink()
    return None, {j: STEP ** n for j, n in steps.items()}, verdict


def _lowered(gains: tuple, n: int) -> tuple:
    kp, kd = gains
    f = STEP ** n
    return kp * f * f, kd * f


def _write(path: Path, urdf: Path, header: str, gains: dict, order: list) -> None:
    rel = os.path.relpath(Path(urdf).resolve(), Path(path).parent.resolve())
    joints = {j: {"hardware": {"kp": float(f"{kp:.4g}"), "kd": float(f"{kd:.4g}")}}
              for j, (kp, kd) in sorted(gains.items(), key=lambda t: order.index(t[0]))}
    body = yaml.safe_dump({"urdf": rel, "joints": joints}, sort_keys=False,
                          default_flow_style=None, width=100)
    comment = "".join(f"# {line}".rstrip() + "\n" for line in header.splitlines())
    path.write_text(comment + body)
