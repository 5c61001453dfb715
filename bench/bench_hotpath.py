"""Benchmark of the plugin side of a tick: the simulator backends' wrappers, the technique stage,
the sources and the npz sink, and tennis_ff in lockstep. Not a test.

Part 1 builds the nodes of configs/tennis_ff.yaml the way ``secact run`` does (Runner.build_nodes
and each node's ``start``) and, per backend, times in a tight loop over the 4.2 s swing:

- ``tech sim step``: the technique's simulated robot driven exactly as the technique stage
  drives it each tick (generalized force, targets, feedforward, step, q, qd, tau_applied);
- ``emu sim step``: the emulator's robot as the emulator drives it (q, qd, targets,
  feedforward, step, tau_applied, qdd, saturated; friction, saturation and rotor inertia on);
- ``tech engine step`` / ``emu engine step``: the raw engine call alone on the same simulator
  (MuJoCo's ``mj_step1`` + ``mj_step2``; exudyn's ``SolveSteps`` with the backend's
  Newton-Jacobian callback, which it needs), and ``... wrapper``: the step less the engine,
  i.e. what the backend's Python costs per step (joint law, state, checks, outputs);
- ``technique tick``: the whole F&F node tick on decoded motion messages (its simulator step,
  its nominal-model feedforward and its messages);
- ``source tick`` and ``npz_sink tick`` (on decoded messages, as the bus delivers them).

Part 2 runs ``python -m secact run configs/tennis_ff.yaml`` (stability check included, as a user
does) with and without recording and on both backends, prints the realtime factor it reports,
and checks that two recorded runs give byte-identical logs.

    python bench/bench_hotpath.py [--backends exudyn mujoco] [--repeat 3] [--no-graphs]

Run it with another checkout's interpreter (its own editable install) to get that code's
figures: the graph and the robot come from the checkout that ``import secact`` resolves to.
Exit status 1 when a figure misses its target (the per-step and per-tick targets below are
this machine's; the lockstep ratios are the issue's targets for the whole hot path, printed for
reference and gated only with ``--gate-lockstep``).
"""
from __future__ import annotations

import argparse
import gc
import filecmp
import shutil
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import secact
from secact.graph import load_graph
from secact.host import Host
from secact.scheduler import Runner

ROOT = Path(secact.__file__).resolve().parent.parent  # the checkout whose code is measured
GRAPH = ROOT / "configs" / "tennis_ff.yaml"

#: CPU us per call on this 2-core machine (targets of the plugin side), from the figures after
#: the per-step wrappers were thinned (fast step path, preallocated scratch, the joint law
#: written straight into the engine, the known motion recognised without conversion), median
#: of 3 runs interleaved with the code before, at a load of ~5 (before -> after, exudyn /
#: MuJoCo): technique's step 37 / 22 -> 34 / 14, its wrapper 18 / 17 -> 14 / 9; emulator's step
#: 59 / 33 -> 51 / 26, its wrapper 39 / 29 -> 30 / 21 (friction, saturation and rotor inertia
#: on: the saturation prediction, the Coulomb linearisation and the friction torque are ~25
#: numpy operations that stay); F&F tick 56 / 48 -> 53 / 22 (exudyn: its engine step in the
#: swing costs ~40 us, twice the bench's); source 2.0 / 2.4 -> 1.4 / 1.3; npz sink 6.3 / 6.2 ->
#: 4.2 / 4.2. The targets leave ~20 % for this machine's drift. (Issue 18's goal for the
#: wrappers: <= 12 / 8 us.)
TARGETS = {"tech sim step": {"exudyn": 42.0, "mujoco": 18.0},
           "emu sim step": {"exudyn": 62.0, "mujoco": 32.0},
           "technique tick": {"exudyn": 64.0, "mujoco": 27.0},
           "source tick": {"exudyn": 2.5, "mujoco": 2.5},
           "npz_sink tick": {"exudyn": 5.0, "mujoco": 5.0},
           "tech wrapper": {"exudyn": 16.0, "mujoco": 11.0},
           "emu wrapper": {"exudyn": 36.0, "mujoco": 26.0}}
#: rows printed, in this order (the engine steps have no target: they are the floor)
ROWS = ("tech sim step", "tech engine step", "tech wrapper", "emu sim step", "emu engine step",
        "emu wrapper", "technique tick", "source tick", "npz_sink tick")
#: the sink over a 60 s run (60000 ticks): the longest garbage-collector pause it causes [ms]
SINK_GC_TARGET_MS = 5.0
SINK_LONG_TICKS = 60000
LOCKSTEP_TARGET = {"exudyn": 6.0, "mujoco": 10.0}  # x real time, recording on (whole hot path)


def _decoded(msg):
    """``msg`` as a reader gets it from the bus today (encode + decode)."""
    return type(msg).decode(msg.encode())


def _timed(fn, n: int) -> float:
    """us per call of ``fn(k)`` over ``k = 0 .. n-1``: the process CPU time of the whole loop
    divided by ``n``. CPU time, because this machine is shared (another process's time slice
    is not counted); the whole loop, because a median would hide the garbage collector's
    pauses, which per-tick allocations cause."""
    pt = time.process_time
    t0 = pt()
    for k in range(n):
        fn(k)
    return (pt() - t0) / n * 1e6


def _gc_timed(fn, n: int) -> tuple:
    """(:func:`_timed` of ``fn``, number of garbage collections during it, their total and their
    longest pause in ms), the pauses taken with ``gc.callbacks``."""
    pauses, t = [], [0.0]

    def cb(phase, info):
        if phase == "start":
            t[0] = time.perf_counter()
        else:
            pauses.append(time.perf_counter() - t[0])
    gc.collect()
    gc.callbacks.append(cb)
    try:
        us = _timed(fn, n)
    finally:
        gc.callbacks.remove(cb)
    return us, len(pauses), 1e3 * sum(pauses), 1e3 * max(pauses, default=0.0)


def engine_step(sim):
    """``fn(k)``: one raw engine step of ``sim`` with the commands it holds, no wrapper around
    it: MuJoCo's ``mj_step1`` + ``mj_step2``; exudyn's ``SolveSteps`` (its end time moved on
    by one step, as it needs; the backend's Newton-Jacobian callback runs inside, as it must).
    What a backend's ``step`` costs beyond this is its wrapper's overhead."""
    if hasattr(sim, "_solver"):  # exudyn
        solver, mbs, ss = sim._solver, sim._mbs, sim._ss
        it = solver.it
        t = [sim.time]

        def step(k):
            t1 = t[0] = t[0] + 1e-3
            it.endTime = t1  # (SolveSteps reads the settings' end time only when initialised)
            solver.SolveSteps(mbs, ss)
        return step
    import mujoco
    m, d = sim._m, sim._d
    s1, s2 = mujoco.mj_step1, mujoco.mj_step2

    def step(k):
        s1(m, d)
        s2(m, d)
    return step


def node_figures(backend: str) -> dict:
    """us per call of the per-tick pieces of tennis_ff's nodes on ``backend``."""
    host = Host()
    graph = load_graph(str(GRAPH), host.registry, [f"defaults.simulator={backend}"])
    with tempfile.TemporaryDirectory() as tmp:
        graph.nodes["log"].params["path"] = os.path.join(tmp, "log.npz")
        runner = Runner(graph, host.registry, record="")
        nodes = runner.build_nodes()
        for nd in nodes.values():
            nd.start()
        src, tech, emu, log = nodes["source"], nodes["technique"], nodes["emulator"], nodes["log"]
        T = runner.ticks
        motion = [_decoded(src.tick(k, {})["motion"]) for k in range(T)]
        traj = src.traj
        out = {}
        out["source tick"] = _timed(lambda k: src.tick(k, {}), T)

        # the technique's simulated robot, driven as the stage drives it (the samples taken
        # before the loop: only the simulator's own calls are timed)
        ts = tech.sim
        ts.set_state(traj.q[0], traj.qd[0])
        nom = tech.ctx.make_simulator(tech.nominal_overrides())
        samples = [traj.sample(k) for k in range(T)]
        ff = [nom.inverse_dynamics(*samples[k]) for k in range(T)]
        zero = np.zeros(tech.n)

        def tech_step(k):
            q, qd, _ = samples[k]
            ts.set_generalized_force(zero)
            ts.set_targets(q, qd)
            ts.set_feedforward(ff[k])
            ts.step(1e-3)
            ts.q, ts.qd, ts.tau_applied
        out["tech sim step"] = _timed(tech_step, T)
        out["tech engine step"] = _timed(engine_step(ts), T)

        # the emulator's robot, driven as the emulator drives it
        es = emu.sim

        def emu_step(k):
            es.q, es.qd
            q, qd, _ = samples[k]
            es.set_targets(q, qd)
            es.set_feedforward(ff[k])
            es.step(1e-3)
            es.tau_applied, es.qdd, es.saturated
        out["emu sim step"] = _timed(emu_step, T)
        out["emu engine step"] = _timed(engine_step(es), T)

        # the whole technique node tick (fresh node state: start again)
        tech.start()
        cmds = []

        def tech_tick(k):
            cmds.append(tech.tick(k, {"motion": motion[k], "external": None}))
        out["technique tick"] = _timed(tech_tick, T)

        states = [_decoded(emu.tick(k, {"command": None})["state"]) for k in range(T)]
        commands = [_decoded(c["command"]) for c in cmds]
        out["npz_sink tick"] = _timed(
            lambda k: log.tick(k, {"motion": motion[k], "state": states[k], "command": commands[k],
                                   "external": None}), T)
        # a 60 s run's worth of ticks (the messages reused): what the rows cost the collector
        log.start()

        def long_tick(k):
            i = k % T
            m, st, c = motion[i], states[i], commands[i]
            m.tick = st.tick = c.tick = k
            log.tick(k, {"motion": m, "state": st, "command": c, "external": None})
        out["sink_gc"] = _gc_timed(long_tick, SINK_LONG_TICKS)
        for name in reversed(list(nodes)):
            nodes[name].stop()
    return out


def run_graph(record: Path | None, backend: str, tmp: Path) -> tuple:
    """``python -m secact run`` of tennis_ff, recording to ``record`` (None: ``--no-record``);
    (its realtime factor, the CPU seconds the whole command used: imports, check and run). The paths given to the run are the same every time (they are part of
    the graph description the log starts with), so logs of two runs can be compared byte for
    byte."""
    summ = tmp / "summary.json"
    rec = ["--no-record"] if record is None else ["--record", str(tmp / "run.lcmlog")]
    args = [sys.executable, "-m", "secact", "run", str(GRAPH), "--no-progress",
            "--set", f"defaults.simulator={backend}", "--summary-json", str(summ),
            "--set", f"nodes.log.params.path={tmp / 'log.npz'}"] + rec
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    r = subprocess.run(args, capture_output=True, text=True, env=env)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if r.returncode != 0:
        raise SystemExit(f"tennis_ff on {backend} failed (exit {r.returncode}):\n{r.stdout}{r.stderr}")
    if record is not None:
        os.replace(tmp / "run.lcmlog", record)
    return json.loads(summ.read_text())["realtime_factor"], cpu


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--backends", nargs="+", default=["exudyn", "mujoco"])
    ap.add_argument("--repeat", type=int, default=3,
                    help="node loops and graph runs per backend; the best figure is reported "
                         "(this machine is shared and noisy)")
    ap.add_argument("--no-graphs", action="store_true", help="skip the lockstep runs")
    ap.add_argument("--keep-logs", metavar="DIR",
                    help="copy one recorded log per backend here (to compare two checkouts' logs)")
    ap.add_argument("--compare-logs", metavar="DIR",
                    help="compare the recorded logs event by event with those another checkout "
                         "kept with --keep-logs (the graph description, which names the file's "
                         "path, left out); a difference is a miss")
    ap.add_argument("--gate-lockstep", action="store_true",
                    help="also fail on a lockstep ratio below the issue's target")
    a = ap.parse_args()
    miss = []
    print(f"code under test: {ROOT}")
    print(f"1. per-tick pieces of {GRAPH.name}'s nodes, CPU us per call over the 4.2 s swing "
          f"(garbage collection included; best of {a.repeat})")
    figs = {}
    for be in a.backends:
        best = {}
        for _ in range(max(a.repeat, 1)):
            for key, v in node_figures(be).items():
                if key == "sink_gc":  # (us, collections, total ms, longest ms): the best run
                    best[key] = min(v, best.get(key, (np.inf,) * 4), key=lambda x: x[3])
                else:
                    best[key] = min(v, best.get(key, np.inf))
        figs[be] = best
    for be in a.backends:  # the wrappers' overhead: the best step less the best engine step
        for who in ("tech", "emu"):
            figs[be][f"{who} wrapper"] = figs[be][f"{who} sim step"] - figs[be][f"{who} engine step"]
    print(f"{'piece':<18}" + "".join(f" {be + ' us':>10} {'target':>7}" for be in a.backends))
    for key in ROWS:
        line = f"{key:<18}"
        for be in a.backends:
            v, t = figs[be][key], TARGETS.get(key, {}).get(be)
            ok = t is None or v <= t
            miss += [] if ok else [f"{key} on {be}: {v:.1f} us > {t:g} us"]
            line += f" {v:>10.1f} {'' if t is None else '<=' + format(t, 'g'):>7}{'' if ok else ' MISS'}"
        print(line)
    for be in a.backends:
        us, ncol, tot, worst = figs[be]["sink_gc"]
        ok = worst <= SINK_GC_TARGET_MS
        miss += [] if ok else [f"npz_sink GC pause on {be}: {worst:.1f} ms > {SINK_GC_TARGET_MS:g} ms"]
        print(f"npz_sink over {SINK_LONG_TICKS} ticks ({be}): {us:.1f} us per tick, {ncol} garbage "
              f"collections, {tot:.0f} ms in total, longest {worst:.1f} ms (target <= "
              f"{SINK_GC_TARGET_MS:g} ms){'' if ok else ' MISS'}")
    if a.no_graphs:
        return _verdict(miss)
    print(f"\n2. `secact run {GRAPH.relative_to(ROOT)}` (lockstep, stability check included): "
          f"realtime factor as printed (wall clock: shared machine, load "
          f"{os.getloadavg()[0]:.1f}) and CPU seconds of the whole command, best of {a.repeat}")
    with tempfile.TemporaryDirectory() as tmpd:
        tmp = Path(tmpd)
        for be in a.backends:
            best_nr = best_r = 0.0
            cpu_nr = cpu_r = np.inf
            for i in range(max(a.repeat, 1)):
                f, c = run_graph(None, be, tmp)
                best_nr, cpu_nr = max(best_nr, f), min(cpu_nr, c)
                f, c = run_graph(tmp / f"{be}_{i}.lcmlog", be, tmp)
                best_r, cpu_r = max(best_r, f), min(cpu_r, c)
            logs = [tmp / f"{be}_{i}.lcmlog" for i in range(max(a.repeat, 1))]
            same = all(filecmp.cmp(logs[0], p, shallow=False) for p in logs[1:])
            t = LOCKSTEP_TARGET[be]
            print(f"{be:<8} --no-record {best_nr:5.2f}x ({cpu_nr:4.2f} s CPU)   recording {best_r:5.2f}x "
                  f"({cpu_r:4.2f} s CPU)   issue target >= {t:g}x with recording;   logs "
                  f"byte-identical run to run: {'yes' if same else 'NO'}")
            if a.keep_logs:
                os.makedirs(a.keep_logs, exist_ok=True)
                shutil.copy(logs[0], Path(a.keep_logs) / f"tennis_ff_{be}.lcmlog")
            if a.compare_logs:
                other = Path(a.compare_logs) / f"tennis_ff_{be}.lcmlog"
                n, diff = _compare_events(logs[0], other)
                print(f"{'':<8} events identical to {other}: "
                      + ("yes" if diff == 0 else f"NO ({diff} of {n} differ)"))
                if diff:
                    miss.append(f"{be}: log differs from {other} in {diff} events")
            if not same:
                miss.append(f"{be}: recorded lockstep logs differ between runs")
            if a.gate_lockstep and best_r < t:
                miss.append(f"{be}: lockstep {best_r:.2f}x < {t:g}x")
    return _verdict(miss)


def _compare_events(a: Path, b: Path) -> tuple:
    """(events compared, events that differ) of two LCM logs, leaving out the graph
    description (it names the graph file's path, which differs between checkouts)."""
    import lcm
    from secact.scheduler import GRAPH_CHANNEL

    def events(p):
        return [(e.timestamp, e.channel, e.data) for e in lcm.EventLog(str(p), "r")
                if not e.channel.endswith(GRAPH_CHANNEL)]
    ea, eb = events(a), events(b)
    return max(len(ea), len(eb)), sum(x != y for x, y in zip(ea, eb)) + abs(len(ea) - len(eb))


def _verdict(miss: list) -> int:
    for m in miss:
        print(f"MISS: {m}")
    print("all targets met" if not miss else f"{len(miss)} target(s) missed")
    return 1 if miss else 0


if __name__ == "__main__":
    from secact.blas import limit_blas_threads
    limit_blas_threads()  # as every secact command does
    sys.exit(main())
