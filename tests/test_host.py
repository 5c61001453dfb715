"""The plugin host: entry points, validation of hooks, disabling, listing."""
from __future__ import annotations

import json
import types

import pytest

from secact import hookimpl
from secact.errors import PluginError
from secact.host import Host
from secact.msgs import motion_sample_t
from secact.node import Node
from secact.records import NodeType, PortSpec

from conftest import run_cli


def _module(name: str, **attrs) -> types.ModuleType:
    mod = types.ModuleType(name)
    for k, v in attrs.items():
        setattr(mod, k, v)
    return mod


class _Dummy(Node):
    """A dummy node."""

    def tick(self, k, inputs):
        return None


def _node_types_hook(name="dummy", schema=None, cls=_Dummy):
    @hookimpl
    def secact_node_types():
        return [NodeType(name, cls, "sink", schema or {"type": "object"},
                         inputs={"motion": PortSpec(motion_sample_t)})]
    return secact_node_types


def test_builtin_plugins_register_through_entry_points(registry):
    names = {p.name for p in registry.plugins}
    assert {"basic", "sources"} <= names
    for p in registry.plugins:
        if p.name in ("basic", "sources"):
            assert p.distribution == "secact" and p.version
    assert registry.node_type_plugin["sine"] == "sources"


def test_extra_plugin_contributes_a_node_type():
    host = Host(extra_plugins=[("mine", _module("mine", secact_node_types=_node_types_hook()))])
    assert "dummy" in host.registry.node_types


def test_unknown_hook_names_the_plugin():
    @hookimpl
    def secact_node_typs():
        return []
    with pytest.raises(PluginError, match=r"plugin 'typo'.*did you mean 'secact_node_types'"):
        Host(extra_plugins=[("typo", _module("typo", secact_node_typs=secact_node_typs))])


def test_unmarked_hook_is_an_error():
    def secact_node_types():
        return []
    with pytest.raises(PluginError, match=r"plugin 'plain'.*not marked with @secact.hookimpl"):
        Host(extra_plugins=[("plain", _module("plain", secact_node_types=secact_node_types))])


def test_bad_signature_names_the_plugin():
    @hookimpl
    def secact_node_types(robot):
        return []
    with pytest.raises(PluginError, match=r"plugin 'sig'.*unknown argument"):
        Host(extra_plugins=[("sig", _module("sig", secact_node_types=secact_node_types))])


def test_duplicate_node_type_names_both_plugins_and_the_third_party_as_the_one_to_change():
    """A third party's node type named like a builtin one: both plugins named with their
    distributions, and the way out names the third party (it had blamed the builtin plugin,
    whichever registered second)."""
    with pytest.raises(PluginError) as e:
        Host(extra_plugins=[("dup", _module("dup", secact_node_types=_node_types_hook("sine")))])
    msg = str(e.value)
    assert "node type 'sine' is provided by two plugins: 'sources' (secact " in msg, msg
    assert "(builtin)) and 'dup' (<embedded>)" in msg, msg
    assert msg.endswith("rename it in plugin 'dup', or leave that plugin out with --disable dup")


def test_an_entry_point_named_like_a_builtin_plugin_is_refused_not_let_replace_it(monkeypatch):
    """A distribution whose entry point is named `sil` had silently replaced the builtin SIL
    plugin (the first of the two names seen won): every SIL graph then read "unknown node type
    'sil'". Two distributions naming a plugin alike is now an error naming both."""
    from importlib import metadata
    import secact.host as host_mod
    real = metadata.entry_points

    class _Dist:
        name, version = "probe-ep", "0.0.1"

    class _EP:
        name, value, dist = "sil", "probe_ep", _Dist()

        def load(self):
            return _module("probe_ep")

    def entry_points(group):
        eps = list(real(group=group))
        return [_EP()] + eps
    monkeypatch.setattr(host_mod.metadata, "entry_points", entry_points)
    with pytest.raises(PluginError) as e:
        Host()
    msg = str(e.value)
    assert msg.startswith("plugin name 'sil' is taken twice: by probe-ep 0.0.1 and by secact")
    assert "(builtin)" in msg and msg.endswith("rename it in probe-ep, or leave that "
                                               "distribution out with --disable probe-ep")
    assert "sil" in Host(disable=["probe-ep"]).registry.node_types    # the way out works


def test_invalid_params_schema_is_an_error():
    hook = _node_types_hook(schema={"type": "objekt"})
    with pytest.raises(PluginError, match=r"plugin 'bad'.*invalid params schema"):
        Host(extra_plugins=[("bad", _module("bad", secact_node_types=hook))])


def test_node_class_must_derive_from_node():
    hook = _node_types_hook(cls=object)
    with pytest.raises(PluginError, match=r"must derive from secact.node.Node"):
        Host(extra_plugins=[("cls", _module("cls", secact_node_types=hook))])


def test_disable_by_name_and_by_environment(monkeypatch):
    assert "sine" not in Host(disable=["sources"]).registry.node_types
    monkeypatch.setenv("SECACT_DISABLE_PLUGINS", "basic, sources")
    reg = Host().registry
    assert "sine" not in reg.node_types and "lowpass" not in reg.node_types


def test_disabled_plugin_makes_its_node_types_unknown(tmp_path):
    from pathlib import Path
    graph = Path(__file__).parent.parent / "configs" / "demo_pipeline.yaml"
    res = run_cli("--disable", "sources", "check", str(graph))
    assert res.code == 2 and "unknown node type 'sine'" in res.err
    assert "disabled plugin(s): sources (--disable, SECACT_DISABLE_PLUGINS)" in res.err


def test_disabling_a_plugin_that_does_not_exist_is_warned(caplog):
    """A misspelt --disable would leave the plugin meant loaded, silently."""
    import logging
    with caplog.at_level(logging.WARNING, logger="secact.host"):
        Host(disable=["sorces"])
    assert any("no plugin is named 'sorces'" in r.getMessage() for r in caplog.records)


def test_plugins_listing_json():
    res = run_cli("plugins", "--json")
    assert res.code == 0
    data = json.loads(res.out)
    by_name = {p["name"]: p for p in data["plugins"]}
    assert "secact_node_types" in by_name["sources"]["hooks"]
    assert data["node_types"]["lowpass"]["inputs"] == {"motion": "secact.msgs.motion_sample_t"}
    assert data["node_types"]["sine"]["plugin"] == "sources"


def test_plugins_listing_text():
    res = run_cli("plugins")
    assert res.code == 0 and "node sine [source]" in res.out


def test_plugin_contributes_a_cli_command(capsys):
    from secact.cli import main
    from secact.records import CliCommand

    def add(p):
        p.add_argument("--times", type=int, default=1)

    def run(args, registry):
        print("hello " * args.times + str(len(registry.node_types)))
        return 0

    @hookimpl
    def secact_cli_commands():
        return [CliCommand("hello", "say hello", add, run)]

    mod = _module("hello_plugin", secact_cli_commands=secact_cli_commands)
    host = Host(extra_plugins=[("hello", mod)])
    assert "hello" in host.registry.cli_commands
    import secact.cli as cli_mod
    orig = cli_mod.Host
    cli_mod.Host = lambda disable=(): Host(disable=disable, extra_plugins=[("hello", mod)])
    try:
        assert main(["hello", "--times", "2"]) == 0
    finally:
        cli_mod.Host = orig
    assert capsys.readouterr().out.startswith("hello hello ")


def test_cli_command_may_not_shadow_a_builtin():
    from secact.records import CliCommand

    @hookimpl
    def secact_cli_commands():
        return [CliCommand("run", "x", lambda p: None, lambda a, r: 0)]
    with pytest.raises(PluginError, match="command 'run' is already taken"):
        Host(extra_plugins=[("shadow", _module("shadow", secact_cli_commands=secact_cli_commands))])


def test_a_closed_pipe_on_stdout_ends_the_command_quietly():
    """`secact plugins | head -1`: the reader going away ends the command as SIGPIPE would
    (exit 141), without a traceback on stderr."""
    import os
    import subprocess
    import sys
    r, w = os.pipe()
    os.close(r)   # nobody reads: the first write fails with EPIPE
    try:
        done = subprocess.run([sys.executable, "-m", "secact", "plugins"], stdout=w,
                              stderr=subprocess.PIPE, text=True, timeout=120)
    finally:
        os.close(w)
    assert done.returncode == 141 and "Traceback" not in done.stderr, done.stderr


_BLAS_PROBE = """
import os, sys
import numpy, scipy.linalg, threadpoolctl
from secact.cli import main
code = main(["plugins", "--json"])
pools = [i["num_threads"] for i in threadpoolctl.threadpool_info() if i["user_api"] == "blas"]
print("POOLS", pools, os.environ.get("OPENBLAS_NUM_THREADS"), file=sys.stderr)
"""


@pytest.mark.parametrize("env, expected", [({}, 1), ({"OPENBLAS_NUM_THREADS": "2"}, 2)])
def test_a_command_runs_blas_on_one_thread_unless_the_user_set_a_count(env, expected):
    """BLAS loaded before the command (numpy's and scipy's own OpenBLAS) is limited to one
    thread, and the children inherit the variable; a count the user set is kept."""
    import ast
    import os
    import subprocess
    import sys
    base = {k: v for k, v in os.environ.items()
            if k not in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")}
    done = subprocess.run([sys.executable, "-c", _BLAS_PROBE], env={**base, **env},
                          capture_output=True, text=True, timeout=120)
    line = [ln for ln in done.stderr.splitlines() if ln.startswith("POOLS")]
    assert done.returncode == 0 and line, done.stderr
    pools, var = ast.literal_eval(line[0][6:].rsplit(" ", 1)[0]), line[0].rsplit(" ", 1)[1]
    assert pools and all(n == expected for n in pools), line
    assert var == str(expected)
