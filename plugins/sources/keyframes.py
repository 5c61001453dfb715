"""Keyframe source: joint values at key times, interpolated C2-continuously."""
from __future__ import annotations

import numpy as np

from secact.msgs import motion_sample_t
from secact.node import Node

from .motion import MOTION_PARAMS, load_for_node, motion_file_errors


class FileMotionSource(Node):
    """Shared by the file sources: load the whole trajectory at start, emit tick k's sample."""

    @classmethod
    def validate_params(cls, params, base_dir, defaults):
        """The motion file is read when the graph loads (against the graph's robot when it has
        one), so a file that cannot be used is a validation error naming it, not a fault."""
        return motion_file_errors(params, base_dir, defaults)

    def start(self):
        self.traj = load_for_node(self)
        self.ctx.counters["samples"] = len(self.traj.t)
        self._names = list(self.traj.names)
        self._n = len(self._names)
        t = self.traj
        if not all(a.dtype == np.float64 for a in (t.q, t.qd, t.qdd)):  # tolist must give floats
            t.q, t.qd, t.qdd = (np.asarray(a, dtype=np.float64) for a in (t.q, t.qd, t.qdd))

    def tick(self, k, inputs):
        q, qd, qdd = self.traj.sample(k)
        # the message built directly (what msgtools.motion_sample builds from float rows)
        m = motion_sample_t()
        m.n = self._n
        m.names = self._names[:]
        m.q, m.qd, m.qdd = q.tolist(), qd.tolist(), qdd.tolist()
        return {"motion": m}

    def summary(self):
        return ([f"{self.traj.source}: {len(self.traj.names)} joints, "
                 f"{self.traj.t[-1]:.3f} s at {self.traj.rate_hz:g} Hz" + self._span_note()]
                + [f"  note: {n}" for n in self.traj.notes])

    def _span_note(self) -> str:
        """What of the motion the run covers, where that is not all of it: a motion that
        starts moving after the run's end (the robot only held its first pose), or one cut
        short by the graph's duration."""
        ticks = self.ctx.ticks
        t, q = self.traj.t, self.traj.q
        if not ticks or len(t) < 2:
            return ""
        ends = ticks * self.ctx.dt
        moving = np.flatnonzero(np.any(np.abs(q - q[0]) > 1e-9, axis=1))
        if len(moving) and t[moving[0]] >= ends:
            return (f" -- it starts moving at {t[moving[0]]:.3f} s, after the run's end "
                    f"({ends:g} s): the robot only held its first pose (the graph's duration, "
                    f"or the file's times?)")
        if len(moving) and t[moving[-1]] > ends * 1.01 + self.ctx.dt:
            return (f" -- the run ends at {ends:g} s: {100 * ends / t[-1]:.0f} % of the motion "
                    f"ran (raise the graph's duration to {t[-1]:.3f} s for all of it)")
        return ""


    def primary_poses(self, n):
        """``n`` poses evenly spaced in time along the file's motion, in the robot's joint
        order (``None`` without a robot model)."""
        if self.ctx._robot_loader is None:
            return None
        traj = getattr(self, "traj", None) or load_for_node(self)
        names = list(self.ctx.robot.joint_names)
        if list(traj.names) != names:
            return None
        return traj.q[np.linspace(0, len(traj.t) - 1, int(n)).round().astype(int)]


class KeyframesSource(FileMotionSource):
    """Primary motion from a keyframes YAML file (``joints``, ``times``, ``frames``; optional
    ``units: deg``), interpolated by a clamped cubic spline: continuous in q, qd and qdd, at rest
    at the first and last keyframe. Joints are matched to the robot by name; after the last
    keyframe the final pose is held."""

    SCHEMA = {
        "type": "object", "additionalProperties": False, "required": ["path"],
        "properties": {"path": {"type": "string", "description": "keyframes .yaml, relative to "
                                                                 "the graph file"},
                       **{k: v for k, v in MOTION_PARAMS.items()
                          if k not in ("frame_rate", "units")}},
    }
