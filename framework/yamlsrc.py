"""YAML loading that remembers where every key was written (file and line).

Only ``yaml.SafeLoader`` is used. Duplicate keys, which PyYAML silently collapses, are errors.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from .errors import ConfigError


class LineMap:
    """Maps key paths (tuples of keys and list indices) to the 1-based line they were written on."""

    def __init__(self, file: str):
        self.file = file
        self._lines: dict[tuple, int] = {}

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
        """A :class:`ConfigError` located at ``path``."""
        return ConfigError(message, self.file, self.line(path), path)


def _walk(node: yaml.Node, path: tuple, lines: LineMap) -> None:
    if isinstance(node, yaml.MappingNode):
        seen: dict[Any, int] = {}
        for key_node, value_node in node.value:
            key = key_node.value
            line = key_node.start_mark.line + 1
            if key in seen:
                raise ConfigError(f"duplicate key '{key}' (first written on line {seen[key]})",
                                  lines.file, line, path + (key,))
            seen[key] = line
            lines.set(path + (key,), line)
            _walk(value_node, path + (key,), lines)
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            lines.set(path + (i,), item.start_mark.line + 1)
            _walk(item, path + (i,), lines)


def load_yaml(path: str | Path, text: str | None = None) -> tuple[Any, LineMap]:
    """Load a YAML file safely; return the data and a :class:`LineMap` of its keys."""
    path = str(path)
    if text is None:
        try:
            text = Path(path).read_text()
        except FileNotFoundError:
            raise ConfigError("file not found", path) from None
        except OSError as exc:
            raise ConfigError(f"cannot read: {exc.strerror}", path) from None
    lines = LineMap(path)
    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
        data = yaml.safe_load(text)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark else None
        raise ConfigError(f"invalid YAML: {exc.problem or exc.context}", path, line) from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"invalid YAML: {exc}", path) from None
    if root is not None:
        lines.set((), root.start_mark.line + 1)
        _walk(root, (), lines)
    return data, lines
