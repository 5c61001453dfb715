"""A sink that collects joint data per tick and writes a ``.npz`` file at the end."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from secact.node import Node

_FIELDS = {"motion": ("q", "qd", "qdd"), "state": ("q", "qd", "tau"),
           "command": ("q", "qd", "tau_ff"), "external": ("tau_ext",)}


class NpzSink(Node):
    """Write the bound inputs to ``path`` (relative to the working directory) as arrays named
    ``<port>_<field>`` (ticks x joints), with ``<port>_tick`` and ``<port>_names``."""

    SCHEMA = {
        "type": "object", "additionalProperties": False, "required": ["path"],
        "properties": {"path": {"type": "string", "description": "output .npz file"}},
    }

    def start(self):
        self.rows = {port: [] for port in _FIELDS}
        self.names: dict[str, list[str]] = {}

    def tick(self, k, inputs):
        for port, fields in _FIELDS.items():
            msg = inputs.get(port)
            if msg is None:
                continue
            self.names.setdefault(port, list(msg.names))
            self.rows[port].append([msg.tick] + [list(getattr(msg, f)) for f in fields])
        return None

    def stop(self):
        out = {}
        for port, rows in self.rows.items():
            if not rows:
                continue
            out[f"{port}_tick"] = np.array([r[0] for r in rows], dtype=np.int64)
            for i, f in enumerate(_FIELDS[port]):
                out[f"{port}_{f}"] = np.array([r[1 + i] for r in rows], dtype=float)
            out[f"{port}_names"] = np.array(self.names[port])
        path = Path(self.params["path"])
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez(path, **out)

    def summary(self):
        return [f"wrote {self.params['path']}"]
