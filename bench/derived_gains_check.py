"""Do the gains derived for a bare URDF pass secact's own stability check?

For each URDF (the repository's test robots by default, or the paths given), a graph that holds
the robot at its reference pose behind the robot driver and the emulator is written with the
URDF as its robot (no hardware data: kp, kd and acceleration limits derived by
``secact.model.derive``), and ``secact check`` is run on it as ``secact run`` would. Prints one
line per robot with the check's verdict and exits 1 if any fails.

    python bench/derived_gains_check.py [URDF ...]
"""
from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "robots"))
from graphs import write_graph  # noqa: E402

DEFAULT = [ROOT / "tests" / "robots" / "dual_arm.urdf", ROOT / "tests" / "robots" / "humanoid29.urdf",
           ROOT / "tests" / "robots" / "plain_arm.urdf", ROOT / "tests" / "urdf" / "arm7.urdf"]


def check(urdf: Path, folder: Path) -> tuple[bool, str]:
    """(passed, the check's verdict line) for a hold graph on ``urdf``."""
    graph = write_graph(folder / f"{urdf.stem}.yaml", urdf, {"type": "hold", "params": {}},
                        duration=0.1)
    done = subprocess.run([sys.executable, "-m", "secact", "check", str(graph)],
                          capture_output=True, text=True)
    lines = [l for l in (done.stdout + done.stderr).splitlines()
             if l.startswith("stability check")]
    return done.returncode == 0, (lines[-1] if lines else done.stderr.strip().splitlines()[-1])


def main(argv: list[str]) -> int:
    urdfs = [Path(a).resolve() for a in argv] or DEFAULT
    failed = 0
    with tempfile.TemporaryDirectory() as d:
        for urdf in urdfs:
            ok, line = check(urdf, Path(d))
            failed += not ok
            print(f"{'PASS' if ok else 'FAIL'}  {urdf.name:28s} {line[:160]}", flush=True)
    print(f"{len(urdfs) - failed} of {len(urdfs)} bare URDFs pass the check with derived gains; "
          f"target: all")
    return 1 if failed else 0


if __name__ == "__main__":
    from secact.blas import limit_blas_threads
    limit_blas_threads()  # as every secact command does
    sys.exit(main(sys.argv[1:]))
