"""The bus: shared memq instances, channel prefixes, decode errors counted, ttl warnings."""
from __future__ import annotations

import os
import warnings

import pytest

from secact import msgtools
from secact.bus import Bus, BusError, open_lcm, warn_if_leaves_host
from secact.msgs import joint_state_t

from conftest import UDPM_URL


def test_memq_instances_are_shared_in_a_process():
    assert open_lcm("memq://") is open_lcm("memq://")


def test_publish_subscribe_with_prefix_and_decode_error_counting():
    a, b = Bus("memq://", prefix="robotA/"), Bus("memq://", prefix="robotB/")
    got_a, got_b = [], []
    a.subscribe("STATE", joint_state_t, got_a.append)
    b.subscribe("STATE", joint_state_t, got_b.append)
    a.publish("STATE", msgtools.joint_state(["j"], [0.5]))
    a.publish_raw("STATE", b"\x00garbage")  # malformed: counted, not fatal
    a.handle(0.01)
    assert [m.q[0] for m in got_a] == [0.5]
    assert got_b == []
    assert a.decode_errors["STATE"] == 1
    a.close()
    b.close()


def test_udpm_round_trip_on_this_host():
    bus = Bus(UDPM_URL, prefix=f"test_bus_{os.getpid()}/")
    got = []
    bus.subscribe("X", joint_state_t, got.append)
    bus.publish("X", msgtools.joint_state(["j"], [2.0]))
    for _ in range(50):
        bus.handle(0.01)
        if got:
            break
    assert got and got[0].q[0] == 2.0
    bus.close()


def test_ttl_above_zero_is_warned():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        # Checked without opening the socket: nothing may leave this machine in tests.
        assert warn_if_leaves_host("udpm://239.255.76.67:7669?ttl=1")
        assert not warn_if_leaves_host(UDPM_URL)
    assert any("leaves this host" in str(w.message) for w in caught)


def test_bad_url_is_a_clear_error():
    with pytest.raises(BusError, match="unsupported LCM URL"):
        Bus("http://example")


def test_publisher_follows_subscriptions_and_taps_made_after_it():
    """A channel's publish function works out its subscribers once, and again after any change:
    a direct subscriber has the message when publish returns, a queued one at dispatch, one
    added later is served, a closed one no more, and a tap added later gets the bytes."""
    bus = Bus("memq://", prefix=f"test_pub_{os.getpid()}/")
    pub = bus.publisher("S")
    assert bus.publisher("S") is pub
    msg = msgtools.joint_state(["j"], [1.0])
    assert pub(msg) is None  # nobody needs the bytes: nothing encoded
    direct, queued, taps = [], [], []
    bus.subscribe("S", joint_state_t, direct.append, direct=True)
    pub(msg)
    assert direct == [msg]
    bus.subscribe("S", joint_state_t, queued.append)
    pub(msg)
    assert len(direct) == 2 and queued == []
    assert bus.dispatch_local() == 1 and queued == [msg]
    other = Bus("memq://", prefix=bus.prefix)
    theirs = []
    other.subscribe("S", joint_state_t, theirs.append, direct=True)  # direct only on its own bus
    bus.add_publish_tap(lambda ch, data: taps.append((ch, data)))
    assert pub(msg) == msg.encode()
    assert taps == [(bus.prefix + "S", msg.encode())] and theirs == []
    other.dispatch_local()
    assert theirs == [msg]
    other.close()
    pub(msg)
    assert len(theirs) == 1 and len(direct) == 4
    bus.close()


def test_an_echo_is_known_as_ours_long_after_it_was_sent():
    """On a channel this process writes, what comes from the wire and is not our own echo is
    another writer's (dropped, a fault): an echo of a stalled loop's backlog, 256 packets
    back, had been forgotten. The memory holds 8 s of a 1 kHz channel, found in O(1)."""
    from secact.bus import ECHO_MEMORY, _Echo
    echo = _Echo()
    sent = [f"packet {i}".encode() for i in range(ECHO_MEMORY + 10)]
    for d in sent:
        echo.append(d)
    assert not echo.take(sent[0]) and not echo.take(sent[9])     # beyond the memory
    assert echo.take(sent[10]) and echo.take(sent[-1])
    assert not echo.take(sent[-1])                                 # taken once
    assert not echo.take(b"another writer's")
    echo.append(b"same")
    echo.append(b"same")
    assert echo.take(b"same") and echo.take(b"same") and not echo.take(b"same")
