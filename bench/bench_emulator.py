"""Emulator hot path: microseconds per ``robot_emulator`` tick on SIMON (16 joints), with each
simulator backend, following a moving command every tick (the common case), without the bus.

The emulator is built as the runner builds it (graph defaults, ``NodeContext`` with the backend's
simulator factory); the commands are built outside the timed region, as the bus decodes a fresh
object per tick, numbered like the driver's stream (one session, growing ``seq``, the tick of the
command's sample) and carrying the gravity feedforward. The tick includes the backend's own
simulator step; that step alone is timed too (``sim step``) so the emulator's share shows.

Prints the median and the 99th percentile per backend (of the best of ``--rounds`` rounds: the
machine's load varies) beside its target; exits 1 when a median misses its target (a backend
that is not installed is skipped).

    python bench/bench_emulator.py [--ticks N] [--backend mujoco]
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent

#: Median us per tick, simulator step included (issue 18: the emulator's share of a ~100 us
#: tennis_ff tick with MuJoCo; exudyn's own step is ~2-3x MuJoCo's through its wrapper).
TARGET_US = {"mujoco": 45.0, "exudyn": 85.0}


def make_emulator(robot_file: Path, backend: str, params=None, model=None):
    """An emulator outside a graph, as the runner builds it, and the robot model (``model``:
    this one instead of the file's); ``None`` if the backend is not installed."""
    from secact.graph import fill_defaults
    from secact.model import load_robot
    from secact.node import NodeContext
    from secact.plugins.hw_robot.emulator import RobotEmulator
    if backend == "mujoco":
        from secact.plugins import sim_mujoco as plugin
    else:
        from secact.plugins import sim_exudyn as plugin
    (be,) = plugin.secact_simulator_backends()
    if not be.available():
        return None, None
    model = load_robot(robot_file) if model is None else model
    ctx = NodeContext("emulator", "bench", 1000.0, REPO, robot_loader=lambda: model,
                      simulator_factory=lambda m, o=None: be.create(m, o),
                      defaults={"robot": str(robot_file), "simulator": backend})
    emu = RobotEmulator(ctx, fill_defaults(RobotEmulator.SCHEMA, dict(params or {})))
    emu.start()
    return emu, model


def commands(model, ticks: int, tau_g):
    """The driver's stream: joint 0 swinging 0.2 rad at 1 Hz, feedforward ``tau_g``."""
    from secact.msgtools import joint_command
    names, n = list(model.joint_names), model.dof
    out = []
    for k in range(ticks):
        q = np.zeros(n)
        q[0] = 0.2 * math.sin(2 * math.pi * k / 1000)
        qd = np.zeros(n)
        qd[0] = 0.2 * 2 * math.pi * math.cos(2 * math.pi * k / 1000)
        c = joint_command(names, q, qd, tau_g)
        c.tick, c.session, c.seq = k, 7, k + 1
        out.append(c)
    return out


def run(backend: str, robot_file: Path, ticks: int, rounds: int = 3):
    """(median us per tick, p99, median us per bare simulator step) of the round with the
    lowest median (a fresh emulator each round: the machine's load varies), or ``None``."""
    best = None
    for _ in range(rounds):
        emu, model = make_emulator(robot_file, backend)
        if emu is None:
            return None
        cmds = commands(model, ticks, emu.sim.gravity_torques(np.zeros(model.dof)))
        times = np.empty(ticks)
        for k in range(ticks):
            inputs = {"command": cmds[k - 1] if k else None}   # delay: 1, as the graphs bind it
            t0 = time.perf_counter()
            emu.tick(k, inputs)
            times[k] = time.perf_counter() - t0
        assert emu.ctx.counters["commands"] == ticks - 1, dict(emu.ctx.counters)
        # the backend's step alone, in the state the run left it
        sim, dt = emu.sim, emu.ctx.dt
        steps = np.empty(max(ticks // 2, 1))
        for i in range(len(steps)):
            t0 = time.perf_counter()
            sim.step(dt)
            steps[i] = time.perf_counter() - t0
        us = times[ticks // 10:] * 1e6   # after warm-up
        res = (float(np.median(us)), float(np.percentile(us, 99)),
               float(np.median(steps[len(steps) // 10:])) * 1e6)
        if best is None or res[0] < best[0]:
            best = res
    return best


def main(argv=None) -> int:
    """Time ``ticks`` emulator ticks per backend; print us per tick against the targets."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--ticks", type=int, default=5000)
    ap.add_argument("--rounds", type=int, default=3, help="the best round's figures count")
    ap.add_argument("--backend", choices=sorted(TARGET_US), action="append",
                    help="repeatable; default: both")
    ap.add_argument("--robot", default=str(REPO / "configs" / "robots" / "simon.yaml"))
    args = ap.parse_args(argv)
    ok = True
    for backend in args.backend or ["exudyn", "mujoco"]:
        res = run(backend, Path(args.robot), args.ticks, args.rounds)
        if res is None:
            print(f"robot_emulator tick, {backend}: backend not installed, skipped")
            continue
        med, p99, step = res
        target = TARGET_US[backend]
        hit = med <= target
        ok &= hit
        print(f"robot_emulator tick, {backend}: median {med:.1f} us, p99 {p99:.1f} us "
              f"(sim step alone {step:.1f} us, emulator's own {med - step:.1f} us) "
              f"(target median <= {target:.0f} us) {'ok' if hit else 'MISS'}")
    return 0 if ok else 1


if __name__ == "__main__":
    from secact.blas import limit_blas_threads
    limit_blas_threads()  # as every secact command does
    sys.exit(main())
