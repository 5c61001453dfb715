"""The recorder writes what lcm.EventLog writes, byte for byte, from a thread; a failed write
ends the run with a fault naming the file."""
from __future__ import annotations

import random
from pathlib import Path

import lcm
import pytest

from secact.graph import load_graph
from secact.host import Host
from secact.recorder import LogRecorder
from secact.scheduler import Runner, RuntimeFault

ROOT = Path(__file__).resolve().parents[1]
DEMO = ROOT / "configs" / "demo_pipeline.yaml"


def test_log_is_byte_identical_to_lcm_eventlog_and_reads_back(tmp_path):
    rng = random.Random(3)
    events = [(rng.randrange(0, 2**62), rng.choice(["A", "ROBOT_STATE", "ü/ß", "x" * 200]),
               bytes(rng.randrange(256) for _ in range(rng.randrange(0, 3000))))
              for _ in range(500)]
    ref = lcm.EventLog(str(tmp_path / "ref.lcmlog"), "w", overwrite=True)
    rec = LogRecorder(tmp_path / "ours.lcmlog")
    for i, (t, ch, data) in enumerate(events):
        ref.write_event(t, ch, data)
        rec.write_event(t, ch, data)
        if i % 7 == 0:
            rec.end_tick()
    ref.close()
    rec.close()
    ours = (tmp_path / "ours.lcmlog").read_bytes()
    assert ours == (tmp_path / "ref.lcmlog").read_bytes()
    back = [(e.timestamp, e.channel, e.data) for e in
            lcm.EventLog(str(tmp_path / "ours.lcmlog"), "r")]
    assert back == events


def test_tap_stamps_events_with_the_utime_set_on_the_recorder(tmp_path):
    """The bus tap (``tap``) writes what ``write_event`` writes, at the recorder's ``utime``
    as it is when the message is published (also for a channel's first event)."""
    rng = random.Random(4)
    events = [(rng.randrange(0, 2**62), rng.choice(["A", "ROBOT_STATE", "ü/ß"]),
               bytes(rng.randrange(256) for _ in range(rng.randrange(0, 300))))
              for _ in range(200)]
    ref = LogRecorder(tmp_path / "ref.lcmlog")
    rec = LogRecorder(tmp_path / "tap.lcmlog")
    for t, ch, data in events:
        ref.write_event(t, ch, data)
        rec.utime = t
        rec.tap(ch, data)
    ref.close()
    rec.close()
    assert (tmp_path / "tap.lcmlog").read_bytes() == (tmp_path / "ref.lcmlog").read_bytes()
    back = [(e.timestamp, e.channel, e.data) for e in
            lcm.EventLog(str(tmp_path / "tap.lcmlog"), "r")]
    assert back == events


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs /dev/full")
def test_a_failed_write_is_a_fault_naming_the_file():
    reg = Host().registry
    graph = load_graph(DEMO, reg, sets=["duration=0.3"])
    with pytest.raises(RuntimeFault, match="recording to /dev/full failed"):
        Runner(graph, reg, record="/dev/full").run()


def test_a_run_on_the_clock_keeps_an_earlier_recording_a_lockstep_run_remakes_it(tmp_path):
    """A realtime recording (a robot's run) cannot be made again: a second run to the same
    path moves the first aside, unchanged and named in the summary (the LCM log and the npz
    sink's file); a lockstep log is made again byte for byte, so it is simply written anew."""
    registry = Host().registry
    log = tmp_path / "run.lcmlog"
    npz = tmp_path / "sink" / "run.npz"
    sets = ["duration=0.1", f"nodes.sink.params.path={npz}"]
    graph = load_graph(DEMO, registry, sets=sets)
    first = Runner(graph, registry, record=str(log)).run()
    assert first.record_kept is None
    before = log.read_bytes()
    again = Runner(graph, registry, record=str(log)).run()
    assert again.record_kept is None and log.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.lcmlog", "sink"]
    assert [p.name for p in npz.parent.iterdir()] == ["run.npz"]
    realtime = load_graph(DEMO, registry, sets=[*sets, "clock.mode=realtime"])
    kept = []
    for _ in range(2):
        res = Runner(realtime, registry, record=str(log)).run()
        kept.append(res.record_kept)
        assert res.record_kept and f"kept as {res.record_kept}" in res.format()
    assert Path(kept[0]).read_bytes() == before       # the lockstep log, moved aside whole
    assert Path(kept[1]).exists() and kept[0] != kept[1] and log.exists()
    assert len(list(tmp_path.iterdir())) == 4              # the log, two kept, the sink folder
    kept_npz = sorted(p.name for p in npz.parent.iterdir())   # the npz sink's file likewise
    assert len(kept_npz) == 3 and "run.npz" in kept_npz
    assert "the earlier file there kept as" in res.format()


def test_a_part_of_a_split_lockstep_graph_keeps_an_earlier_recording(tmp_path):
    """One part of a graph split over processes needs its peers to start: when they never came,
    the part's 1 kB log had replaced the whole run's log at its path. The earlier log is kept."""
    import os
    registry = Host().registry
    log = tmp_path / "run.lcmlog"
    graph = load_graph(DEMO, registry, sets=["duration=0.1",
                                             f"nodes.sink.params.path={tmp_path}/a.npz"])
    Runner(graph, registry, record=str(log)).run()
    whole = log.read_bytes()
    part = load_graph(DEMO, registry, sets=[
        "duration=0.1", "clock.timeout_s=0.5", f"channel_prefix=keep{os.getpid()}/",
        f"nodes.sink.params.path={tmp_path}/b.npz"])
    runner = Runner(part, registry, only=["sink"], record=str(log),
                    bus_url="udpm://239.255.76.67:7667?ttl=0")
    with pytest.raises(RuntimeFault, match="other processes of this graph to start"):
        runner.run()
    kept = [p for p in tmp_path.glob("run.*.lcmlog")]
    assert len(kept) == 1 and kept[0].read_bytes() == whole


def test_a_run_on_the_clock_writes_to_a_device_or_fifo_as_it_is(tmp_path):
    """Only a regular file is kept aside: recording to /dev/null (or a FIFO a reader drains)
    in realtime must not move the device (it did: /dev/null became /dev/null.<time>)."""
    import os
    import stat
    from secact.recorder import keep_earlier_recording
    assert keep_earlier_recording(Path("/dev/null")) is None
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    assert keep_earlier_recording(fifo) is None and stat.S_ISFIFO(os.stat(fifo).st_mode)
    target = tmp_path / "real.lcmlog"
    target.write_bytes(b"x")
    link = tmp_path / "link.lcmlog"
    link.symlink_to(target)
    assert keep_earlier_recording(link) is None and target.read_bytes() == b"x"
    registry = Host().registry
    graph = load_graph(DEMO, registry, sets=["duration=0.05", "clock.mode=realtime",
                                             "nodes.sink.params.path=/dev/null"])
    res = Runner(graph, registry, record="/dev/null").run()
    assert res.record_kept is None and stat.S_ISCHR(os.stat("/dev/null").st_mode)


def test_a_log_that_would_not_fit_its_disk_is_said_after_a_second(tmp_path):
    """A day-long run recording ~5 kB a tick was started on a disk that could hold a fraction
    of its log, without a word (it would end as a fault when the disk filled). After a
    second's worth of ticks the recorder projects the log's size against the disk's free
    space; one that fits is not said."""
    import shutil
    rec = LogRecorder(tmp_path / "r.lcmlog")
    try:
        for k in range(1000):
            rec.utime = k
            rec.tap("CH", bytes(5000))
            rec.end_tick()
        per_tick = (rec.bytes_out + len(rec._pending)) / 1000
        free = shutil.disk_usage(tmp_path).free
        assert rec.room_warning(1000, 2000) is None
        too_long = int(2 * free / per_tick)
        said = rec.room_warning(1000, too_long)
        assert said is not None and said.startswith(f"recording to {tmp_path / 'r.lcmlog'}: at "
                                                    f"5.0 kB a tick the log would take ")
        fills = int(said.split("it fills at about tick ")[1].split()[0])
        assert abs(fills - (1000 + free / per_tick)) < 0.01 * too_long
    finally:
        rec.close()
