"""The run's recorder: a standard LCM log, written by a helper process so the loop never waits
on the disk.

``lcm.EventLog`` writes every event with ``fwrite`` from the loop's own thread; when the page
cache is full of dirty pages (another process writing, a slow disk) a write blocks in the kernel
for milliseconds, and in a realtime loop that is a late tick. A writer thread would not do: it
shares the GIL, and a thread preempted while holding it stalls the loop. So the loop only packs
each event (header, channel, data: the layout of ``lcm_eventlog_write_event``, so the file is
byte-identical to what ``lcm.EventLog`` writes, event numbers included) and :meth:`LogRecorder.end_tick` puts them,
64 kB at a time, into a non-blocking pipe (1 MB where the kernel allows) read by a small writer
process. Nothing is dropped: what the pipe cannot take yet
waits in memory for the next tick, and a writer that
fails (disk full) is raised at the next tick as :class:`RecordError`, so the run stops and its
nodes stop safely (the driver's final hold is still published).
"""
from __future__ import annotations

import fcntl
import os
from collections import deque
import struct
import subprocess
import sys
import time
from pathlib import Path

#: ``LCM_SYNC_WORD`` of lcm/eventlog.c; then event number, timestamp, channel and data lengths
_HEADER = struct.Struct(">IqqII")
_SYNC = 0xEDA1DA01
_PIPE_SIZE = 1 << 20
#: Events are handed to the pipe in chunks of about this size (a write per ~16 ticks of a
#: 16-joint graph, not one per tick: each write wakes the writer process).
_CHUNK = 64 * 1024
_F_SETPIPE_SZ = getattr(fcntl, "F_SETPIPE_SZ", 1031)

#: The writer process: copy standard input to the file; exit 1 with the OS error on failure.
_WRITER = """
import os, select, sys
try:
    fd = os.open(sys.argv[1], os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    # waits for the pipe to fill, cut short when the loop closes its end (POLLHUP is reported
    # whatever the mask; with no events asked for, data alone does not end the wait)
    hangup = select.poll()
    hangup.register(0, 0)
    while True:
        chunk = os.read(0, 1 << 20)
        if not chunk:
            break
        view = memoryview(chunk)
        while view:
            view = view[os.write(fd, view):]
        if len(chunk) < 1 << 18:
            hangup.poll(20)  # let the pipe fill: fewer, larger writes
    os.close(fd)
except OSError as exc:
    sys.stderr.write(f"{exc}\\n")
    sys.exit(1)
"""


class RecordError(RuntimeError):
    """Writing the log failed (the message names the file and the OS error)."""


class LogRecorder:
    """Append events to an LCM log file through a writer process.

    ``write_event`` has the signature of ``lcm.EventLog.write_event``; the events of a tick go
    to the writer together at ``end_tick`` (and at ``close``)."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        read_end, self._fd = os.pipe()
        try:
            fcntl.fcntl(self._fd, _F_SETPIPE_SZ, _PIPE_SIZE)
        except OSError:  # capped by /proc/sys/fs/pipe-max-size: the backlog absorbs the rest
            pass
        self._proc = subprocess.Popen([sys.executable, "-I", "-S", "-c", _WRITER, str(self.path)],
                                      stdin=read_end, stderr=subprocess.PIPE, close_fds=True)
        os.close(read_end)
        os.set_blocking(self._fd, False)
        #: the events not yet handed to the writer, packed one after the other
        self._pending = bytearray()
        self._backlog: deque[bytes] = deque()
        #: channel -> (pack of the header and the channel name, the name, its length)
        self._channels: dict[str, tuple] = {}
        self._events = 0
        #: bytes handed to the writer so far (the backlog included)
        self.bytes_out = 0
        #: the time :meth:`tap` stamps events with (the runner sets it every tick)
        self.utime = 0

    @property
    def pid(self) -> int:
        """The writer process's id (to keep it off a real-time loop's CPUs)."""
        return self._proc.pid

    def prepare(self, channel: str) -> tuple:
        """Make the event header of ``channel`` (done at its first event otherwise); returns
        (its pack function, the name's bytes, their length)."""
        ch = self._channels.get(channel)
        if ch is None:
            name = channel.encode("utf-8")
            # header and channel name in one pack: one Struct per channel
            fmt = _HEADER.format + f"{len(name)}s"
            ch = self._channels[channel] = (struct.Struct(fmt).pack, name, len(name))
        return ch

    def write_event(self, utime: int, channel: str, data: bytes) -> None:
        """Record ``data`` published on ``channel`` at ``utime`` (graph time in lockstep)."""
        pack, name, size = self.prepare(channel)
        pending = self._pending
        pending += pack(_SYNC, self._events, utime, size, len(data), name)
        pending += data
        self._events += 1

    def tap(self, channel: str, data: bytes) -> None:
        """Record ``data`` published on ``channel`` at :attr:`utime` (a bus's publish tap: the
        loop sets ``utime`` once per tick instead of a wrapper passing it per message)."""
        ch = self._channels.get(channel)
        if ch is None:
            self.write_event(self.utime, channel, data)
            return
        pack, name, size = ch
        pending = self._pending
        pending += pack(_SYNC, self._events, self.utime, size, len(data), name)
        pending += data
        self._events += 1

    def end_tick(self) -> None:
        """Hand the events so far to the writer once they fill a chunk, without waiting;
        raises :class:`RecordError` if the writer failed."""
        if len(self._pending) >= _CHUNK or self._backlog:
            self._flush()

    def _flush(self) -> None:
        if self._pending:
            self.bytes_out += len(self._pending)
            self._backlog.append(bytes(self._pending))
            self._pending.clear()
        backlog = self._backlog
        try:
            while backlog:
                sent = os.write(self._fd, backlog[0])
                if sent < len(backlog[0]):
                    backlog[0] = backlog[0][sent:]
                    break
                backlog.popleft()
        except BlockingIOError:
            pass
        except OSError as exc:  # EPIPE: the writer exited
            raise RecordError(self._failure(exc)) from None

    def room_warning(self, ticks_done: int, ticks_total: int) -> str | None:
        """After ``ticks_done`` of ``ticks_total`` ticks: a line when the log, at the size per
        tick so far, would not fit on its disk (a day's run at 12 MB/s had been started on 69
        GB free without a word); else None."""
        import shutil
        size = self.bytes_out + len(self._pending)
        if ticks_done <= 0 or size <= 0:
            return None
        total = size / ticks_done * ticks_total
        try:
            free = shutil.disk_usage(self.path.parent).free
        except OSError:
            return None
        if total - size <= free:
            return None
        fills = ticks_done + (free / (size / ticks_done))
        return (f"recording to {self.path}: at {size / ticks_done / 1e3:.1f} kB a tick the log "
                f"would take {total / 1e9:.1f} GB, and its disk has {free / 1e9:.1f} GB free: "
                f"it fills at about tick {int(fills)} of {ticks_total}, and the run then ends "
                f"as a fault (record less: a shorter --duration, or --no-record)")

    def _failure(self, exc: BaseException | None = None) -> str:
        try:
            self._proc.wait(timeout=5)
            err = self._proc.stderr.read().decode(errors="replace").strip()
        except subprocess.TimeoutExpired:
            err = ""
        return f"recording to {self.path} failed: {err or exc or 'the writer exited'}"

    def close(self) -> None:
        """Write what is left, wait for the writer and check it (raises RecordError)."""
        if self._fd < 0:
            return
        self._flush()
        os.set_blocking(self._fd, True)
        try:
            for rest in self._backlog:
                while rest:
                    rest = rest[os.write(self._fd, rest):]
        except OSError as exc:
            raise RecordError(self._failure(exc)) from None
        finally:
            os.close(self._fd)
            self._fd = -1
        if self._proc.wait() != 0:
            raise RecordError(self._failure())
        self._proc.stderr.close()


def keep_earlier_recording(path: Path) -> str | None:
    """Move a regular file at ``path`` aside to ``<stem>.<its modification time>[-n]<suffix>``
    beside it, so that a new recording there loses nothing; the name it got, or ``None`` when
    there was none. Anything else at the path (``/dev/null``, a FIFO a reader drains) is
    written to as it is."""
    path = Path(path)
    if path.is_symlink() or not path.is_file():
        return None
    stamp = time.strftime("%Y%m%d-%H%M%S", time.localtime(path.stat().st_mtime))
    for n in range(1000):
        kept = path.with_name(f"{path.stem}.{stamp}{'-%d' % n if n else ''}{path.suffix}")
        if not kept.exists():
            os.replace(path, kept)
            return str(kept)
    raise RecordError(f"{path}: 1000 earlier recordings from {stamp} are kept beside it; "
                      f"move them away")
