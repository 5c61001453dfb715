"""Table I of the paper for this system: run the four tennis graphs (and a no-swing control of
each), then print the variance of the left shoulder X, elbow X and wrist X positions measured
on the emulated robot's joint states, the right-arm RMS tracking error, the driver's
interventions (clamps must stay 0: the primary motion is inside SIMON's limits), and save
left-arm joint-angle plots under out/.

Every graph runs in lockstep with seeded sensor noise and the eigen preparation is cached under
the logs directory, so the printed table is the same, digit for digit, on every run.

    python bench/tennis_table.py            # run the graphs, then report
    python bench/tennis_table.py --no-run   # report from existing logs/tennis_*.npz
"""
from __future__ import annotations

import argparse
import contextlib
import io
import json
import re
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
TECHNIQUES = ("baseline", "sil", "ff", "eigen")
DOFS = ("left_shoulder_x", "left_elbow_x", "left_wrist_x")
RIGHT = ("right_shoulder_x", "right_shoulder_y", "right_shoulder_z", "right_elbow_x",
         "right_forearm_z", "right_wrist_x", "right_wrist_y")
NO_SWING = REPO / "bench" / "no_swing.yaml"
#: Driver counters shown in the table (summed clamps and rate-limited ticks).
CLAMPS = ("clamped_position", "clamped_velocity", "clamped_torque")


def driver_counters(text: str) -> dict:
    """The driver's counters from a run's summary (``driver: name=value, ...``)."""
    out = {}
    for line in text.splitlines():
        m = re.match(r"\s*driver: (.*=.*)$", line)
        if m:
            for kv in m.group(1).split(","):
                k, _, v = kv.strip().partition("=")
                if v.strip().isdigit():
                    out[k] = int(v)
    return out


def run(name: str, control: bool, out_dir: Path) -> Path:
    """Run configs/tennis_<name>.yaml (with the no-swing motion if ``control``); the npz path."""
    from secact.cli import main
    npz = out_dir / f"tennis_{name}{'_noswing' if control else ''}.npz"
    args = ["run", str(REPO / "configs" / f"tennis_{name}.yaml"), "--no-progress", "--no-record",
            "--set", f"nodes.log.params.path={npz}"]
    if control:
        args += ["--set", f"nodes.source.params.path={NO_SWING}"]
        if name in ("sil", "ff", "eigen"):
            args += ["--set", f"nodes.technique.params.motion={NO_SWING}"]
    if name == "eigen":
        args += ["--set", f"nodes.technique.params.cache_dir={out_dir / 'eigen_cache'}"]
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(args)
    if code != 0:
        raise SystemExit(f"tennis_{name} failed:\n{buf.getvalue()}")
    npz.with_suffix(".driver.json").write_text(json.dumps(driver_counters(buf.getvalue()),
                                                          sort_keys=True))
    return npz


def counters(npz: Path) -> dict:
    """Driver counters saved beside a run's npz ({} if the run predates them)."""
    f = npz.with_suffix(".driver.json")
    return json.loads(f.read_text()) if f.exists() else {}


def metrics(npz: Path):
    """(variance per Table-I DOF [rad^2], right-arm RMS tracking error [rad], t, left q)."""
    z = np.load(npz)
    names = list(z["state_names"])
    q = z["state_q"]
    # Primary motion aligned by tick with the measured state.
    mt, st = z["motion_tick"], z["state_tick"]
    mq = z["motion_q"][np.searchsorted(mt, st).clip(0, len(mt) - 1)]
    mnames = list(z["motion_names"])
    var = {d: float(np.var(q[:, names.index(d)])) for d in DOFS}
    err = np.stack([q[:, names.index(j)] - mq[:, mnames.index(j)] for j in RIGHT], axis=1)
    rms = float(np.sqrt(np.mean(err ** 2)))
    left = {d: q[:, names.index(d)] for d in DOFS}
    return var, rms, st / 1000.0, left


def main(argv=None) -> int:
    """Run (unless --no-run), print Table I, write out/tennis_left_arm.png."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-run", action="store_true", help="use existing logs")
    ap.add_argument("--logs", default=str(REPO / "logs"))
    ap.add_argument("--out", default=str(REPO / "out"))
    a = ap.parse_args(argv)
    logs, out = Path(a.logs), Path(a.out)
    logs.mkdir(parents=True, exist_ok=True)
    out.mkdir(parents=True, exist_ok=True)
    res = {}
    for name in TECHNIQUES:
        for control in (False, True):
            npz = logs / f"tennis_{name}{'_noswing' if control else ''}.npz"
            if not a.no_run:
                npz = run(name, control, logs)
            res[name, control] = metrics(npz) + (counters(npz),)
    head = f"{'DOF [rad^2]':<18}" + "".join(f"{t:>12}" for t in TECHNIQUES)
    print("TABLE I  variance in position of the left arm, tennis swing (emulated SIMON states)")
    print(head)
    for d in DOFS:
        print(f"{d:<18}" + "".join(f"{res[t, False][0][d]:>12.3e}" for t in TECHNIQUES))
    print(f"{'right-arm RMS err':<18}" + "".join(f"{res[t, False][1]:>12.4f}" for t in TECHNIQUES)
          + "   [rad]")
    print(f"{'driver clamps':<18}" + "".join(
        f"{sum(res[t, False][4].get(c, 0) for c in CLAMPS):>12d}" for t in TECHNIQUES)
          + "   [ticks; position+velocity+torque]")
    print(f"{'rate-limited':<18}" + "".join(
        f"{res[t, False][4].get('rate_limited', 0):>12d}" for t in TECHNIQUES)
          + "   [ticks the output differed from the target by > 1e-9 rad]")
    print("no-swing control (same graphs, every joint commanded to 0):")
    for d in DOFS:
        print(f"{d:<18}" + "".join(f"{res[t, True][0][d]:>12.3e}" for t in TECHNIQUES))
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(len(DOFS), 1, figsize=(8, 7), sharex=True)
    for ax, d in zip(axes, DOFS):
        for t in TECHNIQUES:
            tt, left = res[t, False][2], res[t, False][3]
            ax.plot(tt, np.degrees(left[d]), label=t)
        ax.set_ylabel(f"{d} [deg]")
        ax.grid(alpha=0.3)
    axes[0].legend(ncol=4)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle("Left arm during the right-arm tennis swing (emulated SIMON)")
    fig.tight_layout()
    fig.savefig(out / "tennis_left_arm.png", dpi=120)
    print(f"plot: {out / 'tennis_left_arm.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
