"""Writing a decoded LCM log as MCAP (JSON messages, JSON schemas).

Message layout, per LCM type (``tick`` and ``utime`` kept; ``timestamp`` is the log time as
``{sec, nsec}``, the field Foxglove uses for message time):

* ``joint_state_t`` -> ``secact.JointState``: ``name``, ``position``, ``velocity``, ``effort``
  (the ``sensor_msgs/JointState`` field names) and ``joints: {name: {position, velocity,
  effort}}`` so a plot can address a joint by name (``/measured/STATE.joints.elbow.position``);
* ``joint_command_t`` -> ``secact.JointCommand``: as above with ``effort`` the feedforward
  torque, plus ``kp``/``kd`` when the command carries gains;
* ``motion_sample_t`` -> ``secact.MotionSample``: ``position``, ``velocity``, ``acceleration``;
* ``external_force_t`` -> ``secact.ExternalForce``: ``name``, ``tau_ext``, ``wrenches``;
* ``node_status_t`` on the status channel -> ``secact.NodeStatus`` on ``/status/NODE``:
  ``state``, ``message`` and ``counters: {name: value}``.

The graph recorded in the log is kept as MCAP metadata ``secact.graph``; the robot file, when
it can be read, as an attachment.
"""
from __future__ import annotations

import json
import math
import os
from pathlib import Path

from secact import msgs
from secact.errors import ConfigError

STATUS_CHANNEL = "SECACT_STATUS"
GRAPH_CHANNEL = "SECACT_GRAPH"
#: A value that was NaN or infinite in the log is ``null`` (JSON has no NaN: a bare ``NaN``
#: token made the whole message unreadable to Foxglove).
_NUMBER = {"type": ["number", "null"]}
_NUM_ARRAY = {"type": "array", "items": _NUMBER}
_STR_ARRAY = {"type": "array", "items": {"type": "string"}}
_STAMP = {"type": "object", "properties": {"sec": {"type": "integer"},
                                           "nsec": {"type": "integer"}}}
_BASE = {"timestamp": _STAMP, "tick": {"type": "integer"}, "utime": {"type": "integer"}}


def _schema(title, props) -> dict:
    return {"title": title, "type": "object", "properties": {**_BASE, **props}}


_JOINTS = {"type": "object", "additionalProperties": {"type": "object", "properties": {
    k: _NUMBER for k in ("position", "velocity", "effort", "acceleration")}}}
SCHEMAS = {
    "joint_state_t": _schema("secact.JointState", {"name": _STR_ARRAY, "position": _NUM_ARRAY,
                                                   "velocity": _NUM_ARRAY, "effort": _NUM_ARRAY,
                                                   "joints": _JOINTS}),
    "joint_command_t": _schema("secact.JointCommand", {
        "name": _STR_ARRAY, "position": _NUM_ARRAY, "velocity": _NUM_ARRAY, "effort": _NUM_ARRAY,
        "kp": _NUM_ARRAY, "kd": _NUM_ARRAY, "joints": _JOINTS}),
    "motion_sample_t": _schema("secact.MotionSample", {
        "name": _STR_ARRAY, "position": _NUM_ARRAY, "velocity": _NUM_ARRAY,
        "acceleration": _NUM_ARRAY, "joints": _JOINTS}),
    "external_force_t": _schema("secact.ExternalForce", {
        "name": _STR_ARRAY, "tau_ext": _NUM_ARRAY, "confidence": _NUMBER,
        "wrenches": {"type": "array", "items": {
            "type": "object", "properties": {"link": {"type": "string"}, "point": _NUM_ARRAY,
                                             "force": _NUM_ARRAY, "torque": _NUM_ARRAY}}}}),
    "node_status_t": _schema("secact.NodeStatus", {
        "graph": {"type": "string"}, "node": {"type": "string"}, "process": {"type": "string"},
        "state": {"type": "integer"}, "message": {"type": "string"},
        "counters": {"type": "object", "additionalProperties": {"type": "integer"}}}),
}


def _num(x) -> float | None:
    x = float(x)
    return x if math.isfinite(x) else None


def _fl(xs) -> list:
    v = [float(x) for x in xs]
    total = sum(v)
    if total - total == 0:   # all finite (x - x is 0 only for finite x): the common case
        return v
    return [x if math.isfinite(x) else None for x in v]


def _joints(names, **cols) -> dict:
    """``{joint: {column: value}}`` from the columns (lists from :func:`_fl`) that have one
    value per joint."""
    keys = [k for k, v in cols.items() if len(v) == len(names)]
    rows = zip(*(cols[k] for k in keys)) if keys else ((),) * len(names)
    return {n: dict(zip(keys, row)) for n, row in zip(names, rows)}


def to_json(type_name: str, m, log_time_ns: int) -> dict:
    """The JSON message of one decoded LCM message (see module docstring)."""
    out = {"timestamp": {"sec": log_time_ns // 1_000_000_000, "nsec": log_time_ns % 1_000_000_000},
           "tick": int(m.tick), "utime": int(m.utime)}
    if type_name == "joint_state_t":
        names = list(m.names)
        q, qd, tau = _fl(m.q), _fl(m.qd), _fl(m.tau)
        out.update(name=names, position=q, velocity=qd, effort=tau,
                   joints=_joints(names, position=q, velocity=qd, effort=tau))
    elif type_name == "joint_command_t":
        names = list(m.names)
        q, qd, tau = _fl(m.q), _fl(m.qd), _fl(m.tau_ff)
        out.update(name=names, position=q, velocity=qd, effort=tau,
                   joints=_joints(names, position=q, velocity=qd, effort=tau))
        if int(getattr(m, "n_gains", 0)):
            out.update(kp=_fl(m.kp), kd=_fl(m.kd))
    elif type_name == "motion_sample_t":
        names = list(m.names)
        q, qd, qdd = _fl(m.q), _fl(m.qd), _fl(m.qdd)
        out.update(name=names, position=q, velocity=qd, acceleration=qdd,
                   joints=_joints(names, position=q, velocity=qd, acceleration=qdd))
    elif type_name == "external_force_t":
        # (the confidence is the message's, one for all its wrenches)
        out.update(name=list(m.names), tau_ext=_fl(m.tau_ext), confidence=_num(m.confidence),
                   wrenches=[{"link": w.link, "point": _fl(w.point), "force": _fl(w.force),
                              "torque": _fl(w.torque)} for w in m.wrenches])
    elif type_name == "node_status_t":
        out.update(graph=m.graph, node=m.node, process=m.process, state=int(m.state),
                   message=m.message,
                   counters=dict(zip(m.counter_names, (int(v) for v in m.counter_values))))
    return out


def export_mcap(log_path, out_path, registry=None, graph=None, check_outputs=None) -> dict:
    """Write the LCM log ``log_path`` as MCAP to ``out_path``; returns ``{messages, topics}``.
    Roles come from :func:`secact.plugins.report.logdata.load_log` (the graph in the log, or
    ``graph``, or the channel names). ``check_outputs(run)``, if given, is called with the
    decoded run before anything is written (to refuse an output onto a file it names)."""
    from secact.plugins.report.logdata import load_log

    run = load_log(log_path, registry, graph)   # ConfigError for a missing/unreadable log
    if check_outputs is not None:
        check_outputs(run)
    prefix = (run.graph_data or {}).get("channel_prefix", "") or ""
    roles = {ch: s.role for ch, s in run.series.items()}
    fps = {cls._get_packed_fingerprint(): cls for cls in msgs.MESSAGE_TYPES.values()}
    Path(out_path).parent.mkdir(parents=True, exist_ok=True)
    counts: dict = {}
    # written beside the output and moved onto it only when whole: an export that fails half
    # way leaves an earlier file of that name as it was, not a truncated MCAP over it
    out_path = Path(out_path)
    part = out_path.with_name(f".{out_path.name}.part")
    try:
        _write(part, log_path, run, prefix, roles, fps, counts)
        if not counts:
            raise ConfigError("the log holds no messages to export", os.fspath(log_path))
        os.replace(part, out_path)
    finally:
        if part.exists():
            part.unlink()
    return {"messages": sum(counts.values()), "topics": sorted(counts)}


def _write(out_path: Path, log_path, run, prefix: str, roles: dict, fps: dict,
           counts: dict) -> None:
    """The MCAP of the decoded ``run`` (the log at ``log_path``) into ``out_path``; ``counts``
    gets the messages per topic."""
    import lcm
    from mcap.writer import Writer
    with open(out_path, "wb") as fh:
        w = Writer(fh)
        w.start(profile="", library="secact")
        schema_ids = {}
        channels = {}

        def channel(topic, type_name, meta):
            if topic not in channels:
                if type_name not in schema_ids:
                    s = SCHEMAS[type_name]
                    schema_ids[type_name] = w.register_schema(
                        name=s["title"], encoding="jsonschema", data=json.dumps(s).encode())
                channels[topic] = w.register_channel(topic=topic, message_encoding="json",
                                                     schema_id=schema_ids[type_name],
                                                     metadata=meta)
            return channels[topic]

        log = lcm.EventLog(os.fspath(log_path), "r")
        try:
            for ev in log:
                cls = fps.get(bytes(ev.data[:8]))
                if cls is None or cls.__name__ not in SCHEMAS:
                    continue
                try:
                    m = cls.decode(ev.data)
                except Exception:
                    continue
                ch = ev.channel[len(prefix):] if prefix and ev.channel.startswith(prefix) \
                    else ev.channel
                tn = cls.__name__
                if tn == "node_status_t" and ch == STATUS_CHANNEL:
                    topic, meta = f"/status/{m.node}", {"lcm_channel": ev.channel, "role": "status"}
                else:
                    role = roles.get(ch)
                    topic = f"/{role}/{ch}" if role else f"/{ch}"
                    meta = {"lcm_channel": ev.channel, "lcm_type": tn, "role": role or ""}
                cid = channel(topic, tn, meta)
                t_ns = int(ev.timestamp) * 1000
                w.add_message(channel_id=cid, log_time=t_ns, publish_time=t_ns,
                              sequence=counts.get(topic, 0),
                              data=json.dumps(to_json(tn, m, t_ns), allow_nan=False).encode())
                counts[topic] = counts.get(topic, 0) + 1
        finally:
            log.close()
        if run.graph_data is not None:
            import yaml
            w.add_metadata("secact.graph", {"name": run.name, "rate_hz": str(run.rate_hz),
                                            "robot": run.robot_path or "",
                                            "yaml": yaml.safe_dump(run.graph_data,
                                                                   sort_keys=False)})
        if run.robot_path and os.path.isfile(run.robot_path):
            data = Path(run.robot_path).read_bytes()
            w.add_attachment(log_time=0, create_time=0, name=os.path.basename(run.robot_path),
                             media_type="text/plain", data=data)
        w.finish()
