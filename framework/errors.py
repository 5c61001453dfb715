"""Error types with a location, so every user-facing message names file, line and key path."""
from __future__ import annotations

import difflib
from typing import Iterable, Sequence


def did_you_mean(word: str, choices: Iterable[str]) -> str:
    """A ``"; did you mean 'x'?"`` suffix for the closest choice, or a list of valid choices."""
    choices = sorted(set(choices))
    same = [c for c in choices if c.lower() == word.lower()]   # 'Right_Shoulder_X'
    close = same[:1] or difflib.get_close_matches(word, choices, n=1, cutoff=0.6)
    if close:
        return f"; did you mean '{close[0]}'?"
    if choices and len(choices) <= 12:
        return "; expected one of: " + ", ".join(choices)
    return ""


def format_path(path: Sequence) -> str:
    """A key path as the user writes it in ``--set``: ``nodes.ff.params.gains[2]``."""
    out = ""
    for part in path:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out or "<top>"


class InputError(ValueError):
    """A robot, motion or push file (or a value taken from one) that cannot be used, found
    where it is read rather than by the graph's validation: the message names the file and
    the joint, link or column; the CLI prints it on one line and exits with code 2."""


class ConfigError(Exception):
    """A bad configuration: the CLI prints it on one line and exits with code 2."""

    def __init__(self, message: str, file: str | None = None, line: int | None = None,
                 path: Sequence = ()):
        self.message = message
        self.file = file
        self.line = line
        self.path = tuple(path)
        super().__init__(str(self))

    def __str__(self) -> str:
        where = self.file or "<config>"
        if self.line is not None:
            where += f":{self.line}"
        key = f" {format_path(self.path)}:" if self.path else ""
        return f"{where}:{key} {self.message}"


def located(message: str, path) -> ConfigError:
    """A :class:`ConfigError` of file ``path`` from a reader's ``message``, the file (and line)
    named once: a message that starts with ``path`` (``"path:12: what"``) keeps its own line."""
    path = str(path)
    if message.startswith(path) and ": " in message:
        where, rest = message.split(": ", 1)
        return ConfigError(rest, where)
    return ConfigError(message, path)


class ConfigErrors(ConfigError):
    """Several configuration errors found in one validation pass (each printed on its own line)."""

    def __init__(self, errors: list[ConfigError]):
        self.errors = errors
        first = errors[0]
        super().__init__(first.message, first.file, first.line, first.path)

    def __str__(self) -> str:
        return "\n".join(str(e) for e in self.errors)


class PluginError(Exception):
    """A plugin that cannot be loaded or whose hooks are invalid; the message names the plugin."""
