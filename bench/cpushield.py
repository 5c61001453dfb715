"""A CPU shield for a benchmark run, as a lab prepares a robot PC (what ``cset shield`` does).

Every task that can move goes to a ``system`` cpuset without the shielded CPU; the real-time
process is put in a ``shield`` cpuset that has the CPU to itself. On a kernel whose preemption
model is ``none`` (see ``secact.rtsetup.kernel_preemption``) this is what keeps another task's
long system call from delaying the loop's wake-up. Needs root and the cgroup-v1 cpuset
controller at ``/sys/fs/cgroup/cpuset``; everything is moved back when the block ends, also on
an error. A robot PC would use ``isolcpus=`` / ``nohz_full=`` on the kernel command line instead.

    with shield(1) as enter:
        subprocess.Popen(cmd, preexec_fn=enter)   # the child runs alone on CPU 1
"""
from __future__ import annotations

import contextlib
import os
from pathlib import Path
from typing import Callable, Iterator

ROOT = Path("/sys/fs/cgroup/cpuset")


def available() -> str | None:
    """Why a shield cannot be made here, or None if it can."""
    if os.geteuid() != 0:
        return "needs root"
    if not (ROOT / "tasks").exists():
        return f"no cgroup-v1 cpuset controller at {ROOT}"
    if (os.cpu_count() or 1) < 2:
        return "needs at least two CPUs"
    return None


def _write(path: Path, value: str) -> bool:
    try:
        path.write_text(value)
        return True
    except OSError:  # kernel threads and exiting tasks cannot move: leave them
        return False


def _move_all(src: Path, dst: Path) -> int:
    moved = 0
    for pid in (src / "tasks").read_text().split():
        moved += _write(dst / "tasks", pid)
    return moved


@contextlib.contextmanager
def shield(cpu: int) -> Iterator[Callable[[], None]]:
    """Shield ``cpu``; yields a function that puts the calling process into the shield (use it
    as ``preexec_fn``)."""
    why = available()
    if why:
        raise RuntimeError(f"cannot shield CPU {cpu}: {why}")
    others = ",".join(str(c) for c in range(os.cpu_count() or 1) if c != cpu)
    mems = (ROOT / "cpuset.mems").read_text().strip()
    system, rt = ROOT / "secact_system", ROOT / "secact_shield"
    for d, cpus in ((system, others), (rt, str(cpu))):
        d.mkdir(exist_ok=True)
        (d / "cpuset.cpus").write_text(cpus)
        (d / "cpuset.mems").write_text(mems)
    try:
        _move_all(ROOT, system)

        def enter() -> None:
            (rt / "tasks").write_text(str(os.getpid()))
        yield enter
    finally:
        for d in (system, rt):
            if d.exists():
                _move_all(d, ROOT)
        for d in (rt, system):
            with contextlib.suppress(OSError):
                d.rmdir()
