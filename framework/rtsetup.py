"""What a real-time run asks of the operating system, and what it reports it got.

Each request is optional and never required: a run goes on without it and says so at start.

- **Real-time scheduling** (``clock.priority``: 1-99, ``SCHED_FIFO``): the loop is not preempted
  by ordinary processes. Needs root or ``CAP_SYS_NICE`` (or an ``rtprio`` limit in
  ``/etc/security/limits.conf``). Linux's RT throttling (``/proc/sys/kernel/sched_rt_runtime_us``)
  still leaves ordinary processes 5 % of each CPU, so a runaway loop cannot lock up the machine.
- **CPU affinity** (``clock.cpus``: a list of CPU numbers): keeps the loop on chosen cores (pair
  it with ``isolcpus``/``nohz_full`` on a robot PC).
- **Memory locking** (``clock.lock_memory``): ``mlockall`` so that no page of the process is
  swapped out or faulted in mid-loop. Needs ``CAP_IPC_LOCK`` or a large ``RLIMIT_MEMLOCK``.
- **Timer slack** of 1 ns (``prctl``, always; granted to everyone): the kernel would otherwise
  coalesce a sleep's wake-up by up to 50 us.
- **One BLAS thread** (always, unless the environment sets a count; :mod:`secact.blas`): idle
  OpenBLAS workers busy-wait on the CPUs the loop needs.
- **Garbage collection**: objects alive at start are frozen out of the collector
  (``gc.freeze``) and automatic collection is off while the loop runs (the hot paths allocate
  little; what they do allocate is freed by reference counting). :func:`gc_paused` restores it.
"""
from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import gc
import os
from dataclasses import dataclass, field
from pathlib import Path

from .blas import limit_blas_threads

_PR_SET_TIMERSLACK = 29
_MCL_CURRENT, _MCL_FUTURE = 1, 2


@dataclass
class RealtimeRequest:
    """What the graph's ``clock`` section asks for."""

    priority: int | None = None
    cpus: list[int] | None = None
    lock_memory: bool = False
    #: CPUs for the helper processes; None: the ones ``cpus`` leaves
    helper_cpus: list[int] | None = None

    @classmethod
    def from_clock(cls, clock: dict) -> "RealtimeRequest":
        """The request of a graph's ``clock`` mapping."""
        return cls(clock.get("priority"), clock.get("cpus"), bool(clock.get("lock_memory", False)),
                   clock.get("helper_cpus"))


@dataclass
class RealtimeReport:
    """What was granted and refused, as lines for the start of a run."""

    granted: list[str] = field(default_factory=list)
    refused: list[str] = field(default_factory=list)
    #: facts about the machine that bound what the loop can hold (the kernel's preemption)
    notes: list[str] = field(default_factory=list)

    def lines(self) -> list[str]:
        """One line of what was granted, one per refusal with its fix, one per note."""
        out = ["realtime: " + (", ".join(self.granted) if self.granted else "no OS support asked")]
        out += [f"realtime: not granted: {r}" for r in self.refused]
        out += [f"realtime: {n}" for n in self.notes]
        return out


def _libc():
    name = ctypes.util.find_library("c")
    return ctypes.CDLL(name, use_errno=True) if name else None


def apply(request: RealtimeRequest, companions: dict[str, int] | None = None) -> RealtimeReport:
    """Ask the OS for what ``request`` names; report what it granted and refused (never raise).

    ``companions`` (name -> pid) are this process's helper processes (the recorder's writer):
    they are moved to ``request.helper_cpus``, or with ``request.cpus`` alone to the CPUs the
    loop does not use, because under a kernel without full preemption a helper's system call
    (a write to disk) on the loop's CPU delays the loop's wake-up until it returns. Two loops
    that split the machine's CPUs name where their helpers go: e.g. the robot side's CPU kept
    free of the technique side's writer with ``helper_cpus`` on the technique side."""
    report = RealtimeReport()
    libc = _libc()
    if libc is not None and libc.prctl(_PR_SET_TIMERSLACK, 1, 0, 0, 0) == 0:
        report.granted.append("timer slack 1 ns")
    # (a library caller's process too, not only a `secact` command's: idle BLAS workers spin)
    report.granted.append(limit_blas_threads())
    if request.cpus:
        try:
            allowed = os.sched_getaffinity(0)
            os.sched_setaffinity(0, set(request.cpus))
            report.granted.append(f"CPUs {sorted(os.sched_getaffinity(0))}")
            if not request.helper_cpus:
                _keep_off(companions or {}, allowed - set(request.cpus), report)
        except (OSError, AttributeError) as exc:
            report.refused.append(f"CPU affinity {request.cpus} ({exc}); check the CPU numbers "
                                  f"against os.cpu_count() = {os.cpu_count()}")
    if request.helper_cpus:
        _keep_off(companions or {}, set(request.helper_cpus), report)
    if request.priority:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(int(request.priority)))
            report.granted.append(f"SCHED_FIFO priority {request.priority}")
        except (OSError, AttributeError) as exc:
            report.refused.append(f"SCHED_FIFO priority {request.priority} ({exc}); run as root, "
                                  f"give the interpreter CAP_SYS_NICE (setcap cap_sys_nice+ep), "
                                  f"or set an rtprio limit in /etc/security/limits.conf")
    # every realtime run says it (the README's "Preparing the robot PC"): without a priority
    # the wake-up waits on the kernel's preemption model as much
    report.notes.append(kernel_preemption())
    if request.lock_memory:
        if libc is not None and libc.mlockall(_MCL_CURRENT | _MCL_FUTURE) == 0:
            report.granted.append("memory locked")
        else:
            err = ctypes.get_errno() if libc is not None else 0
            report.refused.append(f"mlockall ({os.strerror(err) if err else 'no libc'}); needs "
                                  f"CAP_IPC_LOCK or a larger memlock limit (ulimit -l)")
    return report


def _keep_off(companions: dict[str, int], others: set, report: RealtimeReport) -> None:
    """Move each companion process to ``others`` (the CPUs left to it); a note when there are
    none (every CPU is the loop's) or the OS refuses."""
    for name, pid in companions.items():
        if not others:
            report.notes.append(f"{name} shares the loop's CPUs (no other CPU is allowed)")
            continue
        try:
            os.sched_setaffinity(pid, others)
            report.granted.append(f"{name} on CPUs {sorted(others)}")
        except OSError as exc:
            report.refused.append(f"moving the {name} (pid {pid}) to CPUs {sorted(others)} "
                                  f"({exc}); check the CPU numbers against os.cpu_count() = "
                                  f"{os.cpu_count()}")


def kernel_preemption() -> str:
    """The kernel's preemption model as text, with what it means for a real-time loop.

    Read from ``/sys/kernel/debug/sched/preempt`` (the current model of a PREEMPT_DYNAMIC kernel,
    when debugfs is readable), else ``preempt=`` on the kernel command line or the build's
    configuration (``/proc/config.gz``), else the kernel's version string. Under ``none`` or
    ``voluntary`` a woken real-time task can wait for another task's system call to finish on
    its CPU, milliseconds on a busy machine; ``full`` and ``PREEMPT_RT`` preempt it at once."""
    version = _kernel_version()
    model = None
    text = _read("/sys/kernel/debug/sched/preempt")
    if text:
        model = next((w.strip("()") for w in text.split() if w.startswith("(")), None)
    if "PREEMPT_RT" in version:
        return "kernel preemption PREEMPT_RT"
    if model is None:
        model = _preempt_from_boot()
    if model is None and "PREEMPT" in version.split():
        model = "full"
    if model is None:
        return "kernel preemption unknown (a dynamic kernel without debugfs or config.gz)"
    if model in ("none", "voluntary"):
        return (f"kernel preemption '{model}': another task's system call on this CPU can "
                f"delay a wake-up by milliseconds (boot with preempt=full, use a PREEMPT_RT "
                f"kernel, or keep the loop's CPU free with isolcpus)")
    return f"kernel preemption '{model}'"


def _kernel_version() -> str:
    """``uname -v``: the kernel's build string (names PREEMPT, PREEMPT_DYNAMIC, PREEMPT_RT)."""
    return os.uname().version


def _read(path: str) -> str | None:
    """A kernel file's text (``.gz`` decompressed), or None when it cannot be read."""
    import gzip
    try:
        if path.endswith(".gz"):
            with gzip.open(path, "rt") as fh:
                return fh.read()
        return Path(path).read_text()
    except OSError:
        return None


def _preempt_from_boot() -> str | None:
    """A PREEMPT_DYNAMIC kernel's model when debugfs is not readable: ``preempt=`` on the kernel
    command line, else the build's default from ``/proc/config.gz``."""
    for word in (_read("/proc/cmdline") or "").split():
        if word.startswith("preempt="):
            return word.split("=", 1)[1]
    config = _read("/proc/config.gz")
    if not config:
        return None
    for option, model in (("CONFIG_PREEMPT_NONE=y", "none"),
                          ("CONFIG_PREEMPT_VOLUNTARY=y", "voluntary"),
                          ("CONFIG_PREEMPT=y", "full"), ("CONFIG_PREEMPT_LAZY=y", "lazy")):
        if option in config:
            return model
    return None


def current_policy() -> str:
    """The scheduling policy and priority of this process, as text."""
    try:
        pol = os.sched_getscheduler(0)
        prio = os.sched_getparam(0).sched_priority
    except (OSError, AttributeError):
        return "unknown"
    names = {os.SCHED_OTHER: "SCHED_OTHER", os.SCHED_FIFO: "SCHED_FIFO", os.SCHED_RR: "SCHED_RR"}
    return f"{names.get(pol, pol)} {prio}"


def restore_normal_scheduling() -> None:
    """Back to SCHED_OTHER (after the loop: stopping and writing files need no priority)."""
    with contextlib.suppress(OSError, AttributeError):
        if os.sched_getscheduler(0) != os.SCHED_OTHER:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))


@contextlib.contextmanager
def gc_paused(generation: int | None = None):
    """No automatic garbage collection inside: what is alive now is frozen out of the collector
    after one collection (of generations up to ``generation``; None: all), and the collector is
    back after."""
    was_enabled = gc.isenabled()
    gc.collect() if generation is None else gc.collect(generation)
    gc.freeze()
    gc.disable()
    try:
        yield
    finally:
        gc.unfreeze()
        if was_enabled:
            gc.enable()


__all__ = ["RealtimeReport", "RealtimeRequest", "apply", "current_policy", "gc_paused",
           "restore_normal_scheduling"]
