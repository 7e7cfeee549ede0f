"""Bag integrity: a bag says whether it holds every step (acm.expected_steps, acm.complete,
acm.missing; warnings of info/metrics), a storage error leaves a bag that salvage recovers up
to its last flush, and a damaged MCAP is refused by info/export and salvaged around the
damaged chunk(s). The recorder as a process (drain, exit 5, full disk) is in
tests/bag_tools/test_recorder_node.py.

The bags are written in-process with ``BagRecorder`` (a synthetic 10-s run: 8 lockstep
topics, 2001 steps, ~5 MB in 21 chunks), the full-disk one on a small tmpfs (root only).
"""

from __future__ import annotations

import json
import math
import random
import shutil
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Nodetype

from bag_tools.qos import make_qos
from bag_tools.recorder import BagRecorder
from tests.helpers import bag_custom, bag_tools, one_error_line, small_fs

STORE = get_typestore(Stores.ROS2_JAZZY)
DT_NS = 5_000_000  # 200 Hz
STEPS = 2001  # a 10-s run: exchange steps + 1
T0_NS = 1_700_000_000_000_000_000  # receive times: T0 + step * DT + topic index [µs]
CORNER_LABELS = ("fl", "fr", "rl", "rr")
TOPICS = {  # the lockstep topics of the graph, in publishing order
    "/clock": "rosgraph_msgs/msg/Clock",
    "/driver/front_steer_cmd": "sensor_msgs/msg/JointState",
    **{f"/corner/{c}/state": "sensor_msgs/msg/MultiDOFJointState" for c in CORNER_LABELS},
    "/vehicle/odom": "nav_msgs/msg/Odometry",
    "/vehicle/imu": "sensor_msgs/msg/Imu",
}
RUN_CUSTOM = {"scenario": "lane_change", "mu": "0.7", "speed": "25.0",
              "exchange_rate": "200.0", "controller": "none", "duration": "10.0"}
QOS = [make_qos(1, 1000, 1, 1, 0, 0, 1, 0, False)]  # keep-last 1000, reliable, transient local
_DTYPES = {name: getattr(np, name) for name in ("float64", "float32", "uint8", "int8", "uint16",
                                                 "int16", "uint32", "int32", "uint64", "int64")}


# --- synthetic messages and bags ----------------------------------------------------------------

def _value(node: int, desc: Any) -> Any:
    if node == Nodetype.BASE:
        kind = desc[0]
        return "" if kind == "string" else False if kind == "bool" else (
            0.0 if kind.startswith("float") else 0)
    if node == Nodetype.NAME:
        return blank(desc)
    (sub, sub_desc), n = desc
    n = n if node == Nodetype.ARRAY else 0
    if sub == Nodetype.BASE and sub_desc[0] in _DTYPES:
        return np.zeros(n, _DTYPES[sub_desc[0]])
    return [_value(sub, sub_desc) for _ in range(n)]


def blank(msgtype: str) -> Any:
    """A message of ``msgtype`` with every field zero / empty."""
    return STORE.types[msgtype](**{f: _value(*d) for f, d in STORE.fielddefs[msgtype][1]})


def _stamp(msg: Any, ns: int) -> None:
    msg.sec, msg.nanosec = divmod(ns, 1_000_000_000)


def step_messages(k: int) -> list[tuple[str, bytes]]:
    """(topic, CDR) of every lockstep topic at step k: a gentle weave at 25 m/s."""
    ns = k * DT_NS
    t = ns * 1e-9
    out: list[tuple[str, Any]] = []
    clock = blank("rosgraph_msgs/msg/Clock")
    _stamp(clock.clock, ns)
    out.append(("/clock", clock))
    steer = blank("sensor_msgs/msg/JointState")
    _stamp(steer.header.stamp, ns)
    steer.name = ["front_steer"]
    steer.position = np.array([0.02 * math.sin(t)])
    steer.velocity = np.array([0.02 * math.cos(t)])
    out.append(("/driver/front_steer_cmd", steer))
    for i, c in enumerate(CORNER_LABELS):
        corner = blank("sensor_msgs/msg/MultiDOFJointState")
        _stamp(corner.header.stamp, ns)
        corner.joint_names = [f"{c}_steer_joint"]
        transform, twist, wrench = (blank("geometry_msgs/msg/Transform"),
                                    blank("geometry_msgs/msg/Twist"),
                                    blank("geometry_msgs/msg/Wrench"))
        angle = 0.02 * math.sin(t) if i < 2 else 0.0
        transform.rotation.z, transform.rotation.w = math.sin(angle / 2), math.cos(angle / 2)
        wrench.force.y, wrench.force.z = 800.0 * math.sin(t), 3500.0
        corner.transforms, corner.twist, corner.wrench = [transform], [twist], [wrench]
        out.append((f"/corner/{c}/state", corner))
    odom = blank("nav_msgs/msg/Odometry")
    _stamp(odom.header.stamp, ns)
    odom.header.frame_id, odom.child_frame_id = "odom", "base_link"
    odom.pose.pose.position.x, odom.pose.pose.position.y = 25.0 * t, 0.1 * math.sin(t)
    odom.pose.pose.orientation.w = 1.0
    odom.twist.twist.linear.x, odom.twist.twist.angular.z = 25.0, 0.05 * math.sin(t)
    out.append(("/vehicle/odom", odom))
    imu = blank("sensor_msgs/msg/Imu")
    _stamp(imu.header.stamp, ns)
    imu.orientation.w, imu.angular_velocity.z = 1.0, 0.05 * math.sin(t)
    out.append(("/vehicle/imu", imu))
    return [(topic, bytes(STORE.serialize_cdr(msg, TOPICS[topic]))) for topic, msg in out]


def write_run_bag(path: Path, steps: int = STEPS, *, storage: str = "mcap",
                  drop_last: dict[str, int] | None = None, flush_every: int = 100,
                  custom: dict[str, str] | None = None, close: bool = True) -> BagRecorder:
    """A synthetic run's bag written as the recorder writes it (a batch per step, a flush
    every ``flush_every`` steps = one MCAP chunk); ``drop_last``: topic -> steps it lacks at
    the end; ``close=False`` leaves the writer open (the bag as a SIGKILL would leave it)."""
    bag = BagRecorder(path, storage, {**RUN_CUSTOM, **(custom or {})})
    for topic, msgtype in TOPICS.items():
        bag.add_topic(topic, msgtype, QOS)
    cut = {t: steps - n for t, n in (drop_last or {}).items()}
    for k in range(steps):
        batch = [(topic, T0_NS + k * DT_NS + i * 1000, data)
                 for i, (topic, data) in enumerate(step_messages(k)) if k < cut.get(topic, steps)]
        bag.write_batch(batch)
        if (k + 1) % flush_every == 0:
            bag.flush()
    bag.flush()
    if close:
        bag.close()
    return bag


def expectation(steps: int = STEPS) -> dict[str, str]:
    """The custom data a recorder with ``expected_steps`` writes at open."""
    return {"acm.expected_steps": str(steps), "acm.expected_topics": json.dumps(list(TOPICS))}


def bag_messages(bag: Path) -> dict[tuple[str, int], bytes]:
    """(topic, receive ns) -> CDR of every message, read with rosbags."""
    with Reader(bag) as reader:
        return {(conn.topic, t): bytes(raw) for conn, t, raw in reader.messages()}


@pytest.fixture(scope="module")
def run_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A complete synthetic 10-s run, MCAP, 21 chunks, no expectation recorded."""
    bag = tmp_path_factory.mktemp("run") / "bag"
    write_run_bag(bag)
    return bag


# --- (C) a damaged MCAP ---------------------------------------------------------------------------

def _chunks(mcap: Path) -> list[Any]:
    """The chunk indexes of an intact MCAP (mcap library: independent of bag_tools)."""
    from mcap.reader import make_reader

    with mcap.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    return sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)


def _damage(bag: Path, at: Callable[[list[Any], int], int], tmp: Path,
            no_crc: bool = False) -> tuple[Path, range]:
    """A copy of ``bag`` with 400 random bytes written at ``at(chunks, size)``; ``no_crc``:
    the CRC field of every chunk set to 0, as in bags of rosbags' own writer."""
    out = tmp / "damaged"
    shutil.copytree(bag, out)
    (mcap,) = out.glob("*.mcap")
    chunks = _chunks(mcap)
    offset = at(chunks, mcap.stat().st_size)
    rng = random.Random(offset)
    with mcap.open("r+b") as f:
        for chunk in chunks if no_crc else ():
            f.seek(chunk.chunk_start_offset + 9 + 24)  # opcode, length, times, size: the CRC
            f.write(bytes(4))
        f.seek(offset)
        f.write(bytes(rng.randrange(256) for _ in range(400)))
    return out, range(offset, offset + 400)


def _middle_of_the_middle_chunk(chunks: list[Any], size: int) -> int:
    chunk = next(c for c in chunks if c.chunk_start_offset + c.chunk_length > size // 2)
    return chunk.chunk_start_offset + chunk.chunk_length // 2


def _header_of_the_middle_chunk(chunks: list[Any], size: int) -> int:
    chunk = next(c for c in chunks if c.chunk_start_offset + c.chunk_length > size // 2)
    return chunk.chunk_start_offset + 3  # opcode intact, length and times garbage


@pytest.mark.parametrize(("where", "no_crc"), [(_middle_of_the_middle_chunk, False),
                                              (_middle_of_the_middle_chunk, True),
                                              (_header_of_the_middle_chunk, False)],
                         ids=["inside-a-chunk", "inside-a-chunk-without-crc", "chunk-header"])
@pytest.mark.slow
def test_damaged_mcap_is_refused_by_info_and_export_and_salvaged_around_the_chunk(
    run_bag: Path, tmp_path: Path, where: Callable[[list[Any], int], int], no_crc: bool,
) -> None:
    """400 random bytes in the middle of the 5-MB bag: in a chunk's records (with its CRC,
    or without one, as rosbags writes chunks: then the records themselves do not parse), or
    over a chunk's header (salvage then resynchronises at the next chunk)."""
    original = bag_messages(run_bag)
    (mcap,) = run_bag.glob("*.mcap")
    assert 4_500_000 < mcap.stat().st_size < 6_500_000 and len(original) == 8 * STEPS
    chunks = _chunks(mcap)
    assert len(chunks) >= 20
    damaged, region = _damage(run_bag, where, tmp_path, no_crc)
    hit = [c for c in chunks if c.chunk_start_offset < region.stop
           and region.start < c.chunk_start_offset + c.chunk_length]
    assert len(hit) == 1
    lost = {key for key in original
            if hit[0].message_start_time <= key[1] <= hit[0].message_end_time}
    assert 0 < len(lost) < len(original) // 10

    line = one_error_line(bag_tools("info", str(damaged)))
    assert "damaged" in line and f"bag-tools salvage {damaged}" in line
    proc = bag_tools("export", str(damaged), "--topics", "/vehicle/odom",
                   "--out", str(tmp_path / "odom.csv"))
    assert "salvage" in one_error_line(proc) and not (tmp_path / "odom.csv").exists()
    proc = bag_tools("export", str(damaged), "--topics", "/vehicle/odom", "/vehicle/imu",
                   "--out", "-")
    assert proc.returncode == 2 and proc.stdout == "" and "Traceback" not in proc.stderr

    proc = bag_tools("salvage", str(damaged), "--json")
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    salvaged = Path(report["output"])
    kept = bag_messages(salvaged)
    # Every message of every intact chunk, byte for byte; none of the damaged chunk.
    assert kept == {key: data for key, data in original.items() if key not in lost}
    assert report["message_count"] == len(original) - len(lost)
    assert report["lost_messages"] == len(lost) and report["lost_chunks"] == 1
    (d,) = report["damaged"]
    assert d["start"] <= region.start and region.stop <= d["end"]
    assert bag_custom(salvaged)["scenario"] == "lane_change"
    assert bag_tools("info", str(salvaged)).returncode == 0
    text = bag_tools("salvage", str(damaged), "--out", str(tmp_path / "again"))
    assert text.returncode == 0 and f"1 damaged chunk(s), {len(lost)} messages" in text.stdout


def test_damaged_mcap_of_a_killed_writer_counts_the_lost_chunk_from_its_index(
    tmp_path: Path,
) -> None:
    """No summary (writer killed) and a damaged chunk: salvage still skips just that chunk
    and counts its messages from the message index records that follow it."""
    live = write_run_bag(tmp_path / "live", 500, close=False)  # 5 chunks, never closed
    killed = tmp_path / "killed"
    shutil.copytree(live.path, killed)  # what a SIGKILL leaves: the flushed chunks
    (mcap,) = killed.glob("*.mcap")
    data = bytearray(mcap.read_bytes())
    at = len(data) // 2  # inside the third chunk
    data[at:at + 400] = bytes(400)
    mcap.write_bytes(bytes(data))
    proc = bag_tools("salvage", str(killed), "--json")
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    assert report["lost_chunks"] == 1 and report["lost_messages"] == 800  # 100 steps x 8
    assert report["message_count"] == 500 * 8 - 800
    assert set(report["counts"].values()) == {400}


# --- (A) completeness -------------------------------------------------------------------------

@pytest.mark.slow
def test_info_and_metrics_warn_about_an_incomplete_bag(run_bag: Path, tmp_path: Path) -> None:
    """The issue's bag: the last 91 steps of /clock, /vehicle/odom, /vehicle/imu missing."""
    short, full = tmp_path / "short", tmp_path / "full"
    write_run_bag(short, drop_last=dict.fromkeys(("/clock", "/vehicle/odom", "/vehicle/imu"),
                                                 91), custom=expectation())
    write_run_bag(full, custom=expectation())
    argvs = [(command, bag) for bag in (short, full, run_bag) for command in ("info", "metrics")]
    with ThreadPoolExecutor(4) as pool:  # 6 CLI runs of ~5 s each
        procs = dict(zip(argvs, pool.map(lambda a: bag_tools(a[0], str(a[1]), "--json"), argvs),
                         strict=True))
    out = {key: json.loads(proc.stdout) for key, proc in procs.items()
           if proc.returncode == 0}
    assert len(out) == len(argvs), {k: p.stderr for k, p in procs.items()}
    warning = (f"bag-tools: warning: {short} is incomplete: /clock 1910 of 2001, "
               f"/vehicle/imu 1910 of 2001, /vehicle/odom 1910 of 2001")
    missing = {"/clock": 91, "/vehicle/imu": 91, "/vehicle/odom": 91}
    for command in ("info", "metrics"):
        assert procs[command, short].stderr.splitlines() == [warning], command
        result = out[command, short]
        assert result["complete"] is False and result["missing"] == missing, command
        assert result["expected_steps"] == STEPS
        for bag, complete in ((full, True), (run_bag, None)):  # run_bag: no expectation
            assert procs[command, bag].stderr == "", (command, bag)
            assert out[command, bag]["complete"] is complete, (command, bag)
            assert out[command, bag]["missing"] == {}
    # The figures of an incomplete bag are those of the steps it holds, not the run's.
    assert out["metrics", short]["steps"] == 1909 and out["metrics", full]["steps"] == 2000
    proc = bag_tools("info", str(short))
    assert proc.stderr.splitlines() == [warning]
    assert "complete   no: /clock 1910 of 2001" in proc.stdout


@pytest.mark.slow
def test_bag_recorder_records_the_expectation_at_open_and_the_verdict_at_close(
    tmp_path: Path,
) -> None:
    from bag_tools.completeness import expected
    from bag_tools.scan import scan_mcap, scan_sqlite3

    want = expected(50, ["/clock", "/vehicle/odom"])
    for storage in ("mcap", "sqlite3"):
        bag = BagRecorder(tmp_path / f"{storage}_a", storage, {"scenario": "x"}, expected=want)
        bag.add_topic("/clock", TOPICS["/clock"], QOS)
        bag.add_topic("/vehicle/odom", TOPICS["/vehicle/odom"], QOS)
        msgs = [step_messages(k) for k in range(50)]
        bag.write_batch([(t, T0_NS + k, d) for k, m in enumerate(msgs) for t, d in m
                         if t == "/clock" or (t == "/vehicle/odom" and k < 47)])
        bag.flush()
        # At open already (a salvaged bag keeps it): the expectation, no verdict.
        (file,) = bag.path.glob("*.mcap" if storage == "mcap" else "*.db3")
        early = (scan_mcap(file) if storage == "mcap" else scan_sqlite3(file)).custom_data
        assert early["acm.expected_steps"] == "50" and "acm.complete" not in early
        assert json.loads(early["acm.expected_topics"]) == ["/clock", "/vehicle/odom"]
        bag.close()
        custom = bag_custom(bag.path)
        assert custom["acm.complete"] == "false", storage
        assert json.loads(custom["acm.missing"]) == {"/vehicle/odom": 3}
        # A rewrite (salvage) recomputes the verdict: the stale keys are not carried over.
        assert bag_tools("salvage", str(bag.path)).returncode == 0
        assert bag_custom(bag.path.with_name(bag.path.name + ".salvaged"))[
            "acm.complete"] == "false"
    ok = BagRecorder(tmp_path / "ok", "mcap", {}, expected=expected(1, ["/clock"]))
    ok.add_topic("/clock", TOPICS["/clock"], QOS)
    ok.write_batch([("/clock", T0_NS, step_messages(0)[0][1])])
    ok.close()
    custom = bag_custom(ok.path)
    assert custom["acm.complete"] == "true" and "acm.missing" not in custom


def test_salvage_recomputes_completeness_from_the_expected_steps(tmp_path: Path) -> None:
    """A recorder killed after 300 of 401 steps: its bag has only the expectation (written
    at open); salvage writes the verdict from what it recovered."""
    live = write_run_bag(tmp_path / "live", 300, custom=expectation(401), close=False)
    killed = tmp_path / "killed"
    shutil.copytree(live.path, killed)
    proc = bag_tools("salvage", str(killed), "--json")
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    assert report["complete"] is False and report["missing"] == dict.fromkeys(TOPICS, 101)
    custom = bag_custom(Path(report["output"]))
    assert custom["acm.complete"] == "false" and custom["acm.expected_steps"] == "401"
    assert json.loads(custom["acm.missing"]) == dict.fromkeys(TOPICS, 101)
    proc = bag_tools("info", report["output"])
    assert proc.returncode == 0 and "/clock 300 of 401" in proc.stderr


# --- (B) storage errors ---------------------------------------------------------------------


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_storage_error_abandons_the_bag_at_its_last_flush(tmp_path: Path, storage: str) -> None:
    """In-process, on a real full file system: BagRecorder raises BagWriteError (one line,
    the file, the OS error) and leaves a bag that salvage recovers up to the last flush."""
    from bag_tools.recorder import BagWriteError

    with small_fs(tmp_path / "disk", "1536k") as mounted:
        if not mounted:
            pytest.skip("cannot mount a tmpfs here (not root)")
        bag = BagRecorder(tmp_path / "disk" / "bag", storage, RUN_CUSTOM)
        for topic, msgtype in TOPICS.items():
            bag.add_topic(topic, msgtype, QOS)
        error = None
        for k in range(2000):
            try:
                bag.write_batch([(t, T0_NS + k * DT_NS + i, d)
                                 for i, (t, d) in enumerate(step_messages(k))])
                if k % 50 == 49:
                    bag.flush()
            except BagWriteError as exc:
                error = str(exc)
                break
        assert error is not None and "\n" not in error
        assert str(bag.file) in error and ("full" in error or "No space" in error), error
        with pytest.raises(BagWriteError):
            bag.write_batch([("/clock", T0_NS, step_messages(0)[0][1])])
        bag.close()  # after a failure: nothing more is written, no error
        assert not (bag.path / "metadata.yaml").exists()
        flushed = bag.flushed
        proc = bag_tools("salvage", str(bag.path), "--out", str(tmp_path / "salvaged"),
                       "--json")
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["message_count"] >= flushed > 0
