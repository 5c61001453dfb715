"""Bus cost per message (memq and udpm) and scheduler overhead per tick for an empty 5-node
graph, as a fraction of the 1 ms period.

    python bench/bench_bus.py [--messages N] [--ticks N]
"""
from __future__ import annotations

import argparse
import time
import types

import numpy as np

from secact import hookimpl, msgtools
from secact.bus import Bus, LOCAL_UDPM_URL
from secact.graph import build_graph
from secact.host import Host
from secact.msgs import joint_state_t, motion_sample_t
from secact.node import Node
from secact.records import NodeType, PortSpec
from secact.scheduler import Runner
from secact.yamlsrc import LineMap

PERIOD_S = 1e-3


def bench_bus(url: str, n: int) -> float:
    """Median-of-5 microseconds for publish + encode + receive + decode of a 16-joint state."""
    bus = Bus(url, prefix="bench/")
    got = []
    bus.subscribe("STATE", joint_state_t, got.append)
    names = [f"joint_{i}" for i in range(16)]
    msg = msgtools.joint_state(names, np.linspace(0, 1, 16), np.zeros(16), np.ones(16))
    runs = []
    for _ in range(5):
        got.clear()
        t0 = time.perf_counter()
        for _ in range(n):
            bus.publish("STATE", msg)
            while not got:
                bus.handle(0.001)
            got.clear()
        runs.append((time.perf_counter() - t0) / n)
    bus.close()
    return float(np.median(runs)) * 1e6, len(msg.encode())


class _Source(Node):
    """Emits a fixed 16-joint motion sample."""

    def start(self):
        self.msg = msgtools.motion_sample([f"j{i}" for i in range(16)], np.zeros(16))

    def tick(self, k, inputs):
        return {"motion": self.msg}


class _Pass(Node):
    """Forwards its input unchanged."""

    def tick(self, k, inputs):
        return {"motion": inputs["motion"]}


class _Sink(Node):
    """Drops its input."""

    def tick(self, k, inputs):
        return None


@hookimpl
def secact_node_types():
    """The trivial nodes of the benchmark graph."""
    port = {"motion": PortSpec(motion_sample_t)}
    schema = {"type": "object"}
    return [NodeType("bench_source", _Source, "source", schema, outputs=port),
            NodeType("bench_pass", _Pass, "filter", schema, inputs=port, outputs=port),
            NodeType("bench_sink", _Sink, "sink", schema, inputs=port)]


def bench_scheduler(ticks: int, url: str) -> float:
    """Microseconds per lockstep tick of source -> 3 x pass -> sink, nodes doing no work."""
    mod = types.ModuleType("bench_nodes")
    mod.secact_node_types = secact_node_types
    registry = Host(extra_plugins=[("bench_nodes", mod)]).registry
    nodes = {"n0": {"type": "bench_source", "outputs": {"motion": "C0"}}}
    for i in range(1, 4):
        nodes[f"n{i}"] = {"type": "bench_pass", "inputs": {"motion": f"C{i - 1}"},
                          "outputs": {"motion": f"C{i}"}}
    nodes["n4"] = {"type": "bench_sink", "inputs": {"motion": "C3"}}
    data = {"duration": ticks / 1000.0, "bus": url, "channel_prefix": "benchsched/",
            "nodes": nodes}
    graph = build_graph(data, LineMap("<bench>"), registry, "bench.yaml")
    runs = []
    for _ in range(3):
        result = Runner(graph, registry, record="").run()
        runs.append(result.wall_s / ticks)
    return float(np.median(runs)) * 1e6


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--messages", type=int, default=5000)
    ap.add_argument("--ticks", type=int, default=3000)
    args = ap.parse_args()
    print(f"{'measure':<48} {'us':>9} {'of 1 ms':>9}")
    for label, url in (("memq", "memq://"), ("udpm ttl=0", LOCAL_UDPM_URL)):
        us, size = bench_bus(url, args.messages)
        print(f"{'bus round trip, ' + label + f' ({size} B joint_state_t)':<48} {us:9.1f} "
              f"{us / (PERIOD_S * 1e6):9.1%}")
    for label, url in (("memq", "memq://"), ("udpm ttl=0", LOCAL_UDPM_URL)):
        us = bench_scheduler(args.ticks, url)
        print(f"{'scheduler tick, empty 5-node graph, ' + label:<48} {us:9.1f} "
              f"{us / (PERIOD_S * 1e6):9.1%}")
    return 0


if __name__ == "__main__":
    from secact.blas import limit_blas_threads
    limit_blas_threads()  # as every secact command does
    raise SystemExit(main())
