"""A push scenario for ``secact design --scenario FILE``: what happens to the robot besides the
primary motion (pushes on the emulated robot, an estimator that turns the hardware-vs-
simulation difference into the external torques the technique amplifies, objects the
simulation holds), so that the designed graphs are the whole experiment and not only the
primary motion's part of it.

The file (YAML; paths relative to it)::

    description: fore/aft chest push during the box carry
    pushes_file: ../pushes/box_torso_push.yaml     # the emulator's pushes
    seed: 5                                         # the emulator's sensor-noise seed
    estimator:                                      # a node reading MEASURED and ROBOT_COMMAND
      type: difference_estimator
      params: {contact_points: {torso: [[0.125, 0.0, 0.40]]}}
    technique: {virtual_objects: [...]}             # params every technique gets

Rules it brings (printed by the design): the emulated robot starts at the motion's first pose;
every technique reads the estimate (one tick late: the estimator reads the command the
technique's own tick produced); the design's amplification lever is ``external_scale`` (the
paper's amplified push, Sec. VI-B) instead of the simulated mass; and every joint yields to
the push in F&F and eigen (all at the lowest gains the check admits, the feedforward carrying
the motion): a joint at the hardware's gains cannot give under a push.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from secact.errors import ConfigError
from secact.yamlsrc import read_text, safe_load

#: Keys a scenario file may have.
KEYS = {"description", "pushes_file", "seed", "estimator", "technique"}
#: Channels the scenario's nodes use (beside the designed graph's own).
ESTIMATE_CHANNEL = "EST_EXTERNAL"


@dataclass
class Scenario:
    """A loaded scenario (paths absolute)."""

    path: Path
    description: str = ""
    pushes_file: Path | None = None
    seed: int | None = None
    estimator: dict | None = None
    technique_params: dict = field(default_factory=dict)

    @property
    def pushes(self) -> bool:
        """Whether the scenario pushes the robot (the design then amplifies the push)."""
        return self.pushes_file is not None

    def push_window(self, settle_s: float = 1.0) -> tuple | None:
        """(first push start, last push end + ``settle_s``) [s]: where a push's response is
        judged; None without pushes."""
        if self.pushes_file is None:
            return None
        from secact.plugins.hw_robot.pushes import build_pushes, load_push_file
        pushes = build_pushes(load_push_file(self.pushes_file))
        if not pushes:
            return None
        return min(p.start for p in pushes), max(p.end for p in pushes) + settle_s

    def files(self) -> list:
        """The files a design depends on beside the robot and the motion."""
        return [self.path] + ([self.pushes_file] if self.pushes_file else [])


def load_scenario(path) -> Scenario:
    """Read and check a scenario file (a :class:`ConfigError` names the file and key)."""
    path = Path(path).resolve()
    data = safe_load(read_text(path, "scenario file"), str(path))
    if not isinstance(data, dict):
        raise ConfigError("a scenario file is a mapping (description, pushes_file, seed, "
                          "estimator, technique)", str(path))
    unknown = sorted(set(data) - KEYS)
    if unknown:
        raise ConfigError(f"unknown key(s) {', '.join(unknown)} (known: "
                          f"{', '.join(sorted(KEYS))})", str(path))
    sc = Scenario(path, str(data.get("description", "")))
    if data.get("pushes_file") is not None:
        pf = (path.parent / str(data["pushes_file"])).resolve()
        if not pf.exists():
            raise ConfigError(f"pushes_file: {pf} does not exist", str(path))
        sc.pushes_file = pf
        try:
            sc.push_window()
        except Exception as exc:  # the pushes file's own error, named
            raise ConfigError(f"pushes_file: {exc}", str(path)) from None
    if data.get("seed") is not None:
        if not isinstance(data["seed"], int) or isinstance(data["seed"], bool):
            raise ConfigError(f"seed: an integer, got {data['seed']!r}", str(path))
        sc.seed = int(data["seed"])
    est = data.get("estimator")
    if est is not None:
        if not isinstance(est, dict) or not isinstance(est.get("type"), str) or \
                set(est) - {"type", "params"} or not isinstance(est.get("params", {}), dict):
            raise ConfigError("estimator: a mapping with 'type' (a node type) and optional "
                              "'params'", str(path))
        sc.estimator = {"type": est["type"], "params": dict(est.get("params") or {})}
    tp = data.get("technique") or {}
    if not isinstance(tp, dict):
        raise ConfigError("technique: a mapping of params every technique gets", str(path))
    sc.technique_params = dict(tp)
    if sc.estimator is not None and not sc.pushes:
        raise ConfigError("an estimator without pushes_file has nothing to estimate", str(path))
    return sc


def add_to_graph(graph: dict, scenario: Scenario, out_dir: Path, first_pose: dict,
                 has_technique: bool) -> dict:
    """Add the scenario to a designed graph mapping (in place; returned): the emulator's
    pushes, seed and initial pose; the estimator and the technique's ``external`` input when
    there is a technique; the scenario's technique params under the design's own."""
    nodes = graph["nodes"]
    emu = nodes["emulator"].setdefault("params", {})
    emu["initial_pose"] = dict(first_pose)
    if scenario.pushes_file is not None:
        emu["pushes_file"] = os.path.relpath(scenario.pushes_file, Path(out_dir).resolve())
    if scenario.seed is not None:
        emu["seed"] = scenario.seed
    if not has_technique:
        return graph
    tech = nodes["technique"]
    tech["params"] = {**scenario.technique_params, **tech["params"]}
    if scenario.estimator is not None:
        # (before the log: graph order is tick order, and the log reads the estimate)
        log = nodes.pop("log")
        nodes["estimator"] = {"type": scenario.estimator["type"],
                              **({"params": scenario.estimator["params"]}
                                 if scenario.estimator["params"] else {}),
                              "inputs": {"state": "MEASURED", "command": "ROBOT_COMMAND"},
                              "outputs": {"external": ESTIMATE_CHANNEL}}
        nodes["log"] = log
        tech["inputs"]["external"] = {"channel": ESTIMATE_CHANNEL, "delay": 1}
        log["inputs"]["external"] = ESTIMATE_CHANNEL
    return graph
