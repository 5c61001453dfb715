"""secact design: the DOF roles from a motion, the damping rule, the gain search confirmed in
simulation, the shipped graphs as its output (current, passing their own check), and
secact tune keeping the primary joints."""
from __future__ import annotations

import dataclasses
import json
import math
import re
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import yaml

from conftest import CONFIGS, REPO, run_cli

SIMON = CONFIGS / "robots" / "simon.yaml"
TENNIS = CONFIGS / "motions" / "tennis_swing.yaml"
RIGHT_MOVED = {"right_shoulder_x", "right_shoulder_y", "right_shoulder_z", "right_elbow_x",
               "right_wrist_x"}
LEFT = {"left_shoulder_x", "left_shoulder_y", "left_shoulder_z", "left_elbow_x",
        "left_forearm_z", "left_wrist_x", "left_wrist_y"}
GRAPHS = sorted(p for p in CONFIGS.glob("*.yaml"))
BOX = CONFIGS / "motions" / "box_carry.yaml"
BOX_SCENARIO = CONFIGS / "scenarios" / "box_push.yaml"


@pytest.fixture(scope="module")
def simon_analysis(registry):
    from secact.model import load_robot
    from secact.plugins.design.analysis import analyse_motion
    model = load_robot(SIMON)
    return model, analyse_motion(model, TENNIS, registry.simulator_backend("exudyn").create)


def test_primary_is_what_the_motion_moves_and_sil_passive_is_the_free_chain(simon_analysis):
    model, an = simon_analysis
    assert set(an.select(an.primary)) == RIGHT_MOVED
    assert set(an.select(an.free)) == LEFT                       # paper: the whole left arm
    assert set(an.select(an.passive_set)) == LEFT
    assert set(an.select(an.supporting)) == {"torso_yaw", "torso_pitch", "right_forearm_z"}
    assert an.select(an.carried) == ["right_wrist_y"]            # the swinging arm's hand
    # the X axes are inertially coupled to the swing (through the torso)
    assert {"left_shoulder_x", "left_elbow_x", "left_wrist_x"} <= set(an.select(an.reached))
    # the eigen-analysis finds the left arm near-unactuated and the torso carrying torque
    assert LEFT <= set(an.select(an.near_unactuated))
    assert an.actuation[model.joint_names.index("torso_pitch")] > 0.1
    assert 1 <= an.gap_keep < model.dof


def test_a_fixed_torso_leaves_the_other_arm_unreached(registry):
    """Dual-arm robot on a fixed torso: nothing couples the left arm to the waving right arm, so
    the design judges (and SIL frees) the right arm's carried wrist instead."""
    from secact.model import load_robot
    from secact.plugins.design.analysis import analyse_motion
    robots = REPO / "tests" / "robots"
    model = load_robot(robots / "dual_arm.yaml")
    an = analyse_motion(model, robots / "dual_arm_wave.yaml", registry.simulator_backend("exudyn").create)
    left = {n for n in model.joint_names if n.startswith("left_")}
    assert left <= set(an.select(an.free)) and not left & set(an.select(an.reached))
    ps = an.select(an.passive_set)
    assert ps and all(n.startswith("right_wrist") for n in ps)


def test_primary_override_and_a_bad_pattern(registry, simon_analysis):
    from secact.errors import ConfigError
    from secact.plugins.design.analysis import analyse_motion
    model, _ = simon_analysis
    make = registry.simulator_backend("exudyn").create
    an = analyse_motion(model, TENNIS, make, ["right_shoulder_*"])
    assert set(an.select(an.primary)) == {"right_shoulder_x", "right_shoulder_y", "right_shoulder_z"}
    assert an.primary_rule == "--primary"
    with pytest.raises(ConfigError, match="rght_"):
        analyse_motion(model, TENNIS, make, ["rght_*"])


def test_mode_damping_gives_the_damping_ratio_with_gravity_in_the_mode():
    from secact.stability import mode_damping
    m, kg = 0.2, 3.0                        # a hanging link: gravity stiffness > 0
    lin = SimpleNamespace(M=np.full((4, 1, 1), m), Kg=np.full((4, 1, 1), kg))
    for kp in (0.0, 1.0, 50.0):
        kd = mode_damping(lin, [kp], 0.3)[0]
        assert kd == pytest.approx(2 * 0.3 * math.sqrt((kp + kg) * m))
    # no stiffness at all: the floor mode (0.5 Hz) is damped instead of none
    flat = SimpleNamespace(M=np.full((2, 1, 1), m), Kg=np.zeros((2, 1, 1)))
    assert mode_damping(flat, [0.0], 0.3)[0] == pytest.approx(2 * 0.3 * m * 2 * math.pi * 0.5)


def test_tune_keeps_the_primary_joints_and_writes_the_techniques_names():
    res = run_cli("tune", str(CONFIGS / "tennis_ff.yaml"))
    assert res.code == 0, res.err
    snippet = yaml.safe_load(res.out)
    assert set(snippet) == {"kp", "kd"}
    assert not RIGHT_MOVED & set(snippet["kp"])          # primary gains are kept
    assert {"torso_pitch", "left_shoulder_x"} <= set(snippet["kp"])
    kept = re.search(r"kept as declared \(primary or at hardware gains\): (.*)", res.out)
    kept = set(kept.group(1).split(", ")) if kept else set()
    # the primary joints, and the secondary ones the design keeps at the hardware gains (the
    # left shoulder Y and wrist Y the motion does not reach)
    assert {"right_shoulder_x", "left_shoulder_y", "left_wrist_y"} <= kept, res.out
    # pasted back, the graph still passes
    sets = [a for k in ("kp", "kd") for a in ("--set", f"nodes.technique.params.{k}="
                                              f"{json.dumps({**_graph_gains('tennis_ff', k), **snippet[k]})}")]
    assert run_cli("check", str(CONFIGS / "tennis_ff.yaml"), *sets).code == 0


def test_tune_has_nothing_to_search_in_sil():
    res = run_cli("tune", str(CONFIGS / "tennis_sil.yaml"))
    assert res.code == 0, res.err
    assert "no low-gain joint to search" in res.out
    assert yaml.safe_load(res.out) == {"kp": {}, "kd": {}}


def test_gain_params_declaration_names_the_output():
    from secact.plugins.sil.technique import SilTechnique
    from secact.plugins.technique_common import SimulatedRobotStage
    from secact.stability import GainParams
    assert SimulatedRobotStage.GAIN_PARAMS == GainParams("kp", "kd")
    assert SilTechnique.GAIN_PARAMS.passive == "passive"
    out = GainParams(kp="stiffness", kd="damping").params(["a", "b"], [1.234567, 2], [0.1, 0.2], [1])
    assert out == {"stiffness": {"b": 2.0}, "damping": {"b": 0.2}}


def _graph_gains(name, key):
    g = yaml.safe_load((CONFIGS / f"{name}.yaml").read_text())
    return g["nodes"]["technique"]["params"].get(key, {})


@pytest.mark.parametrize("graph", GRAPHS, ids=[p.stem for p in GRAPHS])
def test_every_shipped_graph_passes_its_own_check(graph):
    res = run_cli("check", str(graph))
    assert res.code == 0, (res.out + res.err)[-1500:]


def test_designed_configs_are_current():
    """The committed graphs are `secact design`'s output for the current robot file, motion and
    design code (regenerate: python bench/regenerate_configs.py)."""
    import importlib.util
    from secact.plugins.design.command import inputs_digest
    spec = importlib.util.spec_from_file_location("regen", REPO / "bench" / "regenerate_configs.py")
    regen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(regen)
    from secact.plugins.design.scenario import load_scenario
    assert {d[2] for d in regen.DESIGNS} >= {"tennis", "box_push"}
    for robot, motion, prefix, scenario in regen.DESIGNS:
        info = json.loads((CONFIGS / f"{prefix}_design.json").read_text())
        extra = load_scenario(CONFIGS / scenario).files() if scenario else ()
        assert info["inputs_digest"] == inputs_digest(CONFIGS / robot, CONFIGS / motion, extra), \
            f"configs are stale: run python bench/regenerate_configs.py {prefix}"
        for tech in ("baseline", *info["techniques"]):
            text = (CONFIGS / f"{prefix}_{tech}.yaml").read_text()
            assert "written by `secact design" in text.splitlines()[0]


@pytest.fixture(scope="module")
def designer(registry, simon_analysis, tmp_path_factory):
    from secact.plugins.design.search import Designer
    model, an = simon_analysis
    info = json.loads((CONFIGS / "tennis_design.json").read_text())
    d = Designer(registry, model, SIMON, TENNIS, an, CONFIGS, "tennis", zeta=info["zeta"],
                 log=lambda *a: None, work_dir=tmp_path_factory.mktemp("design"))
    d.zeta_passive = info["zeta_passive"]
    return d, info


@pytest.mark.parametrize("tech", ["ff", "eigen"])
def test_shipped_gains_are_the_design_rule(designer, tech):
    """Secondary gains = the stability-lowest (primary fixed, Kd by the damping rule) times the
    recorded per-joint raise, primary at the hardware gains: a constant put in their place, or a
    search skipped, fails here."""
    d, info = designer
    g = yaml.safe_load((CONFIGS / f"tennis_{tech}.yaml").read_text())["nodes"]["technique"]["params"]
    base = {k: v for k, v in g.items() if k not in ("kp", "kd", "motion", "missing")}
    kp, kd, lin, _ = d.stability_gains(tech, base)
    mult = np.array([info["techniques"][tech]["raised"].get(n, 1.0) for n in d.names])
    want_kp, want_kd = d.scaled(kp, lin, mult)
    got_kp = np.array([g["kp"][n] for n in d.names])
    got_kd = np.array([g["kd"][n] for n in d.names])
    # written to 3 significant digits, rounded up (lower would leave the checked set)
    for got, want in ((got_kp, want_kp), (got_kd, want_kd)):
        assert np.all(got >= want * (1 - 1e-9)) and np.allclose(got, want, rtol=1e-2), \
            dict(zip(d.names, got / want))
    # the low-gain joints: the secondary ones the motion reaches through the body (those it
    # does not reach, SIMON's left shoulder Y and wrist Y, keep the hardware gains)
    low = d.low_mask
    assert low.any() and not np.array_equal(low, d.an.secondary)
    assert np.all(got_kp[~low] == d.hw_kp[~low]) and np.all(got_kp[low] < d.hw_kp[low])


def test_a_graph_run_before_is_not_run_again(designer, tmp_path):
    """A raise that changes nothing (the gains it doubles are at the hardware's already) gives
    the same graph: it comes back as a repeat without being run, and the escalation stops at
    it instead of running it again and again up to its raise limit."""
    d, _ = designer
    g = yaml.safe_load((CONFIGS / "tennis_ff.yaml").read_text())["nodes"]["technique"]["params"]
    params = {k: v for k, v in g.items() if k not in ("motion", "missing")}
    first = d.evaluate("ff", "test", 2.0, np.ones(len(d.names)), params)
    assert not first.repeat and first.figures.ran
    again = d.evaluate("ff", "test", 2.0, np.full(len(d.names), 2.0), dict(params))
    assert again.repeat and again.figures is first.figures and again.mult[0] == 2.0
    calls = []

    def make(mult):   # a failing candidate whose raises change nothing
        calls.append(mult.copy())
        c = d.evaluate("ff", "test", 2.0, mult, {**params, "kp": {**params["kp"]}})
        return dataclasses.replace(c, failures=["too near a limit"])

    c, runs = d._escalate(make)
    assert c is None and len(runs) == 1 and len(calls) == 2   # stopped at the first repeat


def test_sil_passive_damping_is_the_damping_rule(designer):
    """SIL's passive damping: each joint's own-mode damping for the rule's ratio, times the one
    factor that gives every mode of the coupled passive chain that ratio, times the recorded
    raise. The shipped chain's slowest mode meets the ratio and the factor is more than 1 (the
    joints' own ratios alone leave it near 0.08 on SIMON's arm): per-joint damping alone, a
    constant, or a skipped factor fails here."""
    from secact.plugins.design.search import chain_damping_factor, passive_modes
    from secact.stability import mode_damping
    d, info = designer
    g = yaml.safe_load((CONFIGS / "tennis_sil.yaml").read_text())["nodes"]["technique"]["params"]
    assert set(g["passive"]) == LEFT
    spec, lin_of, _ = d.loops_of("sil", {k: v for k, v in g.items() if k not in ("motion", "missing")})
    lin = lin_of(spec)
    mask = np.isin(d.names, g["passive"])
    own = mode_damping(lin, np.zeros(len(d.names)), d.zeta_passive)
    factor = chain_damping_factor(lin, mask, own, d.zeta_passive)
    assert factor > 1.5
    assert min(z for _, z in passive_modes(lin, mask, own)) < 0.5 * d.zeta_passive
    mult = info["techniques"]["sil"]["raised"]
    for n, c in g["passive_damping"].items():
        i = d.names.index(n)
        assert c == pytest.approx(own[i] * factor * mult.get(n, 1.0), rel=5e-3)
    shipped = np.array([g["passive_damping"].get(n, 0.0) for n in d.names])
    assert min(z for _, z in passive_modes(lin, mask, shipped)) >= d.zeta_passive - 0.005


def test_a_candidate_the_check_refuses_is_not_run(designer):
    d, _ = designer
    from secact.stability import GainParams
    weak = np.where(d.an.secondary, 0.0005 * d.hw_kp, d.hw_kp)
    params = {"feedforward": "reduced", "primary_joints": sorted(RIGHT_MOVED),
              **GainParams().params(d.names, weak, 0.02 * d.hw_kd, range(len(d.names)))}
    c = d.evaluate("ff", "reduced", 1.0, np.ones(len(d.names)), params)
    assert not c.ok and not c.figures.ran
    assert "stability check: FAIL" in c.failures[0] and "torso_pitch" in c.failures[0]


def test_design_command_writes_graphs_that_pass_their_check_and_run(tmp_path):
    """The whole command on SIMON's tennis swing, eigen only, without amplification: it prints
    every rule and the figures, writes the baseline and the eigen graph and the trade-off data,
    and what it writes passes `secact check`."""
    res = run_cli("design", str(SIMON), str(TENNIS), "--technique", "eigen", "--amplification", "1",
                  "--name", "t", "-o", str(tmp_path))
    assert res.code == 0, (res.out + res.err)[-3000:]
    for text in ("primary DOFs (moved > 1 deg by the motion): right_shoulder_x",
                 "the DOFs secondary motion is judged on (the free ones): left_shoulder_x", "eigen split: the largest gap of the eigenvalues",
                 "damping: the smallest ratio", "at x1: primary RMS"):
        assert text in res.out, text
    assert (tmp_path / "t_baseline.yaml").exists() and (tmp_path / "t_eigen.yaml").exists()
    info = json.loads((tmp_path / "t_design.json").read_text())
    pts = info["techniques"]["eigen"]["points"]
    assert len(pts) >= 3 and any(p["ok"] for p in pts)
    assert not list(tmp_path.glob(".t_candidate_*"))       # candidates cleaned up
    assert run_cli("check", str(tmp_path / "t_eigen.yaml")).code == 0


def test_design_bad_input_is_one_line(tmp_path):
    res = run_cli("design", str(tmp_path / "nope.yaml"), str(TENNIS), "-o", str(tmp_path))
    assert res.code == 2 and "robot file not found" in res.err and "Traceback" not in res.err
    res = run_cli("design", str(SIMON), str(TENNIS), "--primary", "rght_*", "-o", str(tmp_path))
    assert res.code == 2 and "rght_*" in res.err and len(res.err.strip().splitlines()) == 1
    # a robot file's own error: its file and line named once
    robot = tmp_path / "arm.yaml"
    robot.write_text(f"name: a\nurdf: {REPO / 'tests' / 'urdf' / 'arm7.urdf'}\njoints:\n"
                     f"  a9: {{hardware: {{kp: 100}}}}\n")
    res = run_cli("design", str(robot), str(TENNIS), "-o", str(tmp_path))
    assert res.code == 2 and res.err.strip().startswith(f"{robot}:4: joints: 'a9'"), res.err
    assert res.err.count(str(robot)) == 1


@pytest.fixture(scope="module")
def tennis_runs(tmp_path_factory):
    """The four shipped tennis graphs run through `secact run` (check included)."""
    d = tmp_path_factory.mktemp("tennis")
    out = {}
    for tech in ("baseline", "sil", "ff", "eigen"):
        npz = d / f"{tech}.npz"
        args = ["run", str(CONFIGS / f"tennis_{tech}.yaml"), "--no-progress", "--no-record",
                "--set", f"nodes.log.params.path={npz}"]
        if tech == "eigen":
            args += ["--set", f"nodes.technique.params.cache_dir={d / 'cache'}"]
        res = run_cli(*args)
        assert res.code == 0, res.err[-2000:]
        assert "clamped_" not in res.out, res.out          # the driver clamps nothing
        z = np.load(npz)
        names = list(z["state_names"])
        q = z["state_q"]
        mt, st = z["motion_tick"], z["state_tick"]
        mn = list(z["motion_names"])
        mq = z["motion_q"][np.searchsorted(mt, st).clip(0, len(mt) - 1)]
        err = np.stack([q[:, names.index(j)] - mq[:, mn.index(j)] for j in sorted(RIGHT_MOVED)], 1)
        out[tech] = {"rms": float(np.sqrt(np.mean(err ** 2))),
                     "var": {j: float(np.var(q[:, names.index(j)])) for j in LEFT},
                     "pp": {j: float(np.degrees(np.ptp(q[:, names.index(j)]))) for j in LEFT}}
    return out


def test_designed_tennis_graphs_magnitude_floors(tennis_runs):
    """Floors of the designed graphs' secondary motion (most-moving left-arm DOF, peak to peak):
    the issue's 10 deg (eigen) and 8 deg (F&F); SIL's is 1 deg (measured 1.3: its torso at the
    hardware gains passes little on, below the issue's 4 deg). Primary within 0.05 rad."""
    r = tennis_runs
    floors = {"eigen": 10.0, "ff": 8.0, "sil": 1.0}
    for tech, floor in floors.items():
        assert max(r[tech]["pp"].values()) >= floor, (tech, r[tech]["pp"])
        assert r[tech]["rms"] <= 0.05
        for d in ("left_shoulder_x", "left_elbow_x", "left_wrist_x"):
            assert r[tech]["var"][d] >= max(100 * r["baseline"]["var"][d], 1e-5), (tech, d)
    assert max(r["baseline"]["pp"].values()) < 0.1


def test_designed_tennis_graphs_orderings(tennis_runs):
    """Orderings of Table I's variances as the designed graphs give them: SIL smallest on every
    DOF (the paper: shoulder X, wrist X); F&F above Eigen on all three (the paper has Eigen
    largest; measured cause printed by bench/tennis_table.py: Eigen's kept eigenvector holds
    part of the torso, and under the weight rule both are designed at x2, where Eigen's
    shoulder had led at x3 on the torso's quasi-static lean)."""
    v = {t: tennis_runs[t]["var"] for t in ("sil", "ff", "eigen")}
    for d in ("left_shoulder_x", "left_elbow_x", "left_wrist_x"):
        assert v["ff"][d] > v["eigen"][d] > v["sil"][d]


def test_eigen_below_ff_is_the_torso_share_measured(tennis_runs, tmp_path):
    """The measured cause bench/tennis_table.py prints for F&F > Eigen on elbow X and wrist X:
    the designed eigen graph run at F&F's amplification and gains with its torso fed gravity
    only (as F&F's 'reduced' feedforward feeds it) gives F&F's variances within 5 % on all
    three Table I DOFs, so Eigen's projection adds nothing on the arms of this motion. A change
    that made the projection act on the arms (or F&F's feedforward other than stated) fails."""
    import importlib.util
    spec = importlib.util.spec_from_file_location("tennis_table", REPO / "bench" / "tennis_table.py")
    table = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(table)
    control = table.eigen_control(tmp_path)
    assert control is not None, "the control graph did not run"
    for d in ("left_shoulder_x", "left_elbow_x", "left_wrist_x"):
        ff = tennis_runs["ff"]["var"][d]
        assert abs(control["var"][d] / ff - 1.0) <= table.CAUSE_TOLERANCE, (d, control["var"][d], ff)
    # and the control is what lifts Eigen to F&F where the designed graph is below it
    for d in ("left_shoulder_x", "left_elbow_x", "left_wrist_x"):
        assert control["var"][d] > 1.1 * tennis_runs["eigen"]["var"][d], d


def test_a_clip_cut_mid_swing_gets_ramps_by_the_rule(tmp_path):
    """The humanoid's recorded-style clip starts and ends mid-swing: the design adds C2 ramps
    from the zero pose, the shortest of the ladder within the limits (not a constant: a motion
    at rest gets none, and the shorter ladder steps are over a limit here), and the primary DOFs
    are judged on the motion itself, not on the ramps."""
    import sys
    from secact.model import load_robot
    from secact.plugins.design import analysis as A
    from secact.plugins.sources.motion import load_motion
    robots = REPO / "tests" / "robots"
    sys.path.insert(0, str(robots))
    from clips import CLIP_RENAMED, write_humanoid_clip
    clip = write_humanoid_clip(tmp_path / "clip.npz")
    model = load_robot(robots / "humanoid29.yaml")
    mp = {"names": {v: k for k, v in CLIP_RENAMED.items()}}
    p, note = A.primary_ramps(model, clip, mp)
    assert p["ramp_in_s"] == p["ramp_out_s"] and p["ramp_in_s"] in A.RAMP_LADDER
    assert "starts moving" in note and "right_shoulder_pitch_joint" in note
    tr = load_motion(clip, 1000.0, model.joint_names, missing="zero", **mp, **p)
    assert np.abs(tr.qd[0]).max() < 1e-9 and np.abs(tr.qd[-1]).max() < 1e-9
    assert np.abs(tr.q[0]).max() < 1e-9                     # from the zero pose
    share = np.abs(tr.qdd).max(axis=0) / model.acceleration_limit
    own = np.abs(load_motion(clip, 1000.0, model.joint_names, missing="zero", **mp).qdd).max(axis=0) \
        / model.acceleration_limit
    assert np.all(share <= np.maximum(A.RAMP_LIMIT_SHARE, own) + 1e-6)
    i = A.RAMP_LADDER.index(p["ramp_in_s"])
    if i > 0:                                               # the next shorter one is over a limit
        short = load_motion(clip, 1000.0, model.joint_names, missing="zero", **mp,
                            ramp_in_s=A.RAMP_LADDER[i - 1], ramp_out_s=A.RAMP_LADDER[i - 1])
        assert (np.abs(short.qdd).max(axis=0) / model.acceleration_limit
                > np.maximum(A.RAMP_LIMIT_SHARE, own) + 1e-6).any()
    simon = load_robot(SIMON)
    assert A.primary_ramps(simon, TENNIS)[0] == {}          # keyframes start and end at rest


def test_the_humanoid_analysis_ignores_the_ramps(registry, tmp_path):
    import sys
    from secact.model import load_robot
    from secact.plugins.design.analysis import analyse_motion, primary_ramps
    robots = REPO / "tests" / "robots"
    sys.path.insert(0, str(robots))
    from clips import CLIP_RENAMED, write_humanoid_clip
    clip = write_humanoid_clip(tmp_path / "clip.npz")
    model = load_robot(robots / "humanoid29.yaml")
    mp = {"names": {v: k for k, v in CLIP_RENAMED.items()}}
    mp.update(primary_ramps(model, clip, mp)[0])
    an = analyse_motion(model, clip, registry.simulator_backend("exudyn").create, motion_params=mp)
    # the clip holds the left elbow bent: the ramp moves it, the motion does not
    assert "left_elbow_joint" not in an.select(an.primary)
    assert "right_elbow_joint" in an.select(an.primary)
    assert an.traj.t[-1] > 4.0 + 2 * mp["ramp_in_s"] - 0.01


def test_sil_keeps_actuated_a_passive_joint_the_check_refuses(registry, tmp_path):
    """The humanoid's passive wrist roll is unstable in SIL's simulation (the check's spectral
    radius > 1): the design keeps it actuated, says so with the check's words, and the SIL graph
    with the rest passive passes the check and runs. Skipping the check, or keeping the passive
    set whatever it says, fails here."""
    import sys
    from secact.model import load_robot
    from secact.plugins.design.analysis import analyse_motion, primary_ramps
    from secact.plugins.design.search import Designer
    robots = REPO / "tests" / "robots"
    sys.path.insert(0, str(robots))
    from clips import CLIP_RENAMED, write_humanoid_clip
    clip = write_humanoid_clip(tmp_path / "clip.npz")
    robot = robots / "humanoid29.yaml"
    model = load_robot(robot)
    mp = {"names": {v: k for k, v in CLIP_RENAMED.items()}}
    mp.update(primary_ramps(model, clip, mp)[0])
    an = analyse_motion(model, clip, registry.simulator_backend("exudyn").create, motion_params=mp)
    d = Designer(registry, model, robot, Path(clip), an, tmp_path, "h", zeta=0.7, max_raises=0,
                 log=lambda *a: None, motion_params=mp)
    names = d.names
    d.sil_passive[:] = False
    for j in ("right_wrist_roll_joint", "left_shoulder_pitch_joint"):
        d.sil_passive[names.index(j)] = True
    c, runs = d.sil(1.0)
    assert not runs[0].figures.ran and "right_wrist_roll_joint" in runs[0].figures.check_joints
    assert c is not None and c.ok and c.figures.ran
    assert c.params["passive"] == ["left_shoulder_pitch_joint"]
    assert any("right_wrist_roll_joint kept actuated" in n and "spectral radius" in n
               for n in d.sil_notes)
    i = names.index("left_shoulder_pitch_joint")
    assert math.degrees(c.figures.pp[i]) > 0.5          # the passive shoulder lags the waist


def test_amplification_ladder_stops_where_the_check_refuses(registry, simon_analysis, tmp_path):
    """The amplification rule on SIMON's SIL: the geometric ladder goes on past x8 up to the
    first factor the stability check refuses (x12: the torso_yaw loop's phase margin), bisects
    below it (x9.8, refused too) and keeps the largest designed factor; the stop and its reason
    come from the check, and the shipped graph is that design. A constant cap on the ladder
    (stopping at x8 without the check's word), or a design that skips the check, fails here."""
    from secact.plugins.design import search
    model, an = simon_analysis
    ladder = search.AMPLIFICATION
    assert ladder[0] == 1.0 and ladder[-1] == search.AMPLIFICATION_CEILING >= 32
    assert all(b / a in (1.5, 2.0, 4 / 3) for a, b in zip(ladder, ladder[1:]))   # 1, 1.5 x 2^k
    info = json.loads((CONFIGS / "tennis_design.json").read_text())
    # start at x8 (the old cap) to keep the test short: the rule must carry on above it
    d = search.Designer(registry, model, SIMON, TENNIS, an, tmp_path, "a", zeta=info["zeta"],
                        amplification=[a for a in ladder if a >= 8.0], log=lambda *a: None)
    d.zeta_passive = info["zeta_passive"]
    td = d.design("sil")
    stop = td.stop
    assert stop["factor"] == 12.0, stop
    assert "stability check: FAIL" in stop["reason"] and "torso_yaw" in stop["reason"], stop
    refused = [c for c in td.candidates if c.amplification == 12.0]
    assert refused and not refused[-1].figures.ran          # refused by the check, not run
    assert stop["bisected"] and stop["bisected"][0].startswith("x9.8 fails (stability check: FAIL")
    assert td.chosen.amplification == 8.0 and td.chosen.ok
    assert any(n.startswith("amplification ladder 8/12/") and "stopped at x12" in n for n in td.notes)
    shipped = info["techniques"]["sil"]
    assert shipped["amplification"] == 8.0 and shipped["amplification_stop"]["factor"] == 12.0


def test_scenario_file_errors_name_the_file_and_key(tmp_path):
    from secact.errors import ConfigError
    from secact.plugins.design.scenario import load_scenario
    bad = {"description: d\npushes: x\n":
           "scenario.yaml:2: pushes: unknown key 'pushes'; did you mean 'pushes_file'?",
           "pushes_file: nowhere.yaml\n": "scenario.yaml:1: pushes_file:",
           "estimator: {type: difference_estimator}\n": "estimator without pushes_file",
           "seed: 1.5\n": "seed: an integer",
           "estimator: [a]\npushes_file: ../p.yaml\n": "scenario.yaml:1: estimator: a mapping"}
    (tmp_path / "p.yaml").write_text("pushes: []\n")
    for text, want in bad.items():
        path = tmp_path / "s" / "scenario.yaml"
        path.parent.mkdir(exist_ok=True)
        path.write_text(text)
        with pytest.raises(ConfigError) as err:
            load_scenario(path)
        assert want in str(err.value) and "scenario.yaml" in str(err.value), str(err.value)


def test_push_scenario_graphs_are_the_whole_experiment(registry, tmp_path):
    """A push scenario's graphs: the emulated robot starts at the motion's first pose with the
    scenario's pushes; the technique reads the estimate one tick late, with the scenario's
    objects; the baseline has neither technique nor estimator; every joint of F&F/eigen is in
    the low-gain set and the amplification lever is the push's scale."""
    from secact.model import load_robot
    from secact.plugins.design.analysis import analyse_motion
    from secact.plugins.design.scenario import load_scenario
    from secact.plugins.design.search import PUSH_AMPLIFICATION, Designer
    from secact.plugins.sources.motion import load_motion
    model = load_robot(SIMON)
    an = analyse_motion(model, BOX, registry.simulator_backend("exudyn").create)
    sc = load_scenario(BOX_SCENARIO)
    d = Designer(registry, model, SIMON, BOX, an, CONFIGS, "box_push", zeta=0.7,
                 amplification=PUSH_AMPLIFICATION, log=lambda *a: None,
                 work_dir=tmp_path, scenario=sc)
    assert d.low_mask.all() and d.lever == "external_scale"
    assert d.lever_params(0.25) == {"external_scale": 0.25}
    g = d.graph("box_push_ff", {"type": "ff", "params": {"feedforward": "nominal_id"}})
    nodes = g["nodes"]
    q0 = load_motion(BOX, 1000.0, model.joint_names, missing="zero").q[0]
    pose = nodes["emulator"]["params"]["initial_pose"]
    assert {n: v for n, v in zip(model.joint_names, q0) if abs(v) > 1e-9} == \
        pytest.approx(pose, abs=1e-6) and len(pose) >= 5
    assert (CONFIGS / nodes["emulator"]["params"]["pushes_file"]).resolve() == sc.pushes_file
    assert nodes["technique"]["inputs"]["external"] == {"channel": "EST_EXTERNAL", "delay": 1}
    assert nodes["technique"]["params"]["virtual_objects"][0]["name"] == "box"
    assert nodes["estimator"]["type"] == "difference_estimator"
    assert list(nodes).index("estimator") < list(nodes).index("log")
    base = d.graph("box_push_baseline", None)["nodes"]
    assert "technique" not in base and "estimator" not in base
    assert base["emulator"]["params"]["pushes_file"] == nodes["emulator"]["params"]["pushes_file"]
    # the shipped box graphs are this design's (the currency test checks their digest)
    for tech in ("baseline", "sil", "ff", "eigen"):
        text = (CONFIGS / f"box_push_{tech}.yaml").read_text()
        assert "written by `secact design" in text.splitlines()[0], tech
    shipped = yaml.safe_load((CONFIGS / "box_push_ff.yaml").read_text())["nodes"]
    assert shipped["technique"]["params"]["external_scale"] in PUSH_AMPLIFICATION or \
        "bisected" in (CONFIGS / "box_push_ff.yaml").read_text()


def _reach_csv(path: Path, peak_rad_s: float) -> Path:
    """A two-joint reach of arm7 (a1 and a2 swing), ``peak_rad_s`` a2's peak speed."""
    t = np.arange(0.0, 3.0, 0.01)
    a2 = peak_rad_s / (2 * math.pi) * np.sin(2 * math.pi * t)
    a1 = 0.8 * np.sin(math.pi * t)
    rows = "\n".join(f"{a:.3f},{b:.5f},{c:.5f}" for a, b, c in zip(t, a1, a2))
    path.write_text("time,a1,a2\n" + rows + "\n")
    return path


def test_design_stops_on_a_motion_the_robot_cannot_follow(tmp_path):
    """A motion faster than the robot's velocity limit (arm7: 1.7 rad/s) fails the baseline,
    so no technique can meet the requirements: the design says what fails and how much to
    slow the motion, in seconds, instead of running every candidate (or crashing)."""
    motion = _reach_csv(tmp_path / "fast.csv", 2.5)
    res = run_cli("design", str(REPO / "tests" / "urdf" / "arm7.urdf"), str(motion),
                  "-o", str(tmp_path / "out"))
    assert res.code == 1, (res.out + res.err)[-2000:]
    assert "Traceback" not in res.err
    assert "the baseline (the hardware's own servo following the primary motion) misses" in res.out
    assert "147 % of its velocity limit (1.7 rad/s)" in res.out or "148 %" in res.out
    assert "--motion-param time_scale=1.7" in res.out
    assert not (tmp_path / "out" / "fast_ff.yaml").exists()
    assert (tmp_path / "out" / "fast_baseline.yaml").exists()   # left to run and look at
    assert not (tmp_path / "out" / ".design").exists()          # the work folder removed


def test_design_refuses_a_robot_whose_own_gains_fail_the_check(tmp_path):
    """A robot file whose hardware gains fail the check (a shoulder's derivative gain far past
    what a cycle of delay at 1 kHz holds: the closed loop is unstable): every designed graph
    runs the hardware at these gains, so the design stops with exit 3, the joint named and what
    to change."""
    robot = tmp_path / "arm7.yaml"
    robot.write_text(f"name: arm7_weak\nurdf: {REPO / 'tests' / 'urdf' / 'arm7.urdf'}\n"
                     "joints:\n  a2: {hardware: {kp: 5500, kd: 1500}}\n")
    motion = _reach_csv(tmp_path / "slow.csv", 1.0)
    res = run_cli("design", str(robot), str(motion), "-o", str(tmp_path / "out"))
    assert res.code == 3, (res.out + res.err)[-2000:]
    assert "the robot's own gains fail the stability check" in res.out
    assert "hardware gains that pass" in res.out and "Traceback" not in res.err


def test_scenario_errors_in_the_designed_graph_name_the_scenario_line(tmp_path):
    """What a scenario puts into the graphs (the estimator node, technique params) is checked
    where the graph is: an error there names the scenario file's line and key, not the
    design's temporary candidate graph."""
    push = CONFIGS / "pushes" / "box_torso_push.yaml"
    cases = {
        f"pushes_file: {push}\nestimator: {{type: difference_estimatr}}\n":
            "scenario.yaml:2: estimator.type: unknown node type 'difference_estimatr'; did you "
            "mean 'difference_estimator'?",
        f"pushes_file: {push}\ntechnique:\n  virtual_objects:\n"
        f"    - {{name: box, links: [left_hnd, right_hand], mass: 0.5}}\n":
            "scenario.yaml:4: technique.virtual_objects[0].links[0]: 'left_hnd' is not a link",
    }
    for text, want in cases.items():
        sc = tmp_path / "scenario.yaml"
        sc.write_text(text)
        res = run_cli("design", str(SIMON), str(BOX), "--scenario", str(sc), "-o",
                      str(tmp_path / "out"))
        assert res.code == 2 and want in res.err, res.err[-1500:]
        assert "candidate" not in res.err and "Traceback" not in res.err
        assert not (tmp_path / "out" / ".design").exists()
        assert not list((tmp_path / "out").glob(".*candidate*"))


def test_the_weight_rule_raises_a_low_gain_joint_until_it_does_not_sag():
    """Under a mass amplification a, (a - 1) |g| of the weight is left to a low-gain joint's
    feedback: its gain is doubled until that sags it by at most the primary bound (or it is at
    the hardware's); nothing is added without a mass amplification."""
    from secact.plugins.design.search import Designer
    d = SimpleNamespace(an=SimpleNamespace(gravity_peak=np.array([10.0, 10.0, 0.0, 50.0])),
                        lever="mass", bound=0.05, names=["a", "b", "c", "d"],
                        low_mask=np.array([True, False, True, True]),
                        hw_kp=np.array([5000.0, 5000.0, 5000.0, 500.0]))
    d.sag = lambda kp, amp: Designer.sag(d, kp, amp)
    d.scaled_kp = lambda kp, mult: Designer.scaled_kp(d, kp, mult)
    kp = np.array([1.0, 5000.0, 1.0, 1.0])
    mult = Designer.unsagged(d, kp, 6.0, np.ones(4))
    kp_s = np.minimum(kp * mult, d.hw_kp)
    sag = 5.0 * d.an.gravity_peak / kp_s
    assert sag[0] <= 0.05 < 5.0 * 10.0 / (kp[0] * mult[0] / 2)   # the smallest doubling that does
    assert mult[1] == 1.0 and mult[2] == 1.0          # a primary joint; a joint gravity leaves
    assert kp_s[3] == 500.0                           # capped at the hardware's gain
    assert np.array_equal(Designer.unsagged(d, kp, 1.0, np.ones(4)), np.ones(4))
    d.lever = "external_scale"
    assert np.array_equal(Designer.unsagged(d, kp, 6.0, np.ones(4)), np.ones(4))


def test_design_names_a_joint_the_motion_loads_past_its_effort_limit(tmp_path):
    """A motion whose own torque exceeds a joint's effort limit (a counterbalance the model
    lacks) cannot be followed by any gains: the design's stop names the joint and the torque,
    not only the tracking error it causes."""
    urdf = (REPO / "tests" / "urdf" / "arm7.urdf").read_text()
    a2 = urdf.index('<joint name="a2"')
    weak = urdf[:a2] + urdf[a2:].replace('effort="176"', 'effort="3"', 1)
    (tmp_path / "weak.urdf").write_text(weak)
    motion = _reach_csv(tmp_path / "reach.csv", 0.5)
    res = run_cli("design", str(tmp_path / "weak.urdf"), str(motion), "--technique", "ff",
                  "--motion-param", "time_scale=2", "-o", str(tmp_path / "out"))
    assert res.code == 1, (res.out + res.err)[-2000:]
    assert "at a2 (its inverse dynamics on the model, gravity included)" in res.out
    assert "of its effort limit (3)" in res.out and "Traceback" not in res.err


YAWPITCH = """<robot name="yawpitch">
  <link name="base"/>
  <link name="turret"><inertial><mass value="0.5"/>
    <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/></inertial></link>
  <link name="boom"><inertial><origin xyz="0.5 0 0"/><mass value="2.0"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <joint name="yaw" type="revolute"><parent link="base"/><child link="turret"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-2.5" upper="2.5" effort="80" velocity="3"/></joint>
  <joint name="pitch" type="revolute"><parent link="turret"/><child link="boom"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 1 0"/><limit lower="-1.7" upper="0.5" effort="80" velocity="3"/></joint>
</robot>
"""
RAISE = "joints: [pitch]\ntimes: [0, 0.2, 1.2, 1.6, 2.6, 2.8]\nframes: [[0], [0], [-1.5], [-1.5], [0], [0]]\n"


def test_derived_gains_that_fail_along_the_motion_are_lowered_into_a_robot_file(tmp_path):
    """A bare URDF's gains are derived at the reference pose (here the boom out: the yaw moves
    0.5 kg m^2); raising the boom leaves the yaw a twentieth of that, and its derived kd then
    fails the robot's own loop (a cycle of delay: its gain margin) along the motion, so nothing
    could be designed. The design lowers the failing joint's derived gains by the stated rule
    for that failure (kp x f^2, kd x f) into PREFIX_robot.yaml and the graphs use it: they pass
    their check."""
    urdf, motion = tmp_path / "yawpitch.urdf", tmp_path / "raise.yaml"
    urdf.write_text(YAWPITCH)
    motion.write_text(RAISE)
    out = tmp_path / "out"
    res = run_cli("design", str(urdf), str(motion), "--technique", "ff", "--amplification", "1",
                  "-o", str(out))
    assert res.code == 0, (res.out + res.err)[-2000:]
    assert "hardware gains: derived from the URDF, adjusted" in res.out
    assert re.search(r"yaw kp x0\.01\d* kd x0\.1", res.out), res.out[-1500:]
    robot = yaml.safe_load((out / "raise_robot.yaml").read_text())
    assert set(robot["joints"]) == {"yaw"}            # only the joint the check named
    assert (out / robot["urdf"]).resolve() == urdf.resolve()
    from secact.model import load_robot
    bare = load_robot(urdf, derive=True).joints[0].hardware
    kp, kd = robot["joints"]["yaw"]["hardware"]["kp"], robot["joints"]["yaw"]["hardware"]["kd"]
    f = kd / bare.kd
    assert 0.05 < f < 0.5 and kp == pytest.approx(bare.kp * f * f, rel=1e-3)   # zeta kept
    _pass_on_the_robot_file_and_fail_on_the_bare_urdf(out, "raise", urdf)


def _pass_on_the_robot_file_and_fail_on_the_bare_urdf(out, prefix: str, urdf) -> None:
    """The designed baseline and F&F graphs use PREFIX_robot.yaml and pass their check; the
    same baseline on the bare URDF is what the check refused."""
    for name in (f"{prefix}_baseline.yaml", f"{prefix}_ff.yaml"):
        g = yaml.safe_load((out / name).read_text())
        assert g["defaults"]["robot"] == f"{prefix}_robot.yaml"
        assert run_cli("check", str(out / name)).code == 0
    g = yaml.safe_load((out / f"{prefix}_baseline.yaml").read_text())
    g["defaults"]["robot"] = str(urdf)
    (out / "bare.yaml").write_text(yaml.safe_dump(g))
    assert run_cli("check", str(out / "bare.yaml")).code == 3


def test_derived_gains_short_of_phase_margin_get_more_damping_and_an_unreached_gripper_holds(
        tmp_path):
    """A 7-DOF arm URDF with a gripper and no gains (tests/robots/arm7_gripper.urdf): along the
    swing its derived joint3 gains miss the check's phase margin (29.3 < 30 deg at a pose
    heavier than the derivation's). Lowering kp and kd together keeps the damping ratio and
    never mends that (it had ended in an unstable loop, nothing designed); the design raises
    joint3's kd alone, by the stated step, and the arm designs from the bare URDF. The finger,
    which the swing does not reach, keeps the hardware gains in the F&F graph: at low gain it
    had slid to its stops under its weight as the hand turned, and no candidate met the
    requirements."""
    from secact.model import load_robot
    urdf = REPO / "tests" / "robots" / "arm7_gripper.urdf"
    motion = REPO / "tests" / "robots" / "arm7_swing.yaml"
    out = tmp_path / "out"
    res = run_cli("design", str(urdf), str(motion), "--technique", "ff", "--amplification", "1",
                  "-o", str(out))
    assert res.code == 0, (res.out + res.err)[-3000:]
    assert "hardware gains: derived from the URDF, adjusted" in res.out
    assert "joint3 kd x1.25;" in res.out
    text = (out / "arm7_swing_robot.yaml").read_text()
    assert "joint joint3 at pose 31: phase margin 29.3 deg < 30 deg" in text
    robot = yaml.safe_load(text)
    assert set(robot["joints"]) == {"joint3"}
    bare = {j.name: j.hardware for j in load_robot(urdf, derive=True).joints}
    hw = robot["joints"]["joint3"]["hardware"]
    assert hw["kp"] == pytest.approx(bare["joint3"].kp, rel=1e-3)       # stiffness kept
    assert hw["kd"] == pytest.approx(bare["joint3"].kd / 0.8, rel=1e-3)  # damping up one step
    ff = yaml.safe_load((out / "arm7_swing_ff.yaml").read_text())["nodes"]["technique"]["params"]
    assert ff["kp"]["finger_joint1"] == pytest.approx(bare["finger_joint1"].kp, rel=1e-2)
    assert ff["kp"]["joint7"] < 0.01 * bare["joint7"].kp      # a reached wrist at low gain
    _pass_on_the_robot_file_and_fail_on_the_bare_urdf(out, "arm7_swing", urdf)


def test_a_secondary_joint_held_on_its_stop_keeps_the_hardware_gains_and_gets_a_rest_hint(
        tmp_path):
    """The arm's clip lacks the gripper: the finger is held at its rest, 0, its lower limit.
    At low gain it had sagged past the stop (the driver clamping it) in every candidate; it now
    keeps the hardware gains (a joint the motion holds within its limit margin has no room for
    secondary motion), and as any servo's sag there is past the stop, the design ends naming
    the joint with the rest pose that lifts it off, which then designs."""
    import yaml as _yaml
    from secact.model import load_robot
    from secact.plugins.design.search import held_at_limit
    urdf = REPO / "tests" / "robots" / "arm7_gripper.urdf"
    d = _yaml.safe_load((REPO / "tests" / "robots" / "arm7_swing.yaml").read_text())
    d["joints"], d["frames"] = d["joints"][:-1], [f[:-1] for f in d["frames"]]
    motion = tmp_path / "nofinger.yaml"
    motion.write_text(_yaml.safe_dump(d))
    model = load_robot(urdf, derive=True)
    q = np.zeros((3, model.dof))
    q[:, model.joint_names.index("joint4")] = -1.0        # (its zero is outside its range)
    assert [n for n, h in zip(model.joint_names, held_at_limit(model, q)) if h] == \
        ["joint6", "finger_joint1"]   # joint6's lower limit is -0.0175: within its margin too
    out = tmp_path / "out"
    common = ["--technique", "ff", "--amplification", "1", "--max-raises", "0", "-o", str(out)]
    res = run_cli("design", str(urdf), str(motion), *common)
    assert res.code == 1, res.out[-2000:]
    rules = next(ln for ln in res.out.splitlines() if "rules:" in ln)
    assert "at the hardware gains: finger_joint1)" in rules, rules
    hint = "--motion-param rest='{\"finger_joint1\": 0.006}'"
    assert f"the motion holds finger_joint1 (lower limit 0) on or beyond a joint limit" in res.out
    assert hint in res.out
    res = run_cli("design", str(urdf), str(motion), *common, "--motion-param",
                  'rest={"finger_joint1": 0.006}')
    assert res.code == 0, res.out[-2000:]


TRI = """<robot name="tri">
  <link name="base"/>
  <link name="torso"><inertial><origin xyz="0 0 0.3"/><mass value="5.0"/>
    <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.05" iyz="0" izz="0.02"/></inertial></link>
  <link name="boom"><inertial><origin xyz="0.3 0 0"/><mass value="2.0"/>
    <inertia ixx="0.005" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="bent"><inertial><origin xyz="0 0.2 -0.3"/><mass value="1.0"/>
    <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.002"/></inertial></link>
  <link name="straight"><inertial><origin xyz="0 0 -0.3"/><mass value="1.0"/>
    <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.002"/></inertial></link>
  <joint name="waist" type="revolute"><parent link="base"/><child link="torso"/><axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="200" velocity="3"/></joint>
  <joint name="lift" type="revolute"><parent link="torso"/><child link="boom"/><origin xyz="0 -0.2 0.5"/>
    <axis xyz="0 1 0"/><limit lower="-1.7" upper="1.7" effort="80" velocity="3"/></joint>
  <joint name="bent_swing" type="revolute"><parent link="torso"/><child link="bent"/>
    <origin xyz="0 0.2 0.5"/><axis xyz="1 0 0"/><limit lower="-1.5" upper="1.5" effort="40" velocity="4"/></joint>
  <joint name="straight_swing" type="revolute"><parent link="torso"/><child link="straight"/>
    <origin xyz="0.1 0.2 0.5"/><axis xyz="1 0 0"/><limit lower="-1.5" upper="1.5" effort="40" velocity="4"/></joint>
</robot>
"""


def test_one_technique_at_a_time_keeps_the_summary_and_a_moved_joint_left_out_is_said(tmp_path):
    """Two designs into one folder, one technique each (as the README suggests to save time):
    the second's PREFIX_design.json had dropped the first's technique, and the report then
    showed the last one alone. A moved joint --primary leaves out is now said: its recorded
    motion is not followed (a clip's 180 deg wrist turn had been judged as secondary motion)."""
    urdf, motion, out = tmp_path / "tri.urdf", tmp_path / "m.yaml", tmp_path / "out"
    urdf.write_text(TRI)
    motion.write_text("joints: [lift, bent_swing]\ntimes: [0, 0.3, 1.3, 2.3, 3.3, 4.5]\n"
                      "frames: [[0, 0], [0, 0], [-1.2, 0.3], [0.6, -0.3], [0, 0], [0, 0]]\n")
    common = ["--primary", "lift", "--amplification", "1", "-o", str(out)]
    first = run_cli("design", str(urdf), str(motion), "--technique", "ff", *common)
    assert first.code == 0, first.out[-2000:]
    assert "note: the motion moves bent_swing 36 deg too, which --primary leaves secondary: " \
        "their recorded motion is not followed" in first.out
    second = run_cli("design", str(urdf), str(motion), "--technique", "eigen", *common)
    assert second.code == 0, second.out[-2000:]
    assert "the design summary keeps ff from the earlier design of the same inputs" in second.out
    summary = json.loads((out / "m_design.json").read_text())
    assert set(summary["techniques"]) == {"ff", "eigen"}
    # another requirement: the earlier summary is of another design, and is not carried
    third = run_cli("design", str(urdf), str(motion), "--technique", "eigen", "--bound", "0.04",
                    *common)
    assert third.code == 0 and "the design summary keeps" not in third.out
    assert set(json.loads((out / "m_design.json").read_text())["techniques"]) == {"eigen"}


def test_sil_keeps_actuated_a_free_joint_the_motion_starts_off_its_rest(registry, tmp_path):
    """Two free pendulums on a torso: one hangs straight at the motion's first pose, one has
    its mass 34 deg off hanging (a 19-DOF humanoid's wrist roll at its zero pose). Passive, the
    second falls to its rest, a 55 deg droop the robot would follow: SIL keeps it actuated and
    says why; the one at rest stays passive. A rule replaced by "every free joint" fails here."""
    from secact.model import load_robot
    from secact.plugins.design.analysis import analyse_motion
    from secact.plugins.design.search import Designer
    urdf, motion = tmp_path / "tri.urdf", tmp_path / "lift.yaml"
    urdf.write_text(TRI)
    motion.write_text("joints: [lift]\ntimes: [0, 0.3, 1.3, 2.3, 3.3, 4.5]\n"
                      "frames: [[0], [0], [-1.2], [0.6], [0], [0]]\n")
    model = load_robot(urdf, derive=True)
    an = analyse_motion(model, motion, registry.simulator_backend("exudyn").create)
    names = list(model.joint_names)
    assert set(an.select(an.passive_set)) == {"bent_swing", "straight_swing"}
    off = an.rest_offset[names.index("bent_swing")]
    assert off == pytest.approx(math.sin(math.atan2(0.2, 0.3)), rel=1e-3)
    assert an.rest_offset[names.index("straight_swing")] < 1e-9
    d = Designer(registry, model, urdf, motion, an, tmp_path, "t", zeta=0.7,
                 log=lambda *a: None, work_dir=tmp_path / "work")
    assert d.an.select(d.sil_passive) == ["straight_swing"]
    assert any("bent_swing (34 deg)" in n and "falls to its rest" in n for n in d.sil_notes)


@pytest.mark.parametrize("item, expected", [
    ("bogus=1", r"no motion param 'bogus'"),
    ("time_scale=abc", r"'abc' is not of type 'number'"),
    ("time_scale=0", r"0 is less than or equal to the minimum of 0"),
    ("missing=zero,units=deg", r"'zero,units=deg' is not one of \['error', 'zero'\] \(give one "
                               r"--motion-param per KEY=VALUE\)")])
def test_a_motion_param_the_sources_do_not_take_is_refused_naming_it(item, expected):
    """It surfaced as load_motion's TypeError, a float() ValueError, or an error in a graph
    file the design had written."""
    from secact.errors import ConfigError
    from secact.plugins.design.command import motion_params
    with pytest.raises(ConfigError, match=rf"secact design: --motion-param '{re.escape(item)}': "
                                          rf"{expected}"):
        motion_params([item])
    assert motion_params(["time_scale=2", "missing=zero"]) == {"time_scale": 2, "missing": "zero"}


def test_a_designed_graph_writes_a_value_it_holds_twice_out_in_full():
    """One ``rest`` dict given to the source and the technique was written as ``&id001`` and
    ``*id001``: now each place has the value itself, and the graph reads back the same."""
    from secact.plugins.design.graphs import dump_graph
    rest = {"a": 0.1, "b": -0.2}
    graph = {"nodes": {"source": {"params": {"rest": rest}},
                       "technique": {"params": {"rest": rest}}}}
    text = dump_graph(graph, ["note"])
    assert "&" not in text and "*" not in text, text
    assert yaml.safe_load(text) == graph


def test_a_run_on_the_effort_limit_or_a_stop_or_a_fault_is_not_a_design():
    """A collapsing humanoid (waist torque-saturated 99 % of the run, against its stop) had been
    designed on as its "secondary motion"; a push's few saturated ticks are still fine."""
    from secact.plugins.design.evaluate import SATURATION_SHARE, RunFigures
    ok = RunFigures(True, "PASS", primary_rms=0.01, saturated={"torso": 0.01}, stop_share=0.01)
    assert ok.failures(0.05) == []
    sat = RunFigures(True, "PASS", primary_rms=0.01, saturated={"WAIST_P": 0.99, "x": 0.01})
    (why,) = sat.failures(0.05)
    assert "WAIST_P 99 %" in why and "x " not in why
    assert RunFigures(True, "PASS", primary_rms=0.01,
                      stop_share=SATURATION_SHARE + 0.01).failures(0.05)
    faulted = RunFigures(True, "PASS", primary_rms=0.01, faults=["driver: following error"])
    assert faulted.failures(0.05) == ["the run faulted (driver: following error)"]


def test_a_technique_that_moves_nothing_beyond_the_baseline_is_said_so():
    from secact.plugins.design.command import BEYOND_BASELINE, NOISE_PP_RAD, _beyond_baseline
    from secact.plugins.design.evaluate import RunFigures
    names = ["a", "b", "c"]
    judged = np.array([False, True, True])
    base = RunFigures(True, "PASS", pp=np.array([1.0, 0.010, 0.004]))
    same = RunFigures(True, "PASS", pp=np.array([1.0, 0.011, 0.006]))
    note = _beyond_baseline(same, base, judged, names)
    assert note is not None and "no secondary action beyond the baseline" in note and " b " in note
    more = RunFigures(True, "PASS",
                      pp=np.array([1.0, BEYOND_BASELINE * 0.010 + NOISE_PP_RAD + 1e-3, 0.0]))
    assert _beyond_baseline(more, base, judged, names) is None
    # the primary joint's motion is not the technique's
    primary_only = RunFigures(True, "PASS", pp=np.array([9.0, 0.010, 0.004]))
    assert _beyond_baseline(primary_only, base, judged, names) is not None


def test_the_limit_hint_names_every_joint_held_on_a_limit_with_one_rest_that_frees_them():
    """Both shoulders of a humanoid rest at 0 just below their lower limit (0.0087 rad), and one
    knee the motion held: the hint named one joint, and its rest suggestion did not help."""
    from types import SimpleNamespace
    from secact.plugins.design.command import _on_limit_hint
    model = SimpleNamespace(joint_names=["R_SH", "L_SH", "KNEE", "ARM"],
                            lower=np.array([0.0087, 0.0087, -2.0, -1.0]),
                            upper=np.array([3.0, 3.0, 0.0, 1.0]),
                            joints=[SimpleNamespace(is_prismatic=False)] * 4)
    q = np.zeros((50, 4))
    q[:, 0] = q[:, 1] = 0.0087          # held (clamped) on the lower limit
    q[:, 3] = np.linspace(0.0, 1.0, 50)  # the motion moves ARM onto its upper limit
    said = []
    _on_limit_hint(said.append, model, SimpleNamespace(traj=SimpleNamespace(q=q)),
                   {"rest": {"OTHER": 0.3}})
    (line,) = said
    for name in ("R_SH", "L_SH", "KNEE", "ARM"):
        assert name in line, line
    rest = json.loads(line.split("rest='")[1].split("'")[0])
    assert rest["OTHER"] == 0.3 and "ARM" not in rest   # a moved joint: the file's to change
    # off the limit by more than the margin the design holds every command to (else the rest
    # pose would still fail the design's limit rule)
    from secact.plugins.design.evaluate import limit_margins
    margin = limit_margins(model)
    for name in ("R_SH", "L_SH", "KNEE"):
        i = model.joint_names.index(name)
        assert model.lower[i] + margin[i] < rest[name] < model.upper[i] - margin[i]
    assert "motion file" in line


def test_the_suggested_pose_is_farther_off_a_limit_than_the_design_margin_on_any_range():
    """The motion sources' suggestion (which the design's limit hint uses) sits off both ends
    by more than the margin the design keeps, from a 1 mrad range to a full turn."""
    from types import SimpleNamespace
    from secact.plugins.design.evaluate import limit_margins
    from secact.plugins.sources.motion import pose_inside
    ranges = np.geomspace(1e-3, 2 * np.pi, 40)
    margin = limit_margins(SimpleNamespace(lower=-ranges / 2, upper=ranges / 2,
                                           joints=[SimpleNamespace(is_prismatic=False)] * 40))
    for r, m in zip(ranges, margin):
        lo, hi = -r / 2, r / 2
        # (by more than the 4 significant digits the hint prints a pose with)
        assert pose_inside(lo - 1.0, lo, hi) - lo > m + 1e-3 * r
        assert hi - pose_inside(hi + 1.0, lo, hi) > m + 1e-3 * r


def test_motion_params_take_the_form_the_hints_print_and_refuse_an_unknown_rest_joint():
    """The design's suggestion `rest: {right_elbow_x: 0.01273}` pasted as --motion-param was
    refused ("not of type 'object' (give one --motion-param per KEY=VALUE)"); a rest for a
    joint the robot lacks was refused only after the analysis, at a deleted file's line."""
    from types import SimpleNamespace
    from secact.errors import ConfigError
    from secact.plugins.design.command import (_check_rest_joints, _motion_param_hint,
                                               motion_params)
    assert motion_params(["rest={right_wrist_x: 0.1}"]) == {"rest": {"right_wrist_x": 0.1}}
    assert motion_params(['rest={"a": 0.2}', "time_scale=2"]) == {"rest": {"a": 0.2},
                                                                  "time_scale": 2}
    with pytest.raises(ConfigError) as caught:
        motion_params(["rest=5"])
    assert "give one --motion-param per" not in str(caught.value)
    with pytest.raises(ConfigError, match="give one --motion-param per KEY=VALUE"):
        motion_params(["time_scale=2,rest=3"])
    hint = _motion_param_hint("outside its range (rest: {right_elbow_x: 0.01273, b: -0.5})")
    assert hint == """--motion-param rest='{"right_elbow_x": 0.01273, "b": -0.5}'"""
    assert json.loads(hint.split("'")[1]) == {"right_elbow_x": 0.01273, "b": -0.5}
    model = SimpleNamespace(name="r", joint_names=["right_elbow_x", "b"])
    _check_rest_joints({"rest": {"b": 0.1}}, model)
    with pytest.raises(ConfigError, match="rest: 'right_elbo_x' is not a joint of robot 'r'; "
                                          "did you mean 'right_elbow_x'"):
        _check_rest_joints({"rest": {"right_elbo_x": 0.1}}, model)
