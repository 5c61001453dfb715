"""Time of the pre-deployment stability check on SIMON (16 DOF) over 50 poses (issue 7: < 2 s).

Run from the repository root (one BLAS thread: with two, small-matrix LAPACK calls on 2 cores
were ~3x slower)::

    OPENBLAS_NUM_THREADS=1 python bench/bench_stability.py [--repeat 5] [--tune]

Loops checked, all linearized at 50 poses along a fast right-arm swing (exudyn backend for
M(q) and gravity):
  - the hardware's tracking loop over the bus (hardware gains, rotor inertia, 1 tick);
  - an F&F-style simulated robot at 2 % of the hardware gains (Kd by the square-root rule),
    PD inside the integrator;
  - the same at 0.5 %, which must FAIL (the torso pitch cannot hold the upper body).
Prints the table of the first repeat, then the time of linearization and analysis.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def swing(model, n=50):
    """Poses along a minimum-jerk right-arm swing out and back (shoulder, elbow)."""
    s = np.linspace(0.0, 1.0, n)
    up = np.where(s < 0.5, s * 2, 2 - s * 2)
    mj = 10 * up ** 3 - 15 * up ** 4 + 6 * up ** 5
    q = np.zeros((n, model.dof))
    for name, amp in (("right_shoulder_x", 1.3), ("right_elbow_x", 1.0), ("right_shoulder_y", 0.25)):
        q[:, model.joint_index(name)] = amp * mj
    return q


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--tune", action="store_true", help="also time tune_loops on the 2 % loop")
    args = ap.parse_args(argv)

    from secact.model import load_robot
    from secact.plugins.sim_exudyn import create_simulator
    from secact.simulator import SimOverrides
    from secact.stability import Linearizer, Thresholds, check_loops, hardware_loop, simulation_loop, tune_loops

    model = load_robot(ROOT / "configs" / "robots" / "simon.yaml")
    poses = swing(model)
    bare = SimOverrides(rotor_inertia=False, friction=False)

    def loops():
        out = [hardware_loop("driver.hardware", "driver", model, poses=poses, delay_ticks=1)]
        for f in (0.02, 0.005):
            out.append(simulation_loop(f"ff.sim@{f:g}", "ff", model, model.hw_kp * f, model.hw_kd * np.sqrt(f),
                                       overrides=bare, gravity_compensation="feedforward", poses=poses,
                                       sampling="continuous"))
        return out

    th = Thresholds(n_poses=50)
    totals, lin_t = [], []
    for r in range(args.repeat):
        t0 = time.perf_counter()
        lz = Linearizer(create_simulator, th.n_poses)
        ls = loops()
        for spec in ls:
            lz(spec)
        t1 = time.perf_counter()
        rep = check_loops(ls, th, linearizer=lz)
        t2 = time.perf_counter()
        lin_t.append(t1 - t0)
        totals.append(t2 - t0)
        if r == 0:
            print(rep.format_table())
            print()
    per_loop = statistics.median(totals) / 3
    print(f"SIMON {model.dof} DOF, {th.n_poses} poses, 3 loops; median of {args.repeat}: "
          f"linearization {statistics.median(lin_t):.3f} s (2 distinct plants), "
          f"total {statistics.median(totals):.3f} s, i.e. {per_loop:.3f} s per loop "
          f"(target: < 2 s for the full check of one graph)")
    if args.tune:
        t0 = time.perf_counter()
        res = tune_loops(loops()[1:2], th, create_simulator)
        print(res.as_yaml())
        print(f"tune_loops: {time.perf_counter() - t0:.2f} s, {res.evaluations} checks, ok={res.ok}")
    return 0


if __name__ == "__main__":
    from secact.blas import limit_blas_threads
    limit_blas_threads()  # as every secact command does
    sys.exit(main())
