"""The fast codec is byte-identical to lcm-gen's, both ways, for every message type."""
from __future__ import annotations

import random

import pytest

from secact.msgs import (MESSAGE_TYPES, external_force_t, joint_command_t, joint_state_t,
                         node_status_t)

_PRIMITIVE = {"int8_t": (-128, 127), "int16_t": (-2**15, 2**15 - 1),
              "int32_t": (-2**31, 2**31 - 1), "int64_t": (-2**63, 2**63 - 1)}


def _random_message(cls, rng: random.Random, names_pool):
    """A message of ``cls`` with random values in every field (arrays sized by their fields)."""
    msg = cls()
    sizes = {}
    for field, typ, dim in zip(cls.__slots__, cls.__typenames__, cls.__dimensions__):
        if dim is None and typ in _PRIMITIVE:
            if any(field in (d or [None])[0:1] for d in cls.__dimensions__ if d):
                value = rng.randint(0, 6)  # a length field
                sizes[field] = value
            else:
                value = rng.randint(*_PRIMITIVE[typ])
            setattr(msg, field, value)
        elif dim is None and typ == "double":
            setattr(msg, field, rng.uniform(-1e6, 1e6))
        elif dim is None and typ == "string":
            setattr(msg, field, rng.choice(["", "x", "torso_pitch", "ü-ñ", "a" * 300]))
        elif dim is not None:
            n = dim[0] if isinstance(dim[0], int) else sizes[dim[0]]
            if typ == "double":
                setattr(msg, field, [rng.uniform(-10, 10) for _ in range(n)])
            elif typ == "string":
                setattr(msg, field, [rng.choice(names_pool) for _ in range(n)])
            elif typ == "byte":
                setattr(msg, field, bytes(rng.randrange(256) for _ in range(n)))
            elif typ in _PRIMITIVE:
                setattr(msg, field, [rng.randint(*_PRIMITIVE[typ]) for _ in range(n)])
            else:
                sub = next(c for name, c in MESSAGE_TYPES.items() if name.endswith(typ))
                setattr(msg, field, [_random_message(sub, rng, names_pool) for _ in range(n)])
    return msg


def _fields(msg):
    out = []
    for f in msg.__slots__:
        v = getattr(msg, f)
        if isinstance(v, (list, tuple)):
            v = [(_fields(x) if hasattr(x, "__slots__") else x) for x in v]
        out.append((f, v))
    return out


@pytest.mark.parametrize("name", sorted(MESSAGE_TYPES))
def test_encode_and_decode_equal_lcm_gen(name):
    cls = MESSAGE_TYPES[name]
    rng = random.Random(name)
    for _ in range(300):
        # A small pool of names so that the names cache sees repeats and changes.
        msg = _random_message(cls, rng, ["a", "bb", "left_wrist_x", "right_elbow_x", "é"])
        data = msg.encode()
        assert data == cls._lcmgen_encode(msg)
        assert _fields(cls.decode(data)) == _fields(cls._lcmgen_decode(data))


def test_names_that_change_between_messages_are_decoded_as_sent():
    """The decoder's shortcut (same names bytes as the last message) must not hide a change."""
    first, second = joint_state_t(), joint_state_t()
    for msg, names in ((first, ["j1", "j2"]), (second, ["j1", "j3"])):
        msg.n, msg.names, msg.q, msg.qd, msg.tau = 2, names, [0.0, 1.0], [0.0, 0.0], [0.0, 0.0]
    assert joint_state_t.decode(first.encode()).names == ["j1", "j2"]
    assert joint_state_t.decode(second.encode()).names == ["j1", "j3"]
    assert joint_state_t.decode(first.encode()).names == ["j1", "j2"]


@pytest.mark.parametrize("cls", [joint_command_t, external_force_t, node_status_t])
def test_wrong_fingerprint_and_truncation_raise_value_error(cls):
    rng = random.Random(1)
    data = _random_message(cls, rng, ["a", "b"]).encode()
    with pytest.raises(ValueError):
        cls.decode(b"\x00" * 8 + data[8:])
    for cut in range(9, len(data) - 1, max(1, len(data) // 20)):
        try:
            cls.decode(data[:cut])
        except ValueError:
            continue
        # lcm-gen decodes some prefixes too (a string array read short): the same then.
        assert _fields(cls.decode(data[:cut])) == _fields(cls._lcmgen_decode(data[:cut]))


def test_encoder_shortcuts_follow_changed_names_and_odd_lengths():
    """The encoder reuses the last names' bytes and skips slicing arrays of the right length;
    names changed in place, longer arrays (numpy too) and bytes or list MACs still encode as
    lcm-gen does, and an array shorter than its count fails as it does in lcm-gen."""
    import numpy as np
    m = joint_state_t()
    m.n, m.names, m.q, m.qd, m.tau = 2, ["a", "b"], [1.0, 2.0], [0.0, 0.0], [0.0, 0.0]
    assert m.encode() == joint_state_t._lcmgen_encode(m)
    m.names[1] = "c"  # the same list object, changed: must not reuse the cached bytes
    assert joint_state_t.decode(m.encode()).names == ["a", "c"]
    m.q = np.array([1.0, 2.0, 3.0])  # longer than n: cut to n
    assert m.encode() == joint_state_t._lcmgen_encode(m)
    m.q = [1.0]
    with pytest.raises(Exception) as ours:
        m.encode()
    with pytest.raises(Exception) as theirs:
        joint_state_t._lcmgen_encode(m)
    assert type(ours.value) is type(theirs.value)
    c = joint_command_t()
    for mac, mac_len in ((b"xyz", 2), ([1, 2, 3], 3), (b"", 0)):
        c.mac, c.mac_len = mac, mac_len
        assert c.encode() == joint_command_t._lcmgen_encode(c)


def test_external_force_with_and_without_wrenches_encodes_as_lcm_gen():
    """external_force_t goes through one pack while it has no wrenches and through the
    general encoder when it has some: alternating between the two (the same message object,
    as an emulator's push starts and ends) gives lcm-gen's bytes each time."""
    from secact.msgs import wrench_t
    m = external_force_t()
    m.n, m.names, m.tau_ext, m.confidence = 3, ["a", "bb", "c"], [1.0, -2.5, 3e9], 1.0
    w = wrench_t()
    w.link, w.point, w.force, w.torque = "hand", [0.0, 0.1, 0.2], [1.0, 2.0, 3.0], [0.0, 0.0, 1.0]
    for n in (0, 1, 0, 2, 0):
        m.wrenches, m.n_wrenches = [w] * n, n
        data = m.encode()
        assert data == external_force_t._lcmgen_encode(m)
        back = external_force_t.decode(data)
        assert back.n_wrenches == n and [x.link for x in back.wrenches] == ["hand"] * n
    m.wrenches, m.n_wrenches = [], 1  # fewer wrenches than counted: fails as lcm-gen does
    with pytest.raises(IndexError):
        external_force_t._lcmgen_encode(m)
    with pytest.raises(IndexError):
        m.encode()
