"""The message types: generated code matches lcm-gen, every message is stamped, round trips."""
from __future__ import annotations

import filecmp
from pathlib import Path

import numpy as np
import pytest

import secact.msgs as msgs
from secact import msgtools
from secact.msgs.generate import HERE, generate


def test_checked_in_classes_match_lcm_gen(tmp_path):
    generated = [p for p in generate(tmp_path) if p.name != "__init__.py"]
    assert generated, "lcm-gen produced nothing"
    names = {p.name for p in generated}
    checked_in = {p.name for p in HERE.glob("*_t.py")}
    assert names == checked_in, "run python -m secact.msgs.generate"
    for p in generated:
        assert filecmp.cmp(p, HERE / p.name, shallow=False), (
            f"{p.name} differs from lcm-gen output: run python -m secact.msgs.generate")


def test_package_exports_every_generated_type(tmp_path):
    for p in generate(tmp_path):
        if p.name != "__init__.py":
            assert hasattr(msgs, p.stem), p.stem


@pytest.mark.parametrize("name", [n for n in msgs.MESSAGE_TYPES if not n.endswith("wrench_t")])
def test_every_message_carries_utime_and_tick(name):
    cls = msgs.MESSAGE_TYPES[name]
    assert "utime" in cls.__slots__ and "tick" in cls.__slots__


def test_round_trip_with_nested_wrenches():
    w = msgtools.wrench("torso", [10.0, 0, 0], point=[0, 0, 0.3])
    m = msgtools.external_force(["a", "b"], [1.5, -2.0], [w, w], confidence=0.75)
    m.utime, m.tick = 123, 7
    d = msgs.external_force_t.decode(m.encode())
    assert d.tick == 7 and d.utime == 123 and d.n_wrenches == 2
    assert d.wrenches[1].link == "torso" and d.wrenches[0].point[2] == 0.3
    assert d.confidence == 0.75 and list(d.tau_ext) == [1.5, -2.0]


def test_wrong_type_and_truncated_packets_raise_valueerror():
    s = msgtools.joint_state(["a"], [1.0]).encode()
    with pytest.raises(ValueError):
        msgs.joint_command_t.decode(s)
    with pytest.raises(Exception):
        msgs.joint_state_t.decode(s[:-3])


def test_command_gains_optional():
    c = msgtools.joint_command(["a", "b"], [0, 1])
    assert msgs.joint_command_t.decode(c.encode()).n_gains == 0
    c = msgtools.joint_command(["a", "b"], [0, 1], kp=[10, 20], kd=[1, 2])
    d = msgs.joint_command_t.decode(c.encode())
    assert d.n_gains == 2 and list(d.kp) == [10, 20]


def test_wrong_length_is_refused():
    with pytest.raises(ValueError, match="expected 2 values"):
        msgtools.motion_sample(["a", "b"], np.zeros(3))
