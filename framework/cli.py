"""The ``secact`` command line.

Exit codes: 0 ok, 2 bad configuration (graph, plugin, robot file), 3 refused by a pre-run check,
1 runtime fault, 130 interrupted (Ctrl-C), 143 terminated (SIGTERM), 129 hung up (SIGHUP).
"""
from __future__ import annotations

import argparse
import json
import logging
import os
import signal
import sys
import traceback
from typing import Sequence

from . import __version__, blas, describe, precheck
from .errors import ConfigError, InputError, PluginError
from .graph import (GRAPH_SCHEMA, Graph, bus_problem, duration_problem, load_graph,
                    record_problem, trace_problem)
from .host import Host
from .scheduler import RunInterrupted, RuntimeFault, Runner

EXIT_OK, EXIT_FAULT, EXIT_CONFIG, EXIT_REFUSED = 0, 1, 2, 3


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (``secact COMMAND: error: ...``), exit 2."""

    def error(self, message):  # noqa: D102 (argparse API)
        self.exit(EXIT_CONFIG, f"{self.prog}: error: {message}\n")


def _checked(problem, convert=str):
    """An argparse ``type`` that converts, then refuses with ``problem(value)``'s message."""
    def parse(text: str):
        try:
            if "_" in text and convert is not str:   # float('1_0') is 10.0: a typo
                raise ValueError
            value = convert(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"'{text}' is not a number") from None
        why = problem(value)
        if why:
            raise argparse.ArgumentTypeError(why)
        return value
    return parse


def _record_arg_problem(path: str) -> str | None:
    """:func:`record_problem`, and an empty ``--record ""``, which had silently recorded
    nothing."""
    if path == "":
        return "an empty path (--no-record records nothing)"
    return record_problem(path)


def _add_graph_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("graph", help="graph YAML file")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                   help="override a graph key, e.g. nodes.sil.params.mass_scale=2 (repeatable)")


def _parser(extra_commands=None) -> argparse.ArgumentParser:
    ap = _Parser(prog="secact", description="Secondary action for robots: run "
                                 "YAML graphs of plugin nodes over LCM.")
    ap.add_argument("--version", action="version", version=f"secact {__version__}")
    ap.add_argument("--disable", action="append", default=[], metavar="PLUGIN",
                    help="do not load this plugin (repeatable; env SECACT_DISABLE_PLUGINS=a,b)")
    ap.add_argument("-v", "--verbose", action="count", default=0, help="more log output")
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND",
                            parser_class=_Parser)

    p = sub.add_parser("run", help="validate, check and run a graph",
                       description="Validate a graph, run its pre-run checks and run it.")
    _add_graph_args(p)
    p.add_argument("--only", nargs="+", metavar="NODE",
                   help="run only these nodes here; the others run in other processes")
    p.add_argument("--record", metavar="PATH", type=_checked(_record_arg_problem),
                   help="record to this LCM log (overrides record:)")
    p.add_argument("--no-record", action="store_true", help="do not record")
    p.add_argument("--bus", metavar="URL", type=_checked(bus_problem),
                   help="LCM URL (overrides bus:)")
    p.add_argument("--mode", choices=["lockstep", "realtime", "robot"],
                   help="override clock.mode (robot: tick on the robot's messages on "
                        "--clock-channel)")
    p.add_argument("--clock-channel", metavar="CHANNEL",
                   help="robot mode: the channel whose messages tick this process "
                        "(overrides clock.channel), e.g. the driver's measured state")
    p.add_argument("--wire", choices=["all", "needed"], default="all",
                   help="on a multicast bus, put every channel on the wire (all: observers "
                        "can follow) or only what another process of the graph reads (needed)")
    p.add_argument("--duration", type=_checked(duration_problem, float), metavar="S",
                   help="override duration (seconds; finite, positive, at most a day)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--summary-json", metavar="PATH", help="write the run summary as JSON")
    p.add_argument("--trace-ticks", metavar="PATH.npz", type=_checked(trace_problem),
                   help="write a per-tick trace (start, per-node time, end vs deadline) and "
                        "print the late ticks by cause")
    p.add_argument("--skip-checks", action="store_true",
                   help="run even if a pre-run check fails (logged)")

    p = sub.add_parser("check", help="validate a graph and check its loops' stability",
                       description="Validate a graph completely and check the stability of "
                       "every feedback loop its nodes close (python-control), without running.")
    _add_graph_args(p)
    p.add_argument("--json", metavar="PATH", help="also write the stability report as JSON")

    p = sub.add_parser("tune", help="lowest feedback gains that pass the stability check",
                       description="Per joint, the lowest feedback gains (most secondary motion) "
                       "of the low-gain joints (not the primary joints: those the primary motion "
                       "moves, or that run at hardware gains) that meet the graph's thresholds at "
                       "every sampled pose, as YAML to paste under the technique's own params.")
    _add_graph_args(p)
    p.add_argument("--primary", nargs="+", metavar="JOINT", default=[],
                   help="also keep these joints' gains (names or fnmatch patterns)")

    p = sub.add_parser("replay", help="feed a recorded LCM log back into a graph",
                       description="Run a graph with some nodes replaced by a recorded log: "
                       "the replaced nodes' output channels are played from the log by tick.")
    p.add_argument("log", help="LCM log recorded from this graph")
    _add_graph_args(p)
    p.add_argument("--replace", nargs="+", metavar="NODE",
                   help="nodes whose outputs come from the log (default: the source nodes)")
    p.add_argument("--record", metavar="PATH", type=_checked(_record_arg_problem),
                   help="record the replayed run to this log")
    p.add_argument("--no-progress", action="store_true")

    p = sub.add_parser("plugins", help="list loaded plugins, their hooks and node types",
                       description="List the loaded plugins (first sentence of each doc), or "
                       "show one whole: its node types' docs, ports and params (with defaults "
                       "and descriptions), its backends and commands.")
    p.add_argument("name", nargs="?", help="a plugin, node type or backend to show whole")
    p.add_argument("--json", action="store_true", help="machine-readable output")

    sub.add_parser("schema", help="print the JSON schema of graph files")
    for cmd in (extra_commands or {}).values():
        p = sub.add_parser(cmd.name, help=cmd.help, description=cmd.description or cmd.help)
        cmd.add_arguments(p)
    return ap


def _load(host: Host, args) -> Graph:
    graph = load_graph(args.graph, host.registry, args.sets)
    if graph.robot_path is not None:
        from .model import load_robot
        try:
            load_robot(graph.robot_path)
        except ValueError as exc:  # RobotModelError names file and element
            raise ConfigError(str(exc), graph.file, graph.lines.line(("defaults", "robot")),
                              ("defaults", "robot")) from None
    return graph


def _only_plugin(reg, p):
    """A registry view holding only plugin ``p``'s contributions (for ``plugins NAME --json``)."""
    from .host import Registry
    return Registry({n: reg.node_types[n] for n in p.node_types},
                    {n: reg.node_type_plugin[n] for n in p.node_types},
                    {n: reg.simulator_backends[n] for n in p.simulator_backends},
                    {n: reg.cli_commands[n] for n in p.cli_commands}, [p])


def _cmd_plugins(host: Host, args) -> int:
    reg = host.registry
    if args.json:
        if args.name:
            p = describe.find_plugin(reg, args.name)
            reg = _only_plugin(reg, p)
        out = {"plugins": [p.as_dict() for p in reg.plugins],
               "node_types": {n: {"plugin": reg.node_type_plugin[n], "kind": t.kind,
                                  "doc": t.doc, "params_schema": t.params_schema,
                                  "inputs": {k: v.type_name for k, v in t.inputs.items()},
                                  "outputs": {k: v.type_name for k, v in t.outputs.items()}}
                              for n, t in sorted(reg.node_types.items())},
               "simulator_backends": {n: {"doc": b.doc, "available": b.available()}
                                      for n, b in sorted(reg.simulator_backends.items())},
               "cli_commands": {n: {"help": c.help} for n, c in sorted(reg.cli_commands.items())}}
        print(json.dumps(out, indent=2, default=str))
        return EXIT_OK
    if args.name:
        print("\n".join(describe.plugin_detail(reg, describe.find_plugin(reg, args.name))))
    else:
        print("\n".join(describe.plugin_list(reg)))
    return EXIT_OK


def _cmd_check(host: Host, args) -> int:
    graph = _load(host, args)
    # (the check constructs every node: a param error it finds there comes before "valid")
    check = precheck.stability_check(graph, host.registry)
    print(f"{graph.file}: valid graph '{graph.name}': {len(graph.nodes)} nodes, "
          f"{len(graph.writers)} channels, {graph.ticks} ticks at {graph.rate_hz:g} Hz "
          f"({graph.mode}); order: {' -> '.join(graph.order)}")
    for note in check.notes:
        print(f"note: {note}")
    if check.report is None:
        if not check.disabled:
            print("stability check: no feedback loops declared")
    else:
        print(check.report.format_table())
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(check.report.as_dict() if check.report else {"ok": True}, fh, indent=2)
    return EXIT_OK if check.ok else EXIT_REFUSED


def _cmd_tune(host: Host, args) -> int:
    graph = _load(host, args)
    result = precheck.tune(graph, host.registry, primary=args.primary)
    if result is None:
        print("# secact tune: no technique loop to tune (tune searches a technique's simulated "
              "gains; a hardware loop runs the robot's own, set in the robot file)")
        return EXIT_OK
    print(result.as_yaml(), end="")
    print("# " + result.report.verdict(), file=sys.stderr)
    return EXIT_OK if result.ok else EXIT_REFUSED


def _cmd_run(host: Host, args) -> int:
    graph = _load(host, args)
    if args.only:
        unknown = [n for n in args.only if n not in graph.nodes]
        if unknown:
            from .errors import did_you_mean
            raise ConfigError(f"--only: no node '{unknown[0]}' in the graph"
                              f"{did_you_mean(unknown[0], graph.nodes)}", graph.file)
    check = precheck.stability_check(graph, host.registry)
    for note in check.notes:   # as loud as --skip-checks
        print(f"secact: {note}", file=sys.stderr)
    if not check.ok:
        for f in check.failures():
            print(f, file=sys.stderr)
        if not args.skip_checks:
            # `secact tune` searches a technique's simulated gains; a hardware loop runs the
            # robot's own gains, which only the robot file sets
            failing = [lr for lr in check.report.loops if not lr.ok]
            fix = (f"`secact tune {graph.file}` for passing gains"
                   if any(lr.spec.kind == "simulation" for lr in failing) else
                   "passing hardware gains (hardware.kp / hardware.kd) in the robot file: "
                   "the failing loop runs the robot's own gains")
            robot = str(graph.robot_path or "")
            if (robot.lower().endswith(".urdf") and not fix.startswith("`")
                    and abs(graph.rate_hz - 1000.0) > 1e-9):
                # a bare URDF's gains are derived for a 1 kHz servo (one cycle of delay)
                fix += (f"; a bare URDF's gains are derived for a 1000 Hz servo and this graph "
                        f"runs at {graph.rate_hz:g} Hz: a robot file beside the URDF with "
                        f"'urdf: {os.path.basename(robot)}' and 'derive: {{rate_hz: "
                        f"{graph.rate_hz:g}}}' derives them for it")
            print(f"secact: refusing to run {graph.file}; see `secact check {graph.file}` for the "
                  f"table, {fix}, or pass --skip-checks", file=sys.stderr)
            return EXIT_REFUSED
        note = "secact: stability check failed; running anyway because of --skip-checks"
        print(note, file=sys.stderr)
        logging.getLogger("secact").warning("%s (%s)", note, check.report.verdict())
    mode = args.mode or graph.mode
    clock_channel = args.clock_channel or (graph.data.get("clock") or {}).get("channel")
    if mode == "robot" and clock_channel not in graph.channel_types:
        from .errors import did_you_mean
        what = (f"no channel '{clock_channel}' in the graph"
                f"{did_you_mean(clock_channel, graph.channel_types)}" if clock_channel else
                "needs the channel whose messages tick this process")
        raise ConfigError(f"clock mode robot: {what} (give --clock-channel or clock.channel, "
                          f"e.g. the robot's state channel)", graph.file)
    record = "" if args.no_record else args.record  # "" records nothing; None: the graph's
    runner = Runner(graph, host.registry, only=args.only, record=record, bus_url=args.bus,
                    mode=mode, duration=args.duration, wire=args.wire,
                    clock_channel=clock_channel, trace_ticks=args.trace_ticks,
                    progress=not args.no_progress and sys.stderr.isatty())
    _refuse_before_running(graph, runner, mode, clock_channel, args)
    if args.trace_ticks:
        from .ticktrace import TickTrace
        need = TickTrace.bytes_for(runner.ticks, len(runner.local))
        if need > TickTrace.MAX_BYTES:
            raise ConfigError(f"--trace-ticks: a trace of {runner.ticks:,} ticks takes "
                              f"{need / 2**30:.1f} GiB, made before the run (at most "
                              f"{TickTrace.MAX_BYTES / 2**30:.0f} GiB): trace a shorter run "
                              f"(--duration), the stretch that is late", graph.file)
    try:
        result = runner.run()
    except (RuntimeFault, RunInterrupted) as exc:
        if exc.result is not None:  # the summary of what ran, then the fault or interrupt
            exc.result.check_notes = list(check.notes)
            print(exc.result.format())
            _write_summary(args.summary_json, exc.result)
        raise
    result.check_notes = list(check.notes)   # (a disabled check, a technique without loops)
    print(result.format())
    for lines in host.pm.hook.secact_run_finished(graph=graph, result=result,
                                                   registry=host.registry):
        print("\n".join(lines))
    _write_summary(args.summary_json, result)
    return _exit_of(result)


def _exit_of(result) -> int:
    """Exit 1 naming each node's fault when a node reported one, else 0."""
    if not result.ok:
        for node, reasons in result.faults.items():
            print(f"secact: node '{node}' ({result.origins.get(node, '?')}) reported a fault: "
                  f"{'; '.join(reasons)}", file=sys.stderr)
        return EXIT_FAULT
    return EXIT_OK


def _write_summary(path: str | None, result) -> None:
    """The run summary as JSON (``--summary-json``)."""
    if path:
        with open(path, "w") as fh:
            json.dump(dict(result.__dict__, realtime_factor=result.realtime_factor, ok=result.ok),
                      fh, indent=2)


def _refuse_before_running(graph, runner: Runner, mode: str, clock_channel, args) -> None:
    """What ``secact run`` can tell is wrong before it starts anything (exit 2): a run of no
    tick, a split run on a bus no other process can join, a robot clock written by this very
    process, and outputs that would overwrite each other or an input."""
    from .outputs import check_output_files, node_output_files
    if runner.ticks < 1:
        raise ConfigError(f"--duration {getattr(args, 'duration', None) or graph.duration:g} s "
                          f"at {graph.rate_hz:g} Hz is not one "
                          f"tick (at least {1.0 / graph.rate_hz:g} s)", graph.file)
    if runner.remote and runner.bus_url.startswith("memq"):
        raise ConfigError(f"--only runs {', '.join(runner.local)} and leaves "
                          f"{', '.join(sorted(runner.remote))} to other processes, but the bus "
                          f"{runner.bus_url} is this process's own: give a bus they share, "
                          f"--bus 'udpm://239.255.76.67:7667?ttl=0' (this host) or ttl=1 "
                          f"(the subnet)", graph.file)
    writer = graph.writers.get(clock_channel) if mode == "robot" else None
    if writer in runner.local:
        raise ConfigError(f"clock mode robot: the clock channel '{clock_channel}' is written by "
                          f"node '{writer}', which this process runs: a robot-clocked process "
                          f"ticks on another process's messages (the robot's state); run "
                          f"'{writer}' elsewhere (--only) or this process in realtime",
                          graph.file)
    record = runner.record
    outputs = [("--record" if args.record else "the graph's record:", record),
               ("--summary-json", getattr(args, "summary_json", None)),
               ("--trace-ticks", getattr(args, "trace_ticks", None)),
               *node_output_files(graph, runner.local)]
    inputs = [("the graph file", graph.file), ("the robot file", graph.robot_path),
              ("the replayed log", getattr(args, "log", None))]
    check_output_files(outputs, inputs)


def _cmd_replay(host: Host, args) -> int:
    graph = _load(host, args)
    replace = args.replace or [n for n, s in graph.nodes.items() if s.node_type.kind == "source"]
    unknown = [n for n in replace if n not in graph.nodes]
    if unknown:
        from .errors import did_you_mean
        raise ConfigError(f"--replace: no node '{unknown[0]}' in the graph"
                          f"{did_you_mean(unknown[0], graph.nodes)}", graph.file)
    if not os.path.exists(args.log):
        raise ConfigError("log file not found", args.log)
    runner = Runner(graph, host.registry, record=args.record or "", replay=(args.log, replace),
                    progress=not args.no_progress and sys.stderr.isatty())
    _refuse_before_running(graph, runner, runner.mode, None, args)
    try:
        runner.load_replay()   # what it replays, read now (and once): a bad log is exit 2
    except RuntimeFault as exc:
        raise ConfigError(str(exc), args.log) from None
    result = runner.run()
    print(result.format())
    return _exit_of(result)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``secact`` command."""
    saved = _stop_on_termination()
    try:
        return _main(list(sys.argv[1:] if argv is None else argv))
    finally:
        for s, handler in saved.items():   # (main called in-process: the caller's own again)
            signal.signal(s, handler)


def _main(argv: list) -> int:
    # Plugins contribute sub-commands, so load them (honouring --disable) before parsing.
    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--disable", action="append", default=[])
    pre.add_argument("-v", "--verbose", action="count", default=0)
    known, _ = pre.parse_known_args(argv)
    logging.basicConfig(level=logging.WARNING - 10 * known.verbose,
                        format="%(levelname)s %(name)s: %(message)s")
    logging.getLogger(__name__).info(blas.limit_blas_threads())
    try:
        host = Host(disable=known.disable)
    except PluginError as exc:
        print(str(exc), file=sys.stderr)
        return EXIT_CONFIG
    args = _parser(host.registry.cli_commands).parse_args(argv)
    if args.command == "schema":
        print(json.dumps(GRAPH_SCHEMA, indent=2))
        return EXIT_OK
    builtin = {"plugins": _cmd_plugins, "check": _cmd_check, "run": _cmd_run,
               "replay": _cmd_replay, "tune": _cmd_tune}
    try:
        if args.command in builtin:
            return builtin[args.command](host, args)
        return host.registry.cli_commands[args.command].run(args, host.registry)
    except (ConfigError, PluginError) as exc:
        print(str(exc), file=sys.stderr)
        return EXIT_CONFIG
    except InputError as exc:  # a file read after validation (a technique's own motion file)
        print(f"secact: {exc}", file=sys.stderr)
        return EXIT_CONFIG
    except RuntimeFault as exc:
        if known.verbose and exc.__cause__ is not None:
            traceback.print_exception(exc.__cause__, file=sys.stderr)
        hint = "" if known.verbose else " (-v prints the traceback)"
        print(f"secact: runtime fault: {exc}{hint if exc.__cause__ is not None else ''}",
              file=sys.stderr)
        return EXIT_FAULT
    except KeyboardInterrupt as exc:
        name = getattr(exc, "signal", "SIGINT")
        result = getattr(exc, "result", None)
        ran = ("" if result is None else
               " after the nodes were stopped (a driver leaves the robot held)"
               + (" and the recording closed" if result.record else ""))
        print(f"secact: interrupted by {name}{ran}", file=sys.stderr)
        return 128 + int(getattr(signal, name, signal.SIGINT))
    except BrokenPipeError:
        # the reader of stdout went away (`secact metrics LOG | head`): stop quietly, as a
        # command killed by SIGPIPE does, and keep the interpreter's last flush from raising
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 128 + 13
    except OSError as exc:  # an output path the OS refuses (a directory, a missing folder)
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"secact: {where}{exc.strerror or exc}", file=sys.stderr)
        return EXIT_CONFIG


def _stop_on_termination() -> dict:
    """SIGTERM and SIGHUP (what ``kill``, systemd, ``docker stop``, a launcher or a closed
    terminal send) stop a command as Ctrl-C does: a run stops its nodes (a driver's last hold
    reaches the robot), closes its recording and says its summary; the exit code is 128 + the
    signal's number. Further such signals meanwhile are ignored, so that the stopping is not
    itself cut short (a supervisor's SIGKILL still ends it). Returns the handlers replaced."""
    def stop(signum, _frame):
        for s in (signal.SIGTERM, signal.SIGHUP):
            signal.signal(s, signal.SIG_IGN)
        raise RunInterrupted(signal.Signals(signum).name)
    saved = {}
    for s in (signal.SIGTERM, signal.SIGHUP):
        try:
            old = signal.getsignal(s)
            if old in (signal.SIG_DFL, None):   # (one nohup ignores is left ignored)
                signal.signal(s, stop)
                saved[s] = old if old is not None else signal.SIG_DFL
        except (ValueError, OSError):   # not the main thread (an embedding program)
            pass
    return saved


if __name__ == "__main__":
    sys.exit(main())
