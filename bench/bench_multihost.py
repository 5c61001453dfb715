"""Two hosts over LCM multicast with ttl=1: the round trip of one message between them and the
lockstep speed of tennis_ff split across them (robot side | technique side).

The hosts are two network namespaces joined by a veth pair (tests/netns_hosts.py), so this needs
root; it exits 2 with the reason otherwise. Targets: a round trip (publish, decode, republish,
decode of a 16-joint command) well under the 1 ms tick, median < 0.5 ms and p99 < 1 ms; the
split graph in lockstep at least as fast as real time, both with a round trip between the hosts
in every tick (the npz log, which reads the robot's state, on the technique side) and with
one-way traffic (the log on the robot side). The one-process run is printed beside them.
Exits 1 on a miss.

    sudo python bench/bench_multihost.py [--messages N] [--duration S] [--repeat N]
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(REPO / "tests"))
from netns_hosts import SIDES, TwoHosts, unavailable_reason  # noqa: E402

GRAPH = str(REPO / "configs" / "tennis_ff.yaml")
#: Two ways to split tennis_ff. With the npz log (which reads the robot's state) on the
#: technique side every tick waits for a round trip between the hosts, as a feedback loop closed
#: across them would; with it on the robot side the traffic is one way and the sides pipeline.
SPLITS = {"log on the technique side": {"robot": ["driver", "emulator"],
                                        "technique": ["source", "technique", "log"]},
          "log on the robot side": {"robot": ["driver", "emulator", "log"],
                                    "technique": ["source", "technique"]}}
TARGET_MEDIAN_MS = 0.5
TARGET_P99_MS = 1.0
TARGET_SPLIT_FACTOR = 1.0
WARMUP = 200


# ---------------------------------------------------------------------- the two ends of a ping
def _command():
    from secact import msgtools
    names = [f"joint_{i}" for i in range(16)]
    return msgtools.joint_command(names, np.linspace(-1, 1, 16), np.zeros(16), np.ones(16))


def echo(url: str, prefix: str) -> None:
    """Decode every PING and publish it back as PONG (runs on the "technique" host)."""
    from secact.bus import Bus
    from secact.msgs import joint_command_t
    bus = Bus(url, prefix)
    bus.subscribe("PING", joint_command_t, lambda msg: bus.publish("PONG", msg))
    print("ready", flush=True)
    deadline = time.time() + 120
    while time.time() < deadline:
        bus.handle(0.1)


def ping(url: str, prefix: str, n: int) -> None:
    """Time ``n`` PING -> PONG round trips; print the round trips in ms as JSON."""
    from secact.bus import Bus
    from secact.msgs import joint_command_t
    bus = Bus(url, prefix)
    got = []
    bus.subscribe("PONG", joint_command_t, got.append)
    msg = _command()
    deadline = time.time() + 20
    while not got:  # until the echo is listening
        msg.tick = -1
        bus.publish("PING", msg)
        bus.handle(0.05)
        if time.time() > deadline:
            raise SystemExit("no echo from the other host")
    rtt = []
    for k in range(n + WARMUP):
        got.clear()
        msg.tick = k
        t0 = time.perf_counter()
        bus.publish("PING", msg)
        while not (got and got[-1].tick == k):
            bus.handle(0.05)
            if time.perf_counter() - t0 > 1.0:
                break  # lost: counted as a 1 s round trip
        rtt.append((time.perf_counter() - t0) * 1e3)
    print(json.dumps(rtt[WARMUP:]))


def round_trips(hosts: TwoHosts, url: str, n: int, echo_side: str) -> np.ndarray:
    """Round trips (ms) from the robot host to an echo on ``echo_side``."""
    prefix = f"bench_multihost_{os.getpid()}/"
    me = [sys.executable, str(Path(__file__).resolve())]
    # stderr to a pipe: it holds only the expected ttl > 0 warning unless the echo fails.
    echo_proc = hosts.popen(echo_side, [*me, "--echo", url, prefix], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        if echo_proc.stdout.readline().strip() != "ready":
            raise SystemExit(f"echo failed: {echo_proc.stderr.read().strip()}")
        out = subprocess.run(hosts.argv("robot", [*me, "--ping", url, prefix, str(n)]),
                             capture_output=True, text=True, timeout=300)
        if out.returncode != 0:
            raise SystemExit(f"ping failed: {out.stderr.strip()}")
        return np.array(json.loads(out.stdout.strip().splitlines()[-1]))
    finally:
        echo_proc.kill()
        echo_proc.wait()


# ---------------------------------------------------------------------- the split graph
def _run_args(duration: float, tmp: Path, name: str) -> list[str]:
    return ["--set", f"duration={duration}", "--mode", "lockstep", "--no-progress",
            "--record", str(tmp / f"{name}.lcmlog"), "--set",
            f"nodes.log.params.path={tmp}/{name}.npz", "--summary-json", str(tmp / f"{name}.json")]


def split_run(hosts: TwoHosts, url: str, duration: float, tmp: Path,
              nodes: dict[str, list[str]]) -> tuple[float, dict[str, dict]]:
    """Run tennis_ff split across the two hosts: the split's wall time and each side's summary.

    The split's wall time runs from the start of the side that started its run last (the other
    one waited for it; its node building counts, as it does in the one-process wall) to the
    exit of the side that finished last."""
    procs, ends, errs = {}, {}, {}
    for side in SIDES:
        errs[side] = open(tmp / f"{side}.err", "w+")
        procs[side] = hosts.popen(side, [sys.executable, "-m", "secact", "run", GRAPH, "--only",
                                         *nodes[side], "--bus", url,
                                         *_run_args(duration, tmp, side)],
                                  stdout=subprocess.DEVNULL, stderr=errs[side])
    deadline = time.perf_counter() + 600
    while len(ends) < len(procs) and time.perf_counter() < deadline:
        for side, proc in procs.items():
            if side not in ends and proc.poll() is not None:
                ends[side] = time.perf_counter()
        time.sleep(0.002)
    for side, proc in procs.items():
        errs[side].seek(0)
        err = errs[side].read()
        errs[side].close()
        if proc.returncode != 0:
            drops = {s: hosts.udp_counters(s).get("RcvbufErrors") for s in SIDES}
            raise SystemExit(f"{side} side exited {proc.returncode} (UDP receive-buffer drops "
                             f"per side: {drops}): {err.strip()}")
    summaries = {side: json.loads((tmp / f"{side}.json").read_text()) for side in SIDES}
    start = max(ends[side] - summaries[side]["wall_s"] for side in SIDES)
    return max(ends.values()) - start, summaries


def one_process_run(duration: float, tmp: Path) -> dict:
    """The same graph in one process (memq), for comparison."""
    proc = subprocess.run([sys.executable, "-m", "secact", "run", GRAPH,
                           *_run_args(duration, tmp, "one")], capture_output=True, text=True,
                          timeout=600)
    if proc.returncode != 0:
        raise SystemExit(f"one-process run exited {proc.returncode}: {proc.stderr.strip()}")
    return json.loads((tmp / "one.json").read_text())


def _stats(name: str, rtt: np.ndarray) -> str:
    lost = int((rtt >= 1000.0).sum())
    return (f"  {name:<32} median {np.median(rtt):6.3f} ms   p99 {np.percentile(rtt, 99):6.3f} ms"
            f"   max {rtt.max():7.3f} ms   ({len(rtt)} messages, {lost} lost)")


def main(argv=None) -> int:
    """Measure and print; 0 when every target is met, 1 on a miss, 2 when it cannot run."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--messages", type=int, default=5000, help="round trips to time")
    ap.add_argument("--duration", type=float, default=2.0, help="seconds of tennis_ff to run")
    ap.add_argument("--repeat", type=int, default=3, help="runs of each graph; the fastest counts")
    ap.add_argument("--echo", nargs=2, metavar=("URL", "PREFIX"), help=argparse.SUPPRESS)
    ap.add_argument("--ping", nargs=3, metavar=("URL", "PREFIX", "N"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.echo:
        echo(*args.echo)
        return 0
    if args.ping:
        ping(args.ping[0], args.ping[1], int(args.ping[2]))
        return 0
    reason = unavailable_reason()
    if reason:
        print(f"bench_multihost: cannot run: {reason}", file=sys.stderr)
        return 2
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    url = f"udpm://239.255.76.67:{20000 + os.getpid() % 20000}?ttl=1&recv_buf_size=2097152"
    load = os.getloadavg()
    print(f"machine: {os.cpu_count()} cores, load {load[0]:.2f} / {load[1]:.2f} / {load[2]:.2f} "
          f"(1 / 5 / 15 min)")
    with tempfile.TemporaryDirectory() as tmp_dir, TwoHosts("bench") as hosts:
        tmp = Path(tmp_dir)
        print(f"two hosts: namespaces {hosts.ns['robot']} ({hosts.addr['robot']}) and "
              f"{hosts.ns['technique']} ({hosts.addr['technique']}) on {hosts.subnet}, "
              f"bus {url}")
        across = round_trips(hosts, url, args.messages, "technique")
        same = round_trips(hosts, url, args.messages, "robot")
        # Best of --repeat: on a shared machine the slower runs measure the other work.
        one = min((one_process_run(args.duration, tmp) for _ in range(args.repeat)),
                  key=lambda r: r["wall_s"])
        splits = {name: min((split_run(hosts, url, args.duration, tmp, nodes)
                             for _ in range(args.repeat)), key=lambda r: r[0])
                  for name, nodes in SPLITS.items()}

    print("\nround trip of a 16-joint joint_command_t (publish, decode, republish, decode):")
    print(_stats("across the veth pair (ttl=1)", across))
    print(_stats("within one host (reference)", same))
    graph_s = one["ticks"] / one["rate_hz"]
    print(f"\nlockstep tennis_ff, {graph_s:g} s of motion, recording on, `secact run` with its "
          f"stability check, fastest of {args.repeat}:")
    print(f"  {'one process (memq)':<52}{one['wall_s']:6.2f} s wall   "
          f"{one['realtime_factor']:5.2f}x real time")
    factors = {}
    for name, (wall, split) in splits.items():
        factors[name] = graph_s / wall
        print(f"  split, {name}:")
        for side in SIDES:
            label = f"{side} side: {' + '.join(SPLITS[name][side])}"
            print(f"    {label:<50}{split[side]['wall_s']:6.2f} s wall (its own run)")
        print(f"    {'split across the two hosts':<50}{wall:6.2f} s wall   "
              f"{factors[name]:5.2f}x real time   (last start to last exit)")

    checks = [(f"round-trip median {np.median(across):.3f} ms < {TARGET_MEDIAN_MS} ms",
               np.median(across) < TARGET_MEDIAN_MS),
              (f"round-trip p99 {np.percentile(across, 99):.3f} ms < {TARGET_P99_MS} ms "
               f"(the tick)",
               np.percentile(across, 99) < TARGET_P99_MS),
              *[(f"split lockstep, {name}: {f:.2f}x >= {TARGET_SPLIT_FACTOR:g}x real time",
                 f >= TARGET_SPLIT_FACTOR) for name, f in factors.items()]]
    print("\ntargets:")
    for text, ok in checks:
        print(f"  {'ok  ' if ok else 'MISS'} {text}")
    return 0 if all(ok for _, ok in checks) else 1


if __name__ == "__main__":
    from secact.blas import limit_blas_threads
    limit_blas_threads()  # as every secact command does
    sys.exit(main())
