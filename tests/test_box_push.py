"""Box-moving motion with a chest push (issue 6, paper Sec. VI-B) on short runs: the baseline's
small torso deflection, amplification of the estimated push in the technique's simulation, SIL's
passive wrists lifting off their stop, and a light box simulated heavy sagging the arms more.
Real exudyn simulation, real LCM graphs, estimator in the loop."""
from __future__ import annotations

import importlib.util
import json

import numpy as np
import yaml
import pytest

from conftest import CONFIGS, REPO

spec = importlib.util.spec_from_file_location("box_push_report", REPO / "bench" / "box_push_report.py")
report = importlib.util.module_from_spec(spec)
spec.loader.exec_module(report)

PUSH = (0.8, 0.95)


def _run(name, tmp_path, tag, *sets, duration=1.6):
    npz = tmp_path / f"{name}_{tag}.npz"
    report.run_graph(CONFIGS / f"{name}.yaml", [f"nodes.log.params.path={npz}",
                                                 f"duration={duration}", *sets])
    return npz


def test_baseline_torso_deflects_a_few_degrees(tmp_path):
    f = report.push_figures(_run("box_push_baseline", tmp_path, "b"), *PUSH)
    assert 1.0 < f["torso_abs"] <= 4.5
    assert f["osc"] <= 1.5
    assert max(abs(v) for k, v in f["peak"].items() if k != "torso_pitch") < 1.0


def test_amplified_push_increases_the_simulated_response(tmp_path):
    weak = report.push_figures(_run("box_push_ff", tmp_path, "weak",
                                    "nodes.technique.params.external_scale=0.05"), *PUSH)
    strong = report.push_figures(_run("box_push_ff", tmp_path, "strong",
                                      "nodes.technique.params.external_scale=0.25"), *PUSH)
    assert strong["torso"] < 0 and weak["torso"] < 0        # pushed backwards
    assert strong["torso_abs"] > 3.0 * weak["torso_abs"]
    assert strong["torso_abs"] > 5.0                          # well above the stiff hardware
    assert strong["left_arm"] > 1.0 and strong["right_arm"] > 1.0
    assert strong["sep_dev_cm"] < 2.0                         # the box stays in the hands


def test_sil_passive_wrists_lift_off_their_stop(tmp_path):
    f = report.push_figures(_run("box_push_sil", tmp_path, "sil", duration=2.3), *PUSH)
    for w in ("left_wrist_x", "right_wrist_x"):
        pre, hi, lo = f["angles"][w]
        assert -45.0 < pre < -35.0
        assert hi > pre + 4.0


def test_heavy_virtual_box_sags_the_arms_more(tmp_path):
    heavy = report.sag(_run("box_heavy", tmp_path, "heavy", duration=1.0), 0.5, 1.0)
    real = report.sag(_run("box_heavy", tmp_path, "real",
                           "nodes.technique.params.virtual_objects[0].mass=0.5",
                           duration=1.0), 0.5, 1.0)
    for j in ("left_shoulder_x", "right_shoulder_x", "left_elbow_x", "right_elbow_x"):
        assert heavy[j] < real[j] - 2.0, (j, heavy[j], real[j])


def test_primary_box_carry_keeps_the_box_width(tmp_path):
    """The primary motion itself must not squeeze or stretch the rigid box (it did by 3 cm)."""
    t, names, q, m = report.load_run(_run("box_push_baseline", tmp_path, "w", duration=2.5))
    sep = report.hand_separation(names, m)
    assert np.ptp(sep) < 0.005


def test_sil_box_closes_the_loop_between_the_hands(tmp_path):
    """SIL's passive elbows and wrists hold the box: the closed loop keeps the hands the box's
    width apart (they separated 6.4 cm without it) and the passive elbows follow the lift."""
    npz = _run("box_push_sil", tmp_path, "loop", duration=2.3)
    f = report.push_figures(npz, *PUSH)
    assert f["sep_dev_cm"] < 2.0
    free = report.push_figures(_run("box_push_sil", tmp_path, "free",
                                    "nodes.technique.params.virtual_objects=[{name: box, links: [left_hand, "
                                    "right_hand], mass: 0.5, com: [0.0, 0.0, -0.08]}]",
                                    duration=2.3), *PUSH)
    assert free["sep_dev_cm"] > f["sep_dev_cm"]


def test_eigen_differs_from_ff_by_its_projection_alone(tmp_path):
    """Both designed graphs meet the push with both arms and hold the box. With F&F's gains and
    push scale, started at the primary pose, Eigen differs from F&F fed the nominal inverse
    dynamics (what the identity projection feeds forward) only by its projection: keeping every
    eigenvector gives that F&F run to the hundredth of a degree, keeping the designed split does
    not (a projection skipped, or applied to the push too, fails here). How much the projection
    changes on this motion is the report's figure (bench/box_push_report.py)."""
    ei = report.push_figures(_run("box_push_eigen", tmp_path, "eigen"), *PUSH)
    assert ei["left_arm"] > 1.0 and ei["right_arm"] > 1.0
    assert ei["sep_dev_cm"] < 2.0
    ff_params = yaml.safe_load((CONFIGS / "box_push_ff.yaml").read_text())["nodes"][
        "technique"]["params"]
    as_ff = ["nodes.technique.params.start=primary"] + [
        f"nodes.technique.params.{k}={json.dumps(ff_params[k])}"
        for k in ("kp", "kd", "external_scale") if k in ff_params]
    nominal = report.push_figures(_run("box_push_ff", tmp_path, "nominal",
                                       "nodes.technique.params.feedforward=nominal_id"), *PUSH)
    own = report.push_figures(_run("box_push_eigen", tmp_path, "own", *as_ff), *PUSH)
    full = report.push_figures(_run("box_push_eigen", tmp_path, "all", *as_ff,
                                    "nodes.technique.params.split=count",
                                    "nodes.technique.params.keep=16"), *PUSH)
    assert abs(full["arm_sum"] - nominal["arm_sum"]) < 0.01, (full["arm_sum"], nominal["arm_sum"])
    assert abs(full["torso"] - nominal["torso"]) < 0.01
    moved = max(abs(own["arm_sum"] - nominal["arm_sum"]), abs(own["torso"] - nominal["torso"]))
    assert moved > 0.02, (own, nominal)
