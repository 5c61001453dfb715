"""Run reports: ``secact report LOG [LOG...] [--graph G] [-o out.html]``.

Writes one self-contained HTML page (plots as embedded PNG, no script, no external file) with,
per log: the channels and what they are, late ticks and late inputs from ``SECACT_STATUS``,
joint-angle plots of primary vs simulated vs measured motion for every joint, the driver's
interventions, and pushes (estimates vs ground truth) where present; and, over all the logs,
Table I of the paper (variance of the left shoulder X, elbow X and wrist X, RMS right-arm
tracking error) with one column per technique, and the push-response figures.

Modules: :mod:`.logdata` (decoding a log, channel roles), :mod:`.metrics` (the figures),
:mod:`.render` (the page).
"""
from __future__ import annotations

from pathlib import Path

from secact import hookimpl
from secact.errors import ConfigError
from secact.records import CliCommand

from .logdata import RunLog, Series, load_log, merge_parts
from .metrics import Table1Row, table1_row
from .render import render_report, write_report


def _add_arguments(p) -> None:
    p.add_argument("logs", nargs="+", metavar="LOG", help="LCM log(s) recorded by secact run")
    p.add_argument("--graph", metavar="GRAPH", action="append", default=[],
                   help="graph file the log was recorded from, for logs that do not carry "
                   "their graph (once for all logs, or once per log in order)")
    p.add_argument("-o", "--output", metavar="HTML", default=None,
                   help="output page (default: report.html, or <log>.html for one log)")
    p.add_argument("--title", help="page title")
    p.add_argument("--dofs", metavar="JOINTS", default=None,
                   help="comma-separated joints (or patterns) Table I shows (default: the "
                   "joints the primary motion does not move with the most measured motion)")
    p.add_argument("--primary", metavar="JOINTS", default=None,
                   help="comma-separated joints (or patterns) whose tracking Table I judges "
                   "(default: those the primary motion moves)")


def _run(args, registry) -> int:
    graphs = list(args.graph)
    if graphs and len(graphs) not in (1, len(args.logs)):
        raise ConfigError(f"--graph given {len(graphs)} times for {len(args.logs)} logs: give it "
                          "once for all, or once per log", None)
    from .logdata import said_twice
    said_twice(args.logs, "report")
    runs = []
    for i, log in enumerate(args.logs):
        g = graphs[i if len(graphs) > 1 else 0] if graphs else None
        runs.append(load_log(log, registry, g))
    # the logs of a graph split over processes are the one run they are
    runs, joined = merge_parts(runs)
    for line in joined:
        print(f"report: {line}")
    _one_robot([r.path for r in runs], runs)
    out = args.output or (str(Path(args.logs[0]).with_suffix(".html")) if len(runs) == 1
                          else "report.html")
    from secact.outputs import check_output_files
    from .logdata import input_files
    check_output_files([("the report", out)], [("the log", log) for log in args.logs]
                       + [(f"--graph {g}", g) for g in graphs] + input_files(runs))
    split = lambda s: [x.strip() for x in s.split(",") if x.strip()] if s else None
    path = write_report(runs, out, args.title, split(args.dofs), split(args.primary))
    print(f"report: {path} ({len(runs)} log(s), {path.stat().st_size // 1024} KiB)")
    return 0


def _one_robot(paths, runs) -> None:
    """A report compares runs of one robot: logs whose joints differ are refused, naming both
    (side by side, their tables and Table I would set one robot's joints against another's)."""
    first = runs[0].joint_names
    for path, run in zip(paths[1:], runs[1:]):
        names = run.joint_names
        if names and first and set(names) != set(first):
            only = sorted(set(names) - set(first))[:3]
            robot = Path(run.robot_path).name if run.robot_path else "its robot"
            robot0 = Path(runs[0].robot_path).name if runs[0].robot_path else "its robot"
            raise ConfigError(
                f"a run of {robot} ({len(names)} joints: {', '.join(only)}, ... not in "
                f"the first log), {paths[0]} of {robot0} ({len(first)} joints): a report compares "
                f"runs of one robot; report them apart (secact report {paths[0]}; secact report "
                f"{path})", str(path))


@hookimpl
def secact_cli_commands():
    """The ``secact report`` sub-command."""
    return [CliCommand("report", "HTML report (plots and tables) from recorded logs",
                       _add_arguments, _run,
                       description="Write a self-contained HTML page with plots of primary, "
                       "simulated and measured joint angles, driver interventions, pushes, "
                       "late-tick counts and Table I for one or more LCM logs.")]


__all__ = ["RunLog", "Series", "Table1Row", "load_log", "render_report", "secact_cli_commands",
           "table1_row", "write_report"]
