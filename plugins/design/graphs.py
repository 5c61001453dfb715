"""The graphs ``secact design`` writes: a primary-motion source, the technique (or none, for
the baseline), the robot driver and the emulated robot behind it, and an npz log; the same
shape as a hand-written tennis graph. A graph is a plain mapping until :func:`write_graph`
dumps it with its design notes as a comment header."""
from __future__ import annotations

import os
from pathlib import Path

import yaml


def _rel(path: Path, base: Path) -> str:
    return os.path.relpath(Path(path).resolve(), Path(base).resolve())


def graph_dict(name: str, out_dir: Path, robot: Path, motion: Path, duration: float,
               technique: dict | None, motion_params: dict | None = None) -> dict:
    """A graph mapping. ``technique``: ``{"type": ..., "params": {...}}`` or None (baseline:
    the driver follows the primary motion with the hardware's own gains); ``motion_params``
    (``names``, ``floating_base``, ...) go to the source and the technique alike."""
    rel_motion = _rel(motion, out_dir)
    source_type = "keyframes" if Path(motion).suffix.lower() in (".yaml", ".yml") else "trajectory_file"
    mp = {"missing": "zero", **(motion_params or {})}
    nodes = {"source": {"type": source_type, "params": {"path": rel_motion, **mp},
                        "outputs": {"motion": "PRIMARY"}}}
    if technique is not None:
        params = dict(technique["params"])
        params.setdefault("motion", rel_motion)
        for k, v in mp.items():
            params.setdefault(k, v)
        nodes["technique"] = {"type": technique["type"], "params": params,
                              "inputs": {"motion": "PRIMARY"},
                              "outputs": {"command": "TECH_COMMAND", "sim_state": "TECH_SIM_STATE"}}
        driver_in = {"command": "TECH_COMMAND", "robot_state": "ROBOT_STATE"}
        log_in = {"motion": "PRIMARY", "state": "ROBOT_STATE", "command": "TECH_COMMAND"}
    else:
        driver_in = {"motion": "PRIMARY", "robot_state": "ROBOT_STATE"}
        log_in = {"motion": "PRIMARY", "state": "ROBOT_STATE"}
    nodes["driver"] = {"type": "robot_driver", "inputs": driver_in,
                       "outputs": {"robot_command": "ROBOT_COMMAND", "state": "MEASURED"}}
    nodes["emulator"] = {"type": "robot_emulator",
                         "inputs": {"command": {"channel": "ROBOT_COMMAND", "delay": 1}},
                         "outputs": {"state": "ROBOT_STATE", "truth": "ROBOT_PUSH_TRUTH"}}
    nodes["log"] = {"type": "npz_sink", "params": {"path": f"logs/{name}.npz"}, "inputs": log_in}
    return {"name": name, "duration": round(float(duration), 3),
            "clock": {"mode": "lockstep", "rate_hz": 1000},
            "record": f"logs/{name}.lcmlog",
            "defaults": {"robot": _rel(robot, out_dir), "simulator": "exudyn"},
            "nodes": nodes}


class _Dumper(yaml.SafeDumper):
    """Flow style for the innermost mappings and lists (one line per param), and every value
    written out where it is used: a dict the graph holds twice (one ``rest`` for the source and
    the technique) is not an ``&id001`` anchor and ``*id001`` alias, which a reader of the
    graph has to resolve by hand."""

    def ignore_aliases(self, data) -> bool:
        """Never an alias (see the class)."""
        return True


def _represent_dict(dumper, data):
    flow = all(not isinstance(v, (dict, list)) for v in data.values()) and len(data) > 0
    return dumper.represent_mapping("tag:yaml.org,2002:map", data.items(), flow_style=flow)


def _represent_list(dumper, data):
    flow = all(not isinstance(v, (dict, list)) for v in data)
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=flow)


_Dumper.add_representer(dict, _represent_dict)
_Dumper.add_representer(list, _represent_list)


def dump_graph(graph: dict, notes: list[str]) -> str:
    """The graph as YAML text with ``notes`` as the comment header."""
    head = "".join(f"# {ln}\n" if ln else "#\n" for ln in notes)
    body = yaml.dump(graph, Dumper=_Dumper, sort_keys=False, width=100)
    return head + body


def write_graph(path: Path, graph: dict, notes: list[str]) -> Path:
    """Write the graph (with its notes) to ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(dump_graph(graph, notes))
    return path
