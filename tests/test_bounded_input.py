"""Bounded input: every absurd argument is one line and exit 2, before anything starts; ROS
users' integers are numbers; clean-up and idle exits as documented."""

from __future__ import annotations

import signal
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import rclpy

from acm_vehicle_model import contract
from acm_vehicle_model.params import ParameterError, load
from acm_vehicle_sim.graph_run import run_graph
from acm_vehicle_sim.launcher import (
    SHM_DIR,
    _shm_in_use,
    domain_id,
    resolve_executable,
    ros_environment,
    shm_cleaned,
)
from acm_vehicle_sim.run_options import check_run_length

from .conftest import run_options


def acm_sim(*argv: str, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    return subprocess.run(["acm-sim", *argv], capture_output=True, text=True, timeout=timeout)


def refused(proc: subprocess.CompletedProcess[str], *needles: str) -> None:
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("acm-sim: error: "), proc.stderr
    for needle in needles:
        assert needle in lines[0], lines[0]


@pytest.mark.parametrize(("argv", "needle"), [
    (["--duration", "1e7"], "limited to"),
    (["--duration", "1e308"], "limited to"),
    (["--duration", "1e-9"], "shorter than one exchange step"),
    (["--gyro-noise", "nan"], "--gyro-noise"),
    (["--seed", "-1"], "--seed"),
    (["--fault", "2:rl:offset:1e308"], "exceeds the actuator's range"),
    (["--swap-at", "30:lqg"], "after the end of the run"),
])
def test_absurd_numbers_are_refused_in_one_line(argv: list[str], needle: str) -> None:
    t0 = time.monotonic()
    refused(acm_sim("simulate", "lane_change", *argv), needle)
    assert time.monotonic() - t0 < 30  # refused up front, not after 24 GB of series


@pytest.mark.parametrize(("argv", "needle"), [
    (["--timeout", "-1"], "--timeout"),
    (["--timeout", "nan"], "--timeout"),
    (["--domain-id", "-1"], "--domain-id"),
    (["--domain-id", "500"], "--domain-id"),
    (["--kill-at", "3"], "no active controller is running"),
    (["--controller", "p", "--start-at", "4:lqg"], "controller p is active then"),
    (["--controller", "p", "--swap-at", "0:lqg"], "lands on step 0"),
    (["--controller", "p", "--swap-at", "3.999:lqg", "--swap-at", "4:p"], "same step 800"),
    (["--controller", "p", "--kill-at", "3", "--swap-at", "4:lqg"], "put swaps first"),
])
def test_bad_run_options_are_refused_before_the_graph_starts(
        argv: list[str], needle: str, tmp_path: Path) -> None:
    refused(acm_sim("run", "lane_change", *argv, "--out", str(tmp_path)), needle)
    assert not (tmp_path / "runs").exists()


def test_an_existing_bag_is_refused_before_the_graph_starts(tmp_path: Path) -> None:
    (tmp_path / "bag").mkdir()
    refused(acm_sim("run", "straight", "--bag", str(tmp_path / "bag"), "--out",
                    str(tmp_path / "out")), "exists already")
    assert not (tmp_path / "out").exists()


def test_the_soak_and_long_runs_stay_admitted() -> None:
    params = load(None)
    check_run_length("--sim-time", 3600.0, params)
    check_run_length("--sim-time", 6 * 3600.0, params)
    with pytest.raises(ParameterError, match="limited to"):
        check_run_length("--duration", 1e7, params)


@pytest.mark.parametrize("content", [
    b"body: " + b"[" * 50000 + b"]" * 50000 + b"\n",  # deeply nested
    b"body:\n  mass: [[[\n",  # a YAML error: PyYAML's message has several lines
    "body:\n  mass: {value: 1500}\n".encode("utf-16"),
    bytes(range(256)) * 4,
])
def test_unreadable_vehicle_files_are_named_in_one_line(content: bytes,
                                                        tmp_path: Path) -> None:
    path = tmp_path / "car.yaml"
    path.write_bytes(content)
    refused(acm_sim("simulate", "straight", "--vehicle", str(path)), str(path))


@pytest.mark.parametrize("command", [["run", "straight", "--duration", "1"], ["evaluate"],
                                     ["design"], ["soak", "--sim-time", "1"]])
def test_an_unwritable_out_is_refused_up_front(command: list[str]) -> None:
    refused(acm_sim(*command, "--out", "/sys/acm-sim-out"), "/sys/acm-sim-out",
            "cannot write")


# --- 10. ROS users type integers ---------------------------------------------------------------

@pytest.fixture
def ros_context(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    with domain_id() as domain, shm_cleaned():
        for key, value in ros_environment(domain).items():
            if key.startswith(("FASTDDS_", "ROS_")):
                monkeypatch.setenv(key, value)
        yield


@pytest.mark.parametrize(("module", "cls", "params"), [
    ("acm_corner_modules.corner_node", "CornerNode",
     ["corner:=rl", "speed:=25", "mu:=1", "command_timeout:=2", "front_hold_time:=1",
      "command_max_age:=0", "idle_timeout:=30"]),
    ("driver_scenarios.driver_node", "DriverNode", ["speed:=25", "exchange_rate:=200"]),
    ("acm_vehicle_sim.chassis_node", "ChassisNode",
     ["duration:=2", "step_timeout:=5", "real_time_factor:=1", "gyro_noise_std:=0"]),
    ("yaw_controller.controller_node", "YawControllerNode",
     ["p_gain:=2", "kr:=8", "tau_r:=1", "handover_time:=0"]),
    ("bag_tools.recorder_node", "RecorderNode",
     ["flush_period:=1", "discovery_period:=1", "drain_idle:=1", "drain_timeout:=3",
      "idle_timeout:=30"]),
])
def test_every_float_parameter_takes_an_integer(module: str, cls: str, params: list[str],
                                                ros_context: None, tmp_path: Path) -> None:
    import importlib

    if cls == "RecorderNode":
        params = [*params, f"bag_path:={tmp_path / 'bag'}"]
    args = ["--ros-args", *(part for p in params for part in ("-p", p))]
    handlers = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    rclpy.init(args=args)
    try:
        node = getattr(importlib.import_module(module), cls)()
        for p in params:
            name, value = p.split(":=")
            got = node.get_parameter(name).value
            if value.isdigit() and name not in ("corner",):
                assert isinstance(got, int | float) and float(got) == float(value), (name, got)
        node.destroy_node()
    finally:
        rclpy.shutdown()
        for sig, handler in handlers.items():  # the recorder installs its own
            signal.signal(sig, handler)


def test_a_float_parameter_refuses_a_string(ros_context: None) -> None:
    from acm_vehicle_model.ros_io import float_parameter

    rclpy.init(args=["--ros-args", "-p", "speed:=fast"])
    try:
        node = rclpy.create_node("probe")
        with pytest.raises(ParameterError, match="speed: expected a number"):
            float_parameter(node, "speed", 0.0)
        node.destroy_node()
    finally:
        rclpy.shutdown()


# --- 13-15. clean-up, idle exit, nominal diagnostics --------------------------------------------

def test_scripted_runs_leave_no_fast_dds_files_in_dev_shm(tmp_path: Path) -> None:
    before = {p.name for p in SHM_DIR.iterdir()}
    options = run_options("lane_change", "--mu", "0.07", "--duration", "6", "--controller",
                          "p", "--swap-at", "1:lqg", "--kill-at", "2", "--kill-at", "2.5:p",
                          "--start-at", "3:lqg", "--rtf", "2", "--no-bag", out=tmp_path)
    run_graph(options)
    in_use = _shm_in_use(SHM_DIR)
    left = sorted(p.name for p in SHM_DIR.iterdir()
                  if p.name not in before and str(p) not in in_use and "fastrtps" in p.name)
    assert not left, left


def test_a_hand_started_corner_says_what_it_waits_for_and_exits_when_idle() -> None:
    with domain_id() as domain, shm_cleaned():
        env = ros_environment(domain)
        t0 = time.monotonic()
        proc = subprocess.run(
            [str(resolve_executable("acm_corner_modules", "corner_module")), "--ros-args",
             "-p", "corner:=fl", "-p", "idle_timeout:=6"],
            capture_output=True, text=True, env=env, timeout=60)
    assert proc.returncode == contract.EXIT_IDLE, proc.stdout + proc.stderr
    out = proc.stdout + proc.stderr
    assert "waiting for /vehicle/odom from the chassis" in out
    assert time.monotonic() - t0 < 30


def test_rear_neutral_without_a_controller_is_nominal(ros_context: None) -> None:
    from diagnostic_msgs.msg import DiagnosticStatus

    from acm_corner_modules.corner_module import CornerStatus
    from acm_corner_modules.corner_node import CornerNode

    neutral = CornerStatus("neutral", "none", float("inf"), 0, 0, 0)
    for waits, level in ((False, DiagnosticStatus.OK), (True, DiagnosticStatus.ERROR)):
        rclpy.init(args=["--ros-args", "-p", "corner:=rr", "-p",
                         f"wait_for_rear_command:={str(waits).lower()}"])
        try:
            node = CornerNode()
            (status,) = node.diagnostics(10, neutral).status
            assert status.level == level, (waits, status)
            node.destroy_node()
        finally:
            rclpy.shutdown()


def test_a_disk_that_fills_during_a_run_ends_it_with_one_line_and_a_salvageable_bag(
        tmp_path: Path) -> None:
    from bag_tools.salvage import salvage

    from .test_bag_integrity import small_fs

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
