"""The files a command writes, checked against each other and against what it reads, before
anything is written: ``secact export L --mcap L`` had shrunk a 2.5 MB log to 12 kB, a sink
whose path was its own graph file had replaced the graph with a zip, ``--summary-json`` onto
``--record`` had left the summary where the log was said to be."""
from __future__ import annotations

import os
from pathlib import Path
from typing import Iterable

from .errors import ConfigError


def _same(a: Path, b: Path) -> bool:
    try:
        if a.exists() and b.exists():
            return os.path.samefile(a, b)
    except OSError:
        pass
    return a.resolve() == b.resolve()


def _device(path: Path) -> bool:
    """A path that is not a file one loses (``/dev/null``, a terminal)."""
    try:
        return path.exists() and not path.is_file() and not path.is_dir()
    except OSError:
        return False


def _unwritable(path: Path) -> str | None:
    """Why ``path`` cannot be written as a file (a folder there, or a nearest existing folder
    above it that this process may not write in), or ``None``."""
    if path.is_dir():
        return "a folder, not a file: give the file's name"
    parent = path.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        return f"{parent} is not a folder"
    if not os.access(parent, os.W_OK | os.X_OK):
        return f"cannot write in {parent} (permission denied)"
    return None


def check_output_files(outputs: Iterable[tuple[str, str | Path | None]],
                       inputs: Iterable[tuple[str, str | Path | None]] = (),
                       where: str | None = None, fix: str | None = None) -> None:
    """Raise :class:`ConfigError` when two of ``outputs`` (``(what, path)``; ``None`` or ``""``
    skipped) are one file, or an output is one of ``inputs``; ``where`` names the file the
    error is reported against (the graph; default: the output's own path); ``fix`` is the
    suggestion that ends the message (default: give it another path)."""
    outs = [(what, Path(p)) for what, p in outputs if p]
    ins = [(what, Path(p)) for what, p in inputs if p]
    for i, (what, path) in enumerate(outs):
        if _device(path):
            continue
        problem = _unwritable(path)
        if problem:   # said now, not after the work (a report had computed 10 s first)
            raise ConfigError(f"{what}: {problem}", str(path))
        for other, opath in outs[:i]:
            if _same(path, opath):
                raise ConfigError(f"{what} and {other} are one file: the one written last "
                                  f"would replace the other; {fix or 'give each its own path'}",
                                  where or str(path))
        for other, ipath in ins:
            if _same(path, ipath):
                raise ConfigError(f"{what} would overwrite {other}, which this command reads: "
                                  f"{fix or 'give it another path'}", where or str(path))


def node_output_files(graph, local: Iterable[str]) -> list[tuple[str, Path]]:
    """``(what, path)`` of every file the nodes ``local`` of ``graph`` write
    (:meth:`secact.node.Node.output_files`)."""
    out = []
    for name in local:
        spec = graph.nodes[name]
        for path in spec.node_type.cls.output_files(spec.params, graph.base_dir) or []:
            out.append((f"node '{name}' output {path}", Path(path)))
    return out
