"""Is a loaded robot model physical? Checks a loader's parser cannot make.

A robot file can be well-formed and still describe something no simulator or driver should
accept: a negative velocity limit, a link with inertia but no mass, an inertia tensor that is
not positive definite or violates the triangle inequality, limits of 1e300 m. :func:`problems`
lists them (every one, each naming the joint or link); :func:`check_robot_file` loads a file and
returns the first problem as one line, catching what a loader may raise on a hostile file (deep
recursion, memory) so that the caller can report it as a configuration error.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

#: Largest finite joint range bound accepted, rad or m (beyond it a limit is a typo or a
#: placeholder; use a continuous joint for an unlimited revolute one).
MAX_LIMIT = 1.0e3
#: Largest finite velocity (rad/s, m/s), effort (N m, N) and acceleration limit accepted.
MAX_RATE = 1.0e6
#: Largest robot file read, bytes.
MAX_FILE_BYTES = 16 * 1024 * 1024


def _inertia_problem(m: float, inertia: np.ndarray) -> str | None:
    if not np.all(np.isfinite(inertia)):
        return "inertia is not finite"
    if not np.allclose(inertia, inertia.T, rtol=1e-6, atol=1e-12):
        return "inertia is not symmetric"
    if not np.any(inertia):
        return None if m >= 0 else "negative mass"
    if m <= 0:
        return (f"mass {m:g} kg with a non-zero inertia (a body with inertia has mass: a "
                f"forgotten <mass>?)")
    ev = np.linalg.eigvalsh(0.5 * (inertia + inertia.T))
    if ev[0] <= 0:
        return (f"inertia is not positive definite (principal moments "
                f"{', '.join(f'{e:.3g}' for e in ev)})")
    a, b, c = ev
    tol = 1e-9 * (a + b + c)
    if c > a + b + tol:
        return (f"principal moments {a:.3g}, {b:.3g}, {c:.3g} violate the triangle inequality "
                f"(the largest exceeds the sum of the other two, {a + b:.3g}, by "
                f"{100 * (c - a - b) / c:.0f} %: a placeholder? give the link its real inertia, "
                f"or set balance_inertia: true in a robot file beside the URDF to take the "
                f"moments' mean, as MuJoCo's balanceinertia does; a miss within 10 % is mended "
                f"when a URDF loads)")
    return None


def problems(model) -> list[str]:
    """Everything non-physical about ``model`` (a :class:`~secact.model.RobotModel`)."""
    out: list[str] = []
    if not model.joints:
        out.append("no joint moves: every joint is fixed (in the file, or listed under "
                   "'fixed:' in the robot file); there is nothing to drive or simulate")
    for j in model.joints + list(getattr(model, "mimic_joints", [])):
        kind = "m" if j.type == "prismatic" else "rad"
        for what, v in (("lower", j.lower), ("upper", j.upper)):
            if math.isnan(v):
                out.append(f"joint {j.name!r}: {what} limit is NaN")
            elif math.isfinite(v) and abs(v) > MAX_LIMIT:
                out.append(f"joint {j.name!r}: {what} limit {v:g} {kind} is not a physical range "
                           f"(|limit| <= {MAX_LIMIT:g})")
        if j.type != "continuous" and not (j.lower < j.upper):
            if not (math.isnan(j.lower) or math.isnan(j.upper)):
                out.append(f"joint {j.name!r}: lower limit {j.lower:g} must be below upper "
                           f"limit {j.upper:g}"
                           + (" (a URDF's <limit lower=\"0\" upper=\"0\"> usually means the "
                              "range was not written: give joints: {"
                              f"{j.name}: {{limits: {{lower: ..., upper: ...}}}}}} in a robot "
                              "file beside the URDF, or make the joint continuous)"
                              if j.lower == j.upper == 0.0 else ""))
        for what, v in (("velocity", j.velocity_limit), ("effort", j.effort_limit),
                        ("acceleration", j.acceleration_limit)):
            if math.isnan(v) or v <= 0:
                out.append(f"joint {j.name!r}: {what} limit {v:g} must be positive")
            elif math.isfinite(v) and v > MAX_RATE:
                out.append(f"joint {j.name!r}: {what} limit {v:g} is not physical "
                           f"(<= {MAX_RATE:g})")
        hw = j.hardware
        for what in ("kp", "kd", "ki", "rotor_inertia", "coulomb_friction", "viscous_friction"):
            v = float(getattr(hw, what, 0.0))
            if not math.isfinite(v) or v < 0:
                out.append(f"joint {j.name!r}: hardware {what} {v:g} must be finite and >= 0")
    parts = getattr(model, "parts", None) or {n: [l] for n, l in model.links.items()}
    masses = []
    for body, links in parts.items():
        for link in links:
            m = float(link.mass)
            masses.append(m)
            if not math.isfinite(m) or m < 0:
                out.append(f"link {link.name!r}: mass {m:g} kg must be finite and >= 0")
                continue
            why = _inertia_problem(m, np.asarray(link.inertia, dtype=float))
            if why:
                out.append(f"link {link.name!r}: {why}")
    moving = [l for b, ls in parts.items() if b != model.base_link for l in ls]
    if model.joints and moving and not any(float(l.mass) > 0 for l in moving):
        out.append("every moving link has zero mass: nothing to simulate (give the links "
                   "their masses)")
    else:
        out += _joints_moving_nothing(model)
    return out


def _joints_moving_nothing(model) -> list[str]:
    """A movable joint all of whose carried links are massless (a URDF link without
    ``<inertial>`` is): its equation of motion has no inertia, so no simulator integrates it
    and the derived gains are for a joint of no inertia."""
    children: dict = {}
    for j in model.joints:
        children.setdefault(j.parent, []).append(j.child)
    parts = getattr(model, "parts", None) or {}

    def bodies(link):
        return parts.get(link, [model.links[link]] if link in model.links else [])

    # links in depth-first order from the tree's roots, each once (a parent before its
    # children); walked backwards, every link's children are judged before it (one pass, no
    # recursion however deep the tree)
    carried = {j.child for j in model.joints}
    order, seen = [], set()
    stack = [j.parent for j in model.joints if j.parent not in carried]
    while stack:
        link = stack.pop()
        if link in seen:
            continue
        seen.add(link)
        order.append(link)
        stack.extend(children.get(link, ()))
    massive: dict = {}
    for link in reversed(order):
        massive[link] = (any(float(b.mass) > 0 or np.any(b.inertia) for b in bodies(link))
                         or any(massive.get(c, False) for c in children.get(link, ())))

    out = []
    for j in model.joints:
        if not massive.get(j.child, False):
            names = [b.name for b in bodies(j.child)] or [j.child]
            out.append(f"joint {j.name!r} moves only massless links ({', '.join(names)}: a URDF "
                       f"link without <inertial> has no mass): nothing for it to accelerate; "
                       f"give the link its <inertial>, or hold the joint with fixed: "
                       f"[{j.name}] in a robot file beside the URDF")
    return out


def check_model(model, path) -> None:
    """Raise :class:`~secact.model.RobotModelError` naming ``path`` and the first problem (and
    how many more there are) if ``model`` is not physical."""
    from .errors import RobotModelError
    found = problems(model)
    if found:
        more = f" (and {len(found) - 1} more)" if len(found) > 1 else ""
        raise RobotModelError(f"{_located(model, path, found[0])}{found[0]}{more}")


def _located(model, path, problem: str) -> str:
    """``FILE:LINE: `` of the URDF element ``problem`` names (``path: `` and ``at
    URDF:LINE`` for a robot file over the URDF), else ``path: ``."""
    import re
    m = re.match(r"(link|joint) '([^']*)'", problem)
    where = (getattr(model, "source_lines", None) or {}).get(m.groups()) if m else None
    if where is None:
        return f"{path}: "
    file, line = where
    if Path(file).resolve() == Path(path).resolve():
        return f"{path}:{line}: "
    return f"{path}: {file}:{line}: "


def check_robot_file(path) -> str | None:
    """Load the robot file ``path`` and check it; the first problem as one line (naming the
    file), or ``None``. Never raises for a bad file."""
    from . import load_robot
    p = Path(path)
    try:
        size = p.stat().st_size
        if not p.is_file():
            return f"{p}: not a regular file"
        if size > MAX_FILE_BYTES:
            return f"{p}: robot file is {size} bytes; the limit is {MAX_FILE_BYTES}"
        with open(p, "rb") as fh:
            head = fh.read(4)
        if head.startswith((b"\xff\xfe", b"\xfe\xff")):
            return f"{p}: robot file is UTF-16 text; save it as UTF-8"
        model = load_robot(p)
        check_model(model, p)
    except RecursionError:
        return f"{p}: kinematic tree too deep to load (a chain of thousands of links?)"
    except MemoryError:
        return f"{p}: robot file too large to load"
    except UnicodeDecodeError as exc:
        return f"{p}: not UTF-8 text (byte offset {exc.start}); save it as UTF-8"
    except (ValueError, OSError) as exc:   # RobotModelError is a ValueError
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        return msg if str(p) in msg else f"{p}: {msg}"
    return None
