"""The lighter per-tick path keeps results exact: the backends' cached engine writes, F&F's
precomputed feedforward, the stage's joint mapping and the npz sink's preallocated rows."""
from __future__ import annotations

import numpy as np
import pytest

from secact.graph import load_graph
from secact.host import Host
from secact.model import load_robot
from secact.msgtools import joint_state, motion_sample
from secact.node import NodeContext
from secact.plugins.basic.npz_sink import NpzSink
from secact.scheduler import Runner
from secact.simulator import SimOverrides

from conftest import CONFIGS, run_cli

SIMON = load_robot(CONFIGS / "robots" / "simon.yaml")


def _backends():
    out = []
    for name, be in sorted(Host().registry.simulator_backends.items()):
        if name not in ("exudyn", "mujoco"):
            continue
        marks = () if be.available() else pytest.mark.skip(reason=be.why_unavailable)
        out.append(pytest.param(be, id=name, marks=marks))
    return out


#: Per backend: make a simulator forget what its engine holds, so that its next step writes
#: every joint-law parameter again (the behaviour before the writes were cached).
FORGET = {
    "exudyn": lambda s: setattr(s, "_pushed_P", None) or setattr(s, "_pushed_D", None)
    or setattr(s, "_jac_key", None),
    "mujoco": lambda s: setattr(s, "_written", None),
}


@pytest.mark.parametrize("backend", _backends())
def test_cached_engine_writes_follow_every_change(backend):
    """A simulator that writes the joint law into the engine only when it changed must step
    exactly like one whose every parameter is rewritten before each step: gains changed
    mid-run, joints driven into saturation and out of it, a joint made passive and active
    again, friction and rotor inertia on."""
    ov = SimOverrides(saturate=True, friction=True, rotor_inertia=True)
    a, b = backend.create(SIMON, ov), backend.create(SIMON, ov)
    n = SIMON.dof
    far = np.full(n, 1.5)  # far enough for the hardware PD to exceed the effort limits
    passive = np.zeros(n, dtype=bool)
    passive[3] = True
    saw_sat = False
    for k in range(240):
        for sim in (a, b):
            if k == 60:
                sim.set_gains(0.5 * SIMON.hw_kp, 0.7 * SIMON.hw_kd)
            if k == 90:
                sim.set_passive(passive)
            if k == 130:
                sim.set_passive(np.zeros(n, dtype=bool))
            if k == 170:
                sim.set_gains(SIMON.hw_kp, SIMON.hw_kd)
            sim.set_targets(far if (k // 20) % 2 else np.zeros(n), np.zeros(n))
            sim.set_feedforward(np.full(n, 0.1 * (k % 7)))
        FORGET[backend.name](b)  # b: everything rewritten into the engine
        a.step(1e-3)
        b.step(1e-3)
        saw_sat |= bool(np.any(a.saturated))
        assert np.array_equal(a.q, b.q) and np.array_equal(a.qd, b.qd), f"tick {k}"
        assert np.array_equal(a.tau_applied, b.tau_applied), f"tick {k}"
        assert np.array_equal(a.qdd, b.qdd), f"tick {k}"
    assert saw_sat  # the saturation path was exercised


def _ff_nodes(backend: str, tmp_path, *sets):
    host = Host()
    g = load_graph(str(CONFIGS / "tennis_ff.yaml"), host.registry,
                   [f"defaults.simulator={backend}", *sets])
    g.nodes["log"].params["path"] = str(tmp_path / "log.npz")
    nodes = Runner(g, host.registry, record="").build_nodes()
    nodes["source"].start()
    return nodes["source"], nodes["technique"]


@pytest.mark.parametrize("feedforward", ["nominal_id", "reduced", "gravity"])
def test_ff_precomputed_feedforward_is_the_online_one(tmp_path, feedforward):
    """Along the prepared trajectory F&F takes its torques from the table; they are bit for bit
    the ones computed online (an index off by one tick, or the table of another source, would
    differ). A motion that is not the trajectory's sample (here: a re-timed one) is computed
    online and counted."""
    sets = [f"nodes.technique.params.feedforward={feedforward}",
            f"nodes.technique.params.cache_dir={tmp_path / 'ff'}"]
    if feedforward == "reduced":
        sets.append("nodes.technique.params.primary_joints=[right_*]")
    src, tech = _ff_nodes("exudyn", tmp_path, *sets)
    tech.start()
    assert tech._table is not None
    nominal = tech.ctx.make_simulator(tech.nominal_overrides())
    ticks = list(range(0, 300, 7)) + [len(src.traj.t) - 1, len(src.traj.t) + 50]  # also past its end
    for k in ticks:
        q, qd, qdd = tech.motion_arrays(type(m := src.tick(k, {})["motion"]).decode(m.encode()))
        got = tech.feedforward(q, qd, qdd, {}, k)
        if feedforward == "gravity":
            want = nominal.gravity_torques(q)
        else:
            want = nominal.inverse_dynamics(q, qd, qdd)
            if feedforward == "reduced":
                want = np.where(tech.primary, want, nominal.gravity_torques(q))
        assert np.array_equal(got, want), f"tick {k}"
    assert tech.ctx.counters["ff_online"] == 0
    # the same tick with other numbers (e.g. a slower or filtered motion): computed online
    q, qd, qdd = src.traj.sample(100)
    q2 = q + 1e-3
    got = tech.feedforward(q2, qd, qdd, {}, 100)
    want = tech.model_feedforward(q2, qd, qdd)
    assert np.array_equal(got, want) and not np.array_equal(got, tech._table[1][100])
    assert tech.ctx.counters["ff_online"] == 1


def test_ff_table_cache(tmp_path):
    """The table is cached by what it depends on: a second run reads exactly the first run's
    torques, another feedforward source gets its own entry, a damaged file is computed again."""
    cache = tmp_path / "ff"
    tables = []
    for _ in range(2):
        _, tech = _ff_nodes("mujoco", tmp_path, f"nodes.technique.params.cache_dir={cache}")
        tech.start()
        tables.append((tech.table_source, tech._table[1]))
    assert tables[0][0].startswith("computed") and tables[1][0].startswith("cached")
    assert np.array_equal(tables[0][1], tables[1][1])
    (entry,) = cache.glob("*.npy")
    _, tech = _ff_nodes("mujoco", tmp_path, f"nodes.technique.params.cache_dir={cache}",
                        "nodes.technique.params.feedforward=gravity")
    tech.start()
    assert tech.table_source.startswith("computed") and len(list(cache.glob("*.npy"))) == 2
    entry.write_bytes(b"not an array")
    _, tech = _ff_nodes("mujoco", tmp_path, f"nodes.technique.params.cache_dir={cache}")
    tech.start()
    assert tech.table_source.startswith("computed")
    assert np.array_equal(tech._table[1], tables[0][1])
    assert not list(cache.glob("*.tmp"))


def test_motion_arrays_maps_joints_by_name_once(tmp_path):
    """The stage maps a motion's joints to the model by name (any order, unknown joints
    counted every tick, missing joints 0), also when the list changes between ticks."""
    _, tech = _ff_nodes("exudyn", tmp_path)
    names = list(SIMON.joint_names)
    rev = names[::-1] + ["not_a_joint"]
    vals = np.arange(len(rev), dtype=float)
    for _ in range(2):
        q, qd, qdd = tech.motion_arrays(motion_sample(rev, vals, 2 * vals, 3 * vals))
        for j, nm in enumerate(rev[:-1]):
            i = names.index(nm)
            assert (q[i], qd[i], qdd[i]) == (vals[j], 2 * vals[j], 3 * vals[j])
    assert tech.ctx.counters["unknown_joint"] == 2
    q, qd, qdd = tech.motion_arrays(motion_sample(names[:2], [1.0, 2.0]))
    assert q[:2].tolist() == [1.0, 2.0] and not q[2:].any() and not qd.any()
    q, qd, qdd = tech.motion_arrays(motion_sample(names, np.ones(len(names))))
    assert q.tolist() == [1.0] * len(names)


def test_npz_sink_grows_and_counts_mismatched_messages(tmp_path):
    """Rows beyond the first allocation are kept exactly, in order; a message with other joints
    or a field of another length is counted and left out, and stop still writes the file."""
    path = tmp_path / "out.npz"
    ctx = NodeContext("log", "g", 1000.0, tmp_path)
    sink = NpzSink(ctx, {"path": str(path)})
    sink.start()
    names = ["a", "b", "c"]
    T = 2600  # > 2 doublings of the first allocation
    for k in range(T):
        m = joint_state(names, [k, k + 0.5, -k], [1.0, 2.0, 3.0], [0.25 * k] * 3)
        m.tick = k
        inputs = {"state": m}
        if k == 10:
            m.q = m.q[:1]  # one value for three joints: numpy would broadcast it
        if k == 11:
            m.names = ["a", "b", "x"]
        sink.tick(k, inputs)
    sink.stop()
    z = np.load(path)
    keep = [k for k in range(T) if k not in (10, 11)]
    assert z["state_tick"].tolist() == keep
    assert np.array_equal(z["state_q"], np.array([[k, k + 0.5, -k] for k in keep], dtype=float))
    assert np.array_equal(z["state_tau"][:, 2], 0.25 * np.array(keep, dtype=float))
    assert z["state_names"].tolist() == names
    assert ctx.counters["state_mismatched"] == 2
    assert any("state 2" in line for line in sink.summary())


def test_npz_sink_in_a_graph_matches_the_source(tmp_path):
    """A sine source recorded by the sink in a real lockstep run: every tick, the exact values."""
    g = tmp_path / "g.yaml"
    g.write_text(f"""
name: sink
duration: 1.5
clock: {{mode: lockstep, rate_hz: 1000}}
nodes:
  src:
    type: sine
    params: {{joints: [a, b], amplitude: 0.5, frequency_hz: 2.0, phase_step: 0.3}}
    outputs: {{motion: M}}
  log:
    type: npz_sink
    params: {{path: {tmp_path / 'rec.npz'}}}
    inputs: {{motion: M}}
""")
    r = run_cli("run", str(g), "--no-progress", "--no-record", "--bus", "memq://")
    assert r.code == 0, r.err
    z = np.load(tmp_path / "rec.npz")
    t = np.arange(1500) / 1000.0
    w = 2 * np.pi * 2.0
    want = 0.5 * np.sin(w * t[:, None] + np.array([0.0, 0.3]))
    assert z["motion_tick"].tolist() == list(range(1500))
    assert np.allclose(z["motion_q"], want, rtol=0, atol=1e-12)
    assert np.allclose(z["motion_qdd"], -w * w * want, rtol=0, atol=1e-9)


@pytest.mark.parametrize("backend", _backends())
def test_fast_step_is_the_general_step(backend):
    """The backends' step for the common case (no mimic joints, one engine step) is the
    general one, bit for bit: gains changed, a joint made passive, saturation, friction,
    rotor inertia, an external force and a generalized force."""
    ov = SimOverrides(saturate=True, friction=True, rotor_inertia=True)
    a, b = backend.create(SIMON, ov), backend.create(SIMON, ov)
    n = SIMON.dof
    if backend.name == "mujoco":
        assert a._fast
        b._fast = False  # b takes the general path (substeps' and mimic joints')
    else:  # exudyn has one path; its cached solver records against fresh reads
        b._cache_solver = lambda: None
    passive = np.zeros(n, dtype=bool)
    passive[5] = True
    link = SIMON.link_names[-1]
    for k in range(200):
        for sim in (a, b):
            if k == 40:
                sim.set_gains(0.5 * SIMON.hw_kp, 0.7 * SIMON.hw_kd)
            if k == 70:
                sim.set_passive(passive)
            if k == 100:
                sim.set_external_force(link, [3.0, -2.0, 1.0], [0.01, 0.0, 0.0])
            if k == 150:
                sim.clear_external_forces()
            sim.set_targets(np.full(n, 1.5 if (k // 25) % 2 else -0.2), np.full(n, 0.05))
            sim.set_feedforward(np.full(n, 0.1 * (k % 5)))
            sim.set_generalized_force(np.full(n, 0.02 * (k % 3)))
            sim.step(1e-3)
        for what in ("q", "qd", "qdd", "tau_applied", "tau_motor", "saturated"):
            assert np.array_equal(getattr(a, what), getattr(b, what)), (what, k)
        assert a.time == b.time


def test_mujoco_harmless_warning_is_not_a_divergence():
    """The step compares all of MuJoCo's warning counts at once; a warning other than the
    bad-state ones moving is no divergence (and does not send every later step to the exact
    test), a bad-state warning moving is."""
    be = Host().registry.simulator_backends["mujoco"]
    if not be.available():
        pytest.skip(be.why_unavailable)
    import mujoco
    sim = be.create(SIMON, SimOverrides())
    sim.step(1e-3)
    other = int(mujoco.mjtWarning.mjWARN_CONTACTFULL)
    sim._d.warning[other].number += 1
    sim.step(1e-3)
    assert sim._wbytes == sim._d.warning.number.tobytes()
    bad = int(mujoco.mjtWarning.mjWARN_BADQACC)
    sim._d.warning[bad].number += 1
    from secact.simulator import SimulationDiverged
    with pytest.raises(SimulationDiverged, match="MuJoCo flagged"):
        sim.step(1e-3)


def _tech_outputs(tech, motion, ticks, externals=None):
    tech.start()
    out = []
    for k in ticks:
        ext = (externals or {}).get(k)
        o = tech.tick(k, {"motion": motion[k], "external": ext})
        out.append({p: m.encode() for p, m in o.items()})
    return out


@pytest.mark.parametrize("backend", _backends())
def test_stage_recognised_motion_is_the_converted_one(backend, tmp_path):
    """A motion sample that is the prepared trajectory's sample of its tick is taken from the
    table (``motion_row``); the technique's messages are byte for byte those of the general
    path (the message converted, F&F's table found by comparing bytes). A sample off the
    trajectory is not recognised."""
    src, tech = _ff_nodes(backend.name, tmp_path, f"nodes.technique.params.cache_dir={tmp_path / 'ff'}")
    ticks = range(len(src.traj.t) + 30)  # also past the end (the held pose)
    motion = [type(m := src.tick(k, {})["motion"]).decode(m.encode()) for k in ticks]
    from secact.msgtools import external_force
    ext = {300: external_force(list(SIMON.joint_names), np.linspace(-1, 1, SIMON.dof))}
    fast = _tech_outputs(tech, motion, ticks, ext)
    tech.start()
    tech.tick(0, {"motion": motion[0], "external": None})
    assert tech.motion_row == 0
    plain = type(tech).start

    def start_without_rows(self):
        plain(self)
        self._motion_rows = None
    type(tech).start = start_without_rows
    try:
        slow = _tech_outputs(tech, motion, ticks, ext)
        assert tech.motion_row is None
    finally:
        type(tech).start = plain
    assert fast == slow
    assert tech.ctx.counters["ff_online"] == 0
    tech.start()
    m = motion[10]
    m.q = [v + 1e-9 for v in m.q]
    tech.tick(10, {"motion": m, "external": None})
    assert tech.motion_row is None and tech.ctx.counters["ff_online"] == 1


def test_stage_sets_the_generalized_force_as_before(tmp_path):
    """The external input's torque stays applied until the next one (it is set once, not every
    tick); with joint-limit springs the generalized force is set every tick again."""
    _, tech = _ff_nodes("mujoco", tmp_path, f"nodes.technique.params.cache_dir={tmp_path / 'ff'}")
    from secact.msgtools import external_force, motion_sample
    names = list(SIMON.joint_names)
    zero = np.zeros(SIMON.dof)
    tech.start()
    tau = np.linspace(-1.0, 2.0, SIMON.dof)
    for k in range(5):
        ext = external_force(names, tau) if k == 1 else None
        tech.tick(k, {"motion": motion_sample(names, zero), "external": ext})
        assert np.array_equal(tech.sim._gext, tau if k >= 1 else zero)
    assert tech._gext_static
    tech.params["limit_stiffness"] = 50.0
    tech.start()
    assert not tech._gext_static
    calls = []
    orig = tech.sim.set_generalized_force
    tech.sim.set_generalized_force = lambda x: calls.append(1) or orig(x)
    for k in range(3):
        tech.tick(k, {"motion": motion_sample(names, zero), "external": None})
    assert len(calls) == 3


def test_stage_leaves_out_sim_state_nobody_reads(tmp_path):
    """A runner that says the ``sim_state`` output is not wanted (NodeContext.output_wanted)
    gets the command alone; when the runner does not know, the output is always built."""
    _, tech = _ff_nodes("mujoco", tmp_path, f"nodes.technique.params.cache_dir={tmp_path / 'ff'}")
    from secact.msgtools import motion_sample
    names = list(SIMON.joint_names)
    tech.ctx.wanted_outputs = None   # not known: every output is built
    tech.start()
    out = tech.tick(0, {"motion": motion_sample(names, np.zeros(SIMON.dof)), "external": None})
    assert set(out) == {"command", "sim_state"}
    tech.ctx.wanted_outputs = {"command"}
    tech.start()
    out = tech.tick(0, {"motion": motion_sample(names, np.zeros(SIMON.dof)), "external": None})
    assert set(out) == {"command"}


def test_stage_restores_a_generalized_force_set_elsewhere(tmp_path):
    """A technique that sets the simulator's generalized force itself for one tick gets the
    stage's (the external input's) back at the next tick, as when it was set every tick."""
    _, tech = _ff_nodes("mujoco", tmp_path, f"nodes.technique.params.cache_dir={tmp_path / 'ff'}")
    from secact.msgtools import motion_sample
    names = list(SIMON.joint_names)
    zero = np.zeros(SIMON.dof)
    tech.start()
    tech.tick(0, {"motion": motion_sample(names, zero), "external": None})
    tech.sim.set_generalized_force(np.ones(SIMON.dof))
    tech.tick(1, {"motion": motion_sample(names, zero), "external": None})
    assert np.array_equal(tech.sim._gext, zero)


def test_sil_stops_sit_limit_inset_inside_the_limits(tmp_path):
    """A passive joint's simulated stop acts ``limit_inset`` inside its limit (per joint by
    pattern): at the limit itself the spring already pushes back by stiffness x inset, and a
    joint the inset does not name has its stop at the limit."""
    host = Host()
    g = load_graph(str(CONFIGS / "tennis_sil.yaml"), host.registry, [
        "nodes.technique.params.limit_stiffness=100.0",
        "nodes.technique.params.limit_inset={left_wrist_x: 0.05}"])
    g.nodes["log"].params["path"] = str(tmp_path / "log.npz")
    tech = Runner(g, host.registry, record="").build_nodes()["technique"]
    tech.start()
    names = list(SIMON.joint_names)
    q = np.zeros(SIMON.dof)
    for j in ("left_wrist_x", "left_elbow_x"):
        q[names.index(j)] = SIMON.lower[names.index(j)]
    tech.sim.set_state(q, np.zeros(SIMON.dof))
    tau = tech.limit_torque()
    assert tau[names.index("left_wrist_x")] == pytest.approx(100.0 * 0.05)
    assert tau[names.index("left_elbow_x")] == 0.0
