"""Does ``secact view --follow`` keep up with a real-time run without slowing it?

Runs a graph in realtime mode on a udpm bus (a channel prefix of this process) as
``secact run`` does (stability check included), ``--repeat`` times without a viewer and
``--repeat`` times with ``secact view --follow`` drawing it, alternating, and prints the run's
late-tick count each time, the viewer's drawing rate and the CPU it used.

Targets: with the viewer the run has at most ``--late-margin`` (default 0.5 %) of its ticks
late beyond the worst run without it (the viewer is another process on a shared machine: the
margin is for the CPU it takes, not for blocking), and the viewer draws at least ``--min-fps``
(default 20) frames per second while the run lasts. Exit 1 on a miss.

    python bench/bench_view_follow.py [--graph configs/tennis_ff.yaml] [--duration 3]
"""
from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
BUS = "udpm://239.255.76.67:7667?ttl=0"


def _secact(*args, **kw):
    return [sys.executable, "-m", "secact", *args]


def run_once(graph: str, duration: float, prefix: str, sets=()) -> tuple[int, int, str]:
    """(late ticks, ticks, output) of one realtime run; the output's first line has its wall
    time (a realtime run that falls behind ends late)."""
    r = subprocess.run(_secact("run", graph, "--bus", BUS, "--mode", "realtime", "--duration",
                               str(duration), "--no-record", "--no-progress", "--set",
                               f"channel_prefix={prefix}", *sets),
                       capture_output=True, text=True, cwd=REPO)
    if r.returncode != 0:
        sys.exit(f"bench_view_follow: the run failed:\n{r.stdout}{r.stderr}")
    late = re.search(r"late ticks: (\d+)", r.stdout)
    ticks = re.search(r": (\d+) ticks \(realtime[,)]", r.stdout)
    if not late or not ticks:
        sys.exit(f"bench_view_follow: no late-tick count in the run summary:\n{r.stdout}")
    return int(late.group(1)), int(ticks.group(1)), r.stdout


def _wall(run_output: str) -> str:
    m = re.search(r"in ([\d.]+) s wall", run_output)
    return f"{m.group(1)} s wall" if m else "wall time not printed"


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process so far [s] (Linux /proc; 0 elsewhere)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return 0.0


def start_viewer(ref_log: str, port: int) -> subprocess.Popen:
    """``secact view REF --follow`` on the bench's bus, once it serves."""
    proc = subprocess.Popen(_secact("view", ref_log, "--follow", "--bus", BUS, "--port",
                                    str(port), "--exit-after", "600"),
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=REPO)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        if line.startswith("secact view: http://"):
            return proc
    proc.kill()
    sys.exit("bench_view_follow: the viewer did not start")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--graph", default=str(REPO / "configs" / "tennis_ff.yaml"))
    ap.add_argument("--duration", type=float, default=3.0)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--late-margin", type=float, default=0.005,
                    help="allowed extra late ticks with the viewer, as a fraction of the ticks")
    ap.add_argument("--min-fps", type=float, default=20.0)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="graph override for every run (as secact run --set)")
    args = ap.parse_args(argv)
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    prefix = f"bench_view_{os.getpid()}/"
    sets = [x for kv in args.set for x in ("--set", kv)]
    with tempfile.TemporaryDirectory() as d:
        ref = os.path.join(d, "ref.lcmlog")
        # A short lockstep run of the graph: the log tells the viewer the channels and robot.
        from secact.yamlsrc import load_yaml
        doc, _ = load_yaml(args.graph)
        # Keep a graph's npz sink (if it has one) out of the repository's logs.
        sink = ["--set", f"nodes.log.params.path={d}/x.npz"] if "log" in doc.get("nodes", {}) \
            else []
        r = subprocess.run(_secact("run", args.graph, "--duration", "0.05", "--record", ref,
                                   "--no-progress", "--set", f"channel_prefix={prefix}", *sink,
                                   *sets),
                           capture_output=True, text=True, cwd=REPO)
        if r.returncode != 0:
            sys.exit(f"bench_view_follow: reference run failed:\n{r.stdout}{r.stderr}")
        without, with_, fps = [], [], []
        for k in range(args.repeat):
            late, ticks, out = run_once(args.graph, args.duration, prefix, sets)
            without.append(late)
            print(f"run {k + 1} without viewer: {late} late ticks of {ticks}; {_wall(out)}",
                  flush=True)
            import socket
            with socket.socket() as s:
                s.bind(("127.0.0.1", 0))
                port = s.getsockname()[1]
            viewer = start_viewer(ref, port)
            try:
                c0, w0 = cpu_seconds(viewer.pid), time.monotonic()
                late, ticks, run_out = run_once(args.graph, args.duration, prefix, sets)
                cpu = (cpu_seconds(viewer.pid) - c0) / (time.monotonic() - w0)
            finally:
                viewer.terminate()
                out, _ = viewer.communicate(timeout=30)
            with_.append(late)
            m = re.search(r"drew (\d+) frames \(([\d.]+) per second\)", out)
            got = re.search(r"measured: (\d+) samples", out)
            rate = float(m.group(2)) if m else 0.0
            fps.append(rate)
            print(f"run {k + 1} with viewer:    {late} late ticks of {ticks}; {_wall(run_out)}; "
                  f"viewer received "
                  f"{got.group(1) if got else 0} measured samples, drew "
                  f"{m.group(1) if m else 0} frames ({rate:.1f} per second) using "
                  f"{100 * cpu:.0f} % of a core", flush=True)
    allowed = max(without) + args.late_margin * ticks
    ok_late = max(with_) <= allowed
    ok_fps = min(fps) >= args.min_fps
    print(f"late ticks without viewer: {without}; with viewer: {with_} "
          f"(target: at most {allowed:.0f} = worst without + {100 * args.late_margin:g} % of "
          f"{ticks} ticks) {'OK' if ok_late else 'MISS'}")
    print(f"viewer drawing rate: min {min(fps):.1f} frames/s (target >= {args.min_fps:g}) "
          f"{'OK' if ok_fps else 'MISS'}")
    return 0 if ok_late and ok_fps else 1


if __name__ == "__main__":
    from secact.blas import limit_blas_threads
    limit_blas_threads()  # as every secact command does
    raise SystemExit(main())
