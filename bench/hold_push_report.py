"""Torso deflection of the scripted push in ``configs/hold_push.yaml`` (the paper's baseline).

Runs the graph (lockstep, recorded to ``out/hold_push.lcmlog``) or reads an existing log with
``--log``, prints the deflection of the torso pitch (peak degrees, time to damp, number of
oscillations) and saves a plot under ``out/``.

    python bench/hold_push_report.py                 # run configs/hold_push.yaml, then report
    python bench/hold_push_report.py --log run.lcmlog
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent


def run_graph(graph_path: Path, log_path: Path, sets=()) -> None:
    """Run the graph in this process, recording to ``log_path``."""
    from secact.graph import load_graph
    from secact.host import Host
    from secact.scheduler import Runner
    host = Host()
    graph = load_graph(graph_path, host.registry, list(sets))
    result = Runner(graph, host.registry, record=str(log_path)).run()
    print(result.format())


def main(argv=None) -> int:
    """Command line entry point."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--graph", default=str(REPO / "configs" / "hold_push.yaml"))
    ap.add_argument("--log", help="read this LCM log instead of running the graph")
    ap.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                    help="graph override when running (repeatable)")
    ap.add_argument("--joint", default="torso_pitch")
    ap.add_argument("--state-channel", default="SIMON_STATE")
    ap.add_argument("--truth-channel", default="SIMON_PUSH_TRUTH")
    ap.add_argument("--prefix", default="", help="the graph's channel_prefix")
    ap.add_argument("--out", default="out", help="folder for the log and the plot")
    args = ap.parse_args(argv)

    from secact.plugins.hw_robot.analysis import push_response, push_window, read_log

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    log = Path(args.log) if args.log else out / "hold_push.lcmlog"
    if not args.log:
        run_graph(Path(args.graph), log, args.sets)
    t, names, q, qd, tau, (tt, ff) = read_log(log, args.state_channel, args.truth_channel,
                                              args.prefix)
    j = names.index(args.joint)
    t0, t1 = push_window(tt, ff)
    resp = push_response(t, q[:, j], t0, t1, args.joint)
    print(resp.format())
    after = t >= t0
    others = [i for i in range(len(names)) if i != j]
    dev = np.degrees(np.max(np.abs(q[after][:, others] - q[~after][:, others].mean(axis=0)),
                            axis=0))
    k = int(np.argmax(dev))
    print(f"largest deflection of any other joint: {names[others[k]]} {dev[k]:.2f} deg")
    print(f"peak push force {ff.max():.0f} N; peak |tau| at {args.joint} "
          f"{np.abs(tau[:, j]).max():.0f} N m")

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(3, 1, sharex=True, figsize=(8, 7))
    ax[0].plot(tt, ff, color="tab:red")
    ax[0].set_ylabel("push |F| [N]")
    ax[0].set_title(f"hold + fore/aft torso push: {args.joint} peak {resp.peak_deg:+.2f} deg, "
                    f"damped in {1e3 * resp.damp_time:.0f} ms, {resp.oscillations:g} osc.")
    ax[1].plot(t, np.degrees(q[:, j]) - resp.baseline_deg, label=args.joint)
    for s in (1, -1):
        ax[1].axhline(s * resp.band_deg, color="grey", lw=0.5, ls="--")
    ax[1].axvspan(t0, t1, color="tab:red", alpha=0.1)
    ax[1].set_ylabel("deflection [deg]")
    ax[1].legend(loc="lower right")
    ax[2].plot(t, tau[:, j], lw=0.7)
    ax[2].set_ylabel(f"measured tau {args.joint} [N m]")
    ax[2].set_xlabel("t [s]")
    for a in ax:
        a.grid(alpha=0.3)
    fig.tight_layout()
    png = out / "hold_push.png"
    fig.savefig(png, dpi=110)
    print(f"plot: {png}")
    return 0


if __name__ == "__main__":
    from secact.blas import limit_blas_threads
    limit_blas_threads()  # as every secact command does
    sys.exit(main())
