"""Publisher session, sequence number and optional HMAC of command-like messages.

Messages that command a robot (``joint_command_t``) or its e-stop (``node_status_t``) carry
``session``, ``seq``, ``mac_len`` and ``mac``. The bus stamps them on publish (:class:`Sealer`),
so every node gets them without doing anything:

- ``session``: a non-zero 63-bit id per (bus, channel), derived from the channel and the
  ``utime`` of its first message. In lockstep that ``utime`` is graph time, so recorded logs stay
  byte-identical from run to run; in realtime it is wall time, so a restarted process publishes a
  new session.
- ``seq``: 1, 2, 3 ... per (bus, channel).
- ``mac``: HMAC-SHA256 over the message encoded with ``mac_len = 0``, when a shared key is
  configured; empty otherwise.

The shared key comes from the environment only (never from a graph file): ``SECACT_KEY_FILE``
names a file holding it (at least 16 bytes; surrounding whitespace is stripped), or
``SECACT_KEY`` holds it directly. :func:`load_key` reads it, :func:`verify` checks a message.
"""
from __future__ import annotations

import hashlib
import hmac
import os
import stat
from pathlib import Path

from .errors import ConfigError

KEY_FILE_ENV = "SECACT_KEY_FILE"
KEY_ENV = "SECACT_KEY"
MIN_KEY_BYTES = 16


def load_key(environ=None) -> bytes | None:
    """The shared key from ``SECACT_KEY_FILE`` or ``SECACT_KEY``, or ``None`` if neither is set.

    Raises :class:`ConfigError` for a missing, unreadable, short or group/world-readable key
    file (the message never contains the key)."""
    env = os.environ if environ is None else environ
    path = env.get(KEY_FILE_ENV)
    if path:
        p = Path(path).expanduser()
        try:
            mode = p.stat().st_mode
            if not stat.S_ISREG(mode):
                raise ConfigError("key file is not a regular file", str(p))
            if mode & (stat.S_IRWXG | stat.S_IRWXO):
                raise ConfigError(f"key file is readable by others (mode {stat.filemode(mode)});"
                                  f" chmod 600 it", str(p))
            key = p.read_bytes().strip()
        except FileNotFoundError:
            raise ConfigError(f"key file not found (from {KEY_FILE_ENV})", str(p)) from None
        except OSError as exc:
            raise ConfigError(f"cannot read key file: {exc.strerror}", str(p)) from None
        where = str(p)
    elif env.get(KEY_ENV):
        key, where = env[KEY_ENV].encode(), f"${KEY_ENV}"
    else:
        return None
    if len(key) < MIN_KEY_BYTES:
        raise ConfigError(f"shared key is {len(key)} bytes; use at least {MIN_KEY_BYTES} (e.g. "
                          f"head -c 32 /dev/urandom | base64 > keyfile)", where)
    return key


_SEALED_TYPES: dict[type, bool] = {}


def sealed(msg) -> bool:
    """True if ``msg`` is of a type that carries a session, sequence number and MAC."""
    t = type(msg)
    known = _SEALED_TYPES.get(t)
    if known is None:
        known = "mac_len" in getattr(t, "__slots__", ()) or hasattr(msg, "mac_len")
        _SEALED_TYPES[t] = known
    return known


def compute_mac(msg, key: bytes) -> bytes:
    """HMAC-SHA256 of ``msg`` encoded with an empty MAC (``msg`` is left as it was)."""
    mac, mac_len = msg.mac, msg.mac_len
    msg.mac, msg.mac_len = b"", 0
    try:
        return hmac.digest(key, msg.encode(), "sha256")  # the one-shot C path
    finally:
        msg.mac, msg.mac_len = mac, mac_len


def verify(msg, key: bytes) -> bool:
    """True if ``msg`` carries a valid MAC under ``key``."""
    if int(msg.mac_len) != 32 or len(msg.mac) != 32:
        return False
    return hmac.compare_digest(bytes(msg.mac), compute_mac(msg, key))


def session_id(channel: str, utime: int) -> int:
    """The non-zero 63-bit session id of a channel whose first message had ``utime``."""
    h = hashlib.blake2b(f"{channel}\0{int(utime)}".encode(), digest_size=8).digest()
    return (int.from_bytes(h, "big") >> 1) or 1


class Sealer:
    """Stamps session, sequence number and MAC on the sealed messages one bus publishes."""

    def __init__(self, key: bytes | None = None):
        self.key = key
        self._streams: dict[str, list[int]] = {}   # channel -> [session, last seq]

    def __call__(self, channel: str, msg) -> bytes | None:
        """Stamp ``msg`` (in place) before it is encoded for (graph-local) ``channel``; the
        prefix is left out so that a graph split across processes stamps what one process does.
        Returns the final encoding when it signed (so the bus need not encode again)."""
        if not sealed(msg):
            return None
        return self.stamp(channel, msg)

    def stamp(self, channel: str, msg) -> bytes | None:
        """:meth:`__call__` for a message known to be sealed (the bus checks its type once)."""
        if not msg.session:
            st = self._streams.get(channel)
            if st is None:
                st = self._streams[channel] = [session_id(channel, msg.utime), 0]
            st[1] += 1
            msg.session, msg.seq = st[0], st[1]
        # (A node that manages its own stream, a bring-up source faking a restart, keeps it.)
        msg.mac, msg.mac_len = b"", 0
        if self.key is None:
            return None
        data = msg.encode()
        mac = hmac.digest(self.key, data, "sha256")
        msg.mac, msg.mac_len = mac, 32
        # mac_len and mac are the last fields: the signed encoding is the unsigned one with
        # its trailing mac_len = 0 replaced by 32 and the MAC appended.
        return data[:-4] + b"\x00\x00\x00\x20" + mac
