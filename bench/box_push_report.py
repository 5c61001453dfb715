"""Box-moving motion with a fore/aft chest push under each technique, and the light box made
heavy (paper Sec. VI-B, Figs. 4-6; issue 6).

Runs ``configs/box_push_{baseline,sil,ff,eigen}.yaml`` and ``configs/box_heavy.yaml`` (3 kg
virtual box, and again with the box at its real 0.5 kg) the way ``secact run`` does (stability
check included), or reads the ``.npz`` logs already in ``--out`` with ``--no-run``, prints the
figures and the targets (exit 1 on a miss) and saves ``out/box_push.png``:

- per technique, the deviation from the primary motion after the push (minus its mean over the
  0.3 s before the push) of the torso pitch and the arm joints, the number of torso
  oscillations (hw_robot's push_response), the wrist/elbow angles for SIL, the change of the
  distance between the hands relative to the primary motion's (the box is held if it stays
  within ``--grip-tolerance``);
- per technique again, the push's own effect: the same graph run without the push (the
  technique's no-push control) subtracted, so that what the technique does to the primary
  motion anyway (eigen's projection, SIL's passive joints during the lift) is not counted as a
  response to the push ("push arm", "push torso");
- the mean sag of the arms (deviation from the primary motion, 1-2 s) with the box simulated
  heavy and at its real mass.

    python bench/box_push_report.py
    python bench/box_push_report.py --duration 2.0       # shorter runs
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
CONFIGS = REPO / "configs"
TECHNIQUES = ("baseline", "sil", "ff", "eigen")
ARMS = ("left_shoulder_x", "left_elbow_x", "left_wrist_x", "right_shoulder_x", "right_elbow_x",
        "right_wrist_x")


def run_graph(path: Path, sets=()) -> None:
    """Run a graph the way `secact run` does (validation and the stability check first; a
    refused graph stops the bench), without recording."""
    import contextlib
    import io
    from secact.cli import main
    args = ["run", str(path), "--no-progress", "--no-record"]
    for s in sets:
        args += ["--set", s]
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(args)
    if code != 0:
        raise SystemExit(f"{path.name} failed (exit {code}):\n{err.getvalue()[-2000:]}")


def load_run(npz: Path):
    """``(t, names, q, q_primary)`` from an npz_sink file (primary in state order)."""
    z = np.load(npz)
    names = list(z["state_names"])
    mn = list(z["motion_names"])
    q = z["state_q"]
    m = z["motion_q"][:, [mn.index(n) for n in names]]
    n = min(len(q), len(m))
    return np.arange(n) * 1e-3, names, q[:n], m[:n]


def hand_separation(names, q) -> np.ndarray:
    """Distance between the hands [m] per sample."""
    from secact.model import Kinematics, load_robot
    model = load_robot(CONFIGS / "robots" / "simon.yaml")
    kin = Kinematics(model)
    order = [names.index(n) for n in model.joint_names]
    return np.array([np.linalg.norm(kin.point_world("left_hand", qi[order], (0, 0, -0.07))
                                    - kin.point_world("right_hand", qi[order], (0, 0, -0.07)))
                     for qi in q[::5]])


def push_figures(npz: Path, push_start: float, push_end: float, window: float = 1.5,
                 control: Path | None = None):
    """Figures of one box-push run (see the module doc) as a dict; with ``control`` (the same
    graph without the push) also the push's own effect, ``push_torso`` and ``push_arm`` [deg]."""
    from secact.plugins.hw_robot.analysis import push_response
    t, names, q, m = load_run(npz)
    extra = {}
    if control is not None:
        _, cn, qc, _ = load_run(control)
        n = min(len(q), len(qc))
        dc = np.degrees(q[:n] - qc[:n][:, [cn.index(x) for x in names]])
        sel = (t[:n] >= push_start) & (t[:n] < push_start + window)
        pk = {x: float(dc[sel, i][np.argmax(np.abs(dc[sel, i]))]) for i, x in enumerate(names)}
        extra = {"push_torso": pk["torso_pitch"], "push_arm": float(sum(abs(pk[x]) for x in ARMS))}
    dev = np.degrees(q - m)
    pre = (t >= push_start - 0.3) & (t < push_start)
    post = (t >= push_start) & (t < push_start + window)
    d = dev - dev[pre].mean(axis=0)
    peak = {n: float(d[post, i][np.argmax(np.abs(d[post, i]))]) for i, n in enumerate(names)}
    j = names.index("torso_pitch")
    resp = push_response(t, q[:, j] - m[:, j], push_start, push_end, "torso_pitch")
    # the primary motion itself changes the hand distance a little: compare with it
    sep = hand_separation(names, q) - hand_separation(names, m)
    ts = t[::5]
    sep_pre = sep[(ts >= push_start - 0.3) & (ts < push_start)].mean()
    sep_dev = float(np.max(np.abs(sep[(ts >= push_start) & (ts < push_start + window)] - sep_pre)))
    ang = {n: (float(np.degrees(q[pre, names.index(n)].mean())),
               float(np.degrees(q[post, names.index(n)].max())),
               float(np.degrees(q[post, names.index(n)].min())))
           for n in ("left_wrist_x", "right_wrist_x", "left_elbow_x", "right_elbow_x")}
    arm = float(sum(abs(peak[n]) for n in ARMS))
    return {"torso": peak["torso_pitch"], "torso_abs": abs(peak["torso_pitch"]),
            "osc": resp.oscillations, "damp_ms": 1e3 * resp.damp_time, "peak": peak,
            "arm_sum": arm, "left_arm": sum(abs(peak[n]) for n in ARMS[:3]),
            "right_arm": sum(abs(peak[n]) for n in ARMS[3:]), "sep_dev_cm": 100 * sep_dev,
            "angles": ang, "t": t, "d": d, "names": names, **extra}


def sag(npz: Path, t0: float = 1.0, t1: float = 2.0):
    """Mean deviation from the primary motion [deg] over [t0, t1] per joint name."""
    t, names, q, m = load_run(npz)
    sel = (t >= t0) & (t < t1)
    d = np.degrees(q[sel] - m[sel]).mean(axis=0)
    return {n: float(d[i]) for i, n in enumerate(names)}


def _gains(graph: Path) -> dict:
    """The gain params of a graph's technique node."""
    from secact.yamlsrc import load_yaml
    p = load_yaml(graph)[0]["nodes"]["technique"]["params"]
    return {k: p.get(k) for k in ("gain_fraction", "gain_overrides", "kp", "kd", "mass_scale",
                                  "inertia_scale", "external_scale")}


def _differs(a: float, b: float, share: float = 0.10) -> bool:
    """``a`` and ``b`` differ by more than ``share`` of the larger."""
    return abs(a - b) > share * max(abs(a), abs(b), 1e-12)


def main(argv=None) -> int:
    """Command line entry point."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out")
    ap.add_argument("--no-run", action="store_true", help="read the npz files in --out")
    ap.add_argument("--duration", type=float, default=None, help="override the graphs' duration")
    ap.add_argument("--grip-tolerance", type=float, default=2.0,
                    help="largest change of the hand distance [cm] that keeps the box held")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    from secact.plugins.hw_robot.pushes import build_pushes, load_push_file
    push = build_pushes(load_push_file(CONFIGS / "pushes" / "box_torso_push.yaml"))[0]
    dur = [f"duration={args.duration}"] if args.duration else []
    runs = {n: out / f"box_push_{n}.npz" for n in TECHNIQUES}
    controls = {n: out / f"box_push_{n}_nopush.npz" for n in TECHNIQUES}
    heavy = {"heavy (3 kg simulated)": out / "box_heavy.npz",
             "real mass (0.5 kg)": out / "box_real.npz"}
    if not args.no_run:
        for n, npz in runs.items():
            run_graph(CONFIGS / f"box_push_{n}.yaml", [f"nodes.log.params.path={npz}", *dur])
            run_graph(CONFIGS / f"box_push_{n}.yaml", [f"nodes.log.params.path={controls[n]}",
                                                        "nodes.emulator.params.pushes_file=null", *dur])
        run_graph(CONFIGS / "box_heavy.yaml", [f"nodes.log.params.path={heavy['heavy (3 kg simulated)']}"])
        run_graph(CONFIGS / "box_heavy.yaml", [f"nodes.log.params.path={heavy['real mass (0.5 kg)']}",
                                               "nodes.technique.params.virtual_objects[0].mass=0.5"])
    figs = {n: push_figures(npz, push.start, push.end, control=controls[n]) for n, npz in runs.items()}

    print(f"fore/aft chest push {push.force:g} N, {push.start:g} .. {push.end:g} s; deviation "
          f"from the primary motion after the push [deg]")
    print(f"{'technique':<10} {'torso pitch':>11} {'osc.':>5} {'damped':>8} {'L arm':>7} "
          f"{'R arm':>7} {'arm sum':>8} {'hands':>9}  box   {'push torso':>10} {'push arm':>8}")
    for n, f in figs.items():
        held = f["sep_dev_cm"] <= args.grip_tolerance
        print(f"{n:<10} {f['torso']:+11.2f} {f['osc']:5.1f} {f['damp_ms']:6.0f}ms "
              f"{f['left_arm']:7.2f} {f['right_arm']:7.2f} {f['arm_sum']:8.2f} "
              f"{f['sep_dev_cm']:7.2f}cm  {'held' if held else 'DROPPED':<7} "
              f"{f['push_torso']:+10.2f} {f['push_arm']:8.2f}")
    print("(push torso / push arm: the same graph without the push subtracted)")
    s = figs["sil"]["angles"]
    print("SIL passive joints [deg] (before the push; max, min in the 1.5 s after):")
    for j, (pre, hi, lo) in s.items():
        print(f"  {j:<15} {pre:+7.1f}  max {hi:+7.1f}  min {lo:+7.1f}")
    b, si, ff, ei = (figs[n] for n in TECHNIQUES)
    checks = [
        ("baseline torso deflection <= ~4 deg", b["torso_abs"] <= 4.5,
         f"{b['torso']:+.2f} deg, {b['osc']:g} osc."),
        ("baseline: no other joint noticeably moved (< 1 deg)",
         max(abs(v) for k, v in b["peak"].items() if k != "torso_pitch") < 1.0,
         f"max {max(abs(v) for k, v in b['peak'].items() if k != 'torso_pitch'):.2f} deg"),
        ("SIL: wrists rise from the -40 deg region toward 0",
         all(s[w][1] > s[w][0] + 5 for w in ("left_wrist_x", "right_wrist_x")),
         ", ".join(f"{w} {s[w][0]:+.0f} -> {s[w][1]:+.0f}" for w in ("left_wrist_x", "right_wrist_x"))),
        ("SIL: elbows curl (flex up)",
         all(s[e][1] > s[e][0] + 2 for e in ("left_elbow_x", "right_elbow_x")),
         ", ".join(f"{e} {s[e][0]:+.0f}: max {s[e][1]:+.0f} min {s[e][2]:+.0f}"
                   for e in ("left_elbow_x", "right_elbow_x"))),
        ("F&F torso deflection > baseline", ff["torso_abs"] > b["torso_abs"],
         f"{ff['torso']:+.2f} vs {b['torso']:+.2f} deg"),
        ("F&F: both arms respond (> 1 deg each)", ff["left_arm"] > 1 and ff["right_arm"] > 1,
         f"L {ff['left_arm']:.2f}, R {ff['right_arm']:.2f} deg"),
        ("F&F: box held (hand distance within tolerance)",
         ff["sep_dev_cm"] <= args.grip_tolerance, f"{ff['sep_dev_cm']:.2f} cm"),
        ("Eigen: largest torso deviation", ei["torso_abs"] >= max(f["torso_abs"] for f in (b, si, ff)),
         f"{ei['torso']:+.2f} deg"),
        ("Eigen: less arm motion than F&F", ei["arm_sum"] < ff["arm_sum"],
         f"{ei['arm_sum']:.2f} vs {ff['arm_sum']:.2f} deg"),
        ("Eigen: largest push-induced torso deviation, by > 0.1 deg (no-push control "
         "subtracted)", abs(ei["push_torso"]) > max(abs(f["push_torso"]) for f in (b, si, ff)) + 0.1,
         f"{ei['push_torso']:+.2f} vs F&F {ff['push_torso']:+.2f} deg"),
        ("Eigen: less push-induced arm motion than F&F (no-push control subtracted)",
         ei["push_arm"] < ff["push_arm"], f"{ei['push_arm']:.2f} vs {ff['push_arm']:.2f} deg"),
    ]
    sags = {k: sag(v) for k, v in heavy.items()}
    hk, rk = list(sags)
    arm_sag = {k: float(np.mean([v[j] for j in ("left_shoulder_x", "left_elbow_x",
                                                "right_shoulder_x", "right_elbow_x")]))
               for k, v in sags.items()}
    print("virtual box (F&F, no push): mean deviation from the primary motion, 1-2 s [deg]")
    for k, v in sags.items():
        print(f"  {k:<24} " + "  ".join(f"{j} {v[j]:+.2f}" for j in
                                        ("torso_pitch", "left_shoulder_x", "left_elbow_x",
                                         "right_shoulder_x", "right_elbow_x")))
    checks.append(("heavy virtual box: larger arm sag than at its real mass",
                   arm_sag[hk] < arm_sag[rk] - 1.0, f"{arm_sag[hk]:+.2f} vs {arm_sag[rk]:+.2f} deg"))
    print("paper's observations, as this run gives them:")
    for what, ok, val in checks:
        print(f"  [{'as paper' if ok else 'differs '}] {what}: {val}")
    from secact.model import load_robot
    model = load_robot(CONFIGS / "robots" / "simon.yaml")
    lim = {j: (np.degrees(model.lower[model.joint_names.index(j)]),
               np.degrees(model.upper[model.joint_names.index(j)])) for j in ("left_wrist_x", "right_wrist_x")}
    t_sil, n_sil, q_sil, _ = load_run(runs["sil"])
    end = t_sil >= t_sil[-1] - 0.5
    settle = {j: float(np.degrees(q_sil[end, n_sil.index(j)].mean())) for j in lim}
    # the swing must stay clear of the upper stop (5 deg) and the wrist settle off both (2 deg)
    off = {j: min(settle[j] - lim[j][0] - 2.0, lim[j][1] - settle[j] - 2.0, lim[j][1] - s[j][1] - 5.0)
           for j in lim}
    base_t = max(b["torso_abs"], 1e-6)
    targets = [
        ("F&F torso deflection >= 3x the baseline's", ff["torso_abs"] >= 3 * base_t,
         f"{ff['torso_abs']:.2f} vs {b['torso_abs']:.2f} deg ({ff['torso_abs'] / base_t:.1f}x)"),
        ("Eigen torso deflection >= 3x the baseline's", ei["torso_abs"] >= 3 * base_t,
         f"{ei['torso_abs']:.2f} vs {b['torso_abs']:.2f} deg ({ei['torso_abs'] / base_t:.1f}x)"),
        ("F&F and Eigen: both arms respond (> 1 deg each)",
         all(f["left_arm"] > 1 and f["right_arm"] > 1 for f in (ff, ei)),
         f"F&F L {ff['left_arm']:.2f} R {ff['right_arm']:.2f}, Eigen L {ei['left_arm']:.2f} "
         f"R {ei['right_arm']:.2f} deg"),
        ("F&F and Eigen: box held", all(f["sep_dev_cm"] <= args.grip_tolerance for f in (ff, ei)),
         f"{ff['sep_dev_cm']:.2f} / {ei['sep_dev_cm']:.2f} cm"),
        ("Eigen measurably different from F&F after the push (arm deviation or torso settling "
         "time differ by > 10 %)", _differs(ei["arm_sum"], ff["arm_sum"])
         or _differs(ei["damp_ms"], ff["damp_ms"]),
         f"arm sum {ei['arm_sum']:.2f} vs {ff['arm_sum']:.2f} deg, torso damped in "
         f"{ei['damp_ms']:.0f} vs {ff['damp_ms']:.0f} ms; the push's own share (no-push control "
         f"subtracted): torso {ei['push_torso']:+.2f} vs {ff['push_torso']:+.2f}, arm "
         f"{ei['push_arm']:.2f} vs {ff['push_arm']:.2f} deg"),
        ("SIL wrists rise (> 5 deg), swing > 5 deg short of the upper stop and settle > 2 deg "
         "off their stops", all(s[j][1] > s[j][0] + 5 and off[j] > 0 for j in lim),
         ", ".join(f"{j} {s[j][0]:+.0f} -> max {s[j][1]:+.0f}, settles {settle[j]:+.0f} "
                   f"(stops {lim[j][0]:+.0f}/{lim[j][1]:+.0f})" for j in lim)),
    ]
    same_gains = _gains(CONFIGS / "box_push_ff.yaml") == _gains(CONFIGS / "box_push_eigen.yaml")
    if (same_gains and abs(ei["push_torso"] - ff["push_torso"]) <= 0.1
            and abs(ei["push_arm"] - ff["push_arm"]) <= 0.1):
        print("note: the push's own share is the same under F&F and Eigen: both graphs simulate "
              "the estimated push with the same low-gain feedback, and eigenphysics projects the "
              "primary motion's torques only (not the push); Eigen differs by what its "
              "projection does to the motion the push meets")
    misses = 0
    print("targets:")
    for what, ok, val in targets:
        print(f"  [{'ok  ' if ok else 'MISS'}] {what}: {val}")
        misses += not ok

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(4, 1, sharex=True, figsize=(9, 11))
    for n, f in figs.items():
        names = f["names"]
        ax[0].plot(f["t"], f["d"][:, names.index("torso_pitch")], label=n)
        ax[1].plot(f["t"], f["d"][:, names.index("left_elbow_x")], label=f"{n} L elbow")
        ax[2].plot(f["t"], f["d"][:, names.index("left_shoulder_x")], label=f"{n} L shoulder")
    t, names, q, m = load_run(runs["sil"])
    for j in ("left_wrist_x", "right_wrist_x", "left_elbow_x", "right_elbow_x"):
        ax[3].plot(t, np.degrees(q[:, names.index(j)]), label=f"SIL {j}")
    for a, lab in zip(ax, ("torso pitch dev. [deg]", "left elbow dev. [deg]",
                           "left shoulder x dev. [deg]", "SIL passive joints [deg]")):
        a.axvspan(push.start, push.end, color="tab:red", alpha=0.1)
        a.set_ylabel(lab)
        a.grid(alpha=0.3)
        a.legend(fontsize=7, loc="upper right")
    ax[-1].set_xlabel("t [s]")
    ax[0].set_title("box-moving motion, fore/aft chest push: deviation from the primary motion")
    fig.tight_layout()
    png = out / "box_push.png"
    fig.savefig(png, dpi=110)
    print(f"plot: {png}")
    if misses:
        print(f"{misses} target(s) missed")
        return 1
    return 0


if __name__ == "__main__":
    from secact.blas import limit_blas_threads
    limit_blas_threads()  # as every secact command does
    sys.exit(main())
