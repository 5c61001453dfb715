"""Lockstep speed of the tennis graphs with recording on, and where a tick's time goes.

For each backend: the graph is loaded and checked exactly as ``secact run`` does (validation,
then the stability check; a refused graph is not timed), run ``--repeat`` times in lockstep with
recording on (the median realtime factor of the whole run is reported, and the loop's own time
per tick with each node's share), then run once more under ``cProfile`` to
share the loop's time out by part (the engine's own C calls, the simulator wrappers, the
technique, driver, emulator, sources, sinks, bus and codec, scheduler, numpy). Targets: >= 6x
real time with exudyn and >= 10x with MuJoCo; exits 1 on a miss.

    python bench/bench_lockstep.py [--graph configs/tennis_ff.yaml] [--backends exudyn mujoco]
"""
from __future__ import annotations

import argparse
import cProfile
import pstats
import statistics
import sys
import tempfile
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGETS = {"exudyn": 6.0, "mujoco": 10.0}

#: (part, test on the profiled function's file and name), first match wins.
PARTS = [
    ("engine (exudyn C calls)", lambda f, n: "exudyn" in n or "exudyn" in f and ".py" not in f),
    ("engine (MuJoCo C calls)", lambda f, n: "mujoco" in n and "built-in" in f),
    ("simulator wrappers", lambda f, n: any(s in f for s in ("sim_exudyn", "sim_mujoco",
                                                             "simulator_base", "simulator.py"))),
    ("technique", lambda f, n: any(s in f for s in ("plugins/ff", "plugins/sil", "plugins/eigen",
                                                    "technique_common"))),
    ("driver", lambda f, n: "hw_robot/driver" in f or "hw_robot/limiter" in f
     or "hw_robot/protocol" in f),
    ("emulator", lambda f, n: "hw_robot/emulator" in f or "hw_robot/pushes" in f),
    ("sources", lambda f, n: "plugins/sources" in f),
    ("sinks and estimators", lambda f, n: "plugins/basic" in f or "plugins/estimators" in f),
    ("bus, codec, messages", lambda f, n: any(s in f for s in ("framework/bus", "framework/msgs",
                                                               "msgtools", "<codec"))
     or "lcm" in n.lower() or "struct" in n),
    ("scheduler", lambda f, n: "framework/scheduler" in f or "framework/timing" in f),
    ("numpy", lambda f, n: "numpy" in f or "numpy" in n),
]


def _part(file: str, name: str) -> str:
    for part, test in PARTS:
        if test(file, name):
            return part
    return "other Python"


def _load(graph_path: Path, backend: str):
    from secact import precheck
    from secact.graph import load_graph
    from secact.host import Host
    registry = Host().registry
    graph = load_graph(graph_path, registry, sets=[f"defaults.simulator={backend}"])
    check = precheck.stability_check(graph, registry)
    if not check.ok:
        raise SystemExit(f"{graph_path} with {backend}: refused by the stability check "
                         f"({check.report.verdict()}); a refused graph is not timed")
    return graph, registry


def measure(graph_path: Path, backend: str, repeat: int) -> tuple[float, dict[str, float], int]:
    """Median realtime factor over ``repeat`` runs, profile shares of one more, ticks."""
    from secact.scheduler import Runner
    graph, registry = _load(graph_path, backend)
    factors, timings = [], []
    with tempfile.TemporaryDirectory() as d:
        for i in range(repeat):
            res = Runner(graph, registry, record=f"{d}/run{i}.lcmlog").run()
            factors.append(res.realtime_factor)
            timings.append((res.realtime_factor, res.node_timing, res.loop_s / res.ticks))
        prof = cProfile.Profile()
        runner = Runner(graph, registry, record=f"{d}/prof.lcmlog")
        prof.enable()
        runner.run()
        prof.disable()
    stats = pstats.Stats(prof)
    shares: dict[str, float] = defaultdict(float)
    total = 0.0
    for (file, _line, name), (_cc, _nc, tottime, _ct, _callers) in stats.stats.items():
        shares[_part(file, name)] += tottime
        total += tottime
    median = statistics.median(factors)
    # the median run's own timing: per node, and the loop's time per tick
    _, nodes, loop_tick = min(timings, key=lambda t: abs(t[0] - median))
    return median, {k: v / total for k, v in shares.items()}, res.ticks, nodes, loop_tick


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--graph", default=str(ROOT / "configs" / "tennis_ff.yaml"))
    ap.add_argument("--backends", nargs="+", default=["exudyn", "mujoco"])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    missed = []
    for backend in args.backends:
        factor, shares, ticks, nodes, loop_tick = measure(Path(args.graph), backend,
                                                          args.repeat)
        target = TARGETS.get(backend, 1.0)
        print(f"{Path(args.graph).name} on {backend}, recording on: {factor:.2f}x real time "
              f"({1e6 / (factor * 1000):.0f} us per tick, {ticks} ticks, median of "
              f"{args.repeat}); target >= {target:g}x")
        in_nodes = sum(t["mean"] for t in nodes.values())
        print(f"  the loop alone: {loop_tick * 1e6:.0f} us per tick ({1e-3 / loop_tick:.2f}x; the "
              f"ratio above also counts building, starting and stopping the nodes)")
        print("  tick time per node (us, mean, the median run's own timing, no profiler): "
              + ", ".join(f"{n} {t['mean']:.1f}" for n, t in nodes.items())
              + f"; between the nodes (bus, recorder, scheduler) "
              f"{loop_tick * 1e6 - in_nodes:.1f}")
        print("  profile (cProfile, share of the run's own time):")
        for part, share in sorted(shares.items(), key=lambda kv: -kv[1]):
            print(f"    {part:28s} {100 * share:5.1f} %")
        if factor < target:
            missed.append(f"{backend} {factor:.2f}x < {target:g}x")
    print("MISSED: " + "; ".join(missed) if missed else "all targets met")
    return 1 if missed else 0


if __name__ == "__main__":
    from secact.blas import limit_blas_threads
    limit_blas_threads()  # as every secact command does
    sys.exit(main())
