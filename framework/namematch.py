"""Joint and link names given in a graph, a robot file or on the command line: a name or an
fnmatch pattern (``"left_*"``).

A string that is exactly one of the names selects that name alone, whatever characters it holds:
a joint named ``arm[1]`` (URDFs generated from arrays have such names) is its own name, not the
character class ``[1]`` that would select ``arm1`` and never ``arm[1]`` itself. Any other string
is an fnmatch pattern, matched case-sensitively.
"""
from __future__ import annotations

import fnmatch
from typing import Sequence


def select(pattern: str, names: Sequence[str]) -> list[int]:
    """Indices (in ``names``' order) of the names ``pattern`` selects."""
    if pattern in names:
        return [i for i, n in enumerate(names) if n == pattern]
    return [i for i, n in enumerate(names) if fnmatch.fnmatchcase(n, pattern)]


def selects(pattern: str, name: str, names: Sequence[str]) -> bool:
    """Whether ``pattern`` selects ``name`` among ``names`` (:func:`select`)."""
    if pattern in names:
        return name == pattern
    return fnmatch.fnmatchcase(name, pattern)


def selected(patterns, names: Sequence[str]) -> list[str]:
    """The names any of ``patterns`` selects, in ``names``' order (no patterns: none)."""
    hit = set()
    for p in patterns or ():
        hit.update(select(p, names))
    return [n for i, n in enumerate(names) if i in hit]
