"""Benchmark of the exudyn backend: us per 1 ms step (gains and targets changed every step) and
us per inverse-dynamics call, for SIMON and generated 32- and 64-DOF trees. Not a test.

    python bench/bench_sim.py [--steps N]
"""
from __future__ import annotations

import argparse
import os
import time

import numpy as np

from secact.model import Joint, JointHardware, Link, RawJoint, build_model, load_robot
from secact.plugins.sim_exudyn import create_simulator

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def tree_model(dof: int):
    """A torso with 4 branches ("limbs") of dof/4 joints each, alternating axes, SIMON-like gains."""
    links, raws = [Link("base")], []
    per = dof // 4
    axes = ([0, 1, 0], [1, 0, 0], [0, 0, 1])
    hw = JointHardware(kp=3000.0, kd=60.0, rotor_inertia=0.1, coulomb_friction=0.5, viscous_friction=0.5)
    for b in range(4):
        parent = "base"
        for i in range(per):
            name = f"b{b}_l{i}"
            m = max(0.2, 2.0 - 0.1 * i)
            links.append(Link(name, m, [0, 0, -0.05], np.diag([0.01, 0.01, 0.002]) * m))
            xyz = [0.0, 0.2 * (b - 1.5), 1.0] if i == 0 else [0.0, 0.0, -0.1]
            j = Joint(name, "revolute", parent, name, origin_xyz=xyz, axis=axes[i % 3], lower=-3, upper=3,
                      hardware=hw)
            raws.append(RawJoint(j, name, parent, name, np.eye(3), j.origin_xyz))
            parent = name
    return build_model(f"tree{dof}", links, raws)


def bench(model, steps: int, create=None):
    """(median us per step, p95 us per step, median us per inverse dynamics) of a backend's
    ``create(model)`` (default: exudyn), gains and targets changed every step."""
    sim = (create or create_simulator)(model)
    rng = np.random.default_rng(0)
    n = model.dof
    targets = rng.uniform(-0.3, 0.3, (steps, n))
    kp, kd = model.hw_kp, model.hw_kd
    for k in range(50):  # warm-up
        sim.set_targets(targets[k])
        sim.step(1e-3)
    times = np.empty(steps)
    for k in range(steps):
        t0 = time.perf_counter()
        sim.set_gains(kp * (1.0 + 1e-3 * (k % 2)), kd)
        sim.set_targets(targets[k])
        sim.step(1e-3)
        times[k] = time.perf_counter() - t0
    q, qd, qdd = sim.q, sim.qd, sim.qdd
    id_t = np.empty(max(steps // 2, 1))
    for k in range(len(id_t)):
        t0 = time.perf_counter()
        sim.inverse_dynamics(q, qd, qdd)
        id_t[k] = time.perf_counter() - t0
    return np.median(times) * 1e6, np.percentile(times, 95) * 1e6, np.median(id_t) * 1e6


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=3000)
    a = ap.parse_args()
    rows = [("SIMON (16 DOF)", load_robot(os.path.join(ROOT, "configs", "robots", "simon.yaml"))),
            ("tree 32 DOF", tree_model(32)), ("tree 64 DOF", tree_model(64))]
    print(f"exudyn backend, 1 ms steps, gains+targets set every step, {a.steps} steps per model")
    print(f"{'model':<16} {'step median us':>15} {'step p95 us':>12} {'x real time':>12} {'ID median us':>13}")
    for name, m in rows:
        med, p95, idt = bench(m, a.steps)
        print(f"{name:<16} {med:>15.1f} {p95:>12.1f} {1000.0 / med:>12.1f} {idt:>13.1f}")
    print("target: SIMON step <= 100 us (10x real time)")


if __name__ == "__main__":
    from secact.blas import limit_blas_threads
    limit_blas_threads()  # as every secact command does
    main()
