"""Benchmark of the simulator backends side by side (exudyn and MuJoCo). Not a test.

1. us per 1 ms step (gains and targets changed every step) and us per inverse-dynamics call,
   for SIMON and generated 32- and 64-DOF trees (the models of bench/bench_sim.py).
2. If the tennis graphs (configs/tennis_*.yaml) exist: each graph in lockstep on each backend
   (``--set defaults.simulator=NAME``), as a ratio to real time, plus the Table I figures (the
   variance of the left shoulder X, elbow X and wrist X angles measured on the emulated robot)
   and how far the MuJoCo figures are from the exudyn ones.

    python bench/bench_backends.py [--steps N] [--no-graphs] [--repeat N] [--backends exudyn mujoco]
"""
from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))
from bench_sim import bench, tree_model  # noqa: E402  (same trees and loop as the exudyn bench)

from secact.host import Host  # noqa: E402
from secact.model import load_robot  # noqa: E402

TABLE_I = ("left_shoulder_x", "left_elbow_x", "left_wrist_x")


def run_graph(path: Path, backend: str, out: Path):
    """Run a graph in lockstep on ``backend``; (x real time, Table I variances or None)."""
    from secact.cli import main
    npz, summ = out / f"{path.stem}_{backend}.npz", out / f"{path.stem}_{backend}.json"
    args = ["run", str(path), "--no-progress", "--no-record", "--mode", "lockstep",
            "--set", f"defaults.simulator={backend}", "--summary-json", str(summ)]
    args += ["--set", f"nodes.log.params.path={npz}"]
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf), contextlib.redirect_stderr(buf):
        code = main(args)
    if code != 0:
        raise SystemExit(f"{path.name} on {backend} failed (exit {code}):\n{buf.getvalue()}")
    s = json.loads(summ.read_text())
    ratio = s["ticks"] / s["rate_hz"] / s["wall_s"]
    var = None
    if npz.exists():
        z = np.load(npz)
        names = list(z["state_names"])
        var = [float(np.var(z["state_q"][:, names.index(d)])) for d in TABLE_I]
    return ratio, var


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--no-graphs", action="store_true", help="skip the tennis graphs")
    ap.add_argument("--backends", nargs="+", default=["exudyn", "mujoco"])
    ap.add_argument("--repeat", type=int, default=2,
                    help="runs per graph and backend, alternating; the best ratio is reported "
                         "(a graph's wall time is dominated by messaging and is noisy on a busy machine)")
    a = ap.parse_args()
    reg = Host().registry
    backends = []
    for name in a.backends:
        be = reg.simulator_backend(name)
        if not be.available():
            print(f"backend {name} unavailable: {be.why_unavailable}")
            continue
        backends.append((name, be.create))
    rows = [("SIMON (16 DOF)", load_robot(ROOT / "configs" / "robots" / "simon.yaml")),
            ("tree 32 DOF", tree_model(32)), ("tree 64 DOF", tree_model(64))]
    print(f"1 ms steps, gains + targets set every step, {a.steps} steps per model; median us (p95)")
    head = f"{'model':<16}" + "".join(f" | {n + ' step us (p95)':>24} {'x RT':>5} {'ID us':>6}" for n, _ in backends)
    print(head)
    for label, model in rows:
        line = f"{label:<16}"
        for name, create in backends:
            med, p95, idt = bench(model, a.steps, create)
            line += f" | {med:>16.1f} ({p95:>5.1f}) {1000 / med:>4.0f}x {idt:>6.1f}"
        print(line)
    graphs = sorted((ROOT / "configs").glob("tennis_*.yaml"))
    if a.no_graphs or not graphs:
        return
    print("\ntennis graphs in lockstep (1 kHz): x real time; Table I: variance [rad^2] of "
          + ", ".join(TABLE_I) + " on the emulated robot")
    with tempfile.TemporaryDirectory() as tmp:
        for g in graphs:
            res = {}
            for _ in range(max(a.repeat, 1)):
                for name, _c in backends:
                    r = run_graph(g, name, Path(tmp))
                    res[name] = r if name not in res or r[0] > res[name][0] else res[name]
            print(f"{g.stem:<16}" + "".join(f" {n} {r:5.2f}x" for n, (r, _) in res.items()))
            for n, (_, var) in res.items():
                if var is not None:
                    print(f"{'':<16} {n:<7} " + " ".join(f"{v:10.3e}" for v in var))
            ref, other = res.get("exudyn", (0, None))[1], res.get("mujoco", (0, None))[1]
            if ref and other:
                # relative where the figure is not ~0 (the baseline's left arm does not move)
                d = [f"{100 * (o / r - 1):+9.1f}%" if abs(r) > 1e-12 else f"{o - r:+10.1e}" for r, o in zip(ref, other)]
                print(f"{'':<16} {'diff':<7} " + " ".join(d))


if __name__ == "__main__":
    from secact.blas import limit_blas_threads
    limit_blas_threads()  # as every secact command does
    main()
