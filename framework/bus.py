"""A thin layer over ``lcm.LCM``: typed publish/subscribe, a channel prefix per graph, decode
errors counted (never fatal) and publish taps for recording.

URLs:
- ``memq://`` (default): in-process. One ``lcm.LCM`` instance is shared by every :class:`Bus`
  on the same URL in a process, because memq traffic is private to one instance.
- ``udpm://239.255.76.67:7667?ttl=0``: several processes on one host. ``ttl`` > 0 lets the
  traffic leave the host, which is warned about.
"""
from __future__ import annotations

import logging
import re
import select
import threading
import time
import urllib.parse
import warnings
from collections import Counter, deque
from typing import Any, Callable, Iterable

import lcm

from .errors import ConfigError
from .msgauth import Sealer, load_key, sealed

log = logging.getLogger("secact.bus")

#: Datagrams one :meth:`Bus.handle` call decodes at most (a graph's tick brings tens; a
#: lockstep peer's burst of its sync window a few hundred).
MAX_PER_HANDLE = 256

DEFAULT_URL = "memq://"
LOCAL_UDPM_URL = "udpm://239.255.76.67:7667?ttl=0"
#: Messages a subscription may queue before LCM drops new ones; the default of 30 is far too
#: small for a lockstep peer that runs a few ticks ahead.
QUEUE_CAPACITY = 100_000

_shared: dict[str, lcm.LCM] = {}
_shared_lock = threading.Lock()


class BusError(ConfigError, RuntimeError):
    """The bus cannot be opened (bad URL, no multicast route, ...); the CLI prints it on one line
    and exits with code 2, like any other configuration error."""


def url_ttl(url: str) -> int:
    """The multicast ``ttl`` of a ``udpm://`` URL (LCM's default is 0)."""
    query = urllib.parse.urlparse(url).query
    values = urllib.parse.parse_qs(query).get("ttl")
    return int(values[0]) if values else 0


def check_url(url: str) -> str | None:
    """A problem with ``url`` as text, or ``None`` if it looks usable."""
    scheme = url.split("://", 1)[0] if "://" in url else ""
    if scheme not in ("memq", "udpm", "file", "tcpq"):
        return f"unsupported LCM URL '{url}'; use memq:// or {LOCAL_UDPM_URL}"
    if scheme == "udpm":
        try:
            url_ttl(url)
        except ValueError:
            return f"bad ttl in '{url}'"
    return None


def warn_if_leaves_host(url: str) -> bool:
    """Warn (and return True) when a ``udpm://`` URL has ``ttl`` > 0: traffic leaves the host."""
    if url.startswith("udpm") and url_ttl(url) > 0:
        warnings.warn(f"{url}: ttl > 0, bus traffic leaves this host", stacklevel=3)
        log.warning("%s: ttl > 0, bus traffic leaves this host", url)
        return True
    return False


#: Receive buffer asked for on a udpm URL that names none: a lockstep peer that runs ahead sends
#: in bursts, and a datagram dropped by a full buffer (the kernel's default is ~200 kB) is lost.
RECV_BUF_SIZE = 2 * 1024 * 1024


def with_receive_buffer(url: str) -> str:
    """``url`` with ``recv_buf_size`` added for udpm when it names none (the kernel caps the
    size at ``net.core.rmem_max``)."""
    if not url.startswith("udpm") or "recv_buf_size" in url:
        return url
    return url + ("&" if "?" in url else "?") + f"recv_buf_size={RECV_BUF_SIZE}"


def open_lcm(url: str) -> lcm.LCM:
    """The ``lcm.LCM`` instance for ``url``; memq instances are shared within the process."""
    problem = check_url(url)
    if problem:
        raise BusError(problem)
    warn_if_leaves_host(url)
    if not url.startswith("memq"):
        try:
            return lcm.LCM(with_receive_buffer(url))
        except (RuntimeError, OSError) as exc:
            # ttl > 0 talks to other hosts: the route belongs on the interface facing them.
            hint = ("route multicast over the interface that reaches the other hosts: ip route "
                    "add 239.255.76.0/24 dev <iface>" if url_ttl(url) > 0 else
                    "for udpm on one host route multicast over loopback: ip link set lo "
                    "multicast on; ip route add 239.255.76.0/24 dev lo")
            raise BusError(f"cannot open LCM ({exc}); {hint}", url) from None
    with _shared_lock:
        if url not in _shared:
            _shared[url] = lcm.LCM(url)
        return _shared[url]


class _LocalHub:
    """Object delivery between the :class:`Bus` objects of one process on one URL.

    A message published in this process reaches this process's subscribers as the object itself:
    no encode, no decode, no trip through LCM. The bytes are made only when someone needs them
    (a recorder tap, a raw subscriber, or another process on a multicast bus).
    """

    def __init__(self):
        #: wire channel -> [(bus, callback, echo, direct)] of typed subscribers in this process;
        #: ``echo`` holds the bytes this process put on LCM that the subscription must not take
        #: twice; ``direct``: the callback may be called inside its own bus's publish.
        self.typed: dict[str, list[tuple["Bus", Callable[[Any], None], deque, bool]]] = {}
        #: How many raw (bytes) subscriptions exist; while there are none, memq needs no LCM.
        self.raw_subscriptions = 0
        #: Changed by every change of the above (and of any bus's taps): a publisher built for
        #: one version rebuilds its plan when it sees another.
        self.version = 0


_hubs: dict[str, _LocalHub] = {}

#: How many recently sent packets per channel are remembered to drop our own multicast echo
#: (8 s of a channel at 1 kHz: an echo of a stalled loop's backlog must still be known as
#: ours, since on a channel this process writes anything else is another writer's).
ECHO_MEMORY = 8192


class _Echo:
    """The packets this process put on LCM on one channel, not yet seen coming back: a bounded
    multiset in sending order (O(1) to add, find and drop, where a deque scanned them all)."""

    __slots__ = ("counts", "order")

    def __init__(self):
        self.counts: dict[bytes, int] = {}
        self.order: deque = deque()

    def __bool__(self) -> bool:
        return bool(self.counts)

    def append(self, data: bytes) -> None:
        """Remember ``data`` as sent (the oldest forgotten beyond :data:`ECHO_MEMORY`)."""
        counts = self.counts
        counts[data] = counts.get(data, 0) + 1
        self.order.append(data)
        if len(self.order) > ECHO_MEMORY:
            self._forget(self.order.popleft())

    def take(self, data: bytes) -> bool:
        """Whether ``data`` is one of ours coming back (then forgotten)."""
        n = self.counts.get(data)
        if not n:
            return False
        self._forget(data)
        return True

    def _forget(self, data: bytes) -> None:
        n = self.counts.get(data, 0)
        if n <= 1:
            self.counts.pop(data, None)
        else:
            self.counts[data] = n - 1


class Bus:
    """Typed publish/subscribe on one LCM URL with a channel prefix.

    Channel names given to :meth:`publish` and :meth:`subscribe` are graph-local; the prefix
    (for example ``simon1/``) is prepended on the wire so two robots on one bus stay apart.
    Only one thread may call :meth:`handle`.

    Within a process, messages are delivered as objects (the subscriber gets the very object the
    publisher published: do not change a message after publishing it). On ``udpm://`` they also
    go on the wire, for the channels in ``wire`` (default: all), so other processes and hosts see
    them; this process drops its own multicast echo. A recorder (:meth:`add_publish_tap`) gets
    the encoded bytes of every message, encoded once and byte-identical to lcm-gen's.
    """

    def __init__(self, url: str = DEFAULT_URL, prefix: str = "", wire: Iterable[str] | None = None):
        self.url = url
        self.prefix = prefix
        self.lc = open_lcm(url)
        self.multicast = not url.startswith("memq")
        with _shared_lock:
            self._hub = _hubs.setdefault(url, _LocalHub())
        #: Graph-local channels that go on the wire (``None``: every channel).
        self.wire = None if wire is None else {self.prefix + ch for ch in wire}
        #: Packets that failed to decode, by (graph-local) channel.
        self.decode_errors: Counter[str] = Counter()
        self._taps: list[Callable[[str, bytes], None]] = []
        self._subs: list[Any] = []
        self._typed: list[tuple[str, Callable]] = []
        self._pending: deque = deque()
        #: graph-local channel -> its publish function (:meth:`publisher`)
        self._publishers: dict[str, Callable[[Any], bytes | None]] = {}
        self._fd = self.lc.fileno()
        #: calls of :meth:`handle` that left messages waiting (more than
        #: :data:`MAX_PER_HANDLE`): a flood on the bus
        self.overloaded = 0
        #: channel -> messages from other processes dropped on channels this process writes
        self.foreign: dict[str, int] = {}
        #: Stamps session, sequence number and MAC on command-like messages (msgauth.py).
        self.seal = Sealer(load_key())
        #: Lockstep across processes: the last ``resend_memory`` ticks of what went on the wire,
        #: per channel, so a datagram another process lost can be sent again (``resend``).
        self.resend_memory = 0
        self._sent: dict[str, dict[int, bytes]] = {}

    def wire_name(self, channel: str) -> str:
        """The channel name on the wire (with the prefix)."""
        return self.prefix + channel

    def add_publish_tap(self, tap: Callable[[str, bytes], None]) -> None:
        """Call ``tap(wire_channel, data)`` for every message this bus publishes (recording)."""
        self._taps.append(tap)
        self._hub.version += 1

    def publish(self, channel: str, msg: Any) -> bytes | None:
        """Publish ``msg`` on ``channel``: to this process's subscribers as the object, and
        encoded to the taps and the wire where they need it. Returns the bytes if it encoded."""
        pub = self._publishers.get(channel)
        if pub is None:
            pub = self.publisher(channel)
        return pub(msg)

    def publisher(self, channel: str) -> Callable[[Any], bytes | None]:
        """The function ``pub(msg)`` that does what ``publish(channel, msg)`` does, for a caller
        that publishes on one channel every tick (the scheduler keeps one per output port).

        Who takes the channel (subscribers here, the wire, the taps) is worked out once and
        again only after a subscription or tap changed anywhere in the process; a message is
        then sealed, handed to the direct subscribers of this bus at once, queued for the other
        subscribers in this process, and encoded once if a tap or the wire needs the bytes."""
        pub = self._publishers.get(channel)
        if pub is not None:
            return pub
        wire = self.prefix + channel
        hub = self._hub
        stamp = self.seal.stamp
        seen_type: type | None = None  # the type of the last message, and whether it is sealed
        seen_sealed = False
        version = -1
        direct: tuple = ()
        queued: tuple = ()
        on_wire = False
        taps: tuple = ()

        def plan() -> None:
            nonlocal version, direct, queued, on_wire, taps, stamp
            stamp = self.seal.stamp
            entries = hub.typed.get(wire, ())
            direct = tuple(cb for bus, cb, _, d in entries if d and bus is self)
            queued = tuple((bus._pending.append, cb) for bus, cb, _, d in entries
                           if not (d and bus is self))
            on_wire = (hub.raw_subscriptions > 0 or
                       (self.multicast and (self.wire is None or wire in self.wire)))
            taps = tuple(self._taps)
            version = hub.version

        def pub(msg: Any) -> bytes | None:
            nonlocal seen_type, seen_sealed
            if hub.version != version:
                plan()
            if type(msg) is not seen_type:
                seen_type, seen_sealed = type(msg), sealed(msg)
            # session, sequence number, MAC (stamped in place)
            signed = stamp(channel, msg) if seen_sealed else None
            for callback in direct:
                callback(msg)
            for append, callback in queued:
                append((callback, msg))
            if not (on_wire or taps):
                return None
            data = signed or msg.encode()
            if on_wire:
                self._send(wire, data)
                if self.resend_memory:
                    self._remember(wire, msg.tick, data)
            for tap in taps:
                tap(wire, data)
            return data

        pub.__doc__ = f"Publish a message on channel {channel!r} (Bus.publisher)."
        plan()  # now, not at the first message (made again if a subscription changes)
        self._publishers[channel] = pub
        return pub

    def publish_raw(self, channel: str, data: bytes) -> None:
        """Publish already encoded bytes on ``channel`` (replayed logs, tools): through LCM, so
        every subscriber decodes them (and counts them if they are not a valid message)."""
        wire = self.prefix + channel
        self.lc.publish(wire, data)
        for tap in self._taps:
            tap(wire, data)

    def _remember(self, wire: str, tick: int, data: bytes) -> None:
        sent = self._sent.get(wire)
        if sent is None:
            sent = self._sent[wire] = {}
        sent[tick] = data
        if len(sent) > self.resend_memory:
            del sent[next(iter(sent))]  # the oldest (dicts keep insertion order)

    def resend(self, channel: str, tick: int) -> bool:
        """Put the message of ``tick`` on ``channel`` on the wire again (not to the taps: it is
        recorded once), if it is still remembered. True if it was."""
        wire = self.prefix + channel
        data = self._sent.get(wire, {}).get(tick)
        if data is None:
            return False
        self._send(wire, data)
        return True

    def _send(self, wire: str, data: bytes) -> None:
        """Put a message this process also delivered as an object on LCM, remembering it so
        that this process's typed subscriptions drop it when it comes back."""
        for _, _, echo, _ in self._hub.typed.get(wire, ()):
            echo.append(data)
        self.lc.publish(wire, data)

    def _decoder(self, channel: str, msg_type: type, callback: Callable[[Any], None]):
        def on_data(data: bytes) -> None:
            try:
                msg = msg_type.decode(data)
            except Exception as exc:  # lcm-gen raises ValueError; be robust to anything
                self.decode_errors[channel] += 1
                n = self.decode_errors[channel]
                if n <= 3 or n % 1000 == 0:
                    log.warning("channel %s: dropped a packet that is not a valid %s (%s); "
                                "%d so far", self.prefix + channel, msg_type.__name__, exc, n)
                return
            callback(msg)
        return on_data

    def subscribe(self, channel: str, msg_type: type, callback: Callable[[Any], None],
                  direct: bool = False, local_only: bool = False):
        """Deliver every message on ``channel`` decoded as ``msg_type`` to ``callback(msg)``.

        A packet that fails to decode (wrong type fingerprint, truncated) is counted in
        :attr:`decode_errors` and logged with its channel; it never raises.

        A message published on this same bus reaches ``callback`` at the next :meth:`handle`
        or :meth:`dispatch_local`; with ``direct=True`` already inside :meth:`publish` (for a
        callback that only stores the message, such as the scheduler's mailboxes: it must not
        publish, nor expect to run after the publisher's other work). With ``local_only=True``
        (a channel this process writes) what comes from another process is dropped and counted
        in :attr:`foreign`: another writer on the channel (a second graph or robot on the same
        prefix, a stale process) must not pass for this process's own.
        """
        wire = self.prefix + channel
        hub = self._hub
        echo = _Echo()
        entry = (self, callback, echo, bool(direct))
        hub.typed.setdefault(wire, []).append(entry)
        hub.version += 1
        self._typed.append((wire, entry))
        if local_only:
            def foreign(_msg) -> None:
                # decoded (garbage stays a decode error, counted as such): another writer
                n = self.foreign[channel] = self.foreign.get(channel, 0) + 1
                if n == 1:
                    log.warning("channel %s: dropped a message from another process on a "
                                "channel this process writes (another graph or robot on the "
                                "same channels? give each its own channel_prefix)", wire)
            decode = self._decoder(channel, msg_type, foreign)
        else:
            decode = self._decoder(channel, msg_type, callback)

        def on_raw(_wire: str, data: bytes) -> None:
            if echo and echo.take(data):  # published in this process, delivered as object
                return
            decode(data)

        sub = self.lc.subscribe(re.escape(wire), on_raw)
        sub.set_queue_capacity(QUEUE_CAPACITY)
        self._subs.append(sub)
        return sub

    def subscribe_raw(self, pattern: str, callback: Callable[[str, bytes], None]):
        """Subscribe ``callback(wire_channel, data)`` to a wire-channel regex (anchored).

        While a raw subscription exists, messages published in this process go through LCM
        encoded (a raw subscriber needs the bytes)."""
        sub = self.lc.subscribe(pattern, callback)
        sub.set_queue_capacity(QUEUE_CAPACITY)
        self._subs.append(sub)
        self._hub.raw_subscriptions += 1
        self._hub.version += 1
        sub._secact_raw = True
        return sub

    def dispatch_local(self) -> int:
        """Deliver the messages published in this process since the last call (no LCM, no
        system call). Returns how many were delivered."""
        pending = self._pending
        n = 0
        while pending:
            callback, msg = pending.popleft()
            callback(msg)
            n += 1
        return n

    def handle(self, timeout: float = 0.0) -> int:
        """Dispatch waiting messages; wait up to ``timeout`` seconds for the first one.

        Returns the number of messages dispatched. Sub-millisecond waits use ``select`` on the
        LCM file descriptor, because ``handle_timeout`` only takes whole milliseconds.
        """
        n = self.dispatch_local()
        if n and timeout > 0:
            timeout = 0.0
        fd = self._fd
        ready, _, _ = select.select([fd], [], [], max(timeout, 0.0))
        taken = 0
        while ready:
            if taken == MAX_PER_HANDLE:
                # A flood (50 kHz of decodable commands froze a loop for seconds): the rest
                # waits for the next call, or the kernel drops it when the socket's buffer
                # fills, and the loop keeps ticking (its watchdogs hold the robot).
                self.overloaded += 1
                break
            self.lc.handle()
            taken += 1
            ready, _, _ = select.select([fd], [], [], 0.0)
        return n + taken + self.dispatch_local()

    def drain(self, max_s: float = 0.05) -> int:
        """Decode everything waiting (for at most ``max_s``, a flood being endless): what queued
        while the process set up, before its loop's first tick, which :meth:`handle` would take
        256 at a time over several ticks (a robot-clocked side then took its clock's backlog
        tick by tick, far behind the robot). Not counted as an overload. Returns the count."""
        before, n = self.overloaded, 0
        deadline = time.perf_counter() + max_s
        while True:
            got = self.handle(0.0)
            n += got
            if got < MAX_PER_HANDLE or time.perf_counter() > deadline:
                break
        self.overloaded = before
        return n

    def close(self) -> None:
        """Drop this bus's subscriptions (the shared memq instance stays open)."""
        hub = self._hub
        hub.version += 1
        for wire, entry in self._typed:
            subs = hub.typed.get(wire, [])
            subs[:] = [e for e in subs if e is not entry]  # by identity: entries hold deques
            if not subs:
                hub.typed.pop(wire, None)
        self._typed.clear()
        for sub in self._subs:
            if getattr(sub, "_secact_raw", False):
                hub.raw_subscriptions -= 1
            try:
                self.lc.unsubscribe(sub)
            except Exception:  # already gone
                pass
        self._subs.clear()
        self._pending.clear()
        hub.version += 1  # (raw subscriptions counted down above)
