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
