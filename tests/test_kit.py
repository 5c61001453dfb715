"""The plugin author's kit: the shipped fixtures and helpers (secact.testing), the faults an
author can trace at load time (file:line, the path into a schema, the oneOf branch), and
`secact plugins` / `secact plugins NAME`."""
from __future__ import annotations

import re
import sys
import textwrap
import types
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest

from secact import hookimpl
from secact.describe import first_sentence
from secact.errors import PluginError
from secact.host import Host
from secact.msgs import motion_sample_t
from secact.msgtools import motion_sample
from secact.node import Node
from secact.records import NodeType, PortSpec, SimulatorBackend
from secact.testing import harness, make_registry, read_log, run_graph

REPO = Path(__file__).resolve().parent.parent
DEMO = REPO / "configs" / "demo_pipeline.yaml"


# ---------------------------------------------------------------- the shipped fixtures

def test_pytest_plugin_is_registered_by_the_entry_point(pytestconfig):
    assert pytestconfig.pluginmanager.has_plugin("secact")
    eps = metadata.entry_points(group="pytest11")
    assert any(ep.value == "secact.testing.plugin" for ep in eps)


def test_harness_feeds_a_node_tick_by_tick(node_harness):
    h = node_harness("lowpass", {"cutoff_hz": 10.0})
    outs = [h.tick(motion=motion_sample(["a"], [1.0])) for _ in range(3)]
    alpha = 1.0 - np.exp(-2 * np.pi * 10.0 * 1e-3)
    assert [o["motion"].tick for o in outs] == [0, 1, 2]
    assert outs[2]["motion"].utime == 2000
    # first sample passes, then the filter state tracks the constant input
    assert outs[0]["motion"].q[0] == pytest.approx(1.0)
    assert h.params["cutoff_hz"] == 10.0


def test_harness_validates_like_a_graph(secact_registry):
    with pytest.raises(ValueError, match=r"params cutoff_hz: .*not of type 'number'"):
        harness(secact_registry, "lowpass", {"cutoff_hz": "fast"})
    h = harness(secact_registry, "lowpass", {})
    assert h.params["cutoff_hz"] == 5.0   # the schema default filled in
    with pytest.raises(KeyError, match="no input port"):
        h.tick(motoin=motion_sample(["a"], [1.0]))


def test_harness_with_robot_and_simulator(node_harness):
    from secact.testing.models import robot_path
    h = node_harness("ff", {"gain_fraction": 0.05}, robot=robot_path("simon"), simulator="exudyn")
    names = h.node.names
    out = h.tick(motion=motion_sample(names, np.zeros(len(names))))
    assert set(out) == {"command", "sim_state"} and out["command"].tick == 0
    assert h.control_loops()[0].kind == "simulation"


def test_run_graph_lockstep_gives_the_log_and_identical_digests(run_graph):
    a = run_graph(DEMO, duration=0.2)
    b = run_graph(DEMO, duration=0.2)
    assert a.digest == b.digest
    assert len(a.channel("PRIMARY")) == 200 and len(a.channel("FILTERED")) == 200
    assert a.channel("FILTERED")[5].tick == 5
    with pytest.raises(KeyError, match="no messages on channel 'NOPE'"):
        a.channel("NOPE")


def test_run_graph_from_a_mapping_and_read_log(secact_registry, tmp_path):
    graph = {"name": "tiny", "duration": 0.05,
             "nodes": {"s": {"type": "sine", "params": {"joints": ["x"]},
                             "outputs": {"motion": "M"}}}}
    run = run_graph(secact_registry, graph, record=tmp_path / "t.lcmlog", base_dir=tmp_path)
    assert len(run.channel("M")) == 50
    assert isinstance(read_log(tmp_path / "t.lcmlog")["M"][0], motion_sample_t)


def _nan_filter_registry():
    """A filter ``nan_after`` that passes its motion through, with NaN in q from tick 2 on."""
    class NanAfter(Node):
        """NaN from tick 2."""

        def tick(self, k, inputs):
            m = inputs["motion"]
            return {"motion": motion_sample(m.names, [float("nan") if k >= 2 else v
                                                      for v in m.q])}

    @hookimpl
    def secact_node_types():
        port = PortSpec(motion_sample_t)
        return [NodeType("nan_after", NanAfter, "filter", {"type": "object"},
                         inputs={"motion": port}, outputs={"motion": port})]
    return make_registry([("nan_after", types.SimpleNamespace(
        secact_node_types=secact_node_types))])


def test_the_harness_and_run_graph_fault_where_a_run_would(tmp_path):
    """A node that put NaN in its output passed its harness tests (the scheduler counts and
    faults it, the harness did not), and run_graph returned a faulted run quietly: a test
    kit that lets through what `secact run` exits 1 on."""
    reg = _nan_filter_registry()
    h = harness(reg, "nan_after")
    for k in range(4):
        h.tick(motion=motion_sample(["a"], [0.5]))
    assert h.faults == ["output 'motion' had NaN or infinite values from tick 2 on (counter "
                        "nonfinite_outputs:motion)"]
    assert h.ctx.counters["nonfinite_outputs:motion"] == 2
    graph = {"name": "nan", "duration": 0.01,
             "nodes": {"s": {"type": "sine", "params": {"joints": ["x"]},
                             "outputs": {"motion": "M"}},
                       "f": {"type": "nan_after", "inputs": {"motion": "M"},
                             "outputs": {"motion": "N"}}}}
    with pytest.raises(AssertionError, match=r"ended with faults \(secact run would exit 1\): "
                       r"f: output 'motion' had NaN"):
        run_graph(reg, graph, record=tmp_path / "a.lcmlog", base_dir=tmp_path)
    run = run_graph(reg, graph, record=tmp_path / "b.lcmlog", base_dir=tmp_path,
                    faults_ok=True)
    assert not run.result.ok and list(run.result.faults) == ["f"]
    # a misspelt param in a harness gets the graph's did-you-mean
    with pytest.raises(ValueError, match="did you mean 'cutoff_hz'"):
        harness(make_registry(), "lowpass", {"cutof_hz": 3.0})


def test_the_harness_refuses_a_node_that_changes_the_message_it_was_given():
    """A technique that wrote into ``inputs["motion"].q`` changed what every other reader of
    the channel in its process saw (an npz sink recorded 1.234 where the log had 0.0, exit 0);
    the harness let it through. It now fails the tick, naming the port."""
    class Mutates(Node):
        """Writes into its input."""

        def tick(self, k, inputs):
            m = inputs["motion"]
            if k >= 1:
                m.q[0] = 1.234
            return {"motion": motion_sample(m.names, list(m.q))}

    @hookimpl
    def secact_node_types():
        port = PortSpec(motion_sample_t)
        return [NodeType("mutates", Mutates, "filter", {"type": "object"},
                         inputs={"motion": port}, outputs={"motion": port})]
    reg = make_registry([("mutates", types.SimpleNamespace(secact_node_types=secact_node_types))])
    h = harness(reg, "mutates")
    h.tick(motion=motion_sample(["a"], [0.5]))          # tick 0 leaves it alone
    with pytest.raises(AssertionError, match=r"node type 'mutates' changed its input 'motion' "
                                             r"at tick 1: a message is shared by every reader"):
        h.tick(motion=motion_sample(["a"], [0.5]))


def test_extra_plugins_join_the_registry():
    class Twice(Node):
        """Twice the input."""

        def tick(self, k, inputs):
            m = inputs["motion"]
            return {"motion": motion_sample(m.names, [2 * v for v in m.q])}

    @hookimpl
    def secact_node_types():
        port = PortSpec(motion_sample_t)
        return [NodeType("twice", Twice, "filter", {"type": "object"}, inputs={"motion": port},
                         outputs={"motion": port})]
    reg = make_registry([("mine", types.SimpleNamespace(secact_node_types=secact_node_types))])
    out = harness(reg, "twice").tick(motion=motion_sample(["a"], [1.5]))
    assert out["motion"].q == [3.0]


def test_backend_declaring_an_unknown_tolerance_is_refused():
    @hookimpl
    def secact_simulator_backends():
        return [SimulatorBackend("x", create=lambda m, o=None, **kw: None,
                                 tolerances={"energy_rell": 1e-3})]
    with pytest.raises(PluginError, match=r"unknown conformance tolerances 'energy_rell'; did "
                                          r"you mean 'energy_rel'"):
        Host(extra_plugins=[("xb", types.SimpleNamespace(
            secact_simulator_backends=secact_simulator_backends))], load_entry_points=False)


# ---------------------------------------------------------------- faults at load time

def _entry_point_to(monkeypatch, tmp_path, module: str, source: str):
    """Make the host see one more entry point, to a module written in ``tmp_path``."""
    (tmp_path / f"{module}.py").write_text(textwrap.dedent(source))
    monkeypatch.syspath_prepend(str(tmp_path))
    extra = metadata.EntryPoint(module, module, "secact")
    real = metadata.entry_points
    monkeypatch.setattr("secact.host.metadata.entry_points",
                        lambda group: list(real(group=group)) + [extra])
    monkeypatch.delitem(sys.modules, module, raising=False)
    return tmp_path / f"{module}.py"


def test_import_error_gives_file_and_line(monkeypatch, tmp_path, cli):
    path = _entry_point_to(monkeypatch, tmp_path, "kit_broken_import", """\
        import numpy

        from secact.node import Nod   # a typo
        """)
    res = cli("plugins")
    assert res.code == 2
    assert f"plugin 'kit_broken_import' (distribution <unknown>): cannot import 'kit_broken_import' " \
           f"at {path}:3: ImportError: cannot import name 'Nod'" in res.err
    assert "--disable kit_broken_import" in res.err and "Traceback" not in res.err


def test_syntax_error_gives_file_and_line(monkeypatch, tmp_path, cli):
    path = _entry_point_to(monkeypatch, tmp_path, "kit_broken_syntax", """\
        x = 1
        def f(:
            pass
        """)
    res = cli("plugins")
    assert res.code == 2 and f"at {path}:2: SyntaxError:" in res.err
    assert len(res.err.strip().splitlines()) == 1


def test_raise_at_import_names_the_plugins_line(monkeypatch, tmp_path, cli):
    path = _entry_point_to(monkeypatch, tmp_path, "kit_raises", """\
        import os

        CONFIG = os.environ["KIT_NO_SUCH_VARIABLE"]
        """)
    res = cli("plugins")
    assert res.code == 2 and f"at {path}:3: KeyError: 'KIT_NO_SUCH_VARIABLE'" in res.err


def test_bad_hook_signature_gives_the_definition_line():
    @hookimpl
    def secact_node_types(robot):
        return []
    line = secact_node_types.__code__.co_firstlineno
    with pytest.raises(PluginError, match=rf"plugin 'sig': hook 'secact_node_types' "
                                          rf"\(.*test_kit.py:{line}\) takes unknown argument"):
        Host(extra_plugins=[("sig", types.SimpleNamespace(secact_node_types=secact_node_types))],
             load_entry_points=False)


def test_hook_that_raises_names_the_plugin_and_line():
    @hookimpl
    def secact_node_types():
        return [NodeType("n", Node, "filterr", {})]   # not a kind
    line = secact_node_types.__code__.co_firstlineno + 2
    with pytest.raises(PluginError, match=rf"plugin 'hk': secact_node_types\(\) raised at "
                                          rf".*test_kit.py:{line}: ValueError: node type 'n': "
                                          rf"kind 'filterr' is not one of"):
        Host(extra_plugins=[("hk", types.SimpleNamespace(secact_node_types=secact_node_types))],
             load_entry_points=False)


def test_a_hook_whose_helper_raises_names_the_plugin_s_call_not_the_helper(tmp_path):
    """technique_node_type() given a plain class raised inside the technique API, and the error
    pointed at secact's api.py:58; the plugin's own line that called it is what to fix."""
    import importlib.util
    src = tmp_path / "my_tech_plugin.py"
    src.write_text("from secact import hookimpl\n"
                   "from secact.node import Node\n"
                   "from secact.plugins.technique_common import technique_node_type\n\n"
                   "class Plain(Node):\n    pass\n\n"
                   "@hookimpl\n"
                   "def secact_node_types():\n"
                   "    return [technique_node_type('plain', Plain)]\n")
    spec = importlib.util.spec_from_file_location("my_tech_plugin", src)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    with pytest.raises(PluginError, match=rf"raised at {re.escape(str(src))}:10: TypeError: "
                                          rf"technique_node_type\('plain', 'Plain'\): the class "
                                          rf"must be a subclass of SimulatedRobotStage"):
        Host(extra_plugins=[("mine", mod)], load_entry_points=False)


@pytest.mark.parametrize("schema, where", [
    ({"type": "object", "properties": {"gain": {"type": "number", "minimum": "a"}}},
     "at properties.gain.minimum: 'a' is not of type 'number'"),
    ({"type": "object", "properties": {"mode": {"enum": "fast"}}},
     "at properties.mode.enum: 'fast' is not of type 'array'"),
    ({"type": "objekt"}, "at type: 'objekt' is not valid under any of the given schemas"),
    # a default its own property refuses: the node had got -1 unasked
    ({"type": "object", "properties": {"gain": {"type": "number", "minimum": 0,
                                                "default": -1}}},
     "at properties.gain.default: the default -1 fails its own schema: -1 is less than the "
     "minimum of 0"),
    ({"type": "object", "properties": {"inner": {"type": "object", "properties": {
        "mode": {"enum": ["a", "b"], "default": "c"}}}}},
     "at properties.inner.properties.mode.default: the default 'c' fails its own schema: 'c' "
     "is not one of ['a', 'b']"),
])
def test_invalid_params_schema_gives_the_path_into_it(schema, where):
    @hookimpl
    def secact_node_types():
        return [NodeType("n", Node, "filter", schema)]
    with pytest.raises(PluginError) as exc:
        Host(extra_plugins=[("bad", types.SimpleNamespace(secact_node_types=secact_node_types))],
             load_entry_points=False)
    assert str(exc.value) == f"plugin 'bad': node type 'n' has an invalid params schema {where}"


@pytest.mark.parametrize("value, message", [
    ("-3", "nodes.technique.params.mass_scale: -3 is less than or equal to the minimum of 0"),
    ("{torso: -3}", "nodes.technique.params.mass_scale.torso: -3 is less than or equal to the "
                    "minimum of 0"),
    ("fast", "nodes.technique.params.mass_scale: 'fast' is not of type 'number' or 'object'"),
])
def test_one_of_reports_the_branch_for_the_values_type(cli, value, message):
    res = cli("check", str(REPO / "configs" / "tennis_ff.yaml"), "--set",
              f"nodes.technique.params.mass_scale={value}")
    assert res.code == 2 and message in res.err, res.err


def test_any_of_reports_the_branch_for_the_values_type():
    from secact.graph import _schema_errors
    from secact.yamlsrc import LineMap
    schema = {"type": "object", "properties": {"x": {"anyOf": [
        {"type": "integer", "minimum": 1}, {"type": "string", "pattern": "^auto$"}]}}}
    (err,) = _schema_errors({"x": 0}, schema, (), LineMap({}), "")
    assert "0 is less than the minimum of 1" in err.message
    (err,) = _schema_errors({"x": "otto"}, schema, (), LineMap({}), "")
    assert "does not match '^auto$'" in err.message


# ---------------------------------------------------------------- secact plugins

@pytest.mark.parametrize("doc, first", [
    ("SIL (paper Sec. IV-1). The ``passive`` joints are ...", "SIL (paper Sec. IV-1)."),
    ("Low-pass, e.g. for noise. More here.", "Low-pass, e.g. for noise."),
    ("One line\n    broken over two. Then more.", "One line broken over two."),
    ("No full stop at all\n\nSecond paragraph.", "No full stop at all"),
    ("Version 1.5 of it. Next.", "Version 1.5 of it."),
])
def test_first_sentence(doc, first):
    assert first_sentence(doc) == first


def test_plugins_list_shows_whole_first_sentences(cli):
    res = cli("plugins")
    assert res.code == 0
    line = next(ln for ln in res.out.splitlines() if ln.strip().startswith("node ff "))
    assert line.endswith("the simulated trajectory goes to the driver.")
    assert "secact plugins NAME" in res.out


def test_plugins_name_shows_one_plugin_whole(cli):
    res = cli("plugins", "sil")
    assert res.code == 0
    out = res.out
    assert "node type sil [technique]" in out and "Passive joints get no feedforward" in out
    assert "external: secact.msgs.external_force_t (optional)" in out
    assert "passive: array of string; required" in out
    assert "gravity_scale: number (>= 0); default 1.0" in out
    assert "simulated gravity x factor" in out
    assert "node type eigen" not in out
    # a node type's name finds its plugin; a backend shows what it declares for the suite
    assert "plugin sil " in cli("plugins", "sil").out
    backend = cli("plugins", "exudyn").out
    assert "conformance tolerance energy_rel: 0.001" in backend


def test_plugins_unknown_name_is_one_line_exit_2(cli):
    res = cli("plugins", "sill")
    assert res.code == 2 and "did you mean 'sil'" in res.err and len(res.err.splitlines()) == 1


# ---------------------------------------------------------------- documented input semantics

def test_restarted_writer_is_seen_by_latest_at_its_first_message():
    """docs/plugins.md, "What an input holds": a channel's newest message is the last to arrive
    unless it is a little older than the newest (a reordered datagram), so a writer restarted at
    tick 0 is read at once (keep the page true if this changes)."""
    from secact.scheduler import _Mailbox
    box = _Mailbox(keep=1)

    def msg(tick):
        m = motion_sample(["a"], [float(tick)])
        m.tick = tick
        return m
    for k in range(100):
        box.put(msg(k))
    box.put(msg(0))                                   # the restarted writer's first message
    assert box.latest.tick == 0 and box.latest.q == [0.0]
    box.put(msg(1))
    assert box.latest.tick == 1
    box.put(msg(200))
    box.put(msg(150))                                 # a reordered datagram: not the newest
    assert box.latest.tick == 200
