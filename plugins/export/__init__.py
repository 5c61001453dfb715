"""``secact export LOG --mcap OUT``: a recorded run as an MCAP file that Foxglove (and any MCAP
reader) opens.

Every channel of the LCM log becomes a topic named by its role in the run (``/primary/PRIMARY``,
``/measured/SIMON_STATE``, ``/simulated/TECH_SIM_STATE``, ``/robot_command/...``,
``/push_truth/...``; ``/CHANNEL`` where the role is unknown), and every node's heartbeat a
``/status/NODE`` topic; messages are JSON with a JSON schema, stamped with the log time. See
:mod:`.mcap_writer` for the message layout.
"""
from __future__ import annotations

import os

from secact import hookimpl
from secact.errors import ConfigError
from secact.records import CliCommand

from .mcap_writer import export_mcap


def _add_arguments(p) -> None:
    p.add_argument("log", metavar="LOG", help="LCM log recorded by secact run")
    p.add_argument("--mcap", metavar="OUT", required=True, help="MCAP file to write")
    p.add_argument("--graph", metavar="GRAPH", default=None,
                   help="graph file the log was recorded from, for a log that does not carry it")


def _run(args, registry) -> int:
    from secact.outputs import check_output_files
    from secact.plugins.report.logdata import input_files
    inputs = [("the log", args.log), ("--graph", args.graph)]
    check_output_files([("--mcap", args.mcap)], inputs)

    def check(run) -> None:
        """The output against the files the log names, then its name (before any writing)."""
        check_output_files([("--mcap", args.mcap)], inputs + input_files([run]))
        device = os.path.exists(args.mcap) and not os.path.isfile(args.mcap)   # /dev/null
        if not str(args.mcap).lower().endswith(".mcap") and not device:
            # (as view insists on .gif/.mp4/.png: an MCAP named report.html opens as neither)
            raise ConfigError("--mcap: an MCAP file's name ends in .mcap", str(args.mcap))
    try:
        summary = export_mcap(args.log, args.mcap, registry, args.graph, check_outputs=check)
    except OSError as exc:
        raise ConfigError(f"cannot write MCAP: {exc.strerror or exc}", args.mcap) from None
    print(f"mcap: {args.mcap} ({summary['messages']} messages on {len(summary['topics'])} "
          f"topics: {', '.join(summary['topics'])})")
    return 0


@hookimpl
def secact_cli_commands():
    """The ``secact export`` sub-command."""
    return [CliCommand("export", "export a recorded log to MCAP (Foxglove)", _add_arguments, _run,
                       description="Write the joint states of every role, commands, pushes and "
                       "node status of an LCM log as an MCAP file (JSON messages with JSON "
                       "schemas) that Foxglove opens.")]


__all__ = ["export_mcap", "secact_cli_commands"]
