"""secact view with the robot as its URDF shows it, several runs side by side, filmstrips and
video export.

The robot of these tests is written here: a URDF whose base carries an STL box (a
``package://`` path, a named green material, a scale) and whose arm carries a URDF cylinder and,
on a fixed child link, a DAE sphere with a magenta material of its own, all meshes made with
trimesh in the test. Headless Chromium draws it from the served page (skipped with the reason
where Chromium is missing); the screenshot is compared against the same robot drawn with
capsules.
"""
from __future__ import annotations

import io
import re
import shutil

import numpy as np
import pytest

from conftest import CONFIGS, run_cli

trimesh = pytest.importorskip("trimesh")

LINK = ('<inertial><origin xyz="0 0 {c}"/><mass value="{m}"/><inertia ixx="0.01" iyy="0.01" '
        'izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>')


def _urdf(base_mesh="package://meshbot/meshes/base.stl", hand_mesh="meshes/hand.dae", extra=""):
    return f"""<robot name="meshbot">
 <material name="green"><color rgba="0.1 0.8 0.1 1"/></material>
 <link name="base">{LINK.format(c=0, m=2)}
  <visual><origin xyz="0.3 0 0.15"/><geometry><mesh filename="{base_mesh}" scale="0.5 0.5 0.5"/>
  </geometry><material name="green"/></visual></link>
 <link name="arm">{LINK.format(c=0.25, m=1)}
  <visual><origin xyz="0 0 0.25"/><geometry><cylinder radius="0.03" length="0.5"/></geometry>
  </visual></link>
 <link name="hand"><visual><geometry><mesh filename="{hand_mesh}"/></geometry></visual>{extra}
 </link>
 <joint name="j1" type="revolute"><parent link="base"/><child link="arm"/><origin xyz="0 0 0.3"/>
  <axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="10" velocity="2"/></joint>
 <joint name="fix" type="fixed"><parent link="arm"/><child link="hand"/><origin xyz="0 0 0.5"/>
 </joint>
</robot>
"""


@pytest.fixture(scope="module")
def meshbot(tmp_path_factory):
    """The test robot in a directory named after its package (how ``package://`` finds it)."""
    d = tmp_path_factory.mktemp("robots") / "meshbot"
    (d / "meshes").mkdir(parents=True)
    trimesh.creation.box(extents=[0.6, 0.6, 0.6]).export(d / "meshes" / "base.stl")
    s = trimesh.creation.icosphere(subdivisions=3, radius=0.15)
    s.visual.face_colors = [200, 40, 200, 255]
    (d / "meshes" / "hand.dae").write_bytes(trimesh.exchange.dae.export_collada(s))
    path = d / "meshbot.urdf"
    path.write_text(_urdf())
    return path


def test_visuals_placed_scaled_and_coloured(meshbot):
    from secact.model import load_robot
    from secact.plugins.viewer.meshes import robot_parts
    model = load_robot(meshbot)
    parts = {p.name: p for p in robot_parts(model)}
    assert set(parts) == {"package://meshbot/meshes/base.stl", "cylinder", "meshes/hand.dae"}
    box, cyl, hand = (parts[k] for k in ("package://meshbot/meshes/base.stl", "cylinder",
                                         "meshes/hand.dae"))
    # STL: scale 0.5 of a 0.6 m box, at its visual origin, in the named material's colour.
    assert np.allclose(np.ptp(box.vertices, axis=0), 0.3)
    assert np.allclose(box.vertices.mean(axis=0), [0.3, 0, 0.15], atol=1e-9)
    assert box.rgba == pytest.approx((0.1, 0.8, 0.1, 1.0))
    # DAE on a fixed link merged into the arm: moved by the fixed joint, its own colour.
    assert hand.body == "arm"
    assert np.allclose(hand.vertices.mean(axis=0), [0, 0, 0.5], atol=1e-3)
    assert hand.rgba[:3] == pytest.approx((200 / 255, 40 / 255, 200 / 255), abs=0.01)
    assert cyl.rgba is None and np.isclose(np.ptp(cyl.vertices[:, 2]), 0.5)
    # Capsules on request, and for a robot without visuals.
    assert {p.source for p in robot_parts(model, "capsules")} == {"capsule"}
    simon = load_robot(CONFIGS / "robots" / "simon.yaml")
    assert {p.source for p in robot_parts(simon)} == {"capsule"}


def test_package_paths_resolve_the_usual_ways(tmp_path, monkeypatch):
    from secact.model.visuals import resolve_mesh
    share = tmp_path / "ws" / "share" / "robot_description" / "meshes"
    share.mkdir(parents=True)
    (share / "a.stl").write_text("solid a\nendsolid a\n")
    urdf = tmp_path / "elsewhere" / "r.urdf"
    urdf.parent.mkdir()
    name = "package://robot_description/meshes/a.stl"
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    assert resolve_mesh(name, str(urdf)) is None
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(tmp_path / "ws"))
    assert resolve_mesh(name, str(urdf)) == str(share / "a.stl")
    monkeypatch.delenv("AMENT_PREFIX_PATH")
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(tmp_path / "ws" / "share"))
    assert resolve_mesh(name, str(urdf)) == str(share / "a.stl")


def test_missing_meshes_give_one_warning(meshbot, tmp_path):
    bad = meshbot.parent / "missing.urdf"
    bad.write_text(_urdf(hand_mesh="meshes/gone.dae", extra='<visual><origin xyz="0 0 0.2"/>'
                         '<geometry><mesh filename="package://meshbot/meshes/gone.stl"/>'
                         "</geometry></visual>"))
    out = tmp_path / "m.gif"
    r = run_cli("view", str(bad), "--export", str(out))
    assert r.code == 0, r.err
    warnings = [ln for ln in r.err.splitlines() if "warning" in ln]
    assert len(warnings) == 1, r.err
    assert "2 visual mesh(es)" in warnings[0] and "gone.dae" in warnings[0] \
        and "gone.stl" in warnings[0]
    assert out.is_file()
    # A body whose every mesh is missing gets its capsule; the others keep their visuals.
    from secact.model import load_robot
    from secact.plugins.viewer.meshes import robot_parts
    nobase = meshbot.parent / "nobase.urdf"
    nobase.write_text(_urdf(base_mesh="package://meshbot/meshes/nothere.stl"))
    got = []
    parts = robot_parts(load_robot(nobase), warn=got.append)
    assert len(got) == 1 and "nothere.stl" in got[0]
    assert {(p.body, p.source) for p in parts} == {("base", "capsule"), ("arm", "visual")}


def _green(img):
    R, G, B = img[..., 0], img[..., 1], img[..., 2]
    return (G > 120) & (G - R > 60) & (G - B > 60)


def _magenta(img):
    R, G, B = img[..., 0], img[..., 1], img[..., 2]
    return (R > 120) & (B > 120) & (R - G > 70) & (B - G > 70)


def _rgb(png: bytes):
    from PIL import Image
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)


def _canvas(img):
    """The 3-D canvas without viser's panel (right) and notification (top left)."""
    out = img.copy()
    out[:170, :340] = 255
    out[:, -350:] = 255
    return out


@pytest.mark.skipif(shutil.which("chromium") is None,
                    reason="chromium is not installed (apt-get install chromium); CI installs it")
def test_chromium_draws_the_meshes(meshbot, tmp_path):
    pytest.importorskip("viser")
    from browser import Browser
    from test_viewer import _free_port, _serve
    shots = {}
    for geometry in ("visual", "capsules"):
        proc, url = _serve(meshbot, _free_port(), "--geometry", geometry)
        try:
            with Browser(url, 900, 620, timeout=60) as b:
                if geometry == "visual":  # both meshes in their colours: the scene is in
                    ok = lambda p: (_green(_canvas(_rgb(p))).sum() > 3000 and  # noqa: E731
                                    _magenta(_canvas(_rgb(p))).sum() > 800)
                else:  # the capsules (orange, no colours of their own)
                    ok = lambda p: (((lambda i: (i[..., 0] - i[..., 2] > 100) &  # noqa: E731
                                      (i[..., 0] > 170))(_canvas(_rgb(p)))).sum() > 3000)
                png, drawn = b.wait_for(ok, timeout=40)
                (tmp_path / f"{geometry}.png").write_bytes(png)
                assert drawn, f"{geometry} not drawn (see {tmp_path})"
                shots[geometry] = _canvas(_rgb(png))
        finally:
            proc.terminate()
            proc.wait(10)
    mesh, caps = shots["visual"], shots["capsules"]
    where = _green(mesh) | _magenta(mesh)
    print(f"mesh pixels: {int(_green(mesh).sum())} green (STL), {int(_magenta(mesh).sum())} "
          f"magenta (DAE)")
    # Where the meshes are, the capsule drawing shows something else.
    assert not (_green(caps) | _magenta(caps)).any()
    assert np.abs(mesh - caps)[where].sum(axis=-1).mean() > 100


@pytest.fixture(scope="module")
def two_logs(tmp_path_factory):
    """Short tennis runs of two techniques."""
    d = tmp_path_factory.mktemp("two")
    out = []
    for g in ("baseline", "ff"):
        path = d / f"tennis_{g}.lcmlog"
        r = run_cli("run", str(CONFIGS / f"tennis_{g}.yaml"), "--duration", "0.3", "--record",
                    str(path), "--no-progress", "--set", f"nodes.log.params.path={d / g}.npz")
        assert r.code == 0, r.err
        out.append(path)
    return out


def _run_pixels(frame):
    """(x centre of run 1's blue, of run 2's orange, their counts) in a rendered frame."""
    f = frame[..., :3].astype(int)
    R, G, B = f[..., 0], f[..., 1], f[..., 2]
    blue = (B - R > 60) & (B > 100)
    orange = (R - B > 100) & (R > 150) & (G > 40)
    xs = np.arange(f.shape[1])[None, :]
    cx = lambda m: float((xs * m).sum() / max(m.sum(), 1))  # noqa: E731
    return cx(blue), cx(orange), int(blue.sum()), int(orange.sum())


def test_side_by_side_export(two_logs, tmp_path):
    import imageio.v3 as iio
    cx = {}
    for layout in ("row", "overlay"):
        out = tmp_path / f"{layout}.gif"
        r = run_cli("view", *map(str, two_logs), "--export", str(out), "--fps", "10",
                    "--layout", layout, "--camera", "front")
        assert r.code == 0, r.err
        frames = iio.imread(out, index=None)
        assert frames.shape[0] == 3
        b, o, nb, no = _run_pixels(frames[0])
        assert nb > 500 and no > 500, (nb, no)
        cx[layout] = abs(b - o)
    # In a row the two robots stand apart; overlaid they share a spot.
    assert cx["row"] > 100 and cx["overlay"] < 30, cx


def test_export_mp4_has_time_stamped_frames(two_logs, tmp_path):
    import imageio.v3 as iio
    pytest.importorskip("imageio_ffmpeg")
    out = tmp_path / "replay.mp4"
    r = run_cli("view", str(two_logs[1]), "--export", str(out), "--fps", "10", "--size",
                "320x240", "--camera", "side")
    assert r.code == 0, r.err
    frames = iio.imread(out, index=None, plugin="FFMPEG")
    assert frames.shape == (3, 240, 320, 3)
    # The time stamp (bottom left) changes from frame to frame.
    stamp = frames[:, -30:, :120].astype(int)
    assert np.abs(stamp[1] - stamp[0]).max() > 60
    r = run_cli("view", str(two_logs[1]), "--export", str(out), "--camera", "behind")
    assert r.code == 2 and "--camera" in r.err and "AZIM,ELEV" in r.err


def test_filmstrip_at_chosen_times(two_logs, tmp_path):
    from PIL import Image
    from secact.plugins.viewer.filmstrip import PANEL
    out = tmp_path / "strip.png"
    r = run_cli("view", *map(str, two_logs), "--filmstrip", str(out), "--times", "0.05,0.25")
    assert r.code == 0, r.err
    img = np.asarray(Image.open(out).convert("RGB"))
    assert img.shape[1] == 150 + 2 * PANEL[0] and img.shape[0] > 2 * PANEL[1]
    top, bottom = img[: img.shape[0] // 2], img[img.shape[0] // 2:]
    assert _run_pixels(top)[2] > 200 and _run_pixels(bottom)[3] > 200
    r = run_cli("view", str(two_logs[0]), "--filmstrip", str(out), "--times", "a,b")
    assert r.code == 2 and "--times" in r.err


def test_report_has_filmstrips(two_logs, tmp_path):
    from PIL import Image
    import base64
    out = tmp_path / "r.html"
    r = run_cli("report", *map(str, two_logs), "-o", str(out))
    assert r.code == 0, r.err
    page = out.read_text()
    assert "<h2>Filmstrip" in page
    m = re.search(r'class="plot filmstrip" alt="filmstrip" src="data:image/png;base64,([^"]+)"',
                  page)
    assert m, "no filmstrip image in the report"
    img = np.asarray(Image.open(io.BytesIO(base64.b64decode(m.group(1)))).convert("RGB"))
    # One row per run, each in its run's colour.
    half = img.shape[0] // 2
    assert _run_pixels(img[:half])[2] > 200 and _run_pixels(img[half:])[3] > 200


@pytest.mark.skipif(shutil.which("chromium") is None,
                    reason="chromium is not installed (apt-get install chromium); CI installs it")
def test_chromium_side_by_side(two_logs, tmp_path):
    """Two logs in one scene: each run in its own colour, standing apart, one time slider."""
    pytest.importorskip("viser")
    from browser import Browser
    from test_viewer import _free_port, _serve
    proc, url = _serve(two_logs, _free_port(), "--time", "0.2")
    try:
        with Browser(url, 900, 620, timeout=60) as b:
            ok = lambda p: min(_run_pixels(_canvas(_rgb(p)))[2:]) > 2000  # noqa: E731
            png, drawn = b.wait_for(ok, timeout=40)
            (tmp_path / "side.png").write_bytes(png)
            bx, ox, nb, no = _run_pixels(_canvas(_rgb(png)))
            assert drawn, f"not both runs drawn: {nb} blue, {no} orange pixels (see {tmp_path})"
            assert abs(bx - ox) > 80, (bx, ox)
    finally:
        proc.terminate()
        proc.wait(10)


def test_filmstrip_times_include_the_push(tmp_path):
    """Default filmstrip times: evenly over the motion, plus the push's start and peak from the
    log's ground truth (an even time too close to a push time gives way)."""
    from secact.plugins.report.logdata import load_log
    from secact.plugins.viewer.filmstrip import default_times, push_times
    log = tmp_path / "hold_push.lcmlog"
    r = run_cli("run", str(CONFIGS / "hold_push.yaml"), "--record", str(log), "--no-progress")
    assert r.code == 0, r.err
    run = load_log(log)
    truth = run.first("push_truth")
    force = np.linalg.norm(truth.fields["force"], axis=1)
    start = float(truth.t(run.rate_hz)[np.flatnonzero(force > 0)[0]])
    push = push_times(run)
    assert push[0] == pytest.approx(start) and push[1] > start
    times, marks = default_times(2.0, [run], n=6)
    assert marks == {round(p, 3) for p in push} and marks <= set(times)
    even = [t for t in times if t not in marks]
    assert times == sorted(times) and len(even) >= 4
    assert all(abs(t - p) > 2.0 / 5 / 3 for t in even for p in push), (times, push)
    # Without a push: the even times alone.
    assert default_times(2.0, [], n=5) == ([0.0, 0.5, 1.0, 1.5, 2.0], set())


def test_a_collada_unit_is_applied(meshbot, tmp_path):
    """A DAE modelled in mm (``<unit meter="0.001"/>``, as CAD exporters write it) had been
    drawn 1000x too large: a 60 mm hand 60 m wide, hiding the robot."""
    from secact.model import load_robot
    from secact.plugins.viewer.meshes import robot_parts
    d = meshbot.parent
    box = trimesh.creation.box(extents=[60.0, 80.0, 60.0])
    dae = trimesh.exchange.dae.export_collada(box).decode()
    dae = dae.replace("<up_axis>", '<unit meter="0.001" name="millimeter"/>\n    <up_axis>', 1)
    assert 'meter="0.001"' in dae
    (d / "meshes" / "hand_mm.dae").write_text(dae)
    urdf = d / "mm.urdf"
    urdf.write_text(_urdf(hand_mesh="meshes/hand_mm.dae"))
    hand = {p.name: p for p in robot_parts(load_robot(urdf))}["meshes/hand_mm.dae"]
    assert np.allclose(np.ptp(hand.vertices, axis=0), [0.06, 0.08, 0.06], atol=1e-9)


def test_a_robot_file_naming_its_urdf_by_package_draws_its_meshes(meshbot, tmp_path,
                                                                  monkeypatch):
    """``urdf: package://...`` (the form docs/your_robot.md shows) had been joined onto the
    robot file's folder as a plain path: capsules, and no word."""
    from secact.model import load_robot
    from secact.plugins.viewer.meshes import robot_parts
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(meshbot.parent.parent))
    robot = tmp_path / "elsewhere" / "meshbot.yaml"
    robot.parent.mkdir()
    robot.write_text("urdf: package://meshbot/meshbot.urdf\n")
    parts = robot_parts(load_robot(robot))
    assert {p.source for p in parts} == {"visual"}
    assert "package://meshbot/meshes/base.stl" in {p.name for p in parts}


def test_a_decimated_mesh_is_kept_for_the_next_command(tmp_path, monkeypatch):
    """A CAD-sized part had been decimated again (4-12 s) on every view and report."""
    from secact.plugins.viewer import meshes
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    m = trimesh.creation.icosphere(subdivisions=5)
    v, f = np.asarray(m.vertices), np.asarray(m.faces)
    first = meshes.decimate(v, f, 1000)
    assert len(first[1]) <= 1000 and len(list((tmp_path / "secact" / "meshes").iterdir())) == 1
    monkeypatch.setattr(meshes, "_decimate", lambda *a: pytest.fail("decimated again"))
    again = meshes.decimate(v, f, 1000)
    assert np.array_equal(first[0], again[0]) and np.array_equal(first[1], again[1])
    with pytest.raises(pytest.fail.Exception):
        meshes.decimate(v, f, 999)   # another budget is another mesh
