"""npz_sink keeps its rows in fixed-size chunks (no copy and no large allocation mid-run) and
writes every row, in order, whatever the number of chunks."""
from __future__ import annotations

import numpy as np

from secact.msgtools import joint_state
from secact.node import NodeContext
from secact.plugins.basic import npz_sink


def test_rows_across_many_chunks_are_all_written_in_order(tmp_path, monkeypatch):
    monkeypatch.setattr(npz_sink, "_CHUNK_ROWS", 4)
    ctx = NodeContext("log", "test", 1000.0, tmp_path)
    sink = npz_sink.NpzSink(ctx, {"path": str(tmp_path / "out.npz")})
    sink.start()
    names = ["a", "b", "c"]
    rng = np.random.default_rng(0)
    q = rng.normal(size=(11, 3))
    for k in range(11):
        msg = joint_state(names, q[k], q[k] * 2, -q[k])
        msg.tick = k
        sink.tick(k, {"state": msg})
    assert len(sink.rows["state"].chunks) == 3   # 4 + 4 + 3 rows
    sink.stop()
    out = np.load(tmp_path / "out.npz")
    assert out["state_tick"].tolist() == list(range(11))
    assert np.array_equal(out["state_q"], q) and np.array_equal(out["state_tau"], -q)
    assert list(out["state_names"]) == names


class _Robot:
    dof = 3


def _pooled_sink(tmp_path, ticks):
    ctx = NodeContext("log", "test", 1000.0, tmp_path, robot_loader=_Robot)
    ctx.ticks = ticks
    sink = npz_sink.NpzSink(ctx, {"path": str(tmp_path / "out.npz")})
    sink.start()
    return sink


def test_a_run_of_known_length_takes_its_chunks_from_buffers_made_before_it(tmp_path,
                                                                                monkeypatch):
    """With the run's ticks and the robot known, start() makes the chunk buffers (none is made
    in a tick); the rows read back the same across pooled chunks of a shared pool, and a run
    longer than its pool goes on making chunks."""
    monkeypatch.setattr(npz_sink, "_POOL_CHUNK_BYTES", 8 + 3 * 8 * 3 + 1)   # one state row
    names = ["a", "b", "c"]
    q = np.random.default_rng(1).normal(size=(9, 3))
    for ticks, made in ((9, 0), (1, 3)):   # 3 ports x (ticks + 1) buffers; one port takes 9
        sink = _pooled_sink(tmp_path, ticks)
        assert len(sink.pool) == npz_sink._POOL_PORTS * (ticks + 1)
        for k in range(9):
            msg = joint_state(names, q[k], q[k] * 2, -q[k])
            msg.tick = k
            sink.tick(k, {"state": msg, "command": None})
        rows = sink.rows["state"]
        assert rows.chunk_rows == 1 and len(rows.chunks) == 9 and rows.made == made
        sink.stop()
        out = np.load(tmp_path / "out.npz")
        assert out["state_tick"].tolist() == list(range(9))
        assert np.array_equal(out["state_q"], q) and np.array_equal(out["state_qd"], 2 * q)


def test_no_pool_without_a_robot_or_a_known_length(tmp_path):
    """A graph without a robot (or a run of unknown length) makes its chunks as it goes."""
    ctx = NodeContext("log", "test", 1000.0, tmp_path)
    ctx.ticks = 1000
    sink = npz_sink.NpzSink(ctx, {"path": str(tmp_path / "out.npz")})
    sink.start()
    assert sink.pool == []
    assert _pooled_sink(tmp_path, None).pool == []
