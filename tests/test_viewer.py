"""secact view: the replay is served on 127.0.0.1, headless Chromium draws the robot (measured
orange, simulated blue) from the served page alone, and --export writes an animation.

The browser test is skipped (with the reason) where Chromium or viser is missing; CI installs
Debian's ``chromium``.
"""
from __future__ import annotations

import os
import re
import socket
import subprocess
import sys
import time

import numpy as np
import pytest

from conftest import CONFIGS, REPO, UDPM_URL, record_short_run, run_cli

viser = pytest.importorskip("viser", reason="secact view needs viser: pip install -e '.[view]'")


@pytest.fixture(scope="module")
def log(tmp_path_factory):
    """A short tennis run with SIL: measured and simulated states both in the log."""
    return record_short_run(tmp_path_factory.mktemp("view"), "tennis_sil", 0.3)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _serve(log, port, *extra):
    """Start ``secact view`` on ``log`` (or a list of logs) in a subprocess and wait for its
    URL line."""
    logs = [str(x) for x in log] if isinstance(log, (list, tuple)) else [str(log)]
    proc = subprocess.Popen([sys.executable, "-m", "secact", "view", *logs, "--port", str(port),
                             "--exit-after", "90", *extra], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, cwd=REPO)
    deadline = time.monotonic() + 30
    lines = []
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        lines.append(line)
        if line.startswith("secact view: http://"):
            return proc, line.split()[2]
    proc.kill()
    raise AssertionError("secact view did not start:\n" + "".join(lines))


def _robot_pixels(img):
    """Pixels in the measured (orange) and simulated (blue) colours in the 3-D canvas, leaving
    out viser's panel (right: it shows the colour legend) and its notification (top left: an
    orange bar saying WebGL runs in software)."""
    h, w, _ = img.shape
    mask = np.ones((h, w), bool)
    mask[:170, :340] = False
    mask[:, w - 350:] = False
    R, G, B = img[..., 0], img[..., 1], img[..., 2]
    orange = (R > 170) & (G > 60) & (G < 170) & (B < 100) & (R - B > 100) & mask
    blue = (B > 150) & (B - R > 70) & (B - G > 20) & mask
    return int(orange.sum()), int(blue.sum())


def _enough(orange, blue):
    return orange > 3000 and blue > 800


def test_bad_input(tmp_path):
    r = run_cli("view", str(tmp_path / "nope.lcmlog"))
    assert r.code == 2 and "file not found" in r.err
    r = run_cli("view", str(CONFIGS / "hold_push.yaml"), "--follow")
    assert r.code == 2 and "--follow needs a bus" in r.err


def test_server_binds_loopback_only(log):
    port = _free_port()
    proc, url = _serve(log, port)
    try:
        assert url == f"http://127.0.0.1:{port}/"
        import urllib.request
        with urllib.request.urlopen(url, timeout=10) as resp:
            page = resp.read().decode()
        assert "<html" in page.lower()
        # Nothing listens on another address of this machine.
        import shutil
        out = subprocess.run(["ss", "-ltnH", f"sport = :{port}"], capture_output=True,
                             text=True) if shutil.which("ss") else None
        if out is not None and out.returncode == 0:
            addrs = {ln.split()[3].rsplit(":", 1)[0] for ln in out.stdout.splitlines() if ln}
            assert addrs == {"127.0.0.1"}, addrs
    finally:
        proc.terminate()
        proc.wait(10)


@pytest.mark.skipif(__import__("shutil").which("chromium") is None,
                    reason="chromium is not installed (apt-get install chromium); CI installs it")
def test_chromium_draws_both_robots(log, tmp_path):
    from browser import Browser, rgb
    port = _free_port()
    proc, url = _serve(log, port, "--time", "0.25")
    try:
        with Browser(url, 900, 620) as b:
            # viser fades the scene in: wait until both robots are drawn in full colour (the
            # solid orange torso alone is some 10^4 pixels at this size).
            png, ok = b.wait_for(lambda p: _enough(*_robot_pixels(rgb(p))), timeout=40)
            (tmp_path / "view.png").write_bytes(png)
            orange, blue = _robot_pixels(rgb(png))
            print(f"robot pixels: {orange} orange (measured), {blue} blue (simulated)")
            assert ok, f"robot not drawn: {orange} orange, {blue} blue pixels (see {tmp_path})"
            # The client came from the package: every request went to the local server.
            outside = [u for u in b.requests
                       if not u.startswith(("http://127.0.0.1", "ws://127.0.0.1", "data:",
                                            "blob:", "about:"))]
            assert not outside, outside
    finally:
        proc.terminate()
        proc.wait(10)


def test_export_gif(log, tmp_path):
    pytest.importorskip("imageio")
    out = tmp_path / "replay.gif"
    r = run_cli("view", str(log), "--export", str(out), "--fps", "10")
    assert r.code == 0, r.err
    import imageio.v3 as iio
    frames = iio.imread(out, index=None)
    assert frames.shape[0] == 3  # ticks 0..299: t = 0, 0.1, 0.2 s at 10 fps
    assert "(3 frames at 10 per second, at real speed)" in r.out
    # Orange (measured) and blue (simulated) both in the first frame.
    f = frames[0][..., :3].astype(int)
    R, B = f[..., 0], f[..., 2]
    assert ((R - B > 100) & (R > 170)).sum() > 50 and ((B - R > 70) & (B > 150)).sum() > 50
    r = run_cli("view", str(log), "--export", str(tmp_path / "x.avi"))
    assert r.code == 2 and ".gif or .mp4" in r.err


def test_a_gif_longer_than_its_frame_cap_says_it_plays_fast(log, tmp_path, monkeypatch):
    """A GIF is held whole in memory, so a long run is sampled into at most GIF_MAX_FRAMES
    frames; it then plays faster than real time, and the command says so (a 60 s run had
    played 3x fast without a word). An MP4 is written frame by frame and never capped."""
    pytest.importorskip("imageio")
    import imageio.v3 as iio
    from secact.plugins.viewer import export
    monkeypatch.setattr(export, "GIF_MAX_FRAMES", 2)
    out = tmp_path / "replay.gif"
    r = run_cli("view", str(log), "--export", str(out), "--fps", "10")
    assert r.code == 0, r.err
    assert iio.imread(out, index=None).shape[0] == 2
    assert "2 frames at 10 per second: the 0.3 s run plays 3.0x faster than real time" in r.out
    assert not list(tmp_path.glob(".*part*"))          # written beside, then moved onto it
    pytest.importorskip("imageio_ffmpeg")
    r = run_cli("view", str(log), "--export", str(tmp_path / "replay.mp4"), "--fps", "10",
                "--size", "320x240")
    assert r.code == 0 and "(3 frames at 10 per second, at real speed)" in r.out, r.out + r.err


def test_follow_draws_a_live_run(tmp_path):
    """--follow on a log of the graph (for its channels, prefix and robot) picks up a realtime
    run of that graph on udpm, and says how many samples it drew."""
    prefix = f"test_view_{os.getpid()}/"
    ref = tmp_path / "ref.lcmlog"
    sets = ["--set", f"channel_prefix={prefix}"]
    r = run_cli("run", str(CONFIGS / "hold_push.yaml"), "--duration", "0.05", "--record",
                str(ref), "--no-progress", *sets)
    assert r.code == 0, r.err
    proc, url = _serve(ref, _free_port(), "--follow", "--bus", UDPM_URL)
    try:
        r = run_cli("run", str(CONFIGS / "hold_push.yaml"), "--bus", UDPM_URL, "--mode",
                    "realtime", "--duration", "0.6", "--no-record", "--no-progress", *sets)
        assert r.code == 0, r.err
        proc.terminate()  # SIGTERM: the viewer prints what it followed and exits
        out, _ = proc.communicate(timeout=15)
    finally:
        if proc.poll() is None:
            proc.kill()
    m = re.search(r"measured: (\d+) samples, last tick (\d+)", out)
    assert m, out
    assert int(m.group(1)) > 100 and int(m.group(2)) > 300, out
    # It drew frames, far fewer than it received samples (the newest one per frame).
    d = re.search(r"drew (\d+) frames", out)
    assert d and 2 <= int(d.group(1)) < int(m.group(1)) / 3, out


@pytest.mark.parametrize("args, said", [
    (["--port", "99999"], "--port 99999: expected a port number 1..65535"),
    (["--speed", "9"], "--speed 9: expected a playback speed 0.05..4"),
    (["--fps", "-5", "--export", "x.gif"], "--fps -5: expected frames per second"),
    (["--exit-after", "nan"], "--exit-after nan: expected seconds"),
    (["--filmstrip", "x.png", "--times", "0.1,100"], "--times: 100 s is not a time of the run"),
    (["--filmstrip", "x.png", "--camera", "45,nan"], "--camera: camera '45,nan': expected"),
])
def test_number_options_no_view_can_use_are_refused(log, tmp_path, args, said):
    """A port out of range had hung the viewer for good (its --exit-after ignored), a speed
    off the slider ended in a traceback, --times 100 drew a 0.3 s run "at t = 100 s"."""
    args = [str(tmp_path / a) if a.endswith((".gif", ".png")) else a for a in args]
    r = run_cli("view", str(log), *args)
    assert r.code == 2 and said in r.err, r.err
    assert list(tmp_path.iterdir()) == []


def test_a_robot_that_is_not_the_log_s_is_refused(log, tmp_path, caplog):
    """It had been drawn frozen at 0 in every frame, exit 0."""
    other = tmp_path / "other.yaml"
    other.write_text((CONFIGS / "robots" / "simon.yaml").read_text().replace(
        "torso_yaw", "waist_yaw"))
    r = run_cli("view", str(log), "--robot", str(other), "--filmstrip", str(tmp_path / "s.png"))
    assert r.code == 0, r.err
    assert "lacks joint(s) waist_yaw of robot" in caplog.text and "drawn at 0" in caplog.text
    tiny = tmp_path / "tiny.yaml"
    tiny.write_text("name: tiny\nlinks:\n  base: {}\n  a: {mass: 1, com: [0, 0, -0.1], "
                    "inertia: [0.01, 0.01, 0.01]}\njoints:\n  hinge: {type: revolute, parent: "
                    "base, child: a, axis: [0, 1, 0], limits: {lower: -1, upper: 1}}\n")
    r = run_cli("view", str(log), "--robot", str(tiny), "--filmstrip", str(tmp_path / "t.png"))
    assert r.code == 2 and "has none of robot 'tiny''s joints" in r.err, r.err
    assert not (tmp_path / "t.png").exists()


def test_default_filmstrip_frames_are_over_the_motion_not_the_whole_log():
    """A 60 s log whose swing took its first 4 s had been shown at 0, 12, ..., 60 s: the
    robot at rest in every frame."""
    from secact.plugins.viewer.filmstrip import SETTLE_S, default_times
    t = np.arange(60000) / 1000.0
    qd = np.where(t < 3.7, 1.0, 0.0)[:, None] * np.ones((1, 3))

    class Series:
        fields = {"qd": qd}

        def t(self, rate):
            return t

        def __len__(self):
            return len(t)
    primary = Series()

    class Run:
        rate_hz = 1000.0

        def first(self, role):
            return primary if role == "primary" else None
    times, marks = default_times(60.0, [Run()])
    assert times[0] == 0.0 and times[-1] == pytest.approx(3.7 + SETTLE_S, abs=2e-3)
    assert len(times) == 6 and not marks
    assert default_times(60.0, [])[0][-1] == 60.0   # nothing known of the motion: the log
