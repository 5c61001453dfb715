"""npz_sink keeps its rows in fixed-size chunks (no copy and no large allocation mid-run) and
writes every row, in order, whatever the number of chunks."""
from __future__ import annotations

import numpy as np
import pytest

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


def test_a_run_whose_rows_would_not_fit_in_memory_ends_at_its_first_tick(tmp_path):
    """The sink keeps its rows in memory until the run ends: a day-long run of the tennis graph
    (392 bytes a tick on one port) had grown towards tens of GB, on its way to the kernel's
    OOM killer. Projected over the run's ticks at a port's first row, more than the machine has
    available ends the run at once, cleanly, with the figures and the way out."""
    import os
    from conftest import CONFIGS, run_cli
    avail = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    if 392 * 86400 * 1000 <= avail:
        pytest.skip(f"this machine has {avail / 1e9:.0f} GB available: a day's rows fit")
    res = run_cli("run", str(CONFIGS / "tennis_ff.yaml"), "--duration", "86400", "--no-record",
                  "--no-progress", "--set", f"nodes.log.params.path={tmp_path}/r.npz")
    assert res.code == 1, res.err[-800:]
    assert "node 'log' (type npz_sink" in res.err and "failed at tick 0" in res.err
    assert "GB for its rows over the run's 86400000 ticks" in res.err
    assert "record a shorter --duration, or leave the npz out" in res.err
