"""Motion quality of recorded runs: ``secact metrics LOG... [--json PATH] [--joints ...]
[--control LOG]``, a line at the end of ``secact run``, a section of ``secact report``.

The paper ends by calling for "a quantitative metric to evaluate motion quality" and
hypothesises that spatiotemporal correspondence of distributed actuators (motor coordination)
is one. This plugin measures, per joint and per kinematic chain of the robot model, what a
person watching the robot sees (definitions in :mod:`.signals`, assembly in :mod:`.compute`):

- **secondary motion**: measured minus primary (shifted by the measured transport delay), or
  minus a no-secondary control run: variance, RMS, peak-to-peak;
- **smoothness**: mean squared jerk and dimensionless jerk (Hogan & Sternad 2009) of every
  joint and of every end effector (forward kinematics of the robot model);
- **coordination**: lag and correlation of each joint's secondary velocity after its
  coordination parent's, coherence, and per chain a spatiotemporal-correspondence (STC) score
  and whether the lags cascade proximal-to-distal (overlapping action);
- **follow-through** after the primary motion stops: decay time, overshoot, residual
  oscillation (RMS, frequency, ring ratio);
- **dynamic share**: 1 - R^2 of a static fit of the joint's secondary motion on its parent's
  angle (0 = a quasi-static ride), and the spectrum shares below 0.5 Hz and above 10 Hz.

The STC score. Gielniak and Thomaz, "Spatiotemporal correspondence as a metric for human-like
robot motion" (HRI 2011), and Gielniak, Liu and Thomaz, "Generating human-like motion for
robots" (IJRR 32(11), 2013), describe STC as the property of coupled degrees of freedom whose
trajectories influence each other in space and time, and optimise motion for it with a
nonlinear metric of their own. That formula is not reproduced here. What is implemented, in
that spirit, is: for each chain, the mean over its parent/child joint pairs of ``|r|``, the peak
normalised cross-correlation of the child's secondary velocity with its parent's over lags of
+-0.3 s, weighted by the child's secondary RMS (:func:`.signals.correspondence`). It is 1 when
every child moves as a scaled, time-shifted copy of its parent, and near 0 when the joints move
independently; the sign of each lag says whether the cascade runs proximal-to-distal.
"""
from __future__ import annotations

from secact import hookimpl
from secact.errors import ConfigError
from secact.records import CliCommand

from .compute import ChainMetrics, JointMetrics, Options, RunMetrics, compute, compute_log
from .tables import comparison_table, format_run


def _add_arguments(p) -> None:
    p.add_argument("logs", nargs="+", metavar="LOG", help="LCM log(s) recorded by secact run")
    p.add_argument("--json", metavar="PATH", help="also write every metric as JSON")
    p.add_argument("--joints", nargs="+", metavar="PATTERN",
                   help="only these joints (fnmatch patterns, e.g. 'left_*')")
    p.add_argument("--control", metavar="LOG", action="append", default=[],
                   help="a no-secondary control run (same graph without the technique or the "
                   "push): secondary motion = measured - control's measured, tick by tick "
                   "(once for all logs, or once per log in order)")
    p.add_argument("--graph", metavar="GRAPH",
                   help="graph file, for logs that do not carry their graph")


#: The unit of each figure in ``--json`` (SI, angles in rad: the table prints deg). A
#: prismatic joint's figures are in m where these say rad.
UNITS = {
    "joints.variance": "rad^2", "joints.rms": "rad", "joints.p2p": "rad",
    "joints.msj": "rad^2/s^6 (mean squared jerk)", "joints.dimensionless_jerk": "1 (log)",
    "joints.lag_s": "s", "joints.xcorr": "1", "joints.coherence": "1",
    "joints.dynamic_share": "1", "joints.below_low": "1 (share)", "joints.above_high": "1 (share)",
    "joints.follow_through.decay_time": "s (settled false: not settled within it)",
    "chains.ee_msj": "m^2/s^6", "chains.ee_dimensionless_jerk": "1 (log)",
    "chains.ee_variance": "m^2", "chains.ee_rms": "m", "chains.ee_p2p": "m", "chains.stc": "1",
    "chains.pairs": "[parent, child, lag s, correlation]", "delay_s": "s", "stop_s": "s",
    "duration_s": "s", "rate_hz": "Hz",
}


def _run(args, registry) -> int:
    ctl = list(args.control)
    if ctl and len(ctl) not in (1, len(args.logs)):
        raise ConfigError(f"--control given {len(ctl)} times for {len(args.logs)} logs: give "
                          "it once for all, or once per log", None)
    from secact.outputs import check_output_files
    from secact.plugins.report.logdata import input_files, load_log, merge_parts, said_twice
    inputs = ([("the log", log) for log in args.logs] + [(f"--control {c}", c) for c in ctl]
              + [("--graph", args.graph)])
    check_output_files([("--json", args.json)], inputs)
    said_twice(args.logs, "metrics")
    runs = [load_log(log, registry, args.graph) for log in args.logs]
    # and the files the logs name (the graph, the robot, the motion), once they are read
    check_output_files([("--json", args.json)], inputs + input_files(runs))
    if not ctl:
        # the logs of a graph split over processes (each side records what it published) are
        # measured as the one run they are
        runs, joined = merge_parts(runs)
        for line in joined:
            print(f"metrics: {line}")
    out = []
    for i, run in enumerate(runs):
        c = ctl[i if len(ctl) > 1 else 0] if ctl else None
        m = compute(run, load_log(c, registry) if c is not None else None, args.joints)
        out.append(m)
        print(format_run(m))
        if i < len(runs) - 1:
            print()
    if args.json:
        import json
        from pathlib import Path
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)   # as report and export do
        with open(args.json, "w") as fh:
            json.dump({"units": UNITS, "runs": [m.as_dict() for m in out]}, fh, indent=1)
        print(f"metrics: wrote {args.json}")
    return 0


@hookimpl
def secact_cli_commands():
    """The ``secact metrics`` sub-command."""
    return [CliCommand("metrics", "motion-quality metrics (secondary motion, smoothness, "
                       "coordination, follow-through) of recorded logs", _add_arguments, _run,
                       description="Measure, per joint and per kinematic chain, the secondary "
                       "motion, smoothness (jerk), coordination (lags, coherence, "
                       "spatiotemporal correspondence), follow-through and dynamic share of "
                       "recorded runs.")]


def run_line(log: str, registry=None) -> str:
    """The line printed at the end of ``secact run`` for the run recorded at ``log``: the
    :meth:`RunMetrics.summary_line` of :func:`compute_log`, the same code path as
    ``secact metrics``."""
    return compute_log(log, registry).summary_line()


#: Peak memory of reading a log into arrays and measuring it, per byte of log (measured: a
#: 30 s tennis log of 152 MB peaks at 161 MB read, 239 MB measured), with a margin.
MEMORY_PER_LOG_BYTE = 2.0


def _memory_needed(log: str) -> float:
    """Bytes the end-of-run measurement of ``log`` may need at its peak."""
    import os
    return MEMORY_PER_LOG_BYTE * os.path.getsize(log)


def _memory_available() -> float | None:
    """``MemAvailable`` of /proc/meminfo in bytes (None where there is none)."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024
    except OSError:
        pass
    return None


@hookimpl
def secact_run_finished(result, registry):
    """One line of motion-quality metrics after a recorded run; none for a log too large to read
    into memory here (a long session on the robot PC must not end in an out-of-memory kill):
    the line says so and names the command that measures it."""
    import os
    if not result.record or not os.path.isfile(result.record):
        return ["motion quality: not measured (the run was not recorded)"]
    if not result.ok:  # a robot held or never driven: its "secondary motion" would be a lie
        return [f"motion quality: not measured (the run faulted; `secact metrics "
                f"{result.record}` measures it anyway)"]
    need, free = _memory_needed(result.record), _memory_available()
    if free is not None and need > free / 4:
        return [f"motion quality: not measured after the run (reading the {os.path.getsize(result.record) / 1e6:.0f} "
                f"MB log needs about {need / 1e6:.0f} MB, {free / 1e6:.0f} MB are free); "
                f"`secact metrics {result.record}` measures it"]
    try:
        return [run_line(result.record, registry)]
    except ConfigError as exc:  # a graph without a measured state: say so, the run still passed
        return [f"motion quality: not measured ({exc})"]
    except Exception as exc:  # noqa: BLE001 - the run passed; a metrics bug must not fail it
        return [f"motion quality: not measured ({type(exc).__name__}: {exc}); "
                f"`secact metrics {result.record}` shows where"]


__all__ = ["ChainMetrics", "JointMetrics", "Options", "RunMetrics", "comparison_table",
           "compute", "compute_log", "format_run", "run_line", "secact_cli_commands",
           "secact_run_finished"]
