"""The recorder as a process: it drains until every expected step is in (else exit 5), and a
bag path it cannot write or a disk that fills ends it with one line and a salvageable bag
(exit 2); a recorder that lags at the end of a run still gets every step (the chassis waits
for it). Real recorder processes fed by a small rclpy publisher or by a real graph, the
full-disk ones on a small tmpfs (root) or else under RLIMIT_FSIZE."""

from __future__ import annotations

import contextlib
import json
import os
import resource
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from acm_vehicle_sim.graph.dds import domain_id, ros_environment, shm_cleaned
from acm_vehicle_sim.graph.launcher import Graph, NodeSpec
from acm_vehicle_sim.graph.run import run_graph
from tests.helpers import acm_sim, bag_custom, bag_tools, one_error_line, run_options, small_fs

pytestmark = pytest.mark.graph  # starts ROS nodes (tests/README.md)

STORE = get_typestore(Stores.ROS2_JAZZY)
DT_NS = 5_000_000  # 200 Hz


PUBLISHER = r'''
"""Fake chassis: /clock + /vehicle/odom, one message each per step, reliable transient-local."""
import sys, time
import rclpy
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock

steps, pause_at, pause_s, readers, period = (int(sys.argv[1]), int(sys.argv[2]),
                                              float(sys.argv[3]), int(sys.argv[4]),
                                              float(sys.argv[5]))
rclpy.init()
node = rclpy.create_node("fake_chassis")
qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                 reliability=ReliabilityPolicy.RELIABLE,
                 durability=DurabilityPolicy.TRANSIENT_LOCAL)
pubs = [node.create_publisher(Clock, "/clock", qos),
        node.create_publisher(Odometry, "/vehicle/odom", qos)]
deadline = time.monotonic() + 60
while any(p.get_subscription_count() < readers for p in pubs):
    if time.monotonic() > deadline:
        sys.exit("the recorders never subscribed")
    time.sleep(0.02)
time.sleep(0.3)  # the recorders' discovery also sees the publishers
print("MATCHED", flush=True)
for k in range(steps):
    if k == pause_at:
        for p in pubs:
            p.wait_for_all_acked(Duration(seconds=10))
        print("PAUSE", flush=True)
        time.sleep(pause_s)
    ns = k * 5_000_000
    clock = Clock()
    clock.clock.sec, clock.clock.nanosec = divmod(ns, 1_000_000_000)
    odom = Odometry()
    odom.header.stamp = clock.clock
    odom.child_frame_id = "base_link"
    odom.pose.pose.position.x = 25.0 * ns * 1e-9
    pubs[0].publish(clock)
    pubs[1].publish(odom)
    if period:
        time.sleep(period)
for p in pubs:
    p.wait_for_all_acked(Duration(seconds=10))
print("DONE", flush=True)
time.sleep(120)  # keep the history until the test ends us
'''


@contextlib.contextmanager
def ros_domain() -> Iterator[dict[str, str]]:
    """A domain of its own; the shared memory its killed processes leave is removed."""
    with domain_id() as domain, shm_cleaned():
        yield ros_environment(domain)


def start(argv: list[str], env: dict[str, str], log: Path,
          fsize_limit: int | None = None) -> subprocess.Popen[bytes]:
    """A process in its own session, output to ``log``; ``fsize_limit``: RLIMIT_FSIZE (with
    SIGXFSZ ignored, a write past it fails with EFBIG)."""
    def limit() -> None:
        if fsize_limit is not None:
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
            resource.setrlimit(resource.RLIMIT_FSIZE, (fsize_limit, fsize_limit))
    with log.open("wb") as out:
        return subprocess.Popen(argv, stdout=out, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, env=env, start_new_session=True,
                                preexec_fn=limit if fsize_limit is not None else None)


def recorder_argv(name: str, bag: Path, **params: object) -> list[str]:
    return NodeSpec(name, "bag_tools", "recorder", {
        "bag_path": str(bag), "flush_period": 0.2, "contract_topics": False,
        "discovery_period": 0.05, **params}).argv()


def publisher(tmp: Path, env: dict[str, str], steps: int, readers: int, pause_at: int = -1,
              pause_s: float = 0.0, period: float = 0.0) -> subprocess.Popen[str]:
    script = tmp / "fake_chassis.py"
    script.write_text(PUBLISHER)
    return subprocess.Popen([sys.executable, str(script), str(steps), str(pause_at),
                             str(pause_s), str(readers), str(period)], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)


def wait_line(proc: subprocess.Popen[str], word: str, timeout: float = 90) -> None:
    assert proc.stdout is not None
    deadline = time.monotonic() + timeout
    seen = []
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        seen.append(line)
        if line.strip() == word:
            return
    raise AssertionError(f"no {word!r} from the publisher: {''.join(seen)}")


def stop(procs: list[subprocess.Popen[Any]]) -> None:
    for p in procs:
        if p.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(p.pid, signal.SIGKILL)
        p.wait(10)


def clock_steps(bag: Path) -> list[int]:
    with Reader(bag) as reader:
        conns = [c for c in reader.connections if c.topic == "/clock"]
        out = []
        for conn, _, raw in reader.messages(connections=conns):
            clock = STORE.deserialize_cdr(raw, conn.msgtype).clock
            out.append(round((clock.sec * 1_000_000_000 + clock.nanosec) / DT_NS))
    return out


def test_recorder_drains_until_every_expected_topic_is_complete_else_exits_5(
    tmp_path: Path,
) -> None:
    """The publisher pauses 2 s at step 200 (a loaded machine: the last steps arrive late)
    and the recorders are stopped during the pause. ``exact`` (expected 400) keeps draining
    until it has all 400 and closes at once: exit 0, acm.complete true; ``over`` (expected
    450: the run had fewer) drains until drain_timeout and exits 5 saying what is missing;
    ``unknown`` (no expectation) closes after drain_idle, as before: exit 0, no verdict."""
    topics = ["/clock", "/vehicle/odom"]
    bags = {name: tmp_path / name for name in ("exact", "over", "unknown")}
    params: dict[str, dict[str, object]] = {
        "exact": {"expected_steps": 400, "expected_topics": topics},
        "over": {"expected_steps": 450, "expected_topics": topics},
        "unknown": {},
    }
    with ros_domain() as env:
        recorders = {name: start(recorder_argv(f"rec_{name}", bag, drain_timeout=6.0,
                                               **params[name]), env, tmp_path / f"{name}.log")
                     for name, bag in bags.items()}
        pub = publisher(tmp_path, env, 400, len(recorders), pause_at=200, pause_s=2.0)
        try:
            wait_line(pub, "PAUSE")
            time.sleep(0.3)
            t0 = time.monotonic()
            for p in recorders.values():
                os.killpg(p.pid, signal.SIGINT)
            ended: dict[str, float] = {}
            while len(ended) < len(recorders) and time.monotonic() - t0 < 30:
                for name, p in recorders.items():
                    if name not in ended and p.poll() is not None:
                        ended[name] = time.monotonic() - t0
                time.sleep(0.02)
        finally:
            stop([pub, *recorders.values()])
    logs = {name: (tmp_path / f"{name}.log").read_text() for name in bags}
    for log in logs.values():
        assert "Traceback" not in log, log
    rc = {name: p.returncode for name, p in recorders.items()}
    assert rc == {"exact": 0, "over": 5, "unknown": 0}, logs
    assert 1.5 < ended["exact"] < 5.0, ended  # after the pause, well before the timeout
    assert ended["over"] >= 5.9, ended
    assert clock_steps(bags["exact"]) == list(range(400))
    exact, over, unknown = (bag_custom(bags[n]) for n in ("exact", "over", "unknown"))
    assert exact["acm.expected_steps"] == "400" and exact["acm.complete"] == "true"
    assert over["acm.complete"] == "false"
    assert json.loads(over["acm.missing"]) == {"/clock": 50, "/vehicle/odom": 50}
    assert [line for line in logs["over"].splitlines() if "incomplete" in line] == [
        "recorder: incomplete: /clock has 400 of 450 messages",
        "recorder: incomplete: /vehicle/odom has 400 of 450 messages"]
    assert "acm.complete" not in unknown and len(clock_steps(bags["unknown"])) == 200
    proc = bag_tools("info", str(bags["over"]))
    assert proc.returncode == 0 and proc.stderr.startswith(
        f"bag-tools: warning: {bags['over']} is incomplete: /clock 400 of 450")


def test_recorder_refuses_a_bag_path_it_cannot_write_with_one_line(tmp_path: Path) -> None:
    (tmp_path / "file").write_text("not a directory")
    cases = [(tmp_path / "file" / "bag", "Not a directory")]
    with contextlib.ExitStack() as stack, ros_domain() as env:
        if stack.enter_context(small_fs(tmp_path / "ro", "4m", read_only=True)):
            cases.append((tmp_path / "ro" / "bag", "Read-only file system"))
        if stack.enter_context(small_fs(tmp_path / "tiny", "256k")):
            cases.append((tmp_path / "tiny" / "bag", "MB free"))
        procs = [(start(recorder_argv(f"rec{i}", bag), env, tmp_path / f"rec{i}.log"), bag,
                  message) for i, (bag, message) in enumerate(cases)]
        try:
            for p, _, _ in procs:
                p.wait(60)
        finally:
            stop([p for p, _, _ in procs])
    assert len(cases) == 3 or os.geteuid() != 0
    for i, (p, bag, message) in enumerate(procs):
        log = (tmp_path / f"rec{i}.log").read_text()
        errors = [line for line in log.splitlines() if "error" in line.lower()]
        assert p.returncode == 2 and "Traceback" not in log, log
        assert len(errors) == 1 and message in errors[0] and str(bag.parent) in errors[0], log


def test_full_disk_mid_run_stops_the_recorder_with_one_line_and_a_salvageable_bag(
    tmp_path: Path,
) -> None:
    """The bag's file system fills up mid-run (a 1.5 MiB tmpfs, or else RLIMIT_FSIZE): the
    recorder says so in one line naming the file, exits 2 without a traceback, and salvage
    recovers at least what it had flushed, from step 0 on without a gap."""
    with small_fs(tmp_path / "disk", "1536k") as mounted, ros_domain() as env:
        bag = (tmp_path / "disk" / "bag")
        rec = start(recorder_argv("rec_full", bag), env, tmp_path / "rec.log",
                    None if mounted else 1_500_000)
        pub = publisher(tmp_path, env, 4000, 1, period=0.0005)  # ~3.3 MB at ~1500 steps/s
        try:
            rec.wait(90)
        finally:
            stop([pub, rec])
        log = (tmp_path / "rec.log").read_text()
        assert rec.returncode == 2 and "Traceback" not in log, log
        (line,) = [line for line in log.splitlines() if "error" in line.lower()]
        reason = "No space left on device" if mounted else "File too large"
        assert line.startswith("recorder: error: cannot write ") and reason in line, line
        assert f"{bag}/bag.mcap" in line and f"bag-tools salvage {bag}" in line, line
        flushed = int(line.split(" messages of the last flush")[0].rsplit(" ", 1)[1])
        assert flushed > 0
        assert one_error_line(bag_tools("info", str(bag)))  # no metadata.yaml: points to salvage
        out = tmp_path / "salvaged"  # the full disk has no room for BAG.salvaged
        proc = bag_tools("salvage", str(bag), "--out", str(out), "--json")
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    assert flushed <= report["message_count"] < 8000
    steps = clock_steps(out)
    assert steps == list(range(len(steps))) and len(steps) >= flushed // 2 - 1


def test_a_disk_that_fills_during_a_run_ends_it_with_one_line_and_a_salvageable_bag(
        tmp_path: Path) -> None:
    from bag_tools.salvage import salvage

    with small_fs(tmp_path / "disk", "1536k") as mounted:
        if not mounted:
            pytest.skip("this process may not mount a tmpfs")
        bag = tmp_path / "disk" / "bag"
        proc = acm_sim("run", "lane_change", "--bag", str(bag), "--out", str(tmp_path / "out"),
                       timeout=300)
        assert proc.returncode == 2, proc.stderr
        lines = proc.stderr.strip().splitlines()
        assert lines[-1].startswith("acm-sim: error: the recorder stopped (its bag cannot be "
                                    "written)"), lines[-1]
        assert "No space left on device" in lines[-1] and "Traceback" not in proc.stderr
        report = salvage(bag, out=tmp_path / "salvaged")
        assert sum(report.counts.values()) > 1000  # what it had flushed


def test_a_recorder_that_lags_at_the_end_of_a_run_still_gets_every_step(tmp_path: Path) -> None:
    """The recorder's process is stopped (SIGSTOP: a loaded machine that does not schedule it)
    from 0.4 s of sim time before the end of a paced run until 1 s after the chassis has
    finished. The chassis, the first node to exit, waits until the recorder has acknowledged
    everything it published, and the other nodes are stopped only after it: the bag holds
    every step. (Before, the chassis exited ~0.2 s after its last step and the recorder lost
    the last steps of /clock and /vehicle/*, which no writer was left to repair.)"""
    duration = 2.0
    options = run_options(f"lane_change:duration={duration}", "--rtf", "1", out=tmp_path)
    stopped: list[int] = []  # the recorder's process group, once stopped
    resumed = threading.Event()

    def text(graph: Graph, name: str) -> str:
        return graph.find(name).log_path.read_text(encoding="utf-8", errors="replace")

    def resume_after_done(graph: Graph, pgid: int) -> None:
        deadline = time.monotonic() + 60
        while "\ndone steps=" not in text(graph, "chassis") and time.monotonic() < deadline:
            time.sleep(0.01)
        time.sleep(1.0)  # the chassis exits within ~0.2 s if it does not wait
        with contextlib.suppress(ProcessLookupError):
            os.killpg(pgid, signal.SIGCONT)
        resumed.set()

    started_at: list[float] = []

    def monitor(graph: Graph) -> None:
        if stopped:
            return
        if not started_at:
            if "started:" in text(graph, "chassis"):
                started_at.append(time.monotonic())
            return
        if time.monotonic() - started_at[0] >= duration - 0.4:  # --rtf 1: wall = sim time
            pgid = graph.find("recorder").popen.pid  # its own session: pid = group id
            os.killpg(pgid, signal.SIGSTOP)
            stopped.append(pgid)
            threading.Thread(target=resume_after_done, args=(graph, pgid), daemon=True).start()

    try:
        result = run_graph(options, monitor=monitor)
    finally:
        for pgid in stopped:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(pgid, signal.SIGCONT)
    assert stopped and resumed.wait(10)
    assert result.bag is not None
    assert result.fallbacks == [], result.fallbacks
    custom = bag_custom(result.bag)
    assert custom["acm.complete"] == "true", custom.get("acm.missing")
    steps = round(duration * options.config.params.simulation.exchange_rate)
    assert clock_steps(result.bag) == list(range(steps + 1))
