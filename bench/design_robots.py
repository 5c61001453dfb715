"""`secact design` on the two test robots of other shapes than SIMON (tests/robots): a dual-arm
robot on a fixed torso with mimic grippers (keyframed wave), and a 29-DOF fixed-base humanoid
with a recorded-style clip (matrix NPZ, floating-base prefix, a renamed joint). For each robot:
the design's graphs are written to out/design_<robot>/, each is run the way `secact run` does
(check first), and the bench prints, per technique, the check verdict, the primary RMS and the
secondary motion (peak to peak of the measured position minus the primary motion) on the
DOFs the design chose beside the baseline's; exit 1 on a miss.

    python bench/design_robots.py                    # amplification 1,2 (faster)
    python bench/design_robots.py --amplification 1,2,3,4,6,8,12,16   # more of the ladder (slower)
"""
from __future__ import annotations

import argparse
import contextlib
import io
import json
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
ROBOTS = REPO / "tests" / "robots"


def robots(out: Path) -> list:
    """(label, robot file, motion file, motion params) of each test robot."""
    sys.path.insert(0, str(ROBOTS))
    from clips import CLIP_RENAMED, write_humanoid_clip
    clip = write_humanoid_clip(out / "humanoid_clip.npz")
    return [("dual_arm", ROBOTS / "dual_arm.yaml", ROBOTS / "dual_arm_wave.yaml", {}),
            ("humanoid29", ROBOTS / "humanoid29.yaml", Path(clip),
             {"names": {v: k for k, v in CLIP_RENAMED.items()}})]


def run(graph: Path, npz: Path) -> tuple:
    """Run a graph as `secact run` does; (exit code, output)."""
    from secact.cli import main
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["run", str(graph), "--no-progress", "--no-record", "--set",
                     f"nodes.log.params.path={npz}"])
    return code, out.getvalue() + err.getvalue()


def main(argv=None) -> int:
    """Design, run and judge the graphs of every test robot."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(REPO / "out"))
    ap.add_argument("--amplification", default="1,2")
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    from secact.cli import main as secact
    misses = []

    def target(ok, what, value):
        print(f"  [{'ok  ' if ok else 'MISS'}] {what}: {value}")
        if not ok:
            misses.append(what)

    for label, robot, motion, mp in robots(out):
        d = out / f"design_{label}"
        args = ["design", str(robot), str(motion), "--name", label, "-o", str(d),
                "--amplification", a.amplification]
        for k, v in mp.items():
            args += ["--motion-param", f"{k}={json.dumps(v)}"]
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            code = secact(args)
        text = buf.getvalue()
        print(f"== {label}: secact design exit {code}")
        print("\n".join(ln for ln in text.splitlines() if "DOFs" in ln or "passive set" in ln
                        or " -- " in ln or "no secondary gains" in ln or "no design" in ln
                        or ln.strip().startswith(("at x", "chosen", "feedforward:", "eigen split",
                                                  "damping:"))))
        info = json.loads((d / f"{label}_design.json").read_text())
        judged, primary = info["judged"], info["primary"]
        res = {}
        for tech in ("baseline", "sil", "ff", "eigen"):
            g = d / f"{label}_{tech}.yaml"
            if not g.exists():
                target(False, f"{label} {tech}: graph written", "none")
                continue
            npz = d / f"{tech}.npz"
            c, log = run(g, npz)
            target(c == 0, f"{label} {tech}: passes the check and runs", f"exit {c}")
            if c != 0:
                continue
            z = np.load(npz)
            names = list(z["state_names"])
            q = z["state_q"]
            mn = list(z["motion_names"])
            mt, st = z["motion_tick"], z["state_tick"]
            mq = z["motion_q"][np.searchsorted(mt, st).clip(0, len(mt) - 1)]
            err = np.stack([q[:, names.index(j)] - mq[:, mn.index(j)] for j in primary], axis=1)
            res[tech] = (float(np.sqrt(np.mean(err ** 2))),
                         {j: float(np.degrees(np.ptp(q[:, names.index(j)] - mq[:, mn.index(j)])))
                          for j in judged})
        base = res.get("baseline", (0, {j: 0.0 for j in judged}))[1]
        for tech, (rms, pp) in res.items():
            j = max(pp, key=pp.get)
            print(f"  {tech:<8} primary RMS {rms:.4f} rad; most-moving chosen DOF {j} "
                  f"{pp[j]:.2f} deg p-p off the primary (baseline {base[j]:.3f})")
            target(rms <= info["bound"], f"{label} {tech}: primary RMS <= {info['bound']:g} rad",
                   f"{rms:.4f}")
            if tech != "baseline":
                target(pp[j] > max(10 * base[j], 0.5), f"{label} {tech}: secondary motion on the "
                       f"DOFs the design chose (> 0.5 deg and 10x the baseline)", f"{j} {pp[j]:.2f} deg")
    if misses:
        print(f"{len(misses)} target(s) missed")
        return 1
    return 0


if __name__ == "__main__":
    from secact.blas import limit_blas_threads
    limit_blas_threads()  # as every secact command does
    sys.exit(main())
