"""A sink that collects joint data per tick and writes a ``.npz`` file at the end."""
from __future__ import annotations

import struct
from pathlib import Path

import numpy as np

from secact.node import Node

_FIELDS = {"motion": ("q", "qd", "qdd"), "state": ("q", "qd", "tau"),
           "command": ("q", "qd", "tau_ff"), "external": ("tau_ext",)}

#: (port, its fields) in the order tick() looks at them; None for a port with one field
_PLAN = tuple((port, *fields, *(None,) * (3 - len(fields))) for port, fields in _FIELDS.items())

#: Rows allocated for a port's first message; the arrays double whenever they are full (the
#: node does not know the run's duration), so a run of T ticks copies less than 2 T rows.
_FIRST_ROWS = 1024


class _PortRows:
    """The rows of one port in one preallocated buffer: per row the tick (int64) and every
    field's values (doubles), written in place by one ``struct.pack_into`` (no per-tick Python
    objects for the garbage collector to walk, no numpy call per tick)."""

    def __init__(self, names: list, nfields: int, capacity: int = _FIRST_ROWS):
        self.names = names
        self.n = len(names)
        self.nfields = nfields
        self.cap = capacity
        self.row = struct.Struct(f"=q{nfields * self.n}d")
        self.size = self.row.size
        self.buf = bytearray(capacity * self.size)
        self.len = 0

    def grow(self) -> None:
        """Double the capacity (the rows so far copied once)."""
        self.buf += bytes(self.cap * self.size)
        self.cap *= 2

    def arrays(self) -> tuple:
        """``(ticks, data)`` of the rows so far: ``(len,)`` int64 and ``(len, fields, joints)``
        float64 (copies, independent of the buffer)."""
        # native order without padding, as the struct's "=" packs it
        dt = np.dtype([("tick", "=i8"), ("data", "=f8", (self.nfields, self.n))])
        rec = np.frombuffer(self.buf, dtype=dt, count=self.len)
        return rec["tick"].astype(np.int64), rec["data"].astype(np.float64)


class NpzSink(Node):
    """Write the bound inputs to ``path`` (relative to the working directory) as arrays named
    ``<port>_<field>`` (ticks x joints), with ``<port>_tick`` and ``<port>_names``.

    A port's first message fixes its joints; a later message with other joint names or a field
    of another length is not recorded and is counted (``<port>_mismatched``)."""

    SCHEMA = {
        "type": "object", "additionalProperties": False, "required": ["path"],
        "properties": {"path": {"type": "string", "description": "output .npz file"}},
    }

    def start(self):
        self.rows: dict[str, _PortRows] = {}

    def tick(self, k, inputs):
        rows = self.rows
        for port, f0, f1, f2 in _PLAN:
            msg = inputs.get(port)
            if msg is None:
                continue
            r = rows.get(port)
            if r is None:
                # As many rows as the run has ticks when that is known: no growing mid-run.
                cap = (self.ctx.ticks + 1) if self.ctx.ticks else _FIRST_ROWS
                r = rows[port] = _PortRows(list(msg.names), 1 if f1 is None else 3, cap)
            n = r.n
            a = getattr(msg, f0)
            # explicit lengths (the row would not notice one field short and another long)
            if f1 is None:
                if msg.names != r.names or len(a) != n:
                    self.ctx.counters[f"{port}_mismatched"] += 1
                    continue
            else:
                b, c = getattr(msg, f1), getattr(msg, f2)
                if msg.names != r.names or len(a) != n or len(b) != n or len(c) != n:
                    self.ctx.counters[f"{port}_mismatched"] += 1
                    continue
            i = r.len
            if i == r.cap:
                r.grow()
            if f1 is None:
                r.row.pack_into(r.buf, i * r.size, msg.tick, *a)
            else:
                r.row.pack_into(r.buf, i * r.size, msg.tick, *a, *b, *c)
            r.len = i + 1
        return None

    def stop(self):
        out = {}
        for port, r in self.rows.items():
            if not r.len:
                continue
            ticks, data = r.arrays()
            out[f"{port}_tick"] = ticks
            for i, f in enumerate(_FIELDS[port]):
                out[f"{port}_{f}"] = np.ascontiguousarray(data[:, i])
            out[f"{port}_names"] = np.array(r.names)
        path = Path(self.params["path"])
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez(path, **out)

    def summary(self):
        lines = [f"wrote {self.params['path']}"]
        bad = {k: v for k, v in self.ctx.counters.items() if k.endswith("_mismatched")}
        if bad:
            lines.append("not recorded (joints differ from the port's first message): "
                         + ", ".join(f"{k[:-len('_mismatched')]} {v}" for k, v in sorted(bad.items())))
        return lines
