"""The robot path's safety figures, measured:

1. bad inputs tried / one-line errors / tracebacks / hangs / impossible robots accepted (the
   corpus of tests/corpus/make_corpus.py, run in this process as ``secact`` runs them);
2. hostile packets sent to a running split graph (driver + emulator in one process, a command
   source in another, udpm ttl 0) / crashes / commands beyond a limit / rogue commands followed;
3. the command source killed mid-motion: kill -> hold latency and distance moved, restart ->
   followed latency;
4. HMAC cost per message.

Targets: 0 tracebacks, 0 hangs, 0 impossible robots accepted, 0 crashes, 0 commands beyond a
limit, 0 rogue commands followed, hold within one watchdog period plus one tick, a restarted
source followed within 100 ms of its first message, HMAC sign + verify <= 10 % of a tick.
Exits non-zero on a miss.
"""
from __future__ import annotations

import os
import re
import signal
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(REPO / "tests"), str(REPO / "tests" / "corpus"), str(REPO / "bench")]

import make_corpus  # noqa: E402
import safety_split as split  # noqa: E402
from bench_hmac import measure as hmac_cost  # noqa: E402

ROBOT_KINDS = ("robot", "urdf")


def corpus_figures(folder: Path) -> dict:
    """Run every corpus case; tally the outcomes."""
    cases = make_corpus.write(folder)
    f = {"tried": len(cases), "one_line": 0, "tracebacks": 0, "hangs": 0, "wrong": 0,
         "robots_accepted": 0, "robots": 0}
    for c in cases:
        o = make_corpus.run_case(c, folder)
        f["tracebacks"] += o.traceback
        f["hangs"] += o.hung
        why = make_corpus.check(c, o)
        if why is None:
            f["one_line"] += 1
        else:
            f["wrong"] += 1
            print(f"  corpus case {c['id']}: {why}")
        if c["id"].split("_")[0] in ROBOT_KINDS:
            f["robots"] += 1
            f["robots_accepted"] += o.code == 0
    return f


def fuzz_figures(folder: Path) -> dict:
    """The hostile-packet run (as tests/test_safety_fuzz.py)."""
    from secact.model import load_robot
    from secact.plugins.hw_robot.hostile import (HostileSender, decode_log, genuine_states,
                                                 limit_violations)
    model = load_robot(split.ROBOT)
    j = model.joint_names.index("left_elbow_x")
    prefix = f"safety_report_fuzz_{os.getpid()}/"
    graph = split.write_graph(folder, split.graph_data(duration=9.0, watchdog_s=0.1))
    robot = split.start(graph, ["driver", "emulator"], prefix, folder / "fuzz_robot.lcmlog",
                        summary=folder / "fuzz.json")
    source = split.start(graph, ["source"], prefix, folder / "fuzz_source.lcmlog", duration=12)
    try:
        if not split.wait_for(prefix, ["ROBOT_COMMAND", "TECH_COMMAND"]):
            raise RuntimeError("the split graph did not start")
        if not split.wait_following(prefix, model.joint_names.index("torso_yaw")):
            raise RuntimeError("the driver does not follow the source")
        rogue = np.zeros(model.dof)
        rogue[j] = 1.0
        sender = HostileSender(split.UDPM_URL, prefix, model.joint_names,
                               ["TECH_COMMAND", "TECH_COMMAND", "ROBOT_COMMAND"], rogue,
                               noise_channels=["ROBOT_STATE"])
        sent = sender.send(12_000, duration_s=4.0)
        out, err = robot.communicate(timeout=180)
    finally:
        for p in (robot, source):
            if p.poll() is None:
                p.kill()
    cmds = decode_log(folder / "fuzz_robot.lcmlog", prefix, "ROBOT_COMMAND")
    bad = limit_violations(cmds, model, 1e-3)
    q = np.array([m.q for m in cmds if m.n])
    meas = genuine_states(folder / "fuzz_robot.lcmlog", prefix)
    # exit 1 with the bus's fault alone is the rogue's ROBOT_COMMANDs dropped (another writer
    # on a channel the robot side writes): what must happen; any other fault is a crash
    summary = split.summary(folder / "fuzz.json") if (folder / "fuzz.json").exists() else {}
    faults = set(summary.get("faults", {}))
    crashed = ("Traceback" in err or robot.returncode not in (0, 1)
               or (robot.returncode == 1 and bool(faults - {"bus"})))
    c = summary.get("counters", {}) if not crashed else {}
    return {"sent": sum(sent.values()), "by_kind": dict(sent), "crashes": int(crashed),
            "beyond_limits": int(sum(bad.values())), "violations": dict(bad),
            "rogue_followed": int(np.abs(q[:, j]).max() > 1e-3) + int(
                np.abs(meas[:, j]).max() > 0.01),
            "driver_refused": {k: v for k, v in c.get("driver", {}).items()
                               if k in ("foreign_session", "replayed", "malformed",
                                        "nan_rejected", "out_of_range")},
            "robot_refused": {k: v for k, v in c.get("emulator", {}).items()
                              if k in ("foreign_session", "replayed", "bad_command",
                                       "clamped_position")},
            "bus_dropped": dict(summary.get("foreign_messages", {})),
            "stderr": err[-1500:] if crashed else ""}


def kill_figures(folder: Path) -> dict:
    """Kill the source mid-motion, restart it; latencies from the logs (one wall clock)."""
    from secact.plugins.hw_robot.hostile import decode_log, genuine_states
    prefix = f"safety_report_kill_{os.getpid()}/"
    graph = split.write_graph(folder, split.graph_data(duration=8.0, amplitude=0.5))
    robot = split.start(graph, ["driver", "emulator"], prefix, folder / "kill_robot.lcmlog",
                        summary=folder / "kill.json")
    first = split.start(graph, ["source"], prefix, folder / "kill_a.lcmlog", duration=30)
    second = split.start(graph, ["source"], prefix, folder / "kill_b.lcmlog", duration=30,
                         gated=True)
    listener = split.Listener(prefix, "TECH_COMMAND")
    try:
        if not split.wait_for(prefix, ["ROBOT_COMMAND", "TECH_COMMAND"]):
            raise RuntimeError("the split graph did not start")
        time.sleep(1.0)   # the source's sine (from its own start) at its fastest
        first.send_signal(signal.SIGKILL)
        first.wait(timeout=10)
        time.sleep(1.0)
        split.go(second)
        robot.communicate(timeout=180)
    finally:
        for p in (robot, first, second):
            if p is not None and p.poll() is None:
                p.kill()
        listener.stop()
    (_, _, t_kill), (_, t_restart, _) = listener.sessions()[:2]
    cmds = [m for m in decode_log(folder / "kill_robot.lcmlog", prefix, "ROBOT_COMMAND") if m.n]
    t = np.array([m.utime for m in cmds])
    q = np.array([m.q for m in cmds])
    speed = np.abs(np.array([m.qd for m in cmds])).max(axis=1)
    # (A command is stamped at its tick's start, before the bus is read: the answer to the
    # restart's first message may carry a time up to a tick before it.)
    waiting = np.flatnonzero((t < t_restart - 2000) & (speed > 0))
    rest = waiting[-1] + 1
    i_kill = np.flatnonzero(t <= t_kill)[-1]
    moving_again = np.flatnonzero((t > t_restart) & (speed > 0))
    s = split.summary(folder / "kill.json")
    lat = [float(x) for x in re.findall(r"held the robot ([\d.]+) ms",
                                        "\n".join(s["summaries"].get("driver", [])))]
    states = genuine_states(folder / "kill_robot.lcmlog", prefix)
    return {"hold_latency_ms": lat[0] if lat else float("nan"),
            "watchdog_ms": 20.0, "speed_at_kill": float(speed[i_kill]),
            "stop_ms": (t[rest] - t_kill) / 1e3,
            "distance_cmd_rad": float(np.abs(q[rest] - q[i_kill]).max()),
            "distance_meas_rad": float(np.ptp(states[-3000:], axis=0).max()) if len(states)
            else float("nan"),
            "restart_followed_ms": (t[moving_again[0]] - t_restart) / 1e3
            if len(moving_again) else float("inf"),
            "handover": s["counters"]["driver"].get("session_handover", 0),
            "late_ticks": s.get("late_ticks", 0)}


def main() -> int:
    """Measure, print, judge."""
    ok = True
    with tempfile.TemporaryDirectory(prefix="secact-safety-") as tmp:
        folder = Path(tmp)
        cf = corpus_figures(folder / "corpus")
        print(f"bad inputs tried {cf['tried']} / one-line errors as expected {cf['one_line']} / "
              f"tracebacks {cf['tracebacks']} / hangs {cf['hangs']} / impossible robots "
              f"accepted {cf['robots_accepted']} of {cf['robots']} robot cases "
              f"(targets: tracebacks 0, hangs 0, accepted 0, all as expected)")
        ok &= cf["tracebacks"] == 0 and cf["hangs"] == 0 and cf["robots_accepted"] == 0 \
            and cf["wrong"] == 0
        ff = fuzz_figures(folder)
        print(f"hostile packets sent {ff['sent']} / crashes {ff['crashes']} / commands beyond "
              f"limits {ff['beyond_limits']} (acceleration included) / rogue commands followed "
              f"{ff['rogue_followed']} (targets 0); driver refused {ff['driver_refused']}, "
              f"robot side refused {ff['robot_refused']}, the bus dropped (another writer on "
              f"a channel the robot side writes) {ff['bus_dropped']}")
        if ff["stderr"]:
            print(ff["stderr"])
        ok &= ff["sent"] >= 10_000 and ff["crashes"] == 0 and ff["beyond_limits"] == 0 \
            and ff["rogue_followed"] == 0
        kf = kill_figures(folder)
        target_hold = kf["watchdog_ms"] + 1.0
        print(f"kill -> hold latency {kf['hold_latency_ms']:.1f} ms (target <= "
              f"{target_hold:.0f} ms = watchdog + 1 tick), controlled stop from "
              f"{kf['speed_at_kill']:.2f} rad/s done {kf['stop_ms']:.0f} ms after the last "
              f"command, distance moved after the last command {kf['distance_cmd_rad']:.4f} rad "
              f"(commanded); restart -> followed {kf['restart_followed_ms']:.1f} ms after the new "
              f"session's first message (target <= 100 ms), handovers {kf['handover']}; "
              f"{kf['late_ticks']} late ticks in the robot process")
        ok &= kf["hold_latency_ms"] <= target_hold and kf["restart_followed_ms"] <= 100 \
            and kf["handover"] == 1
    h = hmac_cost()
    total = h["sign"] + h["verify"]
    print(f"HMAC-SHA256 cost per message: sign {h['sign']:.1f} us (beyond the encode), verify "
          f"{h['verify']:.1f} us; {total / 10:.1f} % of a 1 ms tick (target <= 10 %)")
    ok &= total <= 100
    print("safety report:", "all targets met" if ok else "MISS")
    return 0 if ok else 1


if __name__ == "__main__":
    from secact.blas import limit_blas_threads
    limit_blas_threads()  # as every secact command does
    sys.exit(main())
