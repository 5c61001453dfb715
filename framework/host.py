"""The plugin host: loads plugins from the ``secact`` entry-point group with pluggy, validates
their hooks and collects what they contribute into a :class:`Registry`.

Plugins are disabled by name (the entry-point name or the distribution name) with the CLI flag
``--disable NAME`` or the environment variable ``SECACT_DISABLE_PLUGINS=name1,name2``.
"""
from __future__ import annotations

import inspect
import logging
import os
import traceback
from dataclasses import dataclass, field
from importlib import metadata
from typing import Any, Iterable

import jsonschema
import pluggy

from . import hookspecs
from .errors import PluginError, did_you_mean, format_path
from .node import Node
from .records import CliCommand, NodeType, PortSpec, SimulatorBackend

log = logging.getLogger(__name__)

#: Sub-commands of the CLI itself; a plugin's command may not take these names.
BUILTIN_COMMANDS = ("run", "check", "tune", "replay", "plugins", "schema")

ENTRY_POINT_GROUP = "secact"
DISABLE_ENV = "SECACT_DISABLE_PLUGINS"


@dataclass
class PluginInfo:
    """What the host knows of one loaded plugin (shown by ``secact plugins``)."""

    name: str
    distribution: str
    version: str
    module: str
    hooks: list[str] = field(default_factory=list)
    node_types: list[str] = field(default_factory=list)
    simulator_backends: list[str] = field(default_factory=list)
    cli_commands: list[str] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        """A JSON-ready dict."""
        return dict(self.__dict__)


@dataclass
class Registry:
    """Everything the loaded plugins contribute, by name."""

    node_types: dict[str, NodeType] = field(default_factory=dict)
    node_type_plugin: dict[str, str] = field(default_factory=dict)
    simulator_backends: dict[str, SimulatorBackend] = field(default_factory=dict)
    cli_commands: dict[str, CliCommand] = field(default_factory=dict)
    plugins: list[PluginInfo] = field(default_factory=list)
    #: entry points not loaded because they were disabled (a node type they bring is unknown)
    disabled: list[str] = field(default_factory=list)

    def node_type(self, name: str) -> NodeType:
        """The node type called ``name``; ``KeyError`` with a did-you-mean if unknown."""
        try:
            return self.node_types[name]
        except KeyError:
            raise KeyError(f"unknown node type '{name}'{did_you_mean(name, self.node_types)}") from None

    def simulator_backend(self, name: str) -> SimulatorBackend:
        """The simulator backend called ``name``; ``KeyError`` with a did-you-mean if unknown."""
        try:
            return self.simulator_backends[name]
        except KeyError:
            raise KeyError(f"unknown simulator backend '{name}'"
                           f"{did_you_mean(name, self.simulator_backends)}") from None


def disabled_from_env() -> set[str]:
    """Plugin names listed in ``SECACT_DISABLE_PLUGINS``."""
    return {n.strip() for n in os.environ.get(DISABLE_ENV, "").split(",") if n.strip()}


def _hook_names() -> set[str]:
    return {n for n in dir(hookspecs) if n.startswith("secact_")}


def _where_defined(fn: Any) -> str:
    """`` (file:line)`` of a function's definition, or ``""``."""
    try:
        return f" ({inspect.getsourcefile(fn)}:{inspect.getsourcelines(fn)[1]})"
    except (OSError, TypeError):
        return ""


def _validate_module_hooks(plugin_name: str, obj: Any) -> list[str]:
    """Names of the hooks ``obj`` implements; :class:`PluginError` for unknown or unmarked ones."""
    known = _hook_names()
    found = []
    for attr in dir(obj):
        if not attr.startswith("secact_"):
            continue
        fn = getattr(obj, attr)
        if not callable(fn):
            continue
        if attr not in known:
            raise PluginError(f"plugin '{plugin_name}': '{attr}' is not a secact hook"
                              f"{did_you_mean(attr, known)}")
        if not hasattr(fn, "secact_impl"):
            raise PluginError(f"plugin '{plugin_name}': hook '{attr}' is not marked with "
                              f"@secact.hookimpl")
        spec_args = set(inspect.signature(getattr(hookspecs, attr)).parameters)
        impl_args = set(inspect.signature(fn).parameters)
        extra = impl_args - spec_args
        if extra:
            raise PluginError(f"plugin '{plugin_name}': hook '{attr}'{_where_defined(fn)} takes "
                              f"unknown argument(s) {sorted(extra)}; the spec takes "
                              f"{sorted(spec_args) or 'none'}")
        found.append(attr)
    return found


#: Frames of these files are the host's, not the plugin's: a fault's location skips them.
_OWN_FILES = {os.path.abspath(__file__),
              os.path.join(os.path.dirname(os.path.abspath(__file__)), "records.py")}


def import_location(exc: BaseException) -> str:
    """``file:line`` where importing a plugin failed: the offending line of a SyntaxError, else
    the deepest frame of the traceback outside Python's import machinery (the plugin's own line
    that raised or imported the missing module); ``""`` when there is none."""
    if isinstance(exc, SyntaxError) and exc.filename:
        return f"{exc.filename}:{exc.lineno}"
    frames = [f for f in traceback.extract_tb(exc.__traceback__)
              if not f.filename.startswith("<") and "importlib" not in f.filename
              and os.path.abspath(f.filename) not in _OWN_FILES]
    return f"{frames[-1].filename}:{frames[-1].lineno}" if frames else ""


def _plugin_line(exc: BaseException, plugin: Any) -> str:
    """``file:line`` of the deepest frame of ``exc``'s traceback in the plugin's own folder
    (where its hook called a helper that raised: the plugin's call, not the helper's line);
    ``""`` when no frame is there."""
    file = getattr(plugin, "__file__", None)
    if not file:
        return ""
    folder = os.path.dirname(os.path.abspath(file)) + os.sep
    frames = [f for f in traceback.extract_tb(exc.__traceback__)
              if os.path.abspath(f.filename).startswith(folder)]
    return f"{frames[-1].filename}:{frames[-1].lineno}" if frames else ""


def _one_line(exc: BaseException) -> str:
    """The exception's message without the source excerpt a SyntaxError carries."""
    if isinstance(exc, SyntaxError):
        return exc.msg
    return str(exc).splitlines()[0] if str(exc) else ""


def schema_problem(schema: Any) -> str | None:
    """Why ``schema`` is not a valid JSON schema (draft 2020-12), with the path into it, e.g.
    ``at properties.gain.minimum: 'a' is not of type 'number'``; None when it is valid."""
    meta = jsonschema.Draft202012Validator(jsonschema.Draft202012Validator.META_SCHEMA)
    try:
        err = jsonschema.exceptions.best_match(meta.iter_errors(schema))
    except Exception as exc:  # a schema the meta-validator cannot even walk (not a mapping ...)
        return str(exc)
    if err is not None:
        return f"at {format_path(tuple(err.path))}: {err.message}"
    return _default_problem(schema, ())


def _default_problem(schema: Any, path: tuple) -> str | None:
    """A ``default`` that its own property's schema refuses (``minimum: 0, default: -1``: a
    node got -1 unasked), with the path to it; the properties of nested objects too."""
    if not isinstance(schema, dict):
        return None
    for key, sub in (schema.get("properties") or {}).items():
        if not isinstance(sub, dict):
            continue
        where = path + ("properties", key)
        if "default" in sub:
            rest = {k: v for k, v in sub.items() if k != "default"}
            err = jsonschema.exceptions.best_match(
                jsonschema.Draft202012Validator(rest).iter_errors(sub["default"]))
            if err is not None:
                return (f"at {format_path(where + ('default',))}: the default "
                        f"{sub['default']!r} fails its own schema: {err.message}")
        deeper = _default_problem(sub, where)
        if deeper:
            return deeper
    return None


def _check_port(plugin: str, node: str, port: str, spec: Any) -> None:
    if not isinstance(spec, PortSpec) or not hasattr(spec.msg_type, "_get_packed_fingerprint"):
        raise PluginError(f"plugin '{plugin}': node type '{node}' port '{port}' must be a "
                          f"PortSpec of an lcm-gen message type")


def _check_node_type(plugin: str, nt: NodeType) -> None:
    if not (inspect.isclass(nt.cls) and issubclass(nt.cls, Node)):
        raise PluginError(f"plugin '{plugin}': node type '{nt.name}' class must derive from "
                          f"secact.node.Node")
    problem = schema_problem(dict(nt.params_schema))
    if problem is not None:
        raise PluginError(f"plugin '{plugin}': node type '{nt.name}' has an invalid params "
                          f"schema {problem}")
    for port, spec in {**nt.inputs, **nt.outputs}.items():
        _check_port(plugin, nt.name, port, spec)


def _check_backend(plugin: str, be: SimulatorBackend) -> None:
    """The conformance options and tolerances a backend declares must be ones the suite uses."""
    from .testing.defaults import DEFAULT_OPTIONS, DEFAULT_TOLERANCES
    for what, declared, known in (("options", be.options, DEFAULT_OPTIONS),
                                  ("tolerances", be.tolerances, DEFAULT_TOLERANCES)):
        for key in declared or {}:
            if key not in known:
                raise PluginError(f"plugin '{plugin}': simulator backend '{be.name}' declares "
                                  f"unknown conformance {what} '{key}'{did_you_mean(key, known)}")
    for key, opts in (be.options or {}).items():
        if not isinstance(opts, dict):
            raise PluginError(f"plugin '{plugin}': simulator backend '{be.name}' options "
                              f"'{key}' must be a dict of keyword options for create()")


#: The distribution of the builtin plugins.
BUILTIN_DISTRIBUTION = "secact"


def _said(dist: str, version: str) -> str:
    builtin = " (builtin)" if dist == BUILTIN_DISTRIBUTION else ""
    return f"{dist}{' ' + version if version else ''}{builtin}"


def _name_clash(name: str, this: tuple, other: tuple) -> str:
    """Two distributions that name a plugin alike: the message naming both, and the way out
    (the third party's renamed, or left out by its distribution)."""
    third = [d for d in (this, other) if d[0] != BUILTIN_DISTRIBUTION] or [this]
    return (f"plugin name '{name}' is taken twice: by {_said(*other)} and by {_said(*this)}; a "
            f"plugin's name is its entry point's name (under [project.entry-points.secact]) and "
            f"must be unique: rename it in {third[0][0]}, or leave that distribution out with "
            f"--disable {third[0][0]}")


def _provided_twice(what: str, item: str, plugin: str, first: str, plugins) -> str:
    """A node type or backend two plugins provide: both named with their distributions, the
    third party's named as the one to change (it may have registered first)."""
    info = {p.name: p for p in plugins}
    pair = [(n, info[n].distribution if n in info else "?",
             info[n].version if n in info else "") for n in (plugin, first)]
    third = [t for t in pair if t[1] != BUILTIN_DISTRIBUTION] or pair[:1]
    return (f"{what} '{item}' is provided by two plugins: '{pair[1][0]}' ({_said(*pair[1][1:])}) "
            f"and '{pair[0][0]}' ({_said(*pair[0][1:])}): rename it in plugin '{third[0][0]}', "
            f"or leave that plugin out with --disable {third[0][0]}")


class Host:
    """Loads plugins and builds the :class:`Registry`.

    ``extra_plugins`` are ``(name, module_or_object)`` pairs registered in addition to the
    entry points (used by tests and embedding applications); ``disable`` names plugins to skip.
    """

    def __init__(self, disable: Iterable[str] = (), extra_plugins: Iterable[tuple[str, Any]] = (),
                 load_entry_points: bool = True):
        self.pm = pluggy.PluginManager("secact")
        self.pm.add_hookspecs(hookspecs)
        self.disabled = set(disable) | disabled_from_env()
        self.registry = Registry()
        if load_entry_points:
            self._load_entry_points()
        for name, obj in extra_plugins:
            self._register(name, obj, distribution="<embedded>", version="")
        self._collect()

    def _load_entry_points(self) -> None:
        seen: dict[str, tuple] = {}      # plugin name -> (distribution, version)
        dists: set[str] = set()
        for ep in sorted(metadata.entry_points(group=ENTRY_POINT_GROUP), key=lambda e: e.name):
            dist = ep.dist.name if ep.dist else "<unknown>"
            version = ep.dist.version if ep.dist else ""
            dists.add(dist)
            if dist in self.disabled:   # (before the clash: --disable DIST is its way out)
                self.registry.disabled.append(ep.name)
                continue
            if ep.name in seen:
                if seen[ep.name][0] == dist:
                    continue  # the same distribution seen twice on sys.path
                # two distributions name a plugin alike: whichever came first had replaced the
                # other without a word (a third party's `sil` hid the builtin SIL technique)
                raise PluginError(_name_clash(ep.name, (dist, version), seen[ep.name]))
            seen[ep.name] = (dist, version)
            if ep.name in self.disabled or dist in self.disabled:
                self.registry.disabled.append(ep.name)
                continue
            try:
                obj = ep.load()
            except Exception as exc:  # a plugin that fails to import names itself
                where = import_location(exc)
                raise PluginError(f"plugin '{ep.name}' (distribution {dist}): cannot import "
                                  f"'{ep.value}'{' at ' + where if where else ''}: "
                                  f"{type(exc).__name__}: {_one_line(exc)}; disable it with "
                                  f"--disable {ep.name}") from exc
            self._register(ep.name, obj, dist, ep.dist.version if ep.dist else "")
        for name in sorted(self.disabled - set(seen) - dists):
            log.warning("disable: no plugin is named %r (plugins: %s)", name,
                        ", ".join(sorted(seen)))

    def _register(self, name: str, obj: Any, distribution: str, version: str) -> None:
        if any(p.name == name for p in self.registry.plugins):
            other = next(p for p in self.registry.plugins if p.name == name)
            raise PluginError(_name_clash(name, (distribution, version),
                                          (other.distribution, other.version)))
        hooks = _validate_module_hooks(name, obj)
        try:
            self.pm.register(obj, name=name)
        except pluggy.PluginValidationError as exc:
            raise PluginError(f"plugin '{name}': {exc}") from None
        module = getattr(obj, "__name__", type(obj).__name__)
        self.registry.plugins.append(PluginInfo(name, distribution, version, module, hooks))

    def _contributions(self, hook_name: str, record_type: type):
        """(plugin name, plugin info, record) for every record a hook returns, type-checked."""
        by_name = {p.name: p for p in self.registry.plugins}
        for impl in getattr(self.pm.hook, hook_name).get_hookimpls():
            try:
                records = list(impl.function() or [])
            except Exception as exc:  # e.g. a NodeType with a bad kind: name the plugin's line
                where = _plugin_line(exc, impl.plugin) or import_location(exc)
                raise PluginError(f"plugin '{impl.plugin_name}': {hook_name}() raised"
                                  f"{' at ' + where if where else ''}: {type(exc).__name__}: "
                                  f"{_one_line(exc)}") from exc
            for record in records:
                if not isinstance(record, record_type):
                    raise PluginError(f"plugin '{impl.plugin_name}': {hook_name} returned "
                                      f"{type(record).__name__}, not a {record_type.__name__}")
                yield impl.plugin_name, by_name[impl.plugin_name], record

    def _collect(self) -> None:
        reg = self.registry
        for name, info, nt in self._contributions("secact_node_types", NodeType):
            _check_node_type(name, nt)
            if nt.name in reg.node_types:
                raise PluginError(_provided_twice("node type", nt.name, name,
                                                  reg.node_type_plugin[nt.name], reg.plugins))
            reg.node_types[nt.name] = nt
            reg.node_type_plugin[nt.name] = name
            info.node_types.append(nt.name)
        for name, info, be in self._contributions("secact_simulator_backends", SimulatorBackend):
            _check_backend(name, be)
            if be.name in reg.simulator_backends:
                first = next((p.name for p in reg.plugins if be.name in p.simulator_backends),
                             "?")
                raise PluginError(_provided_twice("simulator backend", be.name, name, first,
                                                  reg.plugins))
            reg.simulator_backends[be.name] = be
            info.simulator_backends.append(be.name)
        for name, info, cmd in self._contributions("secact_cli_commands", CliCommand):
            if cmd.name in BUILTIN_COMMANDS or cmd.name in reg.cli_commands:
                raise PluginError(f"plugin '{name}': command '{cmd.name}' is already taken")
            reg.cli_commands[cmd.name] = cmd
            info.cli_commands.append(cmd.name)
