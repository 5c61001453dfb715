"""YAML loading that remembers where every key was written (file and line), and that a file
cannot abuse.

Only ``yaml.SafeLoader`` semantics are used (no tags that build Python objects), with two
changes that every loader of the project shares through :class:`Loader`:

- YAML 1.2 floats: ``1e-3``, ``1e12``, ``1.0e12`` are numbers (PyYAML's YAML 1.1 rules read
  them as strings because they lack a dot or an exponent sign);
- duplicate keys, which PyYAML silently collapses, are errors (in :func:`load_yaml`).

And limits, so that a file is read in bounded time and memory and never crashes the reader:
:data:`MAX_BYTES` per file (:func:`read_text`; only regular files, UTF-8 only, with a clear
error for UTF-16/32 and other encodings that never echoes the file's contents),
:data:`MAX_NODES` nodes after alias expansion (billion laughs) and :data:`MAX_DEPTH` levels of
nesting (the parser and every consumer recurse).
"""
from __future__ import annotations

import math
import re
import stat
from pathlib import Path
from typing import Any

import yaml

from .errors import ConfigError

#: Largest file a loader reads, bytes (graphs, robot files, push files are a few kB).
MAX_BYTES = 4 * 1024 * 1024
#: Largest number of nodes a document may have once aliases are expanded.
MAX_NODES = 200_000
#: Deepest nesting of mappings and sequences.
MAX_DEPTH = 64


try:
    from yaml.cyaml import CParser as _CParser
except ImportError:  # PyYAML built without libyaml
    _CParser = None


if _CParser is not None:
    class _SafeBase(yaml.composer.Composer, _CParser, yaml.constructor.SafeConstructor,
                    yaml.resolver.Resolver):
        """``yaml.SafeLoader`` with libyaml's scanner and parser (about 6x faster on the
        project's files: a run parses its robot and motion files several times) and PyYAML's
        own composer, constructor and resolver, so documents, line marks and the safe types
        are the same. The composer stays PyYAML's because the C one recurses on the C stack:
        a deeply nested file would crash the process where this one raises RecursionError."""

        def __init__(self, stream):
            _CParser.__init__(self, stream)
            yaml.composer.Composer.__init__(self)
            yaml.constructor.SafeConstructor.__init__(self)
            yaml.resolver.Resolver.__init__(self)
else:
    _SafeBase = yaml.SafeLoader


class Loader(_SafeBase):
    """``yaml.SafeLoader`` that reads YAML 1.2 floats (``1e-3``, ``1.0e12``) as numbers."""


# PyYAML's resolvers are class-level dicts shared with SafeLoader: copy before adding.
Loader.yaml_implicit_resolvers = {k: list(v) for k, v in
                                  yaml.SafeLoader.yaml_implicit_resolvers.items()}
_FLOAT_12 = re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+
                        |[-+]?\.[0-9][0-9_]*(?:[eE][-+]?[0-9]+)?)$""", re.X)
for _ch in "-+0123456789.":
    Loader.yaml_implicit_resolvers.setdefault(_ch, []).insert(
        0, ("tag:yaml.org,2002:float", _FLOAT_12))


def _describe_encoding(raw: bytes) -> str | None:
    if raw.startswith((b"\xff\xfe\x00\x00", b"\x00\x00\xfe\xff")):
        return "UTF-32"
    if raw.startswith((b"\xff\xfe", b"\xfe\xff")):
        return "UTF-16"
    if len(raw) >= 4 and raw[1:4:2] == b"\x00\x00" and raw[0:1] != b"\x00":
        return "UTF-16 (no byte-order mark)"
    return None


def read_text(path: str | Path, what: str = "file", max_bytes: int = MAX_BYTES) -> str:
    """The text of a UTF-8 file of at most ``max_bytes``; :class:`ConfigError` naming the file
    (and never quoting it) otherwise. Devices, directories and FIFOs are refused unread."""
    path = str(path)
    try:
        st = Path(path).stat()
    except FileNotFoundError:
        raise ConfigError(f"{what} not found", path) from None
    except OSError as exc:
        raise ConfigError(f"cannot read {what}: {exc.strerror}", path) from None
    if stat.S_ISDIR(st.st_mode):
        raise ConfigError(f"{what} is a directory", path)
    if not stat.S_ISREG(st.st_mode):
        raise ConfigError(f"{what} is not a regular file (a device or a pipe?)", path)
    if st.st_size > max_bytes:
        raise ConfigError(f"{what} is {st.st_size} bytes; the limit is {max_bytes}", path)
    try:
        with open(path, "rb") as fh:
            raw = fh.read(max_bytes + 1)
    except OSError as exc:
        raise ConfigError(f"cannot read {what}: {exc.strerror}", path) from None
    if len(raw) > max_bytes:
        raise ConfigError(f"{what} is larger than the limit of {max_bytes} bytes", path)
    enc = _describe_encoding(raw)
    if enc:
        raise ConfigError(f"{what} is {enc} text; save it as UTF-8", path)
    if raw.startswith(b"\xef\xbb\xbf"):
        raw = raw[3:]
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw[:exc.start].count(b"\n") + 1
        raise ConfigError(f"{what} is not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset "
                          f"{exc.start}); save it as UTF-8", path, line) from None
    if "\x00" in text:
        line = text[:text.index("\x00")].count("\n") + 1
        raise ConfigError(f"{what} contains a NUL byte: not a text file", path, line)
    return text


def _check_size(root: yaml.Node, file: str) -> None:
    """Refuse documents that expand (through aliases) beyond :data:`MAX_NODES` or nest deeper
    than :data:`MAX_DEPTH`; iterative, memoised per node, so it is linear in the file."""
    size: dict[int, int] = {}
    # Post-order walk without recursion: (node, depth, children pushed?).
    stack = [(root, 1, False)]
    on_path: set[int] = set()
    while stack:
        node, depth, expanded = stack.pop()
        nid = id(node)
        if nid in size and not expanded:
            continue
        if depth > MAX_DEPTH:
            raise ConfigError(f"nesting deeper than {MAX_DEPTH} levels", file,
                              node.start_mark.line + 1)
        if isinstance(node, yaml.MappingNode):
            children = [c for kv in node.value for c in kv]
        elif isinstance(node, yaml.SequenceNode):
            children = list(node.value)
        else:
            size[nid] = 1
            continue
        if not expanded:
            if nid in on_path:   # recursive alias: an anchor used inside itself
                raise ConfigError("recursive alias", file, node.start_mark.line + 1)
            on_path.add(nid)
            stack.append((node, depth, True))
            stack.extend((c, depth + 1, False) for c in children if id(c) not in size)
            continue
        on_path.discard(nid)
        total = 1 + sum(size.get(id(c), 1) for c in children)
        if total > MAX_NODES:
            raise ConfigError(f"the document holds more than {MAX_NODES:,} values (YAML nodes, "
                              f"aliases expanded), the most a secact YAML file may: a long "
                              f"recorded motion belongs in a .csv or .npz file (any length), "
                              f"or aliases are repeated inside aliases", file,
                              node.start_mark.line + 1)
        size[nid] = total


def compose(text: str, file: str, walk=None):
    """Parse ``text`` into ``(node, data)`` with :class:`Loader`, under the size limits;
    :class:`ConfigError` with the line of a syntax error (the message names the problem, not
    the offending text). ``walk(node)`` sees the node tree before it is constructed (which
    flattens merge keys ``<<`` into the mappings, their keys looking like duplicates)."""
    loader = Loader(text)
    try:
        root = loader.get_single_node()
        if root is not None:
            _check_size(root, file)
            if walk is not None:
                walk(root)
        data = loader.construct_document(root) if root is not None else None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark else None
        raise ConfigError(f"invalid YAML: {_yaml_problem(exc, text, mark)}", file, line) from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"invalid YAML: {type(exc).__name__}", file) from None
    except RecursionError:
        raise ConfigError(f"nesting deeper than {MAX_DEPTH} levels", file) from None
    finally:
        loader.dispose()
    return root, data


def _yaml_problem(exc: yaml.MarkedYAMLError, text: str, mark) -> str:
    """PyYAML's problem in words a user acts on: a tab where YAML wants spaces, a second
    document (PyYAML: "but found another document")."""
    problem = exc.problem or exc.context or "unreadable"
    if mark is not None and "cannot start any token" in problem:
        lines = text.splitlines()
        row = lines[mark.line] if mark.line < len(lines) else ""
        if mark.column < len(row) and row[mark.column] == "\t":
            return "a tab (YAML indents and separates with spaces only; replace the tab)"
    if "found another document" in problem:
        return ("a second document ('---' again): a secact file holds one (remove the '---' "
                "and what follows, or put it in a file of its own)")
    return problem


def safe_load(text: str, file: str = "<text>") -> Any:
    """``yaml.safe_load`` with YAML 1.2 floats and the size limits (for ``--set`` values and
    small files)."""
    return compose(text, file)[1]


class LineMap:
    """Maps key paths (tuples of keys and list indices) to the 1-based line they were written on."""

    def __init__(self, file: str):
        self.file = file
        self._lines: dict[tuple, int] = {}
        #: key paths set on the command line (``--set``), with the expression that set them
        self._overrides: dict[tuple, str] = {}

    def override(self, path: tuple, expr: str) -> None:
        """Record that ``path`` was set by ``--set expr``: its errors point there, not at a
        line of the file that does not hold the value."""
        self._overrides[tuple(path)] = expr

    def set(self, path: tuple, line: int) -> None:
        """Record that ``path`` was written at ``line``."""
        self._lines[path] = line

    def line(self, path) -> int | None:
        """The line of ``path`` or of its nearest written ancestor."""
        path = tuple(path)
        while path:
            if path in self._lines:
                return self._lines[path]
            path = path[:-1]
        return self._lines.get((), None)

    def error(self, path, message: str) -> ConfigError:
        """A :class:`ConfigError` located at ``path`` (at the ``--set`` that set it or an
        ancestor of it, if one did)."""
        path = tuple(path)
        if "--set" not in message:
            expr = next((self._overrides[path[:i]] for i in range(len(path), 0, -1)
                         if path[:i] in self._overrides), None)
            if expr is None and path and path not in self._lines:
                # a key the file does not have, made by a --set below it (--set clck.rate_hz=10)
                expr = next((e for p, e in self._overrides.items() if p[:len(path)] == path),
                            None)
            if expr is not None:
                return ConfigError(f"{message} (from --set {expr})", "<command line>", None,
                                   path)
        return ConfigError(message, self.file, self.line(path), path)


def not_a_name(key: Any, what: str = "key") -> str:
    """Why a ``what`` (a key, a list item) that YAML read as a number, a bool or null is not a
    name, with a fix."""
    if key is None:
        return f"an empty {what} (null) is not a name: write the name"
    if isinstance(key, bool):
        return (f"{what} read as {'true' if key else 'false'}: unquoted, YAML reads "
                f"on/off/yes/no/true/false as a yes/no value, not a name: quote it (\"on\")")
    if isinstance(key, (int, float)):
        return (f"{what} {key} is a number, not a name: quote it (\"{key}\") or write a "
                f"name, e.g. 'n{str(key).replace('.', '_').replace('-', '_')}'")
    return f"{what} {key!r} is not a name: write a name"


def _walk(root: yaml.Node, lines: LineMap) -> None:
    # Iterative (a file must not be able to exhaust the Python stack); depth is bounded by
    # _check_size already.
    stack = [(root, ())]
    while stack:
        node, path = stack.pop()
        if isinstance(node, yaml.MappingNode):
            seen: dict[Any, int] = {}
            for key_node, value_node in node.value:
                key = key_node.value
                line = key_node.start_mark.line + 1
                if not isinstance(key_node, yaml.ScalarNode):
                    raise ConfigError("a key must be a plain value, not a mapping or a list",
                                      lines.file, line, path)
                if key in seen:
                    raise ConfigError(f"duplicate key '{key}' (first written on line "
                                      f"{seen[key]})", lines.file, line, path + (key,))
                seen[key] = line
                lines.set(path + (key,), line)
                stack.append((value_node, path + (key,)))
        elif isinstance(node, yaml.SequenceNode):
            for i, item in enumerate(node.value):
                lines.set(path + (i,), item.start_mark.line + 1)
                stack.append((item, path + (i,)))


def load_yaml(path: str | Path, text: str | None = None) -> tuple[Any, LineMap]:
    """Load a YAML file safely; return the data and a :class:`LineMap` of its keys."""
    path = str(path)
    if text is None:
        text = read_text(path)
    lines = LineMap(path)

    def walk(root):
        lines.set((), root.start_mark.line + 1)
        _walk(root, lines)
    _, data = compose(text, path, walk)
    return data, lines


#: Largest magnitude of a number in a loaded file (1e300 is a typo, and overflows downstream).
MAX_NUMBER = 1e15


def bad_values(value: Any, path: tuple = ()):
    """``(key path, message)`` of each value no loaded document may hold: NaN and infinities
    (JSON schema bounds never reject NaN, every comparison with it is false, and an infinity
    would pass every ``minimum``), numbers beyond :data:`MAX_NUMBER`, and keys that are not
    strings (``123:`` or ``~:`` as a name). For graphs, push files and whatever else a plugin
    loads with :func:`safe_load`. Iterative: a stack is cheaper than recursion."""
    stack = [(value, path)]
    while stack:
        v, p = stack.pop()
        if isinstance(v, float) and not math.isfinite(v):
            yield p, ("NaN is not a valid value" if math.isnan(v) else
                      "an infinite value is not valid here; give a finite number")
        elif isinstance(v, (int, float)) and not isinstance(v, bool) and abs(v) > MAX_NUMBER:
            yield p, f"{v:g} is too large to be meant (|value| <= {MAX_NUMBER:g})"
        elif isinstance(v, dict):
            for k, sub in v.items():
                if not isinstance(k, str):
                    yield p + (k,), not_a_name(k)
                    continue
                stack.append((sub, p + (k,)))
        elif isinstance(v, list):
            stack.extend((sub, p + (i,)) for i, sub in enumerate(v))
