"""The technique API (secact.plugins.technique_common) is what the builtin techniques use, and
nothing else of it: a third party subclassing it stands where SIL, F&F and eigen stand."""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

import secact.plugins.technique_common as api
from secact.plugins.technique_common import (API_VERSION, TechniqueApiError, require_api,
                                             technique_node_type, technique_schema)

PLUGINS = Path(__file__).resolve().parent.parent / "plugins"


def _imports(path: Path):
    """(module, name) of every ``from X import name`` in a file."""
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module:
            for alias in node.names:
                yield node.module, alias.name
        elif isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, None


@pytest.mark.parametrize("technique", ["sil", "ff", "eigen"])
def test_builtin_techniques_use_only_the_public_api(technique):
    for path in (PLUGINS / technique).glob("*.py"):
        for module, name in _imports(path):
            if module.startswith("secact.plugins.") and not module.startswith(
                    f"secact.plugins.{technique}"):
                assert module == "secact.plugins.technique_common", (path, module)
                assert name in api.__all__, (path, name)


def test_every_public_name_is_documented():
    for name in api.__all__:
        obj = getattr(api, name)
        if callable(obj):
            assert obj.__doc__ and obj.__doc__.strip(), name


def test_require_api():
    require_api(API_VERSION[0])
    require_api(API_VERSION[0], API_VERSION[1])
    with pytest.raises(TechniqueApiError, match=r"needs secact's technique API 2\.0"):
        require_api(API_VERSION[0] + 1)
    with pytest.raises(TechniqueApiError, match="or a later"):
        require_api(API_VERSION[0], API_VERSION[1] + 1)


def test_builtins_are_registered_as_a_third_party_would(secact_registry):
    from secact.plugins.sil.technique import SilTechnique
    mine = technique_node_type("sil", SilTechnique)
    theirs = secact_registry.node_type("sil")
    assert mine.kind == theirs.kind == "technique"
    assert {k: v.msg_type for k, v in mine.inputs.items()} == \
        {k: v.msg_type for k, v in theirs.inputs.items()}
    assert set(secact_registry.node_type("ff").inputs) == {"motion", "external", "torque"}


def test_technique_schema_merges_own_gain_and_common_params():
    s = technique_schema({"x": {"type": "number"}}, required=["x"], default_fraction=0.1)
    props = s["properties"]
    assert s["required"] == ["x"] and s["additionalProperties"] is False
    assert props["gain_fraction"]["default"] == 0.1 and "kp" in props and "mass_scale" in props
    assert "gain_fraction" not in technique_schema(gains=False)["properties"]


# ---------------------------------------------------------------- mistakes a subclass makes

def _probe_registry(control=None, configured=None):
    """A registry with technique ``probe``: hardware gains everywhere, ``spring_joints`` read
    with match_joints in configure(), and ``control`` (the test's) as its control()."""
    import types

    import numpy as np

    from secact import hookimpl
    from secact.host import Host
    from secact.plugins.technique_common import SimulatedRobotStage, match_joints

    class Probe(SimulatedRobotStage):
        """A probe technique for the tests."""
        SCHEMA = technique_schema({"spring_joints": {"type": "array", "default": [],
                                                     "items": {"type": "string"}}})

        def configure(self):
            self.springs = match_joints(self.names, self.params["spring_joints"],
                                        "spring_joints")
            self.kp, self.kd = self.model.hw_kp.copy(), self.model.hw_kd.copy()
            self.passive = np.zeros(self.n, bool)
            if configured:
                configured(self)

        def control(self, k, q, qd, qdd, inputs):
            return control(self, k, q, qd) if control else (q, qd, np.zeros(self.n))

    mod = types.ModuleType("probe_technique")

    @hookimpl
    def secact_node_types():
        return [technique_node_type("probe", Probe)]
    mod.secact_node_types = secact_node_types
    return Host(extra_plugins=[("probe_technique", mod)]).registry


ROBOT = Path(__file__).resolve().parent.parent / "configs" / "robots" / "simon.yaml"


def test_a_control_that_returns_nothing_or_nan_is_named_by_joint_and_tick(tmp_path):
    """control() returning None gave "cannot unpack non-iterable NoneType"; a NaN feedforward
    at left_shoulder_y was reported as a divergence at torso_yaw (whichever joint blew up
    first). Both now say what control() returned, the NaN by joint and tick."""
    import numpy as np

    from secact.msgtools import motion_sample
    from secact.plugins.technique_common import ControlOutputError
    from secact.testing import harness

    def none(stage, k, q, qd):
        return None

    def nan_at_3(stage, k, q, qd):
        tau = np.zeros(stage.n)
        if k >= 3:
            tau[stage.names.index("left_shoulder_y")] = np.nan
        return q, qd, tau

    h = harness(_probe_registry(none), "probe", {}, robot=ROBOT, simulator="exudyn",
                base_dir=tmp_path)
    with pytest.raises(ControlOutputError, match=r"Probe.control\(\) returned NoneType; it must "
                       r"return \(q_target, qd_target, tau_ff\), each one value per joint \(16\)"):
        h.tick(motion=motion_sample(h.node.names, np.zeros(16)))
    for backend in ("exudyn", "mujoco"):
        h = harness(_probe_registry(nan_at_3), "probe", {}, robot=ROBOT, simulator=backend,
                    base_dir=tmp_path)
        with pytest.raises(ControlOutputError) as caught:
            for _ in range(20):
                h.tick(motion=motion_sample(h.node.names, np.zeros(16)))
        assert str(caught.value) == ("Probe.control() gave a non-finite tau_ff at tick 3: "
                                     "left_shoulder_y = nan; the simulation diverged on it"), \
            (backend, str(caught.value))


def test_a_control_output_of_the_wrong_length_or_of_integers_is_said_as_control_s(tmp_path,
                                                                                 caplog):
    """A target one joint short had failed in the simulator ("q target: expected 16 values"),
    naming neither control() nor the technique; integer arrays (np.zeros_like of an integer
    array) were taken silently, their values truncated already."""
    import numpy as np

    from secact.msgtools import motion_sample
    from secact.plugins.technique_common import ControlOutputError
    from secact.testing import harness

    def short(stage, k, q, qd):
        return q[:-1], qd, np.zeros(stage.n)

    def ints(stage, k, q, qd):
        return np.asarray(q, dtype=int), qd, np.zeros(stage.n, dtype=np.int64)

    h = harness(_probe_registry(short), "probe", {}, robot=ROBOT, simulator="exudyn",
                base_dir=tmp_path)
    with pytest.raises(ControlOutputError, match=r"^Probe.control\(\) at tick 0: .*15.* \(it "
                                                 r"must return \(q_target, qd_target, tau_ff\)"):
        h.tick(motion=motion_sample(h.node.names, np.zeros(16)))
    h = harness(_probe_registry(ints), "probe", {}, robot=ROBOT, simulator="exudyn",
                base_dir=tmp_path)
    with caplog.at_level("WARNING"):
        for _ in range(3):
            h.tick(motion=motion_sample(h.node.names, np.zeros(16)))
    said = [r.getMessage() for r in caplog.records if "integer arrays" in r.getMessage()]
    assert len(said) == 1 and said[0].startswith("Probe.control() returned q_target, tau_ff as "
                                                 "integer arrays at tick 0"), said


def test_a_technique_s_own_param_error_is_the_graph_s_error_at_its_line(tmp_path):
    """A joint pattern of the technique's own param that matches no joint: 'runtime fault ...
    failed to start', exit 1, from `secact check`, which starts nothing. It is the graph's
    error at that param's line now (exit 2), as the common params' errors are."""
    import yaml

    from secact.errors import ConfigError
    from secact.graph import load_graph
    from secact.scheduler import Runner
    reg = _probe_registry()
    data = yaml.safe_load((ROBOT.parent.parent / "tennis_ff.yaml").read_text())
    data["nodes"]["technique"] = {"type": "probe", "params": {"spring_joints": ["left_sholder_*"]},
                                  "inputs": {"motion": "PRIMARY"},
                                  "outputs": {"command": "TECH_COMMAND"}}
    data["defaults"]["robot"] = str(ROBOT)
    data["nodes"]["source"]["params"]["path"] = str(ROBOT.parent.parent / "motions" /
                                                   "tennis_swing.yaml")
    data["nodes"]["log"]["inputs"].pop("command", None)
    path = tmp_path / "g.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    graph = load_graph(path, reg)
    with pytest.raises(ConfigError) as caught:
        Runner(graph, reg, record="").build_nodes()
    err = caught.value
    assert err.path == ("nodes", "technique", "params", "spring_joints") and err.line, err
    assert f"{path}:{err.line}: nodes.technique.params.spring_joints: 'left_sholder_*' " \
           f"matches no joint" in str(err) and "did you mean" in str(err), str(err)
    # a constructor error that names no param stays a runtime fault
    from secact.scheduler import RuntimeFault
    assert Runner(graph, reg, record="")._param_error("technique", RuntimeError("x")) is None


def test_shadowing_the_stage_s_params_or_ports_and_a_class_that_is_no_stage_are_refused():
    """A technique's own 'friction' number vanished behind the common 'friction' switch; an
    extra input named 'motion' replaced the stage's own; a plain class failed deep inside."""
    from secact.msgs import motion_sample_t
    from secact.node import Node
    from secact.records import PortSpec
    from secact.plugins.technique_common import technique_ports
    with pytest.raises(ValueError, match="'friction' of the technique's own properties are "
                                         "common technique params"):
        technique_schema({"friction": {"type": "number"}})
    with pytest.raises(ValueError, match="'kp' of the technique's own"):
        technique_schema({"kp": {"type": "number"}})
    assert "kp" in technique_schema({"kp": {"type": "number"}}, gains=False)["properties"]
    with pytest.raises(ValueError, match="extra input port\\(s\\) 'motion' would replace"):
        technique_ports({"motion": PortSpec(motion_sample_t)})

    class NotAStage(Node):
        """A node."""
    with pytest.raises(TypeError, match="must be a subclass of SimulatedRobotStage"):
        technique_node_type("x", NotAStage)


@pytest.mark.parametrize("configured, words", [
    (lambda st: setattr(st, "kp", st.kp[:-1]),
     "Probe.configure() set self.kp of shape (15,): one value per joint of robot 'simon' (16"),
    (lambda st: st.kd.__setitem__(3, -1.0), "Probe.configure() set self.kd[left_shoulder_y] = "
                                            "-1.0: gains must be finite and >= 0"),
])
def test_what_configure_sets_is_checked_where_it_is_set(tmp_path, configured, words):
    """A gain list one short surfaced as a traceback of the stability check (loops.py), a
    negative gain not at all."""
    from secact.plugins.technique_common import ControlOutputError
    from secact.testing import harness
    with pytest.raises(ControlOutputError) as caught:
        harness(_probe_registry(configured=configured), "probe", {}, robot=ROBOT,
                simulator="exudyn", base_dir=tmp_path)
    assert str(caught.value).startswith(words), str(caught.value)
