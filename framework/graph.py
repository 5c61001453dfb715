"""Graph files: YAML -> a validated :class:`Graph`.

A graph wires nodes from plugins through named bus channels. Everything is validated before
anything starts, and every error names the file, the line and the key path. The JSON schema of
the file itself is :data:`GRAPH_SCHEMA` (``secact schema`` prints it); each node's ``params`` are
checked against the schema its plugin declares.
"""
from __future__ import annotations

import copy
import difflib
import inspect
import ipaddress
import math
import os
import re
import shutil
import tempfile
import urllib.parse
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import jsonschema

from .bus import DEFAULT_URL, check_url
from .errors import ConfigError, ConfigErrors, did_you_mean, format_path
from .host import Registry
from .records import NodeType
from .stability.loops import THRESHOLDS_SCHEMA
from .robotnames import load_graph_robot, node_robot_errors
from .yamlsrc import LineMap, bad_values, load_yaml, safe_load

#: Longest run a graph (or ``--duration``) may ask for, s: a day; longer is a typo.
MAX_DURATION_S = 86_400.0
#: Largest input delay, ticks (the scheduler keeps that many messages per channel).
MAX_DELAY = 10_000
#: Free space a record target's disk must have, bytes (a log grows by ~1 MB/s).
MIN_FREE_BYTES = 64 * 1024 * 1024
#: The magic number at the start of every LCM log event.
LCM_LOG_MAGIC = b"\xed\xa1\xda\x01"

NAME_RE = r"^[A-Za-z_][A-Za-z0-9_-]*$"
CHANNEL_RE = r"^[A-Za-z0-9_][A-Za-z0-9_/.:-]*$"

_INPUT_BINDING = {
    "oneOf": [
        {"type": "string", "pattern": CHANNEL_RE},
        {"type": "object", "additionalProperties": False, "required": ["channel"],
         "properties": {"channel": {"type": "string", "pattern": CHANNEL_RE},
                        "delay": {"type": "integer", "minimum": 0, "maximum": MAX_DELAY,
                                  "description": "read the message of tick k - delay"},
                        "latest": {"type": "boolean",
                                   "description": "do not wait for the tick's message: read the "
                                                  "newest one (inputs from outside the graph's "
                                                  "clock, e.g. a real robot, or a source that "
                                                  "may stop); not deterministic across processes"}}},
    ]
}

NODE_SCHEMA = {
    "type": "object",
    "additionalProperties": False,
    "required": ["type"],
    "properties": {
        "type": {"type": "string", "description": "node type name (see `secact plugins`)"},
        "doc": {"type": "string"},
        "params": {"type": "object", "description": "validated against the node type's schema"},
        "inputs": {"type": "object", "additionalProperties": _INPUT_BINDING,
                   "description": "input port -> channel, or {channel, delay}"},
        "outputs": {"type": "object",
                    "additionalProperties": {"type": "string", "pattern": CHANNEL_RE},
                    "description": "output port -> channel"},
    },
}

#: JSON schema (draft 2020-12) of a graph file.
GRAPH_SCHEMA = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "title": "secact graph",
    "type": "object",
    "additionalProperties": False,
    "required": ["nodes", "duration"],
    "properties": {
        "name": {"type": "string", "pattern": NAME_RE},
        "description": {"type": "string"},
        "bus": {"type": "string", "description": "LCM URL; memq:// or udpm://...?ttl=0"},
        "channel_prefix": {"type": "string", "pattern": r"^[A-Za-z0-9_/.:-]*$"},
        "clock": {
            "type": "object", "additionalProperties": False,
            "properties": {
                "mode": {"enum": ["lockstep", "realtime", "robot"],
                         "description": "robot: tick on the messages of clock.channel"},
                "channel": {"type": "string",
                            "description": "robot mode: the channel whose messages (the "
                                           "robot's state) tick this process"},
                "priority": {"type": "integer", "minimum": 1, "maximum": 99,
                             "description": "realtime: SCHED_FIFO priority (if the OS grants)"},
                "cpus": {"type": "array", "items": {"type": "integer", "minimum": 0},
                         "minItems": 1, "uniqueItems": True,
                         "description": "realtime: CPUs the loop may run on"},
                "helper_cpus": {"type": "array", "items": {"type": "integer", "minimum": 0},
                                "minItems": 1, "uniqueItems": True,
                                "description": "realtime: CPUs for this process's helper "
                                               "processes (the recorder's writer); default: "
                                               "those clock.cpus leaves"},
                "lock_memory": {"type": "boolean",
                                "description": "realtime: mlockall (if the OS grants)"},
                "rate_hz": {"type": "number", "exclusiveMinimum": 0, "maximum": 100000},
                "timeout_s": {"type": "number", "exclusiveMinimum": 0, "maximum": 3600,
                              "description": "lockstep: give up waiting for an input after this"},
                "status_hz": {"type": "number", "exclusiveMinimum": 0, "maximum": 1000},
            },
        },
        "duration": {"type": "number", "exclusiveMinimum": 0, "maximum": MAX_DURATION_S,
                     "description": "seconds"},
        "record": {"type": ["string", "null"], "description": "LCM log path (relative to cwd)"},
        "defaults": {
            "type": "object", "additionalProperties": False,
            "properties": {
                "robot": {"type": "string", "description": "robot file, relative to the graph"},
                "simulator": {"type": "string", "description": "simulator backend name"},
            },
        },
        "checks": {"type": "object", "additionalProperties": False,
                   "description": "pre-deployment checks",
                   "properties": {"stability": {k: v for k, v in THRESHOLDS_SCHEMA.items()
                                                if k != "$schema"}}},
        "nodes": {"type": "object", "minProperties": 1,
                  "propertyNames": {"pattern": NAME_RE},
                  "additionalProperties": NODE_SCHEMA},
    },
}


@dataclass(frozen=True)
class InputBinding:
    """An input port bound to a channel, read with a delay of ``delay`` ticks; with ``latest``
    the scheduler does not wait for the tick's message but gives the newest one."""

    port: str
    channel: str
    delay: int = 0
    latest: bool = False


@dataclass
class NodeSpec:
    """One validated node of a graph."""

    name: str
    type: str
    node_type: NodeType
    params: dict[str, Any]
    inputs: dict[str, InputBinding]
    outputs: dict[str, str]


@dataclass
class Graph:
    """A validated graph, ready to run."""

    name: str
    file: str
    base_dir: Path
    bus: str
    channel_prefix: str
    mode: str
    rate_hz: float
    duration: float
    timeout_s: float
    status_hz: float
    record: str | None
    defaults: dict[str, Any]
    checks: dict[str, Any]
    nodes: dict[str, NodeSpec]
    order: list[str]
    channel_types: dict[str, type]
    writers: dict[str, str]
    lines: LineMap
    data: dict[str, Any] = field(repr=False, default_factory=dict)

    @property
    def ticks(self) -> int:
        """Number of ticks the graph runs."""
        return int(round(self.duration * self.rate_hz))

    @property
    def robot_path(self) -> Path | None:
        """The graph's robot file, resolved against the graph's folder."""
        robot = self.defaults.get("robot")
        return None if robot is None else _resolve(self.base_dir, robot)


def _resolve(base: Path, p: str) -> Path:
    path = Path(p).expanduser()
    return path if path.is_absolute() else base / path


# ---------------------------------------------------------------- --set overrides

_SET_RE = re.compile(r"^([A-Za-z0-9_.\[\]-]+)=(.*)$", re.S)


def parse_set(expr: str) -> tuple[list, Any]:
    """Parse ``a.b[2].c=value`` into a key path and a YAML-parsed value."""
    m = _SET_RE.match(expr)
    if not m:
        raise ConfigError(f"bad override '{expr}'; write KEY.PATH=VALUE, e.g. "
                          f"nodes.sil.params.mass_scale=2", "<command line>")
    path: list = []
    for part in m.group(1).split("."):
        if not part:    # `nodes..type`: read as nodes.type, another key than was meant
            raise ConfigError(f"bad override '{expr}': an empty key between two dots in "
                              f"'{m.group(1)}'", "<command line>")
        for name, idx in re.findall(r"([^\[\]]+)|\[(\d+)\]", part):
            path.append(int(idx) if idx else name)
    try:
        value = safe_load(m.group(2), "<command line>") if m.group(2) != "" else ""
    except ConfigError as exc:
        text = m.group(2).strip()
        if text[:1] in "[{":
            # meant as a YAML list or mapping: taken as the string "[1,2" it was refused as
            # "not an array" at a graph line that did not hold it
            raise ConfigError(f"--set {expr}: the value is not YAML ({exc.message}); a list "
                              f"or mapping must close, e.g. [1, 2] or {{a: 1}}",
                              "<command line>") from None
        value = m.group(2)
    return path, value


def apply_sets(data: dict, sets: Sequence[str], lines: LineMap) -> None:
    """Apply ``--set`` overrides to the raw graph data (validated afterwards like the file)."""
    for expr in sets:
        path, value = parse_set(expr)
        nodes = data.get("nodes") if isinstance(data, dict) else None
        if (len(path) > 2 and path[0] == "nodes" and isinstance(nodes, dict)
                and path[1] not in nodes and path[2] != "type"):
            # a new node starts with its type: anything else is a misspelt node name
            raise ConfigError(f"--set {expr}: no node '{path[1]}' in the graph"
                              f"{did_you_mean(str(path[1]), [str(n) for n in nodes])} (a new "
                              f"node is added with nodes.{path[1]}.type first)", "<command line>")
        target: Any = data
        for i, key in enumerate(path[:-1]):
            if isinstance(target, list) and isinstance(key, int) and key < len(target):
                target = target[key]
            elif isinstance(target, dict):
                if target.get(key) is None:
                    target[key] = {}
                target = target[key]
            else:
                raise lines.error(path[:i + 1], f"--set {expr}: '{format_path(path[:i + 1])}' "
                                  f"is not a mapping")
        last = path[-1]
        if isinstance(target, list) and isinstance(last, int) and last < len(target):
            target[last] = value
        elif isinstance(target, dict):
            target[last] = value
        else:
            if isinstance(target, list) and isinstance(last, str) and last.isdigit():
                # `primary_joints.0=`: a list's item is written with brackets
                raise lines.error(path, f"--set {expr}: '{format_path(path[:-1])}' is a list: "
                                  f"its item {last} is written "
                                  f"{format_path(path[:-1])}[{last}]=...")
            raise lines.error(path, f"--set {expr}: cannot set here ("
                              + (f"'{format_path(path[:-1])}' is a list of {len(target)}: "
                                 f"index 0 to {len(target) - 1}" if isinstance(target, list)
                                 else f"'{format_path(path[:-1])}' holds a "
                                      f"{type(target).__name__}, not a mapping") + ")")
        lines.override(tuple(path), expr)


# ---------------------------------------------------------------- schema errors

def _schema_errors(instance: Any, schema: Mapping, base_path: tuple, lines: LineMap,
                   what: str = "") -> list[ConfigError]:
    validator = jsonschema.Draft202012Validator(schema)
    errors = []
    for err in sorted(validator.iter_errors(instance), key=lambda e: list(map(str, e.path))):
        path = base_path + tuple(err.path)
        if err.validator in ("oneOf", "anyOf") and err.context:
            # the branch meant for this kind of value, worded as its own error would be (an
            # unknown key in an input's {channel, delay} mapping with its did-you-mean)
            best = _best_branch_error(validator, err)
            path, err = path + tuple(best.path), best
        if err.validator == "pattern" and "propertyNames" in err.absolute_schema_path \
                and isinstance(err.instance, str):
            # propertyNames: a node name (the error sits on the mapping, the key is the value)
            key = err.instance
            errors.append(lines.error(path + (key,), f"'{key}' is not a node name: a name starts "
                                      f"with a letter or _ and holds letters, digits, _ and -, "
                                      f"e.g. '{_as_name(key)}'"))
            continue
        if err.validator == "additionalProperties":
            extra, allowed = unknown_keys(err)
            for key in extra:
                errors.append(lines.error(path + (key,), f"unknown key '{key}'"
                                          f"{did_you_mean(key, allowed)}"))
            continue
        if err.validator == "required":
            missing = re.findall(r"'([^']+)' is a required property", err.message)
            name = missing[0] if missing else err.message
            errors.append(lines.error(path, f"missing required key '{name}'"))
            continue
        errors.append(lines.error(path, _yaml_spelt(err)))
    # in the order of the file, as an editor shows them (key order had listed line 9 first)
    errors.sort(key=lambda e: (e.line is None, e.line or 0))
    return errors


def unknown_keys(err) -> tuple[list, list]:
    """For an ``additionalProperties`` error of an object schema: the keys the schema does not
    allow, and those it does (for a did-you-mean)."""
    allowed = list((err.schema.get("properties") or {}).keys())
    return [k for k in err.instance if k not in allowed], allowed


#: A value longer than this (as Python prints it) is said by its kind and size in an error.
_SHOWN_CHARS = 120


def _yaml_spelt(err) -> str:
    """jsonschema's message with the value in YAML's spelling where Python's differs
    (``True is not of type 'number'`` for ``true``, ``None`` for ``null``), a long value said
    by its kind and size (a ``nodes:`` written as a list had been printed whole), and a yes/no
    value where a word was wanted said to be quoted."""
    v = err.instance
    spelt = {True: "true", False: "false", None: "null"}
    msg = err.message
    if (v is None or isinstance(v, bool)) and msg.startswith(repr(v) + " "):
        msg = spelt[v] + msg[len(repr(v)):]
        words = err.validator == "enum" and any(isinstance(x, str) for x in err.validator_value)
        words = words or (err.validator == "type" and "string" in (
            err.validator_value if isinstance(err.validator_value, list)
            else [err.validator_value]))
        if isinstance(v, bool) and words:
            msg += (" (unquoted, YAML reads yes/no/on/off/true/false as a yes/no value, not a "
                    "word: quote it)")
        return msg
    shown = repr(v)
    if len(shown) > _SHOWN_CHARS and msg.startswith(shown):
        kind = ("a list of %d item(s)" % len(v) if isinstance(v, list) else
                "a mapping of %d key(s)" % len(v) if isinstance(v, dict) else
                shown[:_SHOWN_CHARS // 2] + "...")
        msg = kind + msg[len(shown):]
        if isinstance(v, list) and err.validator == "type" and err.validator_value == "object":
            msg += " (a mapping is written 'key: value' per line, without '- ')"
    return msg


def _as_name(text: str) -> str:
    """``text`` made a valid name (for a suggestion)."""
    name = re.sub(r"[^A-Za-z0-9_-]", "_", text) or "n"
    return name if re.match(r"[A-Za-z_]", name) else "n" + name


def _best_branch_error(validator, err):
    """The error of the ``oneOf``/``anyOf`` branch meant for this kind of value: among the
    branches whose ``type`` admits the value (-3 for ``number > 0 | {...}`` is a number, so the
    number branch's "-3 is less than or equal to the minimum of 0", not "-3 is not of type
    'object'"), jsonschema's best match; over all branches when none declares a fitting type."""
    branches = err.schema[err.validator]

    def admits(e):
        t = branches[e.relative_schema_path[0]].get("type") if e.relative_schema_path else None
        types = t if isinstance(t, list) else [t] if t else []
        return any(validator.is_type(err.instance, x) for x in types)
    fitting = [e for e in err.context if admits(e)]
    if fitting:
        return jsonschema.exceptions.best_match(fitting)
    types = [b.get("type") for b in branches]
    if all(isinstance(t, str) for t in types):  # no branch takes this kind of value: list them
        return jsonschema.ValidationError(f"{err.instance!r} is not of type "
                                          + " or ".join(repr(t) for t in types))
    return jsonschema.exceptions.best_match(err.context)


def fill_defaults(schema: Mapping, params: dict) -> dict:
    """``params`` with the schema's ``default`` values filled in (recursively for objects)."""
    out = copy.deepcopy(params)
    for key, sub in schema.get("properties", {}).items():
        if key not in out and "default" in sub:
            out[key] = copy.deepcopy(sub["default"])
        if isinstance(out.get(key), dict) and sub.get("type") == "object":
            out[key] = fill_defaults(sub, out[key])
    return out


# ---------------------------------------------------------------- validation

def _find_cycle(nodes: Iterable[str], edges: dict[str, set[str]]) -> list[str] | None:
    """The first cycle of ``edges`` a depth-first search (neighbours in sorted order) meets,
    as ``[a, ..., a]``, or ``None``. Iterative: a chain of 1000 nodes had overflowed Python's
    recursion limit."""
    color: dict[str, int] = {}
    for root in nodes:
        if root in color:
            continue
        color[root] = 1
        path = [root]
        todo = [iter(sorted(edges.get(root, ())))]
        while todo:
            m = next(todo[-1], None)
            if m is None:
                color[path.pop()] = 2
                todo.pop()
                continue
            if color.get(m) == 1:
                return path[path.index(m):] + [m]
            if m not in color:
                color[m] = 1
                path.append(m)
                todo.append(iter(sorted(edges.get(m, ()))))
    return None


def _topological_order(names: list[str], edges: dict[str, set[str]]) -> list[str]:
    indeg = {n: 0 for n in names}
    at = {n: i for i, n in enumerate(names)}
    for n in names:
        for m in edges.get(n, ()):
            indeg[m] += 1
    order, ready = [], [n for n in names if indeg[n] == 0]
    while ready:
        n = ready.pop(0)
        order.append(n)
        for m in sorted(edges.get(n, ()), key=at.__getitem__):
            indeg[m] -= 1
            if indeg[m] == 0:
                ready.append(m)
        ready.sort(key=at.__getitem__)  # file order among the ready: deterministic
    return order


def duration_problem(value: Any) -> str | None:
    """Why ``value`` is not a usable run duration in seconds, or ``None``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return f"duration must be a number of seconds, not {type(value).__name__}"
    if not math.isfinite(value):
        return "duration must be finite"
    if value <= 0:
        return f"duration must be positive (got {value:g} s)"
    if value > MAX_DURATION_S:
        return f"duration {value:g} s is longer than the limit of {MAX_DURATION_S:g} s"
    return None


def bus_problem(url: Any) -> str | None:
    """Why ``url`` is not a usable LCM URL, or ``None``: the bus's own check plus the parts of
    a ``udpm://`` URL (multicast IPv4 group, port 1..65535, ttl 0..255)."""
    if not isinstance(url, str):
        return "the bus URL must be a string"
    problem = check_url(url)
    if problem or not url.startswith("udpm://"):
        return problem
    parsed = urllib.parse.urlparse(url)
    host, _, port = parsed.netloc.partition(":")
    try:
        if not ipaddress.IPv4Address(host).is_multicast:
            return f"'{host}' in '{url}' is not a multicast group (224.0.0.0/4)"
    except ValueError:
        return f"'{host}' in '{url}' is not an IPv4 multicast address"
    if port and not (port.isdigit() and 0 < int(port) < 65536):
        return f"port '{port}' in '{url}' is not 1..65535"
    try:
        ttl = _ttl(parsed.query)
    except ValueError:
        return f"bad ttl in '{url}'"
    if not 0 <= ttl <= 255:
        return f"ttl {ttl} in '{url}' is not 0..255"
    return None


def _ttl(query: str) -> int:
    values = urllib.parse.parse_qs(query).get("ttl")
    return int(values[0]) if values else 0


def record_problem(path: Any) -> str | None:
    """Why a run cannot record to ``path`` (relative to the working directory), or ``None``.

    The target must not be a directory, its folder (or the nearest existing ancestor: the run
    creates the rest) must be writable (tried with a temporary file, so /proc and read-only
    mounts are caught), the disk must have
    :data:`MIN_FREE_BYTES` free, and an existing file is only overwritten if it is an LCM log
    (its first bytes are the LCM event magic) or empty."""
    return output_problem(path, "record", (LCM_LOG_MAGIC,), "an LCM log", "run.lcmlog")


def trace_problem(path: Any) -> str | None:
    """Why a run cannot write its tick trace (``--trace-ticks``) to ``path``, or ``None``."""
    return output_problem(path, "trace", (ZIP_MAGIC,), "an .npz file", "trace.npz")


#: First bytes of a zip archive (an ``.npz`` file).
ZIP_MAGIC = b"PK\x03\x04"


def output_problem(path: Any, what: str, magics: tuple[bytes, ...], kind: str,
                   example: str) -> str | None:
    """Why a run cannot write its ``what`` output (``record``, ``trace``) to ``path``, or
    ``None``: the checks of :func:`record_problem`, an existing file being overwritten only if
    it starts with one of ``magics`` (it is ``kind``) or is empty."""
    if path in (None, ""):
        return None
    if not isinstance(path, str):
        return f"{what} must be a path"
    target = Path(path).expanduser()
    if target.is_dir():
        return f"{what} target {target} is a directory; name a file, e.g. {target}/{example}"
    if target.exists():
        if not target.is_file():
            return f"{what} target {target} is not a regular file"
        try:
            with open(target, "rb") as fh:
                head = fh.read(4)
        except OSError as exc:
            return f"{what} target {target} cannot be read: {exc.strerror}"
        if head and head not in magics:
            return (f"{what} target {target} exists and is not {kind}; refusing to "
                    f"overwrite it (choose another path or delete it)")
    folder = target.parent if str(target.parent) else Path(".")
    # The run creates missing folders: the nearest existing ancestor must be a writable folder.
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    if not folder.is_dir():
        return f"{what} folder {folder} is not a directory"
    try:
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=".secact-write-test-")
        os.close(fd)
        os.unlink(tmp)
    except OSError as exc:
        return f"cannot write in {what} folder {folder}: {exc.strerror or exc}"
    try:
        free = shutil.disk_usage(folder).free
    except OSError:
        free = None
    if free is not None and free < MIN_FREE_BYTES:
        return (f"{what} folder {folder} has {free // (1024 * 1024)} MB free; at least "
                f"{MIN_FREE_BYTES // (1024 * 1024)} MB needed")
    return None


def build_graph(data: Any, lines: LineMap, registry: Registry, file: str) -> Graph:
    """Validate raw graph ``data`` completely; raise :class:`ConfigErrors` listing every error."""
    if not isinstance(data, dict):
        raise ConfigError("a graph file must be a mapping with 'nodes' and 'duration'",
                          file, lines.line(()))
    errors = [lines.error(p, msg) for p, msg in bad_values(data)]
    if errors:
        raise ConfigErrors(errors)
    errors += _schema_errors(data, GRAPH_SCHEMA, (), lines)
    if errors:
        raise ConfigErrors(errors)

    base_dir = Path(file).resolve().parent
    clock = data.get("clock", {})
    bus = data.get("bus", DEFAULT_URL)
    problem = bus_problem(bus)
    if problem:
        errors.append(lines.error(("bus",), problem))
    problem = record_problem(data.get("record"))
    if problem:
        errors.append(lines.error(("record",), problem))
    defaults = dict(data.get("defaults", {}))
    sim = defaults.get("simulator")
    if sim is not None:
        if sim not in registry.simulator_backends:
            errors.append(lines.error(("defaults", "simulator"), f"unknown simulator backend "
                                      f"'{sim}'{did_you_mean(sim, registry.simulator_backends)}"))
        elif not registry.simulator_backends[sim].available():
            be = registry.simulator_backends[sim]
            errors.append(lines.error(("defaults", "simulator"), f"simulator backend '{sim}' is "
                                      f"not available: {be.why_unavailable}"))
    robot = defaults.get("robot")
    if robot is not None and not _resolve(base_dir, robot).is_file():
        where = _resolve(base_dir, robot)
        near = ""
        folder = where if where.is_dir() else where.parent
        robots = (sorted(p.name for p in folder.iterdir() if p.suffix in (".yaml", ".yml", ".urdf"))
                  if folder.is_dir() else [])
        if where.is_dir():
            what = "a folder, not a robot file"
            near = f"; in it: {', '.join(robots[:6])}" if robots else ""
        else:
            what = "robot file not found"
            near = did_you_mean(where.name, robots) if robots else ""
        errors.append(lines.error(("defaults", "robot"), f"{what}: {where}{near}"))
    robot_file = _resolve(base_dir, robot) if robot is not None and _resolve(base_dir, robot).is_file() \
        else None
    if robot_file is not None:
        # Loaded and checked for physics here, so that no node meets an impossible robot.
        from .model.validate import check_robot_file
        problem = check_robot_file(robot_file) or load_graph_robot(robot_file)[1]
        if problem:   # a bad robot file, reported once
            raise ConfigErrors([lines.error(("defaults", "robot"), problem)])

    nodes: dict[str, NodeSpec] = {}
    writers: dict[str, str] = {}
    channel_types: dict[str, type] = {}
    meant: set[str] = set()   # channels of outputs that failed: no "never written" for them
    for name, raw in data["nodes"].items():
        path = ("nodes", name)
        tname = raw["type"]
        if tname not in registry.node_types:
            meant.update((raw.get("outputs") or {}).values())
            off = (f"; disabled plugin(s): {', '.join(registry.disabled)} (--disable, "
                   f"SECACT_DISABLE_PLUGINS)" if getattr(registry, "disabled", None) else "")
            errors.append(lines.error(path + ("type",), f"unknown node type '{tname}'"
                                      f"{did_you_mean(tname, registry.node_types)}{off}"))
            continue
        nt = registry.node_types[tname]
        params = raw.get("params") or {}
        perrs = _schema_errors(params, nt.params_schema, path + ("params",), lines)
        errors += perrs
        params = fill_defaults(nt.params_schema, params)
        inputs: dict[str, InputBinding] = {}
        for port, binding in (raw.get("inputs") or {}).items():
            if port not in nt.inputs:
                errors.append(lines.error(path + ("inputs", port), f"node type '{tname}' has "
                                          f"no input port '{port}'{did_you_mean(port, nt.inputs)}"))
                continue
            if isinstance(binding, str):
                binding = {"channel": binding}
            inputs[port] = InputBinding(port, binding["channel"], int(binding.get("delay", 0)),
                                        bool(binding.get("latest", False)))
        bad_ports = any(p not in nt.inputs for p in (raw.get("inputs") or {}))
        for port, spec in nt.inputs.items():
            if port not in inputs and not spec.optional and not bad_ports:
                errors.append(lines.error(path + ("inputs",), f"input port '{port}' of node "
                                          f"type '{tname}' must be bound to a channel"))
        outputs: dict[str, str] = {}
        for port, channel in (raw.get("outputs") or {}).items():
            if port not in nt.outputs:
                meant.add(channel)
                errors.append(lines.error(path + ("outputs", port), f"node type '{tname}' has "
                                          f"no output port '{port}'"
                                          f"{did_you_mean(port, nt.outputs)}"))
                continue
            if channel in writers:
                errors.append(lines.error(path + ("outputs", port), f"channel '{channel}' is "
                                          f"already written by node '{writers[channel]}'; a "
                                          f"channel has one writer"))
                continue
            writers[channel] = name
            channel_types[channel] = nt.outputs[port].msg_type
            outputs[port] = channel
        if getattr(nt.cls, "NEEDS_SIMULATOR", False) and not defaults.get("simulator"):
            # (it would fail as the node starts, exit 1, after the check and the other nodes)
            errors.append(lines.error(path + ("type",), (
                f"node type '{tname}' simulates the robot: set defaults.simulator "
                f"(installed: {', '.join(sorted(registry.simulator_backends)) or 'none'})")))
        if not perrs:
            for subpath, message in nt.cls.validate_params(params, base_dir, defaults) or []:
                errors.append(lines.error(path + ("params",) + tuple(subpath), message))
            # joint/link names in annotated params, robot data the node type needs
            errors += [lines.error(path + sp, m) for sp, m in node_robot_errors(nt, params, robot_file)]
        if not bad_ports:
            bound_in = {p: b.channel for p, b in inputs.items()}
            for subpath, message in _validate_wiring(nt.cls, bound_in, dict(outputs), params):
                errors.append(lines.error(path + tuple(subpath), message))
        nodes[name] = NodeSpec(name, tname, nt, params, inputs, outputs)

    edges: dict[str, set[str]] = {}
    read = {b.channel for node in nodes.values() for b in node.inputs.values()}
    unread = [c for c in writers if c not in read]
    for node in nodes.values():
        for port, b in node.inputs.items():
            ipath = ("nodes", node.name, "inputs", port)
            if b.channel not in writers:
                if b.channel in meant:
                    continue
                close = difflib.get_close_matches(b.channel, unread, n=1, cutoff=0.6)
                if close:
                    # a written channel nobody reads, spelt nearly alike: the typo may be on
                    # the writer's side (a did-you-mean to it would spread it to the readers)
                    w = writers[close[0]]
                    wport = next((pt for pt, c in nodes[w].outputs.items() if c == close[0]),
                                 None) if w in nodes else None
                    wline = lines.line(("nodes", w, "outputs") + ((wport,) if wport else ()))
                    errors.append(lines.error(ipath, (
                        f"channel '{b.channel}' is read but no node writes it; did you mean "
                        f"'{close[0]}'? (node '{w}' writes it"
                        + (f" at line {wline}" if wline else "")
                        + " and no node reads it: if that name is the misspelt one, mend it "
                          "there)")))
                    continue
                errors.append(lines.error(ipath, f"channel '{b.channel}' is read but no node "
                                          f"writes it{did_you_mean(b.channel, writers)}"))
                continue
            want = node.node_type.inputs[port].msg_type
            have = channel_types[b.channel]
            if want is not have:
                errors.append(lines.error(ipath, f"type mismatch on channel '{b.channel}': node "
                                          f"'{writers[b.channel]}' writes {have.__name__}, port "
                                          f"'{port}' reads {want.__name__}"))
            if b.delay == 0:
                edges.setdefault(writers[b.channel], set()).add(node.name)
    if errors:
        raise ConfigErrors(errors)
    names = list(nodes)
    cycle = _find_cycle(names, edges)
    if cycle:
        # Point at an input that closes the cycle: the reader of the last edge.
        reader, writer = cycle[-1], cycle[-2]
        port = next(p for p, b in nodes[reader].inputs.items()
                    if b.delay == 0 and writers.get(b.channel) == writer)
        raise ConfigErrors([lines.error(("nodes", reader, "inputs", port),
                                        "cycle with no delay: " + " -> ".join(cycle) +
                                        f"; declare a one-tick delay on one input, e.g. "
                                        f"{{channel: {nodes[reader].inputs[port].channel}, "
                                        f"delay: 1}}")])

    rate = float(clock.get("rate_hz", 1000.0))
    if int(round(float(data["duration"]) * rate)) < 1:   # (Graph.ticks)
        # (0 ticks ran, exit 0, and replaced the recording and the sink's data with empty ones)
        raise ConfigErrors([lines.error(("duration",), f"{float(data['duration']):g} s at "
                                        f"{rate:g} Hz is not one tick: a run needs at least one "
                                        f"period, {1.0 / rate:g} s")])
    checks = data.get("checks", {}) or {}
    return Graph(
        name=data.get("name") or Path(file).stem,
        file=file, base_dir=base_dir, bus=bus,
        channel_prefix=data.get("channel_prefix", ""),
        mode=clock.get("mode", "lockstep"),
        rate_hz=rate,
        duration=float(data["duration"]),
        timeout_s=float(clock.get("timeout_s", 10.0)),
        status_hz=float(clock.get("status_hz", 10.0)),
        record=data.get("record"),
        defaults=defaults, checks=checks, nodes=nodes,
        order=_topological_order(names, edges),
        channel_types=channel_types, writers=writers, lines=lines, data=data,
    )



def _validate_wiring(cls, inputs: dict, outputs: dict, params: dict) -> list:
    """A node type's ``validate_wiring``, given its params where it takes them (a wiring
    check that depends on a mode, e.g. an input a param makes needed)."""
    check = cls.validate_wiring
    if "params" in inspect.signature(check).parameters:
        return check(inputs, outputs, params=params) or []
    return check(inputs, outputs) or []


def load_graph(path: str | Path, registry: Registry, sets: Sequence[str] = ()) -> Graph:
    """Load and validate a graph file, applying ``--set`` overrides first."""
    file = str(path)
    data, lines = load_yaml(file)
    if isinstance(data, dict) and sets:
        apply_sets(data, sets, lines)
    return build_graph(data, lines, registry, file)
