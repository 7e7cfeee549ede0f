"""No run may be silently wrong: isolation, determinism, faults the car survives.

Each test runs real graphs (`acm-sim run` in a subprocess, real node processes over DDS).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from acm_vehicle_model.results import RunResult
from acm_vehicle_sim.engine.inprocess import simulate
from acm_vehicle_sim.graph.dds import DOMAIN_LOCK_DIR, SAFE_DDS_ENV, domain_id, shm_cleaned
from acm_vehicle_sim.graph.run import run_graph
from tests.helpers import acm_sim, assert_bag_sane, run_options

pytestmark = pytest.mark.graph  # starts ROS nodes (tests/README.md)


def start_acm_sim(*argv: str) -> subprocess.Popen[str]:
    return subprocess.Popen(["acm-sim", *argv], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def run_domain(proc: subprocess.Popen[str]) -> tuple[int, Path]:
    """The domain id and run directory a starting `acm-sim run` printed."""
    line = wait_for_line(proc, "logs in", 30)
    domain = int(line.split("ROS_DOMAIN_ID=")[1].split()[0])
    return domain, Path(line.split("logs in ")[1].strip())


@contextlib.contextmanager
def stock_node(domain: int, body: str, seconds: float) -> Iterator[subprocess.Popen[str]]:
    """A stock rclpy process on ``domain`` (default enclave: not part of any run), killed on
    exit (and the shared memory it leaves removed)."""
    env = {**os.environ, **SAFE_DDS_ENV, "ROS_DOMAIN_ID": str(domain)}
    env.pop("ACM_SIM_RUN", None)
    code = textwrap.dedent(f"""
        import time, rclpy
        from rclpy.node import Node
        from rclpy.qos import QoSProfile
        rclpy.init()
        node = Node("intruder")
        {textwrap.indent(textwrap.dedent(body), "        ").strip()}
        end = time.monotonic() + {seconds}
        while time.monotonic() < end and rclpy.ok():
            step()
            rclpy.spin_once(node, timeout_sec=0.02)
        """)
    with shm_cleaned():
        proc = subprocess.Popen([sys.executable, "-c", code], env=env, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True)
        try:
            yield proc
        finally:
            proc.kill()
            proc.wait()


def stop_run(run: subprocess.Popen[str]) -> None:
    """End a run the way a user does (Ctrl-C: it stops its nodes and cleans up)."""
    if run.poll() is None:
        run.send_signal(signal.SIGINT)
        try:
            run.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            run.kill()
            run.communicate()


def wait_for_line(proc: subprocess.Popen[str], needle: str, timeout: float) -> str:
    """Read ``proc``'s stderr until a line contains ``needle``; that line."""
    assert proc.stderr is not None
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = proc.stderr.readline()
        if needle in line:
            return line
        if not line and proc.poll() is not None:
            break
    raise AssertionError(f"{needle!r} not seen")


def wait_until_stepping(proc: subprocess.Popen[str], timeout: float = 90) -> int:
    """Until the run's chassis has published step 0 (its log says so); the run's domain."""
    domain, run_dir = run_domain(proc)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        log = run_dir / "chassis.log"
        if log.exists() and "started:" in log.read_text(errors="replace"):
            return domain
        time.sleep(0.1)
    raise AssertionError("the run did not start")


# --- 1. domain cross-talk ---------------------------------------------------------------------

def test_an_explicit_domain_another_run_holds_is_refused_before_any_node_starts(
        tmp_path: Path) -> None:
    with domain_id() as held:
        t0 = time.monotonic()
        proc = acm_sim("run", "straight", "--duration", "1", "--domain-id", str(held),
                       "--out", str(tmp_path))
        assert proc.returncode == 6, proc.stderr
        assert time.monotonic() - t0 < 10.0
        assert f"ROS_DOMAIN_ID {held} is held by another acm-sim run" in proc.stderr
        assert len(proc.stderr.strip().splitlines()) == 1
        assert not (tmp_path / "runs").exists()  # nothing started, nothing written
    assert (DOMAIN_LOCK_DIR / f"{held}.lock").exists()


def test_a_foreign_publisher_on_a_lockstep_topic_stops_the_run_a_viewer_does_not(
        tmp_path: Path) -> None:
    run = start_acm_sim("run", "lane_change", "--duration", "4", "--rtf", "1", "--no-bag",
                        "--json", "--out", str(tmp_path / "a"))
    try:
        domain = wait_until_stepping(run)
        with stock_node(domain, """
                from nav_msgs.msg import Odometry
                seen = []
                node.create_subscription(Odometry, "/vehicle/odom", seen.append, 10)
                def step():
                    pass
                """, 60):
            out, err = run.communicate(timeout=60)
    finally:
        stop_run(run)
    assert run.returncode == 0, err  # subscribers from outside are welcome
    options = run_options("lane_change", "--duration", "4", out=tmp_path)
    assert json.loads(out)["digest"] == simulate(options.config).digest

    run = start_acm_sim("run", "lane_change", "--duration", "10", "--rtf", "1", "--no-bag",
                        "--out", str(tmp_path / "b"))
    try:
        domain = wait_until_stepping(run)
        time.sleep(1.0)
        with stock_node(domain, """
                from sensor_msgs.msg import JointState
                pub = node.create_publisher(JointState, "/driver/front_steer_cmd", 10)
                def step():
                    pub.publish(JointState(name=["front_steer"], position=[0.1]))
                """, 30):
            _, err = run.communicate(timeout=60)
    finally:
        stop_run(run)
    assert run.returncode == 6, err
    assert "'/intruder' (enclave '/') on /driver/front_steer_cmd" in err


# --- 2. results independent of load and of wall time -------------------------------------------

def test_a_scripted_swap_lands_on_its_step_with_one_digest(tmp_path: Path) -> None:
    argv = ["lane_change", "--mu", "0.07", "--controller", "p", "--swap-at", "4:lqg",
            "--duration", "5"]
    expected = simulate(run_options(*argv, out=tmp_path).config).digest
    for i in range(2):
        proc = acm_sim("run", *argv, "--no-bag", "--json", "--out", str(tmp_path / str(i)))
        assert proc.returncode == 0, proc.stderr
        s = json.loads(proc.stdout)
        assert s["digest"] == expected, i
        assert s["events"][0]["sim_time_s"] == 4.0 and s["events"][0]["step"] == 800
        assert s["wall_clock_fallbacks"] == {"count": 0, "first": []}


# --- 5-7. faults the car survives ---------------------------------------------------------------

def _kill(node: str, domain: int) -> None:
    """SIGKILL every process of ``node`` on ``domain`` (the ROS wheels' launcher and its
    Python), as anyone with a shell could — no other run's process."""
    victims = []
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            argv = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
            environ = Path(f"/proc/{pid}/environ").read_bytes().split(b"\0")
        except OSError:
            continue
        if f"__node:={node}".encode() in argv and \
                f"ROS_DOMAIN_ID={domain}".encode() in environ:
            victims.append(int(pid))
    assert victims, f"no process of {node} on domain {domain}"
    for pid in victims:
        os.kill(pid, signal.SIGKILL)


@pytest.mark.parametrize("victim", ["yaw_lqg", "recorder"])
def test_an_unscripted_kill_of_the_controller_or_the_recorder_degrades_but_finishes(
        victim: str, tmp_path: Path) -> None:
    run = start_acm_sim("run", "lane_change", "--mu", "0.07", "--controller", "lqg", "--rtf",
                        "2", "--duration", "6", "--json", "--out", str(tmp_path))
    try:
        domain = wait_until_stepping(run)
        time.sleep(1.5)  # 3 s of driving
        _kill(victim, domain)
        out, err = run.communicate(timeout=120)
    finally:
        stop_run(run)
    assert run.returncode == 5, err
    assert "not reproducible" in err
    s = json.loads(out)
    assert s["steps"] == 1200  # the drive went on to the end
    kinds = {(e["node"], e["kind"]) for e in s["wall_clock_fallbacks"]["first"]}
    assert (victim, "node_died") in kinds, kinds
    if victim == "yaw_lqg":
        assert ("corner_rl", "command_timeout") in kinds
    else:
        assert ("recorder", "bag_salvaged") in kinds
    run_dir = next((tmp_path / "runs").iterdir())
    assert assert_bag_sane(run_dir / "bag") > 1000  # salvaged in place, or complete


def _takeover(result: RunResult, kill_step: int) -> tuple[int, np.ndarray]:
    """The new controller's first command step (the first after the silence the kill left)
    and its commands from there on."""
    cmds = result.command_series()
    gaps = np.flatnonzero(np.diff(cmds[:, 0]) > 1)
    # the kill lands once /clock shows kill_step, published after the rear corners answered
    # step kill_step - 1, which waited for the command of step kill_step - 2
    assert len(gaps) == 1 and cmds[gaps[0], 0] >= kill_step - 2, cmds[gaps, 0]
    new = cmds[gaps[0] + 1:]
    return int(new[0, 0]), new[:, 1]


def test_a_controller_started_into_a_running_graph_takes_over_bumplessly(
        tmp_path: Path) -> None:
    """Killed at 2 s: the rear corners go to neutral after one command timeout; a new LQG
    started at 2.5 s joins the lockstep and takes over bumplessly (the issue's 3 s / 4 s,
    measured in the README, leave less of the manoeuvre for it when the machine is slow to
    start a process), and steers better than nobody (the same kill without it; after, not
    beside it: a second graph's load once delayed the new process's start past the run's
    end)."""
    base = ["lane_change", "--mu", "0.07", "--controller", "lqg", "--kill-at", "2", "--rtf",
            "1", "--duration", "8"]
    joined = run_graph(run_options(*base, "--start-at", "2.5:lqg", out=tmp_path / "joined"))
    killed = run_graph(run_options(*base, "--no-bag", out=tmp_path / "killed")).summarize()
    first, commands = _takeover(joined, 400)
    t = joined.column("t")
    rear = 0.5 * (joined.column("rl_steer_angle") + joined.column("rr_steer_angle"))
    assert np.max(np.abs(rear[t < 2.0])) > 1e-4  # LQG steers before the kill (≈ 3e-4 rad)
    neutral = np.flatnonzero((t > 2.0) & (np.abs(rear) < 1e-7))
    assert len(neutral) > 20 and t[neutral[0]] < 2.3  # one command timeout + the decay
    assert t[first] > t[neutral[0]]
    jumps = np.abs(np.diff(np.concatenate([[rear[first]], commands[:11]])))
    assert math.degrees(float(np.max(jumps))) <= 0.05, np.degrees(jumps)
    s = joined.summarize()
    assert s["rear_steer_peak_deg"] <= 0.5
    assert s["yaw_rate_error_rms_deg_s"] < killed["yaw_rate_error_rms_deg_s"]
    assert all(e["scripted"] for e in s["wall_clock_fallbacks"]["first"])
    run_dir = next((tmp_path / "joined" / "runs").iterdir())
    assert "joined the lockstep at step" in (run_dir / "yaw_lqg.2.log").read_text()
    corner_log = (run_dir / "corner_rl.log").read_text()
    assert "rear to neutral" in corner_log
    assert "commands from the yaw controller again" in corner_log
    assert joined.bag is not None and assert_bag_sane(joined.bag) > 10_000


def test_swap_controller_without_a_standby_fails_at_once_with_a_hint(tmp_path: Path) -> None:
    """A controller the run did not start is refused at once with the hint; a standby with
    no controller active before it: the rear corners hold neutral (nominal) and wait for
    commands only once the swapped-in controller sends them."""
    # 10 s at real time: three swap-controller processes (start-up, discovery, lifecycle
    # calls: ≈ 1.5 s each, ≈ 4 s on a loaded machine) all find the run still going.
    run = start_acm_sim("run", "lane_change", "--mu", "0.07", "--duration", "10", "--rtf",
                        "1", "--no-bag", "--standby", "lqg", "--json", "--out", str(tmp_path))
    try:
        domain = wait_until_stepping(run)
        t0 = time.monotonic()
        absent = acm_sim("swap-controller", "p", "--domain-id", str(domain), timeout=60)
        assert time.monotonic() - t0 < 8.0  # not the 11 s of waiting for a node
        assert absent.returncode == 2
        assert "no standby yaw_p" in absent.stderr and "--standby p" in absent.stderr
        swap = acm_sim("swap-controller", "lqg", "--domain-id", str(domain), timeout=60)
        assert swap.returncode == 0, swap.stderr
        assert "swapped none -> yaw_lqg" in swap.stdout
        again = acm_sim("swap-controller", "lqg", "--domain-id", str(domain), timeout=60)
        assert "yaw_lqg is already active" in again.stdout
        out, err = run.communicate(timeout=60)
    finally:
        stop_run(run)
    assert run.returncode == 0, err
    s = json.loads(out)
    assert s["wall_clock_fallbacks"]["count"] == 0 and s["rear_steer_peak_deg"] > 0.01
