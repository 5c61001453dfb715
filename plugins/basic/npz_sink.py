"""A sink that collects joint data per tick and writes a ``.npz`` file at the end."""
from __future__ import annotations

import os
import struct
from pathlib import Path

import numpy as np

from secact.node import Node
from secact.recorder import keep_earlier_recording

_FIELDS = {"motion": ("q", "qd", "qdd"), "state": ("q", "qd", "tau"),
           "command": ("q", "qd", "tau_ff"), "external": ("tau_ext",)}

#: (port, its fields) in the order tick() looks at them; None for a port with one field
_PLAN = tuple((port, *fields, *(None,) * (3 - len(fields))) for port, fields in _FIELDS.items())

#: Rows per buffer chunk (~50 kB for a 16-joint state): a full chunk is followed by a new one,
#: nothing is copied mid-run. Small enough to come from the heap: with locked memory a chunk
#: of 1024 rows (0.4 MB, its own mapping, faulted in at once) took ~170 us to allocate, four
#: ports' at once ~0.7 ms in one tick, one of 128 rows ~2.5 us (one buffer for a whole 60 s run
#: took ~25 ms on its first tick).
_CHUNK_ROWS = 128
#: Bytes of a chunk made before the loop (:meth:`NpzSink.start`), and the most made so.
#: Made mid-run, a new chunk of each port every 128 ticks at once still cost 0.4-0.6 ms in
#: one tick now and then in realtime (page faults of the heap growing, memory locked).
_POOL_CHUNK_BYTES = 64 * 1024
_POOL_MAX_BYTES = 128 << 20
#: Ports of the robot's size the pool is made for (motion, state, command).
_POOL_PORTS = 3


class _PortRows:
    """The rows of one port in fixed-size buffer chunks: per row the tick (int64) and every
    field's values (doubles), written in place by one ``struct.pack_into`` (no per-tick Python
    objects for the garbage collector to walk, no numpy call per tick, no copy when full).
    Chunks come from ``pool`` (buffers of ``_POOL_CHUNK_BYTES`` made before the run) while it
    has any and a row fits, else they are made when needed."""

    def __init__(self, names: list, nfields: int, chunk_rows: int | None = None,
                 pool: list | None = None):
        self.names = names
        self.n = len(names)
        self.nfields = nfields
        self.row = struct.Struct(f"=q{nfields * self.n}d")
        self.size = self.row.size
        self.pool = pool if pool is not None and self.size <= _POOL_CHUNK_BYTES else []
        self.chunk_rows = chunk_rows or (_POOL_CHUNK_BYTES // self.size if self.pool
                                         else _CHUNK_ROWS)
        self.chunks: list = []
        #: chunks made during the run (not taken from the pool)
        self.made = 0
        self.new_chunk()

    def new_chunk(self) -> None:
        """Start a new chunk (the rows so far stay where they are)."""
        nbytes = self.chunk_rows * self.size
        if self.pool and nbytes <= _POOL_CHUNK_BYTES:
            # the chunk's own length of a pooled buffer: the chunks join into the rows
            self.buf = memoryview(self.pool.pop())[:nbytes]
        else:
            self.buf = bytearray(nbytes)
            self.made += 1
        self.chunks.append(self.buf)
        self.i = 0   # rows used in the current chunk

    @property
    def len(self) -> int:
        """Rows so far."""
        return (len(self.chunks) - 1) * self.chunk_rows + self.i

    def arrays(self) -> tuple:
        """``(ticks, data)`` of the rows so far: ``(len,)`` int64 and ``(len, fields, joints)``
        float64 (copies, independent of the buffers)."""
        # native order without padding, as the struct's "=" packs it
        dt = np.dtype([("tick", "=i8"), ("data", "=f8", (self.nfields, self.n))])
        rec = np.frombuffer(b"".join(self.chunks), dtype=dt, count=self.len)
        return rec["tick"].astype(np.int64), rec["data"].astype(np.float64)


class NpzSink(Node):
    """Write the bound inputs to ``path`` (relative to the working directory) as arrays named
    ``<port>_<field>`` (ticks x joints), with ``<port>_tick`` and ``<port>_names``.

    A port's first message fixes its joints; a later message with other joint names or a field
    of another length is not recorded and is counted (``<port>_mismatched``). Outside lockstep
    an earlier file at ``path`` is kept beside it (``<stem>.<its time>.npz``), as the run's LCM
    log is."""

    SCHEMA = {
        "type": "object", "additionalProperties": False, "required": ["path"],
        "properties": {"path": {"type": "string", "description": "output .npz file"}},
    }

    @classmethod
    def output_files(cls, params, base_dir):
        """The ``.npz`` written (relative to the working directory)."""
        return [Path(params["path"])] if params.get("path") else []

    @classmethod
    def validate_params(cls, params, base_dir, defaults):
        """A path the sink can write, checked when the graph loads (a directory, "", or an
        existing file that is not an ``.npz`` had ended with a traceback or with that file
        replaced, and exit 0)."""
        import zipfile
        text = params.get("path", "")
        if not text.strip():
            return [(("path",), "an empty path: give the .npz file to write")]
        path = Path(text)
        if path.is_dir():
            return [(("path",), f"{text} is a folder: give the .npz file to write in it, e.g. "
                                f"{Path(text) / 'run.npz'}")]
        if path.exists() and path.is_file() and path.stat().st_size and \
                not zipfile.is_zipfile(path):
            return [(("path",), f"{text} exists and is not an .npz: not overwritten (move it, "
                                f"or give another path)")]
        parent = path.parent
        while not parent.exists() and parent != parent.parent:
            parent = parent.parent
        if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
            return [(("path",), f"cannot write {text}: {parent} is not a folder this process "
                                f"may write in")]
        return []

    def start(self):
        self.kept = None   # where stop() moved an earlier file at the path
        self.written = False
        self.rows: dict[str, _PortRows] = {}
        self.pool = self._chunk_pool()
        self._memory_said = False   # (the half-of-memory warning, said once)

    def _check_memory(self, k: int) -> None:
        """With a port's first row: the rows are kept in memory until the run ends (the file
        is written then), so project them over the run's ticks. More than the machine has
        available ends the run now, cleanly, naming the figures (a day-long run had grown to
        10 GB in 40 minutes, on its way to the kernel's OOM killer); more than half of it is
        said."""
        ticks = self.ctx.ticks or 0
        per_tick = sum(r.size for r in self.rows.values())
        need = per_tick * max(ticks - k, 0)
        try:
            avail = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
        except (ValueError, OSError, AttributeError):
            return
        said = (f"{need / 1e9:.1f} GB for its rows over the run's {ticks} ticks "
                f"({per_tick} bytes a tick so far, kept in memory until the run ends)")
        if need > avail:
            raise MemoryError(f"{said}; this machine has {avail / 1e9:.1f} GB available: record "
                              f"a shorter --duration, or leave the npz out and keep the LCM log "
                              f"(written as the run goes)")
        if need > avail / 2 and not self._memory_said:
            self._memory_said = True
            self.ctx.log.warning("%s: %s, over half of the %.1f GB available", self.ctx.name,
                                 said, avail / 1e9)

    def _chunk_pool(self) -> list[bytearray]:
        """Buffers for the run's rows, made now rather than in a tick: enough for
        ``_POOL_PORTS`` ports of the robot's joints over the run's ticks, at most
        ``_POOL_MAX_BYTES`` (a longer run makes its later chunks as it goes). None without a
        known length or robot."""
        ticks = self.ctx.ticks
        try:
            dof = self.ctx.robot.dof if ticks else 0
        except RuntimeError:   # no robot in the graph: nothing to size the pool by
            dof = 0
        if not dof:
            return []
        row = 8 + 3 * 8 * dof
        if row > _POOL_CHUNK_BYTES:
            return []
        per_chunk = _POOL_CHUNK_BYTES // row
        chunks = _POOL_PORTS * (-(-(ticks + 1) // per_chunk))
        return [bytearray(_POOL_CHUNK_BYTES)
                for _ in range(min(chunks, _POOL_MAX_BYTES // _POOL_CHUNK_BYTES))]

    def tick(self, k, inputs):
        rows = self.rows
        for port, f0, f1, f2 in _PLAN:
            msg = inputs.get(port)
            if msg is None:
                continue
            r = rows.get(port)
            if r is None:
                r = rows[port] = _PortRows(list(msg.names), 1 if f1 is None else 3,
                                           pool=self.pool)
                self._check_memory(k)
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
            i = r.i
            if i == r.chunk_rows:
                r.new_chunk()
                i = 0
            if f1 is None:
                r.row.pack_into(r.buf, i * r.size, msg.tick, *a)
            else:
                r.row.pack_into(r.buf, i * r.size, msg.tick, *a, *b, *c)
            r.i = i + 1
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
        if not out:
            # nothing came in the whole run: an empty file would replace a good one
            self.ctx.report_fault(f"received nothing in the whole run on its inputs: {path} "
                                  f"not written (an earlier file there is left as it was); is "
                                  f"a port bound to a channel some node writes every tick?")
            return
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            # a run on the clock (a robot's) cannot be made again, unlike a lockstep one: an
            # earlier file at the path is kept beside it, not overwritten
            self.kept = keep_earlier_recording(path) if self.ctx.mode != "lockstep" else None
            # to the path as given: np.savez would add ".npz" to a name without it
            # (/dev/null became a file /dev/null.npz)
            with open(path, "wb") as fh:
                np.savez(fh, **out)
        except OSError as exc:
            self.ctx.report_fault(f"could not write {path}: {exc.strerror or exc}")
            return
        self.written = True

    def summary(self):
        if not getattr(self, "written", False):
            return [f"{self.params['path']} NOT written (see its fault)"]
        lines = [f"wrote {self.params['path']}"
                 + (f" (the earlier file there kept as {self.kept})" if self.kept else "")]
        bad = {k: v for k, v in self.ctx.counters.items() if k.endswith("_mismatched")}
        if bad:
            lines.append("not recorded (joints differ from the port's first message): "
                         + ", ".join(f"{k[:-len('_mismatched')]} {v}" for k, v in sorted(bad.items())))
        return lines
