"""Live primary motion from an LCM channel, re-timed to the graph's ticks."""
from __future__ import annotations

import numpy as np

from secact.msgs import joint_state_t, motion_sample_t
from secact.msgtools import motion_sample
from secact.node import Node


class LcmStreamSource(Node):
    """Re-time a live stream to the graph clock.

    Reads either its ``motion`` input (motion_sample_t, passed through) or its ``state`` input
    (joint_state_t: q and qd taken, qdd by finite difference of qd), or, with ``channel`` set,
    subscribes itself to that LCM channel on ``url`` (for a publisher outside the graph; messages
    of either type are accepted). Each tick it emits the newest sample received, mapped to the
    robot's joints by name (joints the stream lacks hold ``hold_value``); before the first sample
    it emits the zero pose, after a gap it holds the last pose at rest (qd = qdd = 0) once the
    sample is older than ``timeout_s``.
    """

    SCHEMA = {
        "type": "object", "additionalProperties": False,
        "properties": {
            "channel": {"type": "string", "description": "subscribe directly to this channel"},
            "url": {"type": "string", "default": "udpm://239.255.76.67:7667?ttl=0"},
            "timeout_s": {"type": "number", "exclusiveMinimum": 0, "default": 0.1},
            "hold_value": {"type": "number", "default": 0.0},
        },
    }

    def start(self):
        self.names = list(self.ctx.robot.joint_names)
        self.index = {n: i for i, n in enumerate(self.names)}
        n = len(self.names)
        self.q = np.full(n, float(self.params["hold_value"]))
        self.qd = np.zeros(n)
        self.qdd = np.zeros(n)
        self.last_k = None
        self._pending = []
        self.lc = None
        if self.params.get("channel"):
            import lcm
            self.lc = lcm.LCM(self.params["url"])
            self.lc.subscribe(self.params["channel"], self._on_raw)

    def _on_raw(self, channel, data):
        for cls in (motion_sample_t, joint_state_t):
            try:
                self._pending.append(cls.decode(data))
                return
            except ValueError:
                continue
        self.ctx.counters["undecodable"] += 1

    def _take(self, msg, k):
        unknown = [nm for nm in msg.names if nm not in self.index]
        if unknown:
            self.ctx.counters["unknown_joint_samples"] += 1
        qd_prev = self.qd.copy()
        for nm, i in ((nm, self.index[nm]) for nm in msg.names if nm in self.index):
            j = list(msg.names).index(nm)
            self.q[i] = msg.q[j]
            self.qd[i] = msg.qd[j]
            if isinstance(msg, motion_sample_t):
                self.qdd[i] = msg.qdd[j]
        if isinstance(msg, joint_state_t):
            dt = self.ctx.dt * (k - self.last_k) if self.last_k is not None else None
            self.qdd = (self.qd - qd_prev) / dt if dt else np.zeros_like(self.qd)
        self.last_k = k
        self.ctx.counters["samples"] += 1

    def tick(self, k, inputs):
        if self.lc is not None:
            while self.lc.handle_timeout(0) > 0:
                pass
            for msg in self._pending:
                self._take(msg, k)
            self._pending.clear()
        for port in ("motion", "state"):
            msg = inputs.get(port)
            if msg is not None:
                self._take(msg, k)
        if self.last_k is not None and (k - self.last_k) * self.ctx.dt > self.params["timeout_s"]:
            self.qd[:] = 0.0
            self.qdd[:] = 0.0
            self.ctx.counters["stale_ticks"] += 1
        return {"motion": motion_sample(self.names, self.q, self.qd, self.qdd)}
