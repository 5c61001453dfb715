"""Both push estimators against the emulator's ground truth, side by side (issue 6).

Runs ``configs/push_estimation.yaml`` (SIMON holds the box-grasp pose; an 800 N chest push,
then a 60 N left-forearm push) recorded to ``out/push_estimation.lcmlog``, or reads ``--log``,
and prints per push and estimator: correlation of the estimated and true generalized force,
error of the peak |tau|, error of the located force magnitude, the link named, the onset delay
and the ticks in contact outside any push; targets corr >= 0.9, peak error <= 15 %, right link,
onset <= 20 ms. A plot goes to ``out/push_estimation.png``.

    python bench/push_estimation.py
    python bench/push_estimation.py --set nodes.emulator.params.seed=7
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
ESTIMATORS = {"difference (paper)": "EST_DIFF", "momentum observer": "EST_MOMENTUM"}


def run_graph(graph_path: Path, log_path: Path, sets=()) -> str:
    """Run the graph in this process, recording to ``log_path``; returns the run summary."""
    from secact.graph import load_graph
    from secact.host import Host
    from secact.scheduler import Runner
    host = Host()
    graph = load_graph(graph_path, host.registry, list(sets))
    return Runner(graph, host.registry, record=str(log_path)).run().format()


def evaluate(log: Path, rate_hz: float = 1000.0):
    """``({estimator: [PushFigures]}, tracks)`` from a recorded run."""
    from secact.plugins.estimators.evaluate import figures, read_tracks
    tracks = read_tracks(log, ["SIMON_PUSH_TRUTH", *ESTIMATORS.values()])
    truth = tracks["SIMON_PUSH_TRUTH"]
    return {name: figures(truth, tracks[ch], rate_hz) for name, ch in ESTIMATORS.items()}, tracks


def plot(tracks, png: Path, names) -> None:
    """True and estimated generalized force of the most loaded joints."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    truth = tracks["SIMON_PUSH_TRUTH"]
    top = np.argsort(-np.abs(truth.tau).max(axis=0))[:4]
    fig, ax = plt.subplots(len(top) + 1, 1, sharex=True, figsize=(9, 9))
    t = truth.tick * 1e-3
    for a, j in zip(ax, top):
        a.plot(t, truth.tau[:, j], "k", lw=2, label="truth J^T F")
        for (label, ch), c in zip(ESTIMATORS.items(), ("tab:blue", "tab:orange")):
            e = tracks[ch]
            a.plot(e.tick * 1e-3, e.tau[:, j], color=c, lw=1, label=label)
        a.set_ylabel(f"{names[j]}\n[N m]")
        a.grid(alpha=0.3)
    ax[0].legend(loc="upper right", fontsize=8)
    ax[-1].plot(t, truth.force, "k", lw=2, label="|F| truth")
    for (label, ch), c in zip(ESTIMATORS.items(), ("tab:blue", "tab:orange")):
        e = tracks[ch]
        ax[-1].plot(e.tick * 1e-3, e.force, color=c, lw=1, label=f"|F| {label}")
        ax[-1].plot(e.tick * 1e-3, 100 * e.conf, color=c, lw=0.6, ls=":")
    ax[-1].set_ylabel("|F| [N]\n(dotted: 100 x conf)")
    ax[-1].set_xlabel("t [s]")
    ax[-1].legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(png, dpi=110)


def main(argv=None) -> int:
    """Command line entry point."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--graph", default=str(REPO / "configs" / "push_estimation.yaml"))
    ap.add_argument("--log", help="read this LCM log instead of running the graph")
    ap.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--out", default="out")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    log = Path(args.log) if args.log else out / "push_estimation.lcmlog"
    if not args.log:
        run_graph(Path(args.graph), log, args.sets)
    from secact.model import load_robot
    from secact.plugins.estimators.evaluate import table
    results, tracks = evaluate(log)
    print(table(results))
    ok = all(f.passes() for figs in results.values() for f in figs)
    print(f"targets (corr >= 0.9, |tau| peak err <= 15 %, link right, onset <= 20 ms): "
          f"{'all met' if ok else 'NOT all met'}")
    names = load_robot(REPO / "configs" / "robots" / "simon.yaml").joint_names
    png = out / "push_estimation.png"
    plot(tracks, png, names)
    print(f"plot: {png}")
    return 0 if ok else 1


if __name__ == "__main__":
    from secact.blas import limit_blas_threads
    limit_blas_threads()  # as every secact command does
    sys.exit(main())
