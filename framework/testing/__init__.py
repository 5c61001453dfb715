"""secact's test kit for plugin authors (shipped in the wheel; also a pytest plugin).

Installing secact registers :mod:`secact.testing.plugin` under pytest's ``pytest11`` entry
point, so in any project that has secact installed these fixtures exist with no import:

- ``secact_registry``: the plugin registry with every installed plugin loaded (yours too, once
  your distribution is installed, e.g. ``pip install -e .``); override the session fixture
  ``secact_extra_plugins`` to add modules that are not installed.
- ``node_harness``: :func:`harness` bound to that registry: one node, fed tick by tick.
- ``run_graph``: :func:`run_graph` bound to that registry, recording into ``tmp_path``.
- ``secact_cli``: :func:`run_cli`, the ``secact`` command in this process.

and :func:`secact.testing.conformance.backend_suite` gives a simulator backend the builtin
backends' conformance suite. Everything here runs the real framework: the real bus (memq),
the real scheduler in lockstep, the real simulator backends.
"""
from __future__ import annotations

import contextlib
import hashlib
import io
import os
import tempfile
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import jsonschema

from secact.errors import format_path

__all__ = ["CliResult", "GraphRun", "NodeHarness", "harness", "make_registry", "read_log",
           "run_cli", "run_graph"]


def make_registry(extra_plugins: Iterable[tuple[str, Any]] = (), entry_points: bool = True,
                  disable: Iterable[str] = ()):
    """A :class:`secact.host.Registry`: the installed plugins (``entry_points``) plus
    ``extra_plugins`` (``(name, module)`` pairs, for a module not installed), minus
    ``disable``."""
    from secact.host import Host
    return Host(disable=disable, extra_plugins=list(extra_plugins),
                load_entry_points=entry_points).registry


# ---------------------------------------------------------------- one node

def _stamp(msg: Any, k: int, rate_hz: float) -> Any:
    """Set ``tick`` and ``utime`` as the lockstep scheduler does."""
    if msg is not None:
        msg.tick = k
        msg.utime = int(round(k * 1e6 / rate_hz))
    return msg


class NodeHarness:
    """One node of a registered type, built as a graph builds it (params validated against the
    type's schema with defaults filled in, ``validate_params`` run, a real
    :class:`secact.node.NodeContext` with the robot and the simulator backend), and fed by hand.

    ``tick(**inputs)`` runs the next tick with the given input messages (stamped with the tick
    like the scheduler stamps them; a port not given is ``None``, as before its first message)
    and returns the node's outputs, stamped the same way. ``start()`` is called by the first
    ``tick`` if not before; ``stop()`` returns the node's final messages.
    """

    def __init__(self, registry, node_type: str, params: Mapping[str, Any] | None = None, *,
                 robot: str | Path | None = None, simulator: str | None = None,
                 rate_hz: float = 1000.0, base_dir: str | Path = ".", name: str | None = None,
                 mode: str = "lockstep"):
        from secact.graph import fill_defaults
        from secact.node import NodeContext
        self.registry = registry
        self.node_type = registry.node_type(node_type)
        nt = self.node_type
        self.params = fill_defaults(nt.params_schema, dict(params or {}))
        err = jsonschema.exceptions.best_match(
            jsonschema.Draft202012Validator(nt.params_schema).iter_errors(self.params))
        if err is not None:
            raise ValueError(f"node type '{node_type}' params {format_path(tuple(err.path))}: "
                             f"{err.message}{_misspelt(err)}")
        self.base_dir = Path(base_dir).resolve()
        defaults = {k: v for k, v in (("robot", robot), ("simulator", simulator)) if v}
        for path, message in nt.cls.validate_params(self.params, self.base_dir, defaults) or []:
            raise ValueError(f"node type '{node_type}' params {format_path(tuple(path))}: "
                             f"{message}")
        self._model = None
        self._robot_path = (self.base_dir / robot) if robot else None
        self._simulator = simulator
        self.rate_hz = float(rate_hz)
        self.ctx = NodeContext(name or node_type, "harness", rate_hz, self.base_dir,
                               robot_loader=self._load_robot if robot else None,
                               simulator_factory=self._make_simulator if simulator else None,
                               mode=mode, defaults=defaults)
        self.node = nt.cls(self.ctx, self.params)
        self.k = 0
        self.started = False
        self.outputs: list[dict[str, Any]] = []

    def _load_robot(self):
        from secact.model import load_robot
        if self._model is None:
            self._model = load_robot(self._robot_path)
        return self._model

    def _make_simulator(self, model, overrides=None):
        return self.registry.simulator_backend(self._simulator).create(model, overrides)

    def start(self) -> None:
        """``node.start()`` (once)."""
        if not self.started:
            self.node.start()
            self.started = True

    def tick(self, **inputs: Any) -> dict[str, Any]:
        """Run tick ``self.k`` with ``inputs`` (port -> message) and return its outputs."""
        self.start()
        unknown = set(inputs) - set(self.node_type.inputs)
        if unknown:
            raise KeyError(f"node type '{self.node_type.name}' has no input port(s) "
                           f"{sorted(unknown)}; it has {sorted(self.node_type.inputs)}")
        full = {port: _stamp(inputs.get(port), self.k, self.rate_hz)
                for port in self.node_type.inputs}
        before = {port: _encoded(msg) for port, msg in full.items()}
        out = dict(self.node.tick(self.k, full) or {})
        for port, msg in full.items():
            # a message is shared by every reader in a process: one changed by a reader is
            # what the others (and a sink) see, unlike the log (the framework cannot afford a
            # copy per reader; the kit checks it)
            if before[port] is not None and _encoded(msg) != before[port]:
                raise AssertionError(f"node type '{self.node_type.name}' changed its input "
                                     f"'{port}' at tick {self.k}: a message is shared by every "
                                     f"reader of its channel; copy what you change "
                                     f"(np.array(msg.q), not the list itself)")
        for port, msg in out.items():
            if port not in self.node_type.outputs:
                raise KeyError(f"node type '{self.node_type.name}' returned undeclared output "
                               f"port '{port}'")
            _stamp(msg, self.k, self.rate_hz)
            from secact.scheduler import _finite_check   # (the scheduler's own test)
            if msg is not None and not _finite_check(type(msg))(msg):
                # as the scheduler counts it (a run with it ends with exit 1)
                key = f"nonfinite_outputs:{port}"
                self.ctx.counters[key] += 1
                if self.ctx.counters[key] == 1:
                    self.ctx.report_fault(f"output '{port}' had NaN or infinite values from "
                                          f"tick {self.k} on (counter {key})")
        self.outputs.append(out)
        self.k += 1
        return out

    def run(self, feed: Iterable[Mapping[str, Any]]) -> list[dict[str, Any]]:
        """One :meth:`tick` per mapping of ``feed``; the list of outputs."""
        return [self.tick(**inputs) for inputs in feed]

    def stop(self) -> dict[str, Any]:
        """``node.stop()``; its final messages (stamped with the next tick)."""
        final = dict(self.node.stop() or {})
        for msg in final.values():
            _stamp(msg, self.k, self.rate_hz)
        return final

    @property
    def faults(self) -> list[str]:
        """The faults of the node so far, as a run would end with them: those it reported
        (``ctx.report_fault``) and outputs with NaN or infinity (counted per port in
        ``ctx.counters`` as ``nonfinite_outputs:PORT``)."""
        return list(self.ctx.faults)

    def control_loops(self) -> list:
        """The loops the node declares for the stability check."""
        return list(self.node.control_loops())


def _misspelt(err) -> str:
    """A did-you-mean for a key the schema does not allow (as a graph file's errors give)."""
    from secact.errors import did_you_mean
    from secact.graph import unknown_keys
    if err.validator != "additionalProperties" or not isinstance(err.instance, Mapping):
        return ""
    extra, allowed = unknown_keys(err)
    return did_you_mean(str(extra[0]), allowed) if extra else ""


def harness(registry, node_type: str, params: Mapping[str, Any] | None = None,
            **kw: Any) -> NodeHarness:
    """A :class:`NodeHarness` (same arguments)."""
    return NodeHarness(registry, node_type, params, **kw)


# ---------------------------------------------------------------- whole graphs

def _encoded(msg) -> bytes | None:
    """The bytes of an input message (to tell whether a node changed it), or None."""
    if msg is None or not hasattr(msg, "encode"):
        return None
    try:
        return msg.encode()
    except Exception:   # (a message that does not encode: nothing to compare)
        return None


def read_log(path: str | Path, channel_types: Mapping[str, type] | None = None,
             prefix: str = "") -> dict[str, list]:
    """The messages of an LCM log by channel (``prefix`` stripped), decoded with
    ``channel_types`` (channel -> lcm type); a channel not in it is decoded as the secact
    message type whose fingerprint its data starts with, and skipped if there is none."""
    import lcm

    from secact import msgs
    by_fp = {}
    for name in dir(msgs):
        t = getattr(msgs, name)
        if hasattr(t, "_get_packed_fingerprint"):
            by_fp[t._get_packed_fingerprint()] = t
    out: dict[str, list] = defaultdict(list)
    for ev in lcm.EventLog(str(path), "r"):
        ch = ev.channel[len(prefix):] if prefix and ev.channel.startswith(prefix) else ev.channel
        t = (channel_types or {}).get(ch) or by_fp.get(ev.data[:8])
        if t is None:
            continue
        out[ch].append(t.decode(ev.data))
    return dict(out)


@dataclass
class GraphRun:
    """What :func:`run_graph` gives: the run's summary, the log's path, its messages by channel
    and the SHA-256 of the log bytes (equal for two lockstep runs of one graph)."""

    result: Any
    log_path: Path
    messages: dict[str, list] = field(default_factory=dict)
    digest: str = ""

    def channel(self, name: str) -> list:
        """The messages recorded on channel ``name`` (KeyError naming the channels there are)."""
        try:
            return self.messages[name]
        except KeyError:
            raise KeyError(f"no messages on channel '{name}'; the log has "
                           f"{sorted(self.messages)}") from None


def run_graph(registry, graph: str | Path | Mapping[str, Any], *, record: str | Path | None = None,
              sets: Sequence[str] = (), duration: float | None = None, check: bool = True,
              base_dir: str | Path | None = None, faults_ok: bool = False) -> GraphRun:
    """Validate and run a graph in lockstep on ``memq://`` as ``secact run`` does (stability
    check first unless ``check=False``: a failing check raises ``AssertionError`` with the
    verdict), record it to ``record`` (default: a temporary file) and read the log back.

    A run that ends with faults (``secact run`` would exit 1: a node reported one, an output
    had NaN, the driver held the robot on refused commands) raises ``AssertionError`` naming
    them, unless ``faults_ok=True`` (a test that looks at the faults: ``run.result.faults``).

    ``graph`` is a graph file, or a mapping written to a file in ``base_dir`` (default: a
    temporary folder) so that relative paths in it resolve from there."""
    import yaml

    from secact import precheck
    from secact.graph import load_graph
    from secact.scheduler import Runner
    tmp = None
    if isinstance(graph, Mapping) and base_dir is None or record is None:
        tmp = Path(tempfile.mkdtemp(prefix="secact-run-"))
    if isinstance(graph, Mapping):
        folder = Path(base_dir) if base_dir is not None else tmp
        path = folder / f"{graph.get('name', 'graph')}.yaml"
        path.write_text(yaml.safe_dump(dict(graph), sort_keys=False))
        graph = path
    g = load_graph(graph, registry, list(sets))
    if check:
        pre = precheck.stability_check(g, registry)
        assert pre.ok, "stability check failed: " + "; ".join(pre.failures())
    log_path = Path(record) if record is not None else tmp / f"{g.name}.lcmlog"
    result = Runner(g, registry, record=str(log_path), bus_url="memq://", mode="lockstep",
                    duration=duration).run()
    if result.faults and not faults_ok:
        raise AssertionError(
            f"the run of {g.name} ended with faults (secact run would exit 1): " + "; ".join(
                f"{node}: {why}" for node, whys in result.faults.items() for why in whys)
            + " (run_graph(..., faults_ok=True) to look at them in run.result.faults)")
    data = log_path.read_bytes()
    return GraphRun(result, log_path, read_log(log_path, g.channel_types, g.channel_prefix),
                    hashlib.sha256(data).hexdigest())


# ---------------------------------------------------------------- the command line

@dataclass
class CliResult:
    """Exit code and output of one ``secact`` call."""

    code: int
    out: str
    err: str


def run_cli(*args: str, cwd: str | Path | None = None) -> CliResult:
    """Run ``secact ARGS`` in this process and capture its exit code, stdout and stderr."""
    from secact.cli import main
    out, err = io.StringIO(), io.StringIO()
    old = os.getcwd()
    try:
        if cwd is not None:
            os.chdir(cwd)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main([str(a) for a in args])
    finally:
        os.chdir(old)
    return CliResult(code, out.getvalue(), err.getvalue())
