"""Driver hot path: microseconds per ``robot_driver`` tick on SIMON (16 joints), tracking a moving
command with fresh robot state every tick (the common case).

Three shapes of input, each timed without the rest of the graph:

- ``synthetic``: messages built with ``secact.msgtools`` (list fields), one joint moving;
- ``in-graph``: messages as a graph delivers them in-process: every joint moving, the commands
  built as the technique builds them and published through a real bus (memq), so the session
  and sequence stamps are the bus's and the driver gets the very objects; the robot states
  built as the emulator builds them (quantised, noisy), following the driver's output;
- ``decoded``: the same messages encoded and decoded, as from another process (tuple fields).

Prints the median and the 99th percentile of each against the target; ``--graph`` also runs
``configs/tennis_ff.yaml`` in lockstep with MuJoCo and prints the driver's tick p50 there (the
scheduler's own figure) against its target. Exits 1 when a median misses its target.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
#: Median per tick without the graph (each shape), us. Main before the list-based hot path:
#: ~32 us.
TARGET_US = 12.0
#: Driver tick p50 inside tennis_ff with MuJoCo (the other nodes run between its ticks, so
#: caches are colder than in a tight loop), us. Before: ~45-68 us.
GRAPH_TARGET_US = 20.0


def make_driver(robot_file: Path):
    """A driver outside a graph, as the runner builds it, and the robot model."""
    from secact.graph import fill_defaults
    from secact.model import load_robot
    from secact.node import NodeContext
    from secact.plugins.hw_robot.driver import RobotDriver
    model = load_robot(robot_file)
    ctx = NodeContext("driver", "bench", 1000.0, REPO, robot_loader=lambda: model)
    drv = RobotDriver(ctx, fill_defaults(RobotDriver.SCHEMA, {}))
    drv.start()
    return drv, model


def synthetic_inputs(model, ticks: int):
    """One joint swinging; messages from msgtools, built outside the timed region."""
    from secact.msgtools import joint_command, joint_state
    names, n = list(model.joint_names), model.dof
    out = []
    for k in range(ticks):
        st = joint_state(names, np.zeros(n))
        st.tick = k
        q = np.zeros(n)
        q[0] = 0.2 * math.sin(2 * math.pi * k / 1000)
        qd = np.zeros(n)
        qd[0] = 0.2 * 2 * math.pi * math.cos(2 * math.pi * k / 1000)
        c = joint_command(names, q, qd)
        c.tick, c.session, c.seq = k, 7, k + 1
        out.append({"command": c, "robot_state": st, "motion": None, "estop": None})
    return out


def _time(drv, inputs, respond=None) -> np.ndarray:
    times = np.empty(len(inputs))
    perf = time.perf_counter
    for k, inp in enumerate(inputs):
        t0 = perf()
        out = drv.tick(k, inp)
        times[k] = perf() - t0
        if respond is not None:
            respond(k, out)
    return times


def in_graph_inputs(model, ticks: int, seed: int = 1):
    """Every joint moving (inside its range and velocity limit), commands published through
    a memq bus (stamped by its sealer, delivered as objects) and robot states built as the
    emulator builds them. The states depend on the driver's output, so they are made by
    :func:`run_in_graph_shape` as it goes; this returns the commands and a state factory."""
    from secact.bus import Bus
    from secact.msgs import joint_command_t
    from secact.msgtools import joint_command, joint_state
    names, n = list(model.joint_names), model.dof
    rng = np.random.default_rng(seed)
    mid = 0.5 * (model.lower + model.upper)
    amp = np.minimum(0.25 * (model.upper - model.lower),
                     0.5 * model.velocity_limit / (2 * math.pi * 0.7))
    phase = rng.uniform(0, 2 * math.pi, n)
    bus = Bus("memq://", prefix=f"bench_driver_{os.getpid()}/")
    got: list = []
    bus.subscribe("TECH_COMMAND", joint_command_t, got.append)
    cmds = []
    for k in range(ticks):
        w = 2 * math.pi * 0.7
        q = mid + amp * np.sin(w * k / 1000 + phase)
        qd = amp * w * np.cos(w * k / 1000 + phase)
        tau = 0.5 * np.sin(w * k / 1000 + phase)
        c = joint_command(names, q, qd, tau)
        c.utime, c.tick = k * 1000, k
        bus.publish("TECH_COMMAND", c)
        bus.handle(0.0)
        cmds.append(got.pop())
    bus.close()

    def state(k, q_cmd, noise):
        q = np.round((np.asarray(q_cmd) + noise[0]) / 1e-5) * 1e-5   # encoder counts
        m = joint_state(names, q, noise[1], noise[2])
        m.utime, m.tick = k * 1000, k
        return m

    noise = rng.normal(0, [[1e-4], [1e-2], [0.5]], (ticks, 3, n))
    return cmds, state, noise, mid


def run_in_graph_shape(drv, model, ticks: int, decoded: bool):
    """Time the driver on in-graph shaped inputs (decoded: through encode/decode)."""
    from secact.msgs import joint_command_t, joint_state_t
    cmds, state, noise, mid = in_graph_inputs(model, ticks)
    if decoded:
        cmds = [joint_command_t.decode(c.encode()) for c in cmds]
    times = np.empty(ticks)
    perf = time.perf_counter
    q_robot = mid
    for k in range(ticks):
        st = state(k, q_robot, noise[k])
        if decoded:
            st = joint_state_t.decode(st.encode())
        inp = {"command": cmds[k], "robot_state": st, "motion": None, "estop": None}
        t0 = perf()
        out = drv.tick(k, inp)
        times[k] = perf() - t0
        cmd = out["robot_command"]
        if cmd.n:
            q_robot = cmd.q   # the robot follows one tick late
    return times


def graph_p50(timeout_s: float = 300.0) -> float | None:
    """The driver's tick p50 in tennis_ff with MuJoCo, from the run's summary; ``None`` (with
    the reason printed) when the run cannot be made here."""
    try:
        import mujoco  # noqa: F401
    except ImportError:
        print("graph: skipped (mujoco is not installed)")
        return None
    with tempfile.TemporaryDirectory() as tmp:
        summary = Path(tmp) / "s.json"
        cmd = [sys.executable, "-m", "secact", "run", str(REPO / "configs" / "tennis_ff.yaml"),
               "--set", "defaults.simulator=mujoco", "--summary-json", str(summary)]
        env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
        proc = subprocess.run(cmd, cwd=tmp, env=env, capture_output=True, text=True,
                              timeout=timeout_s)
        if proc.returncode != 0 or not summary.exists():
            print(f"graph: run failed (exit {proc.returncode}): "
                  f"{proc.stderr.strip().splitlines()[-1:]}")
            return None
        timing = json.loads(summary.read_text())["node_timing"]["driver"]
        return float(timing["p50"])


def main(argv=None) -> int:
    """Time ``ticks`` driver ticks per input shape; print µs per tick against the targets."""
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ticks", type=int, default=5000)
    ap.add_argument("--robot", default=str(REPO / "configs" / "robots" / "simon.yaml"))
    ap.add_argument("--graph", action="store_true",
                    help="also run configs/tennis_ff.yaml with MuJoCo for the in-graph p50")
    args = ap.parse_args(argv)
    robot = Path(args.robot)
    ok = True
    results = []
    drv, model = make_driver(robot)
    results.append(("synthetic", _time(drv, synthetic_inputs(model, args.ticks))))
    for shape, decoded in (("in-graph", False), ("decoded", True)):
        drv, model = make_driver(robot)
        results.append((shape, run_in_graph_shape(drv, model, args.ticks, decoded)))
    try:
        from secact.plugins.hw_robot import limiter_c
        loop = ("compiled limiter loop (cffi)" if limiter_c.kernel() is not None else
                "Python limiter loop (no cffi/compiler, or SECACT_NO_COMPILE)")
    except ImportError:   # the driver of a version without the compiled helper
        loop = "limiter of this version"
    print(f"robot_driver: {loop}")
    for shape, times in results:
        us = times[len(times) // 10:] * 1e6   # after warm-up
        med, p99 = float(np.median(us)), float(np.percentile(us, 99))
        hit = med <= TARGET_US
        ok &= hit
        print(f"robot_driver tick ({model.dof} joints, {shape:9s}): median {med:5.1f} us, "
              f"p99 {p99:6.1f} us (target median <= {TARGET_US:.0f} us) "
              f"{'ok' if hit else 'MISS'}")
    if args.graph:
        p50 = graph_p50()
        if p50 is not None:
            hit = p50 <= GRAPH_TARGET_US
            ok &= hit
            print(f"robot_driver tick in tennis_ff (MuJoCo, lockstep): p50 {p50:.1f} us "
                  f"(target <= {GRAPH_TARGET_US:.0f} us) {'ok' if hit else 'MISS'}")
    return 0 if ok else 1


if __name__ == "__main__":
    from secact.blas import limit_blas_threads
    limit_blas_threads()  # as every secact command does
    sys.exit(main())
