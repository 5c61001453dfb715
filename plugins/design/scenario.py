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

from secact.errors import ConfigError, did_you_mean
from secact.yamlsrc import LineMap, load_yaml, read_text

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
    #: the file's key lines (for errors the designed graphs meet in what the scenario wrote)
    lines: LineMap | None = None
    _window: dict = field(default_factory=dict, repr=False)

    @property
    def pushes(self) -> bool:
        """Whether the scenario pushes the robot (the design then amplifies the push)."""
        return self.pushes_file is not None

    def push_window(self, settle_s: float = 1.0) -> tuple | None:
        """(first push start, last push end + ``settle_s``) [s]: where a push's response is
        judged; None without pushes."""
        if self.pushes_file is None:
            return None
        spans = self._window.get("spans")
        if spans is None:  # read once: every candidate of a design asks
            from secact.plugins.hw_robot.pushes import build_pushes, load_push_file
            pushes = build_pushes(load_push_file(self.pushes_file))
            spans = self._window["spans"] = ((min(p.start for p in pushes),
                                              max(p.end for p in pushes)) if pushes else ())
        if not spans:
            return None
        return spans[0], spans[1] + settle_s

    def locate(self, err: ConfigError) -> ConfigError | None:
        """``err``, met in a designed graph at what this scenario put there (the estimator
        node, a technique param), as an error of the scenario file at its key and line; None
        for an error of the graph's own."""
        p = tuple(err.path)
        if p[:2] == ("nodes", "estimator") and self.estimator is not None:
            mine = ("estimator",) + p[2:]
        elif (len(p) >= 4 and p[:3] == ("nodes", "technique", "params")
              and p[3] in self.technique_params):
            mine = ("technique",) + p[3:]
        else:
            return None
        out = (self.lines.error(mine, err.message) if self.lines is not None
               else ConfigError(err.message, str(self.path), None, mine))
        return out

    def files(self) -> list:
        """The files a design depends on beside the robot and the motion."""
        return [self.path] + ([self.pushes_file] if self.pushes_file else [])


def load_scenario(path) -> Scenario:
    """Read and check a scenario file (a :class:`ConfigError` names the file and key)."""
    path = Path(path).resolve()
    data, lines = load_yaml(path, read_text(path, "scenario file"))
    if not isinstance(data, dict):
        raise lines.error((), "a scenario file is a mapping (description, pushes_file, seed, "
                              "estimator, technique)")
    for key in data:
        if key not in KEYS:
            raise lines.error((key,), f"unknown key '{key}'{did_you_mean(str(key), KEYS)}")
    sc = Scenario(path, str(data.get("description", "")), lines=lines)
    if data.get("pushes_file") is not None:
        pf = (path.parent / str(data["pushes_file"])).resolve()
        if not pf.exists():
            raise lines.error(("pushes_file",), f"{pf} does not exist")
        sc.pushes_file = pf
        try:
            sc.push_window()
        except Exception as exc:  # the pushes file's own error, named
            raise lines.error(("pushes_file",), str(exc)) from None
    if data.get("seed") is not None:
        if not isinstance(data["seed"], int) or isinstance(data["seed"], bool):
            raise lines.error(("seed",), f"an integer, got {data['seed']!r}")
        sc.seed = int(data["seed"])
    est = data.get("estimator")
    if est is not None:
        if not isinstance(est, dict) or not isinstance(est.get("type"), str) or \
                set(est) - {"type", "params"} or not isinstance(est.get("params", {}), dict):
            raise lines.error(("estimator",), "a mapping with 'type' (a node type) and "
                                              "optional 'params'")
        sc.estimator = {"type": est["type"], "params": dict(est.get("params") or {})}
    tp = data.get("technique") or {}
    if not isinstance(tp, dict):
        raise lines.error(("technique",), "a mapping of params every technique gets")
    sc.technique_params = dict(tp)
    if sc.estimator is not None and not sc.pushes:
        raise lines.error(("estimator",), "an estimator without pushes_file has nothing to "
                                          "estimate")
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
