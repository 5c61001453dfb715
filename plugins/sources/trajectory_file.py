"""Recorded-trajectory source: CSV or NPZ with named columns, resampled to the graph rate."""
from __future__ import annotations

from .keyframes import FileMotionSource
from .motion import MOTION_PARAMS


class TrajectoryFileSource(FileMotionSource):
    """Primary motion from a recorded joint trajectory: a CSV with a header row, or an NPZ with
    one array per column; a ``time`` column [s] (or the ``frame_rate`` param) gives the sample
    times, any rate. Resampled to the graph rate by a natural C2 cubic spline (qd, qdd analytic).
    Columns are matched to robot joints by name; an unknown column is an error naming the file
    and the column with a did-you-mean."""

    SCHEMA = {
        "type": "object", "additionalProperties": False, "required": ["path"],
        "properties": {"path": {"type": "string", "description": ".csv or .npz, relative to the "
                                                                 "graph file"},
                       **MOTION_PARAMS},
    }
