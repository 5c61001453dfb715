"""Real-time runs of the tennis F&F graph, as on a robot: late ticks, worst lateness, watchdog.

Runs ``configs/tennis_ff.yaml`` through ``secact run`` (validation and stability check
included) for ``--duration`` seconds of wall time in realtime mode, the motion stretched
``--time-scale`` times so that it lasts the run, for each backend and layout:

- ``one``: every node in one process, the wall clock is the clock;
- ``split``: the robot side (driver + emulator) in one process, realtime, and the technique side
  (source + technique + log) in another, robot-clocked on the robot's state channel
  (``--mode robot --clock-channel`` the emulator's state channel), over udpm with only the needed channels on the
  wire. This is the documented way to run on hardware.

Each process asks for SCHED_FIFO (``--priority``) and one CPU of its own where the OS grants
them (reported). Prints per run: late ticks (% of ticks), worst lateness, late episodes, skipped
ticks, the driver's watchdog holds, CPU share, the late ticks by cause (from each process's
``--trace-ticks`` trace: woke late, after a late tick, one node's spike, between nodes, spread)
and the load average of the machine; exits 1 when a
target is missed: late ticks < 0.1 %, worst lateness < 2 ms, watchdog holds 0 in the split.

    python bench/bench_realtime.py [--duration 60] [--backends exudyn mujoco] [--layouts one split]
"""
from __future__ import annotations

import argparse
import contextlib
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))
import stallwitness  # noqa: E402
GRAPH = ROOT / "configs" / "tennis_ff.yaml"
UDPM = "udpm://239.255.76.67:7667?ttl=0"
TARGET_LATE_PCT = 0.1
TARGET_WORST_MS = 2.0

ROBOT_SIDE = ["driver", "emulator"]
TECHNIQUE_SIDE = ["source", "technique", "log"]


def _secact(*args: str) -> list[str]:
    return [sys.executable, "-m", "secact", *args]


#: How much longer the split's robot side runs than its technique side, s.
ROBOT_SIDE_EXTRA_S = 5.0


def _common(backend: str, duration: float, scale: float, tmp: Path, tag: str) -> list[str]:
    return ["--set", f"duration={duration}",
            "--set", f"nodes.source.params.time_scale={scale}",
            "--set", f"nodes.technique.params.time_scale={scale}",
            "--set", f"defaults.simulator={backend}",
            "--set", f"nodes.log.params.path={tmp}/{tag}.npz",
            "--record", str(tmp / f"{tag}.lcmlog"), "--no-progress",
            "--trace-ticks", str(tmp / f"{tag}_trace.npz")]


def _rt(priority: int, cpu: int | None) -> list[str]:
    out = ["--set", f"clock.priority={priority}", "--set", "clock.lock_memory=true"] \
        if priority else []
    if cpu is not None and cpu < (os.cpu_count() or 1):
        out += ["--set", f"clock.cpus=[{cpu}]"]
    return out


def _robot_state_channel() -> str:
    """The channel the graph's emulator publishes the robot's state on (the robot's clock)."""
    from secact.graph import load_graph
    from secact.host import Host
    graph = load_graph(GRAPH, Host().registry)
    return next(spec.outputs["state"] for spec in graph.nodes.values()
                if spec.node_type.kind == "emulator")


def _load(summary: Path) -> dict:
    return json.loads(summary.read_text())


def run_one(backend: str, args, tmp: Path) -> list[dict]:
    tag = f"one_{backend}"
    cmd = _secact("run", str(GRAPH), "--mode", "realtime",
                  *_common(backend, args.duration, args.time_scale, tmp, tag),
                  *_rt(args.priority, 1), "--summary-json", str(tmp / f"{tag}.json"))
    proc = subprocess.run(cmd, capture_output=True, text=True, preexec_fn=args.enter_shield)
    if proc.returncode != 0:
        print(proc.stdout[-2000:], proc.stderr[-2000:], sep="\n")
        raise SystemExit(f"{tag}: secact run exited {proc.returncode}")
    return [dict(_load(tmp / f"{tag}.json"), _role="one process",
                 _trace=tmp / f"{tag}_trace.npz")]


def run_split(backend: str, args, tmp: Path) -> list[dict]:
    prefix = f"bench_rt_{os.getpid()}_{backend}/"
    bus = ["--bus", UDPM, "--set", f"channel_prefix={prefix}", "--wire", "needed"]
    robot_tag, tech_tag = f"split_robot_{backend}", f"split_tech_{backend}"
    robot = subprocess.Popen(
        # the robot side outlives the technique side, as the README says to run them: the
        # technique side counts its ticks from the first robot state it gets
        _secact("run", str(GRAPH), "--only", *ROBOT_SIDE, "--mode", "realtime", *bus,
                *_common(backend, args.duration + ROBOT_SIDE_EXTRA_S, args.time_scale, tmp,
                         robot_tag),
                *_rt(args.priority, 1), "--summary-json", str(tmp / f"{robot_tag}.json")),
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=args.enter_shield)
    tech = subprocess.run(
        _secact("run", str(GRAPH), "--only", *TECHNIQUE_SIDE, "--mode", "robot",
                "--clock-channel", _robot_state_channel(), *bus,
                *_common(backend, args.duration, args.time_scale, tmp, tech_tag),
                *_rt(args.priority, 0),
                # its recorder's writer on its own CPU: the robot side's CPU stays free of it
                "--set", "clock.helper_cpus=[0]",
                "--summary-json", str(tmp / f"{tech_tag}.json")),
        capture_output=True, text=True)
    out, err = robot.communicate(timeout=args.duration * 3 + 120)
    for tag, code, o, e in ((robot_tag, robot.returncode, out, err),
                            (tech_tag, tech.returncode, tech.stdout, tech.stderr)):
        if code != 0:
            print(o[-2000:], e[-2000:], sep="\n")
            raise SystemExit(f"{tag}: secact run exited {code}")
    # the one watchdog hold after the technique side's last command is the end of the run
    # (the driver holds the robot), not a trip
    return [dict(_load(tmp / f"{robot_tag}.json"), _role="split: robot side",
                 _trace=tmp / f"{robot_tag}_trace.npz", _final_holds=1),
            dict(_load(tmp / f"{tech_tag}.json"), _role="split: technique side",
                 _trace=tmp / f"{tech_tag}_trace.npz")]


def _watchdog(summary: dict) -> int:
    """Watchdog holds while the graph ran (not the one that ends a robot side's run)."""
    held = sum(v for node in summary["counters"].values() for k, v in node.items()
               if "watchdog" in k)
    return max(0, held - summary.get("_final_holds", 0))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=60.0, help="seconds of wall time per run")
    ap.add_argument("--time-scale", type=float, default=16.0, help="stretch the motion")
    ap.add_argument("--backends", nargs="+", default=["exudyn", "mujoco"])
    ap.add_argument("--layouts", nargs="+", default=["one", "split"], choices=["one", "split"])
    ap.add_argument("--priority", type=int, default=80, help="SCHED_FIFO priority (0: none)")
    ap.add_argument("--no-witness", dest="witness", action="store_false",
                    help="run without the stall witness (bench/stallwitness.py: a SCHED_FIFO "
                         "thread per CPU, above the loop's priority, telling the machine's own "
                         "stalls from the loop's)")
    ap.add_argument("--keep", metavar="DIR", help="keep the logs, summaries and tick traces here")
    ap.add_argument("--shield", action="store_true",
                    help="give CPU 1 to the realtime process alone for the run (root, cpuset; "
                         "bench/cpushield.py), as a robot PC's isolcpus would")
    args = ap.parse_args()
    with contextlib.ExitStack() as stack:
        args.enter_shield = None
        if args.shield:
            sys.path.insert(0, str(Path(__file__).resolve().parent))
            import cpushield
            why = cpushield.available()
            if why:
                raise SystemExit(f"--shield: {why}")
            args.enter_shield = stack.enter_context(cpushield.shield(1))
            print("CPU 1 shielded: every other task moved to CPU 0 for the run")
        return _bench(args)


def _cpu_times() -> dict[str, list[int]]:
    """Per CPU: the jiffies of /proc/stat (user nice system idle iowait irq softirq steal)."""
    out = {}
    with open("/proc/stat") as fh:
        for line in fh:
            if line.startswith("cpu") and line[3].isdigit():
                name, *vals = line.split()
                out[name] = [int(v) for v in vals[:8]]
    return out


def _steal_line(before: dict, after: dict) -> str:
    """Time the hypervisor took from each virtual CPU during the runs (steal), and how busy
    each CPU was: a VM whose CPUs are stolen cannot hold a deadline, whatever the loop does."""
    parts = []
    for cpu in sorted(after):
        d = [a - b for a, b in zip(after[cpu], before.get(cpu, after[cpu]))]
        total = max(sum(d), 1)
        parts.append(f"{cpu} busy {100 * (total - d[3] - d[4]) / total:.0f} % steal "
                     f"{100 * d[7] / total:.2f} %")
    return "CPU time during the runs: " + ", ".join(parts)


def _stall_line(summary: dict, wit) -> tuple[str, dict]:
    """The run's late ticks lined up with the stall witness: (printed line, figures)."""
    from secact.ticktrace import load
    ex = stallwitness.explain_with(load(summary["_trace"]), wit.records)
    if not ex:
        return "stall witness: no tick trace to line up", ex
    return (f"late while the witness was held off too (the machine's stall): {ex['stalled']} "
            f"of {ex['late']}, worst {ex['worst_stalled_ms']:.3f} ms; worst of the others "
            f"{ex['worst_other_ms']:.3f} ms", ex)


def _bench(args) -> int:
    load0 = os.getloadavg()
    cpu0 = _cpu_times()
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench_rt_") as d:
        tmp = Path(args.keep) if args.keep else Path(d)
        tmp.mkdir(parents=True, exist_ok=True)
        for backend in args.backends:
            for layout in args.layouts:
                with contextlib.ExitStack() as watch:
                    wit = (watch.enter_context(stallwitness.Witnesses(
                        range(os.cpu_count() or 1), tmp, f"{layout}_{backend}",
                        priority=min(args.priority + 10, 99))) if args.witness and args.priority
                        else None)
                    runs = run_one(backend, args, tmp) if layout == "one" else \
                        run_split(backend, args, tmp)
                for s in runs:
                    rows.append((backend, layout, s))
                    late = s["lateness"]
                    ran = max(s["ticks"], 1)
                    pct = 100.0 * s["late_ticks"] / ran
                    print(f"{backend:7s} {s['_role']:22s} ticks {s['ticks']:6d}  late "
                          f"{s['late_ticks']:5d} ({pct:.3f} %)  worst {late['worst_ms']:.3f} ms  "
                          f"episodes {int(late['episodes'])}  skipped {int(late['skipped'])}  "
                          f"watchdog {_watchdog(s)}  CPU {100 * s['cpu_share']:.0f} %  "
                          + ("jitter p99 %.0f us" % s["clock_jitter_us"]["p99"]
                             if s.get("clock_jitter_us") else ""), flush=True)
                    for line in s["realtime_setup"] + s.get("trace_lines", [])[1:]:
                        print(f"{'':31s}{line}")
                    if wit is not None:
                        s["_stall"] = _stall_line(s, wit)
                        print(f"{'':31s}{s['_stall'][0]}")
                if wit is not None:
                    print(f"{'':31s}{wit.summary()}")
    load1 = os.getloadavg()
    print(_steal_line(cpu0, _cpu_times()))
    print(f"machine: {os.cpu_count()} CPUs, load average before {load0[0]:.2f}, after "
          f"{load1[0]:.2f} (1 min)")
    print(f"targets: late ticks < {TARGET_LATE_PCT} %, worst lateness < {TARGET_WORST_MS} ms, "
          f"watchdog holds 0 in the split")
    missed = []
    for backend, layout, s in rows:
        pct = 100.0 * s["late_ticks"] / max(s["ticks"], 1)
        name = f"{backend} {s['_role']}"
        if pct >= TARGET_LATE_PCT:
            missed.append(f"{name}: {pct:.3f} % late")
        if s["lateness"]["worst_ms"] >= TARGET_WORST_MS:
            ex = s.get("_stall", ("", {}))[1]
            why = (f" (the witness was held off then too; worst of the other late ticks "
                   f"{ex['worst_other_ms']:.3f} ms)"
                   if ex and ex["worst_stalled_ms"] >= s["lateness"]["worst_ms"] - 1e-3 else "")
            missed.append(f"{name}: worst {s['lateness']['worst_ms']:.3f} ms{why}")
        if layout == "split" and _watchdog(s):
            missed.append(f"{name}: {_watchdog(s)} watchdog holds")
    print("MISSED: " + "; ".join(missed) if missed else "all targets met")
    return 1 if missed else 0


if __name__ == "__main__":
    from secact.blas import limit_blas_threads
    limit_blas_threads()  # as every secact command does
    sys.exit(main())
